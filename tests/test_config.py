"""Bad input is refused before any job starts, with a message naming the key and value."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import base_config, merged_config

from mechtemp.config import config_errors, load_config, scene_packing
from mechtemp.dem.deposition import PackingParams

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"


def dry_run(tmp_path, overrides: dict | None, *targets):
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        *targets,
        "-n",
        "--nolock",
        "-d",
        str(ROOT),
        "-s",
        str(ROOT / "Snakefile"),
    ]
    if overrides is not None:  # last: --configfile takes several values
        f = tmp_path / "override.yaml"
        f.write_text(yaml.safe_dump(overrides))
        cmd += ["--configfile", str(f)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_shipped_config_is_valid():
    assert config_errors(base_config(), SCHEMA) == []


BAD = [
    ({"engine": {"bogus_key": 1}}, "engine: Additional properties are not allowed ('bogus_key'"),
    ({"engine": {"max_iter": "1.0e5"}}, "engine.max_iter: '1.0e5' is not of type 'integer'"),
    ({"scenes": {"smoke2d": {"pressures": [0.0, 1.0]}}}, "scenes.smoke2d.pressures.0: 0.0 is less than or equal"),
    (
        {"scenes": {"smoke2d": {"packings": {"a": {"n_grains": 0, "width": [15.0], "seed": 1}}}}},
        "scenes.smoke2d.packings.a.n_grains: 0 is less than the minimum of 1",
    ),
    ({"scenes": {"smoke2d": {"polydispersity": 1.0}}}, "scenes.smoke2d.polydispersity: 1.0 is greater than or equal"),
    ({"theory": {"kappas": [0.1, -2]}}, "theory.kappas.1: -2 is less than or equal to the minimum of 0"),
    ({"scenes": {"smoke2d": {"law": "hertz3d"}}}, "scenes.smoke2d.law: 'hertz3d' is a 3D contact law"),
    (
        {"scenes": {"smoke3d": {"packings": {"a": {"n_grains": 10, "width": [6.0], "seed": 1}}}}},
        "scenes.smoke3d.packings.a.width: a 3D container needs 2 width(s)",
    ),
    ({"material": {"nu": 0.5}}, "material.nu: 0.5 is greater than or equal to the maximum of 0.5"),
    (
        {"scenes": {"paper2d": {"deposition": {"top_cut": -1.0}}}},
        "scenes.paper2d.deposition.top_cut: -1.0 is less than",
    ),
]


@pytest.mark.parametrize("override,message", BAD)
def test_bad_value_is_named(override, message):
    errors = config_errors(merged_config(override), SCHEMA)
    assert any(message in e for e in errors), errors


@pytest.mark.slow
def test_snakemake_refuses_bad_config_before_building_the_dag(tmp_path):
    r = dry_run(
        tmp_path,
        {"engine": {"max_iter": -3}, "scenes": {"smoke2d": {"pressures": [-1.0]}}},
        "results/smoke2d/measurements.csv",
    )
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert "engine.max_iter: -3 is less than the minimum of 1" in out
    assert "scenes.smoke2d.pressures.0: -1.0 is less than or equal to the minimum of 0" in out
    assert not (ROOT / "results/smoke2d/packings/.a.nc").exists()


@pytest.mark.slow
def test_undefined_scene_is_named(tmp_path):
    r = dry_run(tmp_path, None, "results/nosuchscene/measurements.csv")
    assert r.returncode != 0
    assert "scene 'nosuchscene' is not defined" in r.stdout + r.stderr


@pytest.mark.slow
def test_good_config_dry_runs(tmp_path):
    r = dry_run(tmp_path, None, "results/smoke2d/measurements.csv")
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("override,message", BAD)
def test_each_bad_config_is_refused_by_snakemake(tmp_path, override, message):
    """The same messages through `snakemake -n`, before any job is scheduled."""
    r = dry_run(tmp_path, override, "results/smoke2d/measurements.csv")
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert message in out, out[-2000:]
    assert "Job stats" not in out  # refused before the DAG was built


def test_every_shipped_packing_is_made_from_its_config_values():
    """The packing rule's parameters (PackingParams.from_config of scene_packing): each deposition
    key of the top level, overridden by the scene's, the gas fraction of the scene's dimension,
    E* = E / (2 (1 - nu^2)) and the packing's own size and seed."""
    cfg = load_config()
    nu = cfg["material"]["nu"]
    n = 0
    for name, sc in cfg["scenes"].items():
        dep = {**cfg["deposition"], **sc.get("deposition", {})}
        for key, spec in sc["packings"].items():
            prm = PackingParams.from_config(scene_packing(cfg, name, key))
            assert (prm.dim, prm.law, prm.polydispersity) == (sc["dim"], sc["law"], sc["polydispersity"])
            assert (prm.n_grains, prm.width, prm.seed) == (spec["n_grains"], tuple(spec.get("width", ())), spec["seed"])
            assert prm.boundary == sc.get("boundary", "walls")
            assert prm.phi_start == dep[f"phi_start_{sc['dim']}d"]
            assert prm.Es == pytest.approx(0.5 / (1.0 - nu * nu), rel=1e-15)
            for k, v in dep.items():
                if not k.startswith("phi_start"):
                    assert getattr(prm, k) == v, (name, key, k)
            n += 1
    assert n >= 7
    paper3d = PackingParams.from_config(scene_packing(cfg, "paper3d", "cube"))
    assert paper3d.strain_free == "quasistatic" and paper3d.unload_pressure == 5e-6  # the scene's override
    with pytest.raises(ValueError, match="packing 'nosuch' is not defined in scene 'paper2d'"):
        scene_packing(cfg, "paper2d", "nosuch")
