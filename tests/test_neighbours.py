"""Cell + Verlet lists against brute force: random gases, dense packings, grains crowded
into walls and box corners, and across rebuilds after displacements."""

import numpy as np
import pytest

from mechtemp.dem.neighbours import brute_force_pairs, build_verlet, half_starts, needs_rebuild, pairs_of


def random_config(rng, n, dim, L, polydispersity=0.1):
    pos = rng.uniform(0, L, (n, dim))
    rad = 0.5 * rng.uniform(1 - polydispersity, 1 + polydispersity, n)
    return pos, rad


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("skin", [0.0, 0.1, 0.4])
def test_verlet_equals_brute_force_random(dim, skin):
    rng = np.random.default_rng(dim * 10 + int(skin * 10))
    for n, L in [(1, 3.0), (2, 1.2), (50, 4.0), (400, 8.0 if dim == 2 else 5.0)]:
        pos, rad = random_config(rng, n, dim, L)
        off, nb = build_verlet(pos, rad, skin)
        assert pairs_of(off, nb) == brute_force_pairs(pos, rad, skin)
        # a full list: every pair twice, no self pairs
        assert len(nb) == 2 * len(brute_force_pairs(pos, rad, skin))
        assert all(i not in nb[off[i] : off[i + 1]] for i in range(n))
        # the upper half of each row (what the one-thread force kernel visits): every pair
        # exactly once, from its lower grain
        half = half_starts(off, nb)
        upper = {(i, int(j)) for i in range(n) for j in nb[half[i] : off[i + 1]]}
        assert upper == brute_force_pairs(pos, rad, skin)
        assert all((nb[off[i] : half[i]] < i).all() and (nb[half[i] : off[i + 1]] > i).all() for i in range(n))


@pytest.mark.parametrize("dim", [2, 3])
def test_verlet_near_walls_and_corners(dim):
    """Grains piled into the corners and along the faces of the box (cell-grid edges)."""
    rng = np.random.default_rng(7)
    L = 6.0
    corners = np.array(np.meshgrid(*[[0.0, L]] * dim)).reshape(dim, -1).T
    pts = [c + rng.normal(0, 0.4, (30, dim)) for c in corners]
    face = rng.uniform(0, L, (60, dim))
    face[:, 0] = rng.choice([0.0, L], 60) + rng.normal(0, 0.05, 60)
    pos = np.clip(np.vstack(pts + [face]), 0.0, L)
    rad = 0.5 * rng.uniform(0.9, 1.1, len(pos))
    for skin in (0.0, 0.3):
        off, nb = build_verlet(pos, rad, skin)
        assert pairs_of(off, nb) == brute_force_pairs(pos, rad, skin)


@pytest.mark.parametrize("dim", [2, 3])
def test_verlet_valid_until_rebuild_criterion(dim):
    """Move grains randomly; while needs_rebuild is False the old list still contains every
    touching pair; after a rebuild the list equals brute force again."""
    rng = np.random.default_rng(3)
    pos, rad = random_config(rng, 300, dim, 7.0 if dim == 2 else 4.5)
    skin = 0.3
    off, nb = build_verlet(pos, rad, skin)
    x_build = pos.copy()
    listed = pairs_of(off, nb)
    x = pos.copy()
    rebuilds = 0
    for _ in range(200):
        x += rng.normal(0, 0.01, x.shape)
        if needs_rebuild(x, x_build, skin):
            off, nb = build_verlet(x, rad, skin)
            x_build = x.copy()
            listed = pairs_of(off, nb)
            rebuilds += 1
            assert listed == brute_force_pairs(x, rad, skin)
        touching = brute_force_pairs(x, rad, 0.0)
        assert touching <= listed
    assert rebuilds >= 2


def test_sparse_huge_box_does_not_allocate_a_huge_grid():
    pos = np.array([[0.0, 0.0], [1e6, 1e6], [1e6 + 0.9, 1e6]])
    rad = np.full(3, 0.5)
    off, nb = build_verlet(pos, rad, 0.1)
    assert pairs_of(off, nb) == {(1, 2)}


def test_rows_are_sorted_so_force_sums_do_not_depend_on_build_time():
    rng = np.random.default_rng(9)
    pos, rad = random_config(rng, 500, 2, 10.0)
    off, nb = build_verlet(pos, rad, 0.4)
    for i in range(len(rad)):
        row = nb[off[i] : off[i + 1]]
        assert np.all(np.diff(row) > 0)


def test_cell_order_groups_grains_by_cell():
    from mechtemp.dem.neighbours import cell_order

    rng = np.random.default_rng(4)
    for dim in (2, 3):
        x = rng.uniform(0, 10, (500, dim))
        o = cell_order(x, cell=1.3)
        assert np.array_equal(np.sort(o), np.arange(500))
        c = np.floor((x[o] - x.min(axis=0)) / 1.3).astype(int)
        keys = [tuple(row) for row in c]
        assert keys == sorted(keys)  # cell-major (x, then y, then z) order
        assert np.array_equal(cell_order(x), o)  # deterministic


