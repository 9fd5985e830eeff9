"""3D maxent solver: error against mpmath vs run time, per kappa and n_quad (csv + png)."""

import logging

import matplotlib

matplotlib.use("Agg")

from mechtemp.core import io, provenance  # noqa: E402
from mechtemp.theory import report as theory_report

sm = snakemake  # noqa: F821
logging.basicConfig(filename=sm.log[0], level=logging.INFO, format="%(asctime)s %(message)s")
theory = dict(sm.params.theory)
conv = dict(theory["convergence"])
frame = theory_report.convergence_study(conv["kappas"], conv["n_quad"], conv.get("dps", 32), conv.get("repeats", 5))
logging.info("\n%s", frame.to_string())
attrs = provenance.provenance_attrs(
    {"theory": theory},
    title="3D maxent solver: error vs run time",
    extra={"default_n_quad_3d": theory.get("n_quad_3d")},
)
io.write_csv(frame, sm.output.csv, sidecar=attrs, float_format="%.6g")
io.save_figure(theory_report.plot_convergence(frame, theory.get("n_quad_3d")), [sm.output.png], provenance=attrs)
