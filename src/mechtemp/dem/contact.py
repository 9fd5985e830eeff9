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

Laws: the rows of the registry :data:`mechtemp.dem.laws.REGISTRY` (``LAWS`` maps their names to
ids), each defined in its own module, where its force, energy, stiffness and inverse are
derived:

``paper2d``  (Eq. 6) :math:`f = \pi E_* a^2 / (4 R_*)`, exact in r through a(r)
             (:mod:`mechtemp.dem.laws.paper2d`);
``linear2d`` its small-overlap limit :math:`f = (\pi/2) E_* \delta` (:mod:`mechtemp.dem.laws.linear2d`);
``paper3d``  (Eq. 9) :math:`f = 4 E_* a^3 / (3 R_*)` with the same geometric a
             (:mod:`mechtemp.dem.laws.paper3d`);
``hertz3d``  textbook Hertz, :math:`f = \tfrac43 E_* \sqrt{R_*}\,\delta^{3/2}` (:mod:`mechtemp.dem.laws.hertz3d`).

The five numba functions that take the law id (the force kernels call them) are the
if-chain of :mod:`mechtemp.dem.laws.dispatch`, generated from the registry.

How the two 3D forms differ.  Hertz's contact radius obeys :math:`a_H^2 = R_*\delta`, the
paper's geometric one :math:`a^2 \approx 2R_*\delta`.  At equal overlap ``paper3d`` is
therefore :math:`2^{3/2} \approx 2.83` times stiffer than ``hertz3d``; equivalently, at equal
force the paper's overlap is half Hertz's.  Since forces scale as p d^2 at fixed structure,
a packing under ``paper3d`` at pressure p deforms as a ``hertz3d`` packing at
:math:`p/2^{3/2}`: the paper's GPa axis corresponds to a Hertz axis divided by 2.83.
"""

from __future__ import annotations

from mechtemp.dem.laws import LAW_DIM, LAW_NAMES, LAWS, check_law, law_row
from mechtemp.dem.laws.dispatch import (
    pair_force,
    pair_force_energy,
    pair_stiffness,
    wall_force_energy,
    wall_stiffness,
)
from mechtemp.dem.laws.geometry import lens_a2
from mechtemp.dem.laws.geometry import paper2d_energy_term as _paper2d_energy_term
from mechtemp.dem.laws.geometry import paper3d_energy_term as _paper3d_energy_term

__all__ = [
    "HERTZ3D",
    "LAWS",
    "LAW_DIM",
    "LAW_NAMES",
    "LINEAR2D",
    "PAPER2D",
    "PAPER3D",
    "check_law",
    "law_id",
    "lens_a2",
    "max_stiffness",
    "pair_force",
    "pair_force_energy",
    "pair_overlap",
    "pair_stiffness",
    "wall_force_energy",
    "wall_overlap",
    "wall_stiffness",
    "_paper2d_energy_term",
    "_paper3d_energy_term",
]

#: the ids of the four laws of the paper's reproduction (compile-time constants in numba code)
PAPER2D, LINEAR2D, PAPER3D, HERTZ3D = (LAWS[n] for n in ("paper2d", "linear2d", "paper3d", "hertz3d"))


def law_id(name: str, dim: int) -> int:
    """Integer id of a contact law by name; checks it belongs to ``dim``.

    Parameters
    ----------
    name : str
        The law's name (a key of :data:`LAWS`).
    dim : int
        The scene's dimension, 2 or 3.

    Returns
    -------
    int
        The law's id.

    Raises
    ------
    ValueError
        If the name is unknown or the law is not a ``dim``-D law.
    """
    if not isinstance(name, str):
        raise ValueError(f"unknown contact law {name!r}; choose one of {sorted(LAWS)}")
    return check_law(name, dim)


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
    return law_row(law).max_stiffness(Rs, Es, delta_max)


def pair_overlap(law, f, R: float, Es: float):
    """Overlap of two equal grains of radius R carrying contact force f (the law inverted).

    Parameters
    ----------
    law : str or int
        Contact law name or id.
    f : array_like
        Contact forces [E d^(D-1)], >= 0.
    R : float
        Grain radius [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    ndarray or float
        Overlaps delta = 2R - r [d].
    """
    return law_row(law).pair_overlap(f, R, Es)


def wall_overlap(law, f, R: float, Es: float):
    """Overlap of a grain of radius R on a wall carrying contact force f (the law inverted).

    Parameters
    ----------
    law : str or int
        Contact law name or id.
    f : array_like
        Contact forces [E d^(D-1)], >= 0.
    R : float
        Grain radius [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    ndarray or float
        Overlaps delta = R - h [d].
    """
    return law_row(law).wall_overlap(f, R, Es)
