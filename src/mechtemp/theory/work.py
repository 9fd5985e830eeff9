r"""Work done by a Hertzian contact force, W(f) (Eqs. 7 and 10), and the mechanical temperature
theta (Eqs. 12-16).

Identical grains of radius R, reduced modulus :math:`E_* = E/(2(1-\nu^2))`; contact half-width
(2D) or radius (3D) a, centre distance :math:`r = 2\sqrt{R^2 - a^2}`, and
:math:`W(f) = -\int f\,dr = \int_0^a f(a')\,\frac{2a'}{\sqrt{R^2-a'^2}}\,da'`.

2D, :math:`f = \pi E_* a^2/(2R)` (Eq. 6 with :math:`R^* = R/2`); Eq. (7):

.. math::

    W = \frac{2\pi E_*}{3}\Big[R^2 - \Big(\frac{Rf}{\pi E_*} + R^2\Big)
        \sqrt{1 - \frac{2f}{\pi E_* R}}\Big]
      = \frac{\pi E_*}{3R}\,\frac{a^4 (2R + s)}{(R + s)^2}, \qquad s = \sqrt{R^2 - a^2},

the second form (used here) being free of cancellation.  Small f:
:math:`W \simeq f^2/(\pi E_*)`.  **The printed limit** :math:`2f^2/(3\pi E_*)` **of Eq. (7)
does not follow from its exact expression** (it is 2/3 of the true limit; checked symbolically in
``tests/test_work.py``).  The paper nevertheless defines :math:`\kappa_{2D}` (below Eq. 8) and
:math:`\theta` (Eq. 12) with the printed 2/(3 pi), and Table I gives U in units of
:math:`2\bar f^2/(3\pi E_*)`; :func:`work_prefactor_2d` exposes both readings and the config key
``theory.work_prefactor_2d`` (default ``paper``) selects the one used for theta.

3D, :math:`f = 8E_* a^3/(3R)` (Eq. 9); Eq. (10) (the OCR drops the factor a of the second term):

.. math::

    W = \frac{2E_*}{3R}\Big[3R^4 \arctan\frac{a}{\sqrt{R^2-a^2}}
        - a\sqrt{R^2-a^2}\,(3R^2 + 2a^2)\Big]
      \simeq \frac{16 E_* a^5}{15 R^2} = \frac{2}{5R}\Big(\frac{3R}{8E_*}\Big)^{2/3} f^{5/3},

which agrees with the print.  The bracket cancels to O(a^5) at small a, so for
:math:`(a/R)^2 < 1/2` the series
:math:`W = \frac{16E_*a^5}{3R^2}\sum_k \binom{2k}{k} 4^{-k} \frac{(a/R)^{2k}}{2k+5}` is used.

Units: any consistent set (the engine uses d and E); in 2D f is a force per unit thickness.
"""

from __future__ import annotations

import math

import numpy as np

PREFACTOR_2D = {"paper": 2.0 / (3.0 * math.pi), "derived": 1.0 / math.pi}
_SERIES_TERMS = 60  # u^k with u < 1/2: 2^-60 ~ 1e-18
_SERIES_K = np.arange(_SERIES_TERMS)
_SERIES_C = np.exp(np.cumsum(np.r_[0.0, np.log((2 * _SERIES_K[1:] - 1) / (2.0 * _SERIES_K[1:]))])) / (
    2 * _SERIES_K + 5
)  # binom(2k,k)/4^k / (2k+5)


def _checked(f, R, Estar, f_max):
    f = np.asarray(f, dtype=float)
    if not (R > 0 and Estar > 0):
        raise ValueError(f"R and Estar must be positive, got R={R}, Estar={Estar}")
    if np.any(f < 0) or np.any(~np.isfinite(f)):
        raise ValueError("contact forces must be finite and >= 0")
    if np.any(f > f_max):
        raise ValueError(f"force exceeds the geometric limit a = R (f_max = {f_max:g})")
    return f


# --------------------------------------------------------------------------- 2D
def contact_halfwidth_2d(f, R: float, Estar: float):
    """a = sqrt(2 R f / (pi E_*)), from Eq. (6) with R* = R/2.

    Parameters
    ----------
    f : array_like
        Contact forces per unit thickness, >= 0 (E d in the engine's units).
    R : float
        Grain radius (d).
    Estar : float
        Reduced modulus E_* (E).

    Returns
    -------
    ndarray, shape of ``f``
        Contact half-widths a, in the units of ``R``.
    """
    return np.sqrt(2.0 * R * np.asarray(f, dtype=float) / (math.pi * Estar))


