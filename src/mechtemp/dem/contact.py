r"""Normal contact laws: force and energy of one frictionless contact.

All laws are numba-compiled scalar functions, selected by an integer id so that the
force kernels can branch on it without Python overhead.  Each law comes with its energy,
and the energy is the exact integral of the force over the approach, so the minimiser
minimises a true potential.  Units: reduced (length d, stress E); ``Es`` is the reduced
modulus E_* = E / (2 (1 - nu^2)) (below Eq. 6 of the paper) in units of E.

Geometry.  Two grains of radii R1, R2 at centre distance r overlap by
:math:`\delta = R_1 + R_2 - r`.  The paper's contact "radius" a is the half-width of the
geometric intersection of the two undeformed disks / spheres (the paper uses
:math:`r = 2\sqrt{R^2-a^2}` for equal grains, Sec. II B), generalised to unequal radii as

.. math::  r = \sqrt{R_1^2-a^2} + \sqrt{R_2^2-a^2},\qquad
           a^2 = \frac{\delta\,(r+R_2-R_1)(r+R_1-R_2)(r+R_1+R_2)}{4r^2}

(the second form is the cancellation-free lens formula), so :math:`a^2 \approx 2R_*\delta`
for small overlap, with :math:`1/R_* = 1/R_1 + 1/R_2`.  A flat wall is a grain of infinite
radius: :math:`a^2 = \delta(2R-\delta)`, :math:`R_* = R`.

Laws (``LAWS`` maps names to ids):

``paper2d``  (Eq. 6) :math:`f = \pi E_* a^2 / (4 R_*)`, force per unit disk length,
             exact in the centre distance through a(r) above.
             Energy :math:`W = \int f\,(-dr) = \frac{\pi E_*}{4R_*}\sum_i \int_0^a \frac{a'^3\,da'}{\sqrt{R_i^2-a'^2}}
             = \frac{\pi E_*}{4R_*}\sum_i \frac{a^4 (2R_i+s_i)}{3(R_i+s_i)^2}`,
             :math:`s_i=\sqrt{R_i^2-a^2}` (for equal radii this is the paper's Eq. 7).
``linear2d`` the small-overlap limit of ``paper2d``: :math:`f = (\pi/2) E_* \delta`,
             :math:`W = (\pi/4) E_* \delta^2`.
``paper3d``  (Eq. 9) :math:`f = 4 E_* a^3 / (3 R_*)` with the same geometric a; energy
             :math:`W = \frac{4E_*}{3R_*}\sum_i\int_0^a \frac{a'^4\,da'}{\sqrt{R_i^2-a'^2}}`
             (for equal radii the paper's Eq. 10).
``hertz3d``  textbook Hertz, :math:`f = \tfrac43 E_* \sqrt{R_*}\,\delta^{3/2}`,
             :math:`W = \tfrac{8}{15} E_* \sqrt{R_*}\,\delta^{5/2}`.

How the two 3D forms differ.  Hertz's contact radius obeys :math:`a_H^2 = R_*\delta`, the
paper's geometric one :math:`a^2 \approx 2R_*\delta`.  At equal overlap ``paper3d`` is
therefore :math:`2^{3/2} \approx 2.83` times stiffer than ``hertz3d``; equivalently, at equal
force the paper's overlap is half Hertz's.  Since forces scale as p d^2 at fixed structure,
a packing under ``paper3d`` at pressure p deforms as a ``hertz3d`` packing at
:math:`p/2^{3/2}`: the paper's GPa axis corresponds to a Hertz axis divided by 2.83.
"""

from __future__ import annotations

import numpy as np
from numba import njit

PAPER2D, LINEAR2D, PAPER3D, HERTZ3D = 0, 1, 2, 3
LAWS = {"paper2d": PAPER2D, "linear2d": LINEAR2D, "paper3d": PAPER3D, "hertz3d": HERTZ3D}
LAW_DIM = {PAPER2D: 2, LINEAR2D: 2, PAPER3D: 3, HERTZ3D: 3}


#: law id -> name
LAW_NAMES = {v: k for k, v in LAWS.items()}


def check_law(law, dim) -> int:
    """The id of a contact law given by name or id, checked against the dimension: the one check
    of a law wherever it enters (the config, a packing file,
    :func:`mechtemp.dem.compaction.compact`).

    Parameters
    ----------
    law : str or int
        A name of :data:`LAWS` or one of its ids.
    dim : int
        The dimension of the grains, 2 or 3.

    Returns
    -------
    int
        The law's id.

    Raises
    ------
    ValueError
        If ``dim`` is not 2 or 3, the law is unknown, or it is not a ``dim``-D law.
    TypeError
        If ``law`` is neither a name nor an integer id.
    """
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or int(dim) not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    if isinstance(law, str):
        if law not in LAWS:
            raise ValueError(f"unknown contact law {law!r} (law); choose one of {sorted(LAWS)}")
        lid = LAWS[law]
    elif isinstance(law, (int, np.integer)) and not isinstance(law, (bool, np.bool_)):
        if int(law) not in LAW_DIM:
            raise ValueError(f"unknown contact law id {law!r} (law); the ids are {LAWS}")
        lid = int(law)
    else:
        raise TypeError(f"law must be a contact law name or id, got {law!r}")
    if LAW_DIM[lid] != dim:
        raise ValueError(f"contact law {LAW_NAMES[lid]!r} (law) is a {LAW_DIM[lid]}D law, not {int(dim)}D")
    return lid