@pytest.mark.parametrize("dim", [2, 3])
def test_verlet_equals_kdtree_on_dense_and_flat_packings(dim):
    """Against scipy's k-d tree (an independent search): a dense polydisperse packing of
    thousands of grains (many cells, rows of the cell grid clipped at every face) and a box one
    cell thick (rows of one cell)."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(20 + dim)
    n = 4000 if dim == 2 else 3000
    side = (n / (1.3 if dim == 2 else 1.4)) ** (1.0 / dim)
    flat = np.full(dim, 1.0)
    flat[0] = 400.0
    for pos, rad in (random_config(rng, n, dim, side, 0.2), (rng.uniform(0, 1, (n, dim)) * flat, np.full(n, 0.5))):
        skin = 0.3
        cut = 2.0 * rad.max() + skin
        pairs = cKDTree(pos).query_pairs(cut, output_type="ndarray")
        d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
        near = pairs[d < rad[pairs[:, 0]] + rad[pairs[:, 1]] + skin]
        off, nb = build_verlet(pos, rad, skin)
        assert pairs_of(off, nb) == {(int(min(a, b)), int(max(a, b))) for a, b in near}
        assert all(np.all(np.diff(nb[off[i] : off[i + 1]]) > 0) for i in range(n))


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_band_is_every_grain_within_its_radius_plus_skin_of_a_wall(dim):
    from mechtemp.dem.forces import wall_band

    rng = np.random.default_rng(30 + dim)
    walls = np.ravel([[0.0, 12.0 + k] for k in range(dim)])
    pos = rng.uniform(0.2, 11.8, (2000, dim))
    rad = rng.uniform(0.45, 0.55, 2000)
    pos[0, 0] = rad[0] + 0.3  # exactly R + skin from the lower wall of axis 0: outside (strict)
    pos[0, 1:] = 6.0
    skin = 0.3
    h = np.minimum(pos - walls[0::2], walls[1::2] - pos).min(axis=1)
    band = wall_band(pos, rad, walls, skin)
    assert band.dtype == np.int64
    assert np.array_equal(band, np.flatnonzero(h < rad + skin))
    assert 0 not in band and 0 < len(band) < 2000


@pytest.mark.parametrize("dim", [2, 3])
def test_list_built_in_blocks_is_the_same(dim):
    """A small scratch makes the build scan blocks of 1,024 grains; the output grows past its
    first block's estimate when the first block is sparse and the rest dense."""
    rng = np.random.default_rng(40 + dim)
    n = 5000
    side = (n / 1.3) ** (1.0 / dim)
    pos, rad = random_config(rng, n, dim, side)
    pos[:1024] = rng.uniform(0, side, (1024, dim))
    pos[:1024, 0] += 3 * side  # a sparse region first in grain order
    whole = build_verlet(pos, rad, 0.3)
    blocks = build_verlet(pos, rad, 0.3, scratch=1)
    assert np.array_equal(whole[0], blocks[0]) and np.array_equal(whole[1], blocks[1])
    assert pairs_of(*blocks) == brute_force_pairs(pos, rad, 0.3)


@pytest.mark.parametrize("dim", [2, 3])
def test_periodic_verlet_equals_kdtree_with_minimum_images(dim):
    """The periodic list against scipy's periodic k-d tree (``boxsize``): the same pairs, each
    entry's image shift the minimum image, for centres spread over several images, a stretched
    cell, a grid of many cells (the stencil's rows wrapped at the faces) and one of exactly 3; in
    blocks (a small scratch) the same list."""
    from scipy.spatial import cKDTree

    from mechtemp.dem.neighbours import build_verlet_periodic

    rng = np.random.default_rng(50 + dim)
    skin = 0.3
    for n, side in ((3000 if dim == 2 else 2000, None), (60 if dim == 2 else 200, 3.05 * (1.1 + skin))):
        rad = 0.5 * rng.uniform(0.9, 1.1, n)
        L0 = np.full(dim, side or (n / (1.1 if dim == 2 else 1.3)) ** (1.0 / dim)) * rng.uniform(0.95, 1.05, dim)
        lo = rng.uniform(-2, 2, dim)
        lam = rng.uniform(0.97, 1.03, dim)
        cell = np.ravel(np.stack([lo, lo + L0], axis=1))
        s = lo + rng.uniform(-1.0, 2.0, (n, dim)) * L0  # any image
        off, nb, image = build_verlet_periodic(s, rad, skin, cell, lam)
        L = L0 * lam
        x = np.mod(s - lo, L0) * lam
        pairs = cKDTree(np.where(x >= L, 0.0, x), boxsize=L).query_pairs(2 * rad.max() + skin, output_type="ndarray")
        d = x[pairs[:, 1]] - x[pairs[:, 0]]
        d -= L * np.round(d / L)
        near = pairs[np.linalg.norm(d, axis=1) < rad[pairs[:, 0]] + rad[pairs[:, 1]] + skin]
        assert pairs_of(off, nb) == {(int(min(a, b)), int(max(a, b))) for a, b in near}
        i = np.repeat(np.arange(n), np.diff(off))
        sep = (s[nb] - s[i] - image * L0) * lam  # the entry's separation by its image
        assert np.all(np.abs(sep) <= 0.5 * L + 1e-9)
        assert np.all(np.linalg.norm(sep, axis=1) < rad[i] + rad[nb] + skin)
        assert all(np.all(np.diff(nb[off[k] : off[k + 1]]) > 0) for k in range(n))
        blocks = build_verlet_periodic(s, rad, skin, cell, lam, scratch=1)
        assert all(np.array_equal(a, b) for a, b in zip((off, nb, image), blocks))
