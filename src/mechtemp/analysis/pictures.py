"""The packing pictures of Figs. 4, 5 and 8: grains coloured by contact number, force networks,
3D slabs, all of "the same central region".

"The same central region": the grains whose centres lie in a central square (in 3D: a central
rectangle in x, z of a slab normal to y) of side ``region_size`` [d] at the lowest pressure
shown, clipped to the box (:func:`picture_region`: the caption gives the clipped size, so a
15 d-wide packing is never called a 30 d square); the same grains are drawn at every pressure
(compactions of one packing keep the grain order), in the same view.  Every function returns a
matplotlib Figure and writes nothing (:mod:`mechtemp.analysis.figures` has the plots).

Periodic cells (``periodic=True``, or the compactions' ``boundary`` = "periodic", which
:func:`picture_arrays` reads from the dataset attribute): the central region is that of the
cell; a grain is drawn, at every pressure, at the image nearest to where it was at the lowest
pressure (the cell's affine change applied), so that one crossing a face between two pressures
does not jump across the picture; a contact is a line from ``x_i`` along its minimum-image
branch vector to ``x_i + l_ij``, never across the whole cell; the captions say "periodic cell"
where they say "packing" of a walled box.
"""

from __future__ import annotations

import numpy as np

from mechtemp.analysis.figures import pressure_text, short_number
from mechtemp.core.style import FONT_PT, PAGE_IN, caption, styled
from mechtemp.measure import coordination_summary, minimum_image
from mechtemp.measure.packing import STATE_VARIABLES

__all__ = [
    "picture_arrays",
    "is_periodic",
    "drawn_positions",
    "picture_region",
    "central_grains",
    "region_text",
    "plot_packings",
    "plot_force_networks",
    "plot_slabs_3d",
]


# what a picture draws: the state's variables less the overlaps and the wall contacts' details
PICTURE_VARIABLES = tuple(k for k in STATE_VARIABLES if k not in ("contact_overlap", "wall_id", "wall_contact_force"))


def picture_arrays(ds) -> dict:
    """The arrays a picture draws, read from a compaction's dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction file (workflow/scripts/dem_compaction.py).

    Returns
    -------
    dict
        :data:`PICTURE_VARIABLES` as numpy arrays (lengths in d, forces in E d^(D-1)) and
        ``boundary``: the dataset attribute, "walls" or "periodic" (absent = "walls").
    """
    out = {k: ds[k].values for k in PICTURE_VARIABLES}
    out["boundary"] = str(ds.attrs.get("boundary", "walls"))
    return out


def is_periodic(compactions, periodic: bool | None = None) -> bool:
    """Whether the compactions pictured are periodic cells: ``periodic`` if given, else the first
    compaction's ``boundary`` ("walls" or "periodic"; absent = walls).

    Parameters
    ----------
    compactions : list of dict
        The compactions pictured (optionally with ``boundary``).
    periodic : bool, optional
        The explicit answer, which wins.

    Returns
    -------
    bool
        True for periodic cells.

    Raises
    ------
    ValueError
        If ``boundary`` is neither "walls" nor "periodic".
    """
    if periodic is not None:
        return bool(periodic)
    boundary = compactions[0].get("boundary", "walls")
    if boundary not in ("walls", "periodic"):
        raise ValueError(f"boundary must be 'walls' or 'periodic', got {boundary!r}")
    return boundary == "periodic"


