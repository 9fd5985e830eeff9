"""Small configurations for the engine, built in closed form: the wall array of a box, the
sites of a square / simple-cubic lattice, a lattice of equal grains that carries one given
contact force everywhere (its equilibrium is known exactly), and a compressed disordered gas.

They are the starting states of the stability study (:mod:`mechtemp.studies.stability`) and
of the tests (``tests/conftest.py`` imports :func:`lattice_state` and :func:`jammed_gas`).
Reduced units: lengths in mean grain diameters d, forces and stresses in E.
"""

from __future__ import annotations

import numpy as np

from mechtemp.dem import contact as C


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
    if law == C.LINEAR2D:
        dp = f / (0.5 * np.pi * Es)
        s, h = 2 * R - dp, R - dp
    elif law == C.PAPER2D:  # f = pi E_* a^2 / (4 R_*), R_* = R/2 (pair), R (wall)
        s = 2 * np.sqrt(R * R - 2 * R * f / (np.pi * Es))
        h = np.sqrt(R * R - 4 * R * f / (np.pi * Es))
    elif law == C.PAPER3D:  # f = 4 E_* a^3 / (3 R_*)
        s = 2 * np.sqrt(R * R - (3 * (R / 2) * f / (4 * Es)) ** (2 / 3))
        h = np.sqrt(R * R - (3 * R * f / (4 * Es)) ** (2 / 3))
    else:  # Hertz: f = 4/3 E_* sqrt(R_*) delta^(3/2)
        s = 2 * R - (3 * f / (4 * Es * np.sqrt(R / 2))) ** (2 / 3)
        h = R - (3 * f / (4 * Es * np.sqrt(R))) ** (2 / 3)
    L = 2 * h + (n - 1) * s
    return h + lattice_sites(n, dim) * s, L, f * n ** (dim - 1) / L ** (dim - 1)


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
