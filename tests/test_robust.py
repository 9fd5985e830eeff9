"""Nothing meaningless gets through: results that look fine but mean nothing are refused.

The door (mechtemp.config, through `snakemake -n` in tests/test_bad_input.py) refuses values
and combinations that would make a result meaningless; here, the engine's and the fits' own
checks (the Python API), the deposition's at-rest test, and the checks of input files against
the config that claims them.
"""

import numpy as np
import pytest

from mechtemp.dem import settling
from mechtemp.dem.deposition import PackingParams, make_packing


# ------------------------------------------------------------------ the deposit fell and settled
def test_a_deposit_is_not_at_rest_before_it_can_have_fallen():
    """With a small time step the first 500-step block ends at rest in kinetic energy (the grains
    start at rest) after a few tau: the fall goes on until the minimum fall time, so a max_time
    shorter than that fails, naming the fall time, instead of writing the squeezed gas."""
    prm = PackingParams(n_grains=80, width=(6.0,), seed=5, dt_safety=0.01, strain_free="dynamic")
    vol = 80 * settling.mean_grain_volume(2, prm.polydispersity)
    t_min = settling.min_fall_time(vol, 6.0, 2, phi_start=prm.phi_start, gravity=prm.gravity, drag=prm.drag)
    assert 400 < t_min < 700
    with pytest.raises(RuntimeError, match="minimum fall time"):
        make_packing(PackingParams(**{**prm.__dict__, "max_time": 0.5 * t_min}))


def test_the_fall_bounds():
    # 300 disks in 15 d at phi 0.35: the gas is 44.9 d high, the settled column at most 22.4 d
    vol = 300 * np.pi / 4
    assert settling.settled_height_max(vol, 15.0, 2) == pytest.approx(vol / (0.7 * 15))
    t = settling.min_fall_time(vol, 15.0, 2, phi_start=0.35, gravity=1e-4, drag=1e-3)
    assert t == pytest.approx(np.sqrt(2 * (vol / (0.35 * 15) - vol / (0.7 * 15)) / 1e-4))
    assert settling.min_fall_time(vol, 15.0, 2, phi_start=0.35, gravity=1e-4, drag=10.0) > 1e6  # drag-limited


# ------------------------------------------------------------------ fits that cannot inform kappa
from mechtemp.analysis import fit as F  # noqa: E402
from mechtemp.analysis.summary import kappa_fit_table  # noqa: E402

EDGES = np.linspace(0.0, 6.0, 31)


def _sample(n=3000, kappa=0.5, seed=1):
    return F.sample_model(kappa, 2, n, np.random.default_rng(seed))


def test_bounds_that_pin_kappa_fail_the_fit_job():
    x = _sample()
    sets = [{"packing": "a", "pressure": 1.0, "forces": x, "n_grains": 300}]
    with pytest.raises(ValueError, match=r"fit.kappa_bounds \[0.0001, 0.001\]"):
        kappa_fit_table(sets, 2, EDGES, {"kappa_bounds": [1e-4, 1e-3], "n_boot": 0}, 10.0)
    table = kappa_fit_table(sets, 2, EDGES, {"n_boot": 0}, 10.0)
    assert not table["kappa_mle_at_bound"].any() and 0.3 < table["kappa_mle"].iloc[0] < 0.8


@pytest.mark.parametrize(
    "call, arg",
    [
        (lambda x: F.fit_mle(x, 2, bounds=(0.0, 1.0)), "bounds"),
        (lambda x: F.fit_mle(x, 2, bounds=(1.0, float("inf"))), "bounds"),
        (lambda x: F.fit_mle(x, 4), "dim"),
        (lambda x: F.fit_lsq(-np.ones(30), EDGES, 30, 2), "counts"),
        (lambda x: F.fit_lsq(np.ones(30), EDGES[::-1], 30, 2), "edges"),
        (lambda x: F.fit_lsq(np.ones(30), EDGES[:20], 30, 2), "edges"),
        (lambda x: F.fit_lsq(np.ones(30), EDGES, 0, 2), "n_total"),
        (lambda x: F.fit_lsq(np.ones(30), EDGES, 30, 2, n_gl=0), "n_gl"),
        (lambda x: F.fit_lsq(np.array([0, 5, 0]), np.array([0.0, 1, 2, 3]), 5, 2), "counts"),
        (lambda x: F.fit_lsq(np.array([10, 5]), np.array([0.0, 3, 6]), 15, 2), "counts"),
        (lambda x: F.fit_kappa([x], 2, EDGES, ci_level=1.5), "ci_level"),
        (lambda x: F.fit_kappa([x], 2, EDGES, n_boot=1), "n_boot"),
        (lambda x: F.fit_kappa([x], 2, EDGES, n_boot=-1), "n_boot"),
        (lambda x: F.fit_kappa([], 2, EDGES, n_boot=0), "force_sets"),
        (lambda x: F.fit_kappa(x, 2, EDGES, n_boot=0), "force_sets"),
    ],
)
def test_fit_functions_refuse_bad_arguments_by_name(call, arg):
    with pytest.raises(ValueError, match=arg):
        call(_sample(500))


