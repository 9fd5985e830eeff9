"""The paper's simulation numbers against ours (PAPER.md, "Results to reproduce"), and the largest
disagreements of Tables I-II, with the measured evidence for every difference.

:func:`build_comparison` takes the two scenes' summaries and kappa fits (2D and 3D; by default
the paper scenes, configurable under ``comparison:``), the ``simulation:`` section of
config/paper/paper_values.yaml and results/tables/table_disagreements.csv, and returns one row
per number: ``dim, quantity, paper, ours, ours_lo, ours_hi, difference (ours - paper),
rel_difference, definition, evidence``.  ``evidence`` is written from measured values only.
:func:`comparison_markdown` renders it.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["invariance_limit", "mean_force_drop", "loglog_slope", "build_comparison", "comparison_markdown", "COLUMNS"]

COLUMNS = [
    "dim",
    "scene",
    "quantity",
    "paper",
    "ours",
    "ours_lo",
    "ours_hi",
    "difference",
    "rel_difference",
    "definition",
    "evidence",
]
PAPER_INITIAL_PHI = {2: 0.83, 3: 0.64}  # Sec. III A: strain-free initial packings
ISOSTATIC_Z = {2: 4.0, 3: 6.0}


def _rows(kf):
    return kf[kf["label"] != "pooled"].sort_values("pressure").reset_index(drop=True)


def invariance_limit(kappa_fits, key: str = "mle") -> float:
    """Highest pressure up to which every per-pressure kappa interval overlaps the interval at
    the lowest pressure (the measured extent of "P(x) invariant with load").

    Parameters
    ----------
    kappa_fits : pandas.DataFrame
        A scene's kappa fits (:func:`mechtemp.analysis.summary.kappa_fit_table`).
    key : {"mle", "lsq"}
        The estimator whose intervals are compared.

    Returns
    -------
    float
        The pressure, in the paper's unit (one of the scene's pressures).
    """
    r = _rows(kappa_fits)
    lo0, hi0 = r.loc[0, f"kappa_{key}_lo"], r.loc[0, f"kappa_{key}_hi"]
    limit = float(r.loc[0, "pressure"])
    for _, row in r.iterrows():
        if row[f"kappa_{key}_hi"] < lo0 or row[f"kappa_{key}_lo"] > hi0:
            break
        limit = float(row["pressure"])
    return limit


def loglog_slope(x, y) -> float:
    """Least-squares slope of ln y against ln x (NaN with fewer than 2 points).

    Parameters
    ----------
    x, y : array_like, shape (n,)
        The data; points that are not finite and positive in both are left out.

    Returns
    -------
    float
        The slope d ln y / d ln x.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0]) if ok.sum() >= 2 else float("nan")


def mean_force_drop(summary, pooled_max: float) -> float:
    """1 - f-bar(p_max) / (c p_max), c the geometric-mean f-bar/p over p <= pooled_max (Fig. 6's
    "30 % below the proportionality line").

    Parameters
    ----------
    summary : pandas.DataFrame
        A scene summary (:func:`mechtemp.analysis.summary.build_summary`).
    pooled_max : float
        Highest pressure of the proportional range, in the paper's unit.

    Returns
    -------
    float
        The relative drop (dimensionless); NaN if no pressure is <= ``pooled_max``.
    """
    s = summary.sort_values("pressure")
    low = s["pressure"] <= pooled_max * (1 + 1e-12)
    if not low.any():
        return float("nan")
    c = float(np.exp(np.mean(np.log(s.loc[low, "mean_force"] / s.loc[low, "p_over_E"]))))
    last = s.iloc[-1]
    return float(1 - last["mean_force"] / (c * last["p_over_E"]))


def _at(summary, p, col):
    m = np.isclose(summary["pressure"].to_numpy(float), p, rtol=1e-9)
    return float(summary.loc[m, col].iloc[0]) if m.any() else float("nan")


