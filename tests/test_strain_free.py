"""The quasi-static strain-free packing (deposition step 5): pressed, unloaded by decades and
dilated, it is strain-free AND at its own jamming point, so a compaction from it is the
elastic loading of its network; the dynamic release (the old route) leaves it loose."""

import numpy as np
import pytest

from mechtemp.dem import contact as C
from mechtemp.dem import deposition as DEP
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.contact_lists import contact_list, wall_contact_list
from mechtemp.dem.deposition import PackingParams, dilate_strain_free, make_packing, undilate, unload_stages

pytestmark = pytest.mark.slow  # the strain-free routes on small packings

ES = 0.5494505494505495
UNIT = 5e-3  # 1 paper unit of 2D pressure, in E


def _params(**kw):
    return PackingParams(dim=2, n_grains=150, width=(9.0,), seed=21, law="paper2d", Es=ES, **kw)


# 3D as scenes.paper3d makes it (its deposition keys), unloaded to its lowest load, 1e-3 GPa
def _params_3d():
    return PackingParams(
        dim=3, n_grains=150, width=(4.5, 4.5), seed=22, law="paper3d", Es=ES,
        phi_start=0.2, ke_tol=1e-4, max_time=3e4, unload_pressure=5e-6,
    )  # fmt: skip


def _run_with_spy(prm):
    """The quasi-static packing and its state just before the dilation, (x, lo, hi)."""
    seen = {}

    def spy(x, rad, lo, hi, **kw):
        seen["x"] = (x.copy(), lo.copy(), hi.copy())
        return dilate_strain_free(x, rad, lo, hi, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(DEP, "dilate_strain_free", spy)
        pk = make_packing(prm)
    return pk, seen["x"]


@pytest.fixture(scope="module")
def quasistatic_run():
    return _run_with_spy(_params())


@pytest.fixture(scope="module")
def quasistatic_run_3d():
    return _run_with_spy(_params_3d())


@pytest.fixture(scope="module")
def routes(quasistatic_run):
    return {
        "quasistatic": quasistatic_run[0],
        "dynamic": make_packing(_params(strain_free="dynamic")),
    }  # the same deposit, released


def _bearing(contacts):
    """The load-bearing network: the pairs whose force is resolved (above 1e-6 f-bar, the
    unloading tolerance; a contact closed to within it, force ~1e-8 f-bar, may be counted in one
    state and not another), and their mean force."""
    keep = contacts["force"] > 1e-6 * contacts["force"].mean()
    return set(zip(contacts["i"][keep].tolist(), contacts["j"][keep].tolist())), contacts["force"][keep].mean()


def _box_area(r):
    return float(np.prod(r.box_hi - r.box_lo))


def test_unload_stages_are_decades_ending_at_the_lowest_stress():
    assert unload_stages(5e-3, 5e-7) == pytest.approx([5e-3, 5e-4, 5e-5, 5e-6, 5e-7], rel=1e-12)
    assert unload_stages(5e-3, 5e-7)[-1] == 5e-7  # exactly, not 5.000000000000001e-07
    assert unload_stages(5e-3, 2e-6) == pytest.approx([5e-3, 5e-4, 5e-5, 5e-6, 2e-6])
    assert unload_stages(1e-3, 1e-3) == [1e-3]
    with pytest.raises(ValueError, match="unload_pressure"):
        unload_stages(1e-6, 1e-3)


def test_dilation_opens_every_contact_and_only_just():
    # a compressed square lattice: every contact overlaps by the same amount
    n, R, s = 6, 0.5, 0.98
    x = np.array([[R + s * i, R + s * j] for i in range(n) for j in range(n)], float)
    rad = np.full(n * n, R)
    lo, hi = np.zeros(2), np.full(2, 2 * R + s * (n - 1) - 0.005)  # the upper walls overlap by 0.005
    x2, lo2, hi2, eps = dilate_strain_free(x, rad, lo, hi, law=C.PAPER2D, Es=ES)
    # the grain-grain overlap 0.02 over r = 0.98 sets eps (the walls' 0.005 / 0.495 is smaller)
    assert eps == pytest.approx(1.001 * max(0.02 / 0.98, 0.005 / 0.495), rel=1e-12)
    _, _, _, ov, _ = contact_list(x2, rad, C.PAPER2D, ES)
    _, _, _, wov = wall_contact_list(x2, rad, lo2, hi2, C.PAPER2D, ES)
    assert len(ov) == 0 and len(wov) == 0
    # centre distances scaled by exactly 1 + eps (a uniform dilation, no shear)
    d0 = np.linalg.norm(x[1] - x[0])
    assert np.linalg.norm(x2[1] - x2[0]) == pytest.approx((1 + eps) * d0, rel=1e-14)


def test_undilate_inverts_the_dilation_and_recloses_every_contact():
    n, R, s = 6, 0.5, 0.98
    x = np.array([[R + s * i, R + s * j] for i in range(n) for j in range(n)], float)
    rad = np.full(n * n, R)
    lo, hi = np.array([0.1, -0.2]), np.full(2, 2 * R + s * (n - 1) - 0.005)
    x2, lo2, hi2, eps = dilate_strain_free(x, rad, lo, hi, law=C.PAPER2D, Es=ES)
    x3, lo3, hi3 = undilate(x2, lo2, hi2, eps)
    assert np.max(np.abs(x3 - x)) < 1e-14 and np.max(np.abs(lo3 - lo)) < 1e-14 and np.max(np.abs(hi3 - hi)) < 1e-14
    _, _, _, ov, _ = contact_list(x3, rad, C.PAPER2D, ES)
    assert len(ov) == 2 * n * (n - 1) and np.allclose(ov, 0.02, rtol=1e-12)  # the lattice's overlaps again
    assert undilate(x, lo, hi, 0.0)[0] == pytest.approx(x, abs=0)
    with pytest.raises(ValueError, match="dilation"):
        undilate(x, lo, hi, -1e-6)


@pytest.mark.parametrize(
    "run, params, stages", [("quasistatic_run", _params, 3), ("quasistatic_run_3d", _params_3d, 2)], ids=["2d", "3d"]
)
def test_undo_dilation_starts_a_compaction_at_the_last_unloading_state(run, params, stages, request):
    """The strain-free packing compressed back by its recorded dilation is the state the
    unloading left at unload_pressure; a compaction at that stress from it only tightens the
    tolerance (grains move < 1e-5 d), and ends with the load-bearing network of the compaction
    from the strain-free packing itself.  In 3D as paper3d makes it: pressed at 0.01 GPa and
    unloaded to 1e-3 GPa, a dilation ~300x the 2D one (a 10x higher last stress, and Hertzian
    overlaps that grow as f^(2/3), not as f)."""
    pk, (x_u, _, hi_u) = request.getfixturevalue(run)
    d = pk.diagnostics
    assert d["strain_free"] == "quasistatic" and d["max_overlap"] <= 1e-9 and len(d["unload_iterations"]) == stages
    x, lo, hi = undilate(pk.positions, pk.box_lo, pk.box_hi, d["dilation"])
    assert np.max(np.abs(x - x_u)) < 1e-12 and np.max(np.abs(hi - hi_u)) < 1e-12
    cp = CompactionParams(log_every=0)
    prm = params()
    kw = dict(pressure=prm.unload_pressure, law=C.law_id(prm.law, prm.dim), Es=ES, params=cp)
    r = compact(x, pk.radii, lo, hi, **kw)
    r0 = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, **kw)
    assert r.record["converged"] and r0.record["converged"]
    assert np.max(np.abs(r.positions - x)) < 1e-5
    (s, f), (s0, f0) = _bearing(r.contacts), _bearing(r0.contacts)
    assert s == s0
    # the total contact force, not the record's f-bar, whose count includes the contacts closed
    # to round-off that one state has and the other not
    assert r.contacts["force"].sum() == pytest.approx(r0.contacts["force"].sum(), rel=1e-3)
    assert f == pytest.approx(f0, rel=1e-3)


