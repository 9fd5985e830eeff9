"""Rule sensitivity_factor: one factor of the kappa sensitivity budget in one dimension
(results/sensitivity/{dim}/{factor}.csv and packings/{factor}.csv)."""

import time

from mechtemp.core import io, provenance, runtime
from mechtemp.studies import sensitivity as S
from mechtemp.studies.sensitivity import run_factor

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)
study = dict(sm.params.study)
log.info("sensitivity %s/%s: %s", sm.wildcards.dim, sm.wildcards.factor, study)
c0, w0 = time.process_time(), time.perf_counter()
rows, per = run_factor(study, sm.params.cache)
cpu, wall = time.process_time() - c0, time.perf_counter() - w0
log.info(
    "done: %.1f s CPU, %.1f s wall; %d new packings, %d new compactions\n%s",
    cpu,
    wall,
    rows["new_packings"].iloc[0],
    rows["new_compactions"].iloc[0],
    rows[["level", "load", "estimator", "kappa", "kappa_lo", "kappa_hi", "delta_kappa", "Z"]].to_string(),
)
attrs = provenance.provenance_attrs(
    study,
    title=f"kappa sensitivity: {sm.wildcards.factor} ({sm.wildcards.dim})",
    extra={
        "job_cpu_s": round(cpu, 2),
        "job_wall_s": round(wall, 2),
        "cache": sm.params.cache,
        "code_hash": sm.params.code,
        "interval": "Student-t over packings (95 %); delta: "
        + ("paired by seed" if S.FACTORS[sm.wildcards.factor].paired else S.WELCH_NOTE.removeprefix("delta: ")),
    },
)
io.write_csv(rows, sm.output.csv, sidecar=attrs, float_format="%.10g")
io.write_csv(per, sm.output.packings, sidecar=attrs, float_format="%.10g")
