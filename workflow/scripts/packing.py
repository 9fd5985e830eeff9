"""Rule packing: seed -> gravity-deposited, strain-free packing (results/{scene}/packings/), or a
packing read from a file (config `file:`: mechtemp.dem.importers)."""

import time

from mechtemp.core import io, provenance, runtime
from mechtemp.dem.deposition import PackingParams, make_packing, packing_dataset

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)
cfg = dict(sm.params.packing)
t_last = [time.perf_counter()]


def progress(state, ke):
    if time.perf_counter() - t_last[0] > 30:
        t_last[0] = time.perf_counter()
        log.info("deposition t=%.0f tau, %d steps, kinetic energy per grain %.3e", state.t, state.steps, ke)


if "file" in cfg:  # read and checked at the door, converted to d; no deposition
    from mechtemp.core.units import reduced_modulus
    from mechtemp.dem.importers import imported_packing

    pk = imported_packing(cfg, dim=cfg["dim"], boundary=cfg.get("boundary", "walls"))
    log.info(
        "packing %s/%s from %s: %d grains, %s",
        sm.wildcards.scene,
        sm.wildcards.packing,
        cfg["file"],
        len(pk.radii),
        pk.diagnostics,
    )
    attrs = provenance.provenance_attrs(
        cfg, [cfg["file"]], title=f"packing {sm.wildcards.scene}/{sm.wildcards.packing} from {cfg['file']}"
    )
    Es = reduced_modulus(1.0, cfg["material"]["nu"])
else:
    prm = PackingParams.from_config(cfg)
    log.info("packing %s/%s: %s", sm.wildcards.scene, sm.wildcards.packing, prm)
    pk = make_packing(prm, progress=progress)
    attrs = provenance.provenance_attrs(
        cfg, [], title=f"strain-free packing {sm.wildcards.scene}/{sm.wildcards.packing}", extra={"seed": cfg["seed"]}
    )
    Es = prm.Es
log.info("packing fraction %.4f, box %s, diagnostics %s", pk.packing_fraction, pk.box_hi, pk.diagnostics)
io.write_netcdf(packing_dataset(pk, law=cfg["law"], Es=Es), sm.output[0], attrs)
