"""Stiff and extreme cases (mechtemp.studies.stability): each gives a correct answer or a clear error,
never a silent NaN/inf or a hang.  Small sizes; the full table is rule `stability`.  Every case's
parameters are the config's (stability block, engine, scenes), read through Settings."""

import logging

import numpy as np
import pytest
from conftest import ROOT, base_config, copy_workflow, dry_run, merged_config

from mechtemp.config import ConfigError, config_errors
from mechtemp.dem import contact as C
from mechtemp.dem.minimize import DivergenceError, FireParams, Problem, UnstableStepError, relax
from mechtemp.studies import stability as S

pytestmark = pytest.mark.slow  # the stiff and extreme cases through the engine

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
SETTINGS = S.default_settings()  # from config/config.yaml
ES = SETTINGS.Es
CASE = SETTINGS.study  # each case's parameters (config stability block)
PACK = CASE["packings"]
# the test sizes (the table's are config stability.table)
T = {"n2d": 40, "w2d": 6.0, "n3d": 40, "w3d": 3.0, "lattice": 4, "max_iter": 1_000_000}
PK2 = dict(n=T["n2d"], width=T["w2d"], seed=PACK["seed"], max_iter=T["max_iter"])
PK3 = dict(n=T["n3d"], width=T["w3d"], seed=PACK["seed"], max_iter=T["max_iter"])
DT = {k: CASE["dt_safety"][k] for k in ("n_grains", "pressure", "max_iter")}


def _ok(row):
    assert row["ok"], row
    return row


def _pressure(dim, which):
    """The scene's lowest / highest pressure (paper units) over E."""
    p = SETTINGS.scene(dim)["pressures"]
    return (min(p) if which == "lowest" else max(p)) * SETTINGS.unit(dim)


# ------------------------------------------------------------------ loads
@pytest.mark.parametrize("factor", [1.0, 1.0 / PACK["below_lowest"]])
def test_lowest_loads_converge_with_monotone_sampled_enthalpy(factor):
    row = _ok(S.case_packing_load("low", 2, factor * _pressure(2, "lowest"), **PK2))
    assert row["outcome"] == "converged"
    assert row["residual"] < SETTINGS.tol_force and row["stress_error"] < SETTINGS.tol_stress
    assert row["enthalpy_monotone"]
    assert row["max_overlap_over_d"] < 1e-4


@pytest.mark.parametrize("factor", [1.0, PACK["above_highest"]])
@pytest.mark.parametrize("dim", [2, 3])
def test_highest_loads_converge_and_warn_naming_the_contact(dim, factor, caplog):
    with caplog.at_level(logging.WARNING, logger="mechtemp.dem.minimize"):
        row = _ok(S.case_packing_load("high", dim, factor * _pressure(dim, "highest"), **(PK2 if dim == 2 else PK3)))
    assert row["max_overlap_over_d"] > SETTINGS.overlap_warn
    assert "warning: overlap" in row["outcome"] and row["max_overlap_contact"] in row["outcome"]
    assert any("largest overlap" in r.message and "exceeds" in r.message for r in caplog.records)
    assert row["max_overlap_over_d"] < 0.5  # no collapsed contact (that would be a DivergenceError)


def test_compaction_record_carries_the_largest_overlap():
    from mechtemp.dem.compaction import compact

    pk = S.packing(2, T["n2d"], T["w2d"], SETTINGS.scene(2)["polydispersity"], PACK["seed"])
    r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=1e-3, law=C.PAPER2D, Es=ES)
    ov = np.concatenate([r.contacts["overlap"], r.wall_contacts["overlap"]]).max()
    assert r.record["max_overlap_over_d"] == pytest.approx(ov / (2 * r.radii.mean()), rel=1e-9)
    assert r.record["max_overlap_contact"] and r.record["overlap_warning"] is False


@pytest.mark.parametrize("poly", [0.0, PACK["high_polydispersity"]])
def test_monodisperse_and_very_polydisperse_packings_converge(poly):
    _ok(S.case_packing_load("poly", 2, PACK["mid_pressure_2d"] * SETTINGS.unit(2), polydispersity=poly, **PK2))