def work_2d(f, R: float, Estar: float):
    """Exact W(f) of Eq. (7), cancellation-free form pi E_* a^4 (2R+s) / (3R (R+s)^2).

    Valid for 0 <= f <= pi E_* R / 2 (a <= R).

    Parameters
    ----------
    f : array_like
        Contact forces per unit thickness (E d).
    R : float
        Grain radius (d), > 0.
    Estar : float
        Reduced modulus E_* (E), > 0.

    Returns
    -------
    ndarray, shape of ``f``
        Work W per unit thickness (E d^2).

    Raises
    ------
    ValueError
        If ``R`` or ``Estar`` is not positive, or a force is negative, not finite or above
        pi E_* R / 2.
    """
    f = _checked(f, R, Estar, math.pi * Estar * R / 2.0)
    a2 = 2.0 * R * f / (math.pi * Estar)
    s = np.sqrt(np.maximum(R * R - a2, 0.0))
    return math.pi * Estar / (3.0 * R) * a2 * a2 * (2.0 * R + s) / (R + s) ** 2


def work_2d_eq7(f, R: float, Estar: float):
    """Eq. (7) exactly as printed (loses all digits as f -> 0; for comparison only).

    Parameters
    ----------
    f : array_like
        Contact forces per unit thickness (E d).
    R : float
        Grain radius (d), > 0.
    Estar : float
        Reduced modulus E_* (E), > 0.

    Returns
    -------
    ndarray, shape of ``f``
        Work W per unit thickness (E d^2).

    Raises
    ------
    ValueError
        If ``R`` or ``Estar`` is not positive, or a force is negative, not finite or above
        pi E_* R / 2.
    """
    f = _checked(f, R, Estar, math.pi * Estar * R / 2.0)
    return (
        2.0
        * math.pi
        * Estar
        / 3.0
        * (R * R - (R * f / (math.pi * Estar) + R * R) * np.sqrt(1.0 - 2.0 * f / (math.pi * Estar * R)))
    )


def work_prefactor_2d(which: str = "paper") -> float:
    """c in the small-force limit W ~ c f^2 / E_* (2D).

    ``"paper"``: 2/(3 pi), as printed in Eq. (7) and used by the paper for kappa_2D, theta and
    Table I's energy unit.  ``"derived"``: 1/pi, the actual limit of the exact Eq. (7).

    Parameters
    ----------
    which : {"paper", "derived"}
        The reading of Eq. (7).

    Returns
    -------
    float
        The dimensionless prefactor c.

    Raises
    ------
    ValueError
        If ``which`` is neither reading.
    """
    try:
        return PREFACTOR_2D[which]
    except KeyError:
        raise ValueError(f"which must be one of {sorted(PREFACTOR_2D)}, got {which!r}") from None


def work_small_force_2d(f, Estar: float, which: str = "derived"):
    """W ~ c f^2 / E_*, c from :func:`work_prefactor_2d`.

    Parameters
    ----------
    f : array_like
        Contact forces per unit thickness (E d).
    Estar : float
        Reduced modulus E_* (E).
    which : {"derived", "paper"}
        The prefactor's reading (see :func:`work_prefactor_2d`).

    Returns
    -------
    ndarray, shape of ``f``
        Work W per unit thickness (E d^2).
    """
    return work_prefactor_2d(which) * np.asarray(f, dtype=float) ** 2 / Estar


# --------------------------------------------------------------------------- 3D
def contact_radius_3d(f, R: float, Estar: float):
    """a = (3 R f / (8 E_*))^(1/3), from Eq. (9) with R* = R/2.

    Parameters
    ----------
    f : array_like
        Contact forces, >= 0 (E d^2 in the engine's units).
    R : float
        Grain radius (d).
    Estar : float
        Reduced modulus E_* (E).

    Returns
    -------
    ndarray, shape of ``f``
        Contact radii a, in the units of ``R``.
    """
    return np.cbrt(3.0 * R * np.asarray(f, dtype=float) / (8.0 * Estar))


def work_3d(f, R: float, Estar: float):
    """Exact W(f) of Eq. (10): series for (a/R)^2 < 1/2, closed form above.

    Valid for 0 <= f <= 8 E_* R^2 / 3 (a <= R).

    Parameters
    ----------
    f : array_like
        Contact forces (E d^2).
    R : float
        Grain radius (d), > 0.
    Estar : float
        Reduced modulus E_* (E), > 0.

    Returns
    -------
    ndarray, shape of ``f``
        Work W (E d^3).

    Raises
    ------
    ValueError
        If ``R`` or ``Estar`` is not positive, or a force is negative, not finite or above
        8 E_* R^2 / 3.
    """
    f = _checked(f, R, Estar, 8.0 * Estar * R * R / 3.0)
    a = contact_radius_3d(f, R, Estar)
    u = (a / R) ** 2
    small = u < 0.5
    out = np.empty_like(a)
    us = u[small]
    out[small] = 16.0 * Estar * a[small] ** 5 / (3.0 * R * R) * (np.power.outer(us, _SERIES_K) @ _SERIES_C)
    out[~small] = work_3d_eq10(f[~small], R, Estar)
    return out