def _fmt_k(row, key):
    return f"{row[f'kappa_{key}']:.3f} [{row[f'kappa_{key}_lo']:.3f}, {row[f'kappa_{key}_hi']:.3f}]"


def _row(dim, scene, quantity, paper, ours, definition, evidence, lo=math.nan, hi=math.nan):
    diff = ours - paper if np.isfinite(ours) else math.nan
    return {
        "dim": dim,
        "scene": scene,
        "quantity": quantity,
        "paper": float(paper),
        "ours": float(ours),
        "ours_lo": float(lo),
        "ours_hi": float(hi),
        "difference": diff,
        "rel_difference": diff / paper if paper else math.nan,
        "definition": definition,
        "evidence": evidence,
    }


def _context(s, dim, meta):
    first = s.iloc[0]
    return (
        f"{meta.get('n_packings', int(first['n_packings']))} packing(s) of N = {meta.get('n_grains', '?')} "
        f"grains (paper: {meta.get('paper_n', '?')}); our phi at the lowest load {first['packing_fraction']:.3f} "
        f"(paper's strain-free initial phi {PAPER_INITIAL_PHI[dim]}); all compactions converged to max "
        f"residual <= {s['max_residual'].max():.1e} fbar and |stress error| <= {s['stress_error'].abs().max():.1e}, "
        f"so the tolerance is not a cause"
    )