def drawn_positions(compactions, periodic: bool = False) -> list:
    """The grain centres drawn at each pressure: the positions as stored (walls), or in a
    periodic cell each grain's image nearest to its lowest-pressure position carried by the
    cell's affine change, ``x_ref = lo + (x_0 - lo_0) L / L_0`` (so that a grain crossing a face
    between two pressures stays where it was in the picture).

    Parameters
    ----------
    compactions : list of dict
        The compactions of one packing, ordered by pressure (positions, box_lo, box_hi).
    periodic : bool
        Whether they are periodic cells.

    Returns
    -------
    list of ndarray, shape (N, D)
        The centres to draw [d], one array per compaction.
    """
    xs = [np.asarray(c["positions"], dtype=float) for c in compactions]
    if not periodic:
        return xs
    c0 = compactions[0]
    lo0, L0 = np.asarray(c0["box_lo"], float), np.asarray(c0["box_hi"], float) - np.asarray(c0["box_lo"], float)
    out = []
    for c, x in zip(compactions, xs):
        lo, hi = np.asarray(c["box_lo"], float), np.asarray(c["box_hi"], float)
        ref = lo + (xs[0] - lo0) * (hi - lo) / L0
        out.append(ref + minimum_image(x - ref, lo, hi))
    return out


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


def region_text(box_lo, box_hi, region_size: float, axes=(0, 1), *, periodic: bool = False) -> str:
    """What the caption says of the region drawn, in the box's real size: 'the whole 15 d x
    19.6 d packing' or 'the central 30 d x 30 d of the 102 d x 92.6 d packing' (``axes``: the
    axes shown, e.g. (0, 2) for x, z of a 3D box); of a periodic cell, 'periodic cell' for
    'packing'.

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    region_size : float
        Side of the region [d] (:func:`picture_region`).
    axes : tuple of int
        The axes shown.
    periodic : bool
        Whether the box is a periodic cell.

    Returns
    -------
    str
        The phrase.
    """
    reg = picture_region(box_lo, box_hi, region_size)
    nb = "\u00a0"  # no line break inside a size
    size = f"{nb}×{nb}".join(f"{short_number(reg['size'][a])}{nb}d" for a in axes)
    box = f"{nb}×{nb}".join(f"{short_number(b)}{nb}d" for b in reg["box"])
    names = "-".join("xyz"[a] for a in axes) if len(axes) < len(reg["box"]) else ""
    what = "periodic cell" if periodic else "packing"
    if all(reg["size"][a] >= reg["box"][a] * (1 - 1e-12) for a in axes):
        return f"the whole {names + ' extent of the ' if names else ''}{box} {what}"
    return f"the central {size}{' (' + names + ')' if names else ''} of the {box} {what}"


# --------------------------------------------------------------------------- Figs. 4, 5 and 8
def _contact_numbers(c, periodic=False):
    zs = coordination_summary(
        c["positions"],
        c["radii"],
        c["box_lo"],
        c["box_hi"],
        c["contact_i"],
        c["contact_j"],
        wall_grain=c["wall_grain"],
        periodic=periodic,
    )
    return zs["n_contacts"], zs["Z"]


def _common_view(positions, sel, proj, pad=0.6):
    """One view (lo, hi in the projected axes) holding the selected grains at every pressure
    (``positions``: the centres drawn at each pressure)."""
    pts = np.concatenate([np.asarray(x)[sel][:, list(proj)] for x in positions])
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
    periodic: bool | None = None,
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
    periodic : bool, optional
        Whether the compactions are periodic cells (default: their ``boundary``, :func:`is_periodic`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    c0 = compactions[0]
    per = is_periodic(compactions, periodic)
    xs = drawn_positions(compactions, per)
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size)
    fig, axes, caxes = _picture_grid(1, len(compactions), _common_view(xs, sel, (0, 1)), cbar_rows=(0,))
    cmap, norm = _contact_colours(max_contacts)
    for ax, c, x in zip(axes[0], compactions, xs):
        R = np.asarray(c["radii"])
        nc, z = _contact_numbers(c, per)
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
        f"{region_text(c0['box_lo'], c0['box_hi'], region_size, periodic=per)} at the lowest pressure, the same "
        f"grains at every pressure; Z: scene mean without rattlers; lengths in d (mean diameter)",
    )
    return fig


