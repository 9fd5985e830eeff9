# Helpers shared by the rules: no physics here.
#
# What reruns a job (Snakemake's rerun triggers; docs/workflow.md, "What reruns what"):
# - its params: exactly the config values that change its output (helpers below), and
# - its `code` param: code_version(<script>), the version of the mechtemp modules its script
#   imports, directly or through each other (mechtemp.core.provenance.code_hash: comments,
#   docstrings and the plumbing modules io, provenance, runtime, config do not count), so an
#   edit of the physics reruns exactly the jobs whose results it can change, and
# - Snakemake's own code trigger: the script itself newer than the job's outputs.
# Settings that change how a job runs but not its result (engine.max_iter and the log,
# history and checkpoint intervals, mechtemp.dem.compaction.RUN_CONTROL) are no params: the
# compaction script reads them from the config (snakemake.config), which triggers nothing.
#
# The checked config is read, never changed here: the sweeps' scenes are derived from it
# (mechtemp.config.scene_config / all_scenes), and the engine and the studies are imported
# only inside the functions that need them, so that parsing the workflow compiles nothing.
import json
import os
from pathlib import Path
from types import SimpleNamespace

from mechtemp.analysis.figure_registry import figure_spec, figure_wildcard
from mechtemp.config import pressure_over_E as config_pressure_over_E
from mechtemp.config import scene_config, scene_packing
from mechtemp.core import provenance, units

PAPER_VALUES = "config/paper/paper_values.yaml"
SCRIPTS = Path(workflow.basedir) / "workflow" / "scripts"


def canonical(value):
    """``value`` with the keys of every mapping in it sorted (recursively): what a params value
    is compared by.  Snakemake compares params by their repr, in which a dict shows its keys in
    insertion order, so without this the same config with its keys in another order (as a YAML
    formatter or yaml.safe_dump writes it) would rerun every job."""
    if isinstance(value, dict):
        return {k: canonical(value[k]) for k in sorted(value, key=str)}
    if isinstance(value, (list, tuple)):
        return type(value)(canonical(v) for v in value)
    return value


def code_version(script):
    """Version of the code behind workflow/scripts/<script> (a params value: see above)."""
    return provenance.code_hash(str(SCRIPTS / script))


def reproduce_targets():
    """What `snakemake -j2` builds: the full reproduction as far as it exists."""
    return [
        "results/tables/table1.csv",
        "results/tables/table2.csv",
        "results/tables/table_disagreements.md",
        "results/figures/fig1.png",
        "results/figures/fig2.png",
        "results/convergence/theory_error_vs_runtime.csv",
        "results/convergence/dem_error_vs_runtime.csv",
    ] + scene_targets(config.get("reproduce", []))


def config_json(*keys):
    """The resolved config subset under `keys`, as a JSON string (as a params value, a change
    of any of these values reruns the job)."""
    return json.dumps({k: config[k] for k in keys}, sort_keys=True)


# ------------------------------------------------------------------ scenes
def scene(name):
    """The config block of scene `name` (a named error if it is not defined)."""
    return scene_config(config, name)


def pressure_label(p):
    """Canonical file-name label of a pressure in the paper's units: 1e-4 -> '0.0001'."""
    return f"{p:g}"


def scene_pressure(scene_name, label):
    """The scene's pressure whose label is `label` (no float parsing of file names)."""
    for p in scene(scene_name)["pressures"]:
        if pressure_label(p) == label:
            return p
    raise ValueError(
        f"pressure {label!r} is not in scene {scene_name!r}'s pressures " f"{scene(scene_name)['pressures']}"
    )


def packing_params(wc):
    """Everything a packing depends on (as params, changing any value reruns it)."""
    return canonical(scene_packing(config, wc.scene, wc.packing))


def packing_inputs(wc):
    """A packing given as a file (config `file:`) has it as its input; a deposition none."""
    item = scene(wc.scene)["packings"][wc.packing]
    return {"file": item["file"]} if "file" in item else {}


