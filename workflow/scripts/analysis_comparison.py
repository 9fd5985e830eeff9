"""Rules comparison / comparison_pair: the paper's numbers against ours, with evidence."""
import pandas as pd
import yaml

from mechtemp.core import io, provenance, runtime
from mechtemp.analysis.comparison import build_comparison, comparison_markdown

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
paper = yaml.safe_load(open(sm.input.paper))["simulation"]
scenes = list(sm.params.scenes)
meta = [dict(m) for m in sm.params.meta]
meta[0]["paper_n"], meta[1]["paper_n"] = "11,112 (one 148 d x 70 d packing; repeated on 102 d x 93 d)", "a few thousand (OCR)"
frame = build_comparison(pd.read_csv(sm.input.summary_2d), pd.read_csv(sm.input.fits_2d),
                         pd.read_csv(sm.input.summary_3d), pd.read_csv(sm.input.fits_3d), paper,
                         pd.read_csv(sm.input.disagreements), scenes=scenes, meta_2d=meta[0], meta_3d=meta[1],
                         n_table_rows=sm.params.n_table_rows)
attrs = provenance.provenance_attrs({"scenes": scenes, "meta": meta}, list(sm.input), title=f"comparison {scenes[0]} / {scenes[1]} with Ngan (2003)")
io.write_csv(frame, sm.output.csv, sidecar=attrs)
io.write_text(comparison_markdown(frame, scenes=scenes), sm.output.md)
io.write_json(attrs, sm.output.md + ".json")
log.info("wrote %s (%d rows)", sm.output.csv, len(frame))
