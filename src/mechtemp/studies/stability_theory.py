"""Stability cases of the theory and the analysis on degenerate input: the maxent solver at
extreme kappa, force histograms and kappa fits of empty, single-contact and all-equal data.
Each either works (finite numbers) or raises a clear error; each returns one row
(:mod:`mechtemp.studies.stability_rows`).  The bins come from the config's ``histogram``
block, the fits' bounds, weighting and nodes from ``fit``, the 3D solver's nodes from
``theory.n_quad_3d`` (through ``settings``, default the shipped config's).
"""

from __future__ import annotations

import math
import time

import numpy as np

from mechtemp.studies.stability_rows import new_row
from mechtemp.studies.stability_settings import Settings, settings_or_default

#: the degenerate force samples x = f / f-bar of :func:`case_histogram`
HISTOGRAM_DATA = {
    "empty bins": lambda: np.array([0.95, 1.0, 1.05]),
    "one contact": lambda: np.array([1.0]),
    "all forces equal": lambda: np.ones(1000),
    "no forces": lambda: np.zeros(0),
    "zero mean force (0/0)": lambda: np.full(5, np.nan),
}  # f-bar = 0
#: the samples for which a clear error is the right answer
HISTOGRAM_ERRORS = ("no forces", "zero mean force (0/0)")
#: the degenerate inputs of :func:`case_fit`
FIT_CASES = ("all forces equal", "one contact", "empty histogram", "mostly empty bins")


def case_maxent(kappa: float, dim: int, settings: Settings | None = None) -> dict:
    """:func:`mechtemp.theory.maxent.solve` at an extreme kappa: finite constants, normalisation
    and mean to 1e-10.

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature [-].
    dim : int
        Dimension, 2 or 3.
    settings : Settings, optional
        ``theory.n_quad_3d``.

    Returns
    -------
    dict
        The row; ``residual``: the larger of the normalisation and mean residuals.
    """
    from mechtemp.theory import maxent

    st = settings_or_default(settings)
    t0 = time.perf_counter()
    row = new_row(f"maxent kappa = {kappa:g}", dim, "theory", 0, None)
    try:
        s = maxent.solve(kappa, dim, n_quad=st.n_quad_3d)
    except Exception as exc:  # noqa: BLE001 - the row reports any failure
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", ok=False, wall_time=time.perf_counter() - t0)
        return row
    vals = [s.shift, s.log_A, s.S, s.U, s.variance, s.residual_norm, s.residual_mean]
    finite = all(math.isfinite(v) for v in vals)
    ok = finite and abs(s.residual_norm) < 1e-10 and abs(s.residual_mean) < 1e-10
    row.update(
        outcome="converged" if ok else "error: non-finite or unnormalised",
        ok=bool(ok),
        residual=max(abs(s.residual_norm), abs(s.residual_mean)),
        check=f"{s.shift_name} = {s.shift:.6g}, ln A = {s.log_A:.6g}, A out of range: {s.A_out_of_range}, "
        f"S = {s.S:.6g}, U = {s.U:.6g}, est. rel. error {s.rel_error:.1e}",
        wall_time=time.perf_counter() - t0,
    )
    return row


def case_histogram(name: str, settings: Settings | None = None) -> dict:
    """:func:`mechtemp.analysis.histogram.force_histogram` on degenerate data: empty bins, one
    contact, all forces equal (and the clear errors for no data / NaN).

    Parameters
    ----------
    name : str
        A key of :data:`HISTOGRAM_DATA`.
    settings : Settings, optional
        The bins (``histogram.x_max``, ``n_bins``).

    Returns
    -------
    dict
        The row; ``ok``: finite densities with every force in range, or the expected error.
    """
    from mechtemp.analysis.histogram import force_histogram

    st = settings_or_default(settings)
    t0 = time.perf_counter()
    data = HISTOGRAM_DATA[name]()
    row = new_row(f"histogram: {name}", 0, "theory", data.size, None)
    try:
        h = force_histogram(data, x_max=st.x_max, n_bins=st.n_bins)
    except ValueError as exc:
        row.update(outcome=f"error: {exc}", ok=name in HISTOGRAM_ERRORS, wall_time=time.perf_counter() - t0)
        return row
    finite = bool(np.all(np.isfinite(h.density)) and np.all(np.isfinite(h.density_error)))
    ok = finite and abs(h.in_range_fraction - 1) < 1e-12 and name not in HISTOGRAM_ERRORS
    row.update(
        outcome="ok" if finite else "error: non-finite density",
        ok=bool(ok),
        check=f"{int((h.counts == 0).sum())} of {h.counts.size} bins empty, densities finite: {finite}, "
        f"in-range fraction {h.in_range_fraction:.12g}",
        wall_time=time.perf_counter() - t0,
    )
    return row


def case_fit(name: str, dim: int = 2, settings: Settings | None = None) -> dict:
    """kappa fits (:mod:`mechtemp.analysis.fit`) on degenerate data: all forces equal and one
    contact (the MLE must go to the upper bound, flagged), an empty histogram (clear error),
    a histogram with all forces in one bin.

    Parameters
    ----------
    name : str
        One of :data:`FIT_CASES`.
    dim : int
        Dimension of the model, 2 or 3.
    settings : Settings, optional
        The bins (``histogram``), the bounds, weighting and nodes of the fits (``fit``).

    Returns
    -------
    dict
        The row; ``ok``: a finite kappa (flagged at the bound where it must be), or the expected error.

    Raises
    ------
    KeyError
        ``name`` is none of :data:`FIT_CASES`.
    """
    from mechtemp.analysis import fit

    st = settings_or_default(settings)
    t0 = time.perf_counter()
    row = new_row(f"kappa fit: {name}", dim, "theory", 0, None)
    edges = np.linspace(0, st.x_max, st.n_bins + 1)
    lsq = dict(weighting=st.weighting, bounds=st.kappa_bounds, n_gl=st.n_gl, n_quad=st.n_quad_3d)
    try:
        if name in ("all forces equal", "one contact"):
            x = np.ones(500) if name == "all forces equal" else np.array([1.0])
            r = fit.fit_mle(x, dim, bounds=st.kappa_bounds, n_quad=st.n_quad_3d)
            ok, chk = r.at_bound and math.isfinite(r.kappa), f"MLE kappa = {r.kappa:.4g}, at_bound = {r.at_bound}"
        elif name == "empty histogram":
            fit.fit_lsq(np.zeros(st.n_bins, dtype=int), edges, 0, dim, **lsq)
            ok, chk = False, "no error raised"
        elif name == "mostly empty bins":  # one non-empty bin cannot inform kappa: refused
            c, _ = np.histogram(np.full(50, 1.02), bins=edges)
            r = fit.fit_lsq(c, edges, 50, dim, **lsq)
            ok, chk = False, f"no error raised (LSQ kappa = {r.kappa:.4g})"
        else:
            raise KeyError(name)
        row.update(outcome="ok" if ok else "unexpected", ok=bool(ok), check=chk)
    except ValueError as exc:
        row.update(outcome=f"error: {exc}", ok=name in ("empty histogram", "mostly empty bins"))
    row["wall_time"] = time.perf_counter() - t0
    return row
