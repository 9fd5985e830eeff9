"""The scene figures (Figs. 3-9) in one table, :data:`FIGURES`: for each output name (``fig3``,
as a scene's ``outputs`` lists it) the function that draws it, the dimensions it is drawn for,
the inputs it is drawn from and its report caption.  The config check (a figure a scene may
declare), the workflow's rules (the ``fig`` wildcard, a figure job's inputs, its caption) and
the figure script (which function draws it) all read this table, so adding a figure is one
draw function and one row (docs/workflow.md, "How to add a figure").

A draw function takes a :class:`FigureData` and returns a matplotlib figure.  The plot modules
are imported inside the draw functions, so that reading the table (the config check, the rules
at parse time) loads no plotting library.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

#: What a figure may be drawn from, each a file (or files) of its scene; the rules map each name
#: to its path(s) (workflow/rules/common.smk) and :func:`load_figure_data` reads it.
INPUTS = ("histograms", "fits", "summary", "paper", "compactions")


@dataclass(frozen=True)
class FigureData:
    """Everything a scene figure is drawn from: the scene's description, the figure settings
    and the inputs its row names (None for the others).

    Attributes
    ----------
    scene : str
        The scene's name.
    meta : dict
        ``n_grains`` (a string such as ``"300/300"``), ``n_packings``, ``dim``, ``law`` and
        ``pooled_max`` (the top of the invariant load range, paper units).
    settings : dict
        The config's ``figures:`` block.
    primary : str
        The primary κ estimator (config ``fit.primary``).
    d_length_units : float
        The mean diameter in the 2D length unit (config ``material.d_length_units``).
    prefactor_2d : str
        The 2D work prefactor (config ``theory.work_prefactor_2d``).
    summary : pandas.DataFrame or None
        The scene's summary table (one row per pressure).
    histograms : xarray.Dataset or None
        The scene's force histograms.
    fits : pandas.DataFrame or None
        The scene's κ fits.
    paper : dict or None
        The paper's printed simulation values for the scene's dimension.
    pictures : list of dict or None
        The pictured compactions of the scene's first packing
        (:func:`mechtemp.analysis.pictures.picture_arrays` plus ``pressure``,
        ``pressure_over_E`` and ``packing``).
    """

    scene: str
    meta: dict
    settings: dict
    primary: str = "mle"
    d_length_units: float = 3.0
    prefactor_2d: str = "paper"
    summary: object = None
    histograms: object = None
    fits: object = None
    paper: dict | None = None
    pictures: list | None = None

    @property
    def dim(self) -> int:
        """The scene's dimension, 2 or 3."""
        return self.meta["dim"]

    @property
    def pressure_unit(self) -> str:
        """The paper's pressure unit of the scene: ``unit`` (2D) or ``GPa`` (3D)."""
        return "unit" if self.dim == 2 else "GPa"

    @property
    def z_by_pressure(self) -> dict:
        """The coordination number Z of each pressure of the summary."""
        return dict(zip(self.summary["pressure"].astype(float), self.summary["Z"]))


@dataclass(frozen=True)
class SceneFigure:
    """One scene figure: a row of :data:`FIGURES`.

    Attributes
    ----------
    draw : callable
        ``draw(data: FigureData) -> matplotlib.figure.Figure``.
    dims : tuple of int
        The dimensions of the scenes it is drawn for.
    inputs : tuple of str
        What it is drawn from, names of :data:`INPUTS` (in the order the job lists them).
    caption : str
        Its caption in the Snakemake report (reStructuredText).
    """

    draw: Callable
    dims: tuple[int, ...]
    inputs: tuple[str, ...]
    caption: str = field(default="")

    @property
    def dims_text(self) -> str:
        """Its dimensions as a message names them: ``2D``, ``2D/3D``."""
        return "/".join(map(str, self.dims)) + "D"


# ------------------------------------------------------------------ draw functions
def _distribution(data: FigureData):
    """Figs. 3 and 7: P(f/f̄) per pressure, the paper's model curves and our fits."""
    from mechtemp.analysis import figures

    top = "10 units" if data.dim == 2 else "10 GPa"
    paper_k = {"invariant range": data.paper["kappa_invariant"], top: data.paper["kappa_highest"]}
    return figures.plot_force_distribution(
        data.histograms,
        data.fits,
        data.dim,
        paper_k,
        n_grains=data.meta["n_grains"],
        pressure_unit=data.pressure_unit,
        z_by_pressure=data.z_by_pressure,
        primary=data.primary,
        scene=data.scene,
        n_packings=data.meta["n_packings"],
    )


