r"""The kappa sensitivity budget: one unstated protocol choice varied at a time.

Around a base protocol per dimension (config ``sensitivity.systems``: the law, the grain-size
spread and the deposition overrides of a named scene, here ``paper2d`` and ``paper3d``, in a
container of its own size), each *factor* maps a *level* to a change of one choice:

- ``packing`` factors change the deposition (:class:`mechtemp.dem.deposition.PackingParams`):
  grain-size spread, system size N (container widths scaled as N^(1/D), same aspect),
  container aspect (widths times the level, same N), restitution, drag, gravity, the
  strain-free route (``quasistatic`` / ``dynamic``) and the boundary (``walls``: the paper's
  container, a deposition under gravity; ``periodic``: a periodic cell, a random gas jammed by the
  quasi-static route, :func:`mechtemp.dem.deposition.make_periodic_packing`).  New packings for
  every level but the base.
- ``compaction`` factors compact the base packings differently: the contact law of the
  compaction (``paper2d`` / ``linear2d``, ``paper3d`` / ``hertz3d``; the packing is the base one)
  and the route to the load (``fresh``: from the strain-free packing, the paper's protocol;
  ``unload``: the low load from the converged state at the highest load, the workflow's other
  protocol).
- ``analysis`` factors change only what is counted and how it is fitted, on the base
  compactions (no new packing or compaction): rattlers' contacts in / out, wall contacts in /
  out, all contacts or the bulk only, histogram bin width and range, LSQ weighting, LSQ fit
  range in x, the estimator (MLE / LSQ), and whether f-bar is taken over all contacts or over
  the load-bearing ones (non-rattlers).

Each (factor, level, load) is measured on ``n_packings`` independent packings (seeds
``first_seed + k``, the same seeds at every level, so differences are paired): Z (rattlers out),
f-bar / p, phi and kappa per packing, then the mean and a packing-to-packing t-interval
(:func:`t_interval`), and the paired difference to the factor's base level.  The ``boundary``
factor is not paired: a walled deposit and a jammed periodic gas of the same seed share nothing
but the seed, so its difference of means has the two-sample Welch t-interval
(:func:`welch_interval`; ``Factor.paired``, the row's ``interval`` column says which).  kappa is the MLE
(``fit.primary`` for the estimator factor) except for the histogram factors (bins, weighting, fit
range, f-bar), which are about the LSQ fit; both are reported on every row.

Every packing and compaction is cached as netCDF under ``cache`` keyed by a hash of everything it
depends on (its parameters and the engine's code version, :func:`mechtemp.core.provenance.code_hash`),
so any factor rerun alone reuses the base packings; two jobs that need the same file wait for
each other (a lock file beside it).

A system may be periodic (``sensitivity.systems.<dim>.boundary: periodic``): its base packings
are periodic cells sized by N and the budget measures the bulk; the factors that only a walled
deposit feels (aspect, restitution, drag, gravity, strain-free route, wall contacts, bulk region)
are refused for it at the door (:data:`WALLS_ONLY`).

What the engine cannot do yet is listed in :data:`UNAVAILABLE` and appears in the budget as a
row without numbers: diameter distributions other than uniform
(``mechtemp.dem.deposition.draw_radii``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from mechtemp.analysis import fit as F
from mechtemp.analysis.histogram import bin_edges, force_histogram
from mechtemp.config.sensitivity import SENSITIVITY_WALLS_ONLY, level_packing
from mechtemp.measure import box_volume, bulk_mask, coordination_summary, grain_volumes, mean_force, normalised_forces
from mechtemp.studies.sensitivity_cache import Cache, load_over_E, packing_params

log = logging.getLogger(__name__)

CI_LEVEL = 0.95


# ------------------------------------------------------------------ what a level changes
@dataclass(frozen=True)
class Choice:
    """What one level changes against the base protocol.

    Attributes
    ----------
    packing : dict
        :class:`~mechtemp.dem.deposition.PackingParams` overrides.
    law : str or None
        Contact law of the compaction (None: the system's).
    route : {"fresh", "unload"}
        Route to the load.
    rattlers : {"in", "out"}
        Rattlers' contacts in the histogram.
    walls : {"in", "out"}
        Grain-wall contacts in the histogram.
    region : {"all", "bulk"}
        All contacts, or both grains farther than 2 d from every wall.
    fbar : {"all", "load_bearing"}
        f-bar over all counted contacts, or over the non-rattlers' contacts.
    estimator : {"mle", "lsq"} or None
        The reported kappa (None: fit.primary).
    weighting : str or None
        LSQ weighting (None: fit.weighting).
    bin_width : float or None
        Histogram bin width in x (None: histogram.x_max / n_bins).
    x_max : float or None
        Histogram range [0, x_max] (None: histogram.x_max).
    fit_max : float or None
        LSQ on the bins below this x (None: every bin).
    """

    packing: dict = field(default_factory=dict)  # PackingParams overrides
    law: str | None = None  # contact law of the compaction (None: the system's)
    route: str = "fresh"  # fresh | unload
    rattlers: str = "in"  # rattlers' contacts in the histogram: in | out
    walls: str = "out"  # grain-wall contacts in the histogram: in | out
    region: str = "all"  # all | bulk (both grains farther than 2 d from every wall)
    fbar: str = "all"  # f-bar over all counted contacts | load_bearing (non-rattlers)
    estimator: str | None = None  # mle | lsq (None: fit.primary)
    weighting: str | None = None  # LSQ weighting (None: fit.weighting)
    bin_width: float | None = None  # histogram bin width (None: histogram.x_max / n_bins)
    x_max: float | None = None  # histogram range [0, x_max] (None: histogram.x_max)
    fit_max: float | None = None  # LSQ on the bins below this x (None: every bin)


@dataclass(frozen=True)
class Factor:
    """One protocol choice of the budget and how its levels change the base protocol.

    Attributes
    ----------
    name : str
        The factor's name (config ``sensitivity.factors``).
    kind : {"packing", "compaction", "analysis"}
        What a level changes: the deposition, the compaction, or only the counting and fit.
    what : str
        One line for the table and the docs.
    base : callable
        ``base(study) -> level`` of the base protocol.
    choice : callable
        ``choice(level, study) -> Choice``.
    paired : bool
        Whether a level's packings are paired by seed with the base level's (the difference's
        interval is then the t-interval of the per-seed differences); False: the two-sample
        Welch t-interval of the difference of means (:func:`welch_interval`).
    """

    name: str
    kind: str  # packing | compaction | analysis
    what: str  # one line for the table and the docs
    base: object  # callable(study) -> the base protocol's level
    choice: object  # callable(level, study) -> Choice
    paired: bool = True  # False: unpaired levels, Welch interval of the difference


def _packing_level(factor):
    """A packing factor's level as a Choice: the change :func:`mechtemp.config.sensitivity.level_packing`
    gives (the map the config check reads too)."""
    return lambda v, s: Choice(packing=level_packing(factor, v, s["system"], s["dim"]))


def _dep(key):
    return lambda s: s["deposition"][key]


FACTORS = {
    f.name: f
    for f in [
        Factor(
            "polydispersity",
            "packing",
            "half-width w of the uniform diameter distribution [1-w, 1+w]",
            lambda s: s["system"]["polydispersity"],
            _packing_level("polydispersity"),
        ),
        Factor(
            "n_grains",
            "packing",
            "system size N (container widths scaled as N^(1/D): same aspect)",
            lambda s: s["system"]["n_grains"],
            _packing_level("n_grains"),
        ),
        Factor(
            "aspect",
            "packing",
            "container widths times the level at the same N (height / level^(D-1))",
            lambda s: 1.0,
            _packing_level("aspect"),
        ),
        Factor(
            "restitution",
            "packing",
            "normal restitution coefficient of the deposition dashpot",
            _dep("restitution"),
            _packing_level("restitution"),
        ),
        Factor(
            "drag",
            "packing",
            "viscous drag rate of the deposition [1/tau]",
            _dep("drag"),
            _packing_level("drag"),
        ),
        Factor(
            "gravity",
            "packing",
            "gravity of the deposition [E / (rho d)]",
            _dep("gravity"),
            _packing_level("gravity"),
        ),
        Factor(
            "strain_free",
            "packing",
            "strain-free route: quasistatic (press, unload, dilate) or dynamic release",
            _dep("strain_free"),
            _packing_level("strain_free"),
        ),
        Factor(
            "boundary",
            "packing",
            "walls (the paper's container, deposited under gravity) or a periodic cell (a random gas jammed "
            "quasi-statically, no wall layer); unpaired",
            lambda s: s["system"].get("boundary", "walls"),
            _packing_level("boundary"),
            paired=False,
        ),
        Factor(
            "law",
            "compaction",
            "contact law of the compaction (base packings)",
            lambda s: s["system"]["law"],
            lambda v, s: Choice(law=str(v)),
        ),
        Factor(
            "route",
            "compaction",
            "route to the load: fresh from the strain-free packing, or unload from the highest load",
            lambda s: "fresh",
            lambda v, s: Choice(route=str(v)),
        ),
        Factor(
            "rattlers",
            "analysis",
            "rattlers' contacts in or out of P(f/fbar)",
            lambda s: "in",
            lambda v, s: Choice(rattlers=str(v)),
        ),
        Factor(
            "wall_contacts",
            "analysis",
            "grain-wall contacts in or out of P(f/fbar)",
            lambda s: "out",
            lambda v, s: Choice(walls=str(v)),
        ),
        Factor(
            "region",
            "analysis",
            "all contacts, or the bulk only (both grains > 2 d from every wall)",
            lambda s: "all",
            lambda v, s: Choice(region=str(v)),
        ),
        Factor(
            "bin_width",
            "analysis",
            "histogram bin width in x (LSQ)",
            lambda s: s["histogram"]["x_max"] / s["histogram"]["n_bins"],
            lambda v, s: Choice(bin_width=float(v), estimator="lsq"),
        ),
        Factor(
            "bin_range",
            "analysis",
            "histogram range [0, x_max] (LSQ)",
            lambda s: s["histogram"]["x_max"],
            lambda v, s: Choice(x_max=float(v), estimator="lsq"),
        ),
        Factor(
            "weighting",
            "analysis",
            "LSQ residual weights",
            lambda s: s["fit"]["weighting"],
            lambda v, s: Choice(weighting=str(v), estimator="lsq"),
        ),
        Factor(
            "fit_range",
            "analysis",
            "LSQ fit on the bins below x = level",
            lambda s: s["histogram"]["x_max"],
            lambda v, s: Choice(fit_max=float(v), estimator="lsq"),
        ),
        Factor(
            "estimator",
            "analysis",
            "MLE on the raw forces or LSQ on the histogram",
            lambda s: s["fit"]["primary"],
            lambda v, s: Choice(estimator=str(v)),
        ),
        Factor(
            "fbar",
            "analysis",
            "fbar over all contacts or over the load-bearing ones (LSQ: the mean of x is not 1)",
            lambda s: "all",
            lambda v, s: Choice(fbar=str(v), estimator="lsq"),
        ),
    ]
}

#: choices the budget asks for that the engine cannot make yet: (factor, level, why)
UNAVAILABLE = [
    (
        "diameter_shape",
        "gaussian / bimodal",
        "not available: mechtemp.dem.deposition.draw_radii draws uniform diameters only",
    ),
]


#: factors a periodic system cannot vary: only a walled deposit feels them (the door refuses them,
#: :mod:`mechtemp.config`)
WALLS_ONLY = SENSITIVITY_WALLS_ONLY

#: the note of an unpaired factor's rows
WELCH_NOTE = (
    "delta: two-sample Welch t-interval of the difference of means (not paired: the two boundaries "
    "cannot share seeds' packings)"
)


# ------------------------------------------------------------------ the study of one (dim, factor)
# deposition keys a system of ``sensitivity.systems`` may set for its base protocol, over its scene's
SYSTEM_DEPOSITION = ("top_cut", "strain_free")


def base_deposition(config: dict, sysd: dict) -> dict:
    """The base protocol's deposition block: the top level's, the scene's overrides, then the
    system's ``top_cut`` and ``strain_free`` where it sets them (:data:`SYSTEM_DEPOSITION`).

    Parameters
    ----------
    config : dict
        The validated workflow config.
    sysd : dict
        One entry of ``sensitivity.systems``.

    Returns
    -------
    dict
        Deposition key -> value.
    """
    scene = config["scenes"][sysd["scene"]]
    own = {k: sysd[k] for k in SYSTEM_DEPOSITION if k in sysd}
    return {**config["deposition"], **scene.get("deposition", {}), **own}


def study_config(config: dict, dim: int, factor: str) -> dict:
    """Everything one (dim, factor) job depends on, from the resolved config (a rule's params).

    Parameters
    ----------
    config : dict
        The resolved config.
    dim : int
        Dimension, 2 or 3.
    factor : str
        A name of :data:`FACTORS`.

    Returns
    -------
    dict
        dim, factor, levels, n_packings, loads (paper's pressure units), system, deposition,
        engine, material, pressure_unit_2d, histogram and fit settings.

    Raises
    ------
    ValueError
        If the config has no system for ``dim``, the factor is unknown, or it has no levels
        for ``dim``.
    """
    s = config["sensitivity"]
    key = f"{dim}d"
    if key not in s["systems"]:
        raise ValueError(f"sensitivity.systems has no {key} system (defined: {sorted(s['systems'])})")
    if factor not in FACTORS:
        raise ValueError(f"sensitivity factor {factor!r} is not one of {sorted(FACTORS)}")
    if key not in s["factors"].get(factor, {}):
        raise ValueError(f"sensitivity.factors.{factor} has no {key} levels")
    sysd = s["systems"][key]
    scene = config["scenes"][sysd["scene"]]
    system = {
        "scene": sysd["scene"],
        "law": scene["law"],
        "polydispersity": scene["polydispersity"],
        "n_grains": sysd["n_grains"],
        "width": list(sysd.get("width", [])),  # periodic: the walls level's container (if any)
        "first_seed": sysd["first_seed"],
        # periodic only (absent for walls: the walled jobs' params stay as they were)
        **({"boundary": sysd["boundary"]} if sysd.get("boundary", "walls") != "walls" else {}),
    }
    return {
        "dim": dim,
        "factor": factor,
        "levels": list(s["factors"][factor][key]),
        "n_packings": sysd.get("n_packings", s["n_packings"]),
        "loads": list(s["loads"]),
        "system": system,
        "deposition": base_deposition(config, sysd),
        "engine": {k: config["engine"][k] for k in ("tol_force", "tol_stress", "skin", "max_iter")},
        "material": {k: config["material"][k] for k in ("nu", "E_GPa")},
        "pressure_unit_2d": config["pressure_unit_2d"],
        "histogram": dict(config["histogram"]),
        "fit": {k: config["fit"][k] for k in ("weighting", "primary", "kappa_bounds", "n_gl")},
    }


# ------------------------------------------------------------------ measurements
def is_periodic(ds) -> bool:
    """Whether a packing or compaction dataset is a periodic cell (attribute ``boundary``).

    Parameters
    ----------
    ds : xarray.Dataset
        A packing or compaction.

    Returns
    -------
    bool
        True for ``boundary = "periodic"``; False for walls (or no attribute).
    """
    return str(ds.attrs.get("boundary", "walls")) == "periodic"


def _coordination(ds) -> dict:
    """:func:`coordination_summary` of a compaction, walls or periodic."""
    periodic = is_periodic(ds)
    return coordination_summary(
        ds["positions"].values,
        ds["radii"].values,
        ds["box_lo"].values,
        ds["box_hi"].values,
        ds["contact_i"].values,
        ds["contact_j"].values,
        wall_grain=None if periodic else ds["wall_grain"].values,
        periodic=periodic,
    )


def counted_forces(ds, dim: int, ch: Choice, coordination: dict | None = None):
    """(forces counted in P(f/fbar), fbar that normalises them) of one compaction under ``ch``
    (``coordination``: its :func:`coordination_summary`, if already computed).

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction.
    dim : int
        Dimension, 2 or 3.
    ch : Choice
        What is counted (rattlers, walls, region, fbar).
    coordination : dict, optional
        Its :func:`~mechtemp.measure.coordination_summary`.

    Returns
    -------
    forces : ndarray, shape (M,)
        The counted forces [E d (2D), E d^2 (3D)].
    fbar : float
        The mean force that normalises them, same units.
    """
    x = ds["positions"].values
    lo, hi = ds["box_lo"].values, ds["box_hi"].values
    ci, cj = ds["contact_i"].values, ds["contact_j"].values
    f = ds["contact_force"].values
    wg, wf = ds["wall_grain"].values, ds["wall_contact_force"].values
    periodic = is_periodic(ds)
    if coordination is None:
        coordination = _coordination(ds)
    rattler = coordination["rattlers"]
    keep = np.ones(len(f), bool)
    wkeep = np.full(len(wf), ch.walls == "in")
    if ch.rattlers == "out":
        keep &= ~(rattler[ci] | rattler[cj])
        wkeep &= ~rattler[wg]
    if ch.region == "bulk":
        bulk = bulk_mask(x, lo, hi, periodic=periodic)  # periodic: every grain
        keep &= bulk[ci] & bulk[cj]
        wkeep &= False  # a wall contact is never in the bulk
    forces = np.concatenate([f[keep], wf[wkeep]])
    if ch.fbar == "load_bearing":
        fbar = mean_force(f, mask=~(rattler[ci] | rattler[cj]))
    else:
        fbar = mean_force(forces)
    return forces, fbar


def fit_choice(x, dim: int, ch: Choice, study: dict) -> dict:
    """kappa by MLE (NaN when the mean of x is not 1) and by LSQ on the choice's histogram.

    Parameters
    ----------
    x : ndarray, shape (M,)
        Normalised forces f/f-bar.
    dim : int
        Dimension, 2 or 3.
    ch : Choice
        Histogram, weighting, fit range and estimator of the level.
    study : dict
        From :func:`study_config` (fit and histogram settings).

    Returns
    -------
    dict
        ``kappa`` (of the level's estimator), ``kappa_mle``, ``kappa_lsq`` (float) and
        ``estimator`` (str).
    """
    fc, hc = study["fit"], study["histogram"]
    bounds = tuple(fc["kappa_bounds"])
    x_max = ch.x_max or hc["x_max"]
    width = ch.bin_width or hc["x_max"] / hc["n_bins"]
    edges = bin_edges(x_max=x_max, n_bins=max(1, int(round(x_max / width))))
    h = force_histogram(x, edges)
    nb = len(h.counts)
    if ch.fit_max is not None:
        nb = int(np.sum(edges[1:] <= ch.fit_max * (1 + 1e-12)))
    lsq = F.fit_lsq(
        h.counts[:nb],
        edges[: nb + 1],
        h.n_total,
        dim,
        weighting=ch.weighting or fc["weighting"],
        bounds=bounds,
        n_gl=int(fc["n_gl"]),
    ).kappa
    mle = F.fit_mle(x, dim, bounds=bounds).kappa if abs(np.mean(x) - 1.0) <= 1e-6 else float("nan")
    estimator = ch.estimator or fc["primary"]
    return {"kappa": mle if estimator == "mle" else lsq, "kappa_mle": mle, "kappa_lsq": lsq, "estimator": estimator}


def measure_one(ds, dim: int, ch: Choice, study: dict) -> dict:
    """Z (rattlers out), fbar/p, phi and kappa of one compaction.

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction.
    dim : int
        Dimension, 2 or 3.
    ch : Choice
        The level's choice.
    study : dict
        From :func:`study_config`.

    Returns
    -------
    dict
        Z, fbar_over_p [d^(D-1)], phi, n_contacts, iterations, compaction_s [s], and the
        kappas of :func:`fit_choice`.
    """
    rad = ds["radii"].values
    lo, hi = ds["box_lo"].values, ds["box_hi"].values
    c = _coordination(ds)
    forces, fbar = counted_forces(ds, dim, ch, coordination=c)
    xn = normalised_forces(forces, fbar=fbar)
    out = {
        "Z": c["Z"],
        "fbar_over_p": mean_force(ds["contact_force"].values) / float(ds.attrs["pressure_over_E"]),
        "phi": float(grain_volumes(rad, dim).sum() / box_volume(lo, hi)),
        "n_contacts": int(len(forces)),
        "iterations": int(ds.attrs["iterations"]),
        "compaction_s": float(ds.attrs["wall_time"]),
    }
    out.update(fit_choice(xn, dim, ch, study))
    return out


def same_level(a, b) -> bool:
    """Levels compare as numbers where both are numbers (0.2 == 6 / 30), else as strings.

    Parameters
    ----------
    a, b : object
        Two levels.

    Returns
    -------
    bool
        Whether they are the same level.
    """
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=0.0)
    return str(a) == str(b)


def t_interval(values, level: float = CI_LEVEL):
    """(mean, lower, upper): Student-t interval of the mean over packings (NaN ends below 2 values).

    Parameters
    ----------
    values : array_like
        One value per packing (non-finite ones are left out).
    level : float
        Confidence level.

    Returns
    -------
    mean, lower, upper : float
        The mean and the interval's ends (all NaN without values).
    """
    from scipy import stats

    a = np.asarray(values, float)
    a = a[np.isfinite(a)]
    if len(a) == 0:
        return math.nan, math.nan, math.nan
    m = float(a.mean())
    if len(a) < 2:
        return m, math.nan, math.nan
    h = float(stats.t.ppf(0.5 + level / 2, len(a) - 1) * a.std(ddof=1) / math.sqrt(len(a)))
    return m, m - h, m + h


def welch_interval(values, reference, level: float = CI_LEVEL):
    """(difference, lower, upper): the two-sample Welch t-interval of mean(values) - mean(reference).

    For two independent samples (not paired): standard error sqrt(s_a^2 / n_a + s_b^2 / n_b),
    degrees of freedom by Welch-Satterthwaite, (s_a^2/n_a + s_b^2/n_b)^2 /
    ((s_a^2/n_a)^2 / (n_a - 1) + (s_b^2/n_b)^2 / (n_b - 1)).  NaN ends with fewer than 2 values
    in either sample, or when both samples have no spread.

    Parameters
    ----------
    values, reference : array_like
        One value per packing of each sample (non-finite ones are left out).
    level : float
        Confidence level.

    Returns
    -------
    difference, lower, upper : float
        mean(values) - mean(reference) and the interval's ends (all NaN if a sample is empty).
    """
    from scipy import stats

    a, b = (np.asarray(v, float) for v in (values, reference))
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) == 0 or len(b) == 0:
        return math.nan, math.nan, math.nan
    d = float(a.mean() - b.mean())
    if len(a) < 2 or len(b) < 2:
        return d, math.nan, math.nan
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se2 = va + vb
    if se2 == 0.0:
        return d, math.nan, math.nan
    df = se2**2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    h = float(stats.t.ppf(0.5 + level / 2, df) * math.sqrt(se2))
    return d, d - h, d + h


# ------------------------------------------------------------------ one factor
def run_factor(study: dict, cache_dir) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Rows (one per level x load, with means and packing-to-packing intervals) and the
    per-packing values of one (dim, factor) study (:func:`study_config`).

    Parameters
    ----------
    study : dict
        From :func:`study_config`.
    cache_dir : str or Path
        The packing and compaction cache (:class:`Cache`).

    Returns
    -------
    rows : pandas.DataFrame
        One row per level x load: means, t-intervals, difference to the base level (paired by
        seed, or Welch for an unpaired factor: column ``interval``), and what was computed.
    per : pandas.DataFrame
        One row per level x seed x load.
    """
    dim, name = study["dim"], study["factor"]
    fac = FACTORS[name]
    cache = Cache(cache_dir)
    base = fac.base(study)
    levels = [base if same_level(v, base) else v for v in study["levels"]]
    levels += [] if any(same_level(v, base) for v in levels) else [base]
    seeds = [study["system"]["first_seed"] + k for k in range(study["n_packings"])]
    from mechtemp.core.units import reduced_modulus

    Es = reduced_modulus(1.0, study["material"]["nu"])
    loads = sorted(study["loads"])
    per = []
    for level in levels:
        ch = fac.choice(level, study)
        law = ch.law or study["system"]["law"]
        for seed in seeds:
            pk, pk_key = cache.packing(packing_params(study, seed, ch.packing))
            states, higher = {}, None
            for load in sorted(loads, reverse=True):  # highest first: the unload route starts from it
                p_E, unit = load_over_E(study, load)
                start, start_key = pk, pk_key
                if ch.route == "unload" and higher is not None:  # the next higher load's converged state
                    start, start_key = states[higher]
                higher = load
                states[load] = cache.compaction(
                    start,
                    start_key,
                    law=law,
                    pressure_over_E=p_E,
                    pressure_paper=load,
                    pressure_unit=unit,
                    Es=Es,
                    engine=study["engine"],
                )
            for load in loads:
                m = measure_one(states[load][0], dim, ch, study)
                m.update(
                    {
                        "dim": dim,
                        "factor": name,
                        "level": level,
                        "is_base": level == base,
                        "seed": seed,
                        "load": load,
                        "packing_s": float(pk.attrs.get("wall_time", math.nan)),
                        "n_grains": int(pk["radii"].size),
                        "periodic": is_periodic(pk),
                    }
                )
                per.append(m)
    per = pd.DataFrame(per)
    rows = [_row(per, fac, level, load, base) for level in levels for load in loads]
    rows = pd.DataFrame(rows)
    rows["new_packings"], rows["new_compactions"] = cache.made["packing"], cache.made["compaction"]
    rows["new_packing_s"] = round(cache.seconds["packing"], 2)
    rows["new_compaction_s"] = round(cache.seconds["compaction"], 2)
    return rows, per


def _row(per, fac, level, load, base):
    sel = per[(per["level"] == level) & (per["load"] == load)].sort_values("seed")
    ref = per[(per["level"] == base) & (per["load"] == load)].sort_values("seed")
    row = {
        "dim": int(sel["dim"].iloc[0]),
        "factor": fac.name,
        "kind": fac.kind,
        "level": level,
        "is_base": level == base,
        "base_level": base,
        "load": load,
        "estimator": sel["estimator"].iloc[0],
        "n_packings": len(sel),
        "n_grains": int(sel["n_grains"].iloc[0]),
    }
    for q in ("kappa", "Z", "fbar_over_p", "phi"):
        m, lo, hi = t_interval(sel[q])
        row.update({q: m, f"{q}_lo": lo, f"{q}_hi": hi})
    row["kappa_sd"] = float(sel["kappa"].std(ddof=1)) if len(sel) > 1 else math.nan
    row["kappa_mle"], row["kappa_lsq"] = float(sel["kappa_mle"].mean()), float(sel["kappa_lsq"].mean())
    if fac.paired:
        pair = sel.merge(ref, on="seed", suffixes=("", "_ref"))
        d, dlo, dhi = t_interval(pair["kappa"] - pair["kappa_ref"])
    elif same_level(level, base):
        d, dlo, dhi = 0.0, 0.0, 0.0  # the base level against itself
    else:
        d, dlo, dhi = welch_interval(sel["kappa"], ref["kappa"])
    row.update(
        {
            "delta_kappa": d,
            "delta_kappa_lo": dlo,
            "delta_kappa_hi": dhi,
            "n_contacts": float(sel["n_contacts"].mean()),
            "iterations": float(sel["iterations"].mean()),
            "packing_s": float(sel["packing_s"].mean()),
            "compaction_s": float(sel["compaction_s"].mean()),
            "what": fac.what,
            "interval": "paired" if fac.paired else "welch",
            "boundary": "periodic" if sel["periodic"].all() else "walls" if not sel["periodic"].any() else "mixed",
            "note": "" if fac.paired else WELCH_NOTE,
        }
    )
    return row
