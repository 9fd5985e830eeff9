"""Numerical stability on stiff and extreme cases: each case must give a correct answer or a
clear error -- never a silent NaN/inf, never a hang.

Every case is a small function that builds one configuration, runs it and returns one row
(a dict, the columns of :data:`COLUMNS`, described in :mod:`mechtemp.studies.stability_rows`).
The cases, by module:

- :mod:`mechtemp.studies.stability_engine`: deposited packings at the paper's lowest and highest
  loads and beyond, N = 1, 2, 3 grains, 30 % initial overlaps, grains outside the box, FIRE's
  time step above its stability limit;
- :mod:`mechtemp.studies.stability_stiff`: a stiffness ratio of 1e6 in one packing, overlaps of
  1e-9 d far from the origin;
- :mod:`mechtemp.studies.stability_theory`: the maxent solver at extreme kappa, histograms and
  kappa fits of degenerate data.

:func:`cases` lists them with their parameters and :func:`run_all` runs them into one table
(``results/stability/cases.csv``, rule ``stability``).  Every parameter comes from the config
(:class:`Settings`, :meth:`Settings.from_config`): the engine's settings (``material``,
``pressure_unit_2d``, ``engine``, ``deposition``, ``theory.n_quad_3d``, ``histogram``, ``fit``),
the law, polydispersity and pressures of the scenes ``stability.packings`` names, and each
case's own parameters in the ``stability`` block.  The sizes of the deposited packings and
lattices are a ``scale``: ``"table"`` (``stability.table``) or a dict of :data:`SIZE_KEYS`, as
``tests/test_stability.py`` passes its small ones.
"""

from __future__ import annotations

import logging
import time

from mechtemp.dem import contact as C
from mechtemp.studies.stability_engine import (
    case_dt_safety,
    case_few_grains,
    case_grain_outside_box,
    case_initial_overlap,
    case_packing_load,
    case_single_grain,
    packing,
)
from mechtemp.studies.stability_rows import COLUMNS, enthalpy_trend, new_row, number
from mechtemp.studies.stability_settings import SIZE_KEYS, Settings, default_settings, settings_or_default
from mechtemp.studies.stability_stiff import case_precision_floor, case_stiffness_ratio
from mechtemp.studies.stability_theory import FIT_CASES, HISTOGRAM_DATA, case_fit, case_histogram, case_maxent

__all__ = [
    "COLUMNS",
    "SIZE_KEYS",
    "Settings",
    "default_settings",
    "enthalpy_trend",
    "packing",
    "cases",
    "run_all",
    "case_packing_load",
    "case_single_grain",
    "case_few_grains",
    "case_initial_overlap",
    "case_grain_outside_box",
    "case_dt_safety",
    "case_stiffness_ratio",
    "case_precision_floor",
    "case_maxent",
    "case_histogram",
    "case_fit",
]

log = logging.getLogger(__name__)


def sizes(scale, settings: Settings | None = None) -> dict:
    """The sizes of the deposited packings and lattices.

    Parameters
    ----------
    scale : "table" or dict
        ``"table"``: config ``stability.table``; or a dict with the keys of :data:`SIZE_KEYS`.
    settings : Settings, optional
        Default: the shipped config's.

    Returns
    -------
    dict
        The keys of :data:`SIZE_KEYS`.

    Raises
    ------
    KeyError
        ``scale`` lacks some of them (named).
    """
    S = dict(settings_or_default(settings).study["table"] if scale == "table" else scale)
    missing = [k for k in SIZE_KEYS if k not in S]
    if missing:
        raise KeyError(f"scale {scale!r} lacks {missing}")
    return S


def _packing_cases(S: dict, st: Settings) -> list:
    """(key, thunk) of the deposited packings: at each scene's lowest and highest pressure, 2D
    also below the lowest, both above the highest; 2D monodisperse and very polydisperse."""
    c = st.study["packings"]
    below, above = c["below_lowest"], c["above_highest"]
    out = []
    for dim in (2, 3):
        kw = dict(n=S[f"n{dim}d"], width=S[f"w{dim}d"], seed=c["seed"], max_iter=S["max_iter"], settings=st)
        p, unit, u = sorted(st.scene(dim)["pressures"]), ("units" if dim == 2 else "GPa"), st.unit(dim)
        loads = [(f"load lowest {dim}D", f"lowest load {number(p[0])} {unit}", p[0])]
        if dim == 2:
            loads.append(
                (
                    f"load lowest/{number(below)} {dim}D",
                    f"lowest load / {number(below)} ({number(p[0] / below)} {unit})",
                    p[0] / below,
                )
            )
        loads += [
            (f"load highest {dim}D", f"highest load {number(p[-1])} {unit}", p[-1]),
            (
                f"load {number(above)}x highest {dim}D",
                f"{number(above)} x highest load ({number(above * p[-1])} {unit})",
                above * p[-1],
            ),
        ]
        # q [paper units] x u [E per unit]: the pressure over E
        out += [
            (key, lambda name=name, d=dim, pE=q * u, kw=kw: case_packing_load(name, d, pE, **kw))
            for key, name, q in loads
        ]
    # the monodisperse and the very polydisperse 2D packing at a middle load
    kw = dict(n=S["n2d"], width=S["w2d"], seed=c["seed"], max_iter=S["max_iter"], settings=st)
    mid, poly = c["mid_pressure_2d"], c["high_polydispersity"]
    at, pE = f"({number(mid)} {'unit' if mid == 1 else 'units'})", mid * st.unit(2)
    out += [
        ("monodisperse 2D", lambda: case_packing_load(f"monodisperse 2D {at}", 2, pE, polydispersity=0.0, **kw)),
        (
            f"polydisperse {100 * poly:g}%",
            lambda: case_packing_load(f"polydispersity {100 * poly:g} % {at}", 2, pE, polydispersity=poly, **kw),
        ),
    ]
    return out