def _packings(data: FigureData):
    """Fig. 4: 2D packings at several loads, grains coloured by their contact number."""
    from mechtemp.analysis import pictures

    return pictures.plot_packings(
        data.pictures,
        region_size=data.settings["region_size_d"],
        pressure_unit=data.pressure_unit,
        z_by_pressure=data.z_by_pressure,
        scene=data.scene,
        n_packings=data.meta["n_packings"],
    )


def _force_networks(data: FigureData):
    """Fig. 5: 2D force networks at several loads."""
    from mechtemp.analysis import pictures

    return pictures.plot_force_networks(
        data.pictures,
        region_size=data.settings["region_size_d"],
        pressure_unit=data.pressure_unit,
        linewidth=data.settings["network_linewidth"],
        z_by_pressure=data.z_by_pressure,
        scene=data.scene,
        n_packings=data.meta["n_packings"],
    )


def _mean_force(data: FigureData):
    """Fig. 6: f̄ and Z f̄ against pressure."""
    from mechtemp.analysis import figures

    return figures.plot_mean_force(
        data.summary,
        dim=data.dim,
        scene=data.scene,
        n_grains=data.meta["n_grains"],
        pooled_max=data.meta["pooled_max"],
        d_length_units=data.d_length_units,
    )


def _slabs(data: FigureData):
    """Fig. 8: 3D slab cross-sections and force network."""
    from mechtemp.analysis import pictures

    return pictures.plot_slabs_3d(
        data.pictures,
        region_size=data.settings["region_size_d"],
        slab_thickness=data.settings["slab_thickness_d"],
        pressure_unit=data.pressure_unit,
        linewidth=data.settings["network_linewidth"],
        z_by_pressure=data.z_by_pressure,
        scene=data.scene,
        n_packings=data.meta["n_packings"],
    )


def _theta(data: FigureData):
    """Fig. 9: the mechanical temperature θ against pressure."""
    from mechtemp.analysis import figures

    return figures.plot_theta(
        data.summary,
        dim=data.dim,
        scene=data.scene,
        n_grains=data.meta["n_grains"],
        pooled_max=data.meta["pooled_max"],
        prefactor_2d=data.prefactor_2d,
    )


_DISTRIBUTION_CAPTION = (
    "Simulated contact-force distributions P(f/f̄) per pressure (pooled histogram, Poisson errors), log axis;\n"
    "black: the paper's model curves (κ = 0.2 and 0.7 in 2D, 0.7 and 1.2 in 3D); red: our fits (pooled over the "
    "invariant\nload range, and at the highest load) with their bootstrap intervals."
)

#: The scene figures, by output name.  A scene declares the ones it builds (``outputs``); each
#: is written to ``results/<scene>/figures/<name>.{png,pdf}``.
FIGURES: dict[str, SceneFigure] = {
    "fig3": SceneFigure(_distribution, (2,), ("histograms", "fits", "summary", "paper"), _DISTRIBUTION_CAPTION),
    "fig4": SceneFigure(
        _packings,
        (2,),
        ("summary", "compactions"),
        "2D packings at several loads, disks coloured by their number of contacts (rattlers 0), Z in each title;\n"
        "the same central grains at every load (the caption gives the region's real size).",
    ),
    "fig5": SceneFigure(
        _force_networks,
        (2,),
        ("summary", "compactions"),
        "2D force networks: one line per contact joining the two centres, width ∝ f/(p d), so a network that\n"
        "merely scales with the load looks the same; the same central region at every load.",
    ),
    "fig6": SceneFigure(
        _mean_force,
        (2, 3),
        ("summary",),
        "Mean contact force f̄ (lower) and Z f̄ (upper) against pressure, log–log, with the paper's Z f̄ = π d p\n"
        "and the grain-level balance Z f̄ = π d p / φ (measured φ); the measured constant is in the title.",
    ),
    "fig7": SceneFigure(_distribution, (3,), ("histograms", "fits", "summary", "paper"), _DISTRIBUTION_CAPTION),
    "fig8": SceneFigure(
        _slabs,
        (3,),
        ("summary", "compactions"),
        "3D packing (top row: slab cross-sections coloured by contact number) and force network (bottom row:\n"
        "contacts between slab grains projected on x–z, width ∝ f/(p d²)) in a central slab, one column per load.",
    ),
    "fig9": SceneFigure(
        _theta,
        (2, 3),
        ("summary",),
        "Mechanical temperature θ (Eqs. 12–16, reduced units) against pressure, log–log, from the fitted κ and the\n"
        "simulated f̄, with a guide of slope 2 (2D; 5/3 in 3D).",
    ),
}


