"""Small configurations for the engine, built in closed form: the wall array of a box, the
sites of a square / simple-cubic lattice, a lattice of equal grains that carries one given
contact force everywhere (its equilibrium is known exactly), a periodic close-packed crystal
under a hydrostatic stress (likewise), and a compressed disordered gas.

They are the starting states of the stability study (:mod:`mechtemp.studies.stability`) and
of the tests (``tests/conftest.py`` imports :func:`lattice_state` and :func:`jammed_gas`).
Reduced units: lengths in mean grain diameters d, forces and stresses in E.
"""

from __future__ import annotations

import numpy as np

from mechtemp.dem.laws import law_row


def box_walls(hi, lo=None) -> np.ndarray:
    """The wall array of the box ``[lo, hi]``, as :class:`mechtemp.dem.minimize.Problem` takes it.

    Parameters
    ----------
    hi : (D,) array_like
        Upper corner [d].
    lo : (D,) array_like, optional
        Lower corner [d]; default the origin.

    Returns
    -------
    (2D,) ndarray
        ``(lo_0, hi_0, lo_1, hi_1, ...)`` [d].
    """
    lo = np.zeros(len(hi)) if lo is None else np.asarray(lo, float)
    return np.ravel(np.stack([lo, np.asarray(hi, float)], axis=1))


def lattice_sites(n: int, dim: int) -> np.ndarray:
    """Integer coordinates of the ``n^dim`` sites of a square (2D) / simple-cubic (3D) lattice.

    Parameters
    ----------
    n : int
        Sites per side.
    dim : int
        Dimension, 2 or 3.

    Returns
    -------
    (n^dim, dim) ndarray of int
        Site (i, j[, k]) in row-major order (the last index fastest).
    """
    return np.stack(np.meshgrid(*[np.arange(n)] * dim, indexing="ij"), -1).reshape(-1, dim)


def lattice_state(dim: int, n: int, law: int, f: float, Es: float, R: float = 0.5):
    """A lattice of equal grains in a box whose walls press it so that every grain-grain and
    grain-wall contact carries the force ``f`` (the state in closed form from the contact law).

    Parameters
    ----------
    dim : int
        Dimension, 2 (square lattice) or 3 (simple cubic).
    n : int
        Grains per side (``n^dim`` grains).
    law : int
        Contact law (:data:`mechtemp.dem.contact.LAWS`).
    f : float
        Contact force [E d^(D-1)].
    Es : float
        Reduced modulus E_* [E].
    R : float
        Grain radius [d].

    Returns
    -------
    positions : (n^dim, dim) ndarray
        Grain centres [d]; the box is ``[0, L]^dim``.
    L : float
        Box side [d].
    p : float
        The wall stress of that state, ``f n^(D-1) / L^(D-1)`` [E].
    """
    s, h = contact_spacing(law, f, Es, R)
    L = 2 * h + (n - 1) * s
    return h + lattice_sites(n, dim) * s, L, f * n ** (dim - 1) / L ** (dim - 1)


def contact_spacing(law: int, f: float, Es: float, R: float = 0.5):
    """Centre distance of two equal grains, and a grain's centre-wall distance, at contact force f.

    The contact law inverted in closed form (its module's ``pair_overlap`` and ``wall_overlap``,
    :mod:`mechtemp.dem.laws`).

    Parameters
    ----------
    law : int
        Contact law (:data:`mechtemp.dem.contact.LAWS`).
    f : float
        Contact force [E d^(D-1)], >= 0.
    Es : float
        Reduced modulus E_* [E].
    R : float
        Grain radius [d].

    Returns
    -------
    s : float
        Centre distance of a grain pair [d].
    h : float
        Centre-wall distance of a grain on a wall [d].
    """
    row = law_row(law)
    return 2 * R - row.pair_overlap(f, R, Es), R - row.wall_overlap(f, R, Es)


def periodic_crystal(dim: int, n: int, law: int, p: float, Es: float, R: float = 0.5):
    """A periodic close-packed crystal of equal grains and its equilibrium at hydrostatic stress p.

    2D: a triangular lattice of n x n grains (n even) in a cell of n s x (n sqrt(3)/2) s; each
    grain has 6 contacts and the stress is sigma = sqrt(3) f / s.  3D: an FCC lattice of n^3
    conventional cells (4 grains each) of side sqrt(2) s; 12 contacts per grain and
    sigma = 2 sqrt(2) f / s^2.  Solving sigma(f, s(f)) = p with the law's s(f)
    (:func:`contact_spacing`) gives every contact force, the cell and the stress in closed form.

    Parameters
    ----------
    dim : int
        2 or 3.
    n : int
        Cells per side (even in 2D).
    law : int
        Contact law.
    p : float
        Hydrostatic stress [E], > 0.
    Es : float
        Reduced modulus E_* [E].
    R : float
        Grain radius [d].

    Returns
    -------
    positions : ndarray, shape (M, D)
        The unstressed crystal (grains touching, spacing 2R) [d].
    hi : ndarray, shape (D,)
        Its cell [0, hi] [d].
    f : float
        The contact force at stress p [E d^(D-1)].
    s : float
        The centre distance at stress p [d]: the cell at p is ``hi * s / (2R)``.
    """
    from scipy.optimize import brentq

    a = 2.0 * R
    if dim == 2:
        rows = [[(c + 0.5 * (r % 2)) * a, r * a * np.sqrt(3) / 2] for r in range(n) for c in range(n)]
        pos, hi = np.array(rows), np.array([n * a, n * a * np.sqrt(3) / 2])

        def stress(f):
            return np.sqrt(3) * f / contact_spacing(law, f, Es, R)[0]
    else:
        c = a * np.sqrt(2)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        pos = ((lattice_sites(n, 3)[:, None, :] + basis[None]) * c).reshape(-1, 3)
        hi = np.full(3, n * c)

        def stress(f):
            return 2 * np.sqrt(2) * f / contact_spacing(law, f, Es, R)[0] ** 2

    f = brentq(lambda f: stress(f) - p, 0.0, p * a ** (dim - 1) * 4, xtol=1e-300, rtol=1e-15, maxiter=500)
    return pos + 0.25 * a, hi, f, contact_spacing(law, f, Es, R)[0]


def jammed_gas(rng, n: int, dim: int, *, polydispersity: float = 0.06, spacing: float = 0.98, jitter: float = 0.02):
    """A compressed disordered configuration: a jittered square / simple-cubic lattice of
    polydisperse grains overlapping by a few per cent, in a box touching the outer grains.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws the jitter, then the radii.
    n : int
        Number of grains (the first ``n`` sites of the smallest lattice holding them).
    dim : int
        Dimension, 2 or 3.
    polydispersity : float
        Radii uniform in ``0.5 (1 -+ polydispersity)`` [d].
    spacing : float
        Lattice spacing [d].
    jitter : float
        Standard deviation of the Gaussian displacement of each centre [d].

    Returns
    -------
    positions : (n, dim) ndarray
        [d]
    radii : (n,) ndarray
        [d]
    walls : (2 dim,) ndarray
        The box ``[0, max(positions) + 0.49]`` as :func:`box_walls` writes it [d].
    """
    m = int(np.ceil(n ** (1 / dim)))
    pos = 0.5 + spacing * lattice_sites(m, dim)[:n] + rng.normal(0, jitter, (n, dim))
    rad = 0.5 * rng.uniform(1 - polydispersity, 1 + polydispersity, n)
    return pos, rad, box_walls(pos.max(axis=0) + 0.49)
