"""DEM error against run time (mechtemp.studies.convergence): the study on a tiny configuration."""

import numpy as np
import pytest

from mechtemp.core.units import reduced_modulus
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.contact import law_id
from mechtemp.dem.deposition import PackingParams, make_packing
from mechtemp.studies import convergence as C

pytestmark = pytest.mark.slow  # the convergence study on a tiny configuration, end to end

ES = reduced_modulus(1.0, 0.3)
DEPOSITION = {
    "phi_start_2d": 0.35,
    "phi_start_3d": 0.2,
    "gravity": 1e-4,
    "restitution": 0.2,
    "drag": 1e-3,
    "ke_tol": 1e-6,
    "max_time": 1e5,
    "overlap_tol": 1e-9,
    "dt_safety": 0.15,
}
STUDY = {
    "tol_force": [1e-4, 1e-6, 1e-10],
    "tol_stress_factor": 100.0,
    "tol_stress_max": 1e-2,
    "max_iter": 200_000,
    "n_boot": 5,
    "boot_seed": 1,
    "systems": {
        "2d": {
            "law": "paper2d",
            "polydispersity": 0.1,
            "pressure": 1.0,
            "n_grains": [40],
            "seeds": [1, 2],
            "phi_estimate": 0.8,
        },
        "3d": {
            "law": "paper3d",
            "polydispersity": 0.0,
            "pressure": 1.0,
            "n_grains": [30],
            "seeds": [3],
            "phi_estimate": 0.55,
            "deposition": {"ke_tol": 1e-4, "max_time": 3e4},
        },
    },
}
ENGINE = {"tol_force": 1e-8, "tol_stress": 1e-6, "skin": 0.3}


@pytest.fixture(scope="module")
def study():
    return C.run_study(
        STUDY, material={"E_GPa": 200.0, "nu": 0.3}, pressure_unit_2d=5e-3, deposition=DEPOSITION, engine=ENGINE
    )


def test_tolerance_pairs_follow_the_rule_and_include_the_default():
    pairs = C.tolerance_pairs([1e-2, 1e-5, 1e-10, 1e-3], 100.0, 1e-2, extra=[(1e-8, 1e-6)])
    assert pairs == [(1e-2, 1e-2), (1e-3, 1e-2), (1e-5, 1e-3), (1e-8, 1e-6), (1e-10, 1e-8)]
    with pytest.raises(ValueError, match="not nested"):
        C.tolerance_pairs([1e-2, 1e-4], 100.0, 1e-2, extra=[(1e-3, 1e-1)])


@pytest.mark.parametrize("dim", [2, 3])
def test_container_width_gives_a_square_container(dim):
    w = C.container_width(1000, dim, 0.1, 0.8)
    vol = np.pi / 4 * (1 + 0.01 / 3) if dim == 2 else np.pi / 6 * 1.01
    assert w**dim * 0.8 == pytest.approx(1000 * vol)


def test_study_columns_and_rows(study):
    runs, sizes = study
    for col in (
        "dim",
        "n_grains",
        "seed",
        "tol_force",
        "tol_stress",
        "iterations",
        "cpu_time_s",
        "wall_time_s",
        "kappa_mle",
        "Z",
        "mean_force",
        "mean_T",
        "rel_err_kappa_mle",
        "rel_err_Z",
        "rel_err_mean_force",
        "rel_err_mean_T",
        "converged",
        "is_default",
        "kappa_boot_se",
    ):
        assert col in runs, col
    # 3 packings x (3 tolerances + the engine default 1e-8 / 1e-6)
    assert len(runs) == 3 * 4 and runs.converged.all()
    assert set(zip(sizes.dim, sizes.n_grains)) == {(2, 40), (3, 30)}
    assert sizes.set_index("dim").loc[2, "n_seeds"] == 2
    assert np.isfinite(sizes.kappa_mle_sd.iloc[0]) and np.isfinite(sizes.kappa_boot_se).all()


def test_tightest_row_has_zero_error_and_errors_shrink(study):
    runs, _ = study
    for _, g in runs.groupby(["dim", "n_grains", "seed"]):
        g = g.sort_values("tol_force", ascending=False)
        tight = g.iloc[-1]
        for q in C.QUANTITIES:
            assert tight[f"rel_err_{q}"] == 0.0
        # iterations and run time only grow along the sweep
        assert np.all(np.diff(g.iterations.to_numpy()) >= 0) and np.all(np.diff(g.cpu_time_s.to_numpy()) >= 0)
        # tol_force and tol_stress both tighten at every step here: over the contacts between
        # non-rattlers, f-bar and mean T(x) (free of the MLE root finder's floor) converge
        # monotonically; kappa and Z at least end below where they began
        for q in ("mean_force_nr", "mean_T_nr"):
            e = g[f"rel_err_{q}"].to_numpy()
            assert np.all(np.diff(e) <= 0), (q, e)
        for q in ("kappa_mle_nr", "Z"):
            e = g[f"rel_err_{q}"].to_numpy()
            assert e[1:].max() <= e[0] + 1e-6, (q, e)
        assert g.rel_err_mean_force_nr.iloc[0] < 1e-2  # tol_stress 1e-2 bounds the wall stress
        assert g.rel_err_mean_force_nr.iloc[-2] < 1e-7  # the default pair


def test_resumed_sweep_equals_a_separate_run():
    """The state where the sweep stops for a tolerance is what a separate compaction returns."""
    Es, law = ES, law_id("paper2d", 2)
    pk = make_packing(
        PackingParams(dim=2, n_grains=40, width=(C.container_width(40, 2, 0.1, 0.8),), seed=5, law="paper2d", Es=Es)
    )
    pairs = [(1e-3, 1e-2), (1e-6, 1e-4), (1e-9, 1e-7)]
    rows = C.tolerance_sweep(
        pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=5e-3, law=law, Es=Es, pairs=pairs, keep_state=True
    )
    solo = compact(
        pk.positions,
        pk.radii,
        pk.box_lo,
        pk.box_hi,
        pressure=5e-3,
        law=law,
        Es=Es,
        params=CompactionParams(tol_force=1e-6, tol_stress=1e-4, log_every=0),
    )
    assert rows[1]["iterations"] == solo.record["iterations"]
    np.testing.assert_array_equal(rows[1]["positions"], solo.positions)
    assert rows[1]["mean_force"] == pytest.approx(solo.record["mean_force"], rel=1e-12)


def test_plot(study):
    import matplotlib

    matplotlib.use("Agg")
    fig = C.plot_study(*study)
    assert len(fig.axes) == 12


def test_config_block_is_checked_at_the_door():
    from pathlib import Path

    import yaml

    from mechtemp.config import config_errors

    root = Path(__file__).resolve().parents[1]
    cfg = yaml.safe_load((root / "config/config.yaml").read_text())
    schema = root / "workflow/schemas/config.schema.yaml"
    assert config_errors(cfg, schema) == []
    cfg["convergence_dem"]["systems"]["3d"]["law"] = "paper2d"
    cfg["convergence_dem"]["tol_force"] = [1e-2, 0.0]
    cfg["convergence_dem"]["surprise"] = 1
    errors = "\n".join(config_errors(cfg, schema))
    assert "convergence_dem.systems.3d.law: 'paper2d' is a 2D contact law; give a 3D one" in errors
    assert "convergence_dem.tol_force.1: 0.0 is less than or equal to the minimum of 0" in errors
    assert "('surprise' was unexpected)" in errors
