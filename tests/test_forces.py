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
    chunked,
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
        out.append(chunked(base, target, 16))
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


def test_cross_pairs_scratch_indexes_every_cross_pair_once_in_balanced_parts():
    """``xoff`` gives each row's cross pairs their own rows of ``xbuf`` (none shared, none
    left out), and the parts of the pass that fills it cover every row, each holding the
    cross pairs of about 1 / parts of the total (within one row's share); one chunk: none."""
    rng = np.random.default_rng(6)
    x, rad, _ = jammed_gas(rng, 3000, 3)
    x, rad = x[cell_order(x)], rad[cell_order(x)]
    off, nb = build_verlet(x, rad, 0.3)
    base = verlet_list(off, nb, x, 0.3, threads=1)
    assert base.xoff[-1] == 0 and base.xbuf.shape == (0, 8)
    nl = chunked(base, 6, 16)
    count = off[1:] - nl.cross
    assert np.array_equal(np.diff(nl.xoff), count) and nl.xbuf.shape == (count.sum(), 8)
    assert count.sum() > 0 and np.all(count[nl.chunks[-2] :] == 0)  # the last chunk crosses nowhere
    parts = nl.xparts
    assert parts[0] == 0 and parts[-1] == len(rad) and np.all(np.diff(parts) >= 0)
    per_part = np.diff(nl.xoff[parts])
    assert len(per_part) == len(nl.chunks) - 1
    assert np.abs(per_part - count.sum() / len(per_part)).max() <= count.max()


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


