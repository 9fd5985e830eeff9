r"""``hertz3d``: textbook Hertz, :math:`f = \tfrac43 E_* \sqrt{R_*}\,\delta^{3/2}`,
:math:`W = \tfrac{8}{15} E_* \sqrt{R_*}\,\delta^{5/2}`; a wall has :math:`R_* = R`
(LAMMPS ``granular hertz``).  The functions' contract is :mod:`mechtemp.dem.laws`'s.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def pair_force_energy(r, R1, R2, delta, Rs, Es):
    """(f, W) of an overlapping pair (R1 <= R2, delta > 0)."""
    c = Es * np.sqrt(Rs * delta)
    return 4.0 / 3.0 * c * delta, 8.0 / 15.0 * c * delta * delta


@njit(cache=True)
def pair_force(r, R1, R2, delta, Rs, Es):
    """f of an overlapping pair (R1 <= R2, delta > 0)."""
    return 4.0 / 3.0 * Es * np.sqrt(Rs * delta) * delta


@njit(cache=True)
def pair_stiffness(r, R1, R2, delta, Rs, Es):
    """df/d(delta) of a pair: 2 E_* sqrt(R_* delta), 0 apart."""
    return 2.0 * Es * np.sqrt(Rs * max(delta, 0.0))


@njit(cache=True)
def wall_force_energy(h, R, delta, Es):
    """(f, W) of a grain overlapping a wall (delta = R - h > 0)."""
    c = Es * np.sqrt(R * delta)
    return 4.0 / 3.0 * c * delta, 8.0 / 15.0 * c * delta * delta


@njit(cache=True)
def wall_stiffness(h, R, delta, Es):
    """df/d(delta) of a grain-wall contact."""
    return 2.0 * Es * np.sqrt(R * max(delta, 0.0))


def max_stiffness(Rs, Es, delta_max):
    """The stiffness at ``delta_max`` (it grows with overlap)."""
    return 2.0 * Es * np.sqrt(Rs * max(delta_max, 0.0))


def pair_overlap(f, R, Es):
    """Overlap of two equal grains at force f: delta = (3 f / (4 E_* sqrt(R_*)))^(2/3), R_* = R / 2."""
    return (3 * f / (4 * Es * np.sqrt(0.5 * R))) ** (2.0 / 3.0)


def wall_overlap(f, R, Es):
    """Overlap of a grain on a wall at force f: R_* = R."""
    return (3 * f / (4 * Es * np.sqrt(R))) ** (2.0 / 3.0)
