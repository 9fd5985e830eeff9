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

import math
from collections.abc import Callable, Mapping

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "grain_volumes",
    "box_volume",
    "wall_areas",
    "shrink_box",
    "bulk_mask",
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


def grain_volumes(radii, dim: int) -> np.ndarray:
    """Volume of each grain: ``pi R^2`` (2D: area per unit thickness) or ``4/3 pi R^3`` (3D).

    radii : (N,) [d].  Returns (N,) [d^D].
    """
    r = np.asarray(radii, dtype=float)
    if dim == 2:
        return math.pi * r**2
    if dim == 3:
        return (4.0 / 3.0) * math.pi * r**3
    raise ValueError(f"dim must be 2 or 3, got {dim}")


def box_volume(box_lo, box_hi) -> float:
    """``prod(box_hi - box_lo)``: area in 2D, volume in 3D [d^D]."""
    lo, hi = _box(box_lo, box_hi)
    return float(np.prod(hi - lo))


def wall_areas(box_lo, box_hi) -> np.ndarray:
    """Area of each wall, indexed by wall id ``2k`` / ``2k + 1``: (2D,) [d^(D-1)].

    The area of a wall normal to axis ``k`` is the product of the box extents along the other
    axes (2D: a length; 3D: an area).
    """
    lo, hi = _box(box_lo, box_hi)
    L = hi - lo
    per_axis = np.array([np.prod(np.delete(L, k)) for k in range(L.size)])
    return np.repeat(per_axis, 2)


def shrink_box(box_lo, box_hi, margin: float):
    """Region ``[box_lo + margin, box_hi - margin]`` (a box shrunk by ``margin`` [d] from every wall).

    Raises ``ValueError`` if the region would be empty.
    """
    lo, hi = _box(box_lo, box_hi)
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    rlo, rhi = lo + margin, hi - margin
    if np.any(rhi <= rlo):
        raise ValueError(f"margin {margin} d leaves no bulk region in box {lo}..{hi}")
    return rlo, rhi


def bulk_mask(positions, box_lo, box_hi, margin: float = 2.0) -> np.ndarray:
    """Grains whose centres lie farther than ``margin`` [d] from every wall: (N,) bool.

    Default ``margin = 2`` mean diameters.  ``margin = 0`` selects every grain inside the box.
    """
    x = np.asarray(positions, dtype=float)
    lo, hi = _box(box_lo, box_hi, _dim(x))
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    return np.all((x - lo > margin) & (hi - x > margin), axis=1)


def _in_region(positions, region_lo, region_hi) -> np.ndarray:
    x = np.asarray(positions, dtype=float)
    return np.all((x >= region_lo) & (x <= region_hi), axis=1)


# ----------------------------------------------------------------------------- contacts


def contact_numbers(n_grains: int, contact_i, contact_j, *, active=None, wall_grain=None) -> np.ndarray:
    """Number of contacts of each grain: (N,) int.

    Counts the grain-grain contacts in ``active`` ((Nc,) bool, default all); if
    ``wall_grain`` is given, the grain-wall contacts are added (for pictures only: Z never
    counts wall contacts).
    """
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    if active is not None:
        active = np.asarray(active, dtype=bool)
        ci, cj = ci[active], cj[active]
    n = np.bincount(ci, minlength=n_grains) + np.bincount(cj, minlength=n_grains)
    if wall_grain is not None:
        n = n + wall_contact_numbers(n_grains, wall_grain)
    if n.size != n_grains:
        raise ValueError(f"contact index out of range for n_grains={n_grains}")
    return n


def wall_contact_numbers(n_grains: int, wall_grain, *, active=None) -> np.ndarray:
    """Number of grain-wall contacts of each grain: (N,) int."""
    wg = _int_array(wall_grain, "wall_grain")
    if active is not None:
        wg = wg[np.asarray(active, dtype=bool)]
    n = np.bincount(wg, minlength=n_grains)
    if n.size != n_grains:
        raise ValueError(f"wall_grain index out of range for n_grains={n_grains}")
    return n