def compaction_params(wc):
    """Everything a compaction's result depends on besides its input files: the law, the
    pressure (in units of E: E_GPa and pressure_unit_2d count only through it), nu (E*) and the
    engine keys other than RUN_CONTROL (tol_force, tol_stress, skin)."""
    from mechtemp.dem.compaction import RUN_CONTROL

    sc = scene(wc.scene)
    p = scene_pressure(wc.scene, wc.pressure)
    out = {
        "dim": sc["dim"],
        "law": sc["law"],
        "pressure": p,
        "pressure_unit": units.pressure_unit_name(sc["dim"], config["pressure_unit_2d"]),
        "pressure_over_E": pressure_over_E(wc.scene, p),
        "nu": config["material"]["nu"],
        "engine": {k: v for k, v in config["engine"].items() if k not in RUN_CONTROL},
    }
    if sc.get("protocol", "fresh") != "fresh":  # (absent for 'fresh': its runs stay valid)
        out["protocol"] = sc["protocol"]
    item = scene(sc.get("packings_from", wc.scene))["packings"][wc.packing]
    if "sha256" in item:  # a packing from a file (absent otherwise: those runs stay valid)
        out["packing_file_sha256"] = item["sha256"]
    if sc.get("undo_dilation", False):  # (absent when false: those runs stay valid)
        out["undo_dilation"] = True
    if sc.get("boundary", "walls") != "walls":  # (absent for walls: those runs stay valid)
        out["boundary"] = sc["boundary"]
    return canonical(out)


def packing_file(scene_name, packing):
    """A scene's packing file; `packings_from` reuses another scene's packings."""
    return f"results/{scene(scene_name).get('packings_from', scene_name)}/packings/{packing}.nc"


def compaction_inputs(wc):
    """Start of a compaction: the strain-free packing ('fresh', the paper's protocol) or,
    for protocol 'unload', the converged state at the scene's next higher pressure (the
    highest pressure starts from the packing)."""
    sc = scene(wc.scene)
    out = {"packing": packing_file(wc.scene, wc.packing)}
    if sc.get("protocol", "fresh") == "unload":
        p = scene_pressure(wc.scene, wc.pressure)
        higher = sorted(q for q in sc["pressures"] if q > p)
        if higher:
            out["start"] = f"results/{wc.scene}/compactions/{wc.packing}/p{pressure_label(higher[0])}.nc"
    return out


def compactions_of(scene_name):
    """Every compaction of a scene, packing by packing in the order of their names (so that the
    order of the config's keys changes no result)."""
    sc = scene(scene_name)
    return [
        f"results/{scene_name}/compactions/{k}/p{pressure_label(p)}.nc"
        for k in sorted(sc["packings"])
        for p in sc["pressures"]
    ]


# ------------------------------------------------------------------ analysis (Figs. 3-9)
# The scene figures are the rows of mechtemp.analysis.figure_registry.FIGURES: the `fig`
# wildcard matches their numbers, and each figure job's inputs are the files its row names.
FIGURE_WILDCARD = figure_wildcard()
FIGURE_INPUT_PATHS = {
    "histograms": lambda s: f"results/{s}/histograms.nc",
    "fits": lambda s: f"results/{s}/kappa_fits.csv",
    "summary": lambda s: f"results/{s}/summary.csv",
    "paper": lambda s: PAPER_VALUES,
    "compactions": lambda s: compactions_of(s),
}


def scene_outputs(scene_name):
    """The outputs a scene declares (config scenes.<name>.outputs)."""
    return list(scene(scene_name).get("outputs", ["summary"]))


def declared_figure(scene_name, fig):
    """Check that `scene_name` declares fig{fig} and that its dimension fits; return the scene."""
    sc = scene(scene_name)
    if f"fig{fig}" not in scene_outputs(scene_name):
        raise ValueError(
            f"scene {scene_name!r} does not declare fig{fig} in its outputs "
            f"{scene_outputs(scene_name)}: a scene builds only what it declares"
        )
    spec = figure_spec(fig)
    if sc["dim"] not in spec.dims:
        raise ValueError(f"fig{fig} is a {spec.dims_text} figure; scene {scene_name!r} is {sc['dim']}D")
    return sc


def pooled_max_pressure(scene_name):
    """Upper end of the invariant load range (config fit.pooled_max_pressure_{2,3}d), paper units."""
    return config["fit"][f"pooled_max_pressure_{scene(scene_name)['dim']}d"]


def paper_figure_scene(fig):
    """The reproduce scene that makes results/figures/fig{fig}.* (exactly one must declare it)."""
    owners = [s for s in config.get("reproduce", []) if f"fig{fig}" in scene_outputs(s)]
    compared = [s for s in owners if s in (config["comparison"]["scene_2d"], config["comparison"]["scene_3d"])]
    owners = compared if len(owners) > 1 and len(compared) == 1 else owners
    if len(owners) != 1:
        raise ValueError(
            f"results/figures/fig{fig}: need exactly one scene in 'reproduce' declaring " f"fig{fig}, found {owners}"
        )
    return owners[0]


