"""Rule packing: seed -> gravity-deposited, strain-free packing (results/{scene}/packings/)."""

import time

from mechtemp.core import io, provenance, runtime, units
from mechtemp.dem.deposition import PackingParams, make_packing, packing_dataset

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)
cfg = dict(sm.params.packing)
Es = units.reduced_modulus(1.0, cfg["material"]["nu"])
dep = dict(cfg["deposition"])
phi_start = dep.pop(f"phi_start_{cfg['dim']}d")
dep.pop(f"phi_start_{5 - cfg['dim']}d", None)
prm = PackingParams(
    dim=cfg["dim"],
    n_grains=cfg["n_grains"],
    width=tuple(cfg["width"]),
    polydispersity=cfg["polydispersity"],
    law=cfg["law"],
    Es=Es,
    seed=cfg["seed"],
    phi_start=phi_start,
    **dep,
)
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
io.write_netcdf(packing_dataset(pk, law=cfg["law"], Es=Es), sm.output[0], attrs)
