"""Rule sensitivity_budget: results/sensitivity/kappa_budget.{csv,png,pdf}."""

import matplotlib

matplotlib.use("Agg")

import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from mechtemp.core import io, provenance, runtime  # noqa: E402
from mechtemp.studies.sensitivity_budget import budget_table  # noqa: E402
from mechtemp.studies.sensitivity_figure import plot_budget  # noqa: E402

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
table = budget_table(pd.read_csv(p) for p in sm.input.factors)
paper = yaml.safe_load(open(sm.input.paper))["simulation"]
n = sorted({int(v) for v in table["n_packings"].dropna()})
attrs = provenance.provenance_attrs(
    {"sensitivity": sm.config.get("sensitivity")}, list(sm.input), title="kappa sensitivity budget"
)
io.write_csv(table, sm.output.csv, sidecar=attrs, float_format="%.10g")
text = (
    f"Delta kappa against each factor's base level (dot: mean over {'/'.join(map(str, n))} packings, bar: paired "
    "packing-to-packing 95 % t-interval, boundary: two-sample Welch t-interval, unpaired; "
    "the histogram factors against the base LSQ fit, the others against the "
    "MLE); blue: deposition, green: compaction, orange: counting and fit; dashed: the paper's kappa minus the "
    "base protocol's MLE (config/paper/paper_values.yaml)."
)
fig = plot_budget(table, paper, text)
io.save_figure(fig, [sm.output.png, sm.output.pdf], provenance=attrs)
log.info(
    "budget: %d rows\n%s", len(table), table[["dim", "factor", "level", "load", "kappa", "delta_kappa"]].to_string()
)
