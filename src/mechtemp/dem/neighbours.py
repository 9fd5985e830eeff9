"""Neighbour search: a cell list feeding a full Verlet list with a skin.

The Verlet list holds, for every grain i, all grains j != i with
``|x_i - x_j| < R_i + R_j + skin`` in CSR form (``offsets`` of length N+1, ``neighbours``
of length offsets[N]).  It is a *full* list (each pair appears twice) so that the force
kernel can gather per grain without write races: the result does not depend on the
number of threads.  Building it costs O(N) through the cell list; it stays valid until
two grains may have approached by more than the skin, i.e. until twice the largest
displacement since the build exceeds the skin (:func:`needs_rebuild`).

The build (:func:`build_verlet`; periodic, :func:`build_verlet_periodic`): the grains are sorted
into cells of side >= 2 max(R) + skin; a grain's 3^D cells are visited as 3^(D-1) rows of three
consecutive cells, each row one contiguous range of a cell-ordered copy of the positions and
radii (wrapped at a periodic face: two ranges); one distance pass writes each grain's row into
room for its cells' members, without a branch on the distance, in blocks of grains whose
scratch stays near :data:`BUILD_SCRATCH` entries; the rows are then sorted and packed into CSR.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _cell_grid(pos, cell_size):
    n, dim = pos.shape
    lo = np.empty(dim)
    ncell = np.empty(dim, dtype=np.int64)
    for k in range(dim):
        mn = pos[0, k]
        mx = pos[0, k]
        for i in range(n):
            mn = min(mn, pos[i, k])
            mx = max(mx, pos[i, k])
        lo[k] = mn
        ncell[k] = max(1, int((mx - mn) / cell_size))
    return lo, ncell


@njit(parallel=True, cache=True)
def _cell_of(pos, lo, ncell, cell_size):
    n, dim = pos.shape
    cell = np.empty(n, dtype=np.int64)
    for i in prange(n):
        c = 0
        stride = 1
        for k in range(dim):
            ck = int((pos[i, k] - lo[k]) / cell_size)
            ck = min(max(ck, 0), ncell[k] - 1)
            c += ck * stride
            stride *= ncell[k]
        cell[i] = c
    return cell


@njit(cache=True)
def _sort_into_cells(cell, ncells):
    """Stable counting sort: members of cell c are order[start[c]:start[c+1]], ascending."""
    n = cell.shape[0]
    start = np.zeros(ncells + 1, dtype=np.int64)
    for i in range(n):
        start[cell[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return start, order


@njit(parallel=True, cache=True)
def _in_cell_order(pos, rad, order):
    """Positions and radii gathered into the cell sort's order: a cell's members, and a row
    of cells, are then contiguous in memory for the scan."""
    n, dim = pos.shape
    spos = np.empty((n, dim))
    srad = np.empty(n)
    for m in prange(n):
        j = order[m]
        srad[m] = rad[j]
        for k in range(dim):
            spos[m, k] = pos[j, k]
    return spos, srad


@njit(cache=True, inline="always")
def _cell_coords(c, n0, n1):
    return c % n0, (c // n0) % n1, c // (n0 * n1)


BUILD_SCRATCH = 1 << 21  # entries of the list build's scratch (16 MB): grains per block ~ this / their cells' members


@njit(cache=True, inline="always")
def _span(c, nc, wrap, part):
    """Part 0 or 1 of the cells c - 1 .. c + 1 along an axis of ``nc`` cells, as a range
    [lo, hi] of consecutive cells: clipped at the grid's faces, or (``wrap``, nc >= 3) split in
    two where it crosses the periodic face (part 1 empty, hi < lo, when it does not)."""
    if not wrap:
        return (max(c - 1, 0), min(c + 1, nc - 1)) if part == 0 else (0, -1)
    if c == 0:
        return (0, 1) if part == 0 else (nc - 1, nc - 1)
    if c == nc - 1:
        return (nc - 2, nc - 1) if part == 0 else (0, 0)
    return (c - 1, c + 1) if part == 0 else (0, -1)


@njit(parallel=True, cache=True)
def _candidates(cell, start, ncell, dim, wrap):
    """Members of the 3^D cells around each grain's (itself included): a bound on its row."""
    n = cell.shape[0]
    n0 = ncell[0]
    n1 = ncell[1] if dim > 1 else 1
    n2 = ncell[2] if dim > 2 else 1
    bound = np.empty(n, dtype=np.int64)
    for i in prange(n):
        c0, c1, c2 = _cell_coords(cell[i], n0, n1)
        t = 0
        for p2 in range(2 if dim > 2 else 1):
            lo2, hi2 = _span(c2, n2, wrap and dim > 2, p2)
            for k2 in range(lo2, hi2 + 1):
                for p1 in range(2 if dim > 1 else 1):
                    lo1, hi1 = _span(c1, n1, wrap and dim > 1, p1)
                    for k1 in range(lo1, hi1 + 1):
                        row = (k2 * n1 + k1) * n0
                        for p0 in range(2):
                            lo0, hi0 = _span(c0, n0, wrap, p0)
                            if hi0 >= lo0:
                                t += start[row + hi0 + 1] - start[row + lo0]
        bound[i] = t
    return bound


