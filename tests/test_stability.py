"""Stiff and extreme cases (mechtemp.studies.stability): each gives a correct answer or a clear error,
never a silent NaN/inf or a hang.  Small sizes; the full table is rule `stability`."""

import logging

import numpy as np
import pytest

from mechtemp.dem import contact as C
from mechtemp.studies import stability as S
from mechtemp.dem.minimize import DivergenceError, FireParams, Problem, UnstableStepError, relax

SETTINGS = S.default_settings()  # from config/config.yaml
ES = SETTINGS.Es
# the test sizes (the table's are config stability.table)
T = {"n2d": 40, "w2d": 6.0, "n3d": 40, "w3d": 3.0, "lattice": 4, "max_iter": 1_000_000}
PK2 = dict(n=T["n2d"], width=T["w2d"], max_iter=T["max_iter"])
PK3 = dict(n=T["n3d"], width=T["w3d"], max_iter=T["max_iter"])


def _ok(row):
    assert row["ok"], row
    return row


# ------------------------------------------------------------------ loads
@pytest.mark.parametrize("p_units", [1e-4, 1e-5])
def test_lowest_loads_converge_with_monotone_sampled_enthalpy(p_units):
    row = _ok(S.case_packing_load("low", 2, p_units * SETTINGS.pressure_unit_2d, **PK2))
    assert row["outcome"] == "converged" and row["residual"] < 1e-8 and row["stress_error"] < 1e-6
    assert row["enthalpy_monotone"]
    assert row["max_overlap_over_d"] < 1e-4


@pytest.mark.parametrize("dim,p", [(2, 10 * 5e-3), (2, 30 * 5e-3), (3, 10 / 200), (3, 30 / 200)])
def test_highest_loads_converge_and_warn_naming_the_contact(dim, p, caplog):
    with caplog.at_level(logging.WARNING, logger="mechtemp.dem.minimize"):
        row = _ok(S.case_packing_load("high", dim, p, **(PK2 if dim == 2 else PK3)))
    assert row["max_overlap_over_d"] > 0.1
    assert "warning: overlap" in row["outcome"] and row["max_overlap_contact"] in row["outcome"]
    assert any("largest overlap" in r.message and "exceeds" in r.message for r in caplog.records)
    assert row["max_overlap_over_d"] < 0.5  # no collapsed contact (that would be a DivergenceError)


def test_compaction_record_carries_the_largest_overlap():
    from mechtemp.dem.compaction import compact

    pk = S.packing(2, T["n2d"], T["w2d"], 0.1, 1)
    r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=1e-3, law=C.PAPER2D, Es=ES)
    ov = np.concatenate([r.contacts["overlap"], r.wall_contacts["overlap"]]).max()
    assert r.record["max_overlap_over_d"] == pytest.approx(ov / (2 * r.radii.mean()), rel=1e-9)
    assert r.record["max_overlap_contact"] and r.record["overlap_warning"] is False


@pytest.mark.parametrize("poly", [0.0, 0.3])
def test_monodisperse_and_very_polydisperse_packings_converge(poly):
    _ok(S.case_packing_load("poly", 2, 5e-3, polydispersity=poly, **PK2))


# ------------------------------------------------------------------ few grains
def test_single_grain_converges_to_the_analytic_box():
    """Regression: with no grain-grain contact f-bar = 0 and the residual test never passed,
    so N = 1 ran to max_iter.  Now the residual falls back to the mean wall-contact force."""
    row = _ok(S.case_single_grain(max_iter=5000))
    assert row["iterations"] < 5000
    _ok(S.case_single_grain(dim=3, law=C.HERTZ3D, max_iter=5000))


def test_wall_pressed_onto_one_grain_finds_its_root_and_warns():
    row = _ok(S.case_single_grain(p_over_E=0.5, box=10.0, name="onto"))
    assert "grain 0 - wall" in row["outcome"]


@pytest.mark.parametrize("n", [2, 3])
def test_two_and_three_grains(n):
    _ok(S.case_few_grains(n))


# ------------------------------------------------------------------ bad starts
@pytest.mark.parametrize("dim", [2, 3])
def test_thirty_percent_initial_overlap_relaxes(dim):
    _ok(S.case_initial_overlap(dim, n_side=3))


@pytest.mark.parametrize("across", [False, True])
def test_grain_outside_or_across_a_wall_is_refused_by_name(across):
    row = _ok(S.case_grain_outside_box(across=across))
    assert "grain 2" in row["outcome"]


def test_grain_touching_a_wall_with_centre_inside_is_accepted():
    Problem(ref=np.array([[0.3, 0.6]]), rad=np.array([0.5]), wall_ref=np.array([0, 1.2, 0, 1.2]),
            law=C.PAPER2D, Es=ES, pressure=1e-3)


