"""Rules export_compaction / export_packing: a state as extended XYZ + VTK PolyData
(results/{scene}/export/{packing}/p{pressure}.{xyz,vtp}, .../strain_free.{xyz,vtp}); their
_gsd twins: the same state as GSD (.../p{pressure}.gsd, .../strain_free.gsd)."""

import json

from mechtemp.analysis import export
from mechtemp.core import io, provenance, runtime

sm = snakemake  # noqa: F821  (injected by Snakemake's script directive)
log = runtime.snakemake_job(sm)
wc, what = sm.wildcards, sm.params.what
src = sm.input.state
ds = io.read_netcdf(src, required_vars=("positions", "radii", "box_lo", "box_hi"))
dim = int(ds.attrs["dim"])
pressure = getattr(wc, "pressure", None)
info = {
    "scene": wc.scene,
    "packing": wc.packing,
    "state": what,
    "dim": dim,
    "length_unit": "d (mean grain diameter)",
    "force_unit": "E d" if dim == 2 else "E d^2",
}
if what == "compaction":
    info.update(
        pressure=float(ds.attrs["pressure"]),
        pressure_unit=str(ds.attrs["pressure_unit"]),
        pressure_over_E=float(ds.attrs["pressure_over_E"]),
    )
else:
    info.update(dilation=float(ds.attrs.get("dilation", 0.0)), contact_margin=export.CONTACT_MARGIN)
src_attrs = {
    k: ds.attrs[k] for k in ("git_commit", "git_dirty", "code_version", "config_json", "inputs_sha256") if k in ds.attrs
}
cfg = {"scene": wc.scene, "packing": wc.packing, "state": what, "pressure": pressure, "code": sm.params.code}
attrs = provenance.provenance_attrs(
    cfg,
    [src],
    title=f"{what} {wc.scene}/{wc.packing}" + (f" at p = {pressure}" if pressure else "") + " for OVITO / ParaView",
    extra={"source": src, "source_provenance": src_attrs},
)
info.update(
    git_commit=attrs["git_commit"],
    git_dirty=attrs["git_dirty"],
    code=sm.params.code,
    source=src,
    source_sha256=json.loads(attrs["inputs_sha256"])[src],
)
formats = [k for k in ("xyz", "vtp", "gsd") if k in sm.output.keys()]
paths = {f"{k}_path": getattr(sm.output, k) for k in formats}
grains, contacts = export.export_state(ds, **paths, info=info, provenance=attrs)
for out in formats:
    io.write_json(attrs, getattr(sm.output, f"{out}_provenance"))
log.info(
    "wrote %s: %d grains, %d rattlers, %d contacts",
    ", ".join(paths.values()),
    len(grains["radius"]),
    int(grains["rattler"].sum()),
    len(contacts["force"]),
)
