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
  the real separation of a pair is ``lam_k ((ref_j - ref_i - image) + (disp_j - disp_i))_k``
  with lam_k = L_k / L0_k and ``image`` the pair's periodic shift (a multiple of L0_k, exact,
  stored in the Verlet list at its build).  There are no wall contacts; ``wall_f[i, 2k+1]``
  holds grain i's share of the pair virial sum_pairs f d_k^2 / r (half of each of its pairs),
  from which the minimiser takes the cell's generalised forces (:mod:`mechtemp.dem.fire_kernels`).
* ``NONE``: grains only.

Two kernels compute the same forces, bit for bit: with several threads a per-grain *gather*
over the full Verlet list (no write races; each pair is evaluated from both sides), with one
thread a *scatter* over the upper half of the same list (each pair's distance once, Newton's
third law).  The scatter adds the contributions to each grain in ascending neighbour order,
the gather's order, and evaluates each pair's law once (the laws are symmetric in the two
radii to the last bit), so the two agree to the last bit (tests/test_forces.py): results do
not depend on the thread count.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from mechtemp.dem.contact import pair_force, pair_force_energy, pair_stiffness, wall_force_energy, wall_stiffness
from mechtemp.dem.neighbours import half_starts

QUANTUM = 2.0**-40
SCATTER = 4  # mode bit of compute_forces: use the serial half-list scatter (see kernel_mode)
WALL_NAMES = ("x lo", "x hi", "y lo", "y hi", "z lo", "z hi")  # wall 2k: lower, 2k+1: upper of axis k
NONE, WALLS, PERIODIC = 0, 1, 2  # Box.kind
BOUNDARIES = {"walls": WALLS, "periodic": PERIODIC}
NO_IMAGE = np.zeros((0, 3))  # the image array of a list without periodic shifts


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
    image : ndarray of float64, shape (M, D)
        Periodic: each Verlet entry's image shift in reference-cell units (a multiple of
        L0_k): the separation of entry m of row i is x_j - x_i - image[m]; (0, D) otherwise.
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
    image : ndarray of float64, shape (offsets[N], D) or (0, D)
        The periodic image shift of every entry (:class:`Box`); empty without periodic cell.
    """

    offsets: np.ndarray
    neigh: np.ndarray
    half: np.ndarray
    at_build: np.ndarray
    skin: float
    image: np.ndarray = NO_IMAGE


class ContactSums(NamedTuple):
    """The per-grain outputs of :func:`compute_forces` besides the force (the work arrays of
    :class:`ForceField`; a numba-compatible named tuple).

    Attributes
    ----------
    energy : ndarray of float64, shape (N,)
        Grain i's wall-contact energy plus half its grain-contact energy [E d^D].
    fsum : ndarray of float64, shape (N,)
        Sum of its grain-contact force magnitudes [E d^(D-1)].
    nc : ndarray of int64, shape (N,)
        Its number of grain-grain contacts.
    ksum : ndarray of float64, shape (N,)
        Sum of the stiffnesses of all its contacts, walls included [E d^(D-2)].
    wall_f : ndarray of float64, shape (N, 2D)
        The force it exerts on each wall [E d^(D-1)].
    """

    energy: np.ndarray
    fsum: np.ndarray
    nc: np.ndarray
    ksum: np.ndarray
    wall_f: np.ndarray


def kernel_mode(mode: int = 3) -> int:
    """The force-kernel mode for the current numba thread count.

    Parameters
    ----------
    mode : int
        Bits of :func:`compute_forces`: 1 energy, 2 stiffness.

    Returns
    -------
    int
        ``mode`` plus the :data:`SCATTER` bit when numba runs on one thread (the half-list
        scatter is then the faster kernel, each pair once); with more threads ``mode`` as it
        is (the parallel gather).  Either gives the same bits.  Decided in Python (numba's
        thread query is not cacheable).
    """
    return mode | (SCATTER if numba.get_num_threads() == 1 else 0)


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
        im, lam = box.image, box.lam
        dx = lam[0] * (((ref[j, 0] - ref[i, 0]) - im[m, 0]) + (disp[j, 0] - disp[i, 0]))
        dy = lam[1] * (((ref[j, 1] - ref[i, 1]) - im[m, 1]) + (disp[j, 1] - disp[i, 1]))
        if dim == 3:
            dz = lam[2] * (((ref[j, 2] - ref[i, 2]) - im[m, 2]) + (disp[j, 2] - disp[i, 2]))
    else:
        dx = (ref[j, 0] - ref[i, 0]) + (disp[j, 0] - disp[i, 0])
        dy = (ref[j, 1] - ref[i, 1]) + (disp[j, 1] - disp[i, 1])
        if dim == 3:
            dz = (ref[j, 2] - ref[i, 2]) + (disp[j, 2] - disp[i, 2])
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
def compute_forces(
    ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode=3
):
    """All contact forces on every grain, grain-grain and with the boundary.

    The serial half-list scatter (:func:`forces_scatter`) if ``mode`` has the :data:`SCATTER`
    bit (:func:`kernel_mode` sets it on one thread), else the parallel full-list gather
    (:func:`forces_gather`); both give identical results.

    Parameters
    ----------
    ref, disp : ndarray of float64, shape (N, D)
        Reference positions (quantised, :func:`quantise`) and displacements [d] (periodic:
        in the reference cell, :class:`Box`).
    rad : ndarray of float64, shape (N,)
        Radii [d].
    offsets, neighbours : ndarray of int64
        The full Verlet list, CSR, rows sorted (:func:`mechtemp.dem.neighbours.build_verlet`).
    half : ndarray of int64, shape (N,)
        Where each row's neighbours j > i begin (:func:`mechtemp.dem.neighbours.half_starts`;
        the scatter reads only those, the gather ignores it).
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    box : Box
        The boundary: walls, a periodic cell (with the list's image shifts) or none.
    force : ndarray of float64, shape (N, D)
        Output: total contact force on each grain [E d^(D-1)] (real, not scaled, coordinates).
    energy, fsum, nc, ksum, wall_f : ndarray
        Outputs, as :class:`ContactSums` describes them; ``energy.sum()`` is the total elastic
        energy.  Periodic: ``wall_f[i, 2k+1]`` is grain i's half of its pairs' virial
        f d_k^2 / r, ``wall_f[i, 2k]`` 0.
    mode : int
        Bit 1: compute ``energy`` (else it is left at 0); bit 2: compute ``ksum`` (else left
        at 0); :data:`SCATTER`: the serial scatter.  The minimiser needs neither energy nor
        stiffness on most iterations.

    Returns
    -------
    None
        Everything is written into the output arrays.
    """
    if mode & SCATTER:
        forces_scatter(
            ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode
        )
    else:
        forces_gather(
            ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode
        )


@njit(cache=True)
def forces_scatter(
    ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode=3
):
    """:func:`compute_forces` by a serial scatter over the pairs j > i of each sorted row.

    Grain k receives the pairs (i, k), i < k, while rows i < k are processed (ascending i),
    then its own pairs (k, j), j > k, ascending: the gather's order.  Separations are
    evaluated once per pair (x_i - x_j is exactly -(x_j - x_i) in floating point), and so is
    the law (symmetric in the two radii to the last bit, :func:`mechtemp.dem.contact.pair_force`):
    the gather, which evaluates every pair from both sides, gets the same bits.  The boundary
    picks the loop once per call (a loop of its own each, so that neither pays for the other's
    branches in its inner loop).

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, half, law, Es, box : see compute_forces
    force, energy, fsum, nc, ksum, wall_f, mode : see compute_forces
    """
    if box.kind == PERIODIC:
        _scatter_periodic(
            ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode
        )
    else:
        _scatter_walls(
            ref,
            disp,
            rad,
            offsets,
            neighbours,
            half,
            law,
            Es,
            box.wall_ref,
            box.wall_disp,
            box.kind == WALLS,
            force,
            energy,
            fsum,
            nc,
            ksum,
            wall_f,
            mode,
        )


@njit(cache=True)
def forces_gather(
    ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode=3
):
    """:func:`compute_forces` gathered per grain over the full list (no write races); parallel.

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, half, law, Es, box : see compute_forces
        ``half`` is ignored.
    force, energy, fsum, nc, ksum, wall_f, mode : see compute_forces
    """
    if box.kind == PERIODIC:
        _gather_periodic(
            ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode
        )
    else:
        _gather_walls(
            ref,
            disp,
            rad,
            offsets,
            neighbours,
            half,
            law,
            Es,
            box.wall_ref,
            box.wall_disp,
            box.kind == WALLS,
            force,
            energy,
            fsum,
            nc,
            ksum,
            wall_f,
            mode,
        )


@njit(cache=True)
def _scatter_walls(
    ref,
    disp,
    rad,
    offsets,
    neighbours,
    half,
    law,
    Es,
    wall_ref,
    wall_disp,
    use_walls,
    force,
    energy,
    fsum,
    nc,
    ksum,
    wall_f,
    mode=3,
):
    """:func:`forces_scatter` with walls (or no boundary): the pair loop without periodic images.

    Grain k receives the pairs (i, k), i < k, while rows i < k are processed (ascending i),
    then its own pairs (k, j), j > k, ascending: the gather's order.  Separations are
    evaluated once per pair (x_i - x_j is exactly -(x_j - x_i) in floating point), and so is
    the law (symmetric in the two radii to the last bit, :func:`mechtemp.dem.contact.pair_force`):
    the gather, which evaluates every pair from both sides, gets the same bits.

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls : see compute_forces
    force, energy, fsum, nc, ksum, wall_f, mode : see compute_forces
    """
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    n, dim = ref.shape
    for i in range(n):
        for k in range(dim):
            force[i, k] = 0.0
        energy[i] = 0.0
        fsum[i] = 0.0
        nc[i] = 0
        ksum[i] = 0.0
    for i in range(n):
        Ri = rad[i]
        end = offsets[i + 1]
        # grain i's sums so far (pairs with rows < i), continued in registers: its own row
        # writes only to j > i, never to i
        fx = force[i, 0]
        fy = force[i, 1]
        fz = force[i, 2] if dim == 3 else 0.0
        e = energy[i]
        fs = fsum[i]
        ks = ksum[i]
        c = nc[i]
        for m in range(half[i], end):
            j = neighbours[m]
            dx = (ref[j, 0] - ref[i, 0]) + (disp[j, 0] - disp[i, 0])
            dy = (ref[j, 1] - ref[i, 1]) + (disp[j, 1] - disp[i, 1])
            dz = 0.0
            if dim == 3:
                dz = (ref[j, 2] - ref[i, 2]) + (disp[j, 2] - disp[i, 2])
            r2 = dx * dx + dy * dy + dz * dz
            Rj = rad[j]
            Rsum = Ri + Rj
            if r2 >= Rsum * Rsum:
                continue
            r = np.sqrt(r2)
            if with_energy:
                f, w = pair_force_energy(law, r, Ri, Rj, Es)
                e += 0.5 * w
                energy[j] += 0.5 * w
            else:
                f = pair_force(law, r, Ri, Rj, Es)
            s = f / r
            fx -= s * dx  # repulsion pushes i away from j ...
            fy -= s * dy
            force[j, 0] += s * dx  # ... and j away from i
            force[j, 1] += s * dy
            if dim == 3:
                fz -= s * dz
                force[j, 2] += s * dz
            fs += f
            fsum[j] += f
            if with_stiffness:
                kp = pair_stiffness(law, r, Ri, Rj, Es)
                ks += kp
                ksum[j] += kp
            c += 1
            nc[j] += 1
        force[i, 0] = fx
        force[i, 1] = fy
        if dim == 3:
            force[i, 2] = fz
        energy[i] = e
        fsum[i] = fs
        ksum[i] = ks
        nc[i] = c
    if use_walls:
        for i in range(n):
            for k in range(dim):
                f_lo, f_hi, w, k_lo, k_hi = _wall_pair(
                    ref, disp, wall_ref, wall_disp, i, k, rad[i], law, Es, with_stiffness
                )
                wall_f[i, 2 * k] = f_lo
                wall_f[i, 2 * k + 1] = f_hi
                if with_stiffness:
                    ksum[i] += k_lo
                    ksum[i] += k_hi
                if with_energy:
                    energy[i] += w
                force[i, k] += f_lo - f_hi


@njit(parallel=True, cache=True)
def _gather_walls(
    ref,
    disp,
    rad,
    offsets,
    neighbours,
    half,
    law,
    Es,
    wall_ref,
    wall_disp,
    use_walls,
    force,
    energy,
    fsum,
    nc,
    ksum,
    wall_f,
    mode=3,
):
    """:func:`forces_gather` with walls (or no boundary); parallel.

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls : see compute_forces
        ``half`` is ignored.
    force, energy, fsum, nc, ksum, wall_f, mode : see compute_forces
    """
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    n, dim = ref.shape
    for i in prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        e = 0.0
        fs = 0.0
        ks = 0.0
        c = 0
        Ri = rad[i]
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            dx = (ref[j, 0] - ref[i, 0]) + (disp[j, 0] - disp[i, 0])
            dy = (ref[j, 1] - ref[i, 1]) + (disp[j, 1] - disp[i, 1])
            dz = 0.0
            if dim == 3:
                dz = (ref[j, 2] - ref[i, 2]) + (disp[j, 2] - disp[i, 2])
            r2 = dx * dx + dy * dy + dz * dz
            Rsum = Ri + rad[j]
            if r2 >= Rsum * Rsum:
                continue
            r = np.sqrt(r2)
            if with_energy:
                f, w = pair_force_energy(law, r, Ri, rad[j], Es)
                e += 0.5 * w
            else:
                f = pair_force(law, r, Ri, rad[j], Es)
            s = f / r
            fx -= s * dx  # repulsion pushes i away from j
            fy -= s * dy
            fz -= s * dz
            fs += f
            if with_stiffness:
                ks += pair_stiffness(law, r, Ri, rad[j], Es)
            c += 1
        if use_walls:
            for k in range(dim):
                f_lo, f_hi, w, k_lo, k_hi = _wall_pair(
                    ref, disp, wall_ref, wall_disp, i, k, Ri, law, Es, with_stiffness
                )
                wall_f[i, 2 * k] = f_lo
                wall_f[i, 2 * k + 1] = f_hi
                if with_stiffness:
                    ks += k_lo
                    ks += k_hi
                if with_energy:
                    e += w
                if k == 0:
                    fx += f_lo - f_hi
                elif k == 1:
                    fy += f_lo - f_hi
                else:
                    fz += f_lo - f_hi
        force[i, 0] = fx
        force[i, 1] = fy
        if dim == 3:
            force[i, 2] = fz
        energy[i] = e
        fsum[i] = fs
        nc[i] = c
        ksum[i] = ks


@njit(cache=True)
def _scatter_periodic(
    ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode=3
):
    """:func:`forces_scatter` in a periodic cell: separations by the list's image shifts and the
    cell's stretch (:func:`_separation`), each pair's virial shared by its two grains.

    Grain k receives the pairs (i, k), i < k, while rows i < k are processed (ascending i),
    then its own pairs (k, j), j > k, ascending: the gather's order.  Separations are
    evaluated once per pair (x_i - x_j is exactly -(x_j - x_i) in floating point), and so is
    the law (symmetric in the two radii to the last bit, :func:`mechtemp.dem.contact.pair_force`):
    the gather, which evaluates every pair from both sides, gets the same bits.

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, half, law, Es, box : see compute_forces
    force, energy, fsum, nc, ksum, wall_f, mode : see compute_forces
    """
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    n, dim = ref.shape
    im = box.image
    l0 = box.lam[0]
    l1 = box.lam[1]
    l2 = box.lam[2] if dim == 3 else 1.0
    for i in range(n):
        for k in range(dim):
            force[i, k] = 0.0
        energy[i] = 0.0
        fsum[i] = 0.0
        nc[i] = 0
        ksum[i] = 0.0
    for i in range(n):
        for w in range(2 * dim):
            wall_f[i, w] = 0.0
    for i in range(n):
        Ri = rad[i]
        end = offsets[i + 1]
        # grain i's sums so far (pairs with rows < i), continued in registers: its own row
        # writes only to j > i, never to i
        fx = force[i, 0]
        fy = force[i, 1]
        fz = force[i, 2] if dim == 3 else 0.0
        e = energy[i]
        fs = fsum[i]
        ks = ksum[i]
        c = nc[i]
        vx = wall_f[i, 1]
        vy = wall_f[i, 3]
        vz = wall_f[i, 5] if dim == 3 else 0.0
        for m in range(half[i], end):
            j = neighbours[m]
            dx = l0 * (((ref[j, 0] - ref[i, 0]) - im[m, 0]) + (disp[j, 0] - disp[i, 0]))
            dy = l1 * (((ref[j, 1] - ref[i, 1]) - im[m, 1]) + (disp[j, 1] - disp[i, 1]))
            dz = 0.0
            if dim == 3:
                dz = l2 * (((ref[j, 2] - ref[i, 2]) - im[m, 2]) + (disp[j, 2] - disp[i, 2]))
            r2 = dx * dx + dy * dy + dz * dz
            Rj = rad[j]
            Rsum = Ri + Rj
            if r2 >= Rsum * Rsum:
                continue
            r = np.sqrt(r2)
            if with_energy:
                f, w = pair_force_energy(law, r, Ri, Rj, Es)
                e += 0.5 * w
                energy[j] += 0.5 * w
            else:
                f = pair_force(law, r, Ri, Rj, Es)
            s = f / r
            fx -= s * dx  # repulsion pushes i away from j ...
            fy -= s * dy
            force[j, 0] += s * dx  # ... and j away from i
            force[j, 1] += s * dy
            if dim == 3:
                fz -= s * dz
                force[j, 2] += s * dz
            hx = 0.5 * s * dx * dx
            hy = 0.5 * s * dy * dy
            vx += hx
            vy += hy
            wall_f[j, 1] += hx
            wall_f[j, 3] += hy
            if dim == 3:
                hz = 0.5 * s * dz * dz
                vz += hz
                wall_f[j, 5] += hz
            fs += f
            fsum[j] += f
            if with_stiffness:
                kp = pair_stiffness(law, r, Ri, Rj, Es)
                ks += kp
                ksum[j] += kp
            c += 1
            nc[j] += 1
        force[i, 0] = fx
        force[i, 1] = fy
        if dim == 3:
            force[i, 2] = fz
        energy[i] = e
        fsum[i] = fs
        ksum[i] = ks
        nc[i] = c
        wall_f[i, 1] = vx
        wall_f[i, 3] = vy
        if dim == 3:
            wall_f[i, 5] = vz


@njit(parallel=True, cache=True)
def _gather_periodic(
    ref, disp, rad, offsets, neighbours, half, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode=3
):
    """:func:`forces_gather` in a periodic cell (:func:`_scatter_periodic`); parallel.

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, half, law, Es, box : see compute_forces
        ``half`` is ignored.
    force, energy, fsum, nc, ksum, wall_f, mode : see compute_forces
    """
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    n, dim = ref.shape
    im = box.image
    l0 = box.lam[0]
    l1 = box.lam[1]
    l2 = box.lam[2] if dim == 3 else 1.0
    for i in prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        e = 0.0
        fs = 0.0
        ks = 0.0
        vx = 0.0
        vy = 0.0
        vz = 0.0
        c = 0
        Ri = rad[i]
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            dx = l0 * (((ref[j, 0] - ref[i, 0]) - im[m, 0]) + (disp[j, 0] - disp[i, 0]))
            dy = l1 * (((ref[j, 1] - ref[i, 1]) - im[m, 1]) + (disp[j, 1] - disp[i, 1]))
            dz = 0.0
            if dim == 3:
                dz = l2 * (((ref[j, 2] - ref[i, 2]) - im[m, 2]) + (disp[j, 2] - disp[i, 2]))
            r2 = dx * dx + dy * dy + dz * dz
            Rsum = Ri + rad[j]
            if r2 >= Rsum * Rsum:
                continue
            r = np.sqrt(r2)
            if with_energy:
                f, w = pair_force_energy(law, r, Ri, rad[j], Es)
                e += 0.5 * w
            else:
                f = pair_force(law, r, Ri, rad[j], Es)
            s = f / r
            fx -= s * dx  # repulsion pushes i away from j
            fy -= s * dy
            fz -= s * dz
            vx += 0.5 * s * dx * dx
            vy += 0.5 * s * dy * dy
            vz += 0.5 * s * dz * dz
            fs += f
            if with_stiffness:
                ks += pair_stiffness(law, r, Ri, rad[j], Es)
            c += 1
        for k in range(dim):
            wall_f[i, 2 * k] = 0.0
        wall_f[i, 1] = vx
        wall_f[i, 3] = vy
        if dim == 3:
            wall_f[i, 5] = vz
        force[i, 0] = fx
        force[i, 1] = fy
        if dim == 3:
            force[i, 2] = fz
        energy[i] = e
        fsum[i] = fs
        nc[i] = c
        ksum[i] = ks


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

    def compute(self, ref, disp, offsets, neighbours, wall_ref, wall_disp, force, half=None):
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
        half : ndarray of int64, shape (N,), optional
            The list's :func:`~mechtemp.dem.neighbours.half_starts` (computed here when not given).

        Returns
        -------
        energy : float
            Total elastic energy [E d^D].
        wall_load : ndarray of float64, shape (2D,)
            A copy of the grains' total force on each wall.
        """
        if half is None:
            half = half_starts(offsets, neighbours)
        dim = ref.shape[1]
        if self.wall_f.shape[1] != 2 * dim:
            self.wall_f = np.zeros((len(self.rad), 2 * dim))
            self.wall_load = np.zeros(2 * dim)
        box = walls_box(wall_ref, wall_disp, WALLS if self.walls else NONE)
        compute_forces(
            ref,
            disp,
            self.rad,
            offsets,
            neighbours,
            half,
            self.law,
            self.Es,
            box,
            force,
            self.energy,
            self.fsum,
            self.nc,
            self.ksum,
            self.wall_f,
            kernel_mode(3),
        )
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


def close_pairs(x, rad, gap: float = 0.0, skin: float = 0.0, cell=None):
    """Grain pairs of configuration ``x`` whose surfaces are closer than ``gap``.

    Parameters
    ----------
    x : ndarray of float64, shape (N, D)
        Positions [d].
    rad : ndarray of float64, shape (N,)
        Radii [d].
    gap : float
        Largest surface gap [d]: pairs with overlap R_i + R_j - r > -gap (0: the overlapping pairs).
    skin : float
        Skin of the neighbour list searched [d] (at least ``gap`` is used).
    cell : tuple of array_like, optional
        ``(lo, hi)`` of a periodic cell [d]: pairs and branch vectors by minimum image.

    Returns
    -------
    i, j : ndarray of int64, shape (M,)
        The pairs, i < j, sorted by (i, j).
    r, overlap : ndarray of float64, shape (M,)
        Centre distance and overlap [d].
    branch : ndarray of float64, shape (M, D)
        x_j - x_i [d] (periodic: of the nearest image of j).
    """
    from mechtemp.dem.neighbours import build_verlet, build_verlet_periodic

    x = np.asarray(x, dtype=np.float64)
    if cell is None:
        offsets, neigh = build_verlet(x, rad, max(gap, skin))
        image = np.zeros((len(neigh), x.shape[1]))
    else:
        lo, hi = np.asarray(cell[0], float), np.asarray(cell[1], float)
        offsets, neigh, image = build_verlet_periodic(x, rad, max(gap, skin), np.ravel(np.stack([lo, hi], axis=1)))
    ii = np.repeat(np.arange(len(rad)), np.diff(offsets))
    keep = ii < neigh
    i, j = ii[keep], neigh[keep]
    branch = (x[j] - x[i]) - image[keep]
    r = np.linalg.norm(branch, axis=1)
    overlap = rad[i] + rad[j] - r
    close = overlap > -gap
    order = np.lexsort((j[close], i[close]))
    return i[close][order], j[close][order], r[close][order], overlap[close][order], branch[close][order]


def contact_list(x, rad, law: int, Es: float, skin: float = 0.0, cell=None):
    """Every grain-grain contact of configuration ``x``.

    Parameters
    ----------
    x : ndarray of float64, shape (N, D)
        Positions [d].
    rad : ndarray of float64, shape (N,)
        Radii [d].
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    skin : float
        Skin of the neighbour list searched [d].
    cell : tuple of array_like, optional
        ``(lo, hi)`` of a periodic cell [d] (minimum image, :func:`close_pairs`).

    Returns
    -------
    i, j : ndarray of int64, shape (M,)
        The contacts, i < j, sorted by (i, j).
    force : ndarray of float64, shape (M,)
        Normal force magnitude [E d^(D-1)].
    overlap : ndarray of float64, shape (M,)
        R_i + R_j - r [d].
    branch : ndarray of float64, shape (M, D)
        x_j - x_i [d].
    """
    i, j, r, overlap, branch = close_pairs(x, rad, 0.0, skin, cell)
    f = np.array([pair_force_energy(law, r[k], rad[i[k]], rad[j[k]], Es)[0] for k in range(len(r))])
    return i, j, f if len(f) else np.zeros(0), overlap, branch


def wall_contact_list(x, rad, lo, hi, law: int, Es: float):
    """Every grain-wall contact.

    Parameters
    ----------
    x : ndarray of float64, shape (N, D)
        Positions [d].
    rad : ndarray of float64, shape (N,)
        Radii [d].
    lo, hi : ndarray of float64, shape (D,)
        Lower and upper wall of each axis [d].
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    grain, wall : ndarray of int64, shape (M,)
        The contacts, sorted by (grain, wall); wall 2k is axis k's lower, 2k+1 its upper wall.
    force : ndarray of float64, shape (M,)
        Normal force magnitude [E d^(D-1)].
    overlap : ndarray of float64, shape (M,)
        R - h, h the centre's distance to the wall plane [d].
    """
    dim = x.shape[1]
    g, w, f, ov = [], [], [], []
    for k in range(dim):
        for side, h in ((0, x[:, k] - lo[k]), (1, hi[k] - x[:, k])):
            idx = np.nonzero(h < rad)[0]
            for i in idx:
                g.append(i)
                w.append(2 * k + side)
                f.append(wall_force_energy(law, h[i], rad[i], Es)[0])
                ov.append(rad[i] - h[i])
    order = np.lexsort((np.asarray(w, dtype=np.int64), np.asarray(g, dtype=np.int64)))
    return (
        np.asarray(g, dtype=np.int64)[order],
        np.asarray(w, dtype=np.int64)[order],
        np.asarray(f, dtype=float)[order],
        np.asarray(ov, dtype=float)[order],
    )


@njit(cache=True)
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
        Output: [largest grain-grain overlap, its i, its j, largest grain-wall overlap, its
        grain, its wall, first collapsed pair's i (-1 if none), its j, first grain whose centre
        is on or beyond a wall plane (-1 if none), that wall, the collapsed pair's centre
        distance].  Overlaps and distances in d.

    A contact is *collapsed* when the centre of one body lies inside the other: a pair at
    r <= max(R1, R2), a grain-wall contact at h <= 0 (centre on or beyond the wall plane).
    That line is well beyond any contact law's validity (~0.1 d) and just before the laws
    break down: the geometric laws (paper2d, paper3d) stop growing with the overlap at
    r^2 = |R1^2 - R2^2| (< max(R)^2) and at h = 0, their wall force turns attractive past
    h = -R, and at r = 0 no law has a direction (NaN).  ``law`` is accepted for future
    law-specific limits.  Serial: run once per chunk, not in the hot loop.
    """
    n, dim = ref.shape
    for k in range(11):
        out[k] = -1.0
    out[0] = 0.0
    out[3] = 0.0
    wall_ref, wall_disp = box.wall_ref, box.wall_disp
    for i in range(n):
        Ri = rad[i]
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            if j <= i:
                continue
            dx, dy, dz = _separation(ref, disp, i, j, m, box)
            r2 = dx * dx + dy * dy + dz * dz
            Rj = rad[j]
            ov = Ri + Rj - np.sqrt(r2)
            if ov > out[0]:
                out[0] = ov
                out[1] = i
                out[2] = j
            Rmax = max(Ri, Rj)
            if out[6] < 0.0 and not r2 > Rmax * Rmax:  # also catches NaN
                out[6] = i
                out[7] = j
                out[10] = np.sqrt(r2)
        if box.kind != WALLS:
            continue
        for k in range(dim):
            h_lo = (ref[i, k] - wall_ref[2 * k]) + (disp[i, k] - wall_disp[2 * k])
            h_hi = (wall_ref[2 * k + 1] - ref[i, k]) + (wall_disp[2 * k + 1] - disp[i, k])
            for w, h in ((2 * k, h_lo), (2 * k + 1, h_hi)):
                if Ri - h > out[3]:
                    out[3] = Ri - h
                    out[4] = i
                    out[5] = w
                if out[8] < 0.0 and not h > 0.0:  # also catches NaN
                    out[8] = i
                    out[9] = w