def _scene_rows(dim, scene, s, kf, paper, meta):
    s = s.sort_values("pressure").reset_index(drop=True)
    r, pooled = _rows(kf), kf[kf["label"] == "pooled"]
    pm = float(meta["pooled_max"])
    unit = "unit" if dim == 2 else "GPa"
    ctx = _context(s, dim, meta)
    out = []
    pers = "; ".join(f"p={row.pressure:g}: {_fmt_k(row._asdict(), 'mle')}" for row in r.itertuples())
    inv = invariance_limit(kf)
    inv_key = "invariant_up_to_units" if dim == 2 else "invariant_up_to_GPa"
    out.append(
        _row(
            dim,
            scene,
            f"P(f/fbar) invariant with load up to [{unit}]",
            paper[inv_key],
            inv,
            "highest p up to which every per-pressure MLE kappa interval overlaps the lowest-pressure one",
            f"per-pressure kappa_MLE [95% CI]: {pers}. Our pressures are {list(s['pressure'])}: the limit can "
            f"only take one of these values",
        )
    )
    if len(pooled):
        pr = pooled.iloc[0]
        inside = pr["kappa_mle_lo"] <= paper["kappa_invariant"] <= pr["kappa_mle_hi"]
        per_pk = [
            c
            for c in kf.columns
            if c.startswith("kappa_mle_") and c.removeprefix("kappa_mle_") not in ("lo", "hi", "se", "at_bound")
        ]
        pk = ", ".join(f"{c.removeprefix('kappa_mle_')}: {pr[c]:.3f}" for c in per_pk)
        ev = (
            f"pooled over p <= {pm:g} {unit}: {int(pr['n_forces'])} contacts, "
            f"mean T = <x^{'2' if dim == 2 else '5/3'}> "
            f"= {pr['mean_T']:.4f}; the paper's {paper['kappa_invariant']} is {'inside' if inside else 'outside'} our "
            f"95% bootstrap interval; per-packing MLE {pk}; LSQ chi2/dof = {pr['lsq_chi2_per_dof']:.2f}. "
            f"Z at the lowest load {s.loc[0, 'Z']:.2f} vs isostatic {ISOSTATIC_Z[dim]:g}: kappa is structure-"
            f"sensitive (Sec. IV), so a different deposition protocol gives a different kappa. {ctx}"
        )
        for key, name in (
            ("mle", "maximum likelihood on forces"),
            ("lsq", f"least squares on the histogram ({pr['weighting']} weights)"),
        ):
            out.append(
                _row(
                    dim,
                    scene,
                    f"kappa_{dim}D, invariant range ({key.upper()})",
                    paper["kappa_invariant"],
                    pr[f"kappa_{key}"],
                    f"{name}, pooled p <= {pm:g} {unit}",
                    ev,
                    pr[f"kappa_{key}_lo"],
                    pr[f"kappa_{key}_hi"],
                )
            )
    hi = r.iloc[-1]
    dz = s.iloc[-1]
    for key in ("mle", "lsq"):
        ev = (
            f"at p = {hi['pressure']:g} {unit}: Z = {dz['Z']:.2f}, crystallinity {dz['crystallinity']:.2f} "
            f"(lowest load {s.loc[0, 'crystallinity']:.2f}), phi = {dz['packing_fraction']:.3f}; "
            f"{int(hi['n_forces'])} contacts; the paper's {paper['kappa_highest']} is "
            f"{'inside' if hi[f'kappa_{key}_lo'] <= paper['kappa_highest'] <= hi[f'kappa_{key}_hi'] else 'outside'} "
            f"our {key.upper()} interval. The paper's value is at {'10 units' if dim == 2 else '10 GPa'}; ours at "
            f"the scene's highest p"
        )
        out.append(
            _row(
                dim,
                scene,
                f"kappa_{dim}D, highest load ({key.upper()})",
                paper["kappa_highest"],
                hi[f"kappa_{key}"],
                f"{key.upper()} at the highest pressure {hi['pressure']:g} {unit}",
                ev,
                hi[f"kappa_{key}_lo"],
                hi[f"kappa_{key}_hi"],
            )
        )
    low = s.iloc[0]
    out.append(
        _row(
            dim,
            scene,
            "Z, low load",
            paper["Z_low"],
            low["Z"],
            f"Z without rattlers at the lowest p = {low['pressure']:g} {unit}",
            f"with rattlers Z = {low['Z_with_rattlers']:.2f}, rattler fraction {low['rattler_fraction']:.3f}, "
            f"bulk Z (> 2 d from the walls) {low['Z_bulk']:.2f}; max overlap {low['deformation_max']:.1e} d. "
            f"Frictionless isostaticity gives Z -> {ISOSTATIC_Z[dim]:g} only as p -> 0 in the bulk; grains at "
            f"walls have fewer grain contacts. {ctx}",
        )
    )
    p1 = 1.0
    z1_key = "Z_1unit" if dim == 2 else "Z_1GPa"
    out.append(
        _row(
            dim,
            scene,
            f"Z at 1 {unit}",
            paper[z1_key],
            _at(s, p1, "Z"),
            f"Z without rattlers at p = 1 {unit}",
            f"with rattlers {_at(s, p1, 'Z_with_rattlers'):.2f}, bulk {_at(s, p1, 'Z_bulk'):.2f}, "
            f"phi {_at(s, p1, 'packing_fraction'):.3f}, crystallinity {_at(s, p1, 'crystallinity'):.2f}"
            + ("" if np.isfinite(_at(s, p1, "Z")) else f"; no p = 1 {unit} in this scene"),
        )
    )
    out.append(
        _row(
            dim,
            scene,
            "Z, highest load",
            paper["Z_highest"],
            dz["Z"],
            f"Z without rattlers at the highest p = {dz['pressure']:g} {unit}",
            f"bulk Z {dz['Z_bulk']:.2f}, crystallinity (fraction of ordered grains) {dz['crystallinity']:.2f}, "
            f"phi {dz['packing_fraction']:.3f}, max overlap {dz['deformation_max']:.3f} d",
        )
    )
    if dim == 2:
        lowm = s["pressure"] <= pm * (1 + 1e-12)
        c = float(s.loc[lowm, "Zf_over_pi_d_p"].mean())
        cphi = float(s.loc[lowm, "Zraw_f_phi_over_pi_d_p"].mean())
        out.append(
            _row(
                dim,
                scene,
                "Z fbar / (pi d p)",
                paper["zf_over_pi_d_p"],
                c,
                f"mean over p <= {pm:g} unit of Z fbar/(pi d p) (Z without rattlers, fbar over all contacts)",
                f"per pressure: {', '.join(f'{v:.3f}' for v in s['Zf_over_pi_d_p'])}; the grain-level balance "
                f"(Love-Weber stress) gives Z fbar = pi d p / phi: phi = "
                f"{', '.join(f'{v:.3f}' for v in s['packing_fraction'])}, and Z_all fbar phi/(pi d p) = "
                f"{cphi:.3f} (mean, p <= {pm:g}); the paper's d = 3 length units, so its slope is 3 pi",
            )
        )
        drop = mean_force_drop(s, pm)
        out.append(
            _row(
                dim,
                scene,
                "fbar below the proportionality line at the highest load",
                paper["mean_force_drop_highest"],
                drop,
                f"1 - fbar(p_max)/(c p_max), c fitted on p <= {pm:g} unit",
                f"Z rises {s.loc[0, 'Z']:.2f} -> {dz['Z']:.2f} (x{dz['Z'] / s.loc[0, 'Z']:.2f}) while Z fbar/(pi d p) "
                f"goes {s.loc[0, 'Zf_over_pi_d_p']:.3f} -> {dz['Zf_over_pi_d_p']:.3f}: the drop of fbar is the rise "
                f"of Z at (nearly) constant Z fbar phi",
            )
        )
        sl = loglog_slope(s.loc[lowm, "pressure"], s.loc[lowm, "theta"])
        out.append(
            _row(
                dim,
                scene,
                "theta ~ p^n in the rigid-grain range: n",
                2.0,
                sl,
                f"log-log slope of theta(p) over p <= {pm:g} unit (Fig. 9)",
                f"theta = xi fbar^2, xi ~ 1/kappa: slope(fbar) = "
                f"{loglog_slope(s.loc[lowm, 'pressure'], s.loc[lowm, 'mean_force']):.3f}, slope(kappa) = "
                f"{loglog_slope(s.loc[lowm, 'pressure'], s.loc[lowm, 'kappa_mle']):.3f}",
            )
        )
    else:
        out.append(
            _row(
                dim,
                scene,
                "deformation at the highest load",
                paper["deformation_highest"],
                dz["deformation_mean_force"],
                "overlap delta(fbar)/d of two grains at the mean force, inverting the scene's contact law "
                "(reading of 'deformation calculated from the observed mean force')",
                f"at p = {dz['pressure']:g} GPa: fbar = {dz['mean_force']:.4e} E d^2; mean overlap "
                f"{dz['deformation_mean']:.4f} d, max overlap {dz['deformation_max']:.4f} d. delta ~ fbar^(2/3) "
                f"and fbar = pi d^2 p/(Z phi): a higher Z phi gives a smaller fbar and deformation",
            )
        )
    return out