def test_quasistatic_packing_is_strain_free_and_flat_topped(routes):
    pk = routes["quasistatic"]
    d = pk.diagnostics
    assert d["strain_free"] == "quasistatic" and d["max_overlap"] <= 1e-9 and d["n_overlaps"] == 0
    assert 0 < d["dilation"] < 1e-5  # the overlaps of the 5e-7 E stage, ~1e-6
    assert len(d["unload_iterations"]) == 3  # 5e-5, 5e-6, 5e-7 E
    # the lid was pressed onto the top: many grains touch it (to within the dilation gap)
    top = pk.box_hi[-1] - (pk.positions[:, -1] + pk.radii)
    assert np.sum(top < 1e-5) >= 4
    dyn = routes["dynamic"]
    top_dyn = dyn.box_hi[-1] - (dyn.positions[:, -1] + dyn.radii)
    assert np.sum(top < 1e-5) > np.sum(top_dyn < 1e-5)


def test_compaction_from_the_jamming_point_is_elastic(routes):
    """From the quasi-static packing the walls barely move at low load (the network is already
    closed); from the dynamic one they must first close the gaps of the loose packing."""
    cp = CompactionParams(log_every=0)
    area = {}
    for route, pk in routes.items():
        r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=1e-3 * UNIT, law=C.PAPER2D, Es=ES, params=cp)
        assert r.record["converged"]
        area[route] = _box_area(r) / float(np.prod(pk.box_hi - pk.box_lo)) - 1.0
        if route == "quasistatic":
            # every grain within 1e-3 d of its strain-free position: no rearrangement
            assert np.max(np.abs(r.positions - pk.positions)) < 1e-3
    # the box shrinks by ~ the elastic strain (p / E* ~ 1e-5) from the jamming point, by percents
    # from the loose packing
    assert -1e-4 < area["quasistatic"] < 0
    assert area["dynamic"] < -3e-3


