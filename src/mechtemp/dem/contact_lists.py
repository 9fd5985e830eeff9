"""Contact lists of a configuration, for the outputs: the grain pairs that touch (or nearly),
with their forces, overlaps and branch vectors, and the grain-wall contacts.

Python and NumPy over a fresh Verlet list (:mod:`mechtemp.dem.neighbours`), called once per
result, not in the minimiser's loop; the forces come from the same laws
(:mod:`mechtemp.dem.contact`) as the kernels'.
"""

from __future__ import annotations

import numpy as np

from mechtemp.dem.contact import pair_force_energy, wall_force_energy
from mechtemp.dem.neighbours import build_verlet, build_verlet_periodic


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
    x = np.asarray(x, dtype=np.float64)
    if cell is None:
        offsets, neigh = build_verlet(x, rad, max(gap, skin))
        shift = np.zeros((len(neigh), x.shape[1]))
    else:
        lo, hi = np.asarray(cell[0], float), np.asarray(cell[1], float)
        offsets, neigh, image = build_verlet_periodic(x, rad, max(gap, skin), np.ravel(np.stack([lo, hi], axis=1)))
        shift = image * (hi - lo)
    ii = np.repeat(np.arange(len(rad)), np.diff(offsets))
    keep = ii < neigh
    i, j = ii[keep], neigh[keep]
    branch = (x[j] - x[i]) - shift[keep]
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
