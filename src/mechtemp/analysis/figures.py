"""Figures 3-9 of Ngan (2003) from the simulated scenes.

Every function returns a matplotlib Figure and writes nothing; the workflow saves it with
:func:`mechtemp.core.io.save_figure` (PDF + PNG + JSON provenance).  Sizes and fonts are those of
:mod:`mechtemp.core.style`: one journal column for the plots, two for the rows of pictures, the same
text sizes in all.  Every figure carries a caption naming the scene, the number of grains and
of packings it shows, and for the pictures the region actually drawn.

- :func:`plot_force_distribution`  Fig. 3 (2D) / Fig. 7 (3D): P(f/f-bar) per pressure, log y,
  with the paper's model curves and our fits.
- :func:`mechtemp.analysis.pictures.plot_packings`  Fig. 4: 2D packings coloured by contact
  number, Z in the title.
- :func:`mechtemp.analysis.pictures.plot_force_networks`  Fig. 5: 2D force networks, line width
  proportional to f / (p d).
- :func:`plot_mean_force`          Fig. 6: f-bar and Z f-bar against p, with pi d p and pi d p / phi.
- :func:`mechtemp.analysis.pictures.plot_slabs_3d`  Fig. 8: 3D packing and force network in a
  central slab.
- :func:`plot_theta`               Fig. 9: theta against p, log-log, with a slope guide.

The packing pictures (Figs. 4, 5, 8) are in :mod:`mechtemp.analysis.pictures`.
"""

from __future__ import annotations

import numpy as np

from mechtemp.core.style import COLUMN_IN, SMALL_PT, caption, styled
from mechtemp.theory import maxent

__all__ = [
    "choose_picture_pressures",
    "grains_text",
    "pressure_text",
    "short_number",
    "plot_force_distribution",
    "plot_mean_force",
    "plot_theta",
    "footer",
]

MARKERS = "o^sDv<>ph*"


def short_number(v: float) -> str:
    """A number for a caption, three significant digits.

    Parameters
    ----------
    v : float
        The number.

    Returns
    -------
    str
        ``f"{v:.3g}"``.
    """
    return f"{v:.3g}"


def pressure_text(p: float, unit: str) -> str:
    """'p = 10 units', 'p = 1 unit', 'p = 0.01 GPa'.

    Parameters
    ----------
    p : float
        Pressure, in the paper's unit.
    unit : str
        The unit's name (:func:`mechtemp.core.units.pressure_unit_name`; text from " (" on is dropped).

    Returns
    -------
    str
        The label.
    """
    u = unit.split(" (")[0]
    if u == "unit" and float(p) != 1.0:
        u = "units"
    return f"p = {float(p):g} {u}"


def grains_text(n_grains, n_packings: int) -> str:
    """'1 packing of N = 300 grains', '2 packings, N = 11112 and 10176 grains', '3 packings of
    N = 300 grains each' (``n_grains``: an int or the scene's '11112/10176').

    Parameters
    ----------
    n_grains : int or str
        Grains per packing: one number, or the packings' numbers joined by '/'.
    n_packings : int
        Number of packings.

    Returns
    -------
    str
        The phrase.
    """
    counts = [c for c in str(n_grains).split("/") if c]
    if n_packings == 1 and len(counts) == 1:
        return f"1 packing of N = {counts[0]} grains"
    if len(set(counts)) == 1:
        return f"{n_packings} packings of N = {counts[0]} grains each"
    return f"{n_packings} packings, N = {' and '.join(counts)} grains"


def footer(fig, scene: str, n_grains, n_packings: int, extra: str = ""):
    """The caption line: scene, packings and N, then ``extra``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    scene : str
        The scene's name.
    n_grains : int or str
        Grains per packing (see :func:`grains_text`).
    n_packings : int
        Number of packings.
    extra : str
        Further text, after a semicolon.

    Returns
    -------
    matplotlib.text.Text
        The caption (:func:`mechtemp.core.style.caption`).
    """
    txt = f"Scene {scene}: {grains_text(n_grains, n_packings)}"
    return caption(fig, txt + (f"; {extra}" if extra else "") + ".")


