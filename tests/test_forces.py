"""Force assembly: numba kernel against a plain-NumPy reference, Newton's third law,
zero net force, independence of the thread count, precision of the displacement split."""

import numba
import numpy as np
import pytest
from conftest import jammed_gas

from mechtemp.dem import contact as C
from mechtemp.dem.forces import (
    ContactSums,
    ForceField,
    compute_forces,
    quantise,
    scatter_chunks,
    verlet_list,
    walls_box,
)
from mechtemp.dem.gather import forces_gather
from mechtemp.dem.neighbours import brute_force_pairs, build_verlet, cell_order, half_starts

ES = 0.55
LAWS = [(C.PAPER2D, 2), (C.LINEAR2D, 2), (C.PAPER3D, 3), (C.HERTZ3D, 3)]


def numpy_forces(x, rad, walls, law, Es=ES):
    """Plain-NumPy reference: loop-free over the brute-force pair list."""
    pairs = np.array(sorted(brute_force_pairs(x, rad, 0.0)))
    n, dim = x.shape
    F = np.zeros_like(x)
    E = 0.0
    if len(pairs):
        i, j = pairs.T
        d = x[j] - x[i]
        r = np.linalg.norm(d, axis=1)
        fw = np.array([C.pair_force_energy(law, r[k], rad[i[k]], rad[j[k]], Es) for k in range(len(r))])
        fn = (fw[:, 0] / r)[:, None] * d
        np.add.at(F, i, -fn)
        np.add.at(F, j, fn)
        E += fw[:, 1].sum()
    loads = np.zeros(2 * dim)
    for k in range(dim):
        for side, h, sgn in ((0, x[:, k] - walls[2 * k], 1.0), (1, walls[2 * k + 1] - x[:, k], -1.0)):
            fw = np.array([C.wall_force_energy(law, h[m], rad[m], Es) for m in range(n)])
            F[:, k] += sgn * fw[:, 0]
            E += fw[:, 1].sum()
            loads[2 * k + side] = fw[:, 0].sum()
    return F, E, loads


def kernel_forces(x, rad, walls, law, skin=0.3):
    off, nb = build_verlet(x, rad, skin)
    ff = ForceField(rad, law, ES, dim=x.shape[1])
    F = np.zeros_like(x)
    E, loads = ff.compute(x, np.zeros_like(x), off, nb, walls, np.zeros_like(walls), F)
    return F, E, loads, ff


@pytest.mark.parametrize("law,dim", LAWS)
def test_kernel_agrees_with_numpy_reference(law, dim):
    rng = np.random.default_rng(dim)
    x, rad, walls = jammed_gas(rng, 150, dim)
    F, E, loads, _ = kernel_forces(x, rad, walls, law)
    Fr, Er, loads_r = numpy_forces(x, rad, walls, law)
    scale = np.abs(Fr).max()
    assert np.abs(F - Fr).max() <= 1e-13 * scale
    assert E == pytest.approx(Er, rel=1e-13)
    np.testing.assert_allclose(loads, loads_r, rtol=1e-13)


@pytest.mark.parametrize("law,dim", LAWS)
def test_newton_third_law_and_zero_net_force(law, dim):
    rng = np.random.default_rng(11 + dim)
    x, rad, walls = jammed_gas(rng, 200, dim)
    far = np.ravel([[-1e3, 1e3]] * dim)  # walls out of reach: an isolated packing
    F, _, loads, ff = kernel_forces(x, rad, far, law)
    assert not loads.any()
    assert np.abs(F.sum(axis=0)).max() <= 1e-13 * ff.fsum.sum()
    # with walls the grains' net force balances the walls' reactions
    F, _, loads, ff = kernel_forces(x, rad, walls, law)
    net_wall = np.array([loads[2 * k] - loads[2 * k + 1] for k in range(dim)])
    np.testing.assert_allclose(F.sum(axis=0), net_wall, atol=1e-12 * (ff.fsum.sum() + loads.sum()))


