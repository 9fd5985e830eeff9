"""Crystallinity: 2D bond-orientational order psi_6, 3D Steinhardt q_6 and the ten Wolde-Frenkel
criterion (data contract: :mod:`mechtemp.measure`)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mechtemp.measure.geometry import _box, _dim, _int_array, minimum_image, wrap_positions
from mechtemp.measure.network import contact_numbers

# ----------------------------------------------------------------------------- crystallinity


def _cell(x, box_lo, box_hi, periodic):
    """The periodic cell (lo, hi) or None for walls; a periodic cell needs both faces."""
    if not periodic:
        return None
    if box_lo is None or box_hi is None:
        raise ValueError("periodic=True needs box_lo and box_hi (the cell's faces)")
    return _box(box_lo, box_hi, _dim(x))


def _tree(x, cell, rc):
    """cKDTree over the grains and the positions to query it with: plain (walls), or over the
    wrapped positions with ``boxsize = L`` (periodic: distances by minimum image)."""
    if cell is None:
        return cKDTree(x), x
    lo, hi = cell
    L = hi - lo
    if rc >= 0.5 * L.min():
        raise ValueError(
            f"neighbour cutoff {rc:g} d must be under half the periodic cell's shortest side {L.min():g} d"
        )
    xs = wrap_positions(x, lo, hi)
    return cKDTree(xs, boxsize=L), xs


def _bonds(x, src, dst, cell):
    """Bond vectors x_dst - x_src, by minimum image in a periodic cell."""
    b = x[dst] - x[src]
    return b if cell is None else minimum_image(b, *cell)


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
    box_lo=None,
    box_hi=None,
    periodic: bool = False,
):
    """Directed neighbour pairs (src, dst) for bond-order parameters.

    ``mode="contacts"``: the grain-grain contacts, both directions; a grain with fewer than
    ``fallback_min`` contacts (default ``D + 1``, i.e. a rattler-like grain), or in
    ``fallback_mask`` ((N,) bool, e.g. the rattlers of :func:`find_rattlers`), instead gets
    every grain within the distance cutoff.  ``mode="cutoff"``: every pair with centre distance
    ``< cutoff * 2 mean(R)`` (default 1.2 mean diameters, inside the first minimum of g(r) of a
    dense packing, below the fcc second shell at sqrt(2) d).  Returns two (M,) int arrays.
    In a periodic cell (``periodic=True`` with the cell's faces ``box_lo``, ``box_hi``) the
    distance search (cutoff mode and the fallback) is periodic, by minimum image
    (``scipy.spatial.cKDTree`` with ``boxsize``); the cutoff must be under half the cell's
    shortest side, so that a pair is neighbours through one image at most.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    radii : array_like, shape (N,)
        Grain radii [d] (their mean sets the cutoff distance).
    contact_i, contact_j : array_like of int, shape (Nc,), optional
        Grain-grain contacts; required with ``mode="contacts"``.
    mode : {"contacts", "cutoff"}
        Which neighbours.
    cutoff : float
        Cutoff distance, in mean diameters 2 mean(R).
    fallback_min : int, optional
        Grains with fewer contacts get the cutoff neighbours (default ``D + 1``).
    fallback_mask : array_like of bool, shape (N,), optional
        Further grains that get the cutoff neighbours.
    box_lo, box_hi : array_like, shape (D,), optional
        Faces of the periodic cell [d] (needed with ``periodic``).
    periodic : bool
        Whether the positions lie in a periodic cell (distances by minimum image).

    Returns
    -------
    src, dst : ndarray of int, shape (M,)
        Directed pairs: each neighbour ``dst[k]`` of grain ``src[k]``.

    Raises
    ------
    ValueError
        If ``mode`` is unknown, or is "contacts" without ``contact_i`` and ``contact_j``; if
        ``periodic`` comes without the cell or with a cutoff of half its side or more.
    """
    x = np.asarray(positions, dtype=float)
    D, N = _dim(x), x.shape[0]
    rc = cutoff * 2.0 * float(np.mean(radii))
    cell = _cell(x, box_lo, box_hi, periodic)
    if mode == "cutoff":
        tree, _ = _tree(x, cell, rc)
        pairs = tree.query_pairs(rc, output_type="ndarray")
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
        tree, xq = _tree(x, cell, rc)
        lists = tree.query_ball_point(xq[low], rc)
        fs = np.concatenate([np.full(len(nb), g) for g, nb in zip(low, lists)] + [np.zeros(0, int)])
        fd = np.concatenate([np.asarray(nb, dtype=np.int64) for nb in lists] + [np.zeros(0, int)])
        ok = fs != fd
        src, dst = np.concatenate([src, fs[ok]]), np.concatenate([dst, fd[ok]])
    return src.astype(np.int64), dst.astype(np.int64)


def psi6(positions, src, dst, *, order: int = 6, box_lo=None, box_hi=None, periodic: bool = False) -> np.ndarray:
    """2D bond-orientational order per grain: (N,) complex, NaN for a grain without neighbours.

    .. math::  \\psi_{6,i} = \\frac{1}{n_i} \\sum_{j \\in \\mathcal N(i)} e^{6 i \\theta_{ij}}

    ``theta_ij`` is the angle of ``x_j - x_i`` to the x axis; the neighbours are the directed
    pairs of :func:`neighbour_pairs`.  Triangular lattice: 1 (every bond at a multiple of 60 deg);
    square lattice interior: 0 (bonds 0, 90, 180, 270 deg give 1 - 1 + 1 - 1).  2D only.  In a
    periodic cell (``periodic=True``) the bond vectors are the minimum-image ``x_j - x_i``.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        Grain centres [d].
    src, dst : array_like of int, shape (M,)
        Directed neighbour pairs (:func:`neighbour_pairs`).
    order : int
        The symmetry order (6: hexatic).
    box_lo, box_hi : array_like, shape (2,), optional
        Faces of the periodic cell [d] (needed with ``periodic``).
    periodic : bool
        Whether the positions lie in a periodic cell (bonds by minimum image).

    Returns
    -------
    ndarray of complex, shape (N,)
        psi_6 of each grain (NaN without neighbours).

    Raises
    ------
    ValueError
        If the positions are not 2D, or ``periodic`` comes without the cell.
    """
    x = np.asarray(positions, dtype=float)
    if _dim(x) != 2:
        raise ValueError("psi6 is a 2D order parameter; use steinhardt_q in 3D")
    N = x.shape[0]
    src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
    b = _bonds(x, src, dst, _cell(x, box_lo, box_hi, periodic))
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

    Parameters
    ----------
    psi : array_like of complex, shape (N,)
        Per-grain psi_6 (:func:`psi6`).
    mask : array_like of bool, shape (N,), optional
        Grains to average over (default all with a defined psi_6).
    threshold : float
        |psi6_i| above which a grain counts as crystalline.

    Returns
    -------
    dict
        ``global``, ``local``, ``crystalline_fraction`` (float, NaN if no grain) and ``n``
        (int, grains averaged).
    """
    psi = np.asarray(psi)
    ok = np.isfinite(psi)
    if mask is not None:
        ok &= np.asarray(mask, dtype=bool)
    p = psi[ok]
    if p.size == 0:
        return {"global": float("nan"), "local": float("nan"), "crystalline_fraction": float("nan"), "n": 0}
    a = np.abs(p)
    return {
        "global": float(abs(p.mean())),
        "local": float(a.mean()),
        "crystalline_fraction": float(np.mean(a > threshold)),
        "n": int(p.size),
    }


def _sph_harm(l, m, polar, azimuth):
    import scipy.special as sps

    if hasattr(sps, "sph_harm_y"):  # SciPy >= 1.15
        return sps.sph_harm_y(l, m, polar, azimuth)
    return sps.sph_harm(m, l, azimuth, polar)  # pragma: no cover  (older SciPy; removed in 1.17)


def steinhardt_qlm(positions, src, dst, *, l: int = 6, box_lo=None, box_hi=None, periodic: bool = False) -> np.ndarray:
    """Per-grain bond-order vector q_lm(i): (N, 2l+1) complex, m = -l..l; NaN if no neighbours.

    .. math::  q_{lm}(i) = \\frac{1}{n_i} \\sum_{j \\in \\mathcal N(i)} Y_{lm}(\\hat r_{ij})

    3D only (Steinhardt, Nelson & Ronchetti, PRB 28, 784 (1983)).  In a periodic cell
    (``periodic=True``) the bond vectors are the minimum-image ``x_j - x_i``.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres [d].
    src, dst : array_like of int, shape (M,)
        Directed neighbour pairs (:func:`neighbour_pairs`).
    l : int
        The harmonic degree.
    box_lo, box_hi : array_like, shape (3,), optional
        Faces of the periodic cell [d] (needed with ``periodic``).
    periodic : bool
        Whether the positions lie in a periodic cell (bonds by minimum image).

    Returns
    -------
    ndarray of complex, shape (N, 2l+1)
        q_lm of each grain, m = -l..l (NaN without neighbours).

    Raises
    ------
    ValueError
        If the positions are not 3D, or ``periodic`` comes without the cell.
    """
    x = np.asarray(positions, dtype=float)
    if _dim(x) != 3:
        raise ValueError("Steinhardt q_l needs 3D positions; use psi6 in 2D")
    N = x.shape[0]
    src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
    b = _bonds(x, src, dst, _cell(x, box_lo, box_hi, periodic))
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

    Parameters
    ----------
    qlm : array_like of complex, shape (N, 2l+1)
        Per-grain bond-order vectors (:func:`steinhardt_qlm`).

    Returns
    -------
    ndarray, shape (N,)
        q_l of each grain (NaN where q_lm is).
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

    Parameters
    ----------
    qlm : array_like of complex, shape (N, 13)
        Per-grain q_6m (:func:`steinhardt_qlm` with l = 6).
    src, dst : array_like of int, shape (M,)
        Directed neighbour pairs (:func:`neighbour_pairs`).
    dot_threshold : float
        d_ij above which a bond is connected.
    min_connections : int
        Connected bonds a crystalline grain needs.

    Returns
    -------
    crystalline : ndarray of bool, shape (N,)
        True for a crystalline grain.
    connections : ndarray of int, shape (N,)
        Connected bonds of each grain.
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


def q6_summary(
    positions,
    src,
    dst,
    *,
    mask=None,
    dot_threshold: float = 0.7,
    min_connections: int = 7,
    box_lo=None,
    box_hi=None,
    periodic: bool = False,
) -> dict:
    """3D crystallinity: ``q6_mean`` (<q6_i>), ``q6_global`` (q6 of the averaged q_6m, phase
    coherent), ``crystalline_fraction`` (ten Wolde), over grains in ``mask`` with neighbours;
    also per-grain ``q6`` (N,) and ``crystalline`` (N,) bool.  In a periodic cell
    (``periodic=True``) the bond vectors are the minimum-image ones.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres [d].
    src, dst : array_like of int, shape (M,)
        Directed neighbour pairs (:func:`neighbour_pairs`).
    mask : array_like of bool, shape (N,), optional
        Grains to average over (default all with neighbours).
    dot_threshold : float
        d_ij above which a bond is connected (:func:`ten_wolde_crystalline`).
    min_connections : int
        Connected bonds a crystalline grain needs.
    box_lo, box_hi : array_like, shape (3,), optional
        Faces of the periodic cell [d] (needed with ``periodic``).
    periodic : bool
        Whether the positions lie in a periodic cell (bonds by minimum image).

    Returns
    -------
    dict
        ``q6_mean``, ``q6_global``, ``crystalline_fraction`` (float, NaN if no grain), ``n``
        (int, grains averaged), ``q6`` (ndarray, shape (N,)) and ``crystalline`` (ndarray of
        bool, shape (N,)).
    """
    qlm = steinhardt_qlm(positions, src, dst, l=6, box_lo=box_lo, box_hi=box_hi, periodic=periodic)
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