def test_fit_functions_refuse_wrong_types_by_name():
    with pytest.raises(TypeError, match="n_boot"):
        F.fit_kappa([_sample(500)], 2, EDGES, n_boot=2.5)
    with pytest.raises(TypeError, match="n_gl"):
        F.fit_lsq(np.ones(30), EDGES, 30, 2, n_gl=8.0)
    assert F.min_boot(0.95) == 40 and F.min_boot(0.9) == 20 and F.min_boot(0.99) == 200


# ------------------------------------------------------------------ the engine's arguments
from mechtemp.dem.compaction import CompactionParams, compact  # noqa: E402
from mechtemp.dem.contact import HERTZ3D, PAPER2D, PAPER3D, check_law, law_id  # noqa: E402
from mechtemp.dem.states import jammed_gas  # noqa: E402

ES = 0.5494505494505495


@pytest.fixture(scope="module")
def gas2d():
    pos, rad, walls = jammed_gas(np.random.default_rng(1), 60, 2)
    return pos, rad, walls[0::2], walls[1::2]


@pytest.mark.parametrize("law, dim", [(PAPER3D, 2), (HERTZ3D, 2), (PAPER2D, 3), (99, 2), (-1, 2), ("hertz2d", 2)])
def test_check_law_refuses_a_law_of_the_other_dimension_or_none(law, dim):
    with pytest.raises(ValueError, match=r"\(law\)"):
        check_law(law, dim)


def test_check_law_names_the_law_and_types():
    assert check_law("paper3d", 3) == PAPER3D == check_law(PAPER3D, 3) == law_id("paper3d", 3)
    with pytest.raises(TypeError, match="law"):
        check_law(2.0, 3)
    with pytest.raises(ValueError, match="dim"):
        check_law(PAPER2D, 1)


@pytest.mark.parametrize("law", [PAPER3D, HERTZ3D, 99, -1])
def test_compact_refuses_a_law_that_does_not_fit_its_positions(gas2d, law):
    with pytest.raises(ValueError, match="law"):
        compact(*gas2d, pressure=5e-4, law=law, Es=ES)


def test_compact_refuses_a_2d_law_on_3d_positions():
    pos, rad, walls = jammed_gas(np.random.default_rng(2), 40, 3)
    with pytest.raises(ValueError, match="law"):
        compact(pos, rad, walls[0::2], walls[1::2], pressure=5e-4, law=PAPER2D, Es=ES)


def _args(gas2d, **change):
    pos, rad, lo, hi = gas2d
    kw = dict(positions=pos, radii=rad, box_lo=lo, box_hi=hi, pressure=5e-4, law=PAPER2D, Es=ES)
    kw.update(change)
    return kw


