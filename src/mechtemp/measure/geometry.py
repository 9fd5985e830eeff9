"""Geometry of a packing: grain and box volumes, wall areas, bulk regions, packing fraction,
grain deformation (data contract: :mod:`mechtemp.measure`)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

# ----------------------------------------------------------------------------- helpers


def _dim(positions) -> int:
    positions = np.asarray(positions)
    if positions.ndim != 2 or positions.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {positions.shape}")
    return positions.shape[1]


def _int_array(a, name) -> np.ndarray:
    a = np.asarray(a)
    if a.size == 0:
        return np.zeros(0, dtype=np.int64)
    if not np.issubdtype(a.dtype, np.integer):
        raise TypeError(f"{name} must be an integer array, got dtype {a.dtype}")
    return a.astype(np.int64, copy=False).ravel()


def _box(box_lo, box_hi, dim=None):
    lo = np.asarray(box_lo, dtype=float).ravel()
    hi = np.asarray(box_hi, dtype=float).ravel()
    if lo.shape != hi.shape or lo.size not in (2, 3) or (dim is not None and lo.size != dim):
        raise ValueError(f"box_lo/box_hi must both have shape ({dim or 'D'},), got {lo.shape}, {hi.shape}")
    if np.any(hi <= lo):
        raise ValueError(f"box_hi must exceed box_lo on every axis, got lo={lo}, hi={hi}")
    return lo, hi


def minimum_image(vectors, box_lo, box_hi) -> np.ndarray:
    """Minimum-image form of difference vectors in a periodic orthorhombic cell: (M, D).

    .. math::  d' = d - L \\, \\mathrm{round}(d / L), \\qquad L = \\mathrm{box\\_hi} - \\mathrm{box\\_lo}

    Each component is brought into ``[-L_k / 2, L_k / 2]``: the shortest of the vector's images.

    Parameters
    ----------
    vectors : array_like, shape (M, D)
        Difference vectors, e.g. ``x_j - x_i`` [d].
    box_lo, box_hi : array_like, shape (D,)
        Faces of the periodic cell [d].

    Returns
    -------
    ndarray, shape (M, D)
        The minimum-image vectors [d].

    Raises
    ------
    ValueError
        If the cell is malformed or does not match the vectors' dimension.
    """
    d = np.asarray(vectors, dtype=float)
    lo, hi = _box(box_lo, box_hi, d.shape[-1])
    L = hi - lo
    return d - L * np.round(d / L)


def wrap_positions(positions, box_lo, box_hi) -> np.ndarray:
    """Positions wrapped into the periodic cell, measured from its lower corner: (N, D) in [0, L).

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d], anywhere.
    box_lo, box_hi : array_like, shape (D,)
        Faces of the periodic cell [d].

    Returns
    -------
    ndarray, shape (N, D)
        ``(x - box_lo) mod L``, each component in ``[0, L_k)`` (as ``scipy.spatial.cKDTree``'s
        ``boxsize`` wants them) [d].
    """
    x = np.asarray(positions, dtype=float)
    lo, hi = _box(box_lo, box_hi, _dim(x))
    L = hi - lo
    s = np.mod(x - lo, L)
    return np.where(s >= L, 0.0, s)  # a tiny negative component rounds to L itself


def grain_volumes(radii, dim: int) -> np.ndarray:
    """Volume of each grain: ``pi R^2`` (2D: area per unit thickness) or ``4/3 pi R^3`` (3D).

    Parameters
    ----------
    radii : array_like, shape (N,)
        Grain radii [d].
    dim : int
        Dimension D, 2 or 3.

    Returns
    -------
    ndarray, shape (N,)
        Grain volumes [d^D].

    Raises
    ------
    ValueError
        If ``dim`` is neither 2 nor 3.
    """
    r = np.asarray(radii, dtype=float)
    if dim == 2:
        return math.pi * r**2
    if dim == 3:
        return (4.0 / 3.0) * math.pi * r**3
    raise ValueError(f"dim must be 2 or 3, got {dim}")


def box_volume(box_lo, box_hi) -> float:
    """``prod(box_hi - box_lo)``: area in 2D, volume in 3D [d^D].

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].

    Returns
    -------
    float
        The box volume [d^D].

    Raises
    ------
    ValueError
        If the corners are not both of shape (2,) or (3,), or ``box_hi <= box_lo`` on an axis.
    """
    lo, hi = _box(box_lo, box_hi)
    return float(np.prod(hi - lo))


def wall_areas(box_lo, box_hi) -> np.ndarray:
    """Area of each wall, indexed by wall id ``2k`` / ``2k + 1``: (2D,) [d^(D-1)].

    The area of a wall normal to axis ``k`` is the product of the box extents along the other
    axes (2D: a length; 3D: an area).

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].

    Returns
    -------
    ndarray, shape (2D,)
        Wall areas [d^(D-1)], lower and upper wall of each axis in turn.

    Raises
    ------
    ValueError
        If the box is malformed (see :func:`box_volume`).
    """
    lo, hi = _box(box_lo, box_hi)
    L = hi - lo
    per_axis = np.array([np.prod(np.delete(L, k)) for k in range(L.size)])
    return np.repeat(per_axis, 2)


def shrink_box(box_lo, box_hi, margin: float):
    """Region ``[box_lo + margin, box_hi - margin]`` (a box shrunk by ``margin`` [d] from every wall).

    Raises ``ValueError`` if the region would be empty.

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    margin : float
        Distance from every wall [d], >= 0.

    Returns
    -------
    region_lo, region_hi : ndarray, shape (D,)
        Corners of the region [d].

    Raises
    ------
    ValueError
        If the box is malformed, ``margin`` < 0 or the region would be empty.
    """
    lo, hi = _box(box_lo, box_hi)
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    rlo, rhi = lo + margin, hi - margin
    if np.any(rhi <= rlo):
        raise ValueError(f"margin {margin} d leaves no bulk region in box {lo}..{hi}")
    return rlo, rhi


def bulk_mask(positions, box_lo, box_hi, margin: float = 2.0, *, periodic: bool = False) -> np.ndarray:
    """Grains whose centres lie farther than ``margin`` [d] from every wall: (N,) bool.

    Default ``margin = 2`` mean diameters.  ``margin = 0`` selects every grain inside the box.
    In a periodic cell (``periodic=True``) there is no wall and no wall layer: every grain is
    bulk, whatever ``margin``.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    margin : float
        Distance from every wall [d], >= 0.
    periodic : bool
        Whether the box is a periodic cell (then every grain is bulk).

    Returns
    -------
    ndarray of bool, shape (N,)
        True for the bulk grains.

    Raises
    ------
    ValueError
        If the shapes do not match, the box is malformed or ``margin`` < 0.
    """
    x = np.asarray(positions, dtype=float)
    lo, hi = _box(box_lo, box_hi, _dim(x))
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    if periodic:
        return np.ones(x.shape[0], dtype=bool)
    return np.all((x - lo > margin) & (hi - x > margin), axis=1)


def _in_region(positions, region_lo, region_hi) -> np.ndarray:
    x = np.asarray(positions, dtype=float)
    return np.all((x >= region_lo) & (x <= region_hi), axis=1)


# ----------------------------------------------------------------------------- geometry


def _below_fraction(s, dim):
    """Fraction of a disk (2D) / sphere (3D) volume below a plane at s radii from its centre."""
    s = np.clip(s, -1.0, 1.0)
    if dim == 2:
        return (np.arccos(-s) + s * np.sqrt(1.0 - s * s)) / math.pi
    return (1.0 + s) ** 2 * (2.0 - s) / 4.0


def region_volume_fraction(positions, radii, region_lo, region_hi) -> np.ndarray:
    r"""Fraction of each grain's volume inside a box region, slab rule: (N,) in [0, 1].

    .. math::  w_i = \prod_k \left[F\!\left(\tfrac{hi_k - x_{ik}}{R_i}\right)
        - F\!\left(\tfrac{lo_k - x_{ik}}{R_i}\right)\right]

    with ``F(s)`` the fraction of a disk, ``(arccos(-s) + s sqrt(1 - s^2)) / pi``, or of a
    sphere, ``(1 + s)^2 (2 - s) / 4``, below a plane at ``s`` radii from its centre.  Exact
    for a grain cut by one face of the region; for a grain cut by two or more faces (at an
    edge or corner) the product is an approximation.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    radii : array_like, shape (N,)
        Grain radii [d].
    region_lo, region_hi : array_like, shape (D,)
        Corners of the region [d].

    Returns
    -------
    ndarray, shape (N,)
        The fractions w_i, in [0, 1].

    Raises
    ------
    ValueError
        If the shapes do not match or the region is malformed.
    """
    x = np.asarray(positions, dtype=float)
    D = _dim(x)
    rlo, rhi = _box(region_lo, region_hi, D)
    R = np.asarray(radii, dtype=float)[:, None]
    return np.prod(_below_fraction((rhi - x) / R, D) - _below_fraction((rlo - x) / R, D), axis=1)


def packing_fraction(
    positions, radii, box_lo, box_hi, *, region_lo=None, region_hi=None, method: str = "slab"
) -> float:
    r"""Packing (area/volume) fraction phi, overlaps ignored.

    .. math::  \phi = \frac{1}{V} \sum_i w_i v_i,
        \quad v_i = \pi R_i^2 \ (2D), \ \tfrac43 \pi R_i^3 \ (3D)

    Without a region: ``w_i = 1`` for all grains, over the box volume (the sliver of a grain
    pressed past a wall plane is counted as inside).  With ``region_lo``/``region_hi``:
    ``method="slab"`` (default) weights each grain by the fraction of its volume inside the
    region (:func:`region_volume_fraction`), which removes the O(d/L) error of cutting grains
    at the faces; ``method="centre"`` takes the whole volumes of the grains whose centres lie
    in the region (exact for a crystal only in a region of whole lattice periods).  Overlap
    volumes are counted twice, so phi is slightly overestimated under load.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    radii : array_like, shape (N,)
        Grain radii [d].
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    region_lo, region_hi : array_like, shape (D,), optional
        Corners of a measuring region [d]; without them, the whole box.
    method : {"slab", "centre"}
        How grains cut by the region's faces count (region only).

    Returns
    -------
    float
        The packing fraction phi (dimensionless).

    Raises
    ------
    ValueError
        If the shapes do not match, a box is malformed or ``method`` is unknown.
    """
    x = np.asarray(positions, dtype=float)
    D = _dim(x)
    v = grain_volumes(radii, D)
    if region_lo is None and region_hi is None:
        return float(v.sum() / box_volume(box_lo, box_hi))
    rlo, rhi = _box(region_lo, region_hi, D)
    if method == "slab":
        w = region_volume_fraction(x, radii, rlo, rhi)
    elif method == "centre":
        w = _in_region(x, rlo, rhi).astype(float)
    else:
        raise ValueError(f"method must be 'slab' or 'centre', got {method!r}")
    return float(np.sum(w * v) / np.prod(rhi - rlo))


def deformation(contact_overlap, radii) -> dict:
    """Grain deformation from the contact overlaps, as fractions of the mean diameter 2 mean(R).

    Returns ``{"max": max(delta)/(2 R_mean), "mean": mean(delta)/(2 R_mean), "mean_diameter": 2 R_mean}``.
    ``delta`` is the total overlap of a contact (the sum of both grains' indentations).

    Parameters
    ----------
    contact_overlap : array_like, shape (Nc,)
        Overlap delta of each contact [d].
    radii : array_like, shape (N,)
        Grain radii [d].

    Returns
    -------
    dict
        ``max`` and ``mean`` (float, dimensionless; NaN without contacts) and
        ``mean_diameter`` (float, [d]).
    """
    delta = np.asarray(contact_overlap, dtype=float)
    dm = 2.0 * float(np.mean(radii))
    if delta.size == 0:
        return {"max": float("nan"), "mean": float("nan"), "mean_diameter": dm}
    return {"max": float(delta.max() / dm), "mean": float(delta.mean() / dm), "mean_diameter": dm}


def deformation_from_mean_force(
    fbar: float, overlap_from_force: Callable[[float], float], mean_diameter: float = 1.0
) -> float:
    """Deformation computed from the mean force: ``delta(f-bar) / d``.

    The paper's 8.8 % (3D, 10 GPa) is "particle deformation calculated from the observed mean
    force"; ``overlap_from_force`` is the inverse contact law delta(f) of the engine (e.g.
    3D Hertz ``delta = (3 f / (4 E_* sqrt(R*)))^(2/3)``), ``mean_diameter`` in the same units.

    Parameters
    ----------
    fbar : float
        Mean contact force [E d (2D), E d^2 (3D)].
    overlap_from_force : callable
        delta(f): overlap [d] of a contact carrying the force f.
    mean_diameter : float
        Mean grain diameter [d].

    Returns
    -------
    float
        delta(fbar) / mean_diameter (dimensionless).
    """
    return float(overlap_from_force(fbar)) / float(mean_diameter)
