"""Force and energy assembly: grain-grain contacts over the Verlet list, grain-wall contacts.

Positions are split as ``x = ref + disp``: ``ref`` is a reference configuration quantised
to multiples of 2^-40 d (see :func:`quantise`), so that ``ref[j] - ref[i]`` is exact and the
separation of two grains carries the rounding error of the small displacement only.  This
keeps overlaps of 1e-9 d resolvable in a box 150 d wide (the float64 floor of absolute
positions would be ~1e-14 * 150 d per coordinate).

The boundary (:class:`Box`) is the one seam between the kernels and the container:

* ``WALLS``: an axis-aligned container; wall ``2k`` is the plane x_k = lo[k] (inner normal
  +e_k), wall ``2k+1`` the plane x_k = hi[k] (inner normal -e_k), each at
  ``wall_ref + wall_disp``; ``wall_f[i, w]`` is grain i's force on wall w.
* ``PERIODIC``: a periodic orthorhombic cell of side L_k = (hi - lo)_k, in scaled coordinates:
  ``ref + disp`` are positions in the reference cell L0_k = (wall_ref[2k+1] - wall_ref[2k]),
  the real separation of a pair is ``lam_k ((ref_j - ref_i - image L0) + (disp_j - disp_i))_k``
  with lam_k = L_k / L0_k and ``image`` the pair's periodic shift in cells (int8; exact,
  stored in the Verlet list at its build).  There are no wall contacts; ``wall_f[i, 2k+1]``
  holds the virial f d_k^2 / r of grain i's own pairs (j > i: each pair counted once),
  from which the minimiser takes the cell's generalised forces (:mod:`mechtemp.dem.fire_kernels`).
* ``NONE``: grains only.

Each pair is evaluated once, from its lower grain, and added to both (Newton's third law):
a scatter over the upper half of the sorted Verlet list.  Each grain receives its pairs in
one fixed order (its pairs with lower grains by ascending row, then its own row, then the
boundary), whatever the number of threads: with several, the rows are cut into chunks that
reach only into the next chunk (:func:`scatter_chunks`, grains in cell order), and two
parallel passes over the chunks keep that order (:func:`_chunked`).  The forces are
therefore the same bits on any thread count (tests/test_forces.py), and the same as the
per-grain gather over the full list (:mod:`mechtemp.dem.gather`, the independent check).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from mechtemp.dem.contact import pair_force, pair_force_energy, pair_stiffness, wall_force_energy, wall_stiffness
from mechtemp.dem.neighbours import half_starts

QUANTUM = 2.0**-40
WALL_NAMES = ("x lo", "x hi", "y lo", "y hi", "z lo", "z hi")  # wall 2k: lower, 2k+1: upper of axis k
NONE, WALLS, PERIODIC = 0, 1, 2  # Box.kind
# the slots of overlap_extremes' output, in order
EXTREMES = (
    "pair_overlap",  # largest grain-grain overlap [d]
    "pair_i",  # ... its grains
    "pair_j",
    "wall_overlap",  # largest grain-wall overlap [d]
    "wall_grain",  # ... its grain and wall
    "wall",
    "collapsed_i",  # first pair with a centre inside the other grain (-1: none)
    "collapsed_j",
    "beyond_grain",  # first grain with its centre on or beyond a wall plane (-1: none)
    "beyond_wall",  # ... that wall
    "collapsed_r",  # the collapsed pair's centre distance [d]
)
BOUNDARIES = {"walls": WALLS, "periodic": PERIODIC}
NO_IMAGE = np.zeros((0, 3), dtype=np.int8)  # the image array of a list without periodic shifts


class Box(NamedTuple):
    """The boundary as the force kernels see it (a numba-compatible named tuple).

    Attributes
    ----------
    kind : int
        :data:`NONE` (grains only), :data:`WALLS` or :data:`PERIODIC` (module doc).
    wall_ref, wall_disp : ndarray of float64, shape (2D,)
        Reference positions and displacements [lo_0, hi_0, lo_1, ...] [d] of the walls, or of
        the periodic cell's faces (the cell side is hi - lo).
    lam : ndarray of float64, shape (D,)
        Periodic: the cell's stretch L_k / L0_k (ones otherwise; not read).
    image : ndarray of int8, shape (M, D)
        Periodic: each Verlet entry's image shift in reference cells: the separation of entry
        m of row i is x_j - x_i - image[m] L0 (L0_k = wall_ref[2k+1] - wall_ref[2k]; the
        product of an integer and L0 is exact, and one byte per axis keeps the pair loop's
        memory traffic near the walls' list); (0, D) otherwise.
    """

    kind: int
    wall_ref: np.ndarray
    wall_disp: np.ndarray
    lam: np.ndarray
    image: np.ndarray


def walls_box(wall_ref, wall_disp, kind: int = WALLS) -> Box:
    """A :class:`Box` of walls (or, ``kind=NONE``, of no boundary) for the kernels.

    Parameters
    ----------
    wall_ref, wall_disp : ndarray of float64, shape (2D,)
        Wall reference positions and displacements [d].
    kind : int
        :data:`WALLS` or :data:`NONE`.

    Returns
    -------
    Box
    """
    wall_ref = np.ascontiguousarray(wall_ref, dtype=np.float64)
    dim = len(wall_ref) // 2
    return Box(int(kind), wall_ref, np.ascontiguousarray(wall_disp, dtype=np.float64), np.ones(dim), NO_IMAGE[:, :dim])


class VerletList(NamedTuple):
    """A Verlet list as the compiled loops carry it (a numba-compatible named tuple).

    Attributes
    ----------
    offsets : ndarray of int64, shape (N + 1,)
        CSR row starts (:func:`mechtemp.dem.neighbours.build_verlet`): grain i's neighbours are
        ``neigh[offsets[i]:offsets[i + 1]]``.
    neigh : ndarray of int64, shape (offsets[N],)
        The neighbours, each row sorted ascending.
    half : ndarray of int64, shape (N,)
        Where each row's neighbours j > i begin (:func:`mechtemp.dem.neighbours.half_starts`).
    at_build : ndarray of float64
        The coordinates the list was built at, in the caller's layout (the minimiser's
        coordinates, grains then boundary, shape (N*D + 2D,); the dynamics' positions, shape
        (N, D)) [d].
    skin : float
        The list's skin [d]: it stays valid while twice the largest displacement since the
        build is below it.
    image : ndarray of int8, shape (offsets[N], D) or (0, D)
        The periodic image shift of every entry in cells (:class:`Box`); empty without periodic cell.
    chunks : ndarray of int64, shape (K + 1,)
        Row ranges of the parallel force pass (:func:`scatter_chunks`); [0, N]: serial.
    cross : ndarray of int64, shape (N,)
        Where each row's pairs into the next chunk begin (:func:`scatter_chunks`).
    xoff : ndarray of int64, shape (N + 1,)
        Where each row's cross pairs (``cross[i]:offsets[i + 1]``) begin in ``xbuf``.
    xparts : ndarray of int64
        Row ranges of the parallel pass that evaluates the cross pairs, with about as many
        cross pairs each (:func:`_chunked`).
    xbuf : ndarray of float64, shape (xoff[N], 8)
        Scratch of the parallel pass: each cross pair's terms, evaluated once (touching as
        1 or 0, f, s = f / r, w, k, dx, dy, dz).
    band : ndarray of int64
        The grains, ascending, whose wall terms the force pass evaluates (all by default;
        the minimiser's walled lists keep those that may touch a wall before the list expires,
        :func:`wall_band`).  ``wall_f`` rows of the other grains are not written: they must
        hold zeros (the minimiser zeroes them at each rebuild).

    Built by :func:`verlet_list`.
    """

    offsets: np.ndarray
    neigh: np.ndarray
    half: np.ndarray
    at_build: np.ndarray
    skin: float
    image: np.ndarray
    chunks: np.ndarray
    cross: np.ndarray
    xoff: np.ndarray
    xparts: np.ndarray
    xbuf: np.ndarray
    band: np.ndarray


class ContactSums(NamedTuple):
    """The per-grain outputs of :func:`compute_forces` besides the force (the work arrays of
    :class:`ForceField`; a numba-compatible named tuple).

    Attributes
    ----------
    energy : ndarray of float64, shape (N,)
        Grain i's wall-contact energy plus half its grain-contact energy [E d^D] (computed
        with the mode's energy bit, else not written).
    fsum : ndarray of float64, shape (N,)
        Twice the sum of the force magnitudes of grain i's own contacts, the pairs (i, j) with
        j > i [E d^(D-1)]: each pair counted at its row, for both its grains, so that the
        sum over the grains is the sum of every grain's grain-contact forces (f-bar's
        numerator).  Kept at the row so that the parallel pass stores two numbers per pair
        fewer (only f-bar uses these sums).
    nc : ndarray of int64, shape (N,)
        Twice grain i's number of own contacts (j > i); summed, every grain's contacts.
    ksum : ndarray of float64, shape (N,)
        Sum of the stiffnesses of all its contacts, walls included [E d^(D-2)] (with the
        mode's stiffness bit, else not written).
    wall_f : ndarray of float64, shape (N, 2D)
        Walls: the force it exerts on each wall [E d^(D-1)]; periodic: the virial of its own
        pairs (:class:`Box`); no boundary: not written.
    """

    energy: np.ndarray
    fsum: np.ndarray
    nc: np.ndarray
    ksum: np.ndarray
    wall_f: np.ndarray


MIN_CHUNK = 2048  # fewest rows in a chunk of the parallel force pass (smaller lists run serially)
CHUNKS_PER_THREAD = 2  # chunks of the force pass per numba thread


def verlet_list(offsets, neigh, at_build, skin: float, image=None, threads: int | None = None, band=None) -> VerletList:
    """A :class:`VerletList` of a full, row-sorted neighbour list, with its half starts and
    the chunks of the parallel force pass.

    Parameters
    ----------
    offsets, neigh : ndarray of int64
        The list, CSR, each row ascending (:func:`mechtemp.dem.neighbours.build_verlet`).
    at_build : ndarray of float64
        The coordinates it was built at (:class:`VerletList`) [d].
    skin : float
        Its skin [d].
    image : ndarray of int8, shape (M, D), optional
        Each entry's periodic image shift in cells (periodic cells only).
    threads : int, optional
        Threads the force pass may use (default: numba's current count).  It sets how many
        chunks the rows are cut into: up to :data:`CHUNKS_PER_THREAD` per thread, each of at
        least :data:`MIN_CHUNK` rows (one chunk, the serial pass, below); the forces do not
        depend on it (:func:`compute_forces`).
    band : ndarray of int64, optional
        The grains whose wall terms are evaluated (:class:`VerletList`; default all).

    Returns
    -------
    VerletList
    """
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    neigh = np.ascontiguousarray(neigh, dtype=np.int64)
    threads = numba.get_num_threads() if threads is None else int(threads)
    half = half_starts(offsets, neigh)
    n = offsets.shape[0] - 1
    per_thread = min(CHUNKS_PER_THREAD, n // (threads * MIN_CHUNK)) if threads > 1 else 0
    target = threads * per_thread if per_thread > 0 else 1  # a multiple of the threads: balanced
    if image is None:
        image = NO_IMAGE[:, : at_build.shape[-1] if at_build.ndim == 2 else 0]
    band = np.arange(n, dtype=np.int64) if band is None else np.ascontiguousarray(band, dtype=np.int64)
    parts = _chunk_fields(offsets, neigh, half, target, MIN_CHUNK)
    return VerletList(offsets, neigh, half, at_build, float(skin), image, band=band, **parts)


def chunked(nl: VerletList, target: int, min_rows: int) -> VerletList:
    """``nl`` cut into another number of chunks (:func:`verlet_list` picks them by the threads).

    Parameters
    ----------
    nl : VerletList
    target : int
        Chunks wanted (1: the serial pass).
    min_rows : int
        Fewest rows per chunk (:func:`scatter_chunks`).

    Returns
    -------
    VerletList
        ``nl`` with new ``chunks``, ``cross``, ``xoff``, ``xparts`` and ``xbuf``.
    """
    return nl._replace(**_chunk_fields(nl.offsets, nl.neigh, nl.half, target, min_rows))


def _chunk_fields(offsets, neigh, half, target, min_rows) -> dict:
    """The chunks of the parallel force pass and its cross pairs' scratch (:class:`VerletList`)."""
    n = half.shape[0]
    chunks, cross = scatter_chunks(offsets, neigh, half, target, min_rows)
    xoff = np.zeros(n + 1, dtype=np.int64)
    if len(chunks) > 2:  # one chunk (the serial pass) has no cross pairs
        np.cumsum(offsets[1:] - cross, out=xoff[1:])
    parts = len(chunks) - 1  # as many as the chunks: a multiple of the threads
    xparts = np.searchsorted(xoff, xoff[-1] * np.arange(parts + 1) // parts).astype(np.int64)
    xparts[-1] = n
    return {"chunks": chunks, "cross": cross, "xoff": xoff, "xparts": xparts, "xbuf": np.empty((xoff[-1], 8))}


def wall_band(pos, rad, walls, skin: float):
    """The grains that may touch a wall before a Verlet list built now expires: those with a
    wall closer than R_i + skin.  A list stays valid while a grain's displacement plus the
    farthest a wall has moved inward since the build stays below the skin
    (:func:`mechtemp.dem.fire_kernels.list_expired`), so no other grain can reach a wall.

    Parameters
    ----------
    pos : ndarray, shape (N, D)
        Grain centres [d].
    rad : ndarray, shape (N,)
        Radii [d].
    walls : ndarray, shape (2D,)
        Wall positions [lo_0, hi_0, lo_1, ...] [d].
    skin : float
        The list's skin [d].

    Returns
    -------
    ndarray of int64
        The grains, ascending.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    walls = np.ascontiguousarray(walls, dtype=np.float64)
    return _wall_band(pos, np.ascontiguousarray(rad, dtype=np.float64), walls, float(skin))


@njit(cache=True)
def _wall_band(pos, rad, walls, skin):
    n, dim = pos.shape
    near = np.zeros(n, dtype=np.bool_)
    count = 0
    for i in range(n):
        reach = rad[i] + skin
        for k in range(dim):
            if pos[i, k] - walls[2 * k] < reach or walls[2 * k + 1] - pos[i, k] < reach:
                near[i] = True
        count += near[i]
    band = np.empty(count, dtype=np.int64)
    t = 0
    for i in range(n):
        if near[i]:
            band[t] = i
            t += 1
    return band


@njit(cache=True)
def scatter_chunks(offsets, neigh, half, target, min_rows):
    """Cut the rows into chunks for the parallel force pass (:func:`_chunked`).

    Chunks are ranges of consecutive rows [b_c, b_(c+1)) such that every pair j > i of a row
    of chunk c has j < b_(c+2): its lower grain's chunk or the next.  Grains in cell order
    (:func:`mechtemp.dem.neighbours.cell_order`) have their neighbours close in index, and the
    chunks come out near ``N / target`` rows each; in any other order they grow until the
    condition holds (two chunks at worst; one when ``target`` is 1 or N < 2 ``min_rows``).

    Parameters
    ----------
    offsets, neigh, half : ndarray of int64
        The full list and its half starts (:func:`mechtemp.dem.neighbours.half_starts`).
    target : int
        Chunks wanted.
    min_rows : int
        Fewest rows per chunk.

    Returns
    -------
    chunks : ndarray of int64, shape (K + 1,)
        The chunk boundaries, 0 = b_0 < ... < b_K = N.
    cross : ndarray of int64, shape (N,)
        For every row of chunk c, where its *cross* entries (j >= b_(c+1)) begin; the row's
        pairs inside its chunk are ``half[i]:cross[i]``.
    """
    n = half.shape[0]
    size = max(min_rows, (n + target - 1) // max(target, 1))
    bounds = [0]
    if target > 1 and n >= 2 * min_rows:
        bounds.append(min(n, size))
        while bounds[-1] < n:
            a, b = bounds[-2], bounds[-1]
            reach = b - 1  # the farthest neighbour of rows a..b-1
            for i in range(a, b):
                if offsets[i + 1] > half[i]:
                    reach = max(reach, neigh[offsets[i + 1] - 1])
            bounds.append(min(n, max(b + size, reach + 1)))
    else:
        bounds.append(n)
    chunks = np.array(bounds, dtype=np.int64)
    cross = np.empty(n, dtype=np.int64)
    for c in range(chunks.shape[0] - 1):
        nxt = chunks[c + 1]
        for i in range(chunks[c], nxt):
            m = offsets[i + 1]
            while m > half[i] and neigh[m - 1] >= nxt:
                m -= 1
            cross[i] = m
    return chunks, cross


def quantise(x):
    """Round to multiples of 2^-40, so that differences of values below 2^12 are exact in float64.

    Parameters
    ----------
    x : array_like
        Coordinates [d], any shape.

    Returns
    -------
    ndarray of float64
        ``x`` rounded to the nearest multiple of :data:`QUANTUM`, same shape.
    """
    return np.round(np.asarray(x, dtype=np.float64) / QUANTUM) * QUANTUM


@njit(cache=True, inline="always")
def _separation(ref, disp, i, j, m, box):
    """x_j - x_i of Verlet entry m (row i, neighbour j) as (dx, dy, dz) [d] (dz = 0 in 2D).

    Walls or none: ``(ref_j - ref_i) + (disp_j - disp_i)`` (the reference difference exact).
    Periodic: the same with the entry's image shift taken off the exact reference difference,
    times the cell's stretch (:class:`Box`)."""
    dim = ref.shape[1]
    dz = 0.0
    if box.kind == PERIODIC:
        im, lam, w = box.image, box.lam, box.wall_ref
        dx = lam[0] * (((ref[j, 0] - ref[i, 0]) - im[m, 0] * (w[1] - w[0])) + (disp[j, 0] - disp[i, 0]))
        dy = lam[1] * (((ref[j, 1] - ref[i, 1]) - im[m, 1] * (w[3] - w[2])) + (disp[j, 1] - disp[i, 1]))
        if dim == 3:
            dz = lam[2] * (((ref[j, 2] - ref[i, 2]) - im[m, 2] * (w[5] - w[4])) + (disp[j, 2] - disp[i, 2]))
    else:
        dx, dy, dz = _walls_separation(ref, disp, i, j)
    return dx, dy, dz


@njit(cache=True, inline="always")
def _walls_separation(ref, disp, i, j):
    """:func:`_separation` with walls or no boundary: ``(ref_j - ref_i) + (disp_j - disp_i)``."""
    dx = (ref[j, 0] - ref[i, 0]) + (disp[j, 0] - disp[i, 0])
    dy = (ref[j, 1] - ref[i, 1]) + (disp[j, 1] - disp[i, 1])
    dz = (ref[j, 2] - ref[i, 2]) + (disp[j, 2] - disp[i, 2]) if ref.shape[1] == 3 else 0.0
    return dx, dy, dz


@njit(cache=True, inline="always")
def _wall_pair(ref, disp, wall_ref, wall_disp, i, k, Ri, law, Es, with_stiffness):
    """Grain i against the two walls of axis k: (f_lo, f_hi, their energy, k_lo, k_hi), the
    stiffnesses 0 where a wall does not touch (or when not asked for).

    Inlined into the kernels, with an early exit for the grains that touch neither wall (all
    but a few per cent): without both, this pass cost as much as all grain-grain contacts at
    N = 1e5 (14 vs 1.7 ms CPU).  The exit returns exactly the zeros the laws would (delta =
    R - h <= 0 iff h >= R in floating point), so the bits are unchanged."""
    h_lo = (ref[i, k] - wall_ref[2 * k]) + (disp[i, k] - wall_disp[2 * k])
    h_hi = (wall_ref[2 * k + 1] - ref[i, k]) + (wall_disp[2 * k + 1] - disp[i, k])
    if h_lo >= Ri and h_hi >= Ri:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    f_lo, w_lo = wall_force_energy(law, h_lo, Ri, Es)
    f_hi, w_hi = wall_force_energy(law, h_hi, Ri, Es)
    k_lo = wall_stiffness(law, h_lo, Ri, Es) if with_stiffness and f_lo > 0.0 else 0.0
    k_hi = wall_stiffness(law, h_hi, Ri, Es) if with_stiffness and f_hi > 0.0 else 0.0
    return f_lo, f_hi, w_lo + w_hi, k_lo, k_hi


@njit(cache=True)
def compute_forces(ref, disp, rad, nl, law, Es, box, force, sums, mode=3):
    """All contact forces on every grain, grain-grain and with the boundary.

    Each pair is evaluated from its lower grain and added to both grains (Newton's third
    law), in the order of a serial scatter over the rows of the half list: grain k receives
    its pairs (i, k), i < k, in ascending i, then its own pairs (k, j), j > k, in ascending
    j, then its boundary terms.  With several chunks in the list (:func:`verlet_list`) the
    rows run in parallel in two passes that keep that order for every grain
    (:func:`_chunked`), so the forces are the same bits for any number of threads or chunks.

    Parameters
    ----------
    ref, disp : ndarray of float64, shape (N, D)
        Reference positions (quantised, :func:`quantise`) and displacements [d] (periodic:
        in the reference cell, :class:`Box`).
    rad : ndarray of float64, shape (N,)
        Radii [d].
    nl : VerletList
        The full, row-sorted Verlet list with its half starts, chunks and wall band.
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    box : Box
        The boundary: walls, a periodic cell (with the list's image shifts) or none.
    force : ndarray of float64, shape (N, D)
        Output: total contact force on each grain [E d^(D-1)] (real, not scaled, coordinates).
    sums : ContactSums
        Output: the per-grain sums; ``sums.energy.sum()`` is the total elastic energy.
        Walls: ``wall_f`` rows are written for the list's band only (:class:`VerletList`; the
        others must hold zeros).  Periodic: ``wall_f[i, 2k+1]`` is the virial f d_k^2 / r of grain i's own pairs
        (j > i), ``wall_f[i, 2k]`` 0.
    mode : int
        Bit 1: compute ``energy`` (else it is not written); bit 2: compute ``ksum`` (else not
        written).  The minimiser needs neither energy nor stiffness on most iterations.

    Returns
    -------
    None
        Everything is written into the output arrays.
    """
    n = ref.shape[0]
    if nl.chunks.shape[0] <= 2:  # one chunk: the serial scatter, no parallel region
        _zero(force, sums, 0, n, mode, box.kind)
        ends = nl.offsets[1:]
        _rows(ref, disp, rad, nl, nl.half, ends, ends, 0, n, law, Es, box, mode, False, force, sums)
        _boundary(ref, disp, rad, nl.band, 0, n, law, Es, box, mode, force, sums)
    else:
        _chunked(ref, disp, rad, nl, law, Es, box, mode, force, sums)


@njit(parallel=True, cache=True)
def _chunked(ref, disp, rad, nl, law, Es, box, mode, force, sums):
    """:func:`compute_forces` over the list's chunks, in two parallel passes.

    The chunks are ranges of rows such that a row's pairs j > i end in the next chunk
    (:func:`scatter_chunks`); a row's *cross* pairs are those with j in the next chunk.
    Pass 1: every cross pair evaluated once into the list's scratch ``xbuf``, the rows cut
    into parts of about as many cross pairs each (``xparts``); it writes nothing else.
    Pass 2, chunk c: zero its grains, add to them the j sides of chunk c - 1's cross pairs
    (rows ascending, from ``xbuf``), then its rows' pairs inside the chunk (both sides) and the
    i sides of its cross pairs (from ``xbuf``), in one visit per row, then its band grains'
    wall terms; it writes only its own grains.  A grain of chunk c thus receives chunk c - 1's
    pairs first, then its own chunk's: the serial order, with the same terms."""
    chunks, half, cross, ends, parts = nl.chunks, nl.half, nl.cross, nl.offsets[1:], nl.xparts
    for p in prange(parts.shape[0] - 1):
        _cross_terms(ref, disp, rad, nl, parts[p], parts[p + 1], law, Es, box, mode)
    for c in prange(chunks.shape[0] - 1):
        r0, r1 = chunks[c], chunks[c + 1]
        _zero(force, sums, r0, r1, mode, box.kind)
        if c > 0:
            _cross_j_sides(nl, chunks[c - 1], r0, mode, force, sums)
        _rows(ref, disp, rad, nl, half, cross, ends, r0, r1, law, Es, box, mode, True, force, sums)
        _boundary(ref, disp, rad, nl.band, r0, r1, law, Es, box, mode, force, sums)


@njit(cache=True)
def _cross_terms(ref, disp, rad, nl, r0, r1, law, Es, box, mode):
    """Pass 1 of :func:`_chunked`: the cross pairs of rows r0..r1 - 1 into ``nl.xbuf``."""
    periodic = box.kind == PERIODIC
    if mode == 0:  # the usual pass: its flags compiled in
        if periodic:
            _cross_loop(ref, disp, rad, nl, r0, r1, law, Es, box, False, False, True)
        else:
            _cross_loop(ref, disp, rad, nl, r0, r1, law, Es, box, False, False, False)
    else:
        we, ws = (mode & 1) != 0, (mode & 2) != 0
        if periodic:
            _cross_loop(ref, disp, rad, nl, r0, r1, law, Es, box, we, ws, True)
        else:
            _cross_loop(ref, disp, rad, nl, r0, r1, law, Es, box, we, ws, False)


@njit(cache=True, inline="always")
def _cross_loop(ref, disp, rad, nl, r0, r1, law, Es, box, with_energy, with_stiffness, periodic):
    """The loop of :func:`_cross_terms`, inlined once per boundary kind."""
    neigh, cross, ends, xoff, buf = nl.neigh, nl.cross, nl.offsets[1:], nl.xoff, nl.xbuf
    for i in range(r0, r1):
        t = xoff[i]
        Ri = rad[i]
        for m in range(cross[i], ends[i]):
            j = neigh[m]
            if periodic:
                dx, dy, dz = _separation(ref, disp, i, j, m, box)
            else:
                dx, dy, dz = _walls_separation(ref, disp, i, j)
            hit, f, s, w, kp = _law_terms(dx, dy, dz, Ri, rad[j], law, Es, with_energy, with_stiffness)
            buf[t, 0] = 1.0 if hit else 0.0
            buf[t, 1] = f
            buf[t, 2] = s
            buf[t, 3] = w
            buf[t, 4] = kp
            buf[t, 5] = dx
            buf[t, 6] = dy
            buf[t, 7] = dz
            t += 1


@njit(cache=True)
def _cross_j_sides(nl, r0, r1, mode, force, sums):
    """Pass 2 of :func:`_chunked`: the j sides of the cross pairs of rows r0..r1 - 1 (the
    previous chunk's), from ``nl.xbuf``, in the serial scatter's order."""
    neigh, cross, ends, xoff, buf = nl.neigh, nl.cross, nl.offsets[1:], nl.xoff, nl.xbuf
    dim = force.shape[1]
    we, ws = (mode & 1) != 0, (mode & 2) != 0
    for i in range(r0, r1):
        t = xoff[i]
        for m in range(cross[i], ends[i]):
            if buf[t, 0] != 0.0:
                j = neigh[m]
                s = buf[t, 2]
                force[j, 0] += s * buf[t, 5]
                force[j, 1] += s * buf[t, 6]
                if dim == 3:
                    force[j, 2] += s * buf[t, 7]
                if we:
                    sums.energy[j] += 0.5 * buf[t, 3]
                if ws:
                    sums.ksum[j] += buf[t, 4]
            t += 1


@njit(cache=True)
def _zero(force, sums, r0, r1, mode, kind):
    """Zero grains r0..r1 - 1 of the outputs this pass accumulates into (the energy and the
    stiffness only if ``mode`` asks for them; ``wall_f`` only for the periodic virial: the
    walls' rows are written by :func:`_boundary` for the band, zero elsewhere)."""
    force[r0:r1] = 0.0  # one array at a time: contiguous stores
    sums.fsum[r0:r1] = 0.0
    sums.nc[r0:r1] = 0
    if (mode & 1) != 0:
        sums.energy[r0:r1] = 0.0
    if (mode & 2) != 0:
        sums.ksum[r0:r1] = 0.0
    if kind == PERIODIC:
        sums.wall_f[r0:r1] = 0.0


@njit(cache=True, inline="always")
def _law_terms(dx, dy, dz, Ri, Rj, law, Es, with_energy, with_stiffness):
    """One pair at separation (dx, dy, dz) [d]: (touching, f, s = f / r, w, k), f the force
    magnitude, w the pair's energy (0 unless asked for), k its stiffness (0 unless asked
    for); zeros when the grains do not touch.  The contact law is found here only."""
    r2 = dx * dx + dy * dy + dz * dz
    Rsum = Ri + Rj
    if r2 >= Rsum * Rsum:
        return False, 0.0, 0.0, 0.0, 0.0
    r = np.sqrt(r2)
    w = 0.0
    if with_energy:
        f, w = pair_force_energy(law, r, Ri, Rj, Es)
    else:
        f = pair_force(law, r, Ri, Rj, Es)
    kp = pair_stiffness(law, r, Ri, Rj, Es) if with_stiffness else 0.0
    return True, f, f / r, w, kp


@njit(cache=True)
def _rows(ref, disp, rad, nl, first, split, last, r0, r1, law, Es, box, mode, buffered, force, sums):
    """The pairs of rows r0..r1 - 1, entries first[i]..last[i] - 1 (neighbours j > i): those
    before split[i] evaluated and added to both grains; with ``buffered`` (the parallel pass,
    :func:`_chunked`), the others, its cross pairs, read from ``nl.xbuf`` and added to grain i
    only (the serial pass has none: split = last).

    Grain i's sums so far are continued in registers through its row (which writes only to
    j > i) and then stored.  The boundary kind picks one of two copies of the loop, so that
    the walls' loop does not carry the periodic images; each copy is compiled with the flags
    of the minimiser's usual pass (mode 0: no energy, no stiffness) and ``buffered`` constant,
    which lets the compiler drop their branches and the serial pass its cross-pair loop
    (docs/engine.md, "Threads")."""
    if mode == 0:
        if buffered:
            _rows_kind(ref, disp, rad, nl, first, split, last, r0, r1, law, Es, box, False, False, True, force, sums)
        else:
            _rows_kind(ref, disp, rad, nl, first, split, last, r0, r1, law, Es, box, False, False, False, force, sums)
    else:
        we, ws = (mode & 1) != 0, (mode & 2) != 0
        _rows_kind(ref, disp, rad, nl, first, split, last, r0, r1, law, Es, box, we, ws, buffered, force, sums)


@njit(cache=True, inline="always")
def _rows_kind(ref, disp, rad, nl, first, split, last, r0, r1, law, Es, box, we, ws, buffered, force, sums):
    """:func:`_rows`' choice of the loop by the boundary kind."""
    neigh, xoff, xbuf = nl.neigh, nl.xoff, nl.xbuf
    if box.kind == PERIODIC:
        _rows_periodic(
            ref, disp, rad, neigh, xoff, xbuf, first, split, last, r0, r1, law, Es, box, we, ws, buffered, force, sums
        )
    else:
        _rows_walls(
            ref, disp, rad, neigh, xoff, xbuf, first, split, last, r0, r1, law, Es, we, ws, buffered, force, sums
        )


@njit(cache=True, inline="always")
def _buffered(xoff, xbuf, i, m, sp):
    """Cross entry m (>= sp) of row i from the parallel pass's scratch (:class:`VerletList`):
    (touching, f, s, w, k, dx, dy, dz), as :func:`_law_terms` and the separation gave them in pass 1."""
    t = xoff[i] + (m - sp)
    return xbuf[t, 0] != 0.0, xbuf[t, 1], xbuf[t, 2], xbuf[t, 3], xbuf[t, 4], xbuf[t, 5], xbuf[t, 6], xbuf[t, 7]


@njit(cache=True, inline="always")
def _add_to_i(fx, fy, fz, e, fs, ks, c, f, s, w, kp, dx, dy, dz):
    """One touching pair's terms added to row i's running sums (:func:`_rows`)."""
    # repulsion pushes i away from j; the pair's f counted at its row for both grains (ContactSums)
    return fx - s * dx, fy - s * dy, fz - s * dz, e + 0.5 * w, fs + 2.0 * f, ks + kp, c + 2


@njit(cache=True, inline="always")
def _rows_walls(
    ref,
    disp,
    rad,
    neigh,
    xoff,
    xbuf,
    first,
    split,
    last,
    r0,
    r1,
    law,
    Es,
    with_energy,
    with_stiffness,
    buffered,
    force,
    sums,
):
    """:func:`_rows` with walls or no boundary: x_j - x_i = (ref_j - ref_i) + (disp_j - disp_i)."""
    dim = ref.shape[1]
    energy, fsum, nc, ksum = sums.energy, sums.fsum, sums.nc, sums.ksum
    for i in range(r0, r1):
        a, sp, b = first[i], split[i], last[i]
        if a >= b:
            continue  # no pairs: nothing to add, nothing to store
        Ri = rad[i]
        fx = force[i, 0]
        fy = force[i, 1]
        fz = force[i, 2] if dim == 3 else 0.0
        e = energy[i] if with_energy else 0.0
        fs = fsum[i]
        ks = ksum[i] if with_stiffness else 0.0
        c = nc[i]
        for m in range(a, sp):
            j = neigh[m]
            dx = (ref[j, 0] - ref[i, 0]) + (disp[j, 0] - disp[i, 0])
            dy = (ref[j, 1] - ref[i, 1]) + (disp[j, 1] - disp[i, 1])
            dz = 0.0
            if dim == 3:
                dz = (ref[j, 2] - ref[i, 2]) + (disp[j, 2] - disp[i, 2])
            hit, f, s, w, kp = _law_terms(dx, dy, dz, Ri, rad[j], law, Es, with_energy, with_stiffness)
            if not hit:
                continue
            fx, fy, fz, e, fs, ks, c = _add_to_i(fx, fy, fz, e, fs, ks, c, f, s, w, kp, dx, dy, dz)
            force[j, 0] += s * dx  # and j away from i (i's side: _add_to_i)
            force[j, 1] += s * dy
            if dim == 3:
                force[j, 2] += s * dz
            if with_energy:
                energy[j] += 0.5 * w
            if with_stiffness:
                ksum[j] += kp
        if buffered:  # the cross pairs of the parallel pass: grain i's side only
            for m in range(sp, b):
                hit, f, s, w, kp, dx, dy, dz = _buffered(xoff, xbuf, i, m, sp)
                if hit:
                    fx, fy, fz, e, fs, ks, c = _add_to_i(fx, fy, fz, e, fs, ks, c, f, s, w, kp, dx, dy, dz)
        force[i, 0] = fx
        force[i, 1] = fy
        if dim == 3:
            force[i, 2] = fz
        if with_energy:
            energy[i] = e
        fsum[i] = fs
        if with_stiffness:
            ksum[i] = ks
        nc[i] = c


@njit(cache=True, inline="always")
def _rows_periodic(
    ref,
    disp,
    rad,
    neigh,
    xoff,
    xbuf,
    first,
    split,
    last,
    r0,
    r1,
    law,
    Es,
    box,
    with_energy,
    with_stiffness,
    buffered,
    force,
    sums,
):
    """:func:`_rows` in a periodic cell: x_j - x_i = lam ((ref_j - ref_i - image) + (disp_j -
    disp_i)) (:class:`Box`; image in cells of L0), each pair's virial f d_k^2 / r added at its row i."""
    dim = ref.shape[1]
    im = box.image
    l0 = box.lam[0]
    l1 = box.lam[1]
    l2 = box.lam[2] if dim == 3 else 1.0
    c0 = box.wall_ref[1] - box.wall_ref[0]  # the reference cell L0
    c1 = box.wall_ref[3] - box.wall_ref[2]
    c2 = box.wall_ref[5] - box.wall_ref[4] if dim == 3 else 0.0
    energy, fsum, nc, ksum, vir = sums.energy, sums.fsum, sums.nc, sums.ksum, sums.wall_f
    for i in range(r0, r1):
        a, sp, b = first[i], split[i], last[i]
        if a >= b:
            continue  # no pairs: nothing to add, nothing to store
        Ri = rad[i]
        fx = force[i, 0]
        fy = force[i, 1]
        fz = force[i, 2] if dim == 3 else 0.0
        e = energy[i] if with_energy else 0.0
        fs = fsum[i]
        ks = ksum[i] if with_stiffness else 0.0
        c = nc[i]
        vx = vir[i, 1]
        vy = vir[i, 3]
        vz = vir[i, 5] if dim == 3 else 0.0
        for m in range(a, sp):
            j = neigh[m]
            dx = l0 * (((ref[j, 0] - ref[i, 0]) - im[m, 0] * c0) + (disp[j, 0] - disp[i, 0]))
            dy = l1 * (((ref[j, 1] - ref[i, 1]) - im[m, 1] * c1) + (disp[j, 1] - disp[i, 1]))
            dz = 0.0
            if dim == 3:
                dz = l2 * (((ref[j, 2] - ref[i, 2]) - im[m, 2] * c2) + (disp[j, 2] - disp[i, 2]))
            hit, f, s, w, kp = _law_terms(dx, dy, dz, Ri, rad[j], law, Es, with_energy, with_stiffness)
            if not hit:
                continue
            fx, fy, fz, e, fs, ks, c = _add_to_i(fx, fy, fz, e, fs, ks, c, f, s, w, kp, dx, dy, dz)
            vx, vy, vz = vx + s * dx * dx, vy + s * dy * dy, vz + s * dz * dz  # the virial, at its row
            force[j, 0] += s * dx  # and j away from i (i's side: _add_to_i)
            force[j, 1] += s * dy
            if dim == 3:
                force[j, 2] += s * dz
            if with_energy:
                energy[j] += 0.5 * w
            if with_stiffness:
                ksum[j] += kp
        if buffered:  # the cross pairs of the parallel pass: grain i's side only
            for m in range(sp, b):
                hit, f, s, w, kp, dx, dy, dz = _buffered(xoff, xbuf, i, m, sp)
                if hit:
                    fx, fy, fz, e, fs, ks, c = _add_to_i(fx, fy, fz, e, fs, ks, c, f, s, w, kp, dx, dy, dz)
                    vx, vy, vz = vx + s * dx * dx, vy + s * dy * dy, vz + s * dz * dz
        force[i, 0] = fx
        force[i, 1] = fy
        vir[i, 1] = vx
        vir[i, 3] = vy
        if dim == 3:
            force[i, 2] = fz
            vir[i, 5] = vz
        if with_energy:
            energy[i] = e
        fsum[i] = fs
        if with_stiffness:
            ksum[i] = ks
        nc[i] = c


@njit(cache=True)
def _boundary(ref, disp, rad, band, r0, r1, law, Es, box, mode, force, sums):
    """The band's grains among r0..r1 - 1 against the walls (:func:`_wall_pair`), after all
    their pairs; nothing for a periodic cell or no boundary."""
    if box.kind != WALLS:
        return
    t0 = np.searchsorted(band, r0)
    t1 = np.searchsorted(band, r1)
    if mode == 0:  # the usual pass: its flags compiled in
        _boundary_loop(ref, disp, rad, band, t0, t1, law, Es, box, False, False, force, sums)
    else:
        _boundary_loop(ref, disp, rad, band, t0, t1, law, Es, box, (mode & 1) != 0, (mode & 2) != 0, force, sums)


@njit(cache=True, inline="always")
def _boundary_loop(ref, disp, rad, band, t0, t1, law, Es, box, with_energy, with_stiffness, force, sums):
    """The loop of :func:`_boundary` over band[t0:t1], inlined once per set of flags."""
    dim = ref.shape[1]
    for t in range(t0, t1):
        i = band[t]
        for k in range(dim):
            f_lo, f_hi, w, k_lo, k_hi = _wall_pair(
                ref, disp, box.wall_ref, box.wall_disp, i, k, rad[i], law, Es, with_stiffness
            )
            sums.wall_f[i, 2 * k] = f_lo
            sums.wall_f[i, 2 * k + 1] = f_hi
            if with_stiffness:
                sums.ksum[i] += k_lo
                sums.ksum[i] += k_hi
            if with_energy:
                sums.energy[i] += w
            force[i, k] += f_lo - f_hi


@njit(cache=True)
def wall_loads(wall_f, out):
    """Total force of the grains on each wall, summed in grain order (deterministic).

    Parameters
    ----------
    wall_f : ndarray of float64, shape (N, 2D)
        Force of each grain on each wall (:func:`compute_forces`) [E d^(D-1)].
    out : ndarray of float64, shape (2D,)
        Output: their sums over the grains.
    """
    out[:] = 0.0
    for i in range(wall_f.shape[0]):
        for w in range(wall_f.shape[1]):
            out[w] += wall_f[i, w]


@njit(cache=True, inline="always")
def _dashpot(x, v, rad, mass, i, j, gamma_n):
    """(c, r) of the normal dashpot of pair (i, j): the force on i is c (x_j - x_i) / r, with
    c = gamma_n m_eff (v_rel . n) (approaching: vn < 0, pushes i away from j); c = 0 when the
    grains do not overlap.  The same floating-point operations from either side of the pair
    (products of negated differences), so the term on j is exactly the negated term on i."""
    dim = x.shape[1]
    r2 = 0.0
    for k in range(dim):
        d = x[j, k] - x[i, k]
        r2 += d * d
    Rsum = rad[i] + rad[j]
    if r2 >= Rsum * Rsum:
        return 0.0, 1.0
    r = np.sqrt(r2)
    vn = 0.0
    for k in range(dim):
        vn += (v[j, k] - v[i, k]) * (x[j, k] - x[i, k]) / r
    meff = mass[i] * mass[j] / (mass[i] + mass[j])
    return gamma_n * meff * vn, r


@njit(cache=True)
def contact_damping_scatter(x, v, rad, mass, offsets, neighbours, half, gamma_n, force):
    """:func:`contact_damping` by a serial scatter over the pairs j > i of each sorted row:
    each pair's dashpot once, added to i and, negated, to j; each grain receives its pairs in
    ascending neighbour order, the gather's: the same bits.

    Parameters
    ----------
    x, v, rad, mass, offsets, neighbours, gamma_n, force : see contact_damping
    half : ndarray of int64, shape (N,)
        Where each row's neighbours j > i begin (:func:`mechtemp.dem.neighbours.half_starts`).
    """
    n, dim = x.shape
    for i in range(n):
        for m in range(half[i], offsets[i + 1]):
            j = neighbours[m]
            c, r = _dashpot(x, v, rad, mass, i, j, gamma_n)
            if c == 0.0:
                continue
            for k in range(dim):
                fk = c * (x[j, k] - x[i, k]) / r
                force[i, k] += fk
                force[j, k] -= fk


@njit(parallel=True, cache=True)
def contact_damping(x, v, rad, mass, offsets, neighbours, gamma_n, force):
    """Add a normal dashpot -gamma_n m_eff (v_rel . n) n to every overlapping pair, gathered
    per grain (parallel).  Deposition only; the static solver never sees it.

    Parameters
    ----------
    x, v : ndarray of float64, shape (N, D)
        Positions [d] and velocities.
    rad, mass : ndarray of float64, shape (N,)
        Radii [d] and masses.
    offsets, neighbours : ndarray of int64
        The full Verlet list, rows sorted.
    gamma_n : float
        Damping rate [1/time]; m_eff = m_i m_j / (m_i + m_j).
    force : ndarray of float64, shape (N, D)
        The dashpot forces are ADDED to it.
    """
    n, dim = x.shape
    for i in prange(n):
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            c, r = _dashpot(x, v, rad, mass, i, j, gamma_n)
            if c == 0.0:
                continue
            for k in range(dim):
                force[i, k] += c * (x[j, k] - x[i, k]) / r


class ForceField:
    """All forces on grains and walls for one configuration; owns the work arrays.

    Parameters
    ----------
    rad : array_like, shape (N,)
        Radii [d].
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    walls : bool
        Include the 2D container walls.
    dim : int, optional
        Dimension D (sizes ``wall_f``; default 3, resized by :meth:`compute` if needed).

    Attributes
    ----------
    energy, fsum, nc, ksum, wall_f : ndarray
        The per-grain outputs of the last :meth:`compute` (:class:`ContactSums`).
    wall_load : ndarray of float64, shape (2D,)
        The grains' total force on each wall.
    """

    def __init__(self, rad, law: int, Es: float, walls: bool = True, dim: int | None = None):
        self.rad = np.ascontiguousarray(rad, dtype=np.float64)
        self.law = int(law)
        self.Es = float(Es)
        self.walls = walls
        n = len(self.rad)
        self.energy = np.zeros(n)
        self.fsum = np.zeros(n)
        self.nc = np.zeros(n, dtype=np.int64)
        self.ksum = np.zeros(n)
        self.wall_f = np.zeros((n, 2 * (dim or 3)))
        self.wall_load = np.zeros(2 * (dim or 3))

    @property
    def sums(self) -> ContactSums:
        """The work arrays as one :class:`ContactSums` (the same arrays, not copies)."""
        return ContactSums(self.energy, self.fsum, self.nc, self.ksum, self.wall_f)

    def compute(self, ref, disp, offsets, neighbours, wall_ref, wall_disp, force, nl=None):
        """Contact forces, energy and wall loads (:func:`compute_forces`, energy and stiffness on).

        Parameters
        ----------
        ref, disp : ndarray of float64, shape (N, D)
            Reference positions and displacements [d].
        offsets, neighbours : ndarray of int64
            The full Verlet list, rows sorted.
        wall_ref, wall_disp : ndarray of float64, shape (2D,)
            Wall reference positions and displacements [d].
        force : ndarray of float64, shape (N, D)
            Output: the contact force on each grain.
        nl : VerletList, optional
            The same list as :func:`verlet_list` made it (made here when not given).

        Returns
        -------
        energy : float
            Total elastic energy [E d^D].
        wall_load : ndarray of float64, shape (2D,)
            A copy of the grains' total force on each wall.
        """
        if nl is None:
            nl = verlet_list(offsets, neighbours, ref, 0.0)
        dim = ref.shape[1]
        if self.wall_f.shape[1] != 2 * dim:
            self.wall_f = np.zeros((len(self.rad), 2 * dim))
            self.wall_load = np.zeros(2 * dim)
        box = walls_box(wall_ref, wall_disp, WALLS if self.walls else NONE)
        compute_forces(ref, disp, self.rad, nl, self.law, self.Es, box, force, self.sums, 3)
        wall_loads(self.wall_f, self.wall_load)
        return float(self.energy.sum()), self.wall_load.copy()

    def mean_contact_force(self) -> float:
        """f-bar of the last :meth:`compute`.

        Returns
        -------
        float
            The mean grain-grain contact force [E d^(D-1)] (0 if there is no contact).
        """
        n = int(self.nc.sum())
        return float(self.fsum.sum() / n) if n else 0.0


EXTREMES_BLOCK = 8_192  # rows per block of overlap_extremes (lists of fewer rows: one serial pass)


def overlap_extremes(ref, disp, rad, offsets, neighbours, law, box, out):
    """Largest overlaps and contacts beyond the contact law's range (validity checks).

    Parameters
    ----------
    ref, disp : ndarray of float64, shape (N, D)
        Reference positions and displacements [d].
    rad : ndarray of float64, shape (N,)
        Radii [d].
    offsets, neighbours : ndarray of int64
        The full Verlet list, rows sorted.
    law : int
        Contact-law id.
    box : Box
        The boundary (the walls' positions; a periodic cell's stretch and the list's images).
    out : ndarray of float64, shape (11,)
        Output, the slots named in :data:`EXTREMES` (overlaps and distances in d; grain and
        wall indices as floats, -1 where there is none).

    A contact is *collapsed* when the centre of one body lies inside the other: a pair at
    r <= max(R1, R2), a grain-wall contact at h <= 0 (centre on or beyond the wall plane).
    That line is well beyond any contact law's validity (~0.1 d) and just before the laws
    break down: the geometric laws (paper2d, paper3d) stop growing with the overlap at
    r^2 = |R1^2 - R2^2| (< max(R)^2) and at h = 0, their wall force turns attractive past
    h = -R, and at r = 0 no law has a direction (NaN).  ``law`` is accepted for future
    law-specific limits.  Run by ``relax`` once per chunk (100 iterations by default), not
    in the hot loop: the rows in blocks of :data:`EXTREMES_BLOCK`, in parallel, then the
    blocks in order, so that every slot names the first extreme in row order, as one serial
    pass would (:func:`_extremes_rows`), on any number of threads.
    """
    n = ref.shape[0]
    nblk = (n + EXTREMES_BLOCK - 1) // EXTREMES_BLOCK
    if nblk <= 1 or numba.get_num_threads() == 1:
        _extremes_rows(ref, disp, rad, offsets, neighbours, box, 0, n, out)
        return
    part = np.empty((nblk, out.shape[0]))
    _extremes_blocks(ref, disp, rad, offsets, neighbours, box, part)
    _merge_extremes(part, out)


@njit(parallel=True, cache=True)
def _extremes_blocks(ref, disp, rad, offsets, neighbours, box, part):
    n = ref.shape[0]
    for b in prange(part.shape[0]):
        r0 = b * EXTREMES_BLOCK
        _extremes_rows(ref, disp, rad, offsets, neighbours, box, r0, min(n, r0 + EXTREMES_BLOCK), part[b])


@njit(cache=True)
def _merge_extremes(part, out):
    """The blocks' extremes in block order: a later block's replaces a maximum only when
    larger, and a "first" slot only when still empty (the serial pass's rule).  Slots as in
    :data:`EXTREMES`: 0-2 the pair overlap and its grains, 3-5 the wall overlap, its grain and
    wall, 6, 7, 10 the collapsed pair and its distance, 8, 9 the grain beyond a wall."""
    for k in range(out.shape[0]):
        out[k] = part[0, k]
    for b in range(1, part.shape[0]):
        if part[b, 0] > out[0]:
            out[0], out[1], out[2] = part[b, 0], part[b, 1], part[b, 2]
        if part[b, 3] > out[3]:
            out[3], out[4], out[5] = part[b, 3], part[b, 4], part[b, 5]
        if out[6] < 0.0 and part[b, 6] >= 0.0:
            out[6], out[7], out[10] = part[b, 6], part[b, 7], part[b, 10]
        if out[8] < 0.0 and part[b, 8] >= 0.0:
            out[8], out[9] = part[b, 8], part[b, 9]


@njit(cache=True)
def _extremes_rows(ref, disp, rad, offsets, neighbours, box, r0, r1, out):
    """:func:`overlap_extremes` over rows r0..r1 - 1, into ``out``."""
    if box.kind == PERIODIC:
        _extremes_loop(ref, disp, rad, offsets, neighbours, box, r0, r1, out, True)
    else:
        _extremes_loop(ref, disp, rad, offsets, neighbours, box, r0, r1, out, False)


@njit(cache=True, inline="always")
def _extremes_loop(ref, disp, rad, offsets, neighbours, box, r0, r1, out, periodic):
    """The loop of :func:`_extremes_rows`, inlined once per boundary kind (the walls' loop
    then carries no test of the box: at 1e5 spheres it runs in half the time), the extremes
    kept in local variables until the end.  The square root is taken for touching pairs only
    (an overlap > 0), which leaves the results as they are."""
    dim = ref.shape[1]
    pair_ov, pair_i, pair_j = 0.0, -1, -1
    wall_ov, wall_i, wall_w = 0.0, -1, -1
    col_i, col_j, col_r = -1, -1, -1.0
    bey_i, bey_w = -1, -1
    wall_ref, wall_disp = box.wall_ref, box.wall_disp
    for i in range(r0, r1):
        Ri = rad[i]
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            if j <= i:
                continue
            if periodic:
                dx, dy, dz = _separation(ref, disp, i, j, m, box)
            else:  # without _separation's test of the box in the loop
                dx, dy, dz = _walls_separation(ref, disp, i, j)
            r2 = dx * dx + dy * dy + dz * dz
            Rj = rad[j]
            Rsum = Ri + Rj
            if r2 < Rsum * Rsum:
                ov = Rsum - np.sqrt(r2)
                if ov > pair_ov:
                    pair_ov, pair_i, pair_j = ov, i, j
            Rmax = max(Ri, Rj)
            if col_i < 0 and not r2 > Rmax * Rmax:  # also catches NaN
                col_i, col_j, col_r = i, j, np.sqrt(r2)
        if box.kind != WALLS:
            continue
        for k in range(dim):
            h_lo = (ref[i, k] - wall_ref[2 * k]) + (disp[i, k] - wall_disp[2 * k])
            h_hi = (wall_ref[2 * k + 1] - ref[i, k]) + (wall_disp[2 * k + 1] - disp[i, k])
            if Ri - h_lo > wall_ov:
                wall_ov, wall_i, wall_w = Ri - h_lo, i, 2 * k
            if Ri - h_hi > wall_ov:
                wall_ov, wall_i, wall_w = Ri - h_hi, i, 2 * k + 1
            if bey_i < 0 and not h_lo > 0.0:  # also catches NaN
                bey_i, bey_w = i, 2 * k
            if bey_i < 0 and not h_hi > 0.0:
                bey_i, bey_w = i, 2 * k + 1
    out[0], out[1], out[2] = pair_ov, pair_i, pair_j
    out[3], out[4], out[5] = wall_ov, wall_i, wall_w
    out[6], out[7], out[8], out[9], out[10] = col_i, col_j, bey_i, bey_w, col_r
