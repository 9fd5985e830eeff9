"""Rule packing: seed -> gravity-deposited, strain-free packing (results/{scene}/packings/)."""

import time

from mechtemp.core import io, provenance, runtime
from mechtemp.dem.deposition import PackingParams, make_packing, packing_dataset

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)
cfg = dict(sm.params.packing)
prm = PackingParams.from_config(cfg)
log.info("packing %s/%s: %s", sm.wildcards.scene, sm.wildcards.packing, prm)
t_last = [time.perf_counter()]


def progress(state, ke):
    if time.perf_counter() - t_last[0] > 30:
        t_last[0] = time.perf_counter()
        log.info("deposition t=%.0f tau, %d steps, kinetic energy per grain %.3e", state.t, state.steps, ke)


pk = make_packing(prm, progress=progress)
log.info("packing fraction %.4f, box %s, diagnostics %s", pk.packing_fraction, pk.box_hi, pk.diagnostics)
attrs = provenance.provenance_attrs(
    cfg, [], title=f"strain-free packing {sm.wildcards.scene}/{sm.wildcards.packing}", extra={"seed": cfg["seed"]}
)
io.write_netcdf(packing_dataset(pk, law=cfg["law"], Es=prm.Es), sm.output[0], attrs)