@pytest.mark.parametrize("law,dim", LAWS)
def test_a_pair_pushes_both_grains_equally_to_the_last_bit(law, dim):
    """Two unequal grains in an otherwise empty box: the force on one is exactly the negative
    of the force on the other, its energy and stiffness split exactly in halves (the law is
    evaluated once per pair); the pair's f is counted twice at its row, grain 0 (f-bar's sums)."""
    rng = np.random.default_rng(17 + dim)
    far = np.ravel([[-1e3, 1e3]] * dim)
    for _ in range(50):
        rad = rng.uniform(0.4, 0.6, 2)
        n = rng.normal(size=dim)
        n /= np.linalg.norm(n)
        x = np.array([np.zeros(dim), (rad.sum() * (1.0 - 10.0 ** rng.uniform(-8, -2))) * n]) + rng.uniform(-5, 5, dim)
        F, E, _, ff = kernel_forces(x, rad, far, law)
        assert np.array_equal(F[0], -F[1]) and np.any(F[0] != 0.0)
        assert ff.energy[0] == ff.energy[1] and ff.ksum[0] == ff.ksum[1]
        assert (
            ff.fsum[1] == 0.0
            and ff.nc[1] == 0
            and ff.nc[0] == 2
            and ff.fsum[0] == pytest.approx(2.0 * np.linalg.norm(F[0]), rel=1e-14)
        )


@pytest.mark.parametrize("law,dim", LAWS)
def test_same_result_with_one_and_two_threads(law, dim):
    rng = np.random.default_rng(5)
    x, rad, walls = jammed_gas(rng, 500, dim)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        F1, E1, L1, _ = kernel_forces(x, rad, walls, law)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        F2, E2, L2, _ = kernel_forces(x, rad, walls, law)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(F1, F2) and E1 == E2 and np.array_equal(L1, L2)


def chunkings(off, nb, at_build, image=None):
    """The same list cut into chunks several ways (serial; 2, 5 and 13 chunks wanted)."""
    base = verlet_list(off, nb, at_build, 0.3, image, threads=1)
    out = [base]
    for target in (2, 5, 13):
        chunks, cross = scatter_chunks(base.offsets, base.neigh, base.half, target, 16)
        out.append(base._replace(chunks=chunks, cross=cross))
    return out


def assert_same_outputs(reference, got, mode, where):
    """The gather's and the scatter's outputs agree bit for bit where ``mode`` computes them;
    the scatter leaves the energy and stiffness sums it was not asked for unwritten."""
    names = ("force", "energy", "fsum", "nc", "ksum", "wall_f")
    skipped = {"energy": (mode & 1) == 0, "ksum": (mode & 2) == 0}
    for name, a, b in zip(names, reference, got):
        if skipped.get(name):
            assert np.all(np.isnan(b)), (name, where)
        else:
            assert np.array_equal(a, b), (name, where)


def kernel_outputs(kernel, ref, disp, rad, nl, law, box, mode):
    """Every output of a force kernel, from arrays filled with garbage first."""
    n, dim = ref.shape
    force = np.full((n, dim), np.nan)
    sums = ContactSums(
        np.full(n, np.nan),
        np.full(n, np.nan),
        np.full(n, -7, dtype=np.int64),
        np.full(n, np.nan),
        np.full((n, 2 * dim), np.nan),
    )
    kernel(ref, disp, rad, nl, law, ES, box, force, sums, mode)
    return (force, *sums)


@pytest.mark.parametrize("mode", [0, 1, 2, 3])
@pytest.mark.parametrize("law,dim", LAWS)
def test_chunked_scatter_and_gather_agree_bit_for_bit(law, dim, mode):
    """The scatter, serial or cut into 2-13 chunks (grains in cell order and in a random
    order), and the per-grain gather over the full list give the same bits for every output,
    on a polydisperse packing with a nonzero displacement split and grains pressed into the
    walls: the thread-count independence of the forces rests on this."""
    rng = np.random.default_rng(40 + dim + mode)
    x, rad, walls = jammed_gas(rng, 400, dim)
    for order in (cell_order(x), rng.permutation(len(rad))):
        xo, ro = x[order], rad[order]
        ref = quantise(xo + rng.uniform(-0.05, 0.05, xo.shape))
        disp = xo - ref
        box = walls_box(quantise(walls), rng.uniform(-0.02, 0.02, walls.shape))  # some grains pressed into the walls
        off, nb = build_verlet(xo, ro, 0.3)
        nls = chunkings(off, nb, xo)
        assert max(len(nl.chunks) - 1 for nl in nls) >= 2
        reference = kernel_outputs(forces_gather, ref, disp, ro, nls[0], law, box, mode)
        for nl in nls:
            got = kernel_outputs(compute_forces, ref, disp, ro, nl, law, box, mode)
            assert_same_outputs(reference, got, mode, len(nl.chunks) - 1)
        assert np.abs(reference[0]).max() > 0 and reference[3].sum() > len(rad)  # not a trivial state
        assert (reference[5] > 0).any()
        assert (mode & 1) == 0 or reference[1].sum() > 0
        assert (mode & 2) == 0 or reference[4].max() > 0