def choose_picture_pressures(pressures, pooled_max: float, n: int = 3):
    """Up to ``n`` pressures to picture: the lowest, the highest, and the highest one inside the
    invariant range (<= pooled_max), then the rest spread in log p.

    Parameters
    ----------
    pressures : iterable of float
        The scene's pressures, in the paper's unit.
    pooled_max : float
        Upper end of the invariant range, same unit.
    n : int
        How many pressures to pick (at least 2 are returned where there are 2).

    Returns
    -------
    list of float
        The chosen pressures, increasing.
    """
    p = sorted(float(v) for v in pressures)
    pick = [p[0], p[-1]]
    inside = [v for v in p if v <= pooled_max * (1 + 1e-12)]
    if inside:
        pick.append(inside[-1])
    rest = [v for v in p if v not in pick]
    while len(set(pick)) < min(n, len(p)) and rest:
        lp = np.log(np.array(sorted(set(pick))))
        gaps = [min(abs(np.log(v) - lp)) for v in rest]
        pick.append(rest.pop(int(np.argmax(gaps))))
    return sorted(set(pick))[: max(n, 2)]


# --------------------------------------------------------------------------- Fig. 3 / 7
@styled
def plot_force_distribution(
    hist,
    kappa_fits,
    dim: int,
    paper_kappas: dict,
    *,
    scene: str,
    n_grains,
    n_packings: int,
    pressure_unit: str,
    z_by_pressure: dict | None = None,
    x_max: float | None = None,
    primary: str = "mle",
):
    """P(f/f-bar) per pressure (pooled histogram, Poisson error bars), log y.

    hist : the scene's histograms.nc Dataset; kappa_fits : the kappa_fits.csv frame;
    paper_kappas : {label: kappa} model curves of the paper (black); our curves (red): the
    pooled fit over the invariant range and the fit at the highest pressure.  One column
    wide; the legends (data, then curves) under the axes.

    Parameters
    ----------
    hist : xarray.Dataset
        The scene's histograms (:func:`mechtemp.analysis.histogram.histogram_dataset`).
    kappa_fits : pandas.DataFrame
        The scene's kappa fits (:func:`mechtemp.analysis.summary.kappa_fit_table`).
    dim : int
        Dimension, 2 (Fig. 3) or 3 (Fig. 7).
    paper_kappas : dict of str to float
        The paper's model curves, label -> kappa.
    scene : str
        The scene's name, for the caption.
    n_grains : int or str
        Grains per packing (see :func:`grains_text`).
    n_packings : int
        Number of packings.
    pressure_unit : str
        Name of the paper's pressure unit.
    z_by_pressure : dict of float to float, optional
        Z per pressure, added to the legend.
    x_max : float, optional
        Right end of the x axis (default: the last bin edge).
    primary : {"mle", "lsq"}
        The estimator of the legend's kappas and of our curves.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    import matplotlib.pyplot as plt

    x_edges_hi = float(hist["x_upper"].values[-1])
    x_max = x_max or x_edges_hi
    xs = np.linspace(0, x_max, 600)
    centres = hist["x"].values
    pressures = hist["pressure"].values
    data_h, curve_h = [], []
    n_curves = len(paper_kappas) + 2
    row = 0.135  # legend row height [in] at SMALL_PT
    ax_h, top, bottom = 2.35, 0.22, 0.42
    legend_h = row * (len(pressures) + n_curves) + 0.12
    H = top + ax_h + bottom + legend_h
    fig = plt.figure(figsize=(COLUMN_IN, H))
    left, right = 0.5, 0.08
    ax = fig.add_axes([left / COLUMN_IN, (H - top - ax_h) / H, (COLUMN_IN - left - right) / COLUMN_IN, ax_h / H])
    for i, p in enumerate(pressures):
        d = hist["density"].sel(pressure=p).values
        e = hist["density_error"].sel(pressure=p).values
        ok = d > 0
        z = z_by_pressure.get(float(p)) if z_by_pressure else None
        rowk = kappa_fits[(kappa_fits["label"] != "pooled") & np.isclose(kappa_fits["pressure"], p)]
        k = float(rowk[f"kappa_{primary}"].iloc[0]) if len(rowk) else float("nan")
        lab = (
            pressure_text(p, pressure_unit) + (f": Z = {z:.2f}" if z is not None else "") + rf", $\hat\kappa$ = {k:.2f}"
        )
        yerr = np.vstack([np.minimum(e[ok], 0.9 * d[ok]), e[ok]])  # keep the lower bar on the log axis
        data_h.append(
            ax.errorbar(
                centres[ok],
                d[ok],
                yerr=yerr,
                fmt=MARKERS[i % len(MARKERS)],
                ms=3.2,
                mfc="none",
                mew=0.7,
                lw=0.6,
                capsize=1.2,
                label=lab,
            )
        )
    styles = ["-", "--", ":", "-."]
    for j, (lab, k) in enumerate(paper_kappas.items()):
        curve_h += ax.semilogy(
            xs,
            maxent.pdf(xs, k, dim),
            color="k",
            ls=styles[j % 4],
            lw=1.0,
            label=rf"paper: $\kappa_{{\rm {dim}D}}$ = {k:g} ({lab})",
        )
    pooled = kappa_fits[kappa_fits["label"] == "pooled"]
    rows = kappa_fits[kappa_fits["label"] != "pooled"].sort_values("pressure")
    ours = []
    if len(pooled):
        r = pooled.iloc[0]
        ours.append((f"ours, pooled p $\\leq$ {r['pressure_max']:g}", r, "-"))
    if len(rows):
        r = rows.iloc[-1]
        ours.append((f"ours, p = {r['pressure']:g}", r, "--"))
    for lab, r, ls in ours:
        k, lo, hi = r[f"kappa_{primary}"], r[f"kappa_{primary}_lo"], r[f"kappa_{primary}_hi"]
        curve_h += ax.semilogy(
            xs,
            maxent.pdf(xs, k, dim),
            color="C3",
            ls=ls,
            lw=1.3,
            label=rf"{lab}: $\kappa$ = {k:.2f} [{lo:.2f}, {hi:.2f}] ({primary.upper()}), "
            rf"LSQ {r['kappa_lsq']:.2f}",
        )
    ax.set_yscale("log")
    ax.set_xlim(0, x_max)
    ax.set_ylim(1e-4, 2.0)
    ax.set_xlabel(r"normalised contact force $x = f/\bar f$")
    ax.set_ylabel(r"probability density $P(x)$")
    eq = "Eq. (8)" if dim == 2 else "Eq. (11)"
    ax.set_title(f"{dim}D contact forces, hydrostatic load; curves: {eq}")
    y_leg = (H - top - ax_h - bottom) / H
    leg1 = fig.legend(
        handles=data_h,
        loc="upper left",
        bbox_to_anchor=(0.02, y_leg),
        frameon=False,
        handletextpad=0.4,
        borderaxespad=0.0,
    )
    fig.legend(
        handles=curve_h,
        loc="upper left",
        frameon=False,
        handletextpad=0.4,
        borderaxespad=0.0,
        bbox_to_anchor=(0.02, y_leg - (row * len(pressures) + 0.1) / H),
    )
    fig.add_artist(leg1)
    lvl = float(kappa_fits["ci_level"].iloc[0]) if "ci_level" in kappa_fits else float("nan")
    pooled = "histogram pooled over the packings; " if n_packings > 1 else ""
    footer(
        fig,
        scene,
        n_grains,
        n_packings,
        f"{pooled}error bars: Poisson; [ ]: {lvl:.0%} bootstrap interval over contacts",
    )
    return fig


# --------------------------------------------------------------------------- Fig. 6
def _column_figure(heights, *, left=0.52, right=0.08, top=0.2, bottom=0.4, gap=0.08):
    """A one-column figure with stacked axes of the given heights [in], sharing x."""
    import matplotlib.pyplot as plt

    H = top + sum(heights) + gap * (len(heights) - 1) + bottom
    fig = plt.figure(figsize=(COLUMN_IN, H))
    axes, y = [], H - top
    for h in heights:
        y -= h
        ax = fig.add_axes(
            [left / COLUMN_IN, y / H, (COLUMN_IN - left - right) / COLUMN_IN, h / H], sharex=axes[0] if axes else None
        )
        axes.append(ax)
        y -= gap
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    return fig, axes


@styled
def plot_mean_force(summary, *, dim: int, scene: str, n_grains, pooled_max: float, d_length_units: float = 3.0):
    """Fig. 6: upper Z f-bar, lower f-bar against p (log-log), reduced units (f in E d^(D-1)).

    Lines: the paper's Z f-bar = pi d p, the grain-level balance pi d p / phi (measured phi per
    pressure), and in the lower panel f-bar = c p with c fitted on p <= pooled_max.

    Parameters
    ----------
    summary : pandas.DataFrame
        The scene summary (:func:`mechtemp.analysis.summary.build_summary`).
    dim : int
        Dimension, 2 or 3.
    scene : str
        The scene's name.
    n_grains : int or str
        Grains per packing (see :func:`grains_text`).
    pooled_max : float
        Upper end of the proportional range, in the paper's pressure unit.
    d_length_units : float
        The mean diameter in the paper's length units (for the caption).

    Returns
    -------
    matplotlib.figure.Figure
        The two-panel figure.
    """
    s = summary.sort_values("pressure")
    p, pE = s["pressure"].to_numpy(float), s["p_over_E"].to_numpy(float)
    fbar, z, phi = s["mean_force"].to_numpy(float), s["Z"].to_numpy(float), s["packing_fraction"].to_numpy(float)
    unit = s["pressure_unit"].iloc[0]
    dd = "d" if dim == 2 else "d^2"
    fig, (a1, a2) = _column_figure([1.9, 1.9], top=0.22, right=0.3)
    a1.loglog(p, z * fbar, "o", mfc="none", label=r"$Z\bar f$ (Z without rattlers)")
    a1.loglog(p, s["Z_with_rattlers"] * fbar, "x", label=r"$Z_{\rm all}\bar f$ (all grains)")
    a1.loglog(p, np.pi * pE, "k-", lw=1, label=rf"$\pi {dd}\, p$ (paper)")
    a1.loglog(p, np.pi * pE / phi, "k--", lw=1, label=rf"$\pi {dd}\, p/\phi$ (grain balance)")
    low = p <= pooled_max * (1 + 1e-12)
    const = float(np.mean((z * fbar / (np.pi * pE))[low])) if low.any() else float("nan")
    a1.set_ylabel(rf"$Z\bar f$ [E ${dd}$]")
    a1.set_title(
        rf"$Z\bar f/(\pi {dd}\, p)$ = {const:.3f} (mean, p $\leq$ {pooled_max:g}); "
        rf"$\times\phi$: {np.mean((z * fbar * phi / (np.pi * pE))[low]):.3f}"
    )
    a1.legend(loc="upper left")
    a2.loglog(p, fbar, "s", mfc="none", label=r"$\bar f$")
    if low.any():
        c = float(np.exp(np.mean(np.log(fbar[low] / pE[low]))))
        a2.loglog(p, c * pE, "k-", lw=1, label=rf"$\bar f = {c:.3f}\,{dd}\,p$ (fit, p $\leq$ {pooled_max:g})")
        drop = 1 - fbar[-1] / (c * pE[-1])
        # the text in the empty lower-right corner (the data run from lower left to upper right)
        a2.annotate(
            f"{abs(drop):.0%} {'below' if drop >= 0 else 'above'} the line\nat p = {p[-1]:g}",
            (p[-1], fbar[-1]),
            xytext=(0.97, 0.08),
            textcoords="axes fraction",
            ha="right",
            fontsize=SMALL_PT,
            arrowprops={"arrowstyle": "->", "lw": 0.6},
        )
    a2.set_xlabel(f"hydrostatic pressure p [{unit}]")
    a2.set_ylabel(rf"mean contact force $\bar f$ [E ${dd}$]")
    a2.legend(loc="upper left")
    for zz, pp, ff in zip(z, p, fbar):
        a2.annotate(f"Z={zz:.2f}", (pp, ff), xytext=(3, -9), textcoords="offset points", fontsize=SMALL_PT - 0.5)
    a2.set_ylim(fbar.min() / 4, fbar.max() * 3)  # room for the labels under the lowest point
    a2.set_xlim(p.min() / 2.5, p.max() * 2.5)
    pooled = "means pooled over the packings; " if s["n_packings"].max() > 1 else ""
    footer(
        fig,
        scene,
        n_grains,
        int(s["n_packings"].max()),
        f"{pooled}reduced units: f in E\u00a0{dd.replace('^2', '²')}, "
        f"d = mean diameter = {d_length_units:g} paper length units",
    )
    return fig


# --------------------------------------------------------------------------- Fig. 9
@styled
def plot_theta(summary, *, dim: int, scene: str, n_grains, pooled_max: float, prefactor_2d: str = "paper"):
    """Fig. 9: theta (Eqs. 12-16, reduced units) against p, log-log, with the bootstrap
    interval of kappa propagated, theta from the LSQ kappa as open markers and a guide of slope
    2 (2D) or 5/3 (3D) through the lowest-pressure point.

    Parameters
    ----------
    summary : pandas.DataFrame
        The scene summary, with theta, theta_lo, theta_hi [E d^2 per unit thickness (2D),
        E d^3 (3D)].
    dim : int
        Dimension, 2 or 3.
    scene : str
        The scene's name.
    n_grains : int or str
        Grains per packing (see :func:`grains_text`).
    pooled_max : float
        Upper end of the range of the measured slope, in the paper's pressure unit.
    prefactor_2d : {"paper", "derived"}
        The reading of Eq. (7) behind theta (2D; named in the caption).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    s = summary.sort_values("pressure")
    p, th = s["pressure"].to_numpy(float), s["theta"].to_numpy(float)
    err = np.vstack([th - s["theta_lo"].to_numpy(float), s["theta_hi"].to_numpy(float) - th])
    unit = s["pressure_unit"].iloc[0]
    slope = 2.0 if dim == 2 else 5.0 / 3.0
    fig, (ax,) = _column_figure([2.35], left=0.6, right=0.3)
    prim = s["kappa_primary"].iloc[0].upper() if "kappa_primary" in s else "MLE"
    ax.errorbar(p, th, yerr=err, fmt="o", ms=4, capsize=2, label=rf"$\theta$ from $\kappa_{{\rm {prim}}}$")
    if "theta_lsq" in s:
        ax.loglog(p, s["theta_lsq"], "s", mfc="none", ms=4.5, label=r"$\theta$ from $\kappa_{\rm LSQ}$")
    ax.loglog(p, th[0] * (p / p[0]) ** slope, "k--", lw=1, label=f"slope {slope:.3g} guide")
    for zz, pp, tt in zip(s["Z"], p, th):
        ax.annotate(f"Z={zz:.2f}", (pp, tt), xytext=(4, -9), textcoords="offset points", fontsize=SMALL_PT - 0.5)
    low = p <= pooled_max * (1 + 1e-12)
    if low.sum() >= 2:
        m = np.polyfit(np.log(p[low]), np.log(th[low]), 1)[0]
        ax.set_title(f"measured slope (p ≤ {pooled_max:g}) = {m:.2f}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(p.min() / 2.5, p.max() * 2.5)
    lo_th = np.nanmin(np.where(np.isfinite(err[0]), th - err[0], th))
    ax.set_ylim(max(lo_th, th.min() * 1e-3) / 10, ax.get_ylim()[1])  # room for the label under the lowest point
    ax.set_xlabel(f"hydrostatic pressure p [{unit}]")
    ax.set_ylabel(r"$\theta$ [E d$^2$ per unit thickness]" if dim == 2 else r"$\theta$ [E d$^3$]")
    ax.legend(loc="upper left")
    pf = f", 2D prefactor '{prefactor_2d}'" if dim == 2 else ""
    footer(
        fig,
        scene,
        n_grains,
        int(s["n_packings"].max()),
        f"θ = ξ f̄{'²' if dim == 2 else '^(5/3)'} (Eq. {'12' if dim == 2 else '15'}{pf}); error bars: the "
        f"bootstrap interval of κ; d = mean diameter",
    )
    return fig