def numpy_extremes(x, rad, walls):
    """Plain-NumPy reference of overlap_extremes: every pair i < j in row order, the first
    maximum and the first collapsed contact; walls in the order grain, axis, lower/upper."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * rad.max(), output_type="ndarray")
    i, j = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].T  # row order
    r = np.linalg.norm(x[j] - x[i], axis=1)
    i, j, r = i[r < rad[i] + rad[j]], j[r < rad[i] + rad[j]], r[r < rad[i] + rad[j]]
    ov = rad[i] + rad[j] - r
    out = dict(pair_overlap=0.0, pair_i=-1, pair_j=-1, collapsed_i=-1, collapsed_j=-1, collapsed_r=-1.0)
    if ov.max() > 0:
        k = int(np.argmax(ov))
        out.update(pair_overlap=ov[k], pair_i=i[k], pair_j=j[k])
    bad = np.nonzero(r <= np.maximum(rad[i], rad[j]))[0]
    if len(bad):
        out.update(collapsed_i=i[bad[0]], collapsed_j=j[bad[0]], collapsed_r=r[bad[0]])
    h = np.stack([x - walls[0::2], walls[1::2] - x], axis=2).reshape(len(x), -1)  # grain, (axis, lo/hi)
    wov = rad[:, None] - h
    k = int(np.argmax(wov))
    out.update(wall_overlap=max(wov.flat[k], 0.0), wall_grain=k // h.shape[1] if wov.flat[k] > 0 else -1)
    out.update(wall=k % h.shape[1] if wov.flat[k] > 0 else -1)
    beyond = np.nonzero((h <= 0).ravel())[0]
    out.update(
        beyond_grain=beyond[0] // h.shape[1] if len(beyond) else -1,
        beyond_wall=beyond[0] % h.shape[1] if len(beyond) else -1,
    )
    return out


def test_overlap_extremes_in_parallel_blocks_name_the_first_extreme_in_row_order():
    """A square lattice of 25,600 disks (four blocks of rows) with planted extremes: two equal
    largest overlaps, two collapsed pairs, two equal wall overlaps and two grains beyond a
    wall, each pair in different blocks.  On 1 and 2 threads the check names the first of
    each in row order, as a plain-NumPy pass over the pairs does."""
    from mechtemp.dem.forces import EXTREMES, EXTREMES_BLOCK, overlap_extremes

    side = 160
    g = np.arange(side, dtype=float)
    x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)[:, ::-1].copy()  # row-major in y
    rad = np.full(len(x), 0.45)
    first, later = 3 * side + 40, 150 * side + 40  # grains in block 0 and block 2 or later
    assert first // EXTREMES_BLOCK < later // EXTREMES_BLOCK
    for a in (first, later):
        rad[a] = rad[a + 1] = 0.8  # overlap 0.6 with the next grain along x: the largest, a tie
        rad[a + 5] = 1.0  # the centres of its four neighbours lie on it: collapsed
    walls = np.array([-0.2, side - 0.8, -0.5, side - 0.5])
    x[first - 40, 0] = x[later - 40, 0] = -0.3  # centres beyond the x-lo wall (the largest wall overlap)
    expected = numpy_extremes(x, rad, walls)
    off, nb = build_verlet(x, rad, 0.0)
    box = walls_box(walls, np.zeros(4))
    before = numba.get_num_threads()
    got = {}
    try:
        for th in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(th)
            out = np.empty(len(EXTREMES))
            overlap_extremes(x, np.zeros_like(x), rad, off, nb, C.PAPER2D, box, out)
            got[th] = dict(zip(EXTREMES, out))
    finally:
        numba.set_num_threads(before)
    assert (expected["pair_i"], expected["collapsed_i"], expected["collapsed_j"]) == (
        first,
        first + 5 - side,
        first + 5,
    )
    assert expected["wall_grain"] == expected["beyond_grain"] == first - 40
    for th, o in got.items():
        for key, val in expected.items():
            assert o[key] == pytest.approx(val, rel=1e-14, abs=0), (th, key)


def test_overlap_extremes_in_a_periodic_cell_follow_the_minimum_image():
    """The same lattice in a periodic cell of 160 x 160: the largest overlap is planted
    across the cell's x face (grains in columns 159 and 0 of one row) and tied in a later
    block; the check names the seam's pair, at its minimum-image distance, on 1 and 2 threads,
    as scipy's periodic KD-tree does."""
    from scipy.spatial import cKDTree

    from mechtemp.dem.forces import EXTREMES, EXTREMES_BLOCK, PERIODIC, Box, overlap_extremes
    from mechtemp.dem.neighbours import build_verlet_periodic

    side = 160
    g = np.arange(side, dtype=float) + 0.5
    x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)[:, ::-1].copy()
    rad = np.full(len(x), 0.45)
    seam, later = 3 * side, 150 * side + 40
    assert seam // EXTREMES_BLOCK < later // EXTREMES_BLOCK
    rad[seam] = rad[seam + side - 1] = 0.8  # columns 0 and 159 of row 3: neighbours across the face
    rad[later] = rad[later + 1] = 0.8
    cell = np.array([0.0, side, 0.0, side])
    pairs = cKDTree(x, boxsize=side).query_pairs(1.7, output_type="ndarray")
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    r = np.linalg.norm(d - side * np.round(d / side), axis=1)
    ov = rad[pairs[:, 0]] + rad[pairs[:, 1]] - r
    best = np.sort(pairs[ov == ov.max()], axis=1)
    first = tuple(best[np.lexsort((best[:, 1], best[:, 0]))][0])
    assert first == (seam, seam + side - 1)
    off, nb, image = build_verlet_periodic(x, rad, 0.0, cell)
    box = Box(PERIODIC, cell, np.zeros(4), np.ones(2), image)
    before = numba.get_num_threads()
    try:
        for th in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(th)
            out = np.empty(len(EXTREMES))
            overlap_extremes(x, np.zeros_like(x), rad, off, nb, C.PAPER2D, box, out)
            o = dict(zip(EXTREMES, out))
            assert (o["pair_i"], o["pair_j"]) == first, th
            assert o["pair_overlap"] == pytest.approx(ov.max(), rel=1e-14)
            assert o["collapsed_i"] == -1 and o["wall_grain"] == -1 and o["wall_overlap"] == 0.0
    finally:
        numba.set_num_threads(before)
