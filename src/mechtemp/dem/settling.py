"""How far and how long a gravity deposit must fall before it can be at rest.

Two bounds, from the container and the grains alone (reduced units: length d, time tau):

- the settled column is at most :func:`settled_height_max` high: the grains' volume over the
  container's cross-section at the loosest packing fraction a settled frictionless packing
  has (:data:`LOOSEST`, 0.70 in 2D and 0.45 in 3D; tests/test_compaction.py sees 0.70-0.86 and
  0.45-0.66);
- the top of the initial gas (packing fraction ``phi_start``) must therefore fall at least the
  difference of the two heights, which no grain does faster than in free fall,
  sqrt(2 h / g), nor, under a viscous drag gamma, faster than at the terminal speed g / gamma:
  :func:`min_fall_time`.

The config check (:mod:`mechtemp.config`) refuses a ``deposition.max_time`` below the fall
time, and the deposition (:func:`mechtemp.dem.deposition.make_packing`) accepts "at rest" only
after that time and with the deposit's top below that height: grains that start at rest have
no kinetic energy before they have fallen, so the kinetic energy alone says nothing.
"""

from __future__ import annotations

import math

#: lowest box packing fraction of a settled frictionless packing, per dimension
LOOSEST = {2: 0.70, 3: 0.45}


def mean_grain_volume(dim: int, polydispersity: float) -> float:
    """Mean volume (2D: area) of a grain whose diameters are uniform within +-w of the mean 1.

    Parameters
    ----------
    dim : int
        Dimension, 2 or 3.
    polydispersity : float
        Half-width w of the diameter distribution, in [0, 1).

    Returns
    -------
    float
        pi / 4 (1 + w^2 / 3) in 2D, pi / 6 (1 + w^2) in 3D [d^D].
    """
    w = float(polydispersity)
    return math.pi / 4.0 * (1.0 + w * w / 3.0) if dim == 2 else math.pi / 6.0 * (1.0 + w * w)


def settled_height_max(volume: float, area: float, dim: int) -> float:
    """Highest a settled column of grains of total ``volume`` can be in a container of
    cross-section ``area`` (at the packing fraction :data:`LOOSEST`).

    Parameters
    ----------
    volume : float
        Total grain volume (2D: area) [d^D].
    area : float
        Container cross-section (2D: width) [d^(D-1)].
    dim : int
        Dimension, 2 or 3.

    Returns
    -------
    float
        The height [d].
    """
    return float(volume) / (LOOSEST[dim] * float(area))


def min_fall_time(volume: float, area: float, dim: int, *, phi_start: float, gravity: float, drag: float) -> float:
    """Shortest time in which the top of the initial gas can come down to a settled column.

    Parameters
    ----------
    volume : float
        Total grain volume (2D: area) [d^D].
    area : float
        Container cross-section (2D: width) [d^(D-1)].
    dim : int
        Dimension, 2 or 3.
    phi_start : float
        Packing fraction of the initial gas.
    gravity : float
        Acceleration of gravity [d / tau^2].
    drag : float
        Viscous drag rate [1 / tau] (0: none).

    Returns
    -------
    float
        max(sqrt(2 h / g), drag h / g) [tau], h the difference of the gas's height and
        :func:`settled_height_max` (0 if the gas is no higher).
    """
    fall = max(float(volume) / (float(phi_start) * float(area)) - settled_height_max(volume, area, dim), 0.0)
    return max(math.sqrt(2.0 * fall / gravity), (drag or 0.0) * fall / gravity)
