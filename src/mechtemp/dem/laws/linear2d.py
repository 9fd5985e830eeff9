r"""``linear2d``: the small-overlap limit of ``paper2d``, :math:`f = (\pi/2) E_* \delta`,
:math:`W = (\pi/4) E_* \delta^2`, the same for a wall (LAMMPS ``gran/hooke`` with
k = pi E_* / 2).  The functions' contract is :mod:`mechtemp.dem.laws`'s.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def pair_force_energy(r, R1, R2, delta, Rs, Es):
    """(f, W) of an overlapping pair (R1 <= R2, delta > 0)."""
    return 0.5 * np.pi * Es * delta, 0.25 * np.pi * Es * delta * delta


@njit(cache=True)
def pair_force(r, R1, R2, delta, Rs, Es):
    """f of an overlapping pair (R1 <= R2, delta > 0)."""
    return 0.5 * np.pi * Es * delta


@njit(cache=True)
def pair_stiffness(r, R1, R2, delta, Rs, Es):
    """df/d(delta) of a pair: constant."""
    return 0.5 * np.pi * Es


@njit(cache=True)
def wall_force_energy(h, R, delta, Es):
    """(f, W) of a grain overlapping a wall (delta = R - h > 0)."""
    return 0.5 * np.pi * Es * delta, 0.25 * np.pi * Es * delta * delta


@njit(cache=True)
def wall_stiffness(h, R, delta, Es):
    """df/d(delta) of a grain-wall contact: constant."""
    return 0.5 * np.pi * Es


def max_stiffness(Rs, Es, delta_max):
    """The constant stiffness pi E_* / 2."""
    return 0.5 * np.pi * Es


def pair_overlap(f, R, Es):
    """Overlap at force f: delta = 2 f / (pi E_*) (independent of R)."""
    return f / (0.5 * np.pi * Es)


def wall_overlap(f, R, Es):
    """Overlap at force f: as a pair's."""
    return f / (0.5 * np.pi * Es)
