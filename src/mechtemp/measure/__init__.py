"""Measurements on a static packing: rattlers, Z, mean force, Love-Weber stress, packing
fraction, grain deformation and crystallinity.

Every function is a pure function of the arrays of the data contract below; none of them
reads files or changes its inputs.  Reduced units throughout: length in mean grain
diameters ``d`` (the data need not have ``2 mean(R) = 1`` exactly; where a length is
normalised the docstring says by what), stress in Young's modulus ``E``.  In 2D a "volume"
is an area and a force is per unit disk thickness, so a 2D stress is a force per length.

Data contract (``D`` = dimension, 2 or 3)
-----------------------------------------
positions : (N, D) float64            grain centres [d]
radii : (N,) float64                  grain radii [d]
box_lo, box_hi : (D,) float64         wall planes ``x_k = box_lo[k]`` and ``x_k = box_hi[k]`` [d]
contact_i, contact_j : (Nc,) int      grain-grain contacts, ``i < j``
contact_force : (Nc,) float64         normal force magnitude, > 0 repulsive [E d (2D), E d^2 (3D)]
contact_overlap : (Nc,) float64       ``R_i + R_j - |r_ij|`` [d]
contact_branch : (Nc, D) float64      branch vector ``x_j - x_i`` [d]
wall_grain : (Nw,) int                grain of each grain-wall contact
wall_id : (Nw,) int                   ``2k`` = lower wall of axis k, ``2k + 1`` = upper wall
wall_contact_force : (Nw,) float64    normal force magnitude, > 0
wall_contact_overlap : (Nw,) float64  ``R_g - distance(centre, wall plane)`` [d]

Periodic cell: a state may instead be a periodic orthorhombic cell (the workflow's dataset
attribute ``boundary = "periodic"``; absent = walls).  Then ``box_lo``, ``box_hi`` are the
cell's faces (positions wrapped into ``[lo, hi)``), ``contact_branch`` is the minimum-image
``x_j - x_i``, and there are no wall contacts (the ``wall_*`` arrays are empty).  The
functions that care take ``periodic=`` explicitly (:func:`measure_packing` also reads the
attribute): every grain is bulk, the Love-Weber stress counts whole bars over the cell, bonds
and the cutoff neighbour search go by minimum image (:func:`minimum_image`).

Choices (see each function for the details)
-------------------------------------------
- Rattlers (:func:`find_rattlers`): a grain with fewer than ``D + 1`` contacts is removed
  with its contacts, iteratively.  Wall contacts count towards a grain's stability by default
  (``count_wall_contacts=True``): a grain pressed against a wall by ``D`` grains is
  mechanically stable.  Z never counts wall contacts.
- Love-Weber stress (:func:`love_weber_stress`): the "bar" (line-segment) rule.  Each
  contact's force is carried along its branch segment between the two centres, and each
  grain-wall force along the segment from the grain centre to the wall plane; a segment
  contributes ``f n (x) n`` times its length inside the region.  Over the whole box this is
  exactly the boundary (wall) stress of a packing in static equilibrium; over a bulk region
  it is the exact volume average of the bar stress field, and converges to the wall stress as
  the region grows.
- Packing fraction in a region (:func:`packing_fraction`): each grain weighted by the
  fraction of its volume inside the region (exact for a grain cut by one face), overlaps
  ignored; ``method="centre"`` counts whole grains whose centres lie inside instead.
- Crystallinity: 2D psi_6 over contacting neighbours (fallback to a distance cutoff for
  grains with fewer than ``D + 1`` contacts); 3D Steinhardt q_6 and the ten Wolde-Frenkel
  criterion over neighbours within a distance cutoff by default (a crystal's q_6 needs its
  whole first shell, which a rigid-grain packing does not press into contact).
"""

from __future__ import annotations

from mechtemp.measure.geometry import (
    box_volume,
    bulk_mask,
    deformation,
    deformation_from_mean_force,
    grain_volumes,
    minimum_image,
    packing_fraction,
    region_volume_fraction,
    shrink_box,
    wall_areas,
    wrap_positions,
)
from mechtemp.measure.network import (
    contact_numbers,
    coordination_number,
    coordination_summary,
    find_rattlers,
    mean_force,
    normalised_forces,
    wall_contact_numbers,
)
from mechtemp.measure.order import (
    neighbour_pairs,
    psi6,
    psi6_summary,
    q6_summary,
    steinhardt_q,
    steinhardt_qlm,
    ten_wolde_crystalline,
)
from mechtemp.measure.packing import measure_packing
from mechtemp.measure.stress import boundary_stress, love_weber_stress, pressure_from_stress, wall_stress

__all__ = [
    "grain_volumes",
    "box_volume",
    "wall_areas",
    "shrink_box",
    "bulk_mask",
    "minimum_image",
    "wrap_positions",
    "contact_numbers",
    "wall_contact_numbers",
    "find_rattlers",
    "coordination_number",
    "coordination_summary",
    "mean_force",
    "normalised_forces",
    "love_weber_stress",
    "wall_stress",
    "boundary_stress",
    "pressure_from_stress",
    "region_volume_fraction",
    "packing_fraction",
    "deformation",
    "deformation_from_mean_force",
    "neighbour_pairs",
    "psi6",
    "psi6_summary",
    "steinhardt_qlm",
    "steinhardt_q",
    "ten_wolde_crystalline",
    "q6_summary",
    "measure_packing",
]