def find_rattlers(
    n_grains: int,
    contact_i,
    contact_j,
    dim: int,
    *,
    wall_grain=None,
    count_wall_contacts: bool = True,
    contact_force=None,
    wall_contact_force=None,
    force_tol: float = 0.0,
    min_contacts: int | None = None,
) -> np.ndarray:
    """Rattlers, found iteratively: (N,) bool, True for a rattler.

    A grain with fewer than ``min_contacts`` (default ``D + 1``: 3 in 2D, 4 in 3D) contacts
    cannot be in stable frictionless equilibrium; it is marked a rattler and its contacts are
    removed, which can leave a neighbour under-coordinated: repeat until no grain changes.

    Wall contacts: with ``count_wall_contacts=True`` (default) a grain's grain-wall contacts
    count towards its ``D + 1`` (a wall is an immovable, always-stable partner); they are never
    removed by the cascade.  With ``False`` only grain-grain contacts count, so every grain at
    a wall needs ``D + 1`` grain partners.  Either way Z (:func:`coordination_number`) counts
    grain-grain contacts only.

    A contact whose force is ``<= force_tol`` is ignored (only if the forces are passed).
    The test is the contact count only; it does not check that the contacts surround the
    grain (a grain with ``D + 1`` contacts in one hemisphere would pass).

    Parameters
    ----------
    n_grains : N
    contact_i, contact_j : (Nc,) int
    dim : D, 2 or 3
    wall_grain : (Nw,) int, optional
    contact_force : (Nc,) float, optional;  wall_contact_force : (Nw,) float, optional
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    need = dim + 1 if min_contacts is None else int(min_contacts)
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    if ci.shape != cj.shape:
        raise ValueError("contact_i and contact_j must have the same length")
    active = np.ones(ci.size, dtype=bool)
    if contact_force is not None:
        active &= np.asarray(contact_force, dtype=float) > force_tol
    n_wall = np.zeros(n_grains, dtype=np.int64)
    if wall_grain is not None and count_wall_contacts:
        wactive = None
        if wall_contact_force is not None:
            wactive = np.asarray(wall_contact_force, dtype=float) > force_tol
        n_wall = wall_contact_numbers(n_grains, wall_grain, active=wactive)
    rattler = np.zeros(n_grains, dtype=bool)
    while True:
        n = contact_numbers(n_grains, ci, cj, active=active) + n_wall
        new = (~rattler) & (n < need)
        if not new.any():
            return rattler
        rattler |= new
        active &= ~(rattler[ci] | rattler[cj])


def coordination_number(n_grains: int, contact_i, contact_j, *, rattlers=None, grain_mask=None) -> float:
    """Coordination number Z: mean number of grain-grain contacts per grain.

    .. math::  Z = \\frac{1}{|S|} \\sum_{i \\in S} n_i

    where ``n_i`` counts grain i's contacts with partners that are not rattlers, and ``S`` is
    the set of non-rattler grains in ``grain_mask`` ((N,) bool, e.g. :func:`bulk_mask`; the
    partner may lie outside ``S``).  With neither ``rattlers`` nor ``grain_mask`` this is
    the raw ``2 Nc / N``; with ``rattlers`` only it is ``2 Nc' / N'`` over the non-rattlers.
    Wall contacts never count.  Same formula in 2D and 3D.  NaN if ``S`` is empty.
    """
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    keep = np.ones(n_grains, dtype=bool)
    active = None
    if rattlers is not None:
        rattlers = np.asarray(rattlers, dtype=bool)
        keep &= ~rattlers
        active = ~(rattlers[ci] | rattlers[cj])
    if grain_mask is not None:
        keep &= np.asarray(grain_mask, dtype=bool)
    if not keep.any():
        return float("nan")
    n = contact_numbers(n_grains, ci, cj, active=active)
    return float(n[keep].sum() / keep.sum())


def coordination_summary(
    positions,
    radii,
    box_lo,
    box_hi,
    contact_i,
    contact_j,
    *,
    wall_grain=None,
    count_wall_contacts: bool = True,
    bulk_margin: float = 2.0,
) -> dict:
    """Z four ways plus rattler statistics, as a dict of scalars and per-grain arrays.

    Keys: ``Z_raw`` (2Nc/N), ``Z`` (rattlers excluded), ``Z_bulk_raw``, ``Z_bulk`` (grains
    farther than ``bulk_margin`` [d] from every wall), ``n_grains``, ``n_rattlers``,
    ``rattler_fraction``, ``n_bulk``; arrays ``rattlers`` (N,) bool and ``n_contacts`` (N,) int
    (grain-grain contacts among non-rattlers; for colouring pictures).
    """
    x = np.asarray(positions, dtype=float)
    D, N = _dim(x), x.shape[0]
    r = find_rattlers(N, contact_i, contact_j, D, wall_grain=wall_grain, count_wall_contacts=count_wall_contacts)
    bulk = bulk_mask(x, box_lo, box_hi, bulk_margin)
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    return {
        "Z_raw": coordination_number(N, ci, cj),
        "Z": coordination_number(N, ci, cj, rattlers=r),
        "Z_bulk_raw": coordination_number(N, ci, cj, grain_mask=bulk),
        "Z_bulk": coordination_number(N, ci, cj, rattlers=r, grain_mask=bulk),
        "n_grains": N,
        "n_rattlers": int(r.sum()),
        "rattler_fraction": float(r.mean()) if N else float("nan"),
        "n_bulk": int(bulk.sum()),
        "rattlers": r,
        "n_contacts": contact_numbers(N, ci, cj, active=~(r[ci] | r[cj])),
    }


# ----------------------------------------------------------------------------- forces


def mean_force(contact_force, *, mask=None) -> float:
    """Mean grain-grain contact force f-bar over the contacts in ``mask`` (default all).

    contact_force : (Nc,) [E d in 2D, E d^2 in 3D].  Grain-wall contacts are not included.
    The default includes contacts touching rattlers (their forces are ~0 in equilibrium);
    pass a mask to exclude them.
    """
    f = np.asarray(contact_force, dtype=float)
    if mask is not None:
        f = f[np.asarray(mask, dtype=bool)]
    if f.size == 0:
        raise ValueError("no contacts: mean force undefined")
    return float(f.mean())


def normalised_forces(contact_force, *, fbar: float | None = None, mask=None) -> np.ndarray:
    """x = f / f-bar, the variable of P(x) (Eqs. 8, 11): (Nc',) dimensionless.

    ``fbar`` defaults to :func:`mean_force` of the same (masked) forces, so ``mean(x) = 1``.
    """
    f = np.asarray(contact_force, dtype=float)
    if mask is not None:
        f = f[np.asarray(mask, dtype=bool)]
    if fbar is None:
        fbar = mean_force(f)
    if not fbar > 0:
        raise ValueError(f"mean force must be > 0, got {fbar}")
    return f / fbar


# ----------------------------------------------------------------------------- stress


def _segment_fraction(p0, p1, lo, hi) -> np.ndarray:
    """Fraction of each segment p0 -> p1 ((M, D) each) inside the box [lo, hi] (Liang-Barsky)."""
    d = p1 - p0
    tmin = np.zeros(p0.shape[0])
    tmax = np.ones(p0.shape[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(p0.shape[1]):
            dk = d[:, k]
            par = dk == 0.0
            inside = (p0[:, k] >= lo[k]) & (p0[:, k] <= hi[k])
            t1 = (lo[k] - p0[:, k]) / dk
            t2 = (hi[k] - p0[:, k]) / dk
            ta, tb = np.minimum(t1, t2), np.maximum(t1, t2)
            tmin = np.where(par, np.where(inside, tmin, 1.0), np.maximum(tmin, ta))
            tmax = np.where(par, np.where(inside, tmax, 0.0), np.minimum(tmax, tb))
    return np.clip(tmax - tmin, 0.0, 1.0)


def _wall_arms(positions, box_lo, box_hi, wall_grain, wall_id):
    """Segments from each wall-contact grain's centre to its wall plane: p0, p1 (Nw, D)."""
    x = np.asarray(positions, dtype=float)
    lo, hi = _box(box_lo, box_hi, x.shape[1])
    wg, wid = _int_array(wall_grain, "wall_grain"), _int_array(wall_id, "wall_id")
    if np.any((wid < 0) | (wid >= 2 * x.shape[1])):
        raise ValueError(f"wall_id must lie in 0..{2 * x.shape[1] - 1}")
    axis, upper = wid // 2, (wid % 2) == 1
    p0 = x[wg]
    p1 = p0.copy()
    p1[np.arange(wg.size), axis] = np.where(upper, hi[axis], lo[axis])
    return p0, p1


def love_weber_stress(
    positions,
    contact_i,
    contact_branch,
    contact_force,
    region_lo,
    region_hi,
    *,
    wall_grain=None,
    wall_id=None,
    wall_contact_force=None,
    box_lo=None,
    box_hi=None,
):
    """Love-Weber (bar-rule) mean stress tensor in a box-shaped region; compressive positive.

    .. math::

        \\sigma = \\frac{1}{V} \\sum_c f_c \\, \\ell_c^{\\rm in} \\, \\hat n_c \\otimes \\hat n_c,
        \\qquad p = \\mathrm{tr}\\,\\sigma / D

    Each grain-grain contact c is a bar along its branch segment from ``x_i`` to
    ``x_i + l_c`` (``l_c`` = ``contact_branch``, ``n_c = l_c/|l_c|``) carrying its normal force
    ``f_c``; ``l_c^in`` is the length of that segment inside the region (the whole-bar form
    ``f_c n_c (x) l_c`` for a segment fully inside).  If wall contacts are passed (with
    ``box_lo``/``box_hi`` to locate the walls), each is a bar from the grain centre to the
    wall plane along the wall normal.  ``V`` is the region's area (2D) or volume (3D).

    For a packing in static equilibrium, with region = the whole box and the wall contacts
    included, this equals :func:`boundary_stress` exactly (its diagonal = the wall stress of
    :func:`wall_stress`).  For a region inside the box it is the exact average of the bar stress
    field over the region, so it converges to the wall stress as the region grows.  Without
    wall contacts, the whole-box value is smaller by ``sum_w f_w (R_w - delta_w) / V`` per axis.

    Parameters
    ----------
    positions : (N, D) [d];  contact_i : (Nc,) int;  contact_branch : (Nc, D) [d]
    contact_force : (Nc,) [E d (2D) | E d^2 (3D)]
    region_lo, region_hi : (D,) [d], e.g. from :func:`shrink_box`
    wall_grain, wall_id, wall_contact_force : (Nw,), optional;  box_lo, box_hi : (D,)

    Returns
    -------
    sigma : (D, D) [E]
    p : float, trace / D [E]
    """
    x = np.asarray(positions, dtype=float)
    D = _dim(x)
    rlo, rhi = _box(region_lo, region_hi, D)
    ci = _int_array(contact_i, "contact_i")
    l = np.asarray(contact_branch, dtype=float).reshape(-1, D)
    f = np.asarray(contact_force, dtype=float).ravel()
    if not (ci.size == l.shape[0] == f.size):
        raise ValueError("contact_i, contact_branch and contact_force must have the same length")
    p0, p1, ff = x[ci], x[ci] + l, f
    if wall_grain is not None:
        if wall_id is None or wall_contact_force is None or box_lo is None or box_hi is None:
            raise ValueError("wall contacts need wall_id, wall_contact_force, box_lo and box_hi")
        w0, w1 = _wall_arms(x, box_lo, box_hi, wall_grain, wall_id)
        p0, p1 = np.vstack([p0, w0]), np.vstack([p1, w1])
        ff = np.concatenate([ff, np.asarray(wall_contact_force, dtype=float).ravel()])
    seg = p1 - p0
    length = np.linalg.norm(seg, axis=1)
    ok = length > 0
    n = np.zeros_like(seg)
    n[ok] = seg[ok] / length[ok, None]
    w = ff * length * _segment_fraction(p0, p1, rlo, rhi)
    V = float(np.prod(rhi - rlo))
    sigma = np.einsum("c,ca,cb->ab", w, n, n) / V
    return sigma, pressure_from_stress(sigma)


def pressure_from_stress(sigma) -> float:
    """p = tr(sigma) / D, compressive positive [E]."""
    s = np.asarray(sigma, dtype=float)
    return float(np.trace(s) / s.shape[0])


def wall_stress(box_lo, box_hi, wall_id, wall_contact_force) -> np.ndarray:
    """Normal stress on each wall: (2D,) [E], indexed by wall id (2k lower, 2k+1 upper, axis k).

    .. math::  \\sigma_w = \\frac{1}{A_w} \\sum_{c \\in w} f_c

    with ``A_w`` from :func:`wall_areas` (2D: the wall's length; 3D: its area).  In
    equilibrium the lower and upper walls of an axis carry the same stress, the ``sigma_kk`` of
    the packing; under hydrostatic compaction all equal the applied p.
    """
    wid = _int_array(wall_id, "wall_id")
    A = wall_areas(box_lo, box_hi)
    F = np.bincount(wid, weights=np.asarray(wall_contact_force, dtype=float), minlength=A.size)
    if F.size != A.size:
        raise ValueError(f"wall_id out of range for a {A.size // 2}D box")
    return F / A


def boundary_stress(positions, box_lo, box_hi, wall_grain, wall_id, wall_contact_force) -> np.ndarray:
    """Mean stress of the box from the wall forces alone: (D, D) [E], compressive positive.

    .. math::  \\sigma_{ab} = \\frac{1}{V} \\sum_w s_w f_w \\, x^{c}_{w,a} \\, \\delta_{b k_w}

    (Cauchy's average-stress theorem, ``sigma = -(1/V) sum x_c (x) F_on_grain``), where ``x^c_w`` is the
    contact point (the grain centre moved onto the wall plane), ``k_w`` the wall's axis and
    ``s_w = +1`` for an upper, ``-1`` for a lower wall.  Its diagonal is ``(F_up x_hi - F_lo x_lo)/V``,
    equal to :func:`wall_stress` when the two walls of an axis carry equal total force; the
    off-diagonal part is the first moment of the wall force distribution (nonzero if a wall
    is loaded unevenly).
    """
    x = np.asarray(positions, dtype=float)
    D = _dim(x)
    _, xc = _wall_arms(x, box_lo, box_hi, wall_grain, wall_id)
    wid = _int_array(wall_id, "wall_id")
    s = np.where(wid % 2 == 1, 1.0, -1.0) * np.asarray(wall_contact_force, dtype=float)
    e = np.zeros((wid.size, D))
    e[np.arange(wid.size), wid // 2] = 1.0
    return np.einsum("w,wa,wb->ab", s, xc, e) / box_volume(box_lo, box_hi)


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
    """
    x = np.asarray(positions, dtype=float)
    D = _dim(x)
    rlo, rhi = _box(region_lo, region_hi, D)
    R = np.asarray(radii, dtype=float)[:, None]
    return np.prod(_below_fraction((rhi - x) / R, D) - _below_fraction((rlo - x) / R, D), axis=1)


def packing_fraction(positions, radii, box_lo, box_hi, *, region_lo=None, region_hi=None,
                     method: str = "slab") -> float:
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
    """
    delta = np.asarray(contact_overlap, dtype=float)
    dm = 2.0 * float(np.mean(radii))
    if delta.size == 0:
        return {"max": float("nan"), "mean": float("nan"), "mean_diameter": dm}
    return {"max": float(delta.max() / dm), "mean": float(delta.mean() / dm), "mean_diameter": dm}


def deformation_from_mean_force(fbar: float, overlap_from_force: Callable[[float], float], mean_diameter: float = 1.0) -> float:
    """Deformation computed from the mean force: ``delta(f-bar) / d``.

    The paper's 8.8 % (3D, 10 GPa) is "particle deformation calculated from the observed mean
    force"; ``overlap_from_force`` is the inverse contact law delta(f) of the engine (e.g.
    3D Hertz ``delta = (3 f / (4 E_* sqrt(R*)))^(2/3)``), ``mean_diameter`` in the same units.
    """
    return float(overlap_from_force(fbar)) / float(mean_diameter)


# ----------------------------------------------------------------------------- crystallinity


def neighbour_pairs(
    positions,
    radii,
    contact_i=None,
    contact_j=None,
    *,
    mode: str = "contacts",
    cutoff: float = 1.2,
    fallback_min: int | None = None,
    fallback_mask=None,
):
    """Directed neighbour pairs (src, dst) for bond-order parameters.

    ``mode="contacts"``: the grain-grain contacts, both directions; a grain with fewer than
    ``fallback_min`` contacts (default ``D + 1``, i.e. a rattler-like grain), or in
    ``fallback_mask`` ((N,) bool, e.g. the rattlers of :func:`find_rattlers`), instead gets
    every grain within the distance cutoff.  ``mode="cutoff"``: every pair with centre distance
    ``< cutoff * 2 mean(R)`` (default 1.2 mean diameters, inside the first minimum of g(r) of a
    dense packing, below the fcc second shell at sqrt(2) d).  Returns two (M,) int arrays.
    """
    x = np.asarray(positions, dtype=float)
    D, N = _dim(x), x.shape[0]
    rc = cutoff * 2.0 * float(np.mean(radii))
    if mode == "cutoff":
        pairs = cKDTree(x).query_pairs(rc, output_type="ndarray")
        return np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    if mode != "contacts":
        raise ValueError(f"mode must be 'contacts' or 'cutoff', got {mode!r}")
    if contact_i is None or contact_j is None:
        raise ValueError("mode='contacts' needs contact_i and contact_j")
    ci, cj = _int_array(contact_i, "contact_i"), _int_array(contact_j, "contact_j")
    src, dst = np.concatenate([ci, cj]), np.concatenate([cj, ci])
    need = D + 1 if fallback_min is None else fallback_min
    low = contact_numbers(N, ci, cj) < need
    if fallback_mask is not None:
        low |= np.asarray(fallback_mask, dtype=bool)
    low = np.flatnonzero(low)
    if low.size:
        keep = ~np.isin(src, low)
        src, dst = src[keep], dst[keep]
        lists = cKDTree(x).query_ball_point(x[low], rc)
        fs = np.concatenate([np.full(len(nb), g) for g, nb in zip(low, lists)] + [np.zeros(0, int)])
        fd = np.concatenate([np.asarray(nb, dtype=np.int64) for nb in lists] + [np.zeros(0, int)])
        ok = fs != fd
        src, dst = np.concatenate([src, fs[ok]]), np.concatenate([dst, fd[ok]])
    return src.astype(np.int64), dst.astype(np.int64)


def psi6(positions, src, dst, *, order: int = 6) -> np.ndarray:
    """2D bond-orientational order per grain: (N,) complex, NaN for a grain without neighbours.

    .. math::  \\psi_{6,i} = \\frac{1}{n_i} \\sum_{j \\in \\mathcal N(i)} e^{6 i \\theta_{ij}}

    ``theta_ij`` is the angle of ``x_j - x_i`` to the x axis; the neighbours are the directed
    pairs of :func:`neighbour_pairs`.  Triangular lattice: 1 (every bond at a multiple of 60 deg);
    square lattice interior: 0 (bonds 0, 90, 180, 270 deg give 1 - 1 + 1 - 1).  2D only.
    """
    x = np.asarray(positions, dtype=float)
    if _dim(x) != 2:
        raise ValueError("psi6 is a 2D order parameter; use steinhardt_q in 3D")
    N = x.shape[0]
    src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
    b = x[dst] - x[src]
    z = np.exp(1j * order * np.arctan2(b[:, 1], b[:, 0]))
    n = np.bincount(src, minlength=N)
    s = np.bincount(src, weights=z.real, minlength=N) + 1j * np.bincount(src, weights=z.imag, minlength=N)
    out = np.full(N, np.nan + 0j)
    has = n > 0
    out[has] = s[has] / n[has]
    return out


def psi6_summary(psi, *, mask=None, threshold: float = 0.7) -> dict:
    """Global and local hexatic order from per-grain psi6 ((N,) complex, see :func:`psi6`).

    ``global`` = |<psi6_i>| (phase-coherent, 1 for a single crystal, ~0 for a polycrystal),
    ``local`` = <|psi6_i|>, ``crystalline_fraction`` = fraction with ``|psi6_i| > threshold``
    (default 0.7), over the grains in ``mask`` whose psi6 is defined.
    """
    psi = np.asarray(psi)
    ok = np.isfinite(psi)
    if mask is not None:
        ok &= np.asarray(mask, dtype=bool)
    p = psi[ok]
    if p.size == 0:
        return {"global": float("nan"), "local": float("nan"), "crystalline_fraction": float("nan"), "n": 0}
    a = np.abs(p)
    return {"global": float(abs(p.mean())), "local": float(a.mean()),
            "crystalline_fraction": float(np.mean(a > threshold)), "n": int(p.size)}


def _sph_harm(l, m, polar, azimuth):
    import scipy.special as sps

    if hasattr(sps, "sph_harm_y"):  # SciPy >= 1.15
        return sps.sph_harm_y(l, m, polar, azimuth)
    return sps.sph_harm(m, l, azimuth, polar)  # pragma: no cover  (older SciPy; removed in 1.17)


def steinhardt_qlm(positions, src, dst, *, l: int = 6) -> np.ndarray:
    """Per-grain bond-order vector q_lm(i): (N, 2l+1) complex, m = -l..l; NaN if no neighbours.

    .. math::  q_{lm}(i) = \\frac{1}{n_i} \\sum_{j \\in \\mathcal N(i)} Y_{lm}(\\hat r_{ij})

    3D only (Steinhardt, Nelson & Ronchetti, PRB 28, 784 (1983)).
    """
    x = np.asarray(positions, dtype=float)
    if _dim(x) != 3:
        raise ValueError("Steinhardt q_l needs 3D positions; use psi6 in 2D")
    N = x.shape[0]
    src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
    b = x[dst] - x[src]
    r = np.linalg.norm(b, axis=1)
    polar = np.arccos(np.clip(b[:, 2] / r, -1.0, 1.0))
    azimuth = np.mod(np.arctan2(b[:, 1], b[:, 0]), 2 * np.pi)
    n = np.bincount(src, minlength=N).astype(float)
    q = np.full((N, 2 * l + 1), np.nan + 0j)
    has = n > 0
    for k, m in enumerate(range(-l, l + 1)):
        y = _sph_harm(l, m, polar, azimuth)
        s = np.bincount(src, weights=y.real, minlength=N) + 1j * np.bincount(src, weights=y.imag, minlength=N)
        q[has, k] = s[has] / n[has]
    return q


def steinhardt_q(qlm) -> np.ndarray:
    """Rotation-invariant q_l per grain from :func:`steinhardt_qlm`: (N,) float.

    .. math::  q_l(i) = \\sqrt{\\frac{4\\pi}{2l+1} \\sum_{m=-l}^{l} |q_{lm}(i)|^2}

    Ideal first shells, l = 6: fcc 0.5745, hcp 0.4848, bcc (8 nn) 0.6285, bcc (8+6) 0.5106,
    sc 0.3536; an ideal gas gives ~ 1/sqrt(n_i)-small values.
    """
    qlm = np.asarray(qlm)
    l = (qlm.shape[1] - 1) // 2
    return np.sqrt(4 * np.pi / (2 * l + 1) * np.sum(np.abs(qlm) ** 2, axis=1))


def ten_wolde_crystalline(qlm, src, dst, *, dot_threshold: float = 0.7, min_connections: int = 7):
    """ten Wolde-Frenkel crystalline grains: (N,) bool and (N,) int connection counts.

    .. math::  d_{ij} = \\mathrm{Re} \\sum_m \\hat q_{6m}(i) \\hat q^*_{6m}(j), \\quad
        \\hat q_{6m}(i) = q_{6m}(i) / \\sqrt{\\textstyle\\sum_m |q_{6m}(i)|^2}

    A bond i-j is "connected" if ``d_ij > dot_threshold`` (default 0.7); a grain with at
    least ``min_connections`` (default 7) connected bonds is crystalline (ten Wolde, Ruiz-Montero
    & Frenkel, J. Chem. Phys. 104, 9932 (1996)).
    """
    qlm = np.asarray(qlm)
    N = qlm.shape[0]
    norm = np.sqrt(np.sum(np.abs(qlm) ** 2, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        qh = qlm / norm[:, None]
    src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
    dij = np.real(np.sum(qh[src] * np.conj(qh[dst]), axis=1))
    conn = np.bincount(src, weights=np.nan_to_num(dij, nan=-1.0) > dot_threshold, minlength=N).astype(np.int64)
    return conn >= min_connections, conn


def q6_summary(positions, src, dst, *, mask=None, dot_threshold: float = 0.7, min_connections: int = 7) -> dict:
    """3D crystallinity: ``q6_mean`` (<q6_i>), ``q6_global`` (q6 of the averaged q_6m, phase
    coherent), ``crystalline_fraction`` (ten Wolde), over grains in ``mask`` with neighbours;
    also per-grain ``q6`` (N,) and ``crystalline`` (N,) bool."""
    qlm = steinhardt_qlm(positions, src, dst, l=6)
    q6 = steinhardt_q(qlm)
    cryst, _ = ten_wolde_crystalline(qlm, src, dst, dot_threshold=dot_threshold, min_connections=min_connections)
    ok = np.isfinite(q6)
    if mask is not None:
        ok &= np.asarray(mask, dtype=bool)
    if not ok.any():
        nan = float("nan")
        return {"q6_mean": nan, "q6_global": nan, "crystalline_fraction": nan, "n": 0, "q6": q6, "crystalline": cryst}
    return {
        "q6_mean": float(q6[ok].mean()),
        "q6_global": float(steinhardt_q(qlm[ok].mean(axis=0, keepdims=True))[0]),
        "crystalline_fraction": float(cryst[ok].mean()),
        "n": int(ok.sum()),
        "q6": q6,
        "crystalline": cryst,
    }


# ----------------------------------------------------------------------------- one packing


def measure_packing(
    packing: Mapping,
    *,
    bulk_margin: float = 2.0,
    count_wall_contacts: bool = True,
    crystal_neighbours: str | None = None,
    crystal_cutoff: float = 1.2,
    overlap_from_force: Callable[[float], float] | None = None,
) -> dict:
    """Every scalar measurement of one packing, as a flat dict (for a table row).

    ``packing`` maps the data-contract names (positions, radii, box_lo, box_hi, contact_i,
    contact_j, contact_force, contact_overlap, contact_branch, wall_grain, wall_id,
    wall_contact_force, optionally pressure) to arrays; an ``xarray.Dataset`` works.
    ``crystal_neighbours`` defaults to ``"contacts"`` in 2D and ``"cutoff"`` in 3D.
    Stresses in E, lengths in d, forces in E d^(D-1).
    """
    names = ("positions", "radii", "box_lo", "box_hi", "contact_i", "contact_j", "contact_force",
             "contact_overlap", "contact_branch", "wall_grain", "wall_id", "wall_contact_force")
    missing = [k for k in names if k not in packing]
    if missing:
        raise KeyError(f"packing lacks {missing}")
    g = {k: np.asarray(packing[k]) for k in names}
    if "pressure" in packing:
        g["pressure"] = np.asarray(packing["pressure"])
    x, R = g["positions"].astype(float), g["radii"].astype(float)
    D, N = _dim(x), x.shape[0]
    lo, hi = _box(g["box_lo"], g["box_hi"], D)
    ci, cj, f = g["contact_i"], g["contact_j"], g["contact_force"].astype(float)
    wg, wid, wf = g["wall_grain"], g["wall_id"], g["wall_contact_force"].astype(float)
    out: dict = {"dim": D, "pressure": float(g["pressure"]) if "pressure" in g else float("nan")}
    zs = coordination_summary(x, R, lo, hi, ci, cj, wall_grain=wg,
                              count_wall_contacts=count_wall_contacts, bulk_margin=bulk_margin)
    out.update({k: v for k, v in zs.items() if np.isscalar(v)})
    out["n_grain_contacts"] = int(np.size(ci))
    out["n_wall_contacts"] = int(np.size(wg))
    out["mean_force"] = mean_force(f)
    rlo, rhi = shrink_box(lo, hi, bulk_margin)
    s_box, p_box = love_weber_stress(x, ci, g["contact_branch"], f, lo, hi, wall_grain=wg, wall_id=wid,
                                     wall_contact_force=wf, box_lo=lo, box_hi=hi)
    s_bulk, p_bulk = love_weber_stress(x, ci, g["contact_branch"], f, rlo, rhi, wall_grain=wg, wall_id=wid,
                                       wall_contact_force=wf, box_lo=lo, box_hi=hi)
    sw = wall_stress(lo, hi, wid, wf)
    out.update({"p_love_weber_box": p_box, "p_love_weber_bulk": p_bulk, "p_wall": float(sw.mean())})
    for k in range(D):
        out[f"sigma_box_{k}{k}"] = float(s_box[k, k])
        out[f"sigma_bulk_{k}{k}"] = float(s_bulk[k, k])
        out[f"sigma_wall_{k}_lower"] = float(sw[2 * k])
        out[f"sigma_wall_{k}_upper"] = float(sw[2 * k + 1])
    out["Z_mean_force"] = out["Z"] * out["mean_force"]
    out["phi"] = packing_fraction(x, R, lo, hi)
    out["phi_bulk"] = packing_fraction(x, R, lo, hi, region_lo=rlo, region_hi=rhi)
    dfm = deformation(g["contact_overlap"], R)
    out["deformation_max"], out["deformation_mean"] = dfm["max"], dfm["mean"]
    if overlap_from_force is not None:
        out["deformation_from_mean_force"] = deformation_from_mean_force(out["mean_force"], overlap_from_force,
                                                                         dfm["mean_diameter"])
    mode = crystal_neighbours or ("contacts" if D == 2 else "cutoff")
    src, dst = neighbour_pairs(x, R, ci, cj, mode=mode, cutoff=crystal_cutoff, fallback_mask=zs["rattlers"])
    bulk = bulk_mask(x, lo, hi, bulk_margin)
    if D == 2:
        ps = psi6_summary(psi6(x, src, dst), mask=bulk)
        out.update({"psi6_global": ps["global"], "psi6_local": ps["local"],
                    "crystalline_fraction": ps["crystalline_fraction"]})
    else:
        qs = q6_summary(x, src, dst, mask=bulk)
        out.update({"q6_mean": qs["q6_mean"], "q6_global": qs["q6_global"],
                    "crystalline_fraction": qs["crystalline_fraction"]})
    out["crystal_neighbours"] = mode
    return out