@pytest.mark.parametrize(
    "change, arg, exc",
    [
        (lambda g: {"positions": g[0][:, 0]}, "positions", ValueError),  # 1-D
        (lambda g: {"positions": np.hstack([g[0], g[0]])}, "positions", ValueError),  # 4 columns
        (
            lambda g: {"positions": np.where(np.arange(g[0].size).reshape(g[0].shape) == 3, np.nan, g[0])},
            "positions",
            ValueError,
        ),
        (lambda g: {"radii": g[1][:-1]}, "radii", ValueError),
        (lambda g: {"radii": -g[1]}, "radii", ValueError),
        (lambda g: {"box_lo": 0.0}, "box_lo", ValueError),  # a scalar box
        (lambda g: {"box_hi": g[2]}, "box_hi", ValueError),  # no volume
        (lambda g: {"Es": 0.0}, "Es", ValueError),
        (lambda g: {"Es": -1.0}, "Es", ValueError),
        (lambda g: {"Es": float("nan")}, "Es", ValueError),
        (lambda g: {"pressure": True}, "pressure", TypeError),
        (lambda g: {"pressure": float("inf")}, "pressure", ValueError),
        (lambda g: {"pressure": "1e-3"}, "pressure", TypeError),
        (lambda g: {"params": CompactionParams(skin=-0.1)}, "skin", ValueError),
        (lambda g: {"params": CompactionParams(history_every=0)}, "history_every", ValueError),
        (lambda g: {"params": CompactionParams(checkpoint_every=0)}, "checkpoint_every", ValueError),
        (lambda g: {"params": CompactionParams(max_iter=2.5)}, "max_iter", TypeError),
        (lambda g: {"params": CompactionParams(tol_force=0.0)}, "tol_force", ValueError),
        (lambda g: {"params": CompactionParams(tol_stress=2.0)}, "tol_stress", ValueError),
    ],
)
def test_compact_refuses_bad_arguments_by_name(gas2d, change, arg, exc):
    with pytest.raises(exc, match=arg):
        compact(**_args(gas2d, **change(gas2d)))


def test_a_checkpoint_holding_nan_is_discarded_not_fatal(gas2d, tmp_path, caplog):
    ck = tmp_path / "ck.npz"
    prm = CompactionParams(max_iter=300, history_every=100, log_every=0, checkpoint_every=10**6)
    cut = compact(**_args(gas2d, params=prm), checkpoint=ck)
    assert cut.record["reason"] == "max_iter" and ck.exists()
    with np.load(ck) as z:
        data = {k: z[k] for k in z.files}
    data["q"] = data["q"].copy()
    data["q"][0] = np.nan
    np.savez(ck, **data)
    full = compact(**_args(gas2d, params=CompactionParams(history_every=100, log_every=0)), checkpoint=ck)
    assert full.record["converged"] and full.record["resumed_from_iteration"] == 0
    assert f"checkpoint {ck} holds a non-finite minimiser state (damaged); discarded" in caplog.text


# ------------------------------------------------------------------ input files against their config
from conftest import base_config, copy_workflow, run_snakemake  # noqa: E402

from mechtemp.config import check_input_file, input_file_difference, scene_packing  # noqa: E402
from mechtemp.core import io, provenance  # noqa: E402
from mechtemp.dem.deposition import Packing, draw_radii, packing_dataset  # noqa: E402


def _packing_file(cfg, scene="smoke2d", packing="a", *, dim=2, law="paper2d", scale=1.0, **spec_change):
    spec = {**scene_packing(cfg, scene, packing), **spec_change}
    rng = np.random.default_rng(0)
    n = spec["n_grains"]
    rad = scale * draw_radii(n, spec["polydispersity"], rng)
    pos = rng.uniform(1, 10, (n, dim))
    pk = Packing(pos, rad, np.zeros(dim), np.full(dim, 15.0), {})
    ds = packing_dataset(pk, law=law, Es=ES)
    ds.attrs.update(provenance.provenance_attrs(spec, [], title="test", extra={"seed": spec["seed"]}))
    return ds


@pytest.fixture(scope="module")
def cfg():
    from mechtemp.config import _with_defaults

    return _with_defaults(base_config(), __import__("yaml").safe_load(open(SCHEMA)))


SCHEMA = __import__("pathlib").Path(__file__).resolve().parents[1] / "workflow/schemas/config.schema.yaml"


@pytest.mark.parametrize(
    "make, says",
    [
        (
            lambda c: _packing_file(c, seed=12),
            "it was deposited with seed 12, but scenes.smoke2d.packings.a.seed is 11",
        ),
        (lambda c: _packing_file(c, scale=0.5), "its mean grain diameter is 0.5 d"),
        (
            lambda c: _packing_file(c, n_grains=299),
            "it holds 299 grains, but scenes.smoke2d.packings.a.n_grains is 300",
        ),
        (lambda c: _packing_file(c, dim=3, law="paper3d"), "its grains are 3D, but scenes.smoke2d.dim is 2"),
        (lambda c: _packing_file(c, law="paper3d"), "its contact law 'paper3d' does not fit its 2D grains"),
        (
            lambda c: _packing_file(c, law="linear2d"),
            "its contact law is 'linear2d', but scenes.smoke2d.law is 'paper2d'",
        ),
        (
            lambda c: _packing_file(c, polydispersity=0.3),
            "its polydispersity is 0.3, but scenes.smoke2d.polydispersity is 0.1",
        ),
    ],
)
def test_a_packing_file_of_another_config_is_named_with_its_first_difference(cfg, make, says):
    ds = make(cfg)
    assert says in input_file_difference(ds, cfg, "smoke2d", "a")
    with pytest.raises(ValueError, match="results/x.nc is not the packing smoke2d/a of this config"):
        check_input_file("results/x.nc", ds, cfg, "smoke2d", "a")


