"""The periodic boundary: closed-form crystals, equilibrium by an independent recomputation,
translation invariance, grains across the cell's faces, the kernels' agreement, refusals."""

import numpy as np
import pytest
from scipy.spatial import cKDTree
from test_forces import assert_same_outputs, chunkings, kernel_outputs

from mechtemp.dem import contact as C
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.deposition import PackingParams, make_packing
from mechtemp.dem.forces import PERIODIC, Box, compute_forces, quantise
from mechtemp.dem.gather import forces_gather
from mechtemp.dem.minimize import Minimiser, Problem
from mechtemp.dem.neighbours import build_verlet_periodic, cell_order
from mechtemp.dem.states import periodic_crystal

ES = 0.5494505494505495
LAWS = [(2, C.PAPER2D), (2, C.LINEAR2D), (3, C.PAPER3D), (3, C.HERTZ3D)]
TIGHT = CompactionParams(tol_force=1e-11, tol_stress=1e-11)


@pytest.mark.parametrize("dim,law", LAWS)
@pytest.mark.parametrize("p", [1e-5, 1e-2])
def test_periodic_crystal_under_pressure_matches_closed_form(dim, law, p):
    """Triangular (2D) and FCC (3D) crystals: every contact force, the cell and the stress in
    closed form (:func:`mechtemp.dem.states.periodic_crystal`) to 1e-10."""
    x, hi, f, s = periodic_crystal(dim, 4 if dim == 2 else 2, law, p, ES)
    r = compact(
        x, np.full(len(x), 0.5), np.zeros(dim), hi, pressure=p, law=law, Es=ES, params=TIGHT, boundary="periodic"
    )
    assert r.record["converged"] and r.record["boundary"] == "periodic"
    z = 6 if dim == 2 else 12
    assert len(r.contacts["force"]) == z * len(x) // 2
    np.testing.assert_allclose(r.contacts["force"], f, rtol=1e-10)
    np.testing.assert_allclose(r.box_hi - r.box_lo, hi * s, rtol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(r.contacts["branch"], axis=1), s, rtol=1e-10)
    sigma = r.wall_load / r.wall_area
    np.testing.assert_allclose(sigma, p, rtol=1e-10)
    assert len(r.wall_contacts["grain"]) == 0
    assert np.all((r.positions >= r.box_lo) & (r.positions < r.box_hi))


