"""Figures 3-9 of Ngan (2003) from the simulated scenes.

Every function returns a matplotlib Figure and writes nothing; the workflow saves it with
:func:`mechtemp.core.io.save_figure` (PDF + PNG + JSON provenance).  Sizes and fonts are those of
:mod:`mechtemp.core.style`: one journal column for the plots, two for the rows of pictures, the same
text sizes in all.  Every figure carries a caption naming the scene, the number of grains and
of packings it shows, and for the pictures the region actually drawn.

- :func:`plot_force_distribution`  Fig. 3 (2D) / Fig. 7 (3D): P(f/f-bar) per pressure, log y,
  with the paper's model curves and our fits.
- :func:`plot_packings`            Fig. 4: 2D packings coloured by contact number, Z in the title.
- :func:`plot_force_networks`      Fig. 5: 2D force networks, line width proportional to f / (p d).
- :func:`plot_mean_force`          Fig. 6: f-bar and Z f-bar against p, with pi d p and pi d p / phi.
- :func:`plot_slabs_3d`            Fig. 8: 3D packing and force network in a central slab.
- :func:`plot_theta`               Fig. 9: theta against p, log-log, with a slope guide.

"The same central region" (Figs. 4, 5, 8): the grains whose centres lie in a central square
(in 3D: a central rectangle in x, z of a slab normal to y) of side ``region_size`` [d] at the
lowest pressure shown, clipped to the box (:func:`picture_region`: the caption gives the
clipped size, so a 15 d-wide packing is never called a 30 d square); the same grains are drawn
at every pressure (compactions of one packing keep the grain order), in the same view.
"""

from __future__ import annotations

import numpy as np

from mechtemp.core.style import COLUMN_IN, FONT_PT, PAGE_IN, SMALL_PT, caption, styled
from mechtemp.measure import coordination_summary
from mechtemp.theory import maxent

__all__ = [
    "choose_picture_pressures",
    "central_grains",
    "picture_region",
    "region_text",
    "grains_text",
    "plot_force_distribution",
    "plot_packings",
    "plot_force_networks",
    "plot_mean_force",
    "plot_slabs_3d",
    "plot_theta",
    "footer",
]

MARKERS = "o^sDv<>ph*"


def _fmt(v: float) -> str:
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


def picture_region(box_lo, box_hi, region_size: float) -> dict:
    """The central region pictured: a square / cube of side ``region_size`` [d] about the box
    centre, clipped to the box.  Returns lo, hi (region corners), size (its edge lengths),
    box (the box's edge lengths) and whole (True where the region is the whole box along
    every axis).

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    region_size : float
        Side of the square / cube [d].

    Returns
    -------
    dict
        ``lo``, ``hi``, ``size``, ``box`` (ndarray, shape (D,), [d]) and ``whole`` (bool).
    """
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    c = 0.5 * (lo + hi)
    half = np.minimum(0.5 * region_size, 0.5 * (hi - lo))
    return {
        "lo": c - half,
        "hi": c + half,
        "size": 2 * half,
        "box": hi - lo,
        "whole": bool(np.all(2 * half >= (hi - lo) * (1 - 1e-12))),
    }


def central_grains(positions, box_lo, box_hi, region_size: float, *, slab_axis=None, slab_thickness=None):
    """Indices of the grains in a central square/cube of side ``region_size`` [d] (clipped to
    the box, :func:`picture_region`); in 3D with ``slab_axis``, only those within
    ``slab_thickness / 2`` of the box's mid-plane normal to that axis.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres [d].
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    region_size : float
        Side of the square / cube [d].
    slab_axis : int, optional
        Axis normal to the slab (3D).
    slab_thickness : float, optional
        Thickness of the slab [d] (with ``slab_axis``).

    Returns
    -------
    ndarray of int
        Indices of the selected grains, increasing.
    """
    x = np.asarray(positions, dtype=float)
    reg = picture_region(box_lo, box_hi, region_size)
    keep = np.all((x >= reg["lo"]) & (x <= reg["hi"]), axis=1)
    if slab_axis is not None:
        c = 0.5 * (reg["lo"] + reg["hi"])
        keep &= np.abs(x[:, slab_axis] - c[slab_axis]) <= 0.5 * slab_thickness
    return np.flatnonzero(keep)


