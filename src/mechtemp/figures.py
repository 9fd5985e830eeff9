"""Figures 3-9 of Ngan (2003) from the simulated scenes.

Every function returns a matplotlib Figure and writes nothing; the workflow saves it with
:func:`mechtemp.io.save_figure` (PDF + PNG + JSON provenance).  Every figure carries a footer
naming the scene, the number of grains and of packings it shows.

- :func:`plot_force_distribution`  Fig. 3 (2D) / Fig. 7 (3D): P(f/f-bar) per pressure, log y,
  with the paper's model curves and our fits.
- :func:`plot_packings`            Fig. 4: 2D packings coloured by contact number, Z in the title.
- :func:`plot_force_networks`      Fig. 5: 2D force networks, line width proportional to f / (p d).
- :func:`plot_mean_force`          Fig. 6: f-bar and Z f-bar against p, with pi d p and pi d p / phi.
- :func:`plot_slabs_3d`            Fig. 8: 3D packing and force network in a central slab.
- :func:`plot_theta`               Fig. 9: theta against p, log-log, with a slope guide.

"The same central region" (Figs. 4, 5, 8): the grains whose centres lie in a central square
(cube slab in 3D) of side ``region_size`` [d] at the lowest pressure shown; the same grains are
drawn at every pressure (compactions of one packing keep the grain order).
"""

from __future__ import annotations

import numpy as np

from . import maxent
from .measure import coordination_summary

__all__ = ["choose_picture_pressures", "central_grains", "plot_force_distribution", "plot_packings",
           "plot_force_networks", "plot_mean_force", "plot_slabs_3d", "plot_theta", "footer"]

MARKERS = "o^sDv<>ph*"


def footer(fig, scene: str, n_grains, n_packings: int, extra: str = ""):
    """Scene, N and packing count as a line under the figure."""
    n = n_grains if isinstance(n_grains, str) else f"{int(n_grains):d}"
    txt = f"scene {scene}: N = {n} grains per packing, {n_packings} packing{'s' if n_packings != 1 else ''}"
    fig.text(0.5, -0.01, txt + (f"; {extra}" if extra else ""), ha="center", va="top", fontsize=7, color="0.3")


def choose_picture_pressures(pressures, pooled_max: float, n: int = 3):
    """Up to ``n`` pressures to picture: the lowest, the highest, and the highest one inside the
    invariant range (<= pooled_max), then the rest spread in log p."""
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


def central_grains(positions, box_lo, box_hi, region_size: float, *, slab_axis=None, slab_thickness=None):
    """Indices of the grains in a central square/cube of side ``region_size`` [d] (clipped to
    the box); in 3D with ``slab_axis``, only those within ``slab_thickness / 2`` of the box's
    mid-plane normal to that axis."""
    x = np.asarray(positions, dtype=float)
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    c = 0.5 * (lo + hi)
    half = np.minimum(0.5 * region_size, 0.5 * (hi - lo))
    keep = np.all(np.abs(x - c) <= half, axis=1)
    if slab_axis is not None:
        keep &= np.abs(x[:, slab_axis] - c[slab_axis]) <= 0.5 * slab_thickness
    return np.flatnonzero(keep)


