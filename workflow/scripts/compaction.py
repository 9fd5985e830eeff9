"""Rule compaction: packing x pressure -> static equilibrium under hydrostatic stress p."""
import hashlib
import json
import os

from mechtemp import io, provenance, runtime, units
from mechtemp.compaction import CompactionParams, compact, compaction_dataset
from mechtemp.contact import law_id

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
cfg = dict(sm.params.compaction)
dim = cfg["dim"]
ds = io.read_netcdf(sm.input.packing, required_vars=("positions", "radii", "box_lo", "box_hi"))
if "start" in sm.input.keys():  # protocol 'unload': start from the next higher pressure's state
    ds = io.read_netcdf(sm.input.start, required_vars=("positions", "radii", "box_lo", "box_hi"))
    log.info("protocol %s: starting from %s", cfg.get("protocol"), sm.input.start)
p_paper = cfg["pressure"]
p = units.pressure_to_reduced(p_paper, dim, E_GPa=cfg["material"]["E_GPa"],
                              pressure_unit_2d=cfg["pressure_unit_2d"])
Es = units.reduced_modulus(1.0, cfg["material"]["nu"])
prm = CompactionParams(**cfg["engine"])
key = hashlib.sha256(("".join(provenance.sha256_file(f) for f in sm.input)
                      + json.dumps(cfg, sort_keys=True)).encode()).hexdigest()
log.info("compaction %s: p = %g %s = %.6g E, %d grains, %s", sm.output[0], p_paper,
         units.pressure_unit_name(dim, cfg["pressure_unit_2d"]), p, ds.sizes["grain"], prm)
res = compact(ds["positions"].values, ds["radii"].values, ds["box_lo"].values, ds["box_hi"].values,
              pressure=p, law=law_id(cfg["law"], dim), Es=Es, params=prm,
              checkpoint=sm.params.checkpoint, checkpoint_key=key)
rec = res.record
if not rec["converged"]:
    raise RuntimeError(f"compaction {sm.output[0]} did not converge ({rec['reason']}) after "
                       f"{rec['iterations']} iterations: residual {rec['max_residual']:.3e}, stress error "
                       f"{rec['stress_error']:.3e}; the checkpoint {sm.params.checkpoint} is kept, so a rerun "
                       f"with a larger engine.max_iter resumes")
out = compaction_dataset(res, pressure_paper=p_paper, pressure_unit=units.pressure_unit_name(dim, cfg["pressure_unit_2d"]))
attrs = provenance.provenance_attrs(cfg, list(sm.input), title=f"hydrostatic compaction at p = {p_paper:g}",
                                    extra={"protocol": cfg.get("protocol", "fresh"),
                                           "started_from": sm.input.get("start", sm.input.packing)})
io.write_netcdf(out, sm.output[0], attrs)
if os.path.exists(sm.params.checkpoint):
    os.unlink(sm.params.checkpoint)
log.info("done: %s", {k: v for k, v in rec.items()})