def build_comparison(
    summary_2d,
    fits_2d,
    summary_3d,
    fits_3d,
    paper_sim: dict,
    disagreements=None,
    *,
    scenes=("paper2d", "paper3d"),
    meta_2d: dict,
    meta_3d: dict,
    n_table_rows: int = 3,
) -> pd.DataFrame:
    """Every number of PAPER.md's results table (paper, ours, difference, evidence), then the
    ``n_table_rows`` largest |rel_diff| of each of Tables I and II (dim = 0).

    meta_2d / meta_3d : {"pooled_max": p, "n_grains": str, "n_packings": int, "paper_n": str}.
    paper_sim : the ``simulation:`` mapping of paper_values.yaml (keys "2d", "3d").

    Parameters
    ----------
    summary_2d, summary_3d : pandas.DataFrame
        The two scenes' summaries (:func:`mechtemp.analysis.summary.build_summary`).
    fits_2d, fits_3d : pandas.DataFrame
        The two scenes' kappa fits (:func:`mechtemp.analysis.summary.kappa_fit_table`).
    paper_sim : dict
        The ``simulation:`` mapping of paper_values.yaml (keys "2d", "3d").
    disagreements : pandas.DataFrame, optional
        The Tables I-II disagreements (:func:`mechtemp.theory.report.disagreements`).
    scenes : tuple of str
        Names of the 2D and 3D scenes.
    meta_2d, meta_3d : dict
        {"pooled_max": p, "n_grains": str, "n_packings": int, "paper_n": str} of each scene.
    n_table_rows : int
        Disagreements kept per table.

    Returns
    -------
    pandas.DataFrame
        One row per number, columns :data:`COLUMNS`; pressures in the paper's units.
    """
    rows = _scene_rows(2, scenes[0], summary_2d, fits_2d, paper_sim["2d"], meta_2d)
    rows += _scene_rows(3, scenes[1], summary_3d, fits_3d, paper_sim["3d"], meta_3d)
    if disagreements is not None and len(disagreements):
        d = disagreements.assign(abs_rel=disagreements["rel_diff"].abs())
        for table, g in d.groupby("table", sort=True):
            for t in g.sort_values("abs_rel", ascending=False).head(n_table_rows).itertuples():
                rows.append(
                    {
                        "dim": 0,
                        "scene": f"Table {table}",
                        "quantity": f"Table {table}, kappa = {t.kappa:g}, {t.quantity}",
                        "paper": float(t.printed),
                        "ours": float(t.ours),
                        "ours_lo": math.nan,
                        "ours_hi": math.nan,
                        "difference": float(t.ours) - float(t.printed),
                        "rel_difference": -float(t.rel_diff),
                        "definition": "maximum-entropy solution, accurate to < 1e-12 (results/convergence/)",
                        "evidence": f"{t.category}: {t.explanation}",
                    }
                )
    return pd.DataFrame(rows, columns=COLUMNS)