def law_id(name: str, dim: int) -> int:
    """Integer id of a contact law by name; checks it belongs to ``dim``.

    Parameters
    ----------
    name : {"paper2d", "linear2d", "paper3d", "hertz3d"}
        The law's name.
    dim : int
        The scene's dimension, 2 or 3.

    Returns
    -------
    int
        The law's id (:data:`PAPER2D`, :data:`LINEAR2D`, :data:`PAPER3D` or :data:`HERTZ3D`).

    Raises
    ------
    ValueError
        If the name is unknown or the law is not a ``dim``-D law.
    """
    if not isinstance(name, str):
        raise ValueError(f"unknown contact law {name!r}; choose one of {sorted(LAWS)}")
    return check_law(name, dim)


# --------------------------------------------------------------------------- geometry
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
def _paper2d_energy_term(a2, R):
    # int_0^a a'^3 / sqrt(R^2 - a'^2) da', cancellation-free: a^4 (2R + s) / (3 (R + s)^2)
    s = np.sqrt(max(R * R - a2, 0.0))
    return a2 * a2 * (2.0 * R + s) / (3.0 * (R + s) ** 2)


@njit(cache=True)
def _paper3d_energy_term(a2, R):
    # int_0^a a'^4 / sqrt(R^2 - a'^2) da'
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


# --------------------------------------------------------------------------- laws
@njit(cache=True)
def pair_force_energy(law, r, R1, R2, Es):
    """Repulsive normal force magnitude and energy of a grain pair at centre distance r.

    Returns ``(f, W)``; (0, 0) when the grains do not overlap.

    Parameters
    ----------
    law : int
        Contact law id (:func:`law_id`).
    r : float
        Centre distance [d].
    R1, R2 : float
        Radii [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    f : float
        Force [E d (2D, per unit thickness), E d^2 (3D)].
    W : float
        Energy [E d^2 (2D, per unit thickness), E d^3 (3D)].

    Notes
    -----
    Symmetric in (R1, R2) to the last bit: the radii are put in order before anything is
    computed, so a pair's law is evaluated once for both grains (Newton's third law exactly).
    """
    if R2 < R1:
        R1, R2 = R2, R1
    delta = R1 + R2 - r
    if delta <= 0.0:
        return 0.0, 0.0
    Rs = R1 * R2 / (R1 + R2)
    if law == LINEAR2D:
        return 0.5 * np.pi * Es * delta, 0.25 * np.pi * Es * delta * delta
    if law == HERTZ3D:
        c = Es * np.sqrt(Rs * delta)
        return 4.0 / 3.0 * c * delta, 8.0 / 15.0 * c * delta * delta
    a2 = lens_a2(r, R1, R2)
    if law == PAPER2D:
        c = 0.25 * np.pi * Es / Rs
        return c * a2, c * (_paper2d_energy_term(a2, R1) + _paper2d_energy_term(a2, R2))
    # PAPER3D
    c = 4.0 * Es / (3.0 * Rs)
    return (c * a2 * np.sqrt(a2), c * (_paper3d_energy_term(a2, R1) + _paper3d_energy_term(a2, R2)))


@njit(cache=True)
def pair_force(law, r, R1, R2, Es):
    """Force of :func:`pair_force_energy` without the energy (the minimiser's hot loop).

    Parameters
    ----------
    law : int
        Contact law id (:func:`law_id`).
    r : float
        Centre distance [d].
    R1, R2 : float
        Radii [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    float
        Force [E d (2D), E d^2 (3D)]; 0 without overlap.  Symmetric in (R1, R2) to the last
        bit, as :func:`pair_force_energy`.
    """
    if R2 < R1:
        R1, R2 = R2, R1
    delta = R1 + R2 - r
    if delta <= 0.0:
        return 0.0
    Rs = R1 * R2 / (R1 + R2)
    if law == LINEAR2D:
        return 0.5 * np.pi * Es * delta
    if law == HERTZ3D:
        return 4.0 / 3.0 * Es * np.sqrt(Rs * delta) * delta
    a2 = lens_a2(r, R1, R2)
    if law == PAPER2D:
        return 0.25 * np.pi * Es / Rs * a2
    return 4.0 * Es / (3.0 * Rs) * a2 * np.sqrt(a2)


