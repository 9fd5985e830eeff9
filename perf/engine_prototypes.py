"""Benchmark-side prototypes of the proposed fixes to mechtemp's force kernel (NOT in src/).

They quantify, on the benchmark's own packings, what two changes to
``mechtemp.dem.forces.compute_forces`` would buy in the MD/FIRE hot loop:

* a HALF Verlet list (each pair once, Newton's third law, scatter to i and j) instead of the
  full list that visits every pair twice;
* wall forces only for the grains whose centre lies within R + skin of a wall (a list built
  with the Verlet list), instead of 2D wall-law calls for every grain on every step;
* no energy / stiffness on ordinary steps (``mode=0``), which ``_verlet_chunk`` does not do.

The scatter makes the serial kernel's sums depend on pair order only (deterministic); a
threaded version needs per-thread force buffers or a colouring -- that is the price of the
fix, and why it is only a prototype here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LINEAR, HERTZ = 0, 1


def half_list(offsets, neighbours):
    """CSR half list (j > i) from the full, row-sorted CSR list of build_verlet."""
    n = len(offsets) - 1
    i = np.repeat(np.arange(n), np.diff(offsets))
    keep = neighbours > i
    counts = np.bincount(i[keep], minlength=n)
    off = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    return off, np.ascontiguousarray(neighbours[keep])


def near_wall(x, rad, lo, hi, skin):
    """Grains whose centre is within R + skin of any wall."""
    R = rad[:, None] + skin
    return np.nonzero(np.any((x - lo < R) | (hi - x < R), axis=1))[0].astype(np.int64)


@njit(cache=True)
def half_list_forces(x, rad, off, nb, law, c, lo, hi, wall_idx, f):
    """Forces with a half list + near-wall list; law LINEAR: f = c delta; HERTZ:
    f = c sqrt(R_* delta) delta (c = 4/3 E_*)."""
    n, dim = x.shape
    for i in range(n):
        for k in range(dim):
            f[i, k] = 0.0
    for i in range(n):
        Ri = rad[i]
        for m in range(off[i], off[i + 1]):
            j = nb[m]
            r2 = 0.0
            for k in range(dim):
                d = x[j, k] - x[i, k]
                r2 += d * d
            Rsum = Ri + rad[j]
            if r2 >= Rsum * Rsum:
                continue
            r = np.sqrt(r2)
            delta = Rsum - r
            if law == LINEAR:
                s = c * delta / r
            else:
                s = c * np.sqrt(Ri * rad[j] / Rsum * delta) * delta / r
            for k in range(dim):
                d = s * (x[j, k] - x[i, k])
                f[i, k] -= d
                f[j, k] += d
    for q in range(wall_idx.shape[0]):
        i = wall_idx[q]
        Ri = rad[i]
        for k in range(dim):
            for side in range(2):
                h = x[i, k] - lo[k] if side == 0 else hi[k] - x[i, k]
                delta = Ri - h
                if delta <= 0.0:
                    continue
                fw = c * delta if law == LINEAR else c * np.sqrt(Ri * delta) * delta
                f[i, k] += fw if side == 0 else -fw


def cell_order(x, cell=1.3):
    """Permutation that puts grains in cell-major order (cells of side ``cell``), the spatial
    sort LAMMPS does by default (atom_modify sort); neighbours then sit close in memory."""
    c = np.floor((x - x.min(0)) / cell).astype(np.int64)
    key = c[:, 0].copy()
    for k in range(1, x.shape[1]):
        key = key * (int(c[:, k].max()) + 1) + c[:, k]
    return np.argsort(key, kind="stable")


def sorted_copy(d):
    """The packing dict with grains renumbered in cell order (same physics)."""
    o = cell_order(np.asarray(d["positions"], float))
    out = dict(d)
    for k in ("positions", "radii", "mass"):
        out[k] = np.asarray(d[k])[o]
    return out