def figure_number(name: str) -> str:
    """The ``fig`` wildcard of a figure's files: ``fig3`` -> ``3``.

    Parameters
    ----------
    name : str
        A key of :data:`FIGURES`.

    Returns
    -------
    str
        The name without its ``fig`` prefix.
    """
    return name.removeprefix("fig")


def figure_wildcard() -> str:
    """The regular expression of the ``fig`` wildcard: the number of any figure of the table.

    Returns
    -------
    str
        The numbers as alternatives, e.g. ``"3|4|5|6|7|8|9"``.
    """
    return "|".join(figure_number(name) for name in FIGURES)


def figure_spec(number: str) -> SceneFigure:
    """The row of the figure whose files are ``fig<number>.*``.

    Parameters
    ----------
    number : str
        The ``fig`` wildcard, e.g. ``"3"``.

    Returns
    -------
    SceneFigure
        Its row of :data:`FIGURES`.

    Raises
    ------
    ValueError
        If no figure has that number.
    """
    name = f"fig{number}"
    if name not in FIGURES:
        raise ValueError(f"no scene figure {name}: the figures are {', '.join(FIGURES)}")
    return FIGURES[name]


def _load_pictures(paths, settings: dict, pooled_max: float) -> list[dict]:
    """The compactions of the scene's first packing at the pictured pressures."""
    from pathlib import Path

    from mechtemp.analysis.figures import choose_picture_pressures
    from mechtemp.analysis.pictures import picture_arrays
    from mechtemp.core import io

    paths = sorted(paths)
    first = Path(paths[0]).parent.name
    ds = {}
    for p in paths:
        if Path(p).parent.name != first:
            continue
        d = io.read_netcdf(p, required_vars=("positions", "contact_force"))
        ds[float(d.attrs["pressure"])] = d
    out = []
    for p in choose_picture_pressures(list(ds), pooled_max, settings["n_pictures"]):
        c = picture_arrays(ds[p])
        c.update(pressure=p, pressure_over_E=float(ds[p].attrs["pressure_over_E"]), packing=first)
        out.append(c)
    return out


def load_figure_data(number: str, paths: dict, **description) -> FigureData:
    """Read the inputs of figure ``fig<number>`` and put them beside the scene's description.

    Parameters
    ----------
    number : str
        The ``fig`` wildcard, e.g. ``"3"``.
    paths : dict
        The path (``compactions``: the paths) of each input the figure's row names.
    **description
        The other fields of :class:`FigureData`: ``scene``, ``meta``, ``settings`` and,
        optionally, ``primary``, ``d_length_units``, ``prefactor_2d``.

    Returns
    -------
    FigureData
        The description with every input of the row read.

    Raises
    ------
    ValueError
        If the row names an input that is not one of :data:`INPUTS`.
    """
    import pandas as pd
    import yaml

    from mechtemp.core import io

    spec = figure_spec(number)
    data = {}
    for name in spec.inputs:
        path = paths[name]
        if name == "histograms":
            data[name] = io.read_netcdf(path, required_vars=("density",))
        elif name in ("fits", "summary"):
            data[name] = pd.read_csv(path)
        elif name == "paper":
            with open(path) as fh:
                data[name] = yaml.safe_load(fh)["simulation"][f"{description['meta']['dim']}d"]
        elif name == "compactions":
            data["pictures"] = _load_pictures(path, description["settings"], description["meta"]["pooled_max"])
        else:
            raise ValueError(f"figure fig{number} names the input {name!r}, which is not one of {INPUTS}")
    return FigureData(**description, **data)
