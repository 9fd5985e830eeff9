"""A sweep of periodic scenes (config ``sweeps.<name>.boundary: periodic``): its scenes are periodic
cells sized by n_grains, checked at the door like a periodic scene's (a width is refused, too few
grains are refused naming the size), and Snakemake plans the sweep (``snakemake -n``)."""

import copy
import re

import pytest
from conftest import ROOT, base_config, copy_workflow, dry_run, job_stats

from mechtemp.config import config_errors, sweep_scenes

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"

BULK = {
    "dim": 2,
    "law": "paper2d",
    "polydispersity": 0.1,
    "boundary": "periodic",
    "pressures": [1.0e-3, 10.0],
    "seeds": {"first": 7000, "count": 3},
    "sizes": {"n300": {"n_grains": 300}, "n1200": {"n_grains": 1200}},
}


def with_sweep(sweep: dict) -> dict:
    cfg = base_config()
    cfg["sweeps"] = {**cfg.get("sweeps", {}), "bulksweep": copy.deepcopy(sweep)}
    return cfg


def test_a_periodic_sweep_stands_for_periodic_scenes_without_width():
    cfg = with_sweep(BULK)
    assert config_errors(cfg, SCHEMA) == []
    scenes = sweep_scenes(cfg)
    for size, sz in BULK["sizes"].items():
        sc = scenes[f"bulksweep_{size}"]
        assert sc["boundary"] == "periodic"
        assert all("width" not in p and p["n_grains"] == sz["n_grains"] for p in sc["packings"].values())
    # a walled sweep's scenes carry no boundary key: their params are as they were
    assert all("boundary" not in scenes[f"sweep2d_{s}"] for s in cfg["sweeps"]["sweep2d"]["sizes"])
    assert all("width" in p for p in scenes["sweep2d_n300"]["packings"].values())


@pytest.mark.parametrize(
    "change, message",
    [
        (
            lambda sw: sw["sizes"]["n300"].update(width=[15.0]),
            "sweeps.bulksweep.sizes.n300.width: a periodic cell is square (cubic), sized by n_grains",
        ),
        (
            lambda sw: sw["sizes"]["n300"].update(n_grains=20),
            "sweeps.bulksweep.sizes.n300.n_grains: 20 grains make a periodic cell",
        ),
        (lambda sw: sw.update(boundary="torus"), "sweeps.bulksweep.boundary: 'torus' is not one of"),
        (
            lambda sw: sw.update(boundary="walls"),
            "sweeps.bulksweep.sizes.n300.width: missing: a walled container needs 1 width(s)",
        ),
    ],
)
def test_a_bad_periodic_sweep_is_refused_naming_its_key(change, message):
    sw = copy.deepcopy(BULK)
    change(sw)
    errors = config_errors(with_sweep(sw), SCHEMA)
    assert any(e.startswith(message) for e in errors), errors


@pytest.mark.slow
def test_snakemake_plans_a_periodic_sweep_and_refuses_a_width(tmp_path):
    wd = copy_workflow(tmp_path / "wf")
    r, _ = dry_run(wd, ["results/sweeps/bulksweep/pooled.csv"], "-p", override={"sweeps": {"bulksweep": BULK}})
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert job_stats(r.stdout) == {
        "packing": 6,
        "compaction": 12,
        "measurements": 2,
        "histograms": 2,
        "kappa_fit": 2,
        "summary": 2,
        "sweep_pool": 1,
        "total": 27,
    }
    assert set(re.findall(r"results/bulksweep_(n\d+)/packings/s7\d+\.nc", r.stdout)) == {"n300", "n1200"}
    bad = copy.deepcopy(BULK)
    bad["sizes"]["n300"]["width"] = [15.0]
    r, _ = dry_run(wd, ["results/sweeps/bulksweep/pooled.csv"], override={"sweeps": {"bulksweep": bad}})
    assert r.returncode != 0
    assert "sweeps.bulksweep.sizes.n300.width: a periodic cell is square" in r.stdout + r.stderr