def test_a_packing_file_of_this_config_passes(cfg):
    assert input_file_difference(_packing_file(cfg), cfg, "smoke2d", "a") is None
    ds = _packing_file(cfg)
    ds.attrs["pressure"] = 1.0
    assert "compacted at pressure 1" in input_file_difference(ds, cfg, "smoke2d", "a", pressure=10.0)


@pytest.mark.slow
def test_a_foreign_packing_file_fails_the_compaction_job_naming_it(tmp_path, cfg):
    """A packing deposited with seed 12 put where smoke2d's packing `a` (seed 11) belongs: the
    compaction job fails naming the file and the seed, and writes no compaction."""
    wf = copy_workflow(tmp_path / "wf")
    target = wf / "results/smoke2d/packings/a.nc"
    target.parent.mkdir(parents=True)
    io.write_netcdf(_packing_file(cfg, seed=12), target, {})
    r, _ = run_snakemake(wf, ["results/smoke2d/compactions/a/p1.nc"], "-j1", timeout=600)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert (
        "results/smoke2d/packings/a.nc is not the packing smoke2d/a of this config: it was deposited with seed 12"
        in out
    ), out[-3000:]
    assert not (wf / "results/smoke2d/compactions/a/p1.nc").exists()


# ------------------------------------------------------------------ every job its own log and benchmark
@pytest.mark.slow
def test_two_jobs_never_share_a_log_or_benchmark(tmp_path):
    """Scene x_y with packing z and scene x with packing y_z: each packing and compaction job
    has its own log and benchmark file (a separator no name can hold)."""
    import re

    import yaml

    base = yaml.safe_load((ROOT / "config/config.yaml").read_text())["scenes"]["smoke2d"]
    scenes = {
        "x_y": {**base, "pressures": [1.0], "packings": {"z": dict(base["packings"]["a"])}},
        "x": {**base, "pressures": [1.0], "packings": {"y_z": dict(base["packings"]["a"])}},
    }
    wf = copy_workflow(tmp_path / "wf")
    targets = ["results/x_y/compactions/z/p1.nc", "results/x/compactions/y_z/p1.nc"]
    r, _ = run_snakemake(wf, targets, "-n", "--nolock", override={"scenes": scenes}, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    logs = re.findall(r"^\s*log: (\S+)", out, re.M)
    benches = re.findall(r"^\s*benchmark: (\S+)", out, re.M)
    assert len(logs) == 4 and len(set(logs)) == 4, logs
    assert len(benches) in (0, 4) and len(set(benches)) == len(benches), benches


def test_log_and_benchmark_paths_separate_their_wildcards():
    """Statically, in every rule: two wildcards in a log or benchmark path are separated by a
    character that no wildcard value (names [A-Za-z0-9_], pressure labels) holds, or a '/'."""
    import re

    for smk in (ROOT / "workflow/rules").glob("*.smk"):
        text = smk.read_text()
        for m in re.finditer(r'^\s+(?:log|benchmark):\s*\n\s+"([^"]+)"', text, re.M):
            path = m.group(1)
            for sep in re.findall(r"\}([^{]*)\{", path):
                assert re.search(r"[^A-Za-z0-9_.]", sep), (smk.name, path)


ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "change, arg, exc",
    [
        ({"n_grains": 300.0}, "n_grains", TypeError),
        ({"seed": -1}, "seed", ValueError),
        ({"width": (0.0,)}, "width", ValueError),
        ({"gravity": 0.0}, "gravity", ValueError),
        ({"dt_safety": float("nan")}, "dt_safety", ValueError),
        ({"restitution": 1.0}, "restitution", ValueError),
        ({"law": "paper3d"}, "law", ValueError),
    ],
)
def test_make_packing_refuses_bad_parameters_by_name(change, arg, exc):
    with pytest.raises(exc, match=arg):
        make_packing(PackingParams(**{"n_grains": 80, "width": (6.0,), **change}))
