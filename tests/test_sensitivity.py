"""The kappa sensitivity budget (mechtemp.studies.sensitivity, workflow/rules/sensitivity.smk) at tiny
size: 2 packings of 60 disks at 1e-3 and 10 units.  A factor's rows are reproducible from the
seeds; the analysis factors reuse the base packings and compactions; the interval is the
packing-to-packing t-interval; a bad factor or level is refused at the door naming its key;
the rule family runs end to end through Snakemake and writes the table and the figure."""

import copy
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import ROOT, copy_workflow, dry_run, run_snakemake
from scipy import stats

from mechtemp.config import config_errors, load_config
from mechtemp.studies import sensitivity as S
from mechtemp.studies import sensitivity_budget as SB

pytestmark = pytest.mark.slow  # the sensitivity study on small packings

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"
TIMING = ["packing_s", "compaction_s", "new_packing_s", "new_compaction_s", "new_packings", "new_compactions"]


def tiny_config() -> dict:
    """The shipped config with a 2D-only, 2-packing, 60-disk study of four factors."""
    cfg = load_config()
    s = cfg["sensitivity"]
    s["n_packings"] = 2
    s["loads"] = [1.0e-3, 10.0]
    s["systems"] = {"2d": {"scene": "paper2d", "n_grains": 60, "width": [6.0], "first_seed": 16001}}
    s["factors"] = {
        "rattlers": {"2d": ["in", "out"]},
        "weighting": {"2d": ["poisson", "log"]},
        "fit_range": {"2d": [3.0, 6.0]},
        "estimator": {"2d": ["mle", "lsq"]},
    }
    return cfg


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """The base packings' cache and the rows of one analysis factor."""
    cache = tmp_path_factory.mktemp("sensitivity") / "cache"
    rows, per = S.run_factor(S.study_config(tiny_config(), 2, "rattlers"), cache)
    return cache, rows, per


def test_the_shipped_config_is_valid_and_names_every_factor():
    cfg = load_config()
    assert config_errors(cfg, SCHEMA) == []
    schema = yaml.safe_load(SCHEMA.read_text())
    assert set(schema["properties"]["sensitivity"]["properties"]["factors"]["properties"]) == set(S.FACTORS)
    assert set(cfg["sensitivity"]["factors"]) == set(S.FACTORS)


def test_a_system_may_set_its_own_number_of_packings():
    cfg = tiny_config()
    assert S.study_config(cfg, 2, "rattlers")["n_packings"] == 2  # the study-wide default
    cfg["sensitivity"]["systems"]["2d"]["n_packings"] = 5
    assert config_errors(cfg, SCHEMA) == []
    assert S.study_config(cfg, 2, "rattlers")["n_packings"] == 5
    cfg["sensitivity"]["systems"]["2d"]["n_packings"] = 1  # no t-interval from one packing
    assert any("n_packings" in e for e in config_errors(cfg, SCHEMA))


def test_a_system_sets_its_base_route_and_top_cut_over_its_scene():
    """The shipped 3D system keeps the dynamic release as its base while paper3d makes its packings
    by the quasi-static route; without the system's keys the base is the scene's protocol."""
    cfg = load_config()
    sysd = cfg["sensitivity"]["systems"]["3d"]
    scene = {**cfg["deposition"], **cfg["scenes"][sysd["scene"]].get("deposition", {})}
    assert scene["strain_free"] == "quasistatic" and sysd["strain_free"] == "dynamic"
    assert S.base_deposition(cfg, sysd)["strain_free"] == "dynamic"
    bare = {k: v for k, v in sysd.items() if k not in S.SYSTEM_DEPOSITION}
    assert S.base_deposition(cfg, bare) == scene
    two = cfg["sensitivity"]["systems"]["2d"]
    assert S.base_deposition(cfg, two)["top_cut"] == two["top_cut"] != cfg["scenes"]["paper2d"]["deposition"]["top_cut"]
    cfg["sensitivity"]["systems"]["3d"]["strain_free"] = "gentle"
    assert any("strain_free" in e for e in config_errors(cfg, SCHEMA))


def test_rows_are_reproducible_from_the_seeds(base, tmp_path):
    cache, rows, _ = base
    assert rows["new_packings"].iloc[0] == 2 and rows["new_compactions"].iloc[0] == 4
    again, _ = S.run_factor(S.study_config(tiny_config(), 2, "rattlers"), tmp_path / "fresh")  # new depositions
    assert again["new_packings"].iloc[0] == 2
    pd.testing.assert_frame_equal(rows.drop(columns=TIMING), again.drop(columns=TIMING))
    assert sorted(p.name for p in (cache / "2d/packings").glob("*.nc")) == sorted(
        p.name for p in (tmp_path / "fresh/2d/packings").glob("*.nc")
    )  # same keys


