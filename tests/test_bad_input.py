"""Nothing silently wrong (issue 15): every bad config value is refused at the door, through
`snakemake -n`, with a message naming its key path, before the DAG and before any file is
written; a run that cannot give a result fails with its cause named and writes nothing."""

import copy
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import jammed_gas, merged_config

from mechtemp.config import config_errors
from mechtemp.dem.compaction import CompactionParams, CompactionResult, compact, result_errors

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
ES = 0.5494505494505495
TARGET = "results/smoke2d/measurements.csv"


def smoke2d_packing(**packing):
    """Override of smoke2d's packing `a` (and of smoke2d_unload's, which must equal it)."""
    a = {"n_grains": 300, "width": [15.0], "seed": 11, **packing}
    return {"scenes": {"smoke2d": {"packings": {"a": a}}, "smoke2d_unload": {"packings": {"a": a}}}}


def merged_config_override(a: dict, b: dict) -> dict:
    """Two overrides in one, nested dicts key by key."""
    out = copy.deepcopy(a)
    for k, v in b.items():
        out[k] = merged_config_override(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


# (class, override, what the message must contain: the key path first).  An override is a
# --configfile mapping, or a string: a --config KEY=VALUE argument.
MATRIX = [
    ("structure", "scenes=abc", "scenes: 'abc' is not of type 'object'"),
    ("structure", {"scenes": {"smoke2d": None}}, "scenes.smoke2d: None is not of type 'object'"),
    ("structure", {"engine": 5}, "engine: 5 is not of type 'object'"),
    ("structure", smoke2d_packing(width=15.0), "scenes.smoke2d.packings.a.width: 15.0 is not of type 'array'"),
    (
        "non-finite",
        {"scenes": {"smoke2d": {"pressures": [float("nan")]}}},
        "scenes.smoke2d.pressures.0: nan is not a finite number",
    ),
    (
        "non-finite",
        {"scenes": {"smoke2d": {"pressures": [float("inf")]}}},
        "scenes.smoke2d.pressures.0: inf is not a finite number",
    ),
    ("non-finite", smoke2d_packing(width=[float("nan")]), "scenes.smoke2d.packings.a.width.0: nan is not a finite"),
    ("non-finite", {"material": {"E_GPa": float("inf")}}, "material.E_GPa: inf is not a finite number"),
    ("range", {"engine": {"tol_force": 100}}, "engine.tol_force: 100 is greater than or equal to the maximum of 1"),
    ("range", {"engine": {"tol_stress": 50}}, "engine.tol_stress: 50 is greater than or equal to the maximum of 1"),
    ("range", {"deposition": {"ke_tol": 2.0}}, "deposition.ke_tol: 2.0"),
    ("range", {"scenes": {"smoke2d": {"pressures": [0.0]}}}, "scenes.smoke2d.pressures.0: 0.0 is less than or equal"),
    (
        "range",
        {"scenes": {"smoke2d": {"pressures": [100.0]}}},
        "scenes.smoke2d.pressures.0: 100.0 units (0.005 E) is beyond the validity of the contact law 'paper2d'",
    ),
    (
        "range",
        {"scenes": {"smoke3d": {"pressures": [50.0]}}},
        "scenes.smoke3d.pressures.0: 50.0 GPa is beyond the validity of the contact law 'paper3d'",
    ),
    ("range", smoke2d_packing(width=[0.5]), "scenes.smoke2d.packings.a.width.0: 0.5 d holds too few grains"),
    ("range", smoke2d_packing(width=[1e-9]), "scenes.smoke2d.packings.a.width.0: 1e-09 d holds too few grains"),
    ("range", smoke2d_packing(n_grains=5), "scenes.smoke2d.packings.a.n_grains: 5 grains in a container"),
    (
        "size",
        smoke2d_packing(n_grains=100_000_000, width=[15000.0]),
        "scenes.smoke2d.packings.a.n_grains: 100000000 grains: the packing job needs ~",
    ),
    # (from the dynamic strain-free start, whose cost grows as p^-0.55; the quasi-static one's
    # grows as p^-0.2 in the resource model)
    (
        "size",
        merged_config_override(
            smoke2d_packing(n_grains=100_000, width=[300.0]),
            {"scenes": {"smoke2d": {"pressures": [1e-5], "deposition": {"strain_free": "dynamic"}}}},
        ),
        "scenes.smoke2d.packings.a.n_grains / scenes.smoke2d.pressures.0: 100000 grains at pressure 1e-05: the "
        "compaction job needs",
    ),
    (
        "combination",
        {"scenes": {"smoke3d": {"outputs": ["summary", "fig3"]}}},
        "scenes.smoke3d.outputs.1: fig3 is a 2D figure but scenes.smoke3d.dim is 3",
    ),
    (
        "combination",
        {"scenes": {"smoke2d": {"pressures": [1.0, 1.0000001]}}},
        "scenes.smoke2d.pressures: 1.0 and 1.0000001 map to the same file name p1.nc",
    ),
    (
        "combination",
        {"deposition": {"max_time": 100.0}},
        "deposition.max_time: 100.0 tau is too short for scenes.smoke2d.packings.a",
    ),
    (
        "combination",
        {"scenes": {"smoke2d": {"deposition": {"max_time": 10.0}}}},
        "scenes.smoke2d.deposition.max_time: 10.0 tau is too short",
    ),
    ("combination", {"scenes": {"smoke2d": {"law": "hertz3d"}}}, "scenes.smoke2d.law: 'hertz3d' is a 3D contact law"),
    (
        "combination",
        {"deposition": {"unload_pressure": 1.0e-4}},
        "deposition.unload_pressure: 0.0001 E is above deposition.jam_pressure = 5e-05 E for scenes.smoke2d",
    ),
    ("combination", {"fit": {"kappa_bounds": [10.0, 1.0]}}, "fit.kappa_bounds: [10.0, 1.0] is not an interval"),
    ("combination", {"reproduce": ["smoke2d", "paper2d_unload"]}, "reproduce: fig3 is declared by scenes"),
    (
        "combination",
        {
            "scenes": {
                "smoke2d": {"packings_from": "smoke2d", "packings": {"a": {"n_grains": 5, "width": [1.0], "seed": 1}}}
            }
        },
        "scenes.smoke2d.packings_from: 'smoke2d' names the scene itself",
    ),
    (
        "combination",
        {"scenes": {"smoke2d": {"packings_from": "smoke2d_unload"}}},
        "scenes.smoke2d.packings_from: scene 'smoke2d_unload' takes its packings from scene 'smoke2d'",
    ),
    # late or misleading
    ("late", smoke2d_packing(n_grains=300.0), "scenes.smoke2d.packings.a.n_grains: 300.0 is not of type 'integer'"),
    ("late", smoke2d_packing(seed=11.0), "scenes.smoke2d.packings.a.seed: 11.0 is not of type 'integer'"),
    ("late", {"figures": {"n_pictures": 3.0}}, "figures.n_pictures: 3.0 is not of type 'integer'"),
    ("late", {"engine": {"max_iter": 1.0e5}}, "engine.max_iter: 100000.0 is not of type 'integer'"),
    (
        "late",
        smoke2d_packing(seed=2**64),
        "scenes.smoke2d.packings.a.seed: 18446744073709551616 is beyond the largest seed",
    ),
    ("late", {"figures": {"region_size_d": 1.0e-6}}, "figures.region_size_d: 1e-06 d holds too few grains"),
    ("late", {"figures": {"slab_thickness_d": 1.0e-6}}, "figures.slab_thickness_d: 1e-06 d may hold no grain centre"),
    (
        "late",
        {"scenes": {"smoke2d": {"pressures": [1.0e-30]}}},
        "scenes.smoke2d.pressures.0: 1e-30 units (0.005 E) is below the engine's precision for the contact law "
        "'paper2d'",
    ),
    (
        "late",
        {"scenes": {"smoke3d": {"pressures": [1.0e-20]}}},
        "scenes.smoke3d.pressures.0: 1e-20 GPa is below the engine's precision",
    ),
    # fits that cannot inform kappa
    ("fit", {"histogram": {"n_bins": 1}}, "histogram.n_bins: 1 bin(s) cannot inform kappa"),
    ("fit", {"histogram": {"x_max": 0.5}}, "histogram.x_max: 0.5 holds the peak of P(f / fbar) only"),
    ("fit", {"fit": {"kappa_bounds": [1.0, 5.0]}}, "fit.kappa_bounds: [1.0, 5.0] spans less than a decade"),
    ("fit", {"fit": {"n_boot": 1}}, "fit.n_boot: 1 replicates cannot give a 0.95 percentile interval"),
    ("fit", {"fit": {"n_boot": 20, "ci_level": 0.99}}, "give n_boot >= 200, or 0 for no interval"),
    ("fit", {"convergence_dem": {"n_boot": 1}}, "convergence_dem.n_boot: 1 replicate has no spread"),
    (
        "fit",
        {"fit": {"pooled_max_pressure_2d": 1.0e-9}},
        "fit.pooled_max_pressure_2d: 1e-09 is below every pressure of scene smoke2d",
    ),
    (
        "fit",
        {"sensitivity": {"factors": {"bin_range": {"2d": [0.001]}}}},
        "sensitivity.factors.bin_range.2d.0: 0.001: a fitted range up to x = 0.001 holds the peak",
    ),
    (
        "fit",
        {"sensitivity": {"factors": {"fit_range": {"3d": [0.01]}}}},
        "sensitivity.factors.fit_range.3d.0: 0.01: a fitted range up to x = 0.01",
    ),
    (
        "fit",
        {"sensitivity": {"factors": {"bin_width": {"2d": [2.0]}}}},
        "sensitivity.factors.bin_width.2d.0: 2.0 leaves 3 bin(s) of width 2 on [0, 6]",
    ),
]
IDS = [f"{c}-{i}" for i, (c, _, _) in enumerate(MATRIX)]


def copy_workflow(dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy2(ROOT / "Snakefile", dst)
    for sub in ("config", "workflow"):
        shutil.copytree(ROOT / sub, dst / sub, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def snakemake(workdir: Path, target: str, override=None, *args, dry=True, timeout=300):
    cmd = [sys.executable, "-m", "snakemake", target, "--nolock", *(["-n"] if dry else ["-j1"]), *args]
    if isinstance(override, str):
        cmd += ["--config", override]
    elif override is not None:  # last: --configfile takes several values
        f = workdir / "override.yaml"
        f.write_text(yaml.safe_dump(override))
        cmd += ["--configfile", str(f)]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, timeout=timeout)
    return r.returncode, r.stdout + r.stderr


def written(workdir: Path) -> list:
    return [p for d in ("results", "logs") if (workdir / d).exists() for p in (workdir / d).rglob("*") if p.is_file()]


@pytest.fixture(scope="module")
def workflow_copy(tmp_path_factory):
    return copy_workflow(tmp_path_factory.mktemp("wf"))


@pytest.mark.slow
@pytest.mark.parametrize("cls,override,message", MATRIX, ids=IDS)
def test_bad_value_is_refused_at_the_door_naming_its_key(workflow_copy, cls, override, message):
    target = TARGET.replace("smoke2d", "smoke3d") if "smoke3d" in str(override) else TARGET
    rc, out = snakemake(workflow_copy, target, override)
    assert rc != 0
    assert message in out, out[-3000:]
    assert "Job stats" not in out  # refused before the DAG was built
    assert "AttributeError" not in out and "KeyError" not in out
    assert written(workflow_copy) == []


@pytest.mark.slow
def test_shipped_config_passes_the_door(workflow_copy):
    rc, out = snakemake(workflow_copy, TARGET)
    assert rc == 0, out[-3000:]
    assert "Job stats" in out


@pytest.mark.slow
def test_a_top_cut_counts_in_the_resource_model(workflow_copy):
    """deposition.top_cut: 1000 deposits ~16,000 grains above smoke2d's 300: the packing job's
    run time counts them (132 min, over a 100-min limit that every job of the shipped config fits)."""
    rc, out = snakemake(workflow_copy, TARGET, None, "--resources", "runtime=100")
    assert rc == 0, out[-3000:]
    over = {"scenes": {"smoke2d": {"deposition": {"top_cut": 1000.0}}}}
    rc, out = snakemake(workflow_copy, TARGET, over, "--resources", "runtime=100")
    assert rc != 0
    assert (
        "scenes.smoke2d.packings.a.n_grains: 300 grains (+ 15990 deposited above them for deposition.top_cut): "
        "the packing job needs ~132 min"
    ) in out, out[-3000:]
    assert written(workflow_copy) == []


@pytest.mark.slow
def test_the_profile_limit_is_named(workflow_copy):
    rc, out = snakemake(workflow_copy, TARGET, None, "--resources", "mem_mb=500")
    assert rc != 0
    assert (
        "scenes.smoke2d.packings.a.n_grains: 300 grains: the packing job needs ~521 MB by the resource "
        "model (workflow/rules/common.smk), over --resources mem_mb, 500 MB, by 1.04x"
    ) in out, out[-3000:]


@pytest.mark.parametrize(
    "cls,override,message",
    [m for m in MATRIX if m[0] != "size" and not isinstance(m[1], str)],
    ids=[i for i, m in zip(IDS, MATRIX) if m[0] != "size" and not isinstance(m[1], str)],
)
def test_config_errors_name_the_key(cls, override, message):
    """The same messages straight from mechtemp.config (the resource check needs the rules)."""
    assert any(message in e for e in config_errors(merged_config(override), SCHEMA))


# ------------------------------------------------------------------ tiny real runs
TINY = {
    "scenes": {
        "tiny": {
            "outputs": ["summary"],
            "dim": 2,
            "law": "paper2d",
            "polydispersity": 0.1,
            "pressures": [1.0],
            "packings": {"a": {"n_grains": 80, "width": [6.0], "seed": 5}},
        }
    }
}


@pytest.mark.slow
def test_a_real_run_refused_at_the_door_writes_nothing(tmp_path):
    wf = copy_workflow(tmp_path / "wf")
    bad = copy.deepcopy(TINY["scenes"]["tiny"])
    bad["packings"]["a"]["width"] = [2.0]
    rc, out = snakemake(wf, "results/tiny/compactions/a/p1.nc", {"scenes": {"tiny": bad}}, dry=False)
    assert rc != 0
    assert "scenes.tiny.packings.a.width.0: 2.0 d holds too few grains" in out, out[-3000:]
    assert written(wf) == []


@pytest.mark.slow
def test_unconverged_compaction_fails_naming_max_iter_and_the_checkpoint_truthfully(tmp_path):
    wf = copy_workflow(tmp_path / "wf")
    rc, out = snakemake(
        wf, "results/tiny/compactions/a/p1.nc", {**TINY, "engine": {"max_iter": 1}}, dry=False, timeout=600
    )
    assert rc != 0
    assert "did not converge (max_iter) after 1 iterations" in out, out[-3000:]
    assert "engine.max_iter" in out
    checkpoint = wf / "results/tiny/compactions/a/.p1.checkpoint.npz"
    assert ("is kept" in out) == checkpoint.exists()
    assert ("no checkpoint was written" in out) == (not checkpoint.exists())
    assert not (wf / "results/tiny/compactions/a/p1.nc").exists()


# ------------------------------------------------------------------ compaction: fail, never warn
@pytest.mark.slow
def test_n_rebuilds_is_cumulative_across_a_resume(tmp_path):
    """A run stopped after its last checkpoint (here: converged, file kept) and resumed counts
    the Verlet rebuilds before the checkpoint too; it restarted at 0 before."""
    pos, rad, walls = jammed_gas(np.random.default_rng(1), 100, 2)
    kw = dict(
        pressure=5e-4, law=0, Es=ES, params=CompactionParams(checkpoint_every=200, history_every=100, log_every=0)
    )
    ck = tmp_path / "ck.npz"
    full = compact(pos, rad, walls[0::2], walls[1::2], checkpoint=ck, **kw)
    with np.load(ck) as z:
        at, before = int(z["it"]), int(z["n_rebuilds"])
    assert 0 < at < full.record["iterations"] and before >= 3
    resumed = compact(pos, rad, walls[0::2], walls[1::2], checkpoint=ck, **kw)
    assert resumed.record["resumed_from_iteration"] == at
    assert np.array_equal(resumed.positions, full.positions)
    assert resumed.record["n_rebuilds"] >= before + 1  # + the list built on resuming
    assert abs(resumed.record["n_rebuilds"] - full.record["n_rebuilds"]) <= 2


def _result(positions, radii, contacts, wall_grain, stress_error):
    n = len(contacts)
    ij = np.array(contacts, dtype=np.int64).reshape(n, 2)
    return CompactionResult(
        np.asarray(positions, float),
        np.asarray(radii, float),
        None,
        None,
        1e-3,
        0,
        ES,
        {"i": ij[:, 0], "j": ij[:, 1], "force": np.ones(n), "overlap": np.ones(n), "branch": np.zeros((n, 2))},
        {"grain": np.asarray(wall_grain, dtype=np.int64)},
        None,
        None,
        record={"stress_error": stress_error},
    )


def test_a_compaction_off_its_wall_stress_or_without_a_network_is_no_result():
    prm = CompactionParams(tol_stress=1e-6)
    square = [[0, 0], [1, 0], [0, 1], [1, 1]]
    # four grains in a box, each touching two others and two walls: all load-bearing
    good = _result(square, [0.5] * 4, [(0, 1), (0, 2), (1, 3), (2, 3)], [0, 0, 1, 1, 2, 2, 3, 3], 1e-7)
    assert result_errors(good, prm) == []
    off = _result(square, [0.5] * 4, [(0, 1), (0, 2), (1, 3), (2, 3)], [0, 0, 1, 1, 2, 2, 3, 3], 1e-3)
    assert any("engine.tol_stress" in e and "0.001" in e for e in result_errors(off, prm))
    loose = _result(square, [0.5] * 4, [(0, 1)], [0], 1e-7)  # two grains touch once: every grain rattles
    (msg,) = result_errors(loose, prm)
    assert "no load-bearing network: all 4 grains are rattlers" in msg and "engine.tol_force" in msg


# ------------------------------------------------------------------ config files that are no config
@pytest.mark.parametrize(
    "text, message",
    [
        ("", "config file config/config.yaml is empty"),
        ("- a\n- b\n", "config file config/config.yaml holds a list"),
        ("42\n", "config file config/config.yaml holds a single value"),
        ("a: [1, 2\nb: }\n", "config file config/config.yaml is not valid YAML"),
        (
            "fit: {n_boot: 5}\nfit: {seed: 3}\n",
            "config file config/config.yaml is not valid YAML: key 'fit' is given twice",
        ),
    ],
)
def test_a_config_file_that_is_no_mapping_is_named(tmp_path, text, message):
    wf = copy_workflow(tmp_path / "wf")
    (wf / "config/config.yaml").write_text(text)
    rc, out = snakemake(wf, TARGET)
    assert rc != 0 and message in out, out[-3000:]
    assert written(wf) == []


def test_a_key_given_twice_in_a_configfile_is_named(workflow_copy):
    f = workflow_copy / "dup.yaml"
    f.write_text("fit:\n  n_boot: 100\nfit:\n  seed: 3\n")
    rc, out = snakemake(workflow_copy, TARGET, None, "--configfile", str(f))
    assert (
        rc != 0 and f"config file {f} is not valid YAML: key 'fit' is given twice in one mapping (lines 1 and 3)" in out
    ), out[-3000:]
    assert written(workflow_copy) == []
