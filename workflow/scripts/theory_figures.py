"""Fig. 1 (2D) or Fig. 2 (3D): P(x) for several kappa on a log axis (rule theory_figure)."""

import logging

import matplotlib

matplotlib.use("Agg")

from mechtemp.core import io, provenance  # noqa: E402
from mechtemp.theory import report as theory_report

sm = snakemake  # noqa: F821
logging.basicConfig(filename=sm.log[0], level=logging.INFO, format="%(asctime)s %(message)s")
dim, theory = sm.params.dim, dict(sm.params.theory)
fig = theory_report.plot_distributions(theory["figure_kappas"], dim, theory["x_max"], theory.get("n_quad_3d"))
attrs = provenance.provenance_attrs({"theory": theory}, title=f"Ngan (2003) Fig. {sm.wildcards.fig}, {dim}D")
io.save_figure(fig, [sm.output.png, sm.output.pdf], provenance=attrs)
logging.info("wrote %s, %s", sm.output.png, sm.output.pdf)