@njit(cache=True)
def wall_force_energy(law, h, R, Es):
    """Force and energy of a grain of radius R whose centre is at distance h from a wall.

    The wall is a flat of the grains' material (a grain of infinite radius, R_* = R).

    Parameters
    ----------
    law : int
        Contact law id (:func:`law_id`).
    h : float
        Distance of the grain's centre from the wall plane [d].
    R : float
        Grain radius [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    f : float
        Force [E d (2D), E d^2 (3D)]; 0 without overlap.
    W : float
        Energy [E d^2 (2D), E d^3 (3D)]; 0 without overlap.
    """
    delta = R - h
    if delta <= 0.0:
        return 0.0, 0.0
    if law == LINEAR2D:
        return 0.5 * np.pi * Es * delta, 0.25 * np.pi * Es * delta * delta
    if law == HERTZ3D:
        c = Es * np.sqrt(R * delta)
        return 4.0 / 3.0 * c * delta, 8.0 / 15.0 * c * delta * delta
    a2 = delta * (R + h)
    if law == PAPER2D:
        c = 0.25 * np.pi * Es / R
        return c * a2, c * _paper2d_energy_term(a2, R)
    c = 4.0 * Es / (3.0 * R)
    return c * a2 * np.sqrt(a2), c * _paper3d_energy_term(a2, R)


@njit(cache=True)
def pair_stiffness(law, r, R1, R2, Es):
    """Contact stiffness k = df/d(delta) at the current distance (for the time step).

    Parameters
    ----------
    law : int
        Contact law id (:func:`law_id`).
    r : float
        Centre distance [d].
    R1, R2 : float
        Radii [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    float
        Stiffness [E (2D, per unit thickness), E d (3D)].  Symmetric in (R1, R2) to the last
        bit, as :func:`pair_force_energy`.
    """
    if R2 < R1:
        R1, R2 = R2, R1
    delta = R1 + R2 - r
    Rs = R1 * R2 / (R1 + R2)
    if law == LINEAR2D:
        return 0.5 * np.pi * Es
    if law == HERTZ3D:
        return 2.0 * Es * np.sqrt(Rs * max(delta, 0.0))
    # d(a^2)/d(delta) = -d(a^2)/dr with a^2 = R1^2 - d1^2, d1 = (r^2 + R1^2 - R2^2) / (2r)
    d1 = (r * r + R1 * R1 - R2 * R2) / (2.0 * r)
    da2 = 2.0 * d1 * (0.5 - (R1 * R1 - R2 * R2) / (2.0 * r * r))
    if law == PAPER2D:
        return 0.25 * np.pi * Es / Rs * da2
    a2 = max(lens_a2(r, R1, R2), 0.0)
    return 4.0 * Es / (3.0 * Rs) * 1.5 * np.sqrt(a2) * da2


@njit(cache=True)
def wall_stiffness(law, h, R, Es):
    """Stiffness df/d(delta) of a grain-wall contact at centre-wall distance h.

    Parameters
    ----------
    law : int
        Contact law id (:func:`law_id`).
    h : float
        Distance of the grain's centre from the wall plane [d].
    R : float
        Grain radius [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    float
        Stiffness [E (2D), E d (3D)].
    """
    delta = R - h
    if law == LINEAR2D:
        return 0.5 * np.pi * Es
    if law == HERTZ3D:
        return 2.0 * Es * np.sqrt(R * max(delta, 0.0))
    # a^2 = delta (2R - delta), d(a^2)/d(delta) = 2h
    if law == PAPER2D:
        return 0.25 * np.pi * Es / R * 2.0 * h
    a2 = max(delta * (R + h), 0.0)
    return 4.0 * Es / (3.0 * R) * 1.5 * np.sqrt(a2) * 2.0 * h


def max_stiffness(law: int, Rs: float, Es: float, delta_max: float) -> float:
    """Upper bound of the contact stiffness over overlaps up to ``delta_max`` (Python side).

    Parameters
    ----------
    law : int
        Contact law id (:func:`law_id`).
    Rs : float
        Effective radius R_* of the contact [d].
    Es : float
        Reduced modulus E_* [E].
    delta_max : float
        Largest overlap considered [d].

    Returns
    -------
    float
        The bound [E (2D), E d (3D)].
    """
    if law in (LINEAR2D, PAPER2D):
        # paper2d softens with overlap: its stiffness is largest at touching, pi E_* / 2
        return 0.5 * np.pi * Es
    if law == HERTZ3D:
        return 2.0 * Es * np.sqrt(Rs * max(delta_max, 0.0))
    return 2.0**1.5 * 2.0 * Es * np.sqrt(Rs * max(delta_max, 0.0))