def test_unloading_was_reversible_and_low_loads_are_cheap(routes):
    """Reloading the quasi-static packing to the press stress returns the press's own state
    (the unloading was elastic: no rearrangement), and a compaction at 1e-4 units costs a few
    times the 1-unit one, not ~100x (as from the dynamic packing)."""
    pk = routes["quasistatic"]
    cp = CompactionParams(log_every=0)
    prm = _params()
    r1 = compact(
        pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=prm.jam_pressure, law=C.PAPER2D, Es=ES, params=cp
    )
    # the press itself, from the released deposit (same seed, same route up to step 5)
    dyn = routes["dynamic"]
    r0 = compact(
        dyn.positions,
        dyn.radii,
        dyn.box_lo,
        dyn.box_hi,
        pressure=prm.jam_pressure,
        law=C.PAPER2D,
        Es=ES,
        params=CompactionParams(log_every=0, tol_force=prm.unload_tol, tol_stress=prm.unload_tol),
    )

    # the same load-bearing network: the same pairs with the same mean force
    (s1, f1), (s0, f0) = _bearing(r1.contacts), _bearing(r0.contacts)
    assert s1 == s0 and len(s1) > 200
    assert f1 == pytest.approx(f0, rel=1e-3)
    low = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=1e-4 * UNIT, law=C.PAPER2D, Es=ES, params=cp)
    assert low.record["converged"]
    assert low.record["iterations"] < 10 * r1.record["iterations"]


def test_bad_route_is_refused():
    with pytest.raises(ValueError, match="strain_free"):
        make_packing(
            PackingParams(dim=2, n_grains=20, width=(4.0,), seed=1, law="paper2d", Es=ES, strain_free="gentle")
        )


# ------------------------------------------------------------------ the flat top (top_cut)
def test_top_cut_sizes_the_extra_grains_by_depth():
    from mechtemp.dem.deposition import PHI_SETTLED, top_cut_grains

    assert top_cut_grains(_params()) == 0
    # 3 d over a 9 d wide container at phi 0.84, mean disk area pi/4 (1 + w^2/3)
    n = top_cut_grains(_params(top_cut=3.0))
    assert n == round(3.0 * 9.0 * PHI_SETTLED[2] / (np.pi / 4 * (1 + 0.1**2 / 3)))
    assert top_cut_grains(_params(top_cut=6.0)) == pytest.approx(2 * n, abs=1)  # linear in the depth
    with pytest.raises(ValueError, match="top_cut"):
        top_cut_grains(_params(top_cut=-1.0))


def test_cut_top_keeps_the_lowest_grains_and_is_a_similarity():
    from mechtemp.dem.deposition import cut_top

    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 10.0, (200, 2))
    rad = rng.uniform(0.45, 0.55, 200)
    xk, rk, s, top = cut_top(x, rad, 150)
    tops = x[:, 1] + rad
    kept = np.sort(np.argsort(tops)[:150])
    removed = np.setdiff1d(np.arange(200), kept)
    assert len(rk) == 150 and 2 * rk.mean() == pytest.approx(1.0, rel=1e-14)  # length unit: mean diameter
    assert tops[kept].max() <= tops[removed].min()  # a flat cut: every kept top below every removed one
    np.testing.assert_allclose(xk, s * x[kept], rtol=1e-15)  # order kept, a pure scaling:
    np.testing.assert_allclose(rk, s * rad[kept], rtol=1e-15)  # overlaps and gaps keep their sign
    assert top == pytest.approx(s * tops[kept].max(), rel=1e-15)


def test_cut_packing_has_n_grains_of_mean_diameter_one(routes):
    pk = make_packing(_params(top_cut=2.0))
    d = pk.diagnostics
    assert pk.positions.shape == (150, 2) and 2 * pk.radii.mean() == pytest.approx(1.0, rel=1e-12)
    assert d["top_cut_grains"] > 0 and d["top_cut_depth"] > 0 and d["max_overlap"] <= 1e-9
    assert d["top_cut_scale"] == pytest.approx(1.0, abs=0.01)  # the cut grains are a fair sample of sizes
    # no cut: the deposit of the default protocol, bit for bit
    same = make_packing(_params(top_cut=0.0))
    np.testing.assert_array_equal(same.positions, routes["quasistatic"].positions)