@njit(cache=True, inline="always")
def _sort_row(rows, images, a, w):
    """Sort ``rows[a:w]`` ascending (insertion sort: a row is short and nearly sorted), the
    image shifts moved along when ``images`` has rows (periodic).  The canonical order makes
    the forces summed in the same order whatever the positions at the last rebuild, so a
    resumed run is bit-identical."""
    with_images = images.shape[0] > 0
    dim = images.shape[1]
    for p in range(a + 1, w):
        key = rows[p]
        i0 = images[p, 0] if with_images else 0
        i1 = images[p, 1] if with_images and dim > 1 else 0
        i2 = images[p, 2] if with_images and dim > 2 else 0
        q = p - 1
        while q >= a and rows[q] > key:
            rows[q + 1] = rows[q]
            if with_images:
                for k in range(dim):
                    images[q + 1, k] = images[q, k]
            q -= 1
        rows[q + 1] = key
        if with_images:
            images[q + 1, 0] = i0
            if dim > 1:
                images[q + 1, 1] = i1
            if dim > 2:
                images[q + 1, 2] = i2


@njit(parallel=True, cache=True)
def _scan(pos, rad, skin, ncell, cell, start, order, spos, srad, g0, slots, rows, images, count):
    """The neighbours of grains g0 .. g0 + len(count) - 1: grain g0 + t's into
    ``rows[slots[t]:slots[t+1]]`` (room for all its cells' members), ``count[t]`` of them,
    ascending (``images``: no rows, as walls have no image shifts).

    The 3^D stencil is visited as 3^(D-1) rows of three cells: consecutive cells along axis 0,
    so each row's members are one contiguous range of the cell sort (``spos``, ``srad``: the
    positions and radii in that order)."""
    dim = pos.shape[1]
    n0 = ncell[0]
    n1 = ncell[1] if dim > 1 else 1
    n2 = ncell[2] if dim > 2 else 1
    for t in prange(count.shape[0]):
        i = g0 + t
        c0, c1, c2 = _cell_coords(cell[i], n0, n1)
        a0 = max(c0 - 1, 0)
        b0 = min(c0 + 1, n0 - 1)
        ri = rad[i]
        x0 = pos[i, 0]
        x1 = pos[i, 1] if dim > 1 else 0.0
        x2 = pos[i, 2] if dim > 2 else 0.0
        a = slots[t]
        w = a
        for k2 in range(max(c2 - 1, 0), min(c2 + 1, n2 - 1) + 1):
            for k1 in range(max(c1 - 1, 0), min(c1 + 1, n1 - 1) + 1):
                row = (k2 * n1 + k1) * n0
                for m in range(start[row + a0], start[row + b0 + 1]):
                    cut = ri + srad[m] + skin
                    d = spos[m, 0] - x0
                    r2 = d * d
                    if dim > 1:
                        d = spos[m, 1] - x1
                        r2 += d * d
                    if dim > 2:
                        d = spos[m, 2] - x2
                        r2 += d * d
                    # written whether or not it is a neighbour (the row has room for every
                    # member): no branch on the distance
                    j = order[m]
                    rows[w] = j
                    w += (r2 < cut * cut) & (j != i)
        _sort_row(rows, images, a, w)
        count[t] = w - a


