"""Rule convergence_dem: kappa, Z, f-bar against FIRE tolerance and system size, with run time
(results/convergence/dem_error_vs_runtime.csv, dem_size_summary.csv, .png, .pdf)."""

import time

import matplotlib

matplotlib.use("Agg")

from mechtemp.core import io, provenance, runtime
from mechtemp.studies import convergence  # noqa: E402

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)
p = sm.params
cfg = {
    "convergence_dem": p.study,
    "material": p.material,
    "pressure_unit_2d": p.pressure_unit_2d,
    "deposition": p.deposition,
    "engine": p.engine,
    "kappa_bounds": p.kappa_bounds,
}
log.info("DEM convergence study: %s", cfg)
c0, w0 = time.process_time(), time.perf_counter()
runs, sizes = convergence.run_study(
    dict(p.study),
    material=dict(p.material),
    pressure_unit_2d=p.pressure_unit_2d,
    deposition=dict(p.deposition),
    engine=dict(p.engine),
    kappa_bounds=tuple(p.kappa_bounds),
)
cpu, wall = time.process_time() - c0, time.perf_counter() - w0
log.info("study done: %.1f s CPU, %.1f s wall\n%s\n%s", cpu, wall, runs.to_string(), sizes.to_string())
attrs = provenance.provenance_attrs(
    cfg,
    title="DEM error against run time: kappa, Z, f-bar vs FIRE tolerance and N",
    extra={"study_cpu_s": round(cpu, 2), "study_wall_s": round(wall, 2), "numba_threads": sm.threads},
)
io.write_csv(runs, sm.output.csv, sidecar=attrs, float_format="%.12g")
io.write_csv(sizes, sm.output.sizes, sidecar=attrs, float_format="%.12g")
io.save_figure(convergence.plot_study(runs, sizes), [sm.output.png, sm.output.pdf], provenance=attrs)