def region_text(box_lo, box_hi, region_size: float, axes=(0, 1)) -> str:
    """What the caption says of the region drawn, in the box's real size: 'the whole 15 d x
    19.6 d packing' or 'the central 30 d x 30 d of the 102 d x 92.6 d packing' (``axes``: the
    axes shown, e.g. (0, 2) for x, z of a 3D box).

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    region_size : float
        Side of the region [d] (:func:`picture_region`).
    axes : tuple of int
        The axes shown.

    Returns
    -------
    str
        The phrase.
    """
    reg = picture_region(box_lo, box_hi, region_size)
    nb = "\u00a0"  # no line break inside a size
    size = f"{nb}×{nb}".join(f"{_fmt(reg['size'][a])}{nb}d" for a in axes)
    box = f"{nb}×{nb}".join(f"{_fmt(b)}{nb}d" for b in reg["box"])
    names = "-".join("xyz"[a] for a in axes) if len(axes) < len(reg["box"]) else ""
    if all(reg["size"][a] >= reg["box"][a] * (1 - 1e-12) for a in axes):
        return f"the whole {names + ' extent of the ' if names else ''}{box} packing"
    return f"the central {size}{' (' + names + ')' if names else ''} of the {box} packing"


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


# --------------------------------------------------------------------------- Figs. 4, 5 and 8
def _contact_numbers(c):
    zs = coordination_summary(
        c["positions"], c["radii"], c["box_lo"], c["box_hi"], c["contact_i"], c["contact_j"], wall_grain=c["wall_grain"]
    )
    return zs["n_contacts"], zs["Z"]


def _common_view(compactions, sel, proj, pad=0.6):
    """One view (lo, hi in the projected axes) holding the selected grains at every pressure."""
    pts = np.concatenate([np.asarray(c["positions"])[sel][:, list(proj)] for c in compactions])
    return pts.min(axis=0) - pad, pts.max(axis=0) + pad


def _picture_grid(
    nrows, ncols, view, *, title_lines=(2,), cbar_rows=(), row_labels=False, width=PAGE_IN, max_height=8.0
):
    """Figure of ``nrows`` x ``ncols`` equal-aspect picture panels laid out in inches so that the
    panels fill the canvas: panel width from the page width, panel height from the view's
    aspect (capped so that the figure stays under ``max_height``; then the figure narrows).
    ``title_lines``: title lines above the panels of each row; ``cbar_rows``: rows with a
    colour bar at the right.  Returns (fig, axes (nrows, ncols), {row: colour-bar axes})."""
    import matplotlib.pyplot as plt

    lo, hi = view
    aspect = float((hi[1] - lo[1]) / (hi[0] - lo[0]))
    tl = list(title_lines) * nrows if len(title_lines) == 1 else list(title_lines)
    title_h = [0.06 + n * FONT_PT * 1.3 / 72 for n in tl]
    left = 0.2 if row_labels else 0.03
    right = 0.62 if cbar_rows else 0.03
    gap, top, bottom, vgap = 0.08, 0.02, 0.03, 0.05
    panel_w = (width - left - right - (ncols - 1) * gap) / ncols
    fixed = top + bottom + sum(title_h) + (nrows - 1) * vgap
    panel_w = min(panel_w, (max_height - fixed) / (nrows * aspect))
    panel_h = panel_w * aspect
    W = left + ncols * panel_w + (ncols - 1) * gap + right
    H = fixed + nrows * panel_h
    fig = plt.figure(figsize=(W, H))
    axes = np.empty((nrows, ncols), dtype=object)
    caxes = {}
    y = H - top
    for r in range(nrows):
        y -= title_h[r] + panel_h
        for k in range(ncols):
            x0 = left + k * (panel_w + gap)
            ax = fig.add_axes([x0 / W, y / H, panel_w / W, panel_h / H])
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            axes[r, k] = ax
        if r in cbar_rows:
            caxes[r] = fig.add_axes([(W - right + 0.1) / W, (y + 0.05 * panel_h) / H, 0.1 / W, 0.9 * panel_h / H])
        y -= vgap
    return fig, axes, caxes


def _contact_colours(max_contacts):
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"].resampled(max_contacts + 1)
    return cmap, mpl.colors.BoundaryNorm(np.arange(-0.5, max_contacts + 1.5), cmap.N)


def _disks(ax, centres, diameters, values, cmap, norm):
    from matplotlib.collections import EllipseCollection

    col = EllipseCollection(
        diameters,
        diameters,
        np.zeros(len(diameters)),
        units="xy",
        offsets=centres,
        offset_transform=ax.transData,
        cmap=cmap,
        norm=norm,
        edgecolors="k",
        linewidths=0.2,
    )
    col.set_array(values)
    ax.add_collection(col)
    return col