def independent_forces(x, rad, lo, hi, law):
    """Net contact force on every grain and the Love-Weber stress, by a cKDTree over the
    periodic cell and the laws' scalar forms: no kernel, list or image of the engine."""
    L = hi - lo
    xs = np.mod(x - lo, L)
    pairs = cKDTree(xs, boxsize=L).query_pairs(2 * rad.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = xs[j] - xs[i]
    d -= L * np.round(d / L)
    r = np.linalg.norm(d, axis=1)
    touch = r < rad[i] + rad[j]
    i, j, d, r = i[touch], j[touch], d[touch], r[touch]
    f = np.array([C.pair_force_energy(law, r[k], rad[i[k]], rad[j[k]], ES)[0] for k in range(len(r))])
    net = np.zeros_like(x)
    np.add.at(net, i, -(f / r)[:, None] * d)
    np.add.at(net, j, (f / r)[:, None] * d)
    sigma = np.einsum("m,mk,ml->kl", f / r, d, d) / np.prod(L)
    return net, f, sigma


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def periodic_packing(request):
    dim = request.param
    kw = dict(polydispersity=0.1, phi_start=0.35) if dim == 2 else dict(polydispersity=0.0, phi_start=0.2)
    law = "paper2d" if dim == 2 else "paper3d"
    pk = make_packing(PackingParams(dim=dim, n_grains=150, law=law, seed=21, Es=ES, boundary="periodic", **kw))
    return pk, C.LAWS[law]


def test_periodic_packing_is_strain_free_jammed_and_deterministic(periodic_packing):
    pk, law = periodic_packing
    dim = pk.positions.shape[1]
    assert pk.boundary == "periodic" and pk.diagnostics["strain_free"] == "quasistatic"
    assert pk.diagnostics["max_overlap"] == 0.0 and pk.diagnostics["dilation"] > 0
    assert 2 * pk.radii.mean() == pytest.approx(1.0, abs=1e-12)
    phi = pk.packing_fraction
    assert (0.80 < phi < 0.87) if dim == 2 else (0.60 < phi < 0.66)  # random close packing
    kw = dict(polydispersity=0.1, phi_start=0.35) if dim == 2 else dict(polydispersity=0.0, phi_start=0.2)
    name = "paper2d" if dim == 2 else "paper3d"
    again = make_packing(PackingParams(dim=dim, n_grains=150, law=name, seed=21, Es=ES, boundary="periodic", **kw))
    assert np.array_equal(again.positions, pk.positions) and np.array_equal(again.box_hi, pk.box_hi)


@pytest.mark.parametrize("p", [5e-6, 5e-3])
def test_random_periodic_packing_is_a_static_equilibrium_by_recomputation(periodic_packing, p):
    pk, law = periodic_packing
    prm = CompactionParams()
    r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=p, law=law, Es=ES, boundary="periodic")
    assert r.record["converged"]
    net, f, sigma = independent_forces(r.positions, r.radii, r.box_lo, r.box_hi, law)
    assert len(f) == len(r.contacts["force"])
    fbar = f.mean()
    assert np.abs(net).max() <= 1e-8 * fbar
    np.testing.assert_allclose(np.diag(sigma), p, rtol=prm.tol_stress)
    assert np.abs(sigma - np.diag(np.diag(sigma))).max() < 0.2 * p  # shear is free, but small
    np.testing.assert_allclose(np.sort(f), np.sort(r.contacts["force"]), rtol=1e-12)


def test_shifting_every_grain_changes_no_force(periodic_packing):
    """A rigid translation (wrapped into the cell) leaves every force and the virial as they were
    (positions, cell and shift on the engine's 2^-40 d grid, so that only the translation differs)."""
    pk, law = periodic_packing
    dim = pk.positions.shape[1]
    walls = quantise(np.ravel(np.stack([pk.box_lo, pk.box_hi], axis=1)))
    L = walls[1::2] - walls[0::2]
    x = quantise(pk.positions * (1 - 2e-3))  # compressed: every contact closed
    evs = []
    for shift in (np.zeros(dim), quantise(np.array([0.37, 0.61, 0.13])[:dim] * L)):
        xs = np.mod(x + shift - walls[0::2], L) + walls[0::2]
        prob = Problem(ref=xs, rad=pk.radii, wall_ref=walls, law=law, Es=ES, pressure=1e-3, boundary="periodic")
        m = Minimiser(prob)
        ev = m.evaluate(np.zeros(len(pk.radii) * dim + 2 * dim))
        evs.append((ev.force[: len(pk.radii) * dim].copy(), ev.wall_load.copy(), ev.mean_force))
    scale = evs[0][2]
    assert scale > 0
    assert np.abs(evs[0][0] - evs[1][0]).max() < 1e-12 * scale
    np.testing.assert_allclose(evs[0][1], evs[1][1], rtol=1e-12)