# ------------------------------------------------------------------ few grains
def test_single_grain_converges_to_the_analytic_box():
    """Regression: with no grain-grain contact f-bar = 0 and the residual test never passed,
    so N = 1 ran to max_iter.  Now the residual falls back to the mean wall-contact force."""
    quick = {**CASE["single_grain"], "max_iter": 5000}
    row = _ok(S.case_single_grain(**quick))
    assert row["iterations"] < 5000
    _ok(S.case_single_grain(dim=3, law=C.HERTZ3D, **quick))


def test_wall_pressed_onto_one_grain_finds_its_root_and_warns():
    row = _ok(S.case_single_grain(**CASE["wall_onto_grain"], name="onto"))
    assert "grain 0 - wall" in row["outcome"]


@pytest.mark.parametrize("n", CASE["few_grains"]["n_grains"])
def test_two_and_three_grains(n):
    _ok(S.case_few_grains(n, pressure=CASE["few_grains"]["pressure"], max_iter=CASE["few_grains"]["max_iter"]))


# ------------------------------------------------------------------ bad starts
@pytest.mark.parametrize("dim", [2, 3])
def test_thirty_percent_initial_overlap_relaxes(dim):
    _ok(S.case_initial_overlap(dim, n_side=3, **CASE["initial_overlap"]))


@pytest.mark.parametrize("across", [False, True])
def test_grain_outside_or_across_a_wall_is_refused_by_name(across):
    row = _ok(S.case_grain_outside_box(across=across))
    assert "grain 2" in row["outcome"]


def test_grain_touching_a_wall_with_centre_inside_is_accepted():
    Problem(
        ref=np.array([[0.3, 0.6]]),
        rad=np.array([0.5]),
        wall_ref=np.array([0, 1.2, 0, 1.2]),
        law=C.PAPER2D,
        Es=ES,
        pressure=1e-3,
    )


def test_coincident_grains_are_refused_at_the_start():
    """r = 0 has no contact normal: NaN forces.  relax refuses before iteration 0."""
    prob = Problem(
        ref=np.array([[1.0, 1.0], [1.0, 1.0]]),
        rad=np.full(2, 0.5),
        wall_ref=np.array([0, 2.0, 0, 2.0]),
        law=C.PAPER2D,
        Es=ES,
        pressure=1e-3,
    )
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
    dt = CASE["dt_safety"]
    row = _ok(S.case_dt_safety(dt["far_above"], mutate=True, dt_start=dt["far_dt_start"], **DT))
    assert "DivergenceError" in row["outcome"] and "iteration" in row["outcome"]
    # milder violations are pulled back by FIRE's own dt control: converged, finite
    row = _ok(S.case_dt_safety(dt["slightly_above"], mutate=True, **DT))
    assert row["outcome"] == "converged"
    # and at the door they are refused
    assert "UnstableStepError" in _ok(S.case_dt_safety(dt["slightly_above"], **DT))["outcome"]


# ------------------------------------------------------------------ stiffness, precision
def test_stiffness_ratio_above_1e6_converges_with_exact_stiff_forces():
    row = _ok(S.case_stiffness_ratio(**CASE["stiffness_ratio"]))
    assert row["stiffness_ratio"] > 10.0 ** (CASE["stiffness_ratio"]["decades"] / 2)
    assert row["chain_b_error"] < 0.2  # the soft chain stays at its analytic state to the float floor


def test_soft_contacts_below_the_residual_resolution_are_reported_not_hidden():
    row = _ok(S.case_stiffness_ratio(jitter_soft=True, **CASE["stiffness_ratio"]))
    # converged by its criterion, but the soft chain's forces are set only to tol_force x f-bar
    assert row["chain_b_error"] > 1.0