def _network(ax, c, sel_mask, p_over_E, lw_per_unit, proj=(0, 1), positions=None):
    """Contacts among the selected grains as lines from the centre drawn of ``x_i`` (``positions``,
    default the stored ones) to ``x_i + contact_branch`` (minimum image in a periodic cell)."""
    from matplotlib.collections import LineCollection

    ci, cj = np.asarray(c["contact_i"]), np.asarray(c["contact_j"])
    keep = sel_mask[ci] & sel_mask[cj]
    x = np.asarray(c["positions"]) if positions is None else np.asarray(positions)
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
    periodic: bool | None = None,
):
    """Fig. 5: 2D force networks, one line per contact joining the centres, width =
    ``linewidth`` points x f / (p d) (so an unchanged network looks the same at every load).
    Each line runs from ``x_i`` along the branch vector; in a periodic cell the minimum-image
    one, so that a contact across a face is a short line sticking out of that face.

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
    periodic : bool, optional
        Whether the compactions are periodic cells (default: their ``boundary``, :func:`is_periodic`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    c0 = compactions[0]
    per = is_periodic(compactions, periodic)
    xs = drawn_positions(compactions, per)
    sel = central_grains(c0["positions"], c0["box_lo"], c0["box_hi"], region_size)
    mask = np.zeros(len(c0["radii"]), dtype=bool)
    mask[sel] = True
    fig, axes, _ = _picture_grid(1, len(compactions), _common_view(xs, sel, (0, 1)))
    for ax, c, x in zip(axes[0], compactions, xs):
        w = _network(ax, c, mask, c["pressure_over_E"], linewidth, positions=x)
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
        f"{region_text(c0['box_lo'], c0['box_hi'], region_size, periodic=per)} at the lowest pressure, the same "
        f"grains at every pressure; line width {linewidth:g} pt × f/(p d), d = mean diameter"
        + ("; a contact across a face of the cell is drawn along its minimum-image branch" if per else ""),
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
    periodic: bool | None = None,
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
    periodic : bool, optional
        Whether the compactions are periodic cells (default: their ``boundary``, :func:`is_periodic`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    c0 = compactions[0]
    per = is_periodic(compactions, periodic)
    xs = drawn_positions(compactions, per)
    sel = central_grains(
        c0["positions"], c0["box_lo"], c0["box_hi"], region_size, slab_axis=1, slab_thickness=slab_thickness
    )
    mask = np.zeros(len(c0["radii"]), dtype=bool)
    mask[sel] = True
    fig, axes, caxes = _picture_grid(
        2, len(compactions), _common_view(xs, sel, (0, 2)), title_lines=(1, 1), cbar_rows=(0,), row_labels=True
    )
    cmap, norm = _contact_colours(max_contacts)
    for k, (c, x) in enumerate(zip(compactions, xs)):
        a1, a2 = axes[0, k], axes[1, k]
        R = np.asarray(c["radii"])
        nc, z = _contact_numbers(c, per)
        z = z_by_pressure.get(float(c["pressure"]), z) if z_by_pressure else z
        yc = 0.5 * (np.asarray(c["box_lo"])[1] + np.asarray(c["box_hi"])[1])
        r_cut = np.sqrt(np.maximum(R[sel] ** 2 - (x[sel, 1] - yc) ** 2, (0.3 * R[sel]) ** 2))
        col = _disks(a1, x[sel][:, [0, 2]], 2 * r_cut, np.minimum(nc[sel], max_contacts), cmap, norm)
        w = _network(a2, c, mask, c["pressure_over_E"], linewidth, proj=(0, 2), positions=x)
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
        f"the mid-plane normal to y and in "
        f"{region_text(c0['box_lo'], c0['box_hi'], region_size, (0, 2), periodic=per)} "
        f"at the lowest pressure, the same grains at every pressure, seen along y (x across, z up); "
        f"disks: their sections with the mid-plane (at least 0.3 R); lines: contacts between them, "
        f"width {linewidth:g} pt × f/(p d$^2$)"
        + (", across a face of the cell along the minimum-image branch" if per else "")
        + "; Z: scene mean without rattlers",
    )
    return fig
