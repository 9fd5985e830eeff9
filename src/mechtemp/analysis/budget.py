"""Which measured protocol choices could account for a kappa that differs from the paper's.

The sensitivity budget (``results/sensitivity/kappa_budget.csv``, :mod:`mechtemp.studies.sensitivity`)
gives, per dimension, load, factor and level, the shift of kappa from the base protocol,
Delta kappa, with the 95 % t-interval of its packing-to-packing paired differences.  For a
comparison row whose kappa differs from the paper's by ``needed = paper - ours``, a level

- *reaches* the paper when its point estimate goes at least as far: ``sign * Delta >= |needed|``
  (``sign`` = the sign of ``needed``);
- *could* account for it when only its interval does (``sign * Delta_far >= |needed|``, with
  ``Delta_far`` the interval's end in the needed direction);
- *cannot* otherwise.

A combination of factors is estimated by adding, over the factors, the level that moves kappa
furthest in the needed direction, with the half-widths added in quadrature.  This assumes the
factors add (one at a time is what was measured) and picks each factor's most favourable level,
so it overstates what any single protocol would give; it says whether the paper's value is
within reach at all, not which protocol the paper used.  The ``n_grains`` factor is left out of
the combination: the reproduction's scenes already have the paper's number of grains; so is the
``boundary`` factor: the paper's packings sit in walled containers, so a periodic cell is not a
choice the paper could have made (its shift, with its two-sample Welch interval, is quoted apart:
how much of kappa the wall layer sets).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["level_verdicts", "combined_shift", "budget_accounting", "budget_markdown", "cite_in_rows"]

NOT_A_PROTOCOL_CHOICE = ("n_grains", "boundary")  # the scenes have the paper's N and its walls


def level_verdicts(budget: pd.DataFrame, *, dim: int, load: float, needed: float) -> pd.DataFrame:
    """Every non-base level measured at ``(dim, load)`` with its verdict against ``needed``.

    Parameters
    ----------
    budget : pandas.DataFrame
        ``kappa_budget.csv``: columns dim, factor, kind, level, is_base, load, estimator,
        delta_kappa, delta_kappa_lo, delta_kappa_hi (rows without numbers are skipped).
    dim : int
        2 or 3.
    load : float
        The budget load [units (2D) or GPa (3D)].
    needed : float
        paper - ours, the shift of kappa that would close the difference.

    Returns
    -------
    pandas.DataFrame
        factor, level, estimator, delta_kappa, delta_kappa_lo, delta_kappa_hi, verdict
        ("reaches", "could", "cannot"), sorted by how far each goes in the needed direction.
    """
    b = budget[
        (budget["dim"] == dim)
        & np.isclose(budget["load"].astype(float), load, rtol=1e-9)
        & ~budget["is_base"].astype(bool)
    ].dropna(subset=["delta_kappa", "delta_kappa_lo", "delta_kappa_hi"])
    sign = 1.0 if needed >= 0 else -1.0
    far = np.where(sign > 0, b["delta_kappa_hi"], b["delta_kappa_lo"])
    toward = sign * b["delta_kappa"].to_numpy(float)
    verdict = np.where(toward >= abs(needed), "reaches", np.where(sign * far >= abs(needed), "could", "cannot"))
    out = b[["factor", "level", "estimator", "delta_kappa", "delta_kappa_lo", "delta_kappa_hi"]].assign(
        verdict=verdict, toward=toward
    )
    return out.sort_values("toward", ascending=False).drop(columns="toward").reset_index(drop=True)


def combined_shift(verdicts: pd.DataFrame, needed: float) -> dict:
    """Sum over factors of the level that moves kappa furthest toward ``needed``.

    Parameters
    ----------
    verdicts : pandas.DataFrame
        The output of :func:`level_verdicts`.
    needed : float
        paper - ours.

    Returns
    -------
    dict
        ``shift`` (sum of the chosen levels' Delta kappa), ``half_width`` (their interval
        half-widths added in quadrature), ``levels`` (list of "factor=level"), ``reaches``
        (bool: shift goes at least as far as ``needed``), ``within`` (bool: shift plus its
        half-width does).
    """
    sign = 1.0 if needed >= 0 else -1.0
    v = verdicts[~verdicts["factor"].isin(NOT_A_PROTOCOL_CHOICE)]
    v = v[sign * v["delta_kappa"] > 0]
    best = v.loc[(sign * v["delta_kappa"]).groupby(v["factor"]).idxmax()] if len(v) else v
    shift = float(best["delta_kappa"].sum()) if len(best) else 0.0
    hw = float(np.sqrt(np.sum(((best["delta_kappa_hi"] - best["delta_kappa_lo"]) / 2.0) ** 2))) if len(best) else 0.0
    return {
        "shift": shift,
        "half_width": hw,
        "levels": [f"{r.factor}={r.level}" for r in best.itertuples()],
        "reaches": bool(sign * shift >= abs(needed)),
        "within": bool(sign * shift + hw >= abs(needed)),
    }


def budget_accounting(budget: pd.DataFrame, comparison: pd.DataFrame) -> list[dict]:
    """For each kappa row of the comparison that differs from the paper, what the budget says.

    The invariant-range kappa is set against the budget's lowest load, the highest-load kappa
    against its highest; the MLE rows are used (the budget's histogram factors are LSQ shifts,
    marked as such).

    Parameters
    ----------
    budget : pandas.DataFrame
        ``kappa_budget.csv``.
    comparison : pandas.DataFrame
        :func:`mechtemp.analysis.comparison.build_comparison`'s frame.

    Returns
    -------
    list of dict
        One per kappa row: quantity, dim, paper, ours, needed, load, base (budget base kappa
        and interval at that load), n_grains, n_packings, verdicts (DataFrame), combined (dict).
    """
    out = []
    for r in comparison.itertuples():
        if not (r.quantity.startswith("kappa_") and r.quantity.endswith("(MLE)")) or not np.isfinite(r.ours):
            continue
        dim = int(r.dim)
        b = budget[(budget["dim"] == dim) & budget["load"].notna()]
        if not len(b):
            continue
        loads = sorted(b["load"].astype(float).unique())
        load = loads[0] if "invariant" in r.quantity else loads[-1]
        needed = float(r.paper - r.ours)
        base = b[np.isclose(b["load"].astype(float), load) & b["is_base"].astype(bool) & (b["estimator"] == "mle")]
        v = level_verdicts(budget, dim=dim, load=load, needed=needed)
        out.append(
            {
                "quantity": r.quantity,
                "dim": dim,
                "paper": float(r.paper),
                "ours": float(r.ours),
                "needed": needed,
                "load": load,
                "base": tuple(base[["kappa", "kappa_lo", "kappa_hi"]].iloc[0]) if len(base) else None,
                "n_grains": int(b["n_grains"].mode().iloc[0]),
                "n_packings": int(b["n_packings"].min()),
                "verdicts": v,
                "combined": combined_shift(v, needed),
            }
        )
    return out


def _lvl(r) -> str:
    est = " (LSQ)" if r.estimator == "lsq" else ""
    return f"{r.factor}={r.level}{est} {r.delta_kappa:+.3f} [{r.delta_kappa_lo:+.3f}, {r.delta_kappa_hi:+.3f}]"


def budget_markdown(accounting: list[dict], *, source: str = "results/sensitivity/kappa_budget.csv") -> str:
    """The comparison's section on the budget: per kappa, the levels that reach, could and cannot.

    Parameters
    ----------
    accounting : list of dict
        :func:`budget_accounting`'s output.
    source : str
        The budget file named in the text.

    Returns
    -------
    str
        Markdown (a heading and one paragraph per kappa).
    """
    lines = [
        "## What could account for the kappa differences (sensitivity budget)",
        "",
        f"From `{source}` (docs/sensitivity.md): one protocol choice varied at a time around the base "
        "protocol, Delta kappa with the 95 % t-interval of paired packing-to-packing differences. The "
        "budget's packings are smaller than the scenes' (its base kappa differs from ours), so shifts are "
        "compared, not levels: *needed* = paper - ours. A level *reaches* the paper when its point estimate "
        "moves kappa at least that far, *could* when only its interval does. The combination adds each "
        "factor's most favourable level (additivity assumed, not measured; MLE and LSQ shifts mixed): an "
        "upper bound of what the budget's choices can do together. The number of grains is not a choice "
        "(the scenes have the paper's N): its extrapolation to N -> infinity is quoted apart; nor is the "
        "boundary (the paper's containers are walled): a periodic cell's shift, with the two-sample Welch "
        "interval of unpaired packings, is quoted apart too.",
        "",
    ]
    for a in accounting:
        v, c = a["verdicts"], a["combined"]
        size = v[v["factor"].isin(NOT_A_PROTOCOL_CHOICE) & (v["level"].astype(str) == "inf")]
        size_text = (
            f" Size: kappa(N -> inf) - kappa({a['n_grains']}) = {size['delta_kappa'].iloc[0]:+.3f} "
            f"[{size['delta_kappa_lo'].iloc[0]:+.3f}, {size['delta_kappa_hi'].iloc[0]:+.3f}]."
            if len(size)
            else ""
        )
        cell = v[(v["factor"] == "boundary") & (v["level"].astype(str) == "periodic")]
        size_text += (
            f" Boundary (unpaired, Welch): kappa(periodic) - kappa(walls) = {cell['delta_kappa'].iloc[0]:+.3f} "
            f"[{cell['delta_kappa_lo'].iloc[0]:+.3f}, {cell['delta_kappa_hi'].iloc[0]:+.3f}]."
            if len(cell)
            else ""
        )
        v = v[~v["factor"].isin(NOT_A_PROTOCOL_CHOICE)]
        unit = "unit" if a["dim"] == 2 else "GPa"
        base = f"base kappa {a['base'][0]:.3f} [{a['base'][1]:.3f}, {a['base'][2]:.3f}]" if a["base"] else ""
        reach = "; ".join(_lvl(r) for r in v[v["verdict"] == "reaches"].itertuples()) or "none"
        could = "; ".join(_lvl(r) for r in v[v["verdict"] == "could"].itertuples()) or "none"
        cannot = sorted(set(v.loc[v["verdict"] == "cannot", "factor"]) - set(v.loc[v["verdict"] != "cannot", "factor"]))
        combo = (
            f"all factors' most favourable levels together: {c['shift']:+.3f} +- {c['half_width']:.3f} "
            f"({', '.join(c['levels']) or 'no level moves kappa that way'}): "
            + (
                "reaches the paper"
                if c["reaches"]
                else "reaches the paper only within its interval"
                if c["within"]
                else "does not reach the paper"
            )
        )
        lines += [
            f"**{a['quantity']}**: paper {a['paper']:g}, ours {a['ours']:.3f}, needed {a['needed']:+.3f}. "
            f"Budget at {a['load']:g} {unit} ({a['n_grains']} grains, {a['n_packings']} packings per level; "
            f"{base}). Reaches: {reach}. Could: {could}. Cannot (no level of the factor reaches its "
            f"interval): {', '.join(cannot) or 'none'}. {combo[0].upper() + combo[1:]}.{size_text}",
            "",
        ]
    return "\n".join(lines)


def cite_in_rows(comparison: pd.DataFrame, accounting: list[dict]) -> pd.DataFrame:
    """The comparison frame with each accounted kappa row's evidence pointing at the budget.

    Parameters
    ----------
    comparison : pandas.DataFrame
        :func:`mechtemp.analysis.comparison.build_comparison`'s frame.
    accounting : list of dict
        :func:`budget_accounting`'s output.

    Returns
    -------
    pandas.DataFrame
        A copy; the evidence of every accounted row ends with the number of levels that reach
        or could reach the paper and whether the combination does.
    """
    out = comparison.copy()
    for a in accounting:
        v, c = a["verdicts"], a["combined"]
        v = v[~v["factor"].isin(NOT_A_PROTOCOL_CHOICE)]
        m = out["quantity"] == a["quantity"]
        note = (
            f"Sensitivity budget at {a['load']:g}: {int((v['verdict'] == 'reaches').sum())} level(s) reach the "
            f"paper's value, {int((v['verdict'] == 'could').sum())} could within their interval; all factors "
            f"together {c['shift']:+.3f} +- {c['half_width']:.3f} against {a['needed']:+.3f} needed "
            f"(section below)."
        )
        # a sentence of its own after the row's evidence
        out.loc[m, "evidence"] = [e.rstrip(" .") + ". " + note for e in out.loc[m, "evidence"]]
    return out