@njit(parallel=True, cache=True)
def _pack(rows, rimg, slots, offsets, g0, out, oimg):
    """The block's rows (grain g0 + t's at ``rows[slots[t]]``, with their image shifts
    ``rimg`` if it has rows) into CSR ``out`` (and ``oimg``) at ``offsets``."""
    with_images = rimg.shape[0] > 0
    for t in prange(slots.shape[0] - 1):
        i = g0 + t
        a = slots[t] - offsets[i]
        for e in range(offsets[i], offsets[i + 1]):
            out[e] = rows[a + e]
            if with_images:
                for k in range(rimg.shape[1]):
                    oimg[e, k] = rimg[a + e, k]


def _build_rows(scan, args, n, dim, cell, start, ncell, scratch, wrap):
    """The full list, CSR (and periodic: each entry's image shift), in blocks of grains: each
    block's rows are found in one distance pass of ``scan(*args, g0, slots, rows, images,
    count)`` into a scratch with room for their cells' members (about ``scratch`` entries,
    reused from block to block), then packed.  A Python loop over the blocks: each kernel is
    its own parallel region (called from a compiled loop, the kernels did not scale with the
    threads: commit f1244ff)."""
    bound = _candidates(cell, start, ncell, dim, wrap)
    block = max(1024, int(scratch * n / max(int(bound.sum()), 1)))
    starts = list(range(0, n, block))
    room = max(int(bound[g0 : g0 + block].sum()) for g0 in starts)
    rows = np.empty(room, dtype=np.int64)
    rimg = np.empty((room if wrap else 0, dim), dtype=np.int8)
    offsets = np.zeros(n + 1, dtype=np.int64)
    out = np.empty(0, dtype=np.int64)
    oimg = np.empty((0, dim), dtype=np.int8)
    for g0 in starts:
        g1 = min(n, g0 + block)
        slots = np.zeros(g1 - g0 + 1, dtype=np.int64)
        np.cumsum(bound[g0:g1], out=slots[1:])
        scan(*args, g0, slots, rows, rimg, offsets[g0 + 1 : g1 + 1])
        np.cumsum(offsets[g0 : g1 + 1], out=offsets[g0 : g1 + 1])
        if offsets[g1] > out.shape[0]:  # exact for the last block, else the rest at this density
            size = offsets[n] if g1 == n else int(offsets[g1] * (n / g1) * 1.1) + 64
            out = np.concatenate([out[: offsets[g0]], np.empty(size - offsets[g0], dtype=np.int64)])
            if wrap:
                oimg = np.concatenate([oimg[: offsets[g0]], np.empty((size - offsets[g0], dim), dtype=np.int8)])
        _pack(rows, rimg, slots, offsets, g0, out, oimg)
    m = offsets[n]
    if out.shape[0] > m:
        out, oimg = out[:m].copy(), oimg[:m].copy() if wrap else oimg
    return offsets, out, oimg


