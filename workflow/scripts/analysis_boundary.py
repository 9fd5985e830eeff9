"""Rule boundary_comparison: walls against a periodic cell, per pressure, beside the paper."""

import pandas as pd
import xarray as xr
import yaml

from mechtemp.analysis.boundary import boundary_markdown, boundary_table, plot_boundary
from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
paper = yaml.safe_load(open(sm.input.paper))["simulation"]
scenes = {int(k): tuple(v) for k, v in sm.params.scenes.items()}
units = {int(k): v for k, v in sm.params.units.items()}
tables, hists = {}, {}
for dim in scenes:
    tables[dim] = boundary_table(
        pd.read_csv(sm.input[f"summary_{dim}d_walls"]), pd.read_csv(sm.input[f"summary_{dim}d_periodic"]), paper, dim
    )
    for tag in ("walls", "periodic"):
        hists[(dim, tag)] = xr.load_dataset(sm.input[f"histograms_{dim}d_{tag}"])
attrs = provenance.provenance_attrs(
    {"scenes": sm.params.scenes}, list(sm.input), title="walls against a periodic cell, with Ngan (2003)"
)
io.write_csv(pd.concat(tables.values(), ignore_index=True), sm.output.csv, sidecar=attrs)
io.write_text(boundary_markdown(tables, scenes, units), sm.output.md)
io.write_json(attrs, sm.output.md + ".json")
io.save_figure(plot_boundary(hists, tables, units, scenes), [sm.output.png, sm.output.pdf], provenance=attrs)
log.info("wrote %s", sm.output.md)