def picture_footer(fig, scene: str, c0, n_packings: int, text: str):
    """The caption of a picture figure: scene, which packing (name, N, one of how many), then
    ``text``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    scene : str
        The scene's name.
    c0 : dict
        The first compaction pictured (``radii`` and optionally ``packing``, its name).
    n_packings : int
        Number of packings of the scene.
    text : str
        The rest of the caption.

    Returns
    -------
    matplotlib.text.Text
        The caption.
    """
    name, n = c0.get("packing"), len(c0["radii"])
    what = f"packing {name} (N = {n} grains)" if name else f"one packing (N = {n} grains)"
    what += f", one of the scene's {n_packings}" if n_packings > 1 else ""
    return caption(fig, f"Scene {scene}, {what}: {text}.")


@styled
def plot_packings(
    compactions,
    *,
    region_size: float,
    scene: str,
    n_packings: int,
    pressure_unit: str,
    z_by_pressure: dict | None = None,
    max_contacts: int = 8,
):
    """Fig. 4: 2D packings (one packing, several pressures), disks coloured by contact number.

    compactions : list of dicts (positions, radii, box_lo, box_hi, contact_i, contact_j,
    wall_grain, pressure, optionally packing: its name), ordered by pressure, all of the same
    packing.  Titles give the scene's pooled Z (rattlers excluded) from ``z_by_pressure`` if
    given, else this packing's.

    Parameters
    ----------
    compactions : list of dict
        The compactions of one packing, ordered by pressure (arrays as above, lengths in d).
    region_size : float
        Side of the central region pictured [d].
    scene : str
        The scene's name.
    n_packings : int
        Number of packings of the scene.
    pressure_unit : str
        Name of the paper's pressure unit.
    z_by_pressure : dict of float to float, optional
        The scene's Z per pressure, for the titles.
    max_contacts : int
        Top of the colour scale (higher counts are drawn in its colour).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    c0 = compactions[0]
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size)
    fig, axes, caxes = _picture_grid(1, len(compactions), _common_view(compactions, sel, (0, 1)), cbar_rows=(0,))
    cmap, norm = _contact_colours(max_contacts)
    for ax, c in zip(axes[0], compactions):
        x, R = np.asarray(c["positions"]), np.asarray(c["radii"])
        nc, z = _contact_numbers(c)
        z = z_by_pressure.get(float(c["pressure"]), z) if z_by_pressure else z
        col = _disks(ax, x[sel], 2 * R[sel], np.minimum(nc[sel], max_contacts), cmap, norm)
        ax.set_title(f"{pressure_text(c['pressure'], pressure_unit)}\nZ = {z:.2f}")
    cb = fig.colorbar(col, cax=caxes[0], ticks=range(max_contacts + 1))
    cb.set_label("contacts per grain (rattlers: 0)")
    picture_footer(
        fig,
        scene,
        c0,
        n_packings,
        f"the grains whose centres lie in "
        f"{region_text(c0['box_lo'], c0['box_hi'], region_size)} at the lowest pressure, the same "
        f"grains at every pressure; Z: scene mean without rattlers; lengths in d (mean diameter)",
    )
    return fig


def _network(ax, c, sel_mask, p_over_E, lw_per_unit, proj=(0, 1)):
    from matplotlib.collections import LineCollection

    ci, cj = np.asarray(c["contact_i"]), np.asarray(c["contact_j"])
    keep = sel_mask[ci] & sel_mask[cj]
    x = np.asarray(c["positions"])
    a = x[ci[keep]][:, list(proj)]
    b = (x[ci[keep]] + np.asarray(c["contact_branch"])[keep])[:, list(proj)]
    w = np.asarray(c["contact_force"])[keep] / p_over_E  # f / (p d^(D-1)), d = 1
    lc = LineCollection(np.stack([a, b], axis=1), linewidths=lw_per_unit * w, colors="k", capstyle="round")
    ax.add_collection(lc)
    return w


@styled
def plot_force_networks(
    compactions,
    *,
    region_size: float,
    scene: str,
    n_packings: int,
    pressure_unit: str,
    linewidth: float = 1.0,
    z_by_pressure: dict | None = None,
):
    """Fig. 5: 2D force networks, one line per contact joining the centres, width =
    ``linewidth`` points x f / (p d) (so an unchanged network looks the same at every load).

    Parameters
    ----------
    compactions : list of dict
        The compactions of one packing, ordered by pressure (positions, radii, box, contacts
        with ``contact_branch`` and ``contact_force``, pressure, pressure_over_E).
    region_size : float
        Side of the central region pictured [d].
    scene : str
        The scene's name.
    n_packings : int
        Number of packings of the scene.
    pressure_unit : str
        Name of the paper's pressure unit.
    linewidth : float
        Line width [pt] of a contact with f = p d.
    z_by_pressure : dict of float to float, optional
        The scene's Z per pressure, for the titles.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    c0 = compactions[0]
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size)
    mask = np.zeros(len(c0["radii"]), dtype=bool)
    mask[sel] = True
    fig, axes, _ = _picture_grid(1, len(compactions), _common_view(compactions, sel, (0, 1)))
    for ax, c in zip(axes[0], compactions):
        w = _network(ax, c, mask, c["pressure_over_E"], linewidth)
        z = z_by_pressure.get(float(c["pressure"])) if z_by_pressure else None
        ax.set_title(
            pressure_text(c["pressure"], pressure_unit)
            + (f", Z = {z:.2f}" if z else "")
            + f"\nmax f/(p d) = {w.max() if w.size else 0:.2f}"
        )
    picture_footer(
        fig,
        scene,
        c0,
        n_packings,
        f"contacts between the grains whose centres lie in "
        f"{region_text(c0['box_lo'], c0['box_hi'], region_size)} at the lowest pressure, the same "
        f"grains at every pressure; line width {linewidth:g} pt × f/(p d), d = mean diameter",
    )
    return fig


