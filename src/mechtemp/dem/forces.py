"""Force and energy assembly: grain-grain contacts over the Verlet list, grain-wall contacts.

Positions are split as ``x = ref + disp``: ``ref`` is a reference configuration quantised
to multiples of 2^-40 d (see :func:`quantise`), so that ``ref[j] - ref[i]`` is exact and the
separation of two grains carries the rounding error of the small displacement only.  This
keeps overlaps of 1e-9 d resolvable in a box 150 d wide (the float64 floor of absolute
positions would be ~1e-14 * 150 d per coordinate).

Walls: the container is axis-aligned; wall ``2k`` is the plane x_k = lo[k] (inner normal +e_k),
wall ``2k+1`` the plane x_k = hi[k] (inner normal -e_k).  Each wall position is likewise
``wall_ref + wall_disp``.

Two kernels compute the same forces, bit for bit: with several threads a per-grain *gather*
over the full Verlet list (no write races; each pair is evaluated from both sides), with one
thread a *scatter* over the upper half of the same list (each pair's distance once, Newton's
third law).  The scatter adds the contributions to each grain in ascending neighbour order,
the gather's order, and evaluates the law as f(r, R_i, R_j) for i and f(r, R_j, R_i) for j, as
the gather does, so the two agree to the last bit (tests/test_forces.py): results do not
depend on the thread count.
"""

from __future__ import annotations

import numpy as np
import numba
from numba import njit, prange

from mechtemp.dem.contact import pair_force, pair_force_energy, pair_stiffness, wall_force_energy, wall_stiffness
from mechtemp.dem.neighbours import half_starts

QUANTUM = 2.0 ** -40
SCATTER = 4  # mode bit of compute_forces: use the serial half-list scatter (see kernel_mode)
WALL_NAMES = ("x lo", "x hi", "y lo", "y hi", "z lo", "z hi")  # wall 2k: lower, 2k+1: upper of axis k


def kernel_mode(mode: int = 3) -> int:
    """``mode`` plus the :data:`SCATTER` bit when numba runs on one thread: the half-list
    scatter is then the faster kernel (each pair once); with more threads the parallel gather.
    Either gives the same bits.  Decided in Python (numba's thread query is not cacheable)."""
    return mode | (SCATTER if numba.get_num_threads() == 1 else 0)


def quantise(x):
    """Round to multiples of 2^-40 so that differences of values < 2^12 are exact in float64."""
    return np.round(np.asarray(x, dtype=np.float64) / QUANTUM) * QUANTUM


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
def compute_forces(ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls,
                   force, energy, fsum, nc, ksum, wall_f, mode=3):
    """All contact forces on every grain: the serial half-list scatter if ``mode`` has the
    :data:`SCATTER` bit (:func:`kernel_mode` sets it on one thread), else the parallel
    full-list gather; both give identical results.

    Inputs: ``ref``/``disp`` (N, D) reference positions and displacements, ``rad`` (N,),
    the full Verlet list (``offsets``, ``neighbours``; rows sorted) and ``half`` (N,), where
    each row's neighbours j > i begin (:func:`mechtemp.dem.neighbours.half_starts`; the scatter
    reads only those, the gather ignores it), contact law id and E_*,
    the wall reference positions and displacements (2D,), ``use_walls``.
    Outputs (overwritten): ``force`` (N, D) total contact force on each grain,
    ``energy`` (N,) its wall contacts' energy plus half its grain contacts' energy (so
    energy.sum() is the total elastic energy), ``fsum`` (N,) sum of its grain-contact force
    magnitudes, ``nc`` (N,) its grain-contact count, ``ksum`` (N,) the sum of all its contact
    stiffnesses (for the stable time step), ``wall_f`` (N, 2D) the force it exerts on each wall.
    ``mode`` bit 1: compute ``energy`` (else it is left at 0); bit 2: compute ``ksum``
    (else left at 0).  The minimiser needs neither on most iterations.
    """
    if mode & SCATTER:
        forces_scatter(ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls,
                       force, energy, fsum, nc, ksum, wall_f, mode)
    else:
        forces_gather(ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls,
                      force, energy, fsum, nc, ksum, wall_f, mode)