def scene_targets(scene_names):
    """Declared outputs of the given scenes, their paper-figure copies and, if both comparison
    scenes are among them, results/comparison.{csv,md}."""
    out = []
    for s in scene_names:
        for o in scene_outputs(s):
            if o == "summary":
                out += [f"results/{s}/summary.csv", f"results/{s}/kappa_fits.csv"]
            else:
                out += [f"results/{s}/figures/{o}.png", f"results/{s}/figures/{o}.pdf"]
                if s in config.get("reproduce", []) and paper_figure_scene(o[3:]) == s:
                    out += [f"results/figures/{o}.png", f"results/figures/{o}.pdf"]
    cmp = config["comparison"]
    if scene_names and cmp["scene_2d"] in scene_names and cmp["scene_3d"] in scene_names:
        out += ["results/comparison.csv", "results/comparison.md"]
        if boundary_scenes() and set(boundary_scenes()) <= set(scene_names):
            out += ["results/boundary.csv", "results/boundary.md", "results/figures/boundary.png"]
    return out


def boundary_scenes():
    """The walled and periodic scenes compared in results/boundary.* ({} when not configured):
    dim -> (walls scene, periodic scene)."""
    cmp = config["comparison"]
    if not (cmp.get("periodic_2d") and cmp.get("periodic_3d")):
        return {}
    return {2: (cmp["scene_2d"], cmp["periodic_2d"]), 3: (cmp["scene_3d"], cmp["periodic_3d"])}


def boundary_inputs(wc=None):
    out = {}
    for dim, pair in boundary_scenes().items():
        for tag, s in zip(("walls", "periodic"), pair):
            out[f"summary_{dim}d_{tag}"] = f"results/{s}/summary.csv"
            out[f"histograms_{dim}d_{tag}"] = f"results/{s}/histograms.nc"
    if out:
        out["paper"] = PAPER_VALUES
    return out


def scene_meta(scene_name):
    """Grain counts and packing count of a scene, for figure footers and the comparison."""
    sc = scene(scene_name)
    counts = [str(sc["packings"][k]["n_grains"]) for k in sorted(sc["packings"])]
    n_grains = "/".join(counts)
    return {
        "n_grains": n_grains,
        "n_packings": len(sc["packings"]),
        "dim": sc["dim"],
        "law": sc["law"],
        "pooled_max": pooled_max_pressure(scene_name),
    }


def scene_figure_inputs(wc):
    """The files figure fig{wc.fig} of scene {wc.scene} is drawn from (its row's inputs)."""
    declared_figure(wc.scene, wc.fig)
    return {name: FIGURE_INPUT_PATHS[name](wc.scene) for name in figure_spec(wc.fig).inputs}


def comparison_inputs(scene_2d, scene_3d, with_boundary=False):
    out = {
        "summary_2d": f"results/{scene_2d}/summary.csv",
        "fits_2d": f"results/{scene_2d}/kappa_fits.csv",
        "summary_3d": f"results/{scene_3d}/summary.csv",
        "fits_3d": f"results/{scene_3d}/kappa_fits.csv",
        "disagreements": "results/tables/table_disagreements.csv",
        "paper": PAPER_VALUES,
    }
    if with_boundary and boundary_scenes():
        out["boundary"] = "results/boundary.md"
    return out


def budget_param(scene_2d, scene_3d):
    """The kappa sensitivity budget the comparison cites: {"path", "sha256"} if it has been built
    (its own target, too long for `all`) and its systems are the compared scenes, else None.
    A param, not an input: the comparison reruns when the file's content changes, but asking for
    the comparison never schedules the (hour-long) budget."""
    path = config["comparison"].get("sensitivity_budget")
    systems = config.get("sensitivity", {}).get("systems", {})
    same = {s.get("scene") for s in systems.values()} <= {scene_2d, scene_3d}
    if not (path and same and os.path.isfile(path)):
        return None
    return {"path": path, "sha256": provenance.sha256_file(path)}