def test_coincident_grains_are_refused_at_the_start():
    """r = 0 has no contact normal: NaN forces.  relax refuses before iteration 0."""
    prob = Problem(ref=np.array([[1.0, 1.0], [1.0, 1.0]]), rad=np.full(2, 0.5),
                   wall_ref=np.array([0, 2.0, 0, 2.0]), law=C.PAPER2D, Es=ES, pressure=1e-3)
    with pytest.raises(ValueError, match="grains 0 and 1"):
        relax(prob, log_every=0, max_iter=100)


# ------------------------------------------------------------------ time step
def test_dt_safety_at_or_above_two_is_refused():
    for bad in (2.0, 2.5, 50.0, 0.0, -1.0):
        with pytest.raises(UnstableStepError, match="dt_safety"):
            FireParams(dt_safety=bad)
    assert issubclass(UnstableStepError, DivergenceError) and issubclass(UnstableStepError, ValueError)
    with pytest.raises(ValueError, match="f_dec"):
        FireParams(f_dec=1.5)
    FireParams(dt_safety=1.99)


def test_unstable_step_slipping_past_the_door_is_caught_by_the_detector():
    row = _ok(S.case_dt_safety(50.0, mutate=True, dt_start=1.0))
    assert "DivergenceError" in row["outcome"] and "iteration" in row["outcome"]
    # milder violations are pulled back by FIRE's own dt control: converged, finite
    row = _ok(S.case_dt_safety(2.5, mutate=True))
    assert row["outcome"] == "converged"


# ------------------------------------------------------------------ stiffness, precision
def test_stiffness_ratio_above_1e6_converges_with_exact_stiff_forces():
    row = _ok(S.case_stiffness_ratio())
    assert row["stiffness_ratio"] > 1e6
    assert row["chain_b_error"] < 0.2  # the soft chain stays at its analytic state to the float floor


def test_soft_contacts_below_the_residual_resolution_are_reported_not_hidden():
    row = _ok(S.case_stiffness_ratio(jitter_soft=True))
    # converged by its criterion, but the soft chain's forces are set only to tol_force x f-bar
    assert row["chain_b_error"] > 1.0


def test_precision_floor_split_converges_where_absolute_positions_cannot():
    row = _ok(S.case_precision_floor(n=3))
    assert row["residual"] < 1e-8 and row["stress_error"] < 1e-6
    assert row["absolute_residual"] > 1e-7 or row["absolute_stress_error"] > 1e-6


# ------------------------------------------------------------------ theory
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kappa", [1e-4, 1e4])
def test_maxent_extreme_kappa(kappa, dim):
    _ok(S.case_maxent(kappa, dim))


@pytest.mark.parametrize("name", ["empty bins", "one contact", "all forces equal", "no forces",
                                  "zero mean force (0/0)"])
def test_histogram_degenerate_data(name):
    _ok(S.case_histogram(name))


@pytest.mark.parametrize("name", ["all forces equal", "one contact", "empty histogram", "mostly empty bins"])
def test_kappa_fit_degenerate_data(name):
    _ok(S.case_fit(name))


def test_run_all_table_has_every_column():
    df = S.run_all(T, only={"N=1", "grain outside", "maxent 0.0001 2D", "histogram one contact"})
    assert list(df.columns[: len(S.COLUMNS)]) == S.COLUMNS and len(df) == 4 and df["ok"].all()


def test_settings_are_the_configs():
    """The cases' constants are read from the config, not copied: the shipped config's values,
    and a changed config changes them (here E_* through nu, the overlap warning, the table)."""
    from conftest import base_config, merged_config

    cfg = base_config()
    assert SETTINGS.Es == pytest.approx(1.0 / (2.0 * (1.0 - cfg["material"]["nu"] ** 2)))
    assert SETTINGS.pressure_unit_2d == cfg["pressure_unit_2d"] and SETTINGS.E_GPa == cfg["material"]["E_GPa"]
    assert SETTINGS.overlap_warn == cfg["engine"]["overlap_warn"]
    assert (SETTINGS.tol_force, SETTINGS.tol_stress) == (cfg["engine"]["tol_force"], cfg["engine"]["tol_stress"])
    assert SETTINGS.phi_start(2) == cfg["deposition"]["phi_start_2d"]
    assert SETTINGS.phi_start(3) == cfg["deposition"]["phi_start_3d"]
    assert SETTINGS.table == cfg["stability"]["table"]
    other = S.Settings.from_config(merged_config({"material": {"nu": 0.25}, "engine": {"overlap_warn": 0.05},
                                                 "stability": {"table": {**cfg["stability"]["table"], "n2d": 7}}}))
    assert other.Es == pytest.approx(1.0 / (2.0 * (1.0 - 0.0625))) and other.overlap_warn == 0.05
    assert other.table["n2d"] == 7 and len(S.cases("table", other)) == len(S.cases(T, other))
    row = S.case_single_grain(p_over_E=0.5, box=10.0, name="onto", settings=other)
    assert f"> {0.05:g} d" in row["outcome"]
    with pytest.raises(KeyError, match="lattice"):
        S.cases({"n2d": 1}, other)