def test_analysis_factors_reuse_the_base_packings(base, monkeypatch):
    cache, rows, _ = base
    import mechtemp.dem.compaction
    import mechtemp.dem.deposition

    def refuse(*a, **k):
        raise AssertionError("an analysis factor made a new packing or compaction")

    monkeypatch.setattr(mechtemp.dem.deposition, "make_packing", refuse)
    monkeypatch.setattr(mechtemp.dem.compaction, "compact", refuse)
    for factor in ("weighting", "fit_range", "estimator"):
        r, per = S.run_factor(S.study_config(tiny_config(), 2, factor), cache)
        assert (r["new_packings"] == 0).all() and (r["new_compactions"] == 0).all(), factor
        assert (
            np.isfinite(r["kappa"]).all() and (r["estimator"] == ("lsq" if factor != "estimator" else r["level"])).all()
        )
    # the base level of every analysis factor is the same base compactions: same Z, phi, MLE
    base_rows = rows[rows["is_base"]].set_index("load")
    assert np.allclose(r[r["level"] == "mle"].set_index("load")["kappa"], base_rows["kappa"], rtol=0, atol=0)
    assert np.allclose(r.groupby("load")["Z"].first(), base_rows["Z"], rtol=0, atol=0)


def test_the_interval_is_the_packing_to_packing_t_interval(base):
    _, rows, per = base
    for r in rows.itertuples():
        v = per[(per["level"] == r.level) & (per["load"] == r.load)].sort_values("seed")
        n = len(v)
        assert n == r.n_packings == 2
        half = stats.t.ppf(0.975, n - 1) * v["kappa"].std(ddof=1) / np.sqrt(n)
        assert r.kappa == pytest.approx(v["kappa"].mean(), rel=1e-12)
        assert (r.kappa_lo, r.kappa_hi) == pytest.approx(
            (v["kappa"].mean() - half, v["kappa"].mean() + half), rel=1e-12
        )
        ref = per[(per["level"] == "in") & (per["load"] == r.load)].sort_values("seed")
        d = v["kappa"].to_numpy() - ref["kappa"].to_numpy()  # paired by seed
        dh = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n) if np.any(d) else 0.0
        assert r.delta_kappa == pytest.approx(d.mean(), abs=1e-14)
        assert r.delta_kappa_hi - r.delta_kappa == pytest.approx(dh, abs=1e-14)
    # a mean over packings, not a pooled fit: the per-packing MLE of the base level
    m, lo, hi = S.t_interval([1.0, 2.0, 4.0])
    assert (lo, hi) == pytest.approx(
        (
            7 / 3 - stats.t.ppf(0.975, 2) * np.std([1, 2, 4], ddof=1) / np.sqrt(3),
            7 / 3 + stats.t.ppf(0.975, 2) * np.std([1, 2, 4], ddof=1) / np.sqrt(3),
        )
    )


@pytest.mark.parametrize(
    "change, key",
    [
        (lambda s: s["factors"].update(nonsense={"2d": [1]}), "sensitivity.factors: Additional properties"),
        (lambda s: s["factors"].update(weighting={"2d": ["poisson", "cubic"]}), "sensitivity.factors.weighting.2d.1"),
        (lambda s: s["factors"].update(law={"2d": ["paper3d"]}), "sensitivity.factors.law.2d.0"),
        (lambda s: s["factors"].update(n_grains={"2d": [20, 60]}), "sensitivity.factors.n_grains.2d.0"),
        (lambda s: s.update(loads=[1e-3, 100.0]), "sensitivity.loads.1"),
        (lambda s: s.update(n_packings=1), "sensitivity.n_packings"),
        (lambda s: s["systems"]["2d"].update(scene="paper3d"), "sensitivity.systems.2d.scene"),
        (lambda s: s["factors"].update(boundary={"2d": ["walls", "open"]}), "sensitivity.factors.boundary.2d.1"),
        (lambda s: s["systems"]["2d"].update(boundary="torus"), "sensitivity.systems.2d.boundary"),
        (lambda s: s["systems"]["2d"].pop("width"), "sensitivity.systems.2d.width: missing"),
        (  # a periodic cell of 20 disks is under 6 d across
            lambda s: (
                s["systems"]["2d"].update(n_grains=20),
                s["factors"].update(boundary={"2d": ["walls", "periodic"]}),
            ),
            "sensitivity.factors.boundary.2d.1 (boundary = 'periodic').n_grains",
        ),
        (  # only a walled deposit feels the aspect, its fall and its walls
            lambda s: (s["systems"]["2d"].update(boundary="periodic"), s["factors"].update(aspect={"2d": [0.5, 1.0]})),
            "sensitivity.factors.aspect.2d: aspect changes nothing in a periodic cell",
        ),
        (  # a periodic system's walls level needs the container it is compared with
            lambda s: (
                s["systems"]["2d"].update(boundary="periodic"),
                s["systems"]["2d"].pop("width"),
                s["factors"].update(boundary={"2d": ["walls", "periodic"]}),
            ),
            "sensitivity.factors.boundary.2d.0: the walls level needs a container",
        ),
    ],
)
def test_a_bad_factor_or_level_is_refused_naming_its_key(change, key):
    cfg = copy.deepcopy(tiny_config())
    change(cfg["sensitivity"])
    errors = config_errors(cfg, SCHEMA)
    assert any(e.startswith(key) for e in errors), errors


