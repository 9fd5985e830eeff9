r"""``paper2d``: the paper's 2D law (Eq. 6), :math:`f = \pi E_* a^2 / (4 R_*)`, force per unit
disk length, exact in the centre distance through the geometric contact half-width a
(:func:`mechtemp.dem.laws.geometry.lens_a2`).

Energy :math:`W = \int f\,(-dr) = \frac{\pi E_*}{4R_*}\sum_i \int_0^a \frac{a'^3\,da'}{\sqrt{R_i^2-a'^2}}
= \frac{\pi E_*}{4R_*}\sum_i \frac{a^4 (2R_i+s_i)}{3(R_i+s_i)^2}`, :math:`s_i=\sqrt{R_i^2-a^2}`
(for equal radii the paper's Eq. 7).  A wall is a grain of infinite radius:
:math:`a^2 = \delta(2R-\delta)`, :math:`R_* = R`.  The functions' contract is
:mod:`mechtemp.dem.laws`'s.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mechtemp.dem.laws.geometry import lens_a2, lens_da2, paper2d_energy_term


@njit(cache=True)
def pair_force_energy(r, R1, R2, delta, Rs, Es):
    """(f, W) of an overlapping pair (R1 <= R2, delta > 0)."""
    a2 = lens_a2(r, R1, R2)
    c = 0.25 * np.pi * Es / Rs
    return c * a2, c * (paper2d_energy_term(a2, R1) + paper2d_energy_term(a2, R2))


@njit(cache=True)
def pair_force(r, R1, R2, delta, Rs, Es):
    """f of an overlapping pair (R1 <= R2, delta > 0)."""
    a2 = lens_a2(r, R1, R2)
    return 0.25 * np.pi * Es / Rs * a2


@njit(cache=True)
def pair_stiffness(r, R1, R2, delta, Rs, Es):
    """df/d(delta) of a pair (R1 <= R2)."""
    return 0.25 * np.pi * Es / Rs * lens_da2(r, R1, R2)


@njit(cache=True)
def wall_force_energy(h, R, delta, Es):
    """(f, W) of a grain overlapping a wall (delta = R - h > 0)."""
    a2 = delta * (R + h)
    c = 0.25 * np.pi * Es / R
    return c * a2, c * paper2d_energy_term(a2, R)


@njit(cache=True)
def wall_stiffness(h, R, delta, Es):
    """df/d(delta) of a grain-wall contact: d(a^2)/d(delta) = 2h."""
    return 0.25 * np.pi * Es / R * 2.0 * h


def max_stiffness(Rs, Es, delta_max):
    """The law softens with overlap: its stiffness is largest at touching, pi E_* / 2."""
    return 0.5 * np.pi * Es


def pair_overlap(f, R, Es):
    """Overlap of two equal grains at force f: a^2 = 4 R_* f / (pi E_*), R_* = R / 2."""
    a2 = 4 * (0.5 * R) * f / (np.pi * Es)
    return 2 * R - 2 * np.sqrt(np.maximum(R * R - a2, 0.0))


def wall_overlap(f, R, Es):
    """Overlap of a grain on a wall at force f: a^2 = 4 R f / (pi E_*)."""
    return R - np.sqrt(np.maximum(R * R - 4 * R * f / (np.pi * Es), 0.0))
