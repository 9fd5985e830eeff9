"""Stress of a static packing: Love-Weber (bar rule) in a region, wall stress, boundary stress
(data contract: :mod:`mechtemp.measure`)."""

from __future__ import annotations

import numpy as np

from mechtemp.measure.geometry import _box, _dim, _int_array, box_volume, wall_areas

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
    periodic: bool = False,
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

    Periodic cell (``periodic=True``): the region is the whole cell (``region_lo``,
    ``region_hi`` = its faces), the branch vectors are the minimum-image ones, and every bar
    counts in full, ``l_c^in = |l_c|``, without clipping at the faces: the part of a bar that
    sticks out of one face is, by periodicity, the image of a part inside the cell at the
    opposite face, so the whole bars give the exact cell average of the bar stress field, the
    virial stress of the cell (``p`` at equilibrium under the hydrostatic p).  No wall contacts.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    contact_i : array_like of int, shape (Nc,)
        First grain of each contact (the bar starts at its centre).
    contact_branch : array_like, shape (Nc, D)
        Branch vector ``x_j - x_i`` of each contact [d].
    contact_force : array_like, shape (Nc,)
        Normal force of each contact [E d (2D) | E d^2 (3D)].
    region_lo, region_hi : array_like, shape (D,)
        Corners of the region [d], e.g. from :func:`shrink_box`.
    wall_grain, wall_id, wall_contact_force : array_like, shape (Nw,), optional
        Grain, wall id and normal force of each grain-wall contact.
    box_lo, box_hi : array_like, shape (D,), optional
        Wall planes [d]; needed with the wall contacts.
    periodic : bool
        Whether the region is a periodic cell (whole bars, no clipping, no wall contacts).

    Returns
    -------
    sigma : ndarray, shape (D, D)
        Stress tensor [E].
    p : float
        trace / D [E].

    Raises
    ------
    ValueError
        If the contact arrays differ in length, the region is malformed, wall contacts come
        without ``wall_id``, ``wall_contact_force``, ``box_lo`` and ``box_hi``, or with
        ``periodic``.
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
    if periodic and wall_grain is not None and np.size(wall_grain):
        raise ValueError("a periodic cell has no walls, but wall contacts were passed")
    if wall_grain is not None and not periodic:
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
    w = ff * length if periodic else ff * length * _segment_fraction(p0, p1, rlo, rhi)
    V = float(np.prod(rhi - rlo))
    sigma = np.einsum("c,ca,cb->ab", w, n, n) / V
    return sigma, pressure_from_stress(sigma)


def pressure_from_stress(sigma) -> float:
    """p = tr(sigma) / D, compressive positive [E].

    Parameters
    ----------
    sigma : array_like, shape (D, D)
        Stress tensor [E].

    Returns
    -------
    float
        The pressure [E].
    """
    s = np.asarray(sigma, dtype=float)
    return float(np.trace(s) / s.shape[0])


def wall_stress(box_lo, box_hi, wall_id, wall_contact_force) -> np.ndarray:
    """Normal stress on each wall: (2D,) [E], indexed by wall id (2k lower, 2k+1 upper, axis k).

    .. math::  \\sigma_w = \\frac{1}{A_w} \\sum_{c \\in w} f_c

    with ``A_w`` from :func:`wall_areas` (2D: the wall's length; 3D: its area).  In
    equilibrium the lower and upper walls of an axis carry the same stress, the ``sigma_kk`` of
    the packing; under hydrostatic compaction all equal the applied p.

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    wall_id : array_like of int, shape (Nw,)
        Wall of each grain-wall contact.
    wall_contact_force : array_like, shape (Nw,)
        Normal force of each grain-wall contact [E d (2D), E d^2 (3D)].

    Returns
    -------
    ndarray, shape (2D,)
        Normal stress on each wall [E].

    Raises
    ------
    ValueError
        If a wall id is out of range or the box is malformed.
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

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    wall_grain, wall_id : array_like of int, shape (Nw,)
        Grain and wall of each grain-wall contact.
    wall_contact_force : array_like, shape (Nw,)
        Normal force of each grain-wall contact [E d (2D), E d^2 (3D)].

    Returns
    -------
    ndarray, shape (D, D)
        Stress tensor [E].

    Raises
    ------
    ValueError
        If a wall id is out of range or the box is malformed.
    """
    x = np.asarray(positions, dtype=float)
    D = _dim(x)
    _, xc = _wall_arms(x, box_lo, box_hi, wall_grain, wall_id)
    wid = _int_array(wall_id, "wall_id")
    s = np.where(wid % 2 == 1, 1.0, -1.0) * np.asarray(wall_contact_force, dtype=float)
    e = np.zeros((wid.size, D))
    e[np.arange(wid.size), wid // 2] = 1.0
    return np.einsum("w,wa,wb->ab", s, xc, e) / box_volume(box_lo, box_hi)