# ------------------------------------------------------------------ cluster resources
# What each job asks the scheduler for (threads, mem_mb, runtime in minutes): models that bound
# Snakemake's benchmark records of one-thread jobs (benchmarks/<rule>/*.tsv: s = wall seconds,
# max_rss MB), times SAFETY.  The records:
#   compaction  max_rss 219-264 MB for every size (300-11,112 grains; Python + numba + xarray
#               dominate, the grains add < 0.3 kB each); wall s at paper size, 2D (11,112
#               disks) from the dynamic strain-free packing: 50, 74, 201, 746, 3189 at 10, 1, 0.1,
#               0.01, 1e-3 units; from the quasi-static one (10,176 / 11,112 disks): 6 / 8, 15 / 28,
#               39 / 91, 29 / 52, 53 / 89, 67 / 109 at 10, 1, 0.1, 0.01, 1e-3, 1e-4 units; 3D (5,000
#               spheres) from the dynamic one: 10, 20, 81, 167, 450 at 10, 1, 0.1, 0.01, 1e-3 GPa;
#               from the quasi-static one: 6, 7, 24, 9, 3; 300 grains: 1-3 s.
#   packing     2D 10,176 disks 692 s, 11,112 disks 1,029-1,474 s, 3D 5,000 spheres 121-233 s, 300
#               grains 5-8 s;
#               max_rss 180-222 MB.
#   analysis    measurements, histograms, summary, figures, comparison, theory: <= 7 s and
#               <= 246 MB each; kappa_fit <= 23 s; stability 57 s; convergence_dem 281 s, 251 MB.
# Models (upper envelopes of those records):
#   compaction wall s = 30 + T * (N / N_ref)^1.5 * (p_E / 5e-3)^-beta, p_E = p / E, with (T, N_ref,
#       beta) by the scene's strain-free route: dynamic 2D (74 s, 11,112, 0.55), 3D (29 s, 5,000,
#       0.45); quasistatic 2D (40 s, 11,112, 0.2), 3D (10 s, 5,000, 0: 3-24 s at every load).
#       The cost at fixed p grows as N^1.5 between 300 and 11,112 grains; from the dynamic start
#       FIRE iterations grow as p^-1/2 and faster below 1e-3 units (docs/engine.md, "Cost at low
#       load"), which SAFETY covers one decade down; from the quasi-static start they depend
#       little on p.
#   packing wall s = 30 + T_dim * (N / 1e4)^1.5, 2D: T = 1250 s, 3D: T = 800 s: above the slowest
#       packing records (1,474 s for 11,112 disks, 233 s for 5,000 spheres), so that SAFETY is
#       left for a slower or busier node.
#   memory MB = SAFETY_MEM * (260 + 1e-3 * N) (1 kB a grain, 3x what was measured).
# runtime is rounded up to whole minutes with a floor of RUNTIME_MIN_MIN.
SAFETY = 3.0
SAFETY_MEM = 2.0
RUNTIME_MIN_MIN = 5
COMPACTION_COST = {
    (2, "dynamic"): (74.0, 11112, 0.55),
    (3, "dynamic"): (29.0, 5000, 0.45),
    (2, "quasistatic"): (40.0, 11112, 0.2),
    (3, "quasistatic"): (10.0, 5000, 0.0),
}
PACKING_COST = {2: 1250.0, 3: 800.0}


def _minutes(seconds):
    import math

    return max(RUNTIME_MIN_MIN, int(math.ceil(SAFETY * seconds / 60.0)))


def _n_grains(wc):
    return scene(wc.scene)["packings"][wc.packing]["n_grains"]


def pressure_over_E(scene_name, p):
    """A scene's pressure (paper units) in units of E."""
    return config_pressure_over_E(config, scene(scene_name)["dim"], p)


# Job order on a few cores (Snakemake's `priority`, highest first): packings before anything
# else, then compactions longest first (priority = the runtime request in minutes).  Without
# this the scheduler prefers jobs with the largest input files, i.e. compactions, so a
# packing (no input) would wait until every ready compaction had run, and the last packing
# and its compactions would set the wall time.
PACKING_PRIORITY = 100_000


def compaction_threads(wc):
    """numba threads of a compaction job (mechtemp.dem.fire_kernels.useful_threads): 1 for the
    paper's sizes, more for large scenes; Snakemake caps them at --cores, and --set-threads
    overrides them.  The results do not depend on it."""
    from mechtemp.dem.fire_kernels import useful_threads

    return useful_threads(_n_grains(wc))


def compaction_runtime(wc):
    sc = scene(wc.scene)
    route = {**config["deposition"], **sc.get("deposition", {})}["strain_free"]
    T, n_ref, beta = COMPACTION_COST[(sc["dim"], route)]
    p_E = pressure_over_E(wc.scene, scene_pressure(wc.scene, wc.pressure))
    return _minutes(30.0 + T * (_n_grains(wc) / n_ref) ** 1.5 * (p_E / 5e-3) ** -beta)


def _deposited(wc):
    """Grains a packing job deposits: its n_grains and those a top cut adds (deposition.top_cut)."""
    from mechtemp.config import top_cut_count

    sc = scene(wc.scene)
    dep = {**config["deposition"], **sc.get("deposition", {})}
    pk = sc["packings"][wc.packing]
    if sc.get("boundary", "walls") == "periodic":  # no fall, no top cut
        return pk["n_grains"]
    return pk["n_grains"] + top_cut_count(sc["dim"], pk["width"], sc["polydispersity"], dep.get("top_cut", 0.0))


