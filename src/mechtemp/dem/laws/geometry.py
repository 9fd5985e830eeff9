r"""Geometry shared by the contact laws: the half-width of the lens of two overlapping grains
and the two energy integrals of the paper's laws (:mod:`mechtemp.dem.contact` explains the
geometry).  Reduced units: lengths in d.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def lens_a2(r, R1, R2):
    """Squared half-width a^2 of the intersection of two disks/spheres at distance r.

    Parameters
    ----------
    r : float
        Centre distance [d].
    R1, R2 : float
        Radii [d].

    Returns
    -------
    float
        a^2 [d^2] (negative when the grains do not overlap).
    """
    delta = R1 + R2 - r
    return delta * (r + R2 - R1) * (r + R1 - R2) * (r + R1 + R2) / (4.0 * r * r)


@njit(cache=True)
def paper2d_energy_term(a2, R):
    r"""The integral :math:`\int_0^a a'^3 / \sqrt{R^2 - a'^2}\,da'` of ``paper2d``'s energy.

    Parameters
    ----------
    a2 : float
        Squared contact half-width a^2 [d^2].
    R : float
        Radius of one grain [d].

    Returns
    -------
    float
        The integral [d^3], in the cancellation-free form a^4 (2R + s) / (3 (R + s)^2),
        s = sqrt(R^2 - a^2).
    """
    s = np.sqrt(max(R * R - a2, 0.0))
    return a2 * a2 * (2.0 * R + s) / (3.0 * (R + s) ** 2)


@njit(cache=True)
def paper3d_energy_term(a2, R):
    r"""The integral :math:`\int_0^a a'^4 / \sqrt{R^2 - a'^2}\,da'` of ``paper3d``'s energy.

    Parameters
    ----------
    a2 : float
        Squared contact half-width a^2 [d^2].
    R : float
        Radius of one grain [d].

    Returns
    -------
    float
        The integral [d^4]: a series in (a/R)^2 below (a/R)^2 = 1/4 (whose terms shrink like
        (a/R)^(2k)), the closed form above.
    """
    t2 = a2 / (R * R)
    if t2 < 0.25:
        # series: sum_k C(2k,k)/4^k * a^(5+2k) / ((5+2k) R^(1+2k)); terms shrink like t2^k
        a5 = a2 * a2 * np.sqrt(a2)
        term = 1.0
        total = 0.0
        for k in range(60):
            total += term / (5.0 + 2.0 * k)
            term *= t2 * (2.0 * k + 1.0) / (2.0 * k + 2.0)
            if term < 1e-18:
                break
        return a5 / R * total
    a = np.sqrt(a2)
    s = np.sqrt(max(R * R - a2, 0.0))
    return 0.375 * R**4 * np.arctan2(a, s) - 0.125 * a * s * (3.0 * R * R + 2.0 * a2)


@njit(cache=True)
def lens_da2(r, R1, R2):
    """Derivative d(a^2)/d(delta) = -d(a^2)/dr of :func:`lens_a2` at centre distance r.

    Parameters
    ----------
    r : float
        Centre distance [d].
    R1, R2 : float
        Radii [d].

    Returns
    -------
    float
        d(a^2)/d(delta) [d], from a^2 = R1^2 - d1^2 with d1 = (r^2 + R1^2 - R2^2) / (2r).
    """
    d1 = (r * r + R1 * R1 - R2 * R2) / (2.0 * r)
    return 2.0 * d1 * (0.5 - (R1 * R1 - R2 * R2) / (2.0 * r * r))
