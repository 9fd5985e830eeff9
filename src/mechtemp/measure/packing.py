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

    Parameters
    ----------
    packing : Mapping or xarray.Dataset
        The packing's arrays by their data-contract names (see :mod:`mechtemp.measure`).
    bulk_margin : float
        Distance from the walls [d] that bounds the bulk region (Z, bulk stress and phi,
        crystallinity).
    count_wall_contacts : bool
        Whether wall contacts count towards a grain's stability when finding rattlers.
    crystal_neighbours : {"contacts", "cutoff"}, optional
        Neighbours of the crystallinity measures (see :func:`~mechtemp.measure.order.neighbour_pairs`).
    crystal_cutoff : float
        Neighbour cutoff, in mean diameters 2 mean(R) (``"cutoff"`` mode and the fallback).
    overlap_from_force : callable, optional
        delta(f) of the contact law; when given, ``deformation_from_mean_force`` is added.

    Returns
    -------
    dict
        Scalar name -> value: coordination (Z, rattlers), contact counts, mean force,
        Love-Weber and wall stresses and pressures [E], packing fractions, deformations, and
        psi_6 (2D) or q_6 (3D) measures.

    Raises
    ------
    KeyError
        If ``packing`` lacks one of the data-contract arrays.
    """
    missing = [k for k in STATE_VARIABLES if k not in packing]
    if missing:
        raise KeyError(f"packing lacks {missing}")
    g = {k: np.asarray(packing[k]) for k in STATE_VARIABLES}
    if "pressure" in packing:
        g["pressure"] = np.asarray(packing["pressure"])
    x, R = g["positions"].astype(float), g["radii"].astype(float)
    D = _dim(x)
    lo, hi = _box(g["box_lo"], g["box_hi"], D)
    ci, cj, f = g["contact_i"], g["contact_j"], g["contact_force"].astype(float)
    wg, wid, wf = g["wall_grain"], g["wall_id"], g["wall_contact_force"].astype(float)
    out: dict = {"dim": D, "pressure": float(g["pressure"]) if "pressure" in g else float("nan")}
    zs = coordination_summary(
        x, R, lo, hi, ci, cj, wall_grain=wg, count_wall_contacts=count_wall_contacts, bulk_margin=bulk_margin
    )
    out.update({k: v for k, v in zs.items() if np.isscalar(v)})
    out["n_grain_contacts"] = int(np.size(ci))
    out["n_wall_contacts"] = int(np.size(wg))
    out["mean_force"] = mean_force(f)
    rlo, rhi = shrink_box(lo, hi, bulk_margin)
    s_box, p_box = love_weber_stress(
        x, ci, g["contact_branch"], f, lo, hi, wall_grain=wg, wall_id=wid, wall_contact_force=wf, box_lo=lo, box_hi=hi
    )
    s_bulk, p_bulk = love_weber_stress(
        x, ci, g["contact_branch"], f, rlo, rhi, wall_grain=wg, wall_id=wid, wall_contact_force=wf, box_lo=lo, box_hi=hi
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
    out["phi_bulk"] = packing_fraction(x, R, lo, hi, region_lo=rlo, region_hi=rhi)
    dfm = deformation(g["contact_overlap"], R)
    out["deformation_max"], out["deformation_mean"] = dfm["max"], dfm["mean"]
    if overlap_from_force is not None:
        out["deformation_from_mean_force"] = deformation_from_mean_force(
            out["mean_force"], overlap_from_force, dfm["mean_diameter"]
        )
    mode = crystal_neighbours or ("contacts" if D == 2 else "cutoff")
    src, dst = neighbour_pairs(x, R, ci, cj, mode=mode, cutoff=crystal_cutoff, fallback_mask=zs["rattlers"])
    bulk = bulk_mask(x, lo, hi, bulk_margin)
    if D == 2:
        ps = psi6_summary(psi6(x, src, dst), mask=bulk)
        out.update(
            {"psi6_global": ps["global"], "psi6_local": ps["local"], "crystalline_fraction": ps["crystalline_fraction"]}
        )
    else:
        qs = q6_summary(x, src, dst, mask=bulk)
        out.update(
            {"q6_mean": qs["q6_mean"], "q6_global": qs["q6_global"], "crystalline_fraction": qs["crystalline_fraction"]}
        )
    out["crystal_neighbours"] = mode
    return out
