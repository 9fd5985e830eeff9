"""Walls against a periodic cell: the same measurements side by side, per pressure, with the paper's.

The paper's packings sit in walled containers, so every number it (and the paper2d / paper3d
scenes) reports mixes the bulk with the wall layer.  The periodic scenes (``boundary:
periodic``) have no wall layer.  This module puts the two beside the paper's printed values:
per dimension and pressure, Z (rattlers removed), f-bar / p, kappa_MLE and kappa_LSQ with their
intervals and theta (:func:`boundary_table`, :func:`boundary_markdown`), and draws P(f / f-bar)
and kappa(p) for both boundaries (:func:`plot_boundary`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mechtemp.core.style import styled

COLUMNS = (
    "Z",
    "fbar_over_p",
    "kappa_mle",
    "kappa_mle_lo",
    "kappa_mle_hi",
    "kappa_lsq",
    "kappa_lsq_lo",
    "kappa_lsq_hi",
    "theta",
)


def paper_at(paper: dict, dim: int, p: float) -> dict:
    """The paper's printed Z and kappa at pressure ``p`` (NaN where it prints none).

    Parameters
    ----------
    paper : dict
        The ``simulation`` block of config/paper/paper_values.yaml.
    dim : int
        2 or 3.
    p : float
        Pressure in the paper's unit (2D: units, 3D: GPa).

    Returns
    -------
    dict
        ``Z`` and ``kappa``: the low-load Z at the lowest printed load (2D: up to 1e-3 units;
        3D: 1e-3 GPa), Z at 1 and at 10; kappa the invariant value up to the invariance limit
        and the highest-load value at 10.
    """
    s = paper[f"{dim}d"]
    limit = s["invariant_up_to_units" if dim == 2 else "invariant_up_to_GPa"]
    z = {1.0: s["Z_1unit" if dim == 2 else "Z_1GPa"], 10.0: s["Z_highest"]}
    if dim == 2 and p <= 1e-3 * (1 + 1e-9) or dim == 3 and math.isclose(p, 1e-3):
        zp = s["Z_low"]
    else:
        zp = next((v for q, v in z.items() if math.isclose(p, q)), math.nan)
    if p <= limit * (1 + 1e-9):
        kp = s["kappa_invariant"]
    elif math.isclose(p, 10.0):
        kp = s["kappa_highest"]
    else:
        kp = math.nan
    return {"Z": zp, "kappa": kp}


def _ours(summary: pd.DataFrame) -> pd.DataFrame:
    out = summary.set_index("pressure")
    out = out.assign(fbar_over_p=out["mean_force"] / out["p_over_E"])
    return out[[c for c in COLUMNS]]


def boundary_table(walls: pd.DataFrame, periodic: pd.DataFrame, paper: dict, dim: int) -> pd.DataFrame:
    """Per pressure: the paper, ours with walls and ours periodic, side by side.

    Parameters
    ----------
    walls, periodic : pandas.DataFrame
        The two scenes' summary.csv (:mod:`mechtemp.analysis.summary`).
    paper : dict
        The ``simulation`` block of config/paper/paper_values.yaml.
    dim : int
        2 or 3.

    Returns
    -------
    pandas.DataFrame
        One row per pressure of either scene: ``pressure``, ``paper_Z``, ``paper_kappa``, then
        each of :data:`COLUMNS` prefixed ``walls_`` and ``periodic_`` (NaN where a scene lacks the
        pressure), and ``kappa_mle_diff`` (periodic - walls).
    """
    w, q = _ours(walls), _ours(periodic)
    pressures = sorted(set(w.index) | set(q.index))
    rows = []
    for p in pressures:
        ref = paper_at(paper, dim, p)
        row = {"dim": dim, "pressure": p, "paper_Z": ref["Z"], "paper_kappa": ref["kappa"]}
        for tag, frame in (("walls", w), ("periodic", q)):
            for c in COLUMNS:
                row[f"{tag}_{c}"] = float(frame.loc[p, c]) if p in frame.index else math.nan
        row["kappa_mle_diff"] = row["periodic_kappa_mle"] - row["walls_kappa_mle"]
        rows.append(row)
    return pd.DataFrame(rows)


def _k(row, tag, est):
    v, lo, hi = row[f"{tag}_kappa_{est}"], row[f"{tag}_kappa_{est}_lo"], row[f"{tag}_kappa_{est}_hi"]
    return "–" if not np.isfinite(v) else f"{v:.3f} [{lo:.3f}, {hi:.3f}]"


def _f(v, fmt):
    return "–" if not np.isfinite(v) else format(v, fmt)


def boundary_markdown(tables: dict, scenes: dict, units: dict) -> str:
    """The side-by-side tables as markdown, one per dimension.

    Parameters
    ----------
    tables : dict
        dim -> :func:`boundary_table`.
    scenes : dict
        dim -> (walls scene, periodic scene) names.
    units : dict
        dim -> the pressure unit's name.

    Returns
    -------
    str
        A ``## Walls against a periodic cell`` section.
    """
    lines = [
        "## Walls against a periodic cell",
        "",
        "The paper's walled containers mix the bulk with a wall layer; a periodic cell has none. "
        "The two cannot share packings (one is deposited under gravity, the other jammed from a gas), "
        "so their differences carry two packing-to-packing spreads. Z without rattlers; f̄/p in d^(D-1); "
        "κ with its bootstrap 95 % interval.",
    ]
    for dim, t in sorted(tables.items()):
        sw, sp = scenes[dim]
        lines += [
            "",
            f"### {dim}D: `{sw}` (walls) and `{sp}` (periodic)",
            "",
            f"| p [{units[dim]}] | Z paper | Z walls | Z periodic | f̄/p walls | f̄/p periodic | κ paper "
            "| κ_MLE walls | κ_MLE periodic | κ_LSQ walls | κ_LSQ periodic | θ walls | θ periodic |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for _, r in t.iterrows():
            lines.append(
                f"| {r['pressure']:g} | {_f(r['paper_Z'], 'g')} | {_f(r['walls_Z'], '.3f')} | "
                f"{_f(r['periodic_Z'], '.3f')} | {_f(r['walls_fbar_over_p'], '.4f')} | "
                f"{_f(r['periodic_fbar_over_p'], '.4f')} | {_f(r['paper_kappa'], 'g')} | {_k(r, 'walls', 'mle')} | "
                f"{_k(r, 'periodic', 'mle')} | {_k(r, 'walls', 'lsq')} | {_k(r, 'periodic', 'lsq')} | "
                f"{_f(r['walls_theta'], '.3g')} | {_f(r['periodic_theta'], '.3g')} |"
            )
    return "\n".join(lines) + "\n"


@styled
def plot_boundary(hists: dict, tables: dict, units: dict, scenes: dict):
    """P(f / f-bar) at the lowest common pressure and kappa(p), walls against periodic, per dimension.

    Parameters
    ----------
    hists : dict
        (dim, "walls" | "periodic") -> the scene's histograms Dataset (:mod:`mechtemp.analysis.histogram`).
    tables : dict
        dim -> :func:`boundary_table`.
    units : dict
        dim -> the pressure unit's name.
    scenes : dict
        dim -> (walls scene, periodic scene) names.

    Returns
    -------
    matplotlib.figure.Figure
        A 2 x (number of dimensions) grid: top P(x) on a log axis, bottom kappa_MLE(p) with
        its intervals and the paper's values.
    """
    import matplotlib.pyplot as plt

    dims = sorted(tables)
    fig, axes = plt.subplots(2, len(dims), figsize=(3.4 * len(dims), 5.6), squeeze=False)
    colours = {"walls": "C0", "periodic": "C3"}
    for c, dim in enumerate(dims):
        t = tables[dim]
        common = [
            p
            for p in t["pressure"]
            if np.isfinite(t.set_index("pressure").loc[p, ["walls_kappa_mle", "periodic_kappa_mle"]]).all()
        ]
        p0 = min(common) if common else None
        ax = axes[0, c]
        for tag in ("walls", "periodic"):
            h = hists.get((dim, tag))
            if h is None or p0 is None:
                continue
            hp = h.sel(pressure=p0, method="nearest")
            dens = np.asarray(hp["density"].values, float)
            keep = dens > 0
            ax.errorbar(
                np.asarray(h["x"].values)[keep],
                dens[keep],
                yerr=np.asarray(hp["density_error"].values)[keep],
                fmt="o" if tag == "walls" else "s",
                ms=3,
                color=colours[tag],
                label=f"{tag} ({scenes[dim][0 if tag == 'walls' else 1]})",
            )
        ax.set_yscale("log")
        ax.set_xlabel("f / f̄")
        ax.set_ylabel("P(f / f̄)")
        ax.set_title(f"{dim}D, p = {p0:g} {units[dim]}" if p0 is not None else f"{dim}D")
        ax.legend(fontsize=7)
        ax = axes[1, c]
        for k, tag in enumerate(("walls", "periodic")):
            v = t[f"{tag}_kappa_mle"].to_numpy()
            lo, hi = t[f"{tag}_kappa_mle_lo"].to_numpy(), t[f"{tag}_kappa_mle_hi"].to_numpy()
            x = t["pressure"].to_numpy() * (1.0 + 0.08 * (2 * k - 1))
            ok = np.isfinite(v)
            ax.errorbar(
                x[ok],
                v[ok],
                yerr=[v[ok] - lo[ok], hi[ok] - v[ok]],
                fmt="o-" if tag == "walls" else "s-",
                ms=3,
                color=colours[tag],
                label=tag,
            )
        ok = np.isfinite(t["paper_kappa"].to_numpy())
        ax.plot(t["pressure"].to_numpy()[ok], t["paper_kappa"].to_numpy()[ok], "k*", ms=6, label="paper")
        ax.set_xscale("log")
        ax.set_xlabel(f"p [{units[dim]}]")
        ax.set_ylabel("κ (MLE)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