def test_precision_floor_split_converges_where_absolute_positions_cannot():
    row = _ok(S.case_precision_floor(n=3, **CASE["precision_floor"]))
    assert row["residual"] < SETTINGS.tol_force and row["stress_error"] < SETTINGS.tol_stress
    # absolute positions at the same state miss the tolerances by more than a decade
    assert row["absolute_residual"] > 10 * SETTINGS.tol_force or row["absolute_stress_error"] > SETTINGS.tol_stress


# ------------------------------------------------------------------ theory
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kappa", CASE["maxent_kappas"])
def test_maxent_extreme_kappa(kappa, dim):
    _ok(S.case_maxent(kappa, dim))


@pytest.mark.parametrize(
    "name", ["empty bins", "one contact", "all forces equal", "no forces", "zero mean force (0/0)"]
)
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
    cfg = base_config()
    assert ES == pytest.approx(1.0 / (2.0 * (1.0 - cfg["material"]["nu"] ** 2)))
    assert SETTINGS.unit(2) == cfg["pressure_unit_2d"]
    assert SETTINGS.unit(3) == pytest.approx(1 / cfg["material"]["E_GPa"], rel=1e-15)
    e = cfg["engine"]
    assert (SETTINGS.tol_force, SETTINGS.tol_stress, SETTINGS.skin, SETTINGS.history_every, SETTINGS.overlap_warn) == (
        e["tol_force"],
        e["tol_stress"],
        e["skin"],
        e["history_every"],
        e["overlap_warn"],
    )
    assert SETTINGS.deposition == cfg["deposition"] and SETTINGS.study == cfg["stability"]
    assert (SETTINGS.x_max, SETTINGS.n_bins) == (cfg["histogram"]["x_max"], cfg["histogram"]["n_bins"])
    assert list(SETTINGS.kappa_bounds) == cfg["fit"]["kappa_bounds"]
    assert (SETTINGS.weighting, SETTINGS.n_gl, SETTINGS.n_quad_3d) == (
        cfg["fit"]["weighting"],
        cfg["fit"]["n_gl"],
        cfg["theory"]["n_quad_3d"],
    )
    for dim in (2, 3):
        scene = cfg["scenes"][PACK[f"scene_{dim}d"]]
        assert SETTINGS.scene(dim) == {k: scene[k] for k in ("law", "polydispersity", "pressures")}
        prm = SETTINGS.packing_params(dim, 10, 3.0, 0.1, 7)
        assert prm.phi_start == cfg["deposition"][f"phi_start_{dim}d"] and prm.law == scene["law"]
        assert prm.gravity == cfg["deposition"]["gravity"] and prm.strain_free == cfg["deposition"]["strain_free"]
    other = S.Settings.from_config(
        merged_config({"material": {"nu": 0.25}, "engine": {"overlap_warn": 0.05}, "stability": {"table": {"n2d": 7}}})
    )
    assert other.Es == pytest.approx(1.0 / (2.0 * (1.0 - 0.0625))) and other.overlap_warn == 0.05
    assert other.study["table"]["n2d"] == 7 and len(S.cases("table", other)) == len(S.cases(T, other))
    row = S.case_single_grain(**CASE["wall_onto_grain"], name="onto", settings=other)
    assert f"> {0.05:g} d" in row["outcome"]
    with pytest.raises(KeyError, match="lattice"):
        S.cases({"n2d": 1}, other)
    assert S.Settings(**SETTINGS.as_dict()) == SETTINGS  # the rule's params carry them whole


def test_the_case_list_follows_the_config():
    """Loads from the named scene's pressures, case parameters from the stability block."""
    cfg = merged_config(
        {
            "scenes": {"paper3d": {"pressures": [0.002, 5.0]}},
            "stability": {
                "packings": {"above_highest": 2.0},
                "precision_floor": {"offset": 50.0},
                "few_grains": {"n_grains": [2, 3, 4]},
                "maxent_kappas": [1e-3],
            },
        }
    )
    keys = [k for k, _ in S.cases(T, S.Settings.from_config(cfg))]
    assert {"load 2x highest 3D", "N=4", "maxent 0.001 2D"} <= set(keys) and "load 3x highest 3D" not in keys
    rows = S.run_all(T, {"load lowest 3D", "precision floor"}, config=cfg)
    assert list(rows["case"]) == ["lowest load 2e-3 GPa", "precision floor: 50 d, overlaps 1e-09 d"]
    assert rows["pressure"].iloc[0] == pytest.approx(0.002 / cfg["material"]["E_GPa"], rel=1e-15)
    assert rows["ok"].all()