def test_grains_cross_the_faces_while_minimising(periodic_packing):
    """The same packing translated by half a cell (many grains now straddle the faces) relaxes
    to the same contact network and forces, and grains that left the reference cell come back
    wrapped into it."""
    pk, law = periodic_packing
    L = pk.box_hi - pk.box_lo
    p = 5e-4
    a = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=p, law=law, Es=ES, boundary="periodic")
    shifted = np.mod(pk.positions + 0.5 * L - pk.box_lo, L) + pk.box_lo
    b = compact(shifted, pk.radii, pk.box_lo, pk.box_hi, pressure=p, law=law, Es=ES, boundary="periodic")
    assert a.record["converged"] and b.record["converged"]
    pa = set(zip(a.contacts["i"].tolist(), a.contacts["j"].tolist()))
    pb = set(zip(b.contacts["i"].tolist(), b.contacts["j"].tolist()))
    assert pa == pb
    fbar = a.contacts["force"].mean()
    fa = dict(zip(zip(a.contacts["i"].tolist(), a.contacts["j"].tolist()), a.contacts["force"]))
    fb = dict(zip(zip(b.contacts["i"].tolist(), b.contacts["j"].tolist()), b.contacts["force"]))
    assert max(abs(fa[k] - fb[k]) for k in pa) < 1e-7 * fbar
    for r in (a, b):
        assert np.all((r.positions >= r.box_lo) & (r.positions < r.box_hi))
        raw = r.positions[r.contacts["j"]] - r.positions[r.contacts["i"]]
        assert (np.abs(raw) > 0.5 * (r.box_hi - r.box_lo)).any()  # contacts across the faces


@pytest.mark.parametrize("dim,law", LAWS)
@pytest.mark.parametrize("mode", [0, 3])
def test_periodic_scatter_and_gather_agree_bit_for_bit(dim, law, mode):
    rng = np.random.default_rng(7 + dim + mode)
    n = 300
    L0 = np.full(dim, (n * (0.95 if dim == 2 else 0.7)) ** (1 / dim))
    x = rng.uniform(0, L0, (n, dim))
    rad = 0.5 * rng.uniform(0.9, 1.1, n)
    ref = quantise(x + rng.uniform(-0.05, 0.05, x.shape))
    disp = x - ref
    cell = quantise(np.ravel(np.stack([np.zeros(dim), L0], axis=1)))
    lam = np.full(dim, 0.97)
    order = cell_order(x)
    x, rad, ref, disp = x[order], rad[order], ref[order], disp[order]
    off, nb, image = build_verlet_periodic(ref + disp, rad, 0.3, cell, lam)
    box = Box(PERIODIC, cell, np.zeros(2 * dim), lam, image)
    nls = chunkings(off, nb, ref + disp, image)
    assert max(len(nl.chunks) - 1 for nl in nls) >= 2
    reference = kernel_outputs(forces_gather, ref, disp, rad, nls[0], law, box, mode)
    for nl in nls:
        got = kernel_outputs(compute_forces, ref, disp, rad, nl, law, box, mode)
        assert_same_outputs(reference, got, mode, len(nl.chunks) - 1)
    out = [reference]
    # Newton's third law: no net force; the virial is the Love-Weber sum
    assert np.abs(out[0][0].sum(axis=0)).max() < 1e-12 * out[0][2].sum()
    assert (out[0][5][:, 1::2] > 0).any() and np.all(out[0][5][:, 0::2] == 0)


def test_positions_spread_over_too_many_cells_are_refused():
    """The image shifts are int8 cell counts: a list over positions spread across more than
    100 reference cells is refused, naming the remedy, not built with wrapped-around counts."""
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 10, (50, 2))
    cell = np.array([0.0, 10.0, 0.0, 10.0])
    build_verlet_periodic(x + [900.0, 0.0], np.full(50, 0.5), 0.3, cell)  # 90 cells away, not spread: fine
    with pytest.raises(ValueError, match="spread over .* cells .* wrap them into the cell"):
        build_verlet_periodic(np.vstack([x, [[1500.0, 5.0]]]), np.full(51, 0.5), 0.3, cell)


def test_periodic_cell_too_small_is_refused():
    x = np.array([[0.5, 0.5], [1.5, 0.5]])
    with pytest.raises(ValueError, match="periodic cell too small"):
        Problem(
            ref=x, rad=np.full(2, 0.5), wall_ref=np.array([0, 2.5, 0, 2.5]), law=C.PAPER2D, Es=ES, boundary="periodic"
        )
    with pytest.raises(ValueError, match="boundary must be one of"):
        Problem(ref=x, rad=np.full(2, 0.5), wall_ref=np.array([0, 9, 0, 9.0]), law=C.PAPER2D, Es=ES, boundary="torus")
