r"""``paper3d``: the paper's 3D law (Eq. 9), :math:`f = 4 E_* a^3 / (3 R_*)` with the geometric
contact half-width a (:func:`mechtemp.dem.laws.geometry.lens_a2`); energy
:math:`W = \frac{4E_*}{3R_*}\sum_i\int_0^a \frac{a'^4\,da'}{\sqrt{R_i^2-a'^2}}` (for equal
radii the paper's Eq. 10).  A wall is a grain of infinite radius: :math:`a^2 = \delta(2R-\delta)`,
:math:`R_* = R`.  The functions' contract is :mod:`mechtemp.dem.laws`'s.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mechtemp.dem.laws.geometry import lens_a2, lens_da2, paper3d_energy_term


@njit(cache=True)
def pair_force_energy(r, R1, R2, delta, Rs, Es):
    """(f, W) of an overlapping pair (R1 <= R2, delta > 0)."""
    a2 = lens_a2(r, R1, R2)
    c = 4.0 * Es / (3.0 * Rs)
    return (c * a2 * np.sqrt(a2), c * (paper3d_energy_term(a2, R1) + paper3d_energy_term(a2, R2)))


@njit(cache=True)
def pair_force(r, R1, R2, delta, Rs, Es):
    """f of an overlapping pair (R1 <= R2, delta > 0)."""
    a2 = lens_a2(r, R1, R2)
    return 4.0 * Es / (3.0 * Rs) * a2 * np.sqrt(a2)


@njit(cache=True)
def pair_stiffness(r, R1, R2, delta, Rs, Es):
    """df/d(delta) of a pair (R1 <= R2)."""
    da2 = lens_da2(r, R1, R2)
    a2 = max(lens_a2(r, R1, R2), 0.0)
    return 4.0 * Es / (3.0 * Rs) * 1.5 * np.sqrt(a2) * da2


@njit(cache=True)
def wall_force_energy(h, R, delta, Es):
    """(f, W) of a grain overlapping a wall (delta = R - h > 0)."""
    a2 = delta * (R + h)
    c = 4.0 * Es / (3.0 * R)
    return c * a2 * np.sqrt(a2), c * paper3d_energy_term(a2, R)


@njit(cache=True)
def wall_stiffness(h, R, delta, Es):
    """df/d(delta) of a grain-wall contact: d(a^2)/d(delta) = 2h."""
    a2 = max(delta * (R + h), 0.0)
    return 4.0 * Es / (3.0 * R) * 1.5 * np.sqrt(a2) * 2.0 * h


def max_stiffness(Rs, Es, delta_max):
    """At most 2^(3/2) times Hertz's (a^2 ~ 2 R_* delta against Hertz's R_* delta)."""
    return 2.0**1.5 * 2.0 * Es * np.sqrt(Rs * max(delta_max, 0.0))


def pair_overlap(f, R, Es):
    """Overlap of two equal grains at force f: a^3 = 3 R_* f / (4 E_*), R_* = R / 2."""
    a2 = (3 * (0.5 * R) * f / (4 * Es)) ** (2.0 / 3.0)
    return 2 * R - 2 * np.sqrt(np.maximum(R * R - a2, 0.0))


def wall_overlap(f, R, Es):
    """Overlap of a grain on a wall at force f: a^3 = 3 R f / (4 E_*)."""
    return R - np.sqrt(np.maximum(R * R - (3 * R * f / (4 * Es)) ** (2.0 / 3.0), 0.0))