def test_scatter_chunks_reach_only_into_the_next_chunk():
    """Every pair j > i of a row in chunk c ends in chunk c or c + 1, and ``cross`` splits each
    row at the next chunk's first grain; cell order gives about the chunks asked for."""
    rng = np.random.default_rng(5)
    x, rad, _ = jammed_gas(rng, 3000, 2)
    x, rad = x[cell_order(x)], rad[cell_order(x)]
    off, nb = build_verlet(x, rad, 0.3)
    nl = verlet_list(off, nb, x, 0.3, threads=1)
    chunks, cross = scatter_chunks(nl.offsets, nl.neigh, nl.half, 8, 16)
    assert chunks[0] == 0 and chunks[-1] == len(rad) and np.all(np.diff(chunks) > 0)
    assert len(chunks) - 1 >= 6
    for c in range(len(chunks) - 1):
        nxt = chunks[c + 2] if c + 2 < len(chunks) else len(rad)
        for i in range(chunks[c], chunks[c + 1]):
            row = nb[nl.half[i] : off[i + 1]]
            assert np.all(row < nxt)
            inside = nb[nl.half[i] : cross[i]]
            assert np.all(inside < chunks[c + 1]) and np.all(nb[cross[i] : off[i + 1]] >= chunks[c + 1])
    one, _ = scatter_chunks(nl.offsets, nl.neigh, nl.half, 1, 16)
    assert list(one) == [0, len(rad)]


def test_displacement_split_resolves_tiny_overlaps_far_from_origin():
    """Two grains 150 d from the origin overlapping by 1e-9 d: with x = ref + disp the
    force is exact to ~1e-6 relative; with absolute positions it is off by ~1e-5 or worse."""
    R, delta = 0.5, 1e-9
    ref = quantise(np.array([[150.0, 150.0], [151.0, 150.0]]))
    disp = np.array([[0.0, 0.0], [-delta, 0.0]])
    rad = np.full(2, R)
    off, nb = build_verlet(ref + disp, rad, 0.3)
    ff = ForceField(rad, C.LINEAR2D, ES, walls=False, dim=2)
    F = np.zeros((2, 2))
    ff.compute(ref, disp, off, nb, np.zeros(4), np.zeros(4), F)
    exact = 0.5 * np.pi * ES * delta
    assert F[1, 0] == pytest.approx(exact, rel=1e-6)
    F_abs = np.zeros((2, 2))
    ff.compute(ref + disp, np.zeros_like(disp), off, nb, np.zeros(4), np.zeros(4), F_abs)
    assert abs(F_abs[1, 0] / exact - 1) > 1e-6  # the floor the split removes


@pytest.mark.parametrize("dim", [2, 3])
def test_damping_scatter_and_gather_agree_bit_for_bit(dim):
    """The deposition's normal dashpot: the one-thread half-list scatter adds the same bits as
    the parallel gather, on top of a nonzero force field (so the order of the sums matters),
    and conserves momentum (each pair's two terms are exact negatives)."""
    from mechtemp.dem.forces import contact_damping, contact_damping_scatter

    rng = np.random.default_rng(70 + dim)
    x, rad, _ = jammed_gas(rng, 400, dim)
    v = rng.normal(size=x.shape)
    mass = rad**dim
    off, nb = build_verlet(x, rad, 0.3)
    half = half_starts(off, nb)
    base = rng.normal(size=x.shape)
    a, b = base.copy(), base.copy()
    contact_damping(x, v, rad, mass, off, nb, 1.3, a)
    contact_damping_scatter(x, v, rad, mass, off, nb, half, 1.3, b)
    assert np.array_equal(a, b)
    assert np.abs(a - base).max() > 1e-3  # contacts were damped
    np.testing.assert_allclose((a - base).sum(axis=0), 0.0, atol=1e-12)