# --------------------------------------------------------------------------- Fig. 3 / 7
def plot_force_distribution(hist, kappa_fits, dim: int, paper_kappas: dict, *, scene: str, n_grains,
                            n_packings: int, pressure_unit: str, z_by_pressure: dict | None = None,
                            x_max: float | None = None, primary: str = "mle"):
    """P(f/f-bar) per pressure (pooled histogram, Poisson error bars), log y.

    hist : the scene's histograms.nc Dataset; kappa_fits : the kappa_fits.csv frame;
    paper_kappas : {label: kappa} model curves of the paper (black); our curves (red): the
    pooled fit over the invariant range and the fit at the highest pressure.
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    x_edges_hi = float(hist["x_upper"].values[-1])
    x_max = x_max or x_edges_hi
    xs = np.linspace(0, x_max, 600)
    centres = hist["x"].values
    for i, p in enumerate(hist["pressure"].values):
        d = hist["density"].sel(pressure=p).values
        e = hist["density_error"].sel(pressure=p).values
        ok = d > 0
        z = z_by_pressure.get(float(p)) if z_by_pressure else None
        row = kappa_fits[(kappa_fits["label"] != "pooled") & np.isclose(kappa_fits["pressure"], p)]
        k = float(row[f"kappa_{primary}"].iloc[0]) if len(row) else float("nan")
        lab = f"p = {p:g} {pressure_unit}" + (f", Z = {z:.2f}" if z is not None else "") + rf", $\hat\kappa$ = {k:.2f}"
        yerr = np.vstack([np.minimum(e[ok], 0.9 * d[ok]), e[ok]])  # keep the lower bar on the log axis
        ax.errorbar(centres[ok], d[ok], yerr=yerr, fmt=MARKERS[i % len(MARKERS)], ms=4, mfc="none", lw=0.7,
                    capsize=1.5, label=lab)
    styles = ["-", "--", ":", "-."]
    for j, (lab, k) in enumerate(paper_kappas.items()):
        ax.semilogy(xs, maxent.pdf(xs, k, dim), color="k", ls=styles[j % 4], lw=1.1,
                    label=rf"paper: $\kappa_{{{dim}D}}$ = {k:g} ({lab})")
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
        ax.semilogy(xs, maxent.pdf(xs, k, dim), color="C3", ls=ls, lw=1.4,
                    label=rf"{lab}: $\kappa$ = {k:.2f} [{lo:.2f}, {hi:.2f}] ({primary.upper()}), "
                          rf"LSQ {r['kappa_lsq']:.2f}")
    ax.set_yscale("log")
    ax.set_xlim(0, x_max)
    ax.set_ylim(1e-4, 2.0)
    ax.set_xlabel(r"normalised contact force $x = f/\bar f$")
    ax.set_ylabel(r"probability density $P(x)$")
    eq = "Eq. (8)" if dim == 2 else "Eq. (11)"
    ax.set_title(f"{dim}D contact-force distribution under hydrostatic load; curves: {eq}", fontsize=9)
    ax.legend(fontsize=6, loc="lower left", framealpha=0.85)
    lvl = float(kappa_fits["ci_level"].iloc[0]) if "ci_level" in kappa_fits else float("nan")
    footer(fig, scene, n_grains, n_packings,
           f"[ ]: {lvl:.0%} bootstrap interval over contacts; error bars: Poisson")
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- Figs. 4 and 5
def _contact_numbers(c):
    zs = coordination_summary(c["positions"], c["radii"], c["box_lo"], c["box_hi"], c["contact_i"],
                              c["contact_j"], wall_grain=c["wall_grain"])
    return zs["n_contacts"], zs["Z"]


def _panel_grid(n):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n, figsize=(3.3 * n, 3.0), squeeze=False)
    # panels without tick labels need no bottom margin; equal-aspect panels sit on their slot's
    # bottom, so the footer follows them closely (the empty top is cropped by bbox "tight")
    fig.subplots_adjust(bottom=0.02, top=0.86, left=0.02, right=0.98)
    for ax in axes[0]:
        ax.set_anchor("S")
    return fig, axes[0]


def _view(ax, x, sel, pad=0.6):
    lo, hi = x[sel].min(axis=0) - pad, x[sel].max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_packings(compactions, *, region_size: float, scene: str, n_packings: int, pressure_unit: str,
                  z_by_pressure: dict | None = None, max_contacts: int = 8):
    """Fig. 4: 2D packings (one packing, several pressures), disks coloured by contact number.

    compactions : list of dicts (positions, radii, box_lo, box_hi, contact_i, contact_j,
    wall_grain, pressure), ordered by pressure, all of the same packing.  Titles give the
    scene's pooled Z (rattlers excluded) from ``z_by_pressure`` if given, else this packing's.
    """
    import matplotlib as mpl
    from matplotlib.collections import EllipseCollection

    fig, axes = _panel_grid(len(compactions))
    c0 = compactions[0]
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size)
    cmap = mpl.colormaps["viridis"].resampled(max_contacts + 1)
    norm = mpl.colors.BoundaryNorm(np.arange(-0.5, max_contacts + 1.5), cmap.N)
    for ax, c in zip(axes, compactions):
        x, R = np.asarray(c["positions"]), np.asarray(c["radii"])
        nc, z = _contact_numbers(c)
        z = z_by_pressure.get(float(c["pressure"]), z) if z_by_pressure else z
        col = EllipseCollection(2 * R[sel], 2 * R[sel], np.zeros(sel.size), units="xy", offsets=x[sel],
                                offset_transform=ax.transData, cmap=cmap, norm=norm, edgecolors="k",
                                linewidths=0.2)
        col.set_array(np.minimum(nc[sel], max_contacts))
        ax.add_collection(col)
        _view(ax, x, sel)
        ax.set_title(f"p = {c['pressure']:g} {pressure_unit}\nZ = {z:.2f}", fontsize=9)
    cb = fig.colorbar(col, ax=list(axes), shrink=0.8, ticks=range(max_contacts + 1), pad=0.02, panchor=False)
    cb.set_label("contacts per grain (rattlers: 0)", fontsize=8)
    footer(fig, scene, len(c0["radii"]), n_packings,
           f"central {region_size:g} d square of one packing, same grains at every pressure")
    return fig


def _network(ax, c, sel_mask, p_over_E, dim, lw_per_unit, proj=(0, 1)):
    from matplotlib.collections import LineCollection

    ci, cj = np.asarray(c["contact_i"]), np.asarray(c["contact_j"])
    keep = sel_mask[ci] & sel_mask[cj]
    x = np.asarray(c["positions"])
    a = x[ci[keep]][:, proj]
    b = (x[ci[keep]] + np.asarray(c["contact_branch"])[keep])[:, proj]
    w = np.asarray(c["contact_force"])[keep] / p_over_E  # f / (p d^(D-1)), d = 1
    lc = LineCollection(np.stack([a, b], axis=1), linewidths=lw_per_unit * w, colors="k", capstyle="round")
    ax.add_collection(lc)
    return w


def plot_force_networks(compactions, *, region_size: float, scene: str, n_packings: int, pressure_unit: str,
                        linewidth: float = 1.0, z_by_pressure: dict | None = None):
    """Fig. 5: 2D force networks, one line per contact joining the centres, width =
    ``linewidth`` points x f / (p d) (so an unchanged network looks the same at every load)."""
    fig, axes = _panel_grid(len(compactions))
    c0 = compactions[0]
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size)
    mask = np.zeros(len(c0["radii"]), dtype=bool)
    mask[sel] = True
    for ax, c in zip(axes, compactions):
        w = _network(ax, c, mask, c["pressure_over_E"], 2, linewidth)
        _view(ax, np.asarray(c["positions"]), sel)
        z = z_by_pressure.get(float(c["pressure"])) if z_by_pressure else None
        ax.set_title(f"p = {c['pressure']:g} {pressure_unit}" + (f", Z = {z:.2f}" if z else "")
                     + f"\nmax f/(pd) = {w.max():.2f}", fontsize=9)
    footer(fig, scene, len(c0["radii"]), n_packings,
           f"line width = {linewidth:g} pt x f/(p d); central {region_size:g} d square, same grains")
    return fig


# --------------------------------------------------------------------------- Fig. 6
def plot_mean_force(summary, *, dim: int, scene: str, n_grains, pooled_max: float, d_length_units: float = 3.0):
    """Fig. 6: upper Z f-bar, lower f-bar against p (log-log), reduced units (f in E d^(D-1)).

    Lines: the paper's Z f-bar = pi d p, the grain-level balance pi d p / phi (measured phi per
    pressure), and in the lower panel f-bar = c p with c fitted on p <= pooled_max.
    """
    import matplotlib.pyplot as plt

    s = summary.sort_values("pressure")
    p, pE = s["pressure"].to_numpy(float), s["p_over_E"].to_numpy(float)
    fbar, z, phi = s["mean_force"].to_numpy(float), s["Z"].to_numpy(float), s["packing_fraction"].to_numpy(float)
    unit = s["pressure_unit"].iloc[0]
    dd = "d" if dim == 2 else "d^2"
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(4.8, 6.0), sharex=True)
    a1.loglog(p, z * fbar, "o", mfc="none", label=r"$Z\bar f$ (Z without rattlers)")
    a1.loglog(p, s["Z_with_rattlers"] * fbar, "x", label=r"$Z_{\rm all}\bar f$ (all grains)")
    a1.loglog(p, np.pi * pE, "k-", lw=1, label=rf"$\pi {dd}\, p$ (paper)")
    a1.loglog(p, np.pi * pE / phi, "k--", lw=1, label=rf"$\pi {dd}\, p/\phi$ (grain balance, measured $\phi$)")
    low = p <= pooled_max * (1 + 1e-12)
    const = float(np.mean((z * fbar / (np.pi * pE))[low])) if low.any() else float("nan")
    a1.set_ylabel(rf"$Z\bar f$ [E {dd}]")
    a1.set_title(rf"measured $Z\bar f/(\pi {dd} p)$ = {const:.3f} (mean, p $\leq$ {pooled_max:g}); "
                 rf"$\times\phi$: {np.mean((z * fbar * phi / (np.pi * pE))[low]):.3f}", fontsize=8)
    a1.legend(fontsize=7)
    a2.loglog(p, fbar, "s", mfc="none", label=r"$\bar f$")
    if low.any():
        c = float(np.exp(np.mean(np.log(fbar[low] / pE[low]))))
        a2.loglog(p, c * pE, "k-", lw=1, label=rf"$\bar f = {c:.3f}\,{dd}\,p$ (fit, p $\leq$ {pooled_max:g})")
        drop = 1 - fbar[-1] / (c * pE[-1])
        # the text in the empty lower-right corner (the data run from lower left to upper right)
        a2.annotate(f"{abs(drop):.0%} {'below' if drop >= 0 else 'above'} the line\nat p = {p[-1]:g}",
                    (p[-1], fbar[-1]), xytext=(0.97, 0.1), textcoords="axes fraction", ha="right",
                    fontsize=7, arrowprops={"arrowstyle": "->", "lw": 0.6})
    a2.set_xlabel(f"hydrostatic pressure p [{unit}]")
    a2.set_ylabel(rf"mean contact force $\bar f$ [E {dd}]")
    a2.legend(fontsize=7)
    for zz, pp, ff in zip(z, p, fbar):
        a2.annotate(f"Z={zz:.2f}", (pp, ff), xytext=(4, -10), textcoords="offset points", fontsize=6)
    a2.set_ylim(fbar.min() / 4, fbar.max() * 3)  # room for the labels under the lowest point
    footer(fig, scene, n_grains, int(s["n_packings"].max()),
           f"reduced units (d = mean diameter = {d_length_units:g} paper length units)")
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- Fig. 8
def plot_slabs_3d(compactions, *, region_size: float, slab_thickness: float, scene: str, n_packings: int,
                  pressure_unit: str, linewidth: float = 1.0, z_by_pressure: dict | None = None,
                  max_contacts: int = 12):
    """Fig. 8: 3D packing (left: slab cross-sections coloured by contact number) and force
    network (right: contacts between slab grains projected on x-z, width = ``linewidth`` pt x
    f / (p d^2)) in a central slab normal to y, for each pressure (rows)."""
    import matplotlib as mpl
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    n = len(compactions)
    fig, axes = plt.subplots(n, 2, figsize=(6.4, 3.1 * n), squeeze=False)
    c0 = compactions[0]
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size, slab_axis=1,
                         slab_thickness=slab_thickness)
    mask = np.zeros(len(c0["radii"]), dtype=bool)
    mask[sel] = True
    cmap = mpl.colormaps["viridis"].resampled(max_contacts + 1)
    norm = mpl.colors.BoundaryNorm(np.arange(-0.5, max_contacts + 1.5), cmap.N)
    for (a1, a2), c in zip(axes, compactions):
        x, R = np.asarray(c["positions"]), np.asarray(c["radii"])
        nc, z = _contact_numbers(c)
        z = z_by_pressure.get(float(c["pressure"]), z) if z_by_pressure else z
        yc = 0.5 * (np.asarray(c["box_lo"])[1] + np.asarray(c["box_hi"])[1])
        r_cut = np.sqrt(np.maximum(R[sel] ** 2 - (x[sel, 1] - yc) ** 2, (0.3 * R[sel]) ** 2))
        col = EllipseCollection(2 * r_cut, 2 * r_cut, np.zeros(sel.size), units="xy", offsets=x[sel][:, [0, 2]],
                                offset_transform=a1.transData, cmap=cmap, norm=norm, edgecolors="k",
                                linewidths=0.2)
        col.set_array(np.minimum(nc[sel], max_contacts))
        a1.add_collection(col)
        w = _network(a2, c, mask, c["pressure_over_E"], 3, linewidth, proj=(0, 2))
        for ax in (a1, a2):
            _view(ax, x[:, [0, 2]], sel)
        a1.set_title(f"p = {c['pressure']:g} {pressure_unit}, Z = {z:.2f}", fontsize=9)
        a2.set_title(f"network, max f/(p d$^2$) = {w.max():.2f}", fontsize=9)
    cb = fig.colorbar(col, ax=list(axes.ravel()), shrink=0.5, ticks=range(0, max_contacts + 1, 2), pad=0.08)
    cb.set_label("contacts per grain", fontsize=8)
    footer(fig, scene, len(c0["radii"]), n_packings,
           f"slab |y - y_c| < {slab_thickness / 2:g} d, central {region_size:g} d in x, z; "
           f"disks: slab cross-sections; line width {linewidth:g} pt x f/(p d^2)")
    return fig


# --------------------------------------------------------------------------- Fig. 9
def plot_theta(summary, *, dim: int, scene: str, n_grains, pooled_max: float, prefactor_2d: str = "paper"):
    """Fig. 9: theta (Eqs. 12-16, reduced units) against p, log-log, with the bootstrap
    interval of kappa propagated, theta from the LSQ kappa as open markers and a guide of slope
    2 (2D) or 5/3 (3D) through the lowest-pressure point."""
    import matplotlib.pyplot as plt

    s = summary.sort_values("pressure")
    p, th = s["pressure"].to_numpy(float), s["theta"].to_numpy(float)
    err = np.vstack([th - s["theta_lo"].to_numpy(float), s["theta_hi"].to_numpy(float) - th])
    unit = s["pressure_unit"].iloc[0]
    slope = 2.0 if dim == 2 else 5.0 / 3.0
    fig, ax = plt.subplots(figsize=(4.8, 4.0))
    prim = s["kappa_primary"].iloc[0].upper() if "kappa_primary" in s else "MLE"
    ax.errorbar(p, th, yerr=err, fmt="o", ms=5, capsize=2, label=rf"$\theta$ from $\kappa_{{\rm {prim}}}$")
    if "theta_lsq" in s:
        ax.loglog(p, s["theta_lsq"], "s", mfc="none", ms=5, label=r"$\theta$ from $\kappa_{\rm LSQ}$")
    ax.loglog(p, th[0] * (p / p[0]) ** slope, "k--", lw=1, label=f"slope {slope:g} guide")
    for zz, pp, tt in zip(s["Z"], p, th):
        ax.annotate(f"Z={zz:.2f}", (pp, tt), xytext=(5, -10), textcoords="offset points", fontsize=6)
    low = p <= pooled_max * (1 + 1e-12)
    if low.sum() >= 2:
        m = np.polyfit(np.log(p[low]), np.log(th[low]), 1)[0]
        ax.set_title(f"measured slope (p ≤ {pooled_max:g}) = {m:.2f}", fontsize=9)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"hydrostatic pressure p [{unit}]")
    ax.set_ylabel(r"$\theta$ [E d$^2$ per unit thickness]" if dim == 2 else r"$\theta$ [E d$^3$]")
    ax.legend(fontsize=7)
    pf = f"; 2D prefactor '{prefactor_2d}'" if dim == 2 else ""
    footer(fig, scene, n_grains, int(s["n_packings"].max()), f"theta = xi fbar^{'2' if dim == 2 else '5/3'} (Eq. {'12' if dim == 2 else '15'}){pf}")
    fig.tight_layout()
    return fig
