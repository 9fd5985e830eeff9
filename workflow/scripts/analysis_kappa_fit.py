"""Rule kappa_fit: kappa (LSQ and MLE, bootstrap CIs) per pressure and pooled (results/{scene}/kappa_fits.csv)."""

import time

import numpy as np

from mechtemp.analysis.summary import kappa_fit_table, read_force_sets
from mechtemp.config import check_input_file
from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
t0 = time.perf_counter()
hist = io.read_netcdf(sm.input.histograms, required_vars=("count",))
edges = np.append(hist["x_lower"].values, hist["x_upper"].values[-1])  # the histograms' own bins
for path in sm.input.compactions:  # results/{scene}/compactions/{packing}/p{label}.nc: made by this config?
    ds = io.read_netcdf(path, required_vars=("positions", "radii"))
    check_input_file(
        path, ds, sm.config, sm.wildcards.scene, path.split("/")[-2], pressure=float(path.split("/")[-1][1:-3])
    )
sets = read_force_sets(sm.input.compactions)
table = kappa_fit_table(sets, sm.params.dim, edges, dict(sm.params.fit), sm.params.pooled_max, n_quad=sm.params.n_quad)
for r in table.itertuples():
    log.info(
        "%s: kappa_MLE = %.4f [%.4f, %.4f], kappa_LSQ = %.4f [%.4f, %.4f], %d forces",
        r.label,
        r.kappa_mle,
        r.kappa_mle_lo,
        r.kappa_mle_hi,
        r.kappa_lsq,
        r.kappa_lsq_lo,
        r.kappa_lsq_hi,
        r.n_forces,
    )
io.write_csv(
    table,
    sm.output.csv,
    sidecar=provenance.provenance_attrs(
        {"fit": dict(sm.params.fit), "dim": sm.params.dim, "pooled_max_pressure": sm.params.pooled_max},
        list(sm.input),
        title=f"kappa fits {sm.wildcards.scene}",
        extra={
            "bootstrap": "contacts resampled with replacement per packing x pressure, each resample "
            "renormalised by its own mean force; percentile interval"
        },
    ),
)
log.info("done in %.1f s", time.perf_counter() - t0)
