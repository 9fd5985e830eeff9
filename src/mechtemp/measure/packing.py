"""Every scalar measurement of one packing (a table row)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from mechtemp.measure.geometry import (
    _box,
    _dim,
    bulk_mask,
    deformation,
    deformation_from_mean_force,
    packing_fraction,
    shrink_box,
)
from mechtemp.measure.network import coordination_summary, mean_force
from mechtemp.measure.order import neighbour_pairs, psi6, psi6_summary, q6_summary
from mechtemp.measure.stress import love_weber_stress, wall_stress

# ----------------------------------------------------------------------------- one packing


# The data contract of a static state (a compaction file's variables that the measurements read):
# the grains and their box, then the contacts (a packing file stores only the first).
GRAIN_VARIABLES = ("positions", "radii", "box_lo", "box_hi")
CONTACT_VARIABLES = (
    "contact_i",
    "contact_j",
    "contact_force",
    "contact_overlap",
    "contact_branch",
    "wall_grain",
    "wall_id",
    "wall_contact_force",
)
STATE_VARIABLES = GRAIN_VARIABLES + CONTACT_VARIABLES


def _is_periodic(packing, periodic) -> bool:
    """The boundary of a state: ``periodic`` if given, else the Dataset attribute ``boundary``."""
    if periodic is not None:
        return bool(periodic)
    boundary = getattr(packing, "attrs", {}).get("boundary", "walls")
    if boundary not in ("walls", "periodic"):
        raise ValueError(f"boundary attribute must be 'walls' or 'periodic', got {boundary!r}")
    return boundary == "periodic"


def measure_packing(
    packing: Mapping,
    *,
    bulk_margin: float = 2.0,
    count_wall_contacts: bool = True,
    crystal_neighbours: str | None = None,
    crystal_cutoff: float = 1.2,
    overlap_from_force: Callable[[float], float] | None = None,
    periodic: bool | None = None,
) -> dict:
    """Every scalar measurement of one packing, as a flat dict (for a table row).

    ``packing`` maps the data-contract names (positions, radii, box_lo, box_hi, contact_i,
    contact_j, contact_force, contact_overlap, contact_branch, wall_grain, wall_id,
    wall_contact_force, optionally pressure) to arrays; an ``xarray.Dataset`` works.
    ``crystal_neighbours`` defaults to ``"contacts"`` in 2D and ``"cutoff"`` in 3D.
    Stresses in E, lengths in d, forces in E d^(D-1).  The key ``boundary`` says which of the
    two readings below was made ("walls" or "periodic").

    Periodic cell (``periodic=True``, or ``periodic=None`` and ``packing.attrs["boundary"] ==
    "periodic"`` on an ``xarray.Dataset``; a plain mapping without ``periodic`` is read as
    walls): ``box_lo``/``box_hi`` are the cell's faces, ``contact_branch`` the minimum-image
    branch vectors, and there are no wall contacts (non-empty ones raise).  With no wall layer
    every grain is bulk and the "bulk" region is the whole cell: ``Z_bulk = Z``, ``n_bulk = N``,
    ``phi_bulk = phi`` (the cell's packing fraction), ``sigma_bulk = sigma_box`` (the
    Love-Weber stress of the cell, whole bars, no clipping at the faces:
    :func:`~mechtemp.measure.stress.love_weber_stress`), and psi_6 / q_6 over every grain with
    bonds and the cutoff search by minimum image.  ``bulk_margin`` and ``count_wall_contacts``
    have nothing to act on.  The wall entries ``p_wall`` and ``sigma_wall_{k}_lower/upper``
    are NaN: there is no wall, and the cell's stress is already ``p_love_weber_box`` /
    ``sigma_box_kk``; copying it there would turn the walls' independent check (wall stress
    against the Love-Weber stress of the box) into an identity that always passes.

    Parameters
    ----------
    packing : Mapping or xarray.Dataset
        The packing's arrays by their data-contract names (see :mod:`mechtemp.measure`).
    bulk_margin : float
        Distance from the walls [d] that bounds the bulk region (Z, bulk stress and phi,
        crystallinity); unused in a periodic cell.
    count_wall_contacts : bool
        Whether wall contacts count towards a grain's stability when finding rattlers.
    crystal_neighbours : {"contacts", "cutoff"}, optional
        Neighbours of the crystallinity measures (see :func:`~mechtemp.measure.order.neighbour_pairs`).
    crystal_cutoff : float
        Neighbour cutoff, in mean diameters 2 mean(R) (``"cutoff"`` mode and the fallback).
    overlap_from_force : callable, optional
        delta(f) of the contact law; when given, ``deformation_from_mean_force`` is added.
    periodic : bool, optional
        Whether the state is a periodic cell; default: the Dataset attribute ``boundary``
        ("walls" or "periodic"; absent = walls).

    Returns
    -------
    dict
        Scalar name -> value: coordination (Z, rattlers), contact counts, mean force,
        Love-Weber and wall stresses and pressures [E], packing fractions, deformations,
        psi_6 (2D) or q_6 (3D) measures, and ``boundary``.

    Raises
    ------
    KeyError
        If ``packing`` lacks one of the data-contract arrays.
    ValueError
        If the ``boundary`` attribute is neither "walls" nor "periodic", or a periodic state
        has wall contacts.
    """
    missing = [k for k in STATE_VARIABLES if k not in packing]
    if missing:
        raise KeyError(f"packing lacks {missing}")
    per = _is_periodic(packing, periodic)
    g = {k: np.asarray(packing[k]) for k in STATE_VARIABLES}
    if "pressure" in packing:
        g["pressure"] = np.asarray(packing["pressure"])
    x, R = g["positions"].astype(float), g["radii"].astype(float)
    D = _dim(x)
    lo, hi = _box(g["box_lo"], g["box_hi"], D)
    ci, cj, f = g["contact_i"], g["contact_j"], g["contact_force"].astype(float)
    wg, wid, wf = g["wall_grain"], g["wall_id"], g["wall_contact_force"].astype(float)
    if per and (np.size(wg) or np.size(wid) or np.size(wf)):
        raise ValueError(
            "a periodic state has no wall contacts, but wall_grain/wall_id/wall_contact_force are not empty"
        )
    out: dict = {"dim": D, "pressure": float(g["pressure"]) if "pressure" in g else float("nan")}
    zs = coordination_summary(
        x,
        R,
        lo,
        hi,
        ci,
        cj,
        wall_grain=wg,
        count_wall_contacts=count_wall_contacts,
        bulk_margin=bulk_margin,
        periodic=per,
    )
    out.update({k: v for k, v in zs.items() if np.isscalar(v)})
    out["n_grain_contacts"] = int(np.size(ci))
    out["n_wall_contacts"] = int(np.size(wg))
    out["mean_force"] = mean_force(f)
    if per:
        s_box, p_box = love_weber_stress(x, ci, g["contact_branch"], f, lo, hi, periodic=True)
        s_bulk, p_bulk = s_box, p_box
        sw = np.full(2 * D, np.nan)
        out.update({"p_love_weber_box": p_box, "p_love_weber_bulk": p_bulk, "p_wall": float("nan")})
    else:
        rlo, rhi = shrink_box(lo, hi, bulk_margin)
        s_box, p_box = love_weber_stress(
            x,
            ci,
            g["contact_branch"],
            f,
            lo,
            hi,
            wall_grain=wg,
            wall_id=wid,
            wall_contact_force=wf,
            box_lo=lo,
            box_hi=hi,
        )
        s_bulk, p_bulk = love_weber_stress(
            x,
            ci,
            g["contact_branch"],
            f,
            rlo,
            rhi,
            wall_grain=wg,
            wall_id=wid,
            wall_contact_force=wf,
            box_lo=lo,
            box_hi=hi,
        )
        sw = wall_stress(lo, hi, wid, wf)
        out.update({"p_love_weber_box": p_box, "p_love_weber_bulk": p_bulk, "p_wall": float(sw.mean())})
    for k in range(D):
        out[f"sigma_box_{k}{k}"] = float(s_box[k, k])
        out[f"sigma_bulk_{k}{k}"] = float(s_bulk[k, k])
        out[f"sigma_wall_{k}_lower"] = float(sw[2 * k])
        out[f"sigma_wall_{k}_upper"] = float(sw[2 * k + 1])
    out["Z_mean_force"] = out["Z"] * out["mean_force"]
    out["phi"] = packing_fraction(x, R, lo, hi)
    out["phi_bulk"] = out["phi"] if per else packing_fraction(x, R, lo, hi, region_lo=rlo, region_hi=rhi)
    dfm = deformation(g["contact_overlap"], R)
    out["deformation_max"], out["deformation_mean"] = dfm["max"], dfm["mean"]
    if overlap_from_force is not None:
        out["deformation_from_mean_force"] = deformation_from_mean_force(
            out["mean_force"], overlap_from_force, dfm["mean_diameter"]
        )
    mode = crystal_neighbours or ("contacts" if D == 2 else "cutoff")
    cell = {"box_lo": lo, "box_hi": hi, "periodic": per}
    src, dst = neighbour_pairs(x, R, ci, cj, mode=mode, cutoff=crystal_cutoff, fallback_mask=zs["rattlers"], **cell)
    bulk = bulk_mask(x, lo, hi, bulk_margin, periodic=per)
    if D == 2:
        ps = psi6_summary(psi6(x, src, dst, **cell), mask=bulk)
        out.update(
            {"psi6_global": ps["global"], "psi6_local": ps["local"], "crystalline_fraction": ps["crystalline_fraction"]}
        )
    else:
        qs = q6_summary(x, src, dst, mask=bulk, **cell)
        out.update(
            {"q6_mean": qs["q6_mean"], "q6_global": qs["q6_global"], "crystalline_fraction": qs["crystalline_fraction"]}
        )
    out["crystal_neighbours"] = mode
    out["boundary"] = "periodic" if per else "walls"
    return out