@njit(cache=True)
def forces_scatter(ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls,
                   force, energy, fsum, nc, ksum, wall_f, mode=3):
    """:func:`compute_forces` by a serial scatter over the pairs j > i of each sorted row.

    Grain k receives the pairs (i, k), i < k, while rows i < k are processed (ascending i),
    then its own pairs (k, j), j > k, ascending: the gather's order.  Separations are
    evaluated once per pair (x_i - x_j is exactly -(x_j - x_i) in floating point); the law
    is evaluated with the radii in each grain's own order, as the gather does."""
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
                fi, wi = pair_force_energy(law, r, Ri, Rj, Es)
                fj, wj = pair_force_energy(law, r, Rj, Ri, Es)
                e += 0.5 * wi
                energy[j] += 0.5 * wj
            else:
                fi = pair_force(law, r, Ri, Rj, Es)
                fj = pair_force(law, r, Rj, Ri, Es)
            si = fi / r
            sj = fj / r
            fx -= si * dx  # repulsion pushes i away from j ...
            fy -= si * dy
            force[j, 0] += sj * dx  # ... and j away from i
            force[j, 1] += sj * dy
            if dim == 3:
                fz -= si * dz
                force[j, 2] += sj * dz
            fs += fi
            fsum[j] += fj
            if with_stiffness:
                ks += pair_stiffness(law, r, Ri, Rj, Es)
                ksum[j] += pair_stiffness(law, r, Rj, Ri, Es)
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
                f_lo, f_hi, w, k_lo, k_hi = _wall_pair(ref, disp, wall_ref, wall_disp, i, k, rad[i], law, Es,
                                                       with_stiffness)
                wall_f[i, 2 * k] = f_lo
                wall_f[i, 2 * k + 1] = f_hi
                if with_stiffness:
                    ksum[i] += k_lo
                    ksum[i] += k_hi
                if with_energy:
                    energy[i] += w
                force[i, k] += f_lo - f_hi


@njit(parallel=True, cache=True)
def forces_gather(ref, disp, rad, offsets, neighbours, half, law, Es, wall_ref, wall_disp, use_walls,
                  force, energy, fsum, nc, ksum, wall_f, mode=3):
    """:func:`compute_forces` gathered per grain over the full list (no write races)."""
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
                f_lo, f_hi, w, k_lo, k_hi = _wall_pair(ref, disp, wall_ref, wall_disp, i, k, Ri, law, Es,
                                                       with_stiffness)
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
def wall_loads(wall_f, out):
    """Total force of the grains on each wall, summed in grain order (deterministic)."""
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
    """:func:`contact_damping` by a serial scatter over the pairs j > i of each sorted row
    (``half``: :func:`mechtemp.dem.neighbours.half_starts`): each pair's dashpot once, added to i
    and, negated, to j; each grain receives its pairs in ascending neighbour order, the
    gather's: the same bits."""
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
    """Add a normal dashpot -gamma_n m_eff (v_rel . n) n to every overlapping pair
    (deposition only; the static solver never sees it).  ``gamma_n`` in 1/time."""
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

    Parameters: ``rad`` (N,) radii, ``law`` integer contact-law id (:mod:`mechtemp.dem.contact`),
    ``Es`` reduced modulus (units of E), ``walls`` True to include the 2D container walls.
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

    def compute(self, ref, disp, offsets, neighbours, wall_ref, wall_disp, force, half=None):
        """Fill ``force`` (N, D); return (total elastic energy, wall loads (2D,)).  ``half``:
        the list's :func:`~mechtemp.dem.neighbours.half_starts` (computed here when not given)."""
        if half is None:
            half = half_starts(offsets, neighbours)
        dim = ref.shape[1]
        if self.wall_f.shape[1] != 2 * dim:
            self.wall_f = np.zeros((len(self.rad), 2 * dim))
            self.wall_load = np.zeros(2 * dim)
        compute_forces(ref, disp, self.rad, offsets, neighbours, half, self.law, self.Es,
                       wall_ref, wall_disp, self.walls, force, self.energy, self.fsum,
                       self.nc, self.ksum, self.wall_f, kernel_mode(3))
        wall_loads(self.wall_f, self.wall_load)
        return float(self.energy.sum()), self.wall_load.copy()

    def mean_contact_force(self) -> float:
        """f-bar over grain-grain contacts of the last :meth:`compute` (0 if none)."""
        n = int(self.nc.sum())
        return float(self.fsum.sum() / n) if n else 0.0