def cases(scale="table", settings: Settings | None = None) -> list:
    """Every case with its parameters.

    Parameters
    ----------
    scale : "table" or dict
        The sizes (:func:`sizes`): ``"table"`` for config ``stability.table``, or a dict with
        the keys of :data:`SIZE_KEYS`.
    settings : Settings, optional
        Default: the shipped config's.

    Returns
    -------
    list of (str, callable)
        (key, thunk): the thunk runs the case and returns its row.
    """
    st = settings_or_default(settings)
    S, c = sizes(scale, st), st.study
    kw = dict(settings=st)
    one, onto, few, ov, dt = (
        c["single_grain"],
        c["wall_onto_grain"],
        c["few_grains"],
        c["initial_overlap"],
        c["dt_safety"],
    )
    dt_kw = dict(n_grains=dt["n_grains"], pressure=dt["pressure"], max_iter=dt["max_iter"], **kw)
    slight, far, far_start = dt["slightly_above"], dt["far_above"], dt["far_dt_start"]
    out = _packing_cases(S, st) + [
        ("N=1", lambda: case_single_grain(**one, **kw)),
        ("N=1 3D", lambda: case_single_grain(dim=3, law=C.HERTZ3D, name="N=1 grain (hertz3d)", **one, **kw)),
    ]
    few_kw = dict(pressure=few["pressure"], max_iter=few["max_iter"], **kw)
    out += [(f"N={n}", (lambda n=n: case_few_grains(n, **few_kw))) for n in few["n_grains"]]
    out += [
        (f"overlap {100 * ov['overlap']:g}% 2D", lambda: case_initial_overlap(2, n_side=S["lattice"], **ov, **kw)),
        (
            f"overlap {100 * ov['overlap']:g}% 3D",
            lambda: case_initial_overlap(3, n_side=max(3, S["lattice"] - 2), **ov, **kw),
        ),
        ("grain outside", lambda: case_grain_outside_box(**kw)),
        (
            "wall onto grain",
            lambda: case_single_grain(name=f"wall pushed onto one grain (p = {onto['pressure']:g} E)", **onto, **kw),
        ),
        ("grain across wall", lambda: case_grain_outside_box(across=True, **kw)),
        (f"dt_safety {slight:g}", lambda: case_dt_safety(slight, **dt_kw)),
        (f"dt_safety {slight:g} mutated", lambda: case_dt_safety(slight, mutate=True, **dt_kw)),
        (f"dt_safety {far:g} mutated", lambda: case_dt_safety(far, mutate=True, **dt_kw)),
        (
            f"dt_safety {far:g} mutated dt_start {far_start:g}",
            lambda: case_dt_safety(far, mutate=True, dt_start=far_start, **dt_kw),
        ),
        ("stiffness ratio", lambda: case_stiffness_ratio(**c["stiffness_ratio"], **kw)),
        ("stiffness ratio jittered", lambda: case_stiffness_ratio(jitter_soft=True, **c["stiffness_ratio"], **kw)),
        ("precision floor", lambda: case_precision_floor(n=S["lattice"], **c["precision_floor"], **kw)),
    ]
    out += [
        (f"maxent {k:g} {d}D", (lambda k=k, d=d: case_maxent(k, d, **kw))) for d in (2, 3) for k in c["maxent_kappas"]
    ]
    out += [(f"histogram {h}", (lambda h=h: case_histogram(h, **kw))) for h in HISTOGRAM_DATA]
    out += [(f"fit {f}", (lambda f=f: case_fit(f, **kw))) for f in FIT_CASES]
    return out


def run_all(scale="table", only=None, *, config: dict | None = None, settings: Settings | None = None):
    """Every case at ``scale`` (see :func:`cases`) into one table.

    Parameters
    ----------
    scale : "table" or dict
        The sizes (:func:`sizes`).
    only : set of str, optional
        Run only the cases of these keys.
    config : dict, optional
        A config (e.g. the workflow's) whose :class:`Settings` to use when ``settings`` is None.
    settings : Settings, optional
        Default: from ``config``, else the shipped config/config.yaml.

    Returns
    -------
    pandas.DataFrame
        One row per case, :data:`COLUMNS` first (then the columns some cases add).  A case that
        raises anything unexpected becomes a row with ``outcome = "crash: ..."``, ``ok = False``
        (the table is always complete).
    """
    import pandas as pd

    if settings is None and config is not None:
        settings = Settings.from_config(config)
    rows = []
    for name, thunk in cases(scale, settings):
        if only is not None and name not in only:
            continue
        t0 = time.perf_counter()
        try:
            row = thunk()
        except Exception as exc:  # noqa: BLE001 - reported, not hidden
            row = new_row(
                name,
                0,
                "",
                0,
                None,
                outcome=f"crash: {type(exc).__name__}: {exc}",
                ok=False,
                wall_time=time.perf_counter() - t0,
            )
        log.info("%s: %s (%.1f s)", row["case"], row["outcome"], row["wall_time"] or 0.0)
        rows.append(row)
    df = pd.DataFrame(rows)
    extra = [c for c in df.columns if c not in COLUMNS]
    return df[COLUMNS + extra]