def test_a_bad_level_stops_snakemake_before_any_job(tmp_path):
    wd = copy_workflow(tmp_path / "wf")
    r, _ = dry_run(
        wd,
        ["results/sensitivity/2d/weighting.csv"],
        override={"sensitivity": {"factors": {"weighting": {"2d": ["poisson", "cubic"]}}}},
    )
    assert r.returncode != 0
    assert "sensitivity.factors.weighting.2d.1: 'cubic' is not one of" in r.stdout + r.stderr


def test_the_rule_family_runs_end_to_end(base, tmp_path):
    cache, rows, _ = base
    wd = copy_workflow(tmp_path / "wf")
    (wd / "config/config.yaml").write_text(yaml.safe_dump(tiny_config(), sort_keys=False))
    shutil.copytree(cache, wd / "results/sensitivity/cache")  # the base packings, already made
    # one factor alone, then the pooling rule (which builds the other three)
    r, _ = run_snakemake(wd, ["results/sensitivity/2d/rattlers.csv"], "-j1", env={"NUMBA_NUM_THREADS": "1"})
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    one = pd.read_csv(wd / "results/sensitivity/2d/rattlers.csv")
    assert one["new_packings"].iloc[0] == 0
    r, _ = run_snakemake(wd, ["results/sensitivity/kappa_budget.csv"], "-j2", env={"NUMBA_NUM_THREADS": "1"})
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    out = wd / "results/sensitivity"
    for f in (
        "kappa_budget.csv",
        "kappa_budget.png",
        "kappa_budget.pdf",
        "kappa_budget.csv.json",
        "kappa_budget.png.json",
        "2d/weighting.csv.json",
        "2d/packings/weighting.csv",
    ):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    table = pd.read_csv(out / "kappa_budget.csv")
    for col in (
        "factor",
        "level",
        "dim",
        "load",
        "kappa",
        "kappa_lo",
        "kappa_hi",
        "Z",
        "fbar_over_p",
        "phi",
        "n_packings",
        "delta_kappa",
    ):
        assert col in table, col
    assert set(table["factor"]) >= {"rattlers", "weighting", "fit_range", "estimator", "diameter_shape"}
    assert table.loc[table["factor"] == "diameter_shape", "kappa"].isna().all()  # not available: no numbers
    assert "boundaries" not in set(table["factor"])  # periodic boundaries are a factor now (boundary)
    side = yaml.safe_load((out / "kappa_budget.csv.json").read_text())
    assert {"config_json", "code_version", "software_versions", "inputs_sha256"} <= set(side)
    # the paper's kappa comes from config/paper/paper_values.yaml
    paper = yaml.safe_load((ROOT / "config/paper/paper_values.yaml").read_text())["simulation"]
    assert SB.paper_kappa(paper, 2, 1e-3) == paper["2d"]["kappa_invariant"]
    assert SB.paper_kappa(paper, 2, 10.0) == paper["2d"]["kappa_highest"]
    assert np.isnan(SB.paper_kappa(paper, 2, 3.0))
    # the budget is a param of the comparison (its hash), never an input: asking for the comparison
    # does not schedule the hour-long study, even when its files are out of date
    (out / "2d/rattlers.csv").touch()
    r, _ = dry_run(wd, ["results/comparison.md"], "--forcerun", "comparison")
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert "rule comparison:" in r.stdout and "rule sensitivity_budget:" not in r.stdout