def _num(v, digits=4):
    if not np.isfinite(v):
        return "—"
    return f"{v:.{digits}g}"


def comparison_markdown(frame: pd.DataFrame, *, scenes=("paper2d", "paper3d"), notes: str = "") -> str:
    """Markdown rendering of :func:`build_comparison`: paper | ours [CI] | difference | why.

    Parameters
    ----------
    frame : pandas.DataFrame
        From :func:`build_comparison`.
    scenes : tuple of str
        Names of the 2D and 3D scenes, for the header.
    notes : str
        A paragraph put under the header (none if empty).

    Returns
    -------
    str
        The report, one section per dimension and one for Tables I-II.
    """
    lines = [
        "# Ngan (2003) against this reproduction",
        "",
        f"Scenes: 2D `{scenes[0]}`, 3D `{scenes[1]}`. 'paper' from config/paper/paper_values.yaml "
        "(`simulation:`); 'ours' from results/{scene}/summary.csv and kappa_fits.csv; difference = ours - paper; "
        "[lo, hi] = 95 % bootstrap interval over contacts (contacts resampled with replacement, each packing "
        "renormalised by its resample's mean force). The 'why' column quotes measured values only.",
        "",
    ]
    if notes:
        lines += [notes, ""]
    for dim, title in ((2, "2D"), (3, "3D"), (0, "Tables I-II: largest disagreements of the print")):
        g = frame[frame["dim"] == dim]
        if not len(g):
            continue
        lines += [
            f"## {title}",
            "",
            "| quantity | paper | ours | [lo, hi] | ours - paper | definition | why (evidence) |",
            "|---|---|---|---|---|---|---|",
        ]
        dg = 7 if dim == 0 else 4  # printed tables: enough digits to show the disagreement
        for r in g.itertuples():
            ci = f"[{_num(r.ours_lo)}, {_num(r.ours_hi)}]" if np.isfinite(r.ours_lo) else ""
            lines.append(
                f"| {r.quantity} | {_num(r.paper, dg)} | {_num(r.ours, dg)} | {ci} | {_num(r.difference, 3)} | "
                f"{r.definition} | {r.evidence} |"
            )
        lines.append("")
    return "\n".join(lines)
