"""The sensitivity budget: every factor's rows pooled in one table, kappa extrapolated to
N -> infinity, and the paper's kappa at a load (:mod:`mechtemp.studies.sensitivity`)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mechtemp.studies.sensitivity import UNAVAILABLE


# ------------------------------------------------------------------ the budget
def size_extrapolation(rows: pd.DataFrame) -> list[dict]:
    """kappa against 1/N (factor n_grains), extrapolated to N -> infinity: weighted straight line
    through the levels' means (weights 1 / their standard errors); intercept +- 1.96 SE.

    Parameters
    ----------
    rows : pandas.DataFrame
        Budget rows (:func:`run_factor`); only those of factor ``n_grains`` are used.

    Returns
    -------
    list of dict
        One budget row (level "inf") per dimension and load with at least two sizes.
    """
    out = []
    sel = rows[rows["factor"] == "n_grains"]
    for (dim, load), g in sel.groupby(["dim", "load"]):
        g = g[np.isfinite(g["kappa"])]
        if len(g) < 2:
            continue
        se = ((g["kappa_hi"] - g["kappa_lo"]) / 2 / 1.96).to_numpy()  # ~ t-interval half-width
        w = 1.0 / np.where(np.isfinite(se) & (se > 0), se, np.nanmax(se[np.isfinite(se)], initial=1.0))
        inv_n = 1.0 / g["level"].astype(float).to_numpy()
        if len(g) > 2:
            coef, cov = np.polyfit(inv_n, g["kappa"].to_numpy(), 1, w=w, cov="unscaled")
            err = 1.96 * math.sqrt(cov[1, 1])
        else:
            coef, err = np.polyfit(inv_n, g["kappa"].to_numpy(), 1), math.nan
        base = g[g["is_base"]]
        ref = float(base["kappa"].iloc[0]) if len(base) else math.nan
        out.append(
            {
                "dim": dim,
                "factor": "n_grains",
                "kind": "packing",
                "level": "inf",
                "is_base": False,
                "load": load,
                "estimator": g["estimator"].iloc[0],
                "kappa": coef[1],
                "kappa_lo": coef[1] - err,
                "kappa_hi": coef[1] + err,
                "delta_kappa": coef[1] - ref,
                "delta_kappa_lo": coef[1] - err - ref,
                "delta_kappa_hi": coef[1] + err - ref,
                "n_packings": int(g["n_packings"].min()),
                "what": "kappa extrapolated to N -> infinity (straight line in 1/N through the levels)",
                "note": f"slope {coef[0]:.4g} per 1/N",
            }
        )
    return out


def budget_table(frames) -> pd.DataFrame:
    """The budget: every factor's rows, the N -> infinity extrapolation, the rows the engine cannot make.

    Parameters
    ----------
    frames : iterable of pandas.DataFrame
        The rows of every (dim, factor) job.

    Returns
    -------
    pandas.DataFrame
        The budget, sorted by dim, kind, factor and load.
    """
    rows = pd.concat(list(frames), ignore_index=True)
    extra = size_extrapolation(rows)
    dims = sorted(rows["dim"].unique())
    na = [
        {"dim": d, "factor": f, "kind": "unavailable", "level": lv, "note": why}
        for d in dims
        for f, lv, why in UNAVAILABLE
    ]
    out = pd.concat([rows, pd.DataFrame(extra), pd.DataFrame(na)], ignore_index=True)
    return out.sort_values(["dim", "kind", "factor", "load"], kind="stable").reset_index(drop=True)


def paper_kappa(paper_sim: dict, dim: int, load: float) -> float:
    """The paper's kappa at a load (config/paper/paper_values.yaml ``simulation:``): the invariant
    value up to its upper end, the highest-load value at or above 10, else NaN.

    Parameters
    ----------
    paper_sim : dict
        The ``simulation:`` mapping (keys "2d", "3d").
    dim : int
        Dimension, 2 or 3.
    load : float
        Pressure in the paper's unit.

    Returns
    -------
    float
        The paper's kappa, or NaN between the two ranges.
    """
    s = paper_sim[f"{dim}d"]
    top = s.get("invariant_up_to_units", s.get("invariant_up_to_GPa"))
    if load <= top * (1 + 1e-12):
        return float(s["kappa_invariant"])
    if load >= 10.0 * (1 - 1e-12):
        return float(s["kappa_highest"])
    return math.nan
