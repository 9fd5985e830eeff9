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