def test_size_extrapolation_recovers_the_intercept_in_one_over_n():
    n = np.array([250, 500, 1000, 2000])
    kappa = 0.3 + 50.0 / n
    rows = pd.DataFrame(
        {
            "dim": 2,
            "factor": "n_grains",
            "level": n,
            "load": 1e-3,
            "estimator": "mle",
            "kappa": kappa,
            "kappa_lo": kappa - 0.01,
            "kappa_hi": kappa + 0.01,
            "is_base": n == 1000,
            "n_packings": 10,
        }
    )
    (row,) = SB.size_extrapolation(rows)
    assert row["level"] == "inf" and row["kappa"] == pytest.approx(0.3, abs=1e-12)
    assert row["delta_kappa"] == pytest.approx(0.3 - kappa[2], abs=1e-12)
    assert row["kappa_lo"] < 0.3 < row["kappa_hi"]


# ------------------------------------------------------------------ the boundary factor
def test_the_welch_interval_is_scipys_two_sample_interval():
    """Against scipy.stats.ttest_ind(equal_var=False) and against the formula written out."""
    rng = np.random.default_rng(3)
    for na, nb, sa, sb in [(10, 10, 0.05, 0.05), (6, 10, 0.2, 0.03), (2, 7, 1.0, 0.1), (10, 3, 0.01, 0.5)]:
        a, b = rng.normal(0.3, sa, na), rng.normal(0.25, sb, nb)
        d, lo, hi = S.welch_interval(a, b)
        ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
        assert d == pytest.approx(a.mean() - b.mean(), rel=1e-12)
        assert (lo, hi) == pytest.approx((ci.low, ci.high), rel=1e-10)
        # it is not the paired interval, nor the pooled-variance one
        pooled = stats.ttest_ind(a, b, equal_var=True).confidence_interval(0.95)
        assert na == nb and sa == sb or (lo, hi) != pytest.approx((pooled.low, pooled.high), rel=1e-6)
    # by hand: a = [1, 2, 3] (var 1, n 3), b = [2, 4, 6, 8] (var 20/3, n 4)
    va, vb = 1.0 / 3, (20.0 / 3) / 4
    df = (va + vb) ** 2 / (va**2 / 2 + vb**2 / 3)
    h = stats.t.ppf(0.975, df) * np.sqrt(va + vb)
    assert S.welch_interval([1, 2, 3], [2, 4, 6, 8]) == pytest.approx((-3.0, -3.0 - h, -3.0 + h), rel=1e-12)
    assert all(np.isnan(S.welch_interval([1.0], [2.0, 3.0])[1:]))  # one value: no interval
    assert all(np.isnan(S.welch_interval([], [2.0, 3.0])))
    assert S.welch_interval([1.0, np.nan, 3.0], [2.0, 2.5]) == pytest.approx(S.welch_interval([1.0, 3.0], [2.0, 2.5]))


def boundary_config() -> dict:
    cfg = tiny_config()
    cfg["sensitivity"]["factors"] = {"boundary": {"2d": ["walls", "periodic"]}, "region": {"2d": ["all", "bulk"]}}
    return cfg


@pytest.fixture(scope="module")
def boundary_run(base):
    """The boundary factor on the tiny system (its walls level: the base packings of ``base``)."""
    cache = base[0]
    rows, per = S.run_factor(S.study_config(boundary_config(), 2, "boundary"), cache)
    return cache, rows, per


def test_the_boundary_factor_makes_periodic_packings_and_an_unpaired_interval(boundary_run):
    from mechtemp.core.io import read_netcdf

    cache, rows, per = boundary_run
    assert rows["new_packings"].iloc[0] == 2 and rows["new_compactions"].iloc[0] == 4  # the walls level is cached
    assert set(rows["boundary"]) == {"walls", "periodic"}
    assert per.groupby("level")["periodic"].all().to_dict() == {"walls": False, "periodic": True}
    # the periodic packings are periodic cells: no wall, contacts across the cell's faces (by
    # minimum image), every normal stress the load; their compactions keep the boundary
    packings = [read_netcdf(f) for f in sorted((cache / "2d/packings").glob("*.nc"))]
    cells = [pk for pk in packings if pk.attrs.get("boundary") == "periodic"]
    assert len(cells) == 2 and all(pk.attrs.get("boundary", "walls") == "walls" for pk in packings if pk not in cells)
    comps = [read_netcdf(f) for f in sorted((cache / "2d/compactions").glob("*.nc"))]
    periodic = [c for c in comps if c.attrs.get("boundary") == "periodic"]
    assert len(periodic) == 4
    for c in periodic:
        assert c["wall_grain"].size == 0 and c["wall_contact_force"].size == 0
        x, L = c["positions"].values, (c["box_hi"] - c["box_lo"]).values
        raw = x[c["contact_j"].values] - x[c["contact_i"].values]
        assert (np.abs(raw) > L / 2).any(axis=1).sum() > 0  # a contact through the cell's faces
        assert np.allclose(c["contact_branch"].values, raw - L * np.round(raw / L), atol=1e-9)
    # the difference: a two-sample Welch interval, not paired by seed; said in the row
    for r in rows.itertuples():
        assert r.interval == "welch" and "Welch" in r.note and "not paired" in r.note
        v = per[(per["level"] == r.level) & (per["load"] == r.load)]["kappa"]
        ref = per[(per["level"] == "walls") & (per["load"] == r.load)]["kappa"]
        if r.level == "walls":
            assert (r.delta_kappa, r.delta_kappa_lo, r.delta_kappa_hi) == (0.0, 0.0, 0.0)
            continue
        ci = stats.ttest_ind(v, ref, equal_var=False).confidence_interval(0.95)
        assert r.delta_kappa == pytest.approx(v.mean() - ref.mean(), abs=1e-14)
        assert (r.delta_kappa_lo, r.delta_kappa_hi) == pytest.approx((ci.low, ci.high), rel=1e-10)
        assert np.isfinite(r.kappa) and np.isfinite(r.Z) and 0.7 < r.phi < 0.95


