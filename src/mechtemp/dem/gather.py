"""The per-grain gather: the forces of :func:`mechtemp.dem.forces.compute_forces`, computed
independently, as a check.

Every grain sums its own pairs over the full Verlet list (each pair evaluated from both
sides), in ascending neighbour order, then its walls: no grain is written by two threads, so
the loop is parallel over the grains without chunks.  It gives the same bits as the scatter
(the laws are symmetric in the two radii to the last bit, and x_i - x_j is exactly
-(x_j - x_i)), which tests/test_forces.py and tests/test_periodic.py assert; the engine
itself uses the scatter, which evaluates each pair once.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from mechtemp.dem.contact import pair_force, pair_force_energy, pair_stiffness
from mechtemp.dem.forces import PERIODIC, WALLS, _wall_pair


@njit(cache=True)
def forces_gather(ref, disp, rad, nl, law, Es, box, force, sums, mode=3):
    """:func:`mechtemp.dem.forces.compute_forces` gathered per grain over the full list; parallel.

    Parameters
    ----------
    ref, disp, rad, nl, law, Es, box, force, sums, mode : see mechtemp.dem.forces.compute_forces
        ``nl.half`` and the chunks are not read.
    """
    s = sums
    if box.kind == PERIODIC:
        _gather_periodic(
            ref, disp, rad, nl.offsets, nl.neigh, law, Es, box, force, s.energy, s.fsum, s.nc, s.ksum, s.wall_f, mode
        )
    else:
        _gather_walls(
            ref,
            disp,
            rad,
            nl.offsets,
            nl.neigh,
            law,
            Es,
            box.wall_ref,
            box.wall_disp,
            box.kind == WALLS,
            force,
            s.energy,
            s.fsum,
            s.nc,
            s.ksum,
            s.wall_f,
            mode,
        )


@njit(parallel=True, cache=True)
def _gather_walls(
    ref,
    disp,
    rad,
    offsets,
    neighbours,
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
    ref, disp, rad, offsets, neighbours, law, Es, wall_ref, wall_disp, use_walls : see compute_forces
    force, energy, fsum, nc, ksum, wall_f, mode : see mechtemp.dem.forces.compute_forces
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
            if j > i:  # fsum, nc (and the virial): each pair at its row, for both grains
                fs += 2.0 * f
                c += 2
            if with_stiffness:
                ks += pair_stiffness(law, r, Ri, rad[j], Es)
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


@njit(parallel=True, cache=True)
def _gather_periodic(ref, disp, rad, offsets, neighbours, law, Es, box, force, energy, fsum, nc, ksum, wall_f, mode=3):
    """:func:`forces_gather` in a periodic cell; parallel.

    Parameters
    ----------
    ref, disp, rad, offsets, neighbours, law, Es, box : see mechtemp.dem.forces.compute_forces
    force, energy, fsum, nc, ksum, wall_f, mode : see mechtemp.dem.forces.compute_forces
    """
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    n, dim = ref.shape
    im = box.image
    l0 = box.lam[0]
    l1 = box.lam[1]
    l2 = box.lam[2] if dim == 3 else 1.0
    c0 = box.wall_ref[1] - box.wall_ref[0]
    c1 = box.wall_ref[3] - box.wall_ref[2]
    c2 = box.wall_ref[5] - box.wall_ref[4] if dim == 3 else 0.0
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
            dx = l0 * (((ref[j, 0] - ref[i, 0]) - im[m, 0] * c0) + (disp[j, 0] - disp[i, 0]))
            dy = l1 * (((ref[j, 1] - ref[i, 1]) - im[m, 1] * c1) + (disp[j, 1] - disp[i, 1]))
            dz = 0.0
            if dim == 3:
                dz = l2 * (((ref[j, 2] - ref[i, 2]) - im[m, 2] * c2) + (disp[j, 2] - disp[i, 2]))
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
            if j > i:
                vx += s * dx * dx
                vy += s * dy * dy
                vz += s * dz * dz
            if j > i:  # fsum, nc (and the virial): each pair at its row, for both grains
                fs += 2.0 * f
                c += 2
            if with_stiffness:
                ks += pair_stiffness(law, r, Ri, rad[j], Es)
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