def work_3d_eq10(f, R: float, Estar: float):
    """Eq. (10) closed form, (2E_*/3R)[3R^4 arctan(a/sqrt(R^2-a^2)) - a sqrt(R^2-a^2)(3R^2+2a^2)]
    (cancels at small a; for comparison and for (a/R)^2 >= 1/2).

    Parameters
    ----------
    f : array_like
        Contact forces (E d^2), 0 <= f <= 8 E_* R^2 / 3 (not checked).
    R : float
        Grain radius (d).
    Estar : float
        Reduced modulus E_* (E).

    Returns
    -------
    ndarray, shape of ``f``
        Work W (E d^3).
    """
    a = contact_radius_3d(f, R, Estar)
    s = np.sqrt(np.maximum(R * R - a * a, 0.0))
    return 2.0 * Estar / (3.0 * R) * (3.0 * R**4 * np.arctan2(a, s) - a * s * (3.0 * R * R + 2.0 * a * a))


def work_prefactor_3d(R: float, Estar: float) -> float:
    """c in W ~ c f^(5/3) (3D, Eq. 10): c = (2/(5R)) (3R/(8E_*))^(2/3).

    Parameters
    ----------
    R : float
        Grain radius (d).
    Estar : float
        Reduced modulus E_* (E).

    Returns
    -------
    float
        The prefactor c (d^(-1/3) E^(-2/3) in the engine's units).
    """
    return 2.0 / (5.0 * R) * (3.0 * R / (8.0 * Estar)) ** (2.0 / 3.0)


def work_small_force_3d(f, R: float, Estar: float):
    """W ~ (2/(5R)) (3R/(8E_*))^(2/3) f^(5/3) (Eq. 10, small a/R).

    Parameters
    ----------
    f : array_like
        Contact forces (E d^2).
    R : float
        Grain radius (d).
    Estar : float
        Reduced modulus E_* (E).

    Returns
    -------
    ndarray, shape of ``f``
        Work W (E d^3).
    """
    return work_prefactor_3d(R, Estar) * np.asarray(f, dtype=float) ** (5.0 / 3.0)


# --------------------------------------------------------------------------- theta
def xi_2d(kappa, Estar: float, prefactor: str = "paper", k: float = 1.0):
    """xi = c / (k E_* kappa_2D), Eq. (14) (c = 2/(3 pi) as printed, or 1/pi derived).

    Parameters
    ----------
    kappa : array_like
        Fitted kappa_2D values (dimensionless).
    Estar : float
        Reduced modulus E_* (E).
    prefactor : {"paper", "derived"}
        The reading of c (see :func:`work_prefactor_2d`).
    k : float
        Entropy constant of Eq. (1).

    Returns
    -------
    ndarray, shape of ``kappa``
        xi, in 1/E (theta = xi fbar^2).
    """
    return work_prefactor_2d(prefactor) / (k * Estar * np.asarray(kappa, dtype=float))


def theta_2d(kappa, mean_force, Estar: float, prefactor: str = "paper", k: float = 1.0):
    """Mechanical temperature theta = xi fbar^2 = c fbar^2 / (k E_* kappa_2D), Eqs. (12)-(13).

    From kappa = c fbar^2 / (E_* k theta) (below Eq. 8); ``k`` is the entropy constant of
    Eq. (1) (1 in the paper's tables).

    Parameters
    ----------
    kappa : array_like
        Fitted kappa_2D values (dimensionless).
    mean_force : array_like
        Mean contact force fbar per unit thickness (E d), broadcast against ``kappa``.
    Estar : float
        Reduced modulus E_* (E).
    prefactor : {"paper", "derived"}
        The reading of c (see :func:`work_prefactor_2d`).
    k : float
        Entropy constant of Eq. (1).

    Returns
    -------
    ndarray
        theta, an energy per unit thickness (E d^2); broadcast shape of the inputs.
    """
    return xi_2d(kappa, Estar, prefactor, k) * np.asarray(mean_force, dtype=float) ** 2


def xi_3d(kappa, Estar: float, R: float, k: float = 1.0):
    """xi = (2/(5 R kappa_3D)) (3R/(8E_*))^(2/3) / k, Eq. (16).

    Parameters
    ----------
    kappa : array_like
        Fitted kappa_3D values (dimensionless).
    Estar : float
        Reduced modulus E_* (E).
    R : float
        Grain radius (d).
    k : float
        Entropy constant of Eq. (1).

    Returns
    -------
    ndarray, shape of ``kappa``
        xi (d^(-1/3) E^(-2/3); theta = xi fbar^(5/3)).
    """
    return work_prefactor_3d(R, Estar) / (k * np.asarray(kappa, dtype=float))


def theta_3d(kappa, mean_force, Estar: float, R: float, k: float = 1.0):
    """Mechanical temperature theta = xi fbar^(5/3), Eqs. (15)-(16).

    Parameters
    ----------
    kappa : array_like
        Fitted kappa_3D values (dimensionless).
    mean_force : array_like
        Mean contact force fbar (E d^2), broadcast against ``kappa``.
    Estar : float
        Reduced modulus E_* (E).
    R : float
        Grain radius (d).
    k : float
        Entropy constant of Eq. (1).

    Returns
    -------
    ndarray
        theta, an energy (E d^3); broadcast shape of the inputs.
    """
    return xi_3d(kappa, Estar, R, k) * np.asarray(mean_force, dtype=float) ** (5.0 / 3.0)
