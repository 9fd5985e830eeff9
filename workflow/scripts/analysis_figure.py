"""Rule scene_figure: one figure of one scene (results/{scene}/figures/fig{fig}.{png,pdf}), drawn
by its row of mechtemp.analysis.figure_registry.FIGURES."""

import matplotlib

matplotlib.use("Agg")

from mechtemp.analysis import figure_registry as FR  # noqa: E402
from mechtemp.core import io, provenance, runtime  # noqa: E402

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
fig_no, scene = sm.wildcards.fig, sm.wildcards.scene
meta, cfg = dict(sm.params.meta), dict(sm.params.figures)
spec = FR.figure_spec(fig_no)
data = FR.load_figure_data(
    fig_no,
    {name: getattr(sm.input, name) for name in spec.inputs},
    scene=scene,
    meta=meta,
    settings=cfg,
    primary=sm.params.primary,
    d_length_units=sm.params.d_length_units,
    prefactor_2d=sm.params.prefactor_2d,
)
fig = spec.draw(data)
attrs = provenance.provenance_attrs(
    {"scene": scene, "meta": meta, "figures": cfg, "primary": sm.params.primary},
    list(sm.input),
    title=f"Ngan (2003) Fig. {fig_no}, scene {scene}",
)
io.save_figure(fig, [sm.output.png, sm.output.pdf], provenance=attrs)
log.info("wrote %s", sm.output.png)