def packing_runtime(wc):
    """The packing model above for every grain deposited, times the fall's extra steps when its
    time step is shorter than the records' (dt ~ dt_safety x the smallest grain's contact time:
    smallest diameter 1 - w, times d^1 in 2D, d^1.25 in 3D; records at dt_safety 0.15, w = 0.1)."""
    sc = scene(wc.scene)
    dep = {**config["deposition"], **sc.get("deposition", {})}
    steps = (0.15 / dep["dt_safety"]) * (0.9 / (1.0 - sc["polydispersity"])) ** (1.0 if sc["dim"] == 2 else 1.25)
    return _minutes(30.0 + PACKING_COST[sc["dim"]] * (_deposited(wc) / 1e4) ** 1.5 * max(1.0, steps))


def dem_mem_mb(wc):
    import math

    return int(math.ceil(SAFETY_MEM * (260 + 1e-3 * _n_grains(wc))))


def packing_mem_mb(wc):
    """dem_mem_mb for every grain deposited (a top cut's too)."""
    import math

    return int(math.ceil(SAFETY_MEM * (260 + 1e-3 * _deposited(wc))))


def scene_mem_mb(wc):
    """Analysis of a whole scene: every packing's contacts are loaded at once."""
    import math

    sc = scene(wc.scene)
    n = sum(p["n_grains"] for p in sc["packings"].values()) * len(sc["pressures"])
    return int(math.ceil(SAFETY_MEM * (260 + 1e-3 * n)))


# ------------------------------------------------------------------ sweeps
# config `sweeps:` (checked by mechtemp.config) stands for one ordinary scene per size,
# <sweep>_<size> (scene() finds it: mechtemp.config.scene_config); rule sweep_pool
# (workflow/rules/sweep.smk) puts their summaries together.


def sweep_size_scenes(name):
    """The scene of each size of sweep `name`, in the config's order: {size: scene name}."""
    if name not in (config.get("sweeps") or {}):
        raise ValueError(
            f"sweep {name!r} is not defined under 'sweeps:' in the config "
            f"(defined: {sorted(config.get('sweeps') or {})})"
        )
    return {size: f"{name}_{size}" for size in config["sweeps"][name]["sizes"]}


def job_estimate(job, scene, packing=None, pressure=None):
    """mem_mb and runtime [min] of one job by the resource model of workflow/rules/common.smk."""
    wc = SimpleNamespace(scene=scene, packing=packing, pressure=None if pressure is None else pressure_label(pressure))
    if job == "scene":
        return {"mem_mb": scene_mem_mb(wc), "runtime": 0}
    if job == "packing":
        return {"mem_mb": packing_mem_mb(wc), "runtime": packing_runtime(wc)}
    return {"mem_mb": dem_mem_mb(wc), "runtime": compaction_runtime(wc)}


# ------------------------------------------------------------------ stability cases
def stability_settings(wc):
    """Every config value the stability cases read (mechtemp.studies.stability_settings.Settings,
    imported here, not when the workflow is parsed): a change reruns the study; a scene
    stability.packings names that is not there is named here."""
    from mechtemp.studies.stability_settings import Settings

    return canonical(Settings.from_config(config).as_dict())


# ------------------------------------------------------------------ sensitivity budget
# config `sensitivity:` (checked by mechtemp.config); rules in workflow/rules/sensitivity.smk.
SENSITIVITY_CACHE = "results/sensitivity/cache"


def sensitivity_jobs():
    """(dim label, factor) of every configured factor level list, in the config's order."""
    s = config.get("sensitivity") or {}
    return [(d, f) for f, lv in s.get("factors", {}).items() for d in lv if d in s.get("systems", {})]


def sensitivity_budget_jobs():
    """The (dim, factor) jobs the budget pools: config sensitivity.budget ("2d/rattlers", ...), else all."""
    chosen = (config.get("sensitivity") or {}).get("budget")
    return [tuple(j.split("/")) for j in chosen] if chosen else sensitivity_jobs()


def sensitivity_study(wc):
    """Everything a (dim, factor) job depends on (its params: a change reruns that job only)."""
    if (wc.dim, wc.factor) not in sensitivity_jobs():
        raise ValueError(
            f"results/sensitivity/{wc.dim}/{wc.factor}.csv: no sensitivity.factors.{wc.factor}.{wc.dim} "
            f"levels in the config (configured: {sorted(set(f for _, f in sensitivity_jobs()))})"
        )
    from mechtemp.studies import sensitivity

    return canonical(sensitivity.study_config(config, int(wc.dim[0]), wc.factor))
