"""Periodic scenes through the workflow: the door, a tiny real run, the walls-against-periodic table."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml
from conftest import base_config, copy_workflow, merged_config, run_snakemake

from mechtemp.analysis.boundary import boundary_markdown, boundary_table, paper_at
from mechtemp.config import config_errors

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
PAPER = yaml.safe_load((ROOT / "config/paper/paper_values.yaml").read_text())["simulation"]


def scene(**packing):
    return {
        "scenes": {
            "tiny": {
                "boundary": "periodic",
                "dim": 2,
                "law": "paper2d",
                "polydispersity": 0.1,
                "pressures": [1.0],
                "packings": {"a": {"seed": 1, **packing}},
            }
        }
    }


@pytest.mark.parametrize(
    "packing,key",
    [
        ({"n_grains": 300, "width": [15.0]}, "scenes.tiny.packings.a.width"),
        ({"n_grains": 12}, "scenes.tiny.packings.a.n_grains"),
    ],
)
def test_bad_periodic_settings_are_refused_naming_the_key(packing, key):
    errors = config_errors(merged_config(scene(**packing)), SCHEMA)
    assert any(e.startswith(key) for e in errors), errors


def test_a_periodic_scene_needs_no_width_and_a_walled_one_does():
    assert config_errors(merged_config(scene(n_grains=300)), SCHEMA) == []
    walled = scene(n_grains=300)
    walled["scenes"]["tiny"]["boundary"] = "walls"
    errors = config_errors(merged_config(walled), SCHEMA)
    assert any(e.startswith("scenes.tiny.packings.a.width") for e in errors), errors
    assert base_config()["scenes"]["bulk2d"]["boundary"] == "periodic"


def test_paper_values_per_pressure():
    assert paper_at(PAPER, 2, 1e-4) == {"Z": 4.0, "kappa": 0.2}
    assert paper_at(PAPER, 2, 1.0) == {"Z": 4.3, "kappa": 0.2}
    assert paper_at(PAPER, 2, 10.0) == {"Z": 5.2, "kappa": 0.7}
    assert paper_at(PAPER, 3, 1e-3) == {"Z": 6.0, "kappa": 0.7}
    assert paper_at(PAPER, 3, 10.0) == {"Z": 9.8, "kappa": 1.2}
    assert math.isnan(paper_at(PAPER, 3, 0.1)["Z"])


def fake_summary(pressures, z, kappa):
    n = len(pressures)
    return pd.DataFrame(
        {
            "pressure": pressures,
            "Z": z,
            "mean_force": np.full(n, 2e-3),
            "p_over_E": np.full(n, 1e-3),
            "kappa_mle": kappa,
            "kappa_mle_lo": np.asarray(kappa) - 0.1,
            "kappa_mle_hi": np.asarray(kappa) + 0.1,
            "kappa_lsq": kappa,
            "kappa_lsq_lo": np.asarray(kappa) - 0.2,
            "kappa_lsq_hi": np.asarray(kappa) + 0.2,
            "theta": np.full(n, 1e-6),
        }
    )


def test_boundary_table_puts_each_scene_in_its_column():
    walls = fake_summary([1e-4, 1.0], [3.9, 4.3], [0.25, 0.4])
    periodic = fake_summary([1.0, 10.0], [4.4, 5.3], [0.5, 0.9])
    t = boundary_table(walls, periodic, PAPER, 2).set_index("pressure")
    assert list(t.index) == [1e-4, 1.0, 10.0]
    assert t.loc[1.0, "walls_Z"] == 4.3 and t.loc[1.0, "periodic_Z"] == 4.4
    assert t.loc[1.0, "kappa_mle_diff"] == pytest.approx(0.1)
    assert math.isnan(t.loc[10.0, "walls_kappa_mle"]) and math.isnan(t.loc[1e-4, "periodic_Z"])
    assert t.loc[1.0, "walls_fbar_over_p"] == pytest.approx(2.0)
    md = boundary_markdown({2: t.reset_index()}, {2: ("w", "p")}, {2: "unit"})
    assert "| 1 | 4.3 | 4.300 | 4.400 |" in md and "0.500 [0.400, 0.600]" in md


@pytest.fixture(scope="module")
def periodic_run(tmp_path_factory):
    wd = copy_workflow(tmp_path_factory.mktemp("periodic"))
    r, _ = run_snakemake(wd, ["results/smoke2d_periodic/summary.csv"], "-j2", override={"fit": {"n_boot": 40}})
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    return wd


@pytest.mark.slow
def test_a_periodic_scene_runs_end_to_end(periodic_run):
    wd = periodic_run
    pk = xr.load_dataset(wd / "results/smoke2d_periodic/packings/a.nc")
    assert pk.attrs["boundary"] == "periodic" and pk.attrs["max_overlap"] == 0.0
    for p in ("0.01", "1", "10"):
        ds = xr.load_dataset(wd / f"results/smoke2d_periodic/compactions/a/p{p}.nc")
        assert ds.attrs["boundary"] == "periodic" and ds.sizes["wall_contact"] == 0
        sigma = ds["wall_load"].values / ds["wall_area"].values
        np.testing.assert_allclose(sigma, ds.attrs["pressure_over_E"], rtol=1e-6)
        assert np.all((ds["positions"].values >= ds["box_lo"].values) & (ds["positions"].values < ds["box_hi"].values))
    m = pd.read_csv(wd / "results/smoke2d_periodic/measurements.csv")
    assert (m["boundary"] == "periodic").all()
    np.testing.assert_allclose(m["Z_bulk"], m["Z"])  # no wall layer: every grain is bulk
    np.testing.assert_allclose(m["p_love_weber_bulk_over_p"], 1.0, rtol=1e-6)
    assert m["p_wall"].isna().all()
    s = pd.read_csv(wd / "results/smoke2d_periodic/summary.csv")
    assert s["converged"].all() and (s["kappa_mle"] > 0).all()