def build_verlet(pos: np.ndarray, rad: np.ndarray, skin: float, scratch: int = BUILD_SCRATCH):
    """Full Verlet list of all pairs closer than R_i + R_j + skin.

    Parameters: ``pos`` (N, D) positions, ``rad`` (N,) radii, ``skin`` >= 0 (length d).
    Returns ``(offsets, neighbours)``: int64 arrays of shapes (N+1,) and (offsets[-1],);
    the neighbours of grain i are ``neighbours[offsets[i]:offsets[i+1]]``, in ascending order.

    Parameters
    ----------
    pos : ndarray, shape (N, D)
        Grain centres [d].
    rad : ndarray, shape (N,)
        Grain radii [d].
    skin : float
        Skin [d], >= 0.
    scratch : int
        Entries of the build's scratch (a bound on its memory beyond the list): the grains
        are scanned in blocks whose cells hold about this many members, at least 1,024
        grains each.  The list does not depend on it.

    Returns
    -------
    offsets : ndarray of int64, shape (N+1,)
        Row starts of the CSR list.
    neighbours : ndarray of int64, shape (offsets[-1],)
        Neighbour indices, each row ascending.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    rad = np.ascontiguousarray(rad, dtype=np.float64)
    n = pos.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    if n == 0:
        return offsets, np.zeros(0, dtype=np.int64)
    cell_size = 2.0 * float(rad.max()) + skin
    lo, ncell = _cell_grid(pos, cell_size)
    # a huge, sparse box must not allocate more cells than grains
    while np.prod(ncell.astype(np.float64)) > 8 * n + 64:
        cell_size *= 1.5
        lo, ncell = _cell_grid(pos, cell_size)
    cell = _cell_of(pos, lo, ncell, cell_size)
    start, order = _sort_into_cells(cell, int(np.prod(ncell)))
    spos, srad = _in_cell_order(pos, rad, order)
    args = (pos, rad, skin, ncell, cell, start, order, spos, srad)
    offsets, neighbours, _ = _build_rows(_scan, args, n, pos.shape[1], cell, start, ncell, scratch, False)
    return offsets, neighbours


@njit(parallel=True, cache=True)
def half_starts(offsets, neighbours):
    """For every row i of a full, row-sorted list, the index of its first neighbour j > i:
    row i's upper half is ``neighbours[half[i]:offsets[i + 1]]``.  Computed once per rebuild
    for the force kernel, which visits each pair from its lower grain only; parallel.

    Parameters
    ----------
    offsets : ndarray of int64, shape (N+1,)
        Row starts of the full list (:func:`build_verlet`).
    neighbours : ndarray of int64, shape (offsets[-1],)
        Neighbour indices, each row ascending.

    Returns
    -------
    ndarray of int64, shape (N,)
        Index into ``neighbours`` of each row's first j > i.
    """
    n = offsets.shape[0] - 1
    half = np.empty(n, dtype=np.int64)
    for i in prange(n):
        m = offsets[i]
        end = offsets[i + 1]
        while m < end and neighbours[m] < i:
            m += 1
        half[i] = m
    return half


def brute_force_pairs(pos: np.ndarray, rad: np.ndarray, skin: float) -> set:
    """Reference O(N^2) set of pairs (i, j), i < j, closer than R_i + R_j + skin.

    Parameters
    ----------
    pos : ndarray, shape (N, D)
        Grain centres [d].
    rad : ndarray, shape (N,)
        Grain radii [d].
    skin : float
        Skin [d].

    Returns
    -------
    set of tuple of int
        The pairs (i, j), i < j.
    """
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    cut = rad[:, None] + rad[None, :] + skin
    i, j = np.nonzero(np.triu(d < cut, k=1))
    return set(zip(i.tolist(), j.tolist()))


def pairs_of(offsets: np.ndarray, neighbours: np.ndarray) -> set:
    """The set of pairs (i, j), i < j, in a full Verlet list.

    Parameters
    ----------
    offsets : ndarray of int, shape (N+1,)
        Row starts of the list.
    neighbours : ndarray of int, shape (offsets[-1],)
        Neighbour indices.

    Returns
    -------
    set of tuple of int
        The pairs (i, j), i < j.
    """
    out = set()
    for i in range(len(offsets) - 1):
        for j in neighbours[offsets[i] : offsets[i + 1]]:
            if i < j:
                out.add((i, int(j)))
    return out


@njit(cache=True)
def max_displacement(x, x_at_build):
    """Largest displacement of any grain since the list was built.

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Current grain centres [d].
    x_at_build : ndarray, shape (N, D)
        Grain centres when the list was built [d].

    Returns
    -------
    float
        The largest displacement [d].
    """
    n, dim = x.shape
    m = 0.0
    for i in range(n):
        d2 = 0.0
        for k in range(dim):
            d = x[i, k] - x_at_build[i, k]
            d2 += d * d
        m = max(m, d2)
    return np.sqrt(m)


def needs_rebuild(x, x_at_build, skin: float) -> bool:
    """True once two grains may have closed the skin: 2 * max displacement > skin.

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Current grain centres [d].
    x_at_build : ndarray, shape (N, D)
        Grain centres when the list was built [d].
    skin : float
        The list's skin [d].

    Returns
    -------
    bool
        Whether the list must be rebuilt.
    """
    return 2.0 * max_displacement(x, x_at_build) > skin


def cell_order(x, cell: float = 1.3):
    """Permutation putting grains in cell-major order (cells of side ``cell`` d): neighbours
    then sit close in memory, so a force evaluation misses the cache less (LAMMPS sorts its
    atoms the same way).  A pure function of the positions (stable sort).

    Parameters
    ----------
    x : array_like, shape (N, D)
        Grain centres [d].
    cell : float
        Cell side [d].

    Returns
    -------
    ndarray of int, shape (N,)
        The permutation (grain indices in cell-major order).
    """
    x = np.asarray(x, dtype=float)
    c = np.floor((x - x.min(axis=0)) / cell).astype(np.int64)
    return np.lexsort(tuple(c[:, k] for k in range(x.shape[1] - 1, -1, -1)))


@njit(parallel=True, cache=True)
def _scan_periodic(s, rad, skin, L0, lam, ncell, cell, start, order, ss, srad, g0, slots, rows, images, count):
    """:func:`_scan` in a periodic cell grid of ``ncell`` >= 3 cells per axis: the
    minimum-image neighbours and each one's image shift in cells (``images``, int8), from the
    scaled unwrapped positions ``s`` (``ss``: in the cell sort's order).  The stencil's rows
    wrap at the cell's faces (two ranges of cells, :func:`_span`)."""
    dim = s.shape[1]
    n0 = ncell[0]
    n1 = ncell[1]
    n2 = ncell[2] if dim > 2 else 1
    for t in prange(count.shape[0]):
        i = g0 + t
        c0, c1, c2 = _cell_coords(cell[i], n0, n1)
        ri = rad[i]
        a = slots[t]
        w = a
        for p2 in range(2 if dim > 2 else 1):
            lo2, hi2 = _span(c2, n2, dim > 2, p2)
            for k2 in range(lo2, hi2 + 1):
                for p1 in range(2):
                    lo1, hi1 = _span(c1, n1, True, p1)
                    for k1 in range(lo1, hi1 + 1):
                        row = (k2 * n1 + k1) * n0
                        for p0 in range(2):
                            lo0, hi0 = _span(c0, n0, True, p0)
                            if hi0 < lo0:
                                continue
                            for m in range(start[row + lo0], start[row + hi0 + 1]):
                                cut = ri + srad[m] + skin
                                r2 = 0.0
                                for k in range(dim):
                                    d = ss[m, k] - s[i, k]
                                    img = np.round(d / L0[k])
                                    images[w, k] = img  # in cells (int8)
                                    d = lam[k] * (d - L0[k] * img)
                                    r2 += d * d
                                j = order[m]
                                rows[w] = j  # written whatever the distance: the row has room
                                w += (r2 < cut * cut) & (j != i)
        _sort_row(rows, images, a, w)
        count[t] = w - a


def build_verlet_periodic(pos: np.ndarray, rad: np.ndarray, skin: float, cell0, lam=None, scratch: int = BUILD_SCRATCH):
    """Full Verlet list of a periodic orthorhombic cell, with each entry's image shift.

    Grains sit at real positions x = lam (pos - lo) in a cell of side L = lam L0 (scaled
    coordinates, :mod:`mechtemp.dem.forces`); a pair (i, j) is listed when its minimum-image
    real distance is below R_i + R_j + skin.  The search is a periodic cell list (at least 3
    cells across every axis), else scipy's periodic k-d tree (``cKDTree(boxsize=L)``).

    Parameters
    ----------
    pos : ndarray, shape (N, D)
        Scaled grain centres in the reference cell (any image; not wrapped) [d].
    rad : ndarray, shape (N,)
        Grain radii [d].
    skin : float
        Skin [d], >= 0.
    cell0 : ndarray, shape (2D,)
        The reference cell [lo_0, hi_0, lo_1, ...] [d]; L0 = hi - lo.
    lam : ndarray, shape (D,), optional
        The cell's stretch L / L0 (default ones).
    scratch : int
        As in :func:`build_verlet`.

    Returns
    -------
    offsets : ndarray of int64, shape (N+1,)
        Row starts of the CSR list.
    neighbours : ndarray of int64, shape (offsets[-1],)
        Neighbour indices, each row ascending.
    image : ndarray of int8, shape (offsets[-1], D)
        The minimum image in cells: ``pos[j] - pos[i] - image * L0`` is the pair's scaled
        separation (the product exact).  ``pos`` may spread over at most 100 cells.

    Raises
    ------
    ValueError
        If a cell side is not above twice the reach 2 max(R) + skin (the minimum image of a
        listed pair would not be unique).
    """
    from scipy.spatial import cKDTree

    pos = np.ascontiguousarray(pos, dtype=np.float64)
    rad = np.ascontiguousarray(rad, dtype=np.float64)
    n, dim = pos.shape
    cell0 = np.asarray(cell0, dtype=np.float64)
    lo, L0 = cell0[0::2], cell0[1::2] - cell0[0::2]
    lam = np.ones(dim) if lam is None else np.asarray(lam, dtype=np.float64)
    L = L0 * lam
    reach = 2.0 * float(rad.max()) + skin if n else skin
    if np.any(L <= 2.0 * reach):
        k = int(np.argmin(L))
        raise ValueError(
            f"periodic cell too small for its neighbour list: side {L[k]:.6g} d along axis {k} is not "
            f"above twice the reach 2 max(R) + skin = {reach:.6g} d"
        )
    offsets = np.zeros(n + 1, dtype=np.int64)
    if n < 2:
        return offsets, np.zeros(0, dtype=np.int64), np.zeros((0, dim), dtype=np.int8)
    s = pos - lo
    span = (s.max(axis=0) - s.min(axis=0)) / L0
    if np.any(span > 100):  # the int8 image codes
        raise ValueError(
            f"periodic positions spread over {span.max():.4g} cells of the reference cell (at most 100): "
            f"wrap them into the cell first"
        )
    x = np.mod(s, L0) * lam
    x = np.where((x >= L) | (x < 0), 0.0, x)  # round-off at the cell's edge
    ncell = np.maximum((L / reach).astype(np.int64), 1)
    if np.all(ncell >= 3):  # a periodic cell list (the stencil's 3^D cells distinct)
        cell = np.zeros(n, dtype=np.int64)
        stride = 1
        for k in range(dim):
            cell += np.minimum((x[:, k] / (L[k] / ncell[k])).astype(np.int64), ncell[k] - 1) * stride
            stride *= ncell[k]
        start, order = _sort_into_cells(cell, int(np.prod(ncell)))
        ss, srad = _in_cell_order(s, rad, order)
        args = (s, rad, skin, L0, lam, ncell, cell, start, order, ss, srad)
        return _build_rows(_scan_periodic, args, n, dim, cell, start, ncell, scratch, True)
    # fewer than 3 cells across an axis: scipy's periodic k-d tree
    pairs = cKDTree(x, boxsize=L).query_pairs(reach, output_type="ndarray")
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    ds = s[j] - s[i]
    image = np.round(ds / L0)
    d = lam * (ds - image * L0)
    cut = rad[i] + rad[j] + skin
    keep = np.einsum("ij,ij->i", d, d) < cut * cut
    i, j, image = i[keep], j[keep], image[keep].astype(np.int8)
    ii = np.concatenate([i, j])
    jj = np.concatenate([j, i])
    im = np.concatenate([image, -image])
    order = np.argsort(ii * np.int64(n) + jj, kind="stable")  # rows ascending, each row's j ascending
    np.cumsum(np.bincount(ii, minlength=n), out=offsets[1:])
    return offsets, np.ascontiguousarray(jj[order]), np.ascontiguousarray(im[order])
