"""Rule compaction: packing x pressure -> static equilibrium under hydrostatic stress p."""

import os

from mechtemp.config import check_input_file, scene_packing
from mechtemp.core import io, provenance, runtime, units
from mechtemp.dem.compaction import RUN_CONTROL, CompactionParams, compact, compaction_dataset, result_errors
from mechtemp.dem.contact import law_id
from mechtemp.dem.deposition import undilate

sm = snakemake  # noqa: F821
log = runtime.snakemake_job(sm)
cfg = dict(sm.params.compaction)  # what the result depends on: a change reruns the job
# how the run stops and reports itself (max_iter, log / history / checkpoint intervals, the
# overlap warning): read from the config, not params, so a change reruns nothing and an
# unfinished run resumes from its checkpoint
run_control = {k: sm.config["engine"][k] for k in RUN_CONTROL if k in sm.config["engine"]}
dim = cfg["dim"]
scene, packing = sm.wildcards.scene, sm.wildcards.packing
ds = io.read_netcdf(sm.input.packing, required_vars=("positions", "radii", "box_lo", "box_hi"))
check_input_file(sm.input.packing, ds, sm.config, scene, packing)  # made by this config's scene and seed?
if "start" in sm.input.keys():  # protocol 'unload': start from the next higher pressure's state
    ds = io.read_netcdf(sm.input.start, required_vars=("positions", "radii", "box_lo", "box_hi"))
    label = os.path.basename(sm.input.start)[1:-3]  # results/{scene}/compactions/{packing}/p{label}.nc
    check_input_file(sm.input.start, ds, sm.config, scene, packing, pressure=float(label))
    log.info("protocol %s: starting from %s", cfg.get("protocol"), sm.input.start)
x0, lo0, hi0 = ds["positions"].values, ds["box_lo"].values, ds["box_hi"].values
boundary = cfg.get("boundary", "walls")
if ds.attrs.get("boundary", "walls") != boundary:
    raise ValueError(
        f"{sm.input.packing}: its boundary is {ds.attrs.get('boundary', 'walls')!r} but scene "
        f"{sm.wildcards.scene} asks for {boundary!r} (scenes.{sm.wildcards.scene}.boundary); nothing written"
    )
undone = 0.0
if cfg.get("undo_dilation") and "start" not in sm.input.keys():
    # the affine start: the dilation that made the packing strain-free undone (0 for a packing
    # without one, e.g. the dynamic route)
    undone = float(ds.attrs.get("dilation", 0.0))
    x0, lo0, hi0 = undilate(x0, lo0, hi0, undone)
    log.info("undo_dilation: the strain-free packing compressed back by its dilation %.3e", undone)
p_paper, p = cfg["pressure"], cfg["pressure_over_E"]
Es = units.reduced_modulus(1.0, cfg["nu"])
prm = CompactionParams(**cfg["engine"], **run_control)
log.info(
    "compaction %s: p = %g %s = %.6g E, %d grains, %s",
    sm.output[0],
    p_paper,
    cfg["pressure_unit"],
    p,
    ds.sizes["grain"],
    prm,
)
# the checkpoint is keyed on the trajectory (mechtemp.dem.compaction.trajectory_key), not on the config
res = compact(
    x0,
    ds["radii"].values,
    lo0,
    hi0,
    pressure=p,
    law=law_id(cfg["law"], dim),
    Es=Es,
    params=prm,
    checkpoint=sm.params.checkpoint,
    boundary=boundary,
)
rec = res.record
if not rec["converged"]:
    kept = (
        f"the checkpoint {sm.params.checkpoint} is kept, so a rerun with a larger engine.max_iter resumes"
        if os.path.exists(sm.params.checkpoint)
        else "no checkpoint was written, so a rerun with a larger engine.max_iter starts again"
    )
    raise RuntimeError(
        f"compaction {sm.output[0]} did not converge ({rec['reason']}) after "
        f"{rec['iterations']} iterations: residual {rec['max_residual']:.3e}, stress error "
        f"{rec['stress_error']:.3e}; {kept}"
    )
failures = result_errors(res, prm)
if failures:
    raise RuntimeError(f"compaction {sm.output[0]} is no result, nothing written: " + "; ".join(failures))
out = compaction_dataset(res, pressure_paper=p_paper, pressure_unit=cfg["pressure_unit"])
attrs = provenance.provenance_attrs(
    cfg,
    list(sm.input),
    title=f"hydrostatic compaction at p = {p_paper:g}",
    extra={
        "protocol": cfg.get("protocol", "fresh"),
        "started_from": sm.input.get("start", sm.input.packing),
        "undone_dilation": undone,
        "run_control": run_control,
        "code_hash": sm.params.code,
        # what the file is checked against when it is read (mechtemp.config.check_input_file)
        "packing_seed": scene_packing(sm.config, scene, packing)["seed"],
        "polydispersity": scene_packing(sm.config, scene, packing)["polydispersity"],
    },
)
io.write_netcdf(out, sm.output[0], attrs)
if os.path.exists(sm.params.checkpoint):
    os.unlink(sm.params.checkpoint)
log.info("done: %s", {k: v for k, v in rec.items()})