def close_pairs(x, rad, gap: float = 0.0, skin: float = 0.0):
    """Grain pairs of configuration ``x`` whose surfaces are closer than ``gap`` [d] (overlap
    R_i + R_j - r > -gap; gap 0: the overlapping pairs): arrays (i, j, r, overlap, branch), i < j,
    branch = x_j - x_i, sorted by (i, j).  ``skin``: of the neighbour list searched (at least gap)."""
    from mechtemp.dem.neighbours import build_verlet

    offsets, neigh = build_verlet(x, rad, max(gap, skin))
    ii = np.repeat(np.arange(len(rad)), np.diff(offsets))
    keep = ii < neigh
    i, j = ii[keep], neigh[keep]
    branch = x[j] - x[i]
    r = np.linalg.norm(branch, axis=1)
    overlap = rad[i] + rad[j] - r
    close = overlap > -gap
    order = np.lexsort((j[close], i[close]))
    return i[close][order], j[close][order], r[close][order], overlap[close][order], branch[close][order]


def contact_list(x, rad, law: int, Es: float, skin: float = 0.0):
    """Every grain-grain contact of configuration ``x``: arrays (i, j, force, overlap, branch),
    i < j, branch = x_j - x_i, sorted by (i, j)."""
    i, j, r, overlap, branch = close_pairs(x, rad, 0.0, skin)
    f = np.array([pair_force_energy(law, r[k], rad[i[k]], rad[j[k]], Es)[0] for k in range(len(r))])
    return i, j, f if len(f) else np.zeros(0), overlap, branch


def wall_contact_list(x, rad, lo, hi, law: int, Es: float):
    """Every grain-wall contact: arrays (grain, wall, force, overlap)."""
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
    return (np.asarray(g, dtype=np.int64)[order], np.asarray(w, dtype=np.int64)[order],
            np.asarray(f, dtype=float)[order], np.asarray(ov, dtype=float)[order])


@njit(cache=True)
def overlap_extremes(ref, disp, rad, offsets, neighbours, law, wall_ref, wall_disp, out):
    """Largest overlaps and contacts beyond the contact law's range (validity checks).

    Writes ``out`` (10,) float: [largest grain-grain overlap, its i, its j, largest grain-wall
    overlap, its grain, its wall, first collapsed pair's i (-1 if none), its j, first grain
    whose centre is on or beyond a wall plane (-1 if none), that wall].  Overlaps in length d.

    A contact is *collapsed* when the centre of one body lies inside the other: a pair at
    r <= max(R1, R2), a grain-wall contact at h <= 0 (centre on or beyond the wall plane).
    That line is well beyond any contact law's validity (~0.1 d) and just before the laws
    break down: the geometric laws (paper2d, paper3d) stop growing with the overlap at
    r^2 = |R1^2 - R2^2| (< max(R)^2) and at h = 0, their wall force turns attractive past
    h = -R, and at r = 0 no law has a direction (NaN).  ``law`` is accepted for future
    law-specific limits.  Serial: run once per chunk, not in the hot loop.
    """
    n, dim = ref.shape
    for k in range(10):
        out[k] = -1.0
    out[0] = 0.0
    out[3] = 0.0
    for i in range(n):
        Ri = rad[i]
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            if j <= i:
                continue
            r2 = 0.0
            for k in range(dim):
                d = (ref[j, k] - ref[i, k]) + (disp[j, k] - disp[i, k])
                r2 += d * d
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