@styled
def plot_slabs_3d(
    compactions,
    *,
    region_size: float,
    slab_thickness: float,
    scene: str,
    n_packings: int,
    pressure_unit: str,
    linewidth: float = 1.0,
    z_by_pressure: dict | None = None,
    max_contacts: int = 12,
):
    """Fig. 8: 3D packing and force network in a central slab normal to y, one column per
    pressure: top row, the slab grains' cross-sections with the mid-plane, coloured by contact
    number; bottom row, the contacts between slab grains projected on x-z, width =
    ``linewidth`` pt x f / (p d^2).

    Parameters
    ----------
    compactions : list of dict
        The compactions of one 3D packing, ordered by pressure (as for :func:`plot_force_networks`).
    region_size : float
        Side of the central region in x and z [d].
    slab_thickness : float
        Thickness of the slab normal to y [d].
    scene : str
        The scene's name.
    n_packings : int
        Number of packings of the scene.
    pressure_unit : str
        Name of the paper's pressure unit.
    linewidth : float
        Line width [pt] of a contact with f = p d^2.
    z_by_pressure : dict of float to float, optional
        The scene's Z per pressure, for the titles.
    max_contacts : int
        Top of the colour scale.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    c0 = compactions[0]
    sel = central_grains(
        c0["positions"], c0["box_lo"], c0["box_hi"], region_size, slab_axis=1, slab_thickness=slab_thickness
    )
    mask = np.zeros(len(c0["radii"]), dtype=bool)
    mask[sel] = True
    fig, axes, caxes = _picture_grid(
        2, len(compactions), _common_view(compactions, sel, (0, 2)), title_lines=(1, 1), cbar_rows=(0,), row_labels=True
    )
    cmap, norm = _contact_colours(max_contacts)
    for k, c in enumerate(compactions):
        a1, a2 = axes[0, k], axes[1, k]
        x, R = np.asarray(c["positions"]), np.asarray(c["radii"])
        nc, z = _contact_numbers(c)
        z = z_by_pressure.get(float(c["pressure"]), z) if z_by_pressure else z
        yc = 0.5 * (np.asarray(c["box_lo"])[1] + np.asarray(c["box_hi"])[1])
        r_cut = np.sqrt(np.maximum(R[sel] ** 2 - (x[sel, 1] - yc) ** 2, (0.3 * R[sel]) ** 2))
        col = _disks(a1, x[sel][:, [0, 2]], 2 * r_cut, np.minimum(nc[sel], max_contacts), cmap, norm)
        w = _network(a2, c, mask, c["pressure_over_E"], linewidth, proj=(0, 2))
        a1.set_title(f"{pressure_text(c['pressure'], pressure_unit)}, Z = {z:.2f}")
        a2.set_title(f"max f/(p d$^2$) = {w.max() if w.size else 0:.2f}")
    axes[0, 0].set_ylabel("slab cross-sections", labelpad=3)
    axes[1, 0].set_ylabel("force network", labelpad=3)
    cb = fig.colorbar(col, cax=caxes[0], ticks=range(0, max_contacts + 1, 2))
    cb.set_label("contacts per grain")
    picture_footer(
        fig,
        scene,
        c0,
        n_packings,
        f"the grains whose centres lie within {slab_thickness / 2:g} d of "
        f"the mid-plane normal to y and in {region_text(c0['box_lo'], c0['box_hi'], region_size, (0, 2))} "
        f"at the lowest pressure, the same grains at every pressure, seen along y (x across, z up); "
        f"disks: their sections with the mid-plane (at least 0.3 R); lines: contacts between them, "
        f"width {linewidth:g} pt × f/(p d$^2$); Z: scene mean without rattlers",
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
