"""The row every stability case returns (:data:`COLUMNS`) and how a case makes one: relax a
problem (:func:`run_relax`), expect a refusal (:func:`run_refused`).

The columns: ``case, dim, law, N, pressure`` (p / E), ``outcome`` ("converged",
"converged; warning: ...", "not converged: <reason>", "error: <message>", "refused:
<message>"), ``ok`` (the case's check passed / the expected error came), ``iterations``,
``residual`` (max per-grain |F| / f-bar), ``stress_error`` (max |sigma_wall - p| / p),
``max_overlap_over_d`` and ``max_overlap_contact`` (largest overlap over the mean diameter, and
where), ``enthalpy_monotone`` and ``enthalpy_rises`` (the enthalpy sampled every few iterations:
FIRE is not monotone step by step -- it backtracks on uphill steps -- but on this sampling it
should not rise; ``rises`` = "k/n" sampled increases beyond round-off), ``check`` (the case's
own check against an analytic answer, one line), ``wall_time`` [s].
"""

from __future__ import annotations

import time

import numpy as np

from mechtemp.dem import contact as C
from mechtemp.dem.minimize import DivergenceError, Problem, relax
from mechtemp.studies.stability_settings import Settings

LAW_NAME = {v: k for k, v in C.LAWS.items()}

COLUMNS = [
    "case",
    "dim",
    "law",
    "N",
    "pressure",
    "outcome",
    "ok",
    "iterations",
    "residual",
    "stress_error",
    "max_overlap_over_d",
    "max_overlap_contact",
    "enthalpy_monotone",
    "enthalpy_rises",
    "check",
    "wall_time",
]


def new_row(case, dim, law, n, pressure, **kw) -> dict:
    """A row of :data:`COLUMNS`, None where not given.

    Parameters
    ----------
    case : str
        The case's name.
    dim : int
        Dimension (0: none).
    law : int or str
        Contact law id (written as its name) or a name.
    n : int
        Number of grains (or of data points).
    pressure : float or None
        Applied stress [E]; None: NaN (fixed walls, no load).
    **kw
        Further columns.

    Returns
    -------
    dict
    """
    row = {c: None for c in COLUMNS}
    row.update(
        case=case,
        dim=dim,
        law=LAW_NAME.get(law, law),
        N=int(n),
        pressure=float(pressure) if pressure is not None else float("nan"),
    )
    row.update(kw)
    return row


def enthalpy_trend(history: dict, rel_tol: float = 1e-12):
    """Does the sampled enthalpy of a FIRE history rise between samples?

    Parameters
    ----------
    history : dict
        A relax / compaction history; its ``"enthalpy"`` samples [E d^D].
    rel_tol : float
        A rise counts when above ``rel_tol`` x the largest |enthalpy| (round-off below).

    Returns
    -------
    monotone : bool
        No sample rises.
    rises : str
        ``"k/n"``: k of the n steps between samples rise.
    """
    H = np.asarray(history.get("enthalpy", []), dtype=float)
    if H.size < 2:
        return True, "0/0"
    rises = np.diff(H) > rel_tol * np.max(np.abs(H))
    return bool(not rises.any()), f"{int(rises.sum())}/{rises.size}"


def overlap_outcome(converged: bool, reason: str, max_overlap: float, where: str, overlap_warn: float) -> str:
    """The outcome text of a run.

    Parameters
    ----------
    converged : bool
        Whether FIRE converged.
    reason : str
        Why it stopped.
    max_overlap : float
        Largest overlap over the mean diameter [-].
    where : str
        Its contact (e.g. "grain 7 - wall y lo").
    overlap_warn : float
        The warning threshold [d].

    Returns
    -------
    str
        "converged", "converged; warning: overlap ... (where)" or "not converged: <reason>".
    """
    if not converged:
        return f"not converged: {reason}"
    if max_overlap > overlap_warn:
        return f"converged; warning: overlap {max_overlap:.3g} d > {overlap_warn:g} d ({where})"
    return "converged"


def run_relax(
    case: str,
    prob: Problem,
    *,
    max_iter: int,
    settings: Settings,
    tol_stress: float | None = None,
    params=None,
    q0=None,
):
    """:func:`mechtemp.dem.minimize.relax` one problem into a row.

    Parameters
    ----------
    case : str
        The row's name.
    prob : Problem
        What is minimised.
    max_iter : int
        FIRE iteration cap.
    settings : Settings
        The tolerances (``engine.tol_force`` / ``tol_stress``), the overlap warning and the
        enthalpy sampling (``stability.enthalpy_every``).
    tol_stress : float, optional
        In place of the engine's (e.g. 1 for fixed walls, where there is no wall stress).
    params : FireParams, optional
        FIRE parameters (default FIRE's).
    q0 : ndarray, optional
        Starting displacements.

    Returns
    -------
    row : dict
        The row; a DivergenceError or ValueError becomes its outcome.
    result : RelaxResult or None
        None where relax raised.
    """
    s = settings
    t0 = time.perf_counter()
    row = new_row(case, prob.dim, prob.law, prob.n, prob.pressure)
    try:
        res = relax(
            prob,
            tol_force=s.tol_force,
            tol_stress=s.tol_stress if tol_stress is None else tol_stress,
            max_iter=max_iter,
            params=params,
            q0=q0,
            log_every=0,
            history_every=s.study["enthalpy_every"],
            overlap_warn=s.overlap_warn,
        )
    except (DivergenceError, ValueError) as exc:
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", wall_time=time.perf_counter() - t0)
        return row, None
    ev, ov = res.evaluation, res.overlaps
    mono, rises = enthalpy_trend(res.history)
    row.update(
        outcome=overlap_outcome(
            res.converged, res.reason, ov["max_overlap_over_d"], ov["max_overlap_contact"], s.overlap_warn
        ),
        iterations=res.iterations,
        residual=ev.residual,
        stress_error=ev.stress_error,
        max_overlap_over_d=ov["max_overlap_over_d"],
        max_overlap_contact=ov["max_overlap_contact"],
        enthalpy_monotone=mono,
        enthalpy_rises=rises,
        wall_time=time.perf_counter() - t0,
    )
    return row, res


def run_refused(case, dim, law, n, pressure, build) -> dict:
    """Run ``build()`` expecting a refusal (ValueError).

    Parameters
    ----------
    case, dim, law, n, pressure
        The row's first columns (:func:`new_row`).
    build : callable
        Builds the input that must be refused.

    Returns
    -------
    dict
        The row; ``ok``: a ValueError came, its message in ``outcome``.
    """
    t0 = time.perf_counter()
    row = new_row(case, dim, law, n, pressure)
    try:
        build()
        row.update(outcome="accepted (no error)", ok=False)
    except ValueError as exc:
        row.update(outcome=f"refused: {type(exc).__name__}: {exc}", ok=True)
    row["wall_time"] = time.perf_counter() - t0
    return row


def number(x: float) -> str:
    """A pressure or ratio as the case names write it.

    Parameters
    ----------
    x : float

    Returns
    -------
    str
        E.g. 10, 30, 0.5, 1e-4, 2.5e-3, 1e6 (no padded exponent).
    """
    if 1e-2 <= abs(x) < 1e4:
        return f"{x:g}"
    mantissa, exponent = f"{x:e}".split("e")
    return f"{float(mantissa):g}e{int(exponent)}"