def test_a_periodic_system_measures_the_bulk(boundary_run):
    """A system with boundary: periodic: its base packings are the boundary factor's periodic ones
    (same cache keys), and every contact is bulk (a bulk region counts them all)."""
    from mechtemp.core.io import read_netcdf

    cache, rows, per = boundary_run
    cfg = boundary_config()
    cfg["sensitivity"]["systems"]["2d"]["boundary"] = "periodic"
    cfg["sensitivity"]["factors"] = {"boundary": {"2d": ["walls", "periodic"]}, "rattlers": {"2d": ["in", "out"]}}
    assert config_errors(cfg, SCHEMA) == []
    study = S.study_config(cfg, 2, "rattlers")
    assert study["system"]["boundary"] == "periodic"
    r, _ = S.run_factor(study, cache)
    assert r["new_packings"].iloc[0] == 0 and r["new_compactions"].iloc[0] == 0  # the factor's periodic ones
    assert (r["interval"] == "paired").all() and (r["boundary"] == "periodic").all()
    for load in (1e-3, 10.0):
        mine = r[(r["level"] == "in") & (r["load"] == load)]["kappa"].iloc[0]
        theirs = rows[(rows["level"] == "periodic") & (rows["load"] == load)]["kappa"].iloc[0]
        assert mine == theirs
    c = next(
        read_netcdf(f)
        for f in sorted((cache / "2d/compactions").glob("*.nc"))
        if read_netcdf(f).attrs.get("boundary") == "periodic"
    )
    assert len(S.counted_forces(c, 2, S.Choice(region="bulk"))[0]) == c["contact_force"].size
    # a walled system's study carries no boundary key (its jobs' params are as they were)
    assert "boundary" not in S.study_config(tiny_config(), 2, "rattlers")["system"]


def test_level_packing_is_the_one_map_of_the_budget_and_the_door():
    """A packing factor's level changes the base packing as config.sensitivity.level_packing
    says (N at the same aspect: widths as N^(1/D); aspect: widths times the level; a periodic
    cell has no width), and the budget's factors build their packings from that same map."""
    from mechtemp.config.sensitivity import level_packing
    from mechtemp.studies.sensitivity import FACTORS

    s2, s3 = {"n_grains": 1000, "width": [30.0]}, {"n_grains": 1000, "width": [9.0, 9.0]}
    assert level_packing("n_grains", 4000, s2, 2) == {"n_grains": 4000, "width": (60.0,)}
    n3 = level_packing("n_grains", 8000, s3, 3)
    assert n3["n_grains"] == 8000 and np.allclose(n3["width"], (18.0, 18.0), rtol=1e-15)
    assert level_packing("aspect", 2.0, s2, 2) == {"width": (60.0,)}
    assert level_packing("boundary", "periodic", s3, 3) == {"boundary": "periodic", "width": ()}
    assert level_packing("boundary", "walls", s3, 3) == {"boundary": "walls", "width": (9.0, 9.0)}
    assert level_packing("law", "hertz3d", s3, 3) is None
    study = {"system": s2, "dim": 2}
    for name, f in FACTORS.items():
        if f.kind == "packing":
            level = {"n_grains": 2000, "aspect": 1.5, "boundary": "periodic", "strain_free": "dynamic"}.get(name, 0.3)
            assert f.choice(level, study).packing == level_packing(name, level, s2, 2), name
