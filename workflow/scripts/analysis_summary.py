"""Rule summary: one row per pressure, pooled over packings, with theta (results/{scene}/summary.csv)."""

import pandas as pd

from mechtemp.analysis.summary import build_summary
from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
out = build_summary(
    pd.read_csv(sm.input.measurements),
    pd.read_csv(sm.input.fits),
    dim=sm.params.dim,
    law=sm.params.law,
    material=dict(sm.params.material),
    prefactor_2d=sm.params.prefactor_2d,
    primary=sm.params.primary,
)
units = {
    "mean_force": "E d^(D-1)",
    "theta": out["theta_units"].iloc[0],
    "pressure": out["pressure_unit"].iloc[0],
    "deformation_*": "d",
    "max_residual": "fbar",
    "stress_error": "(p_measured - p)/p, signed",
    "wall_time_s": "s (sum over packings)",
    "xi": "see mechtemp.analysis.summary",
}
io.write_csv(
    out,
    sm.output.csv,
    sidecar=provenance.provenance_attrs(
        {
            "dim": sm.params.dim,
            "law": sm.params.law,
            "material": dict(sm.params.material),
            "work_prefactor_2d": sm.params.prefactor_2d,
            "primary": sm.params.primary,
        },
        list(sm.input),
        title=f"summary {sm.wildcards.scene}",
        extra={"units": units},
    ),
)
log.info("wrote %s (%d pressures)", sm.output[0], len(out))
