"""Rules comparison / comparison_pair: the paper's numbers against ours, with evidence."""

import pandas as pd
import yaml

from mechtemp.analysis.budget import budget_accounting, budget_markdown, cite_in_rows
from mechtemp.analysis.comparison import build_comparison, comparison_markdown
from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
paper = yaml.safe_load(open(sm.input.paper))["simulation"]
scenes = list(sm.params.scenes)
meta = [dict(m) for m in sm.params.meta]
meta[0]["paper_n"], meta[1]["paper_n"] = paper["2d"]["system"], paper["3d"]["system"]  # the paper's N, as printed
frame = build_comparison(
    pd.read_csv(sm.input.summary_2d),
    pd.read_csv(sm.input.fits_2d),
    pd.read_csv(sm.input.summary_3d),
    pd.read_csv(sm.input.fits_3d),
    paper,
    pd.read_csv(sm.input.disagreements),
    scenes=scenes,
    meta_2d=meta[0],
    meta_3d=meta[1],
    n_table_rows=sm.params.n_table_rows,
)
budget = getattr(sm.params, "budget", None)  # rule comparison: the kappa budget, when it has been built
attrs = provenance.provenance_attrs(
    {"scenes": scenes, "meta": meta},
    list(sm.input) + ([budget["path"]] if budget else []),  # the budget's hash is recorded with the inputs'
    title=f"comparison {scenes[0]} / {scenes[1]} with Ngan (2003)",
)
accounting = budget_accounting(pd.read_csv(budget["path"]), frame) if budget else None
if accounting:
    frame = cite_in_rows(frame, accounting)
io.write_csv(frame, sm.output.csv, sidecar=attrs)
text = comparison_markdown(frame, scenes=scenes)
if accounting:
    text += "\n" + budget_markdown(accounting, source=budget["path"])
elif sm.rule == "comparison":
    text += (
        "\n## What could account for the kappa differences\n\nThe kappa sensitivity budget has not been built "
        "here: `snakemake -j2 results/sensitivity/kappa_budget.csv` (docs/sensitivity.md), then `snakemake -j2` "
        "again adds its verdicts to this file.\n"
    )
if "boundary" in sm.input.keys():  # walls against the periodic scenes (results/boundary.md)
    text += "\n" + open(sm.input.boundary).read()
io.write_text(text, sm.output.md)
io.write_json(attrs, sm.output.md + ".json")
log.info("wrote %s (%d rows)", sm.output.csv, len(frame))