def test_looser_engine_tolerance_reaches_the_cases():
    """engine.tol_force of the config is the cases' FIRE tolerance (no copy of its value)."""
    few = CASE["few_grains"]
    loose = S.Settings.from_config(merged_config({"engine": {"tol_force": 1e-4, "tol_stress": 1e-3}}))
    tight, rough = (
        S.case_few_grains(2, pressure=few["pressure"], max_iter=few["max_iter"], settings=s) for s in (SETTINGS, loose)
    )
    assert rough["iterations"] < tight["iterations"] and SETTINGS.tol_force < rough["residual"] < 1e-4


# ------------------------------------------------------------------ config of the study
BAD = [
    ({"stability": {"bogus": 1}}, "stability: Additional properties are not allowed ('bogus'"),
    ({"stability": {"precision_floor": {"offest": 3.0}}}, "stability.precision_floor: Additional properties"),
    ({"stability": {"stiffness_ratio": {"decades": 1.5}}}, "stability.stiffness_ratio.decades: 1.5 is not of type"),
    ({"stability": {"dt_safety": {"slightly_above": 1.5}}}, "stability.dt_safety.slightly_above: 1.5 is less than"),
    ({"stability": {"packings": {"below_lowest": 0.5}}}, "stability.packings.below_lowest: 0.5 is less than or equal"),
    ({"stability": {"few_grains": {"n_grains": [1]}}}, "stability.few_grains.n_grains.0: 1 is less than the minimum"),
    ({"stability": {"initial_overlap": {"overlap": 1.2}}}, "stability.initial_overlap.overlap: 1.2 is greater"),
    ({"stability": {"packings": {"scene_2d": "nosuch"}}}, "stability.packings.scene_2d: scene 'nosuch' is not defined"),
    ({"stability": {"packings": {"scene_3d": "paper2d"}}}, "stability.packings.scene_3d: scene 'paper2d' is 2D"),
]


@pytest.mark.parametrize("override,message", BAD)
def test_bad_stability_value_is_named_by_the_config_check(override, message):
    errors = config_errors(merged_config(override), SCHEMA)
    assert any(message in e for e in errors), errors


def test_schema_defaults_are_the_shipped_block():
    """A config without a stability block runs the same study (the schema fills it in)."""
    import yaml

    def defaults(node):
        if node.get("type") == "object" and "properties" in node:
            return {k: defaults(v) for k, v in node["properties"].items()}
        return node["default"]

    schema = yaml.safe_load(SCHEMA.read_text())
    assert defaults(schema["properties"]["stability"]) == base_config()["stability"]


@pytest.mark.parametrize(
    "override",
    [{"stability": {"packings": {"scene_2d": "nosuch"}}}, {"stability": {"packings": {"scene_2d": "paper3d"}}}],
)
def test_packing_scene_must_exist_with_its_dimension(override):
    with pytest.raises(ConfigError, match="stability.packings.scene_2d: scene"):
        S.Settings.from_config(merged_config(override))


def test_snakemake_names_a_bad_packing_scene_before_any_job(tmp_path):
    wf = copy_workflow(tmp_path / "wf")
    r, _ = dry_run(wf, ["stability"])
    assert r.returncode == 0 and "stability        1" in r.stdout, r.stdout + r.stderr
    r, _ = dry_run(wf, ["stability"], override={"stability": {"packings": {"scene_3d": "smoke2d"}}})
    assert r.returncode != 0
    assert "stability.packings.scene_3d: scene 'smoke2d' is 2D; name a 3D scene" in r.stdout + r.stderr
    assert not (wf / "results").exists()
