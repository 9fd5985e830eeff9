r"""Fits of the inverse mechanical temperature kappa to simulated contact forces (Figs. 3, 7).

The model is the maximum-entropy distribution of :mod:`mechtemp.theory.maxent`, a one-parameter
family in kappa (f0 or lambda, and A, are tied to kappa by :math:`\int P = \int xP = 1`):

.. math::

    \text{2D, Eq. (8): } P(x) = A e^{-\kappa (x - f_0)^2},\qquad
    \text{3D, Eq. (11): } P(x) = A e^{-\kappa (x^{5/3} - \lambda x)},\qquad x = f/\bar f .

Two estimators, both searched in :math:`\ln\kappa` inside ``bounds`` (every kappa visited is
solved once and cached by :func:`mechtemp.theory.maxent.solve`):

*Least squares on the histogram* (:func:`fit_lsq`, the paper's way: "fitted by Eq. (8) with
kappa = 0.2"), by bounded scalar minimisation (Brent,
``scipy.optimize.minimize_scalar(method="bounded")``, 1e-7 in ln kappa).  The model is averaged
over each bin (Gauss-Legendre, ``n_gl`` nodes per bin) and compared with the normalised
histogram ``counts / (n_total * width)``.  ``weighting``:

- ``"poisson"`` (default) -- residuals divided by the Poisson error of the observed density,
  ``sqrt(count) / (n_total * width)`` (Neyman's chi^2); empty bins carry no error estimate and
  are left out;
- ``"pearson"`` -- divided by the Poisson error of the *model*'s expected count (Pearson's
  chi^2; empty bins included);
- ``"none"`` -- unweighted residuals of the density (dominated by the peak);
- ``"log"`` -- unweighted residuals of ln(density) over the non-empty bins (what fitting by
  eye on the paper's log axis weighs; every decade counts the same).

*Maximum likelihood on the raw forces* (:func:`fit_mle`).  The log-likelihood depends on the
data only through ``n``, :math:`\sum x` and :math:`\sum T(x)`, :math:`T = x^2` (2D) or
:math:`x^{5/3}` (3D).  Because the model's mean is exactly 1 for every kappa and the sample
mean of x = f/f-bar is exactly 1, the score is

.. math::  \frac{d\ell}{d\kappa} = n\,[\,U(\kappa) - \overline{T}\,],\qquad
           U(\kappa) = \int_0^\infty T(x) P(x)\,dx

(U is the energy column of Tables I-II), so the MLE is the kappa whose model energy equals the
sample's mean energy; U falls monotonically from its exponential value (2, resp.
Gamma(8/3) = 1.5046) at kappa -> 0 to 1 at kappa -> infinity, so the likelihood is unimodal
and the MLE is unique.  :func:`fit_mle` therefore finds it as the root of the monotone
:math:`g(\ln\kappa) = U(\kappa) - \overline{T}` (``scipy.optimize.brentq``, 1e-12 in ln kappa),
with the bracket ``bounds`` checked first: U must fall across it (else a clear error).  If
:math:`\overline T` lies outside [U(kappa_hi), U(kappa_lo)] the likelihood is monotone on the
whole interval and its maximum is the end (``at_bound``): a sample at or above the exponential
value (broader than e^{-x}) has its MLE on the lower bound, one of equal forces on the upper.

Confidence intervals (:func:`fit_kappa`): percentile bootstrap over contacts,
``scipy.stats.bootstrap(method="percentile")`` with one sample per force set (packing x
pressure), which it resamples separately with replacement.  Each replicate renormalises every
resampled set by its own mean force (so that it again has mean x = 1, as the data do), pools
and refits; the same replicates serve both estimators.  Percentile, not BCa: BCa's acceleration
comes from a jackknife, one extra fit of both estimators per contact (1e4-1e5 per pool, against
``n_boot`` = 200 replicates); the percentile interval needs none, and like BCa it is invariant
under monotone reparametrisation (the same interval for kappa and ln kappa).
Contacts of one packing are not independent (force chains), so this interval measures the
sampling noise of the estimator on this many contacts, not the packing-to-packing spread:
compare with the per-packing fits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar
from scipy.stats import bootstrap

from mechtemp.theory import maxent

__all__ = [
    "KappaFit",
    "energy_statistic",
    "sufficient_statistics",
    "neg_log_likelihood",
    "score_root",
    "fit_mle",
    "bin_model",
    "lsq_objective",
    "fit_lsq",
    "pool_normalised",
    "bootstrap_kappa",
    "fit_kappa",
    "sample_model",
    "WEIGHTINGS",
    "MIN_LSQ_BINS",
    "MIN_FIT_RANGE",
    "min_boot",
]

WEIGHTINGS = ("poisson", "pearson", "none", "log")
#: default search interval of kappa (inside the solver's tested range 1e-4 .. 1e4)
KAPPA_BOUNDS = (1e-3, 1e3)
_XATOL = 1e-7  # in ln(kappa), bounded minimisation (LSQ)
_ROOT_XTOL = 1e-12  # in ln(kappa), brentq on the likelihood equation (MLE)
_AT_BOUND = 1e-4  # an estimate this close to an end of the bounds (in ln kappa) is flagged at_bound
#: fewest bins a least-squares fit of the one parameter kappa uses (the normalisation ties one)
MIN_LSQ_BINS = 4
#: shortest fitted range of x = f / f-bar: the bins must reach twice the mean force to see the
#: decay that kappa sets (a range below it holds the peak only)
MIN_FIT_RANGE = 2.0
#: resamples drawn per batch by scipy.stats.bootstrap (memory ~ batch x contacts; part of the
#: random stream: changing it changes the replicates drawn from a seed)
BOOT_BATCH = 16


@dataclass(frozen=True)
class KappaFit:
    """One kappa estimate.

    The interval fields are set by :func:`fit_kappa` (NaN, and ``boot`` empty, before).

    Attributes
    ----------
    kappa : float
        The estimate (dimensionless).
    method : str
        "mle" or "lsq:<weighting>".
    dim : int
        2 or 3.
    n : int
        Number of forces (MLE) or of bins used (LSQ).
    objective : float
        -ln L / n (MLE) or the sum of squared (weighted) residuals (LSQ) at the estimate.
    at_bound : bool
        True if the estimate lies on an end of ``bounds`` (the data prefer a kappa outside it).
    n_eval : int
        Objective evaluations (MLE: of U(kappa)).
    bounds : tuple of float
        The search interval (kappa_lo, kappa_hi).
    kappa_lo, kappa_hi : float
        Bootstrap percentile interval at ``ci_level``.
    kappa_se : float
        Bootstrap standard deviation of ln kappa, times kappa.
    ci_level : float
        Confidence level of the interval.
    boot : ndarray, shape (n_boot,)
        The replicate estimates.
    """

    kappa: float
    method: str
    dim: int
    n: int
    objective: float
    at_bound: bool
    n_eval: int
    bounds: tuple = KAPPA_BOUNDS
    kappa_lo: float = float("nan")
    kappa_hi: float = float("nan")
    kappa_se: float = float("nan")
    ci_level: float = float("nan")
    boot: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def covers(self, kappa: float) -> bool:
        """True if ``kappa`` lies inside the bootstrap interval.

        Parameters
        ----------
        kappa : float
            The value to test (e.g. the kappa that generated synthetic data).

        Returns
        -------
        bool
            ``kappa_lo <= kappa <= kappa_hi`` (False while the interval is NaN).
        """
        return bool(self.kappa_lo <= kappa <= self.kappa_hi)


def _check_dim(dim):
    if isinstance(dim, bool) or dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")


def _check_bounds(bounds):
    """``bounds``: two finite positive numbers, increasing (else ValueError naming bounds)."""
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be a pair (kappa_lo, kappa_hi) of numbers, got {bounds!r}") from None
    if not (0.0 < lo < hi < math.inf):
        raise ValueError(f"bounds must be finite, positive and increasing (kappa_lo < kappa_hi), got {bounds!r}")
    return lo, hi


def _check_int(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")


def min_boot(ci_level: float) -> int:
    """Fewest bootstrap replicates a percentile interval at ``ci_level`` needs: one replicate
    beyond each end, n_boot (1 - ci_level) / 2 >= 1.

    Parameters
    ----------
    ci_level : float
        Confidence level, in (0, 1).

    Returns
    -------
    int
        ceil(2 / (1 - ci_level)) (40 at 0.95).

    Raises
    ------
    ValueError
        If ``ci_level`` is not in (0, 1).
    """
    if isinstance(ci_level, bool) or not (isinstance(ci_level, (int, float)) and 0.0 < ci_level < 1.0):
        raise ValueError(f"ci_level must lie in (0, 1), got {ci_level!r}")
    return math.ceil(2.0 / (1.0 - ci_level) - 1e-9)


def energy_statistic(x, dim: int) -> np.ndarray:
    """T(x) = x^2 (2D) or x^(5/3) (3D): the small-force work W(f) / W-unit of Eqs. (7), (10).

    Parameters
    ----------
    x : array_like
        Normalised forces x = f/f-bar.
    dim : int
        Dimension, 2 or 3.

    Returns
    -------
    ndarray, shape of ``x``
        T(x), dimensionless.

    Raises
    ------
    ValueError
        If ``dim`` is neither 2 nor 3.
    """
    _check_dim(dim)
    x = np.asarray(x, dtype=float)
    return x * x if dim == 2 else np.cbrt(x) ** 5


def sufficient_statistics(x, dim: int):
    """(n, sum x, sum T(x)) of normalised forces x ((M,) >= 0).

    Parameters
    ----------
    x : array_like, shape (M,)
        Normalised forces x = f/f-bar, finite and >= 0.
    dim : int
        Dimension, 2 or 3 (sets T).

    Returns
    -------
    n : int
        Number of forces M.
    sum_x, sum_T : float
        Sums of x and of T(x) (:func:`energy_statistic`).

    Raises
    ------
    ValueError
        If ``x`` is empty, negative or not finite, or ``dim`` is neither 2 nor 3.
    """
    x = np.asarray(x, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("no forces to fit")
    if np.any(x < 0) or not np.all(np.isfinite(x)):
        raise ValueError("normalised forces must be finite and >= 0")
    return x.size, float(x.sum()), float(energy_statistic(x, dim).sum())


def neg_log_likelihood(kappa: float, stats, dim: int, n_quad: int | None = None) -> float:
    """-ln L / n of Eq. (8) / (11) for sufficient statistics ``stats`` = (n, sum x, sum T).

    2D uses ln P = ln P(0) - kappa x (x - 2 f0) (no cancellation of ln A against kappa f0^2
    at small kappa); 3D ln P = ln A - kappa (x^(5/3) - lambda x).

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature, > 0.
    stats : tuple
        (n, sum x, sum T) of :func:`sufficient_statistics`.
    dim : int
        Dimension, 2 or 3.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    float
        The negative log-likelihood per force.
    """
    n, s1, sT = stats
    sol = maxent.solve(kappa, dim, n_quad)
    if dim == 2:
        ll = n * sol.log_p0 - sol.kappa * (sT - 2.0 * sol.shift * s1)
    else:
        ll = n * sol.log_A - sol.kappa * (sT - sol.shift * s1)
    return -ll / n


def _minimise_log_kappa(obj, bounds):
    lo, hi = (math.log(b) for b in _check_bounds(bounds))
    res = minimize_scalar(
        lambda u: obj(math.exp(u)), bounds=(lo, hi), method="bounded", options={"xatol": _XATOL, "maxiter": 500}
    )
    u = float(res.x)
    at_bound = (u - lo) < _AT_BOUND or (hi - u) < _AT_BOUND
    return math.exp(u), float(res.fun), at_bound, int(res.nfev)


def score_root(mean_T: float, dim: int, bounds=KAPPA_BOUNDS, n_quad: int | None = None):
    """The MLE as the root of g(u) = U(e^u) - mean_T, u = ln kappa, in ``bounds``.

    Returns (kappa, at_bound, n_eval).  The bracket is checked first: g must be finite at both
    ends and fall across them (U decreases with kappa), else ``ValueError``.  mean_T outside
    [U(kappa_hi), U(kappa_lo)]: no root inside, the likelihood is monotone on the interval and
    the estimate is the end it rises towards (``at_bound`` True).

    Parameters
    ----------
    mean_T : float
        Sample mean of T(x) (:func:`energy_statistic`).
    dim : int
        Dimension, 2 or 3.
    bounds : tuple of float
        Search interval (kappa_lo, kappa_hi), increasing and positive.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    kappa : float
        The maximum-likelihood kappa.
    at_bound : bool
        Whether it lies on (within 1e-4 in ln kappa of) an end of ``bounds``.
    n_eval : int
        Evaluations of U(kappa).

    Raises
    ------
    ValueError
        If ``dim`` is not 2 or 3, ``bounds`` are not finite, increasing and positive,
        ``mean_T`` is not finite, or U(kappa)
        is not finite or does not fall across ``bounds``.
    RuntimeError
        If the bracketed root search does not converge.
    """
    _check_dim(dim)
    lo, hi = (math.log(b) for b in _check_bounds(bounds))
    if not math.isfinite(mean_T):
        raise ValueError(f"mean energy statistic must be finite, got {mean_T}")

    def g(u):
        return maxent.solve(math.exp(u), dim, n_quad).U - mean_T

    g_lo, g_hi = g(lo), g(hi)
    if not (math.isfinite(g_lo) and math.isfinite(g_hi)):
        raise ValueError(
            f"cannot bracket the MLE: U(kappa) - mean T is {g_lo} at kappa = {bounds[0]:g} and "
            f"{g_hi} at kappa = {bounds[1]:g} (not finite)"
        )
    if g_lo < g_hi:
        raise ValueError(
            f"cannot bracket the MLE: U(kappa) rises from {g_lo + mean_T:.12g} at kappa = "
            f"{bounds[0]:g} to {g_hi + mean_T:.12g} at kappa = {bounds[1]:g}, but the model "
            f"energy falls monotonically with kappa (maxent solver outside its range?)"
        )
    if g_lo <= 0.0:  # mean T >= U(kappa_lo): data as broad as the model at the lower bound, or broader
        return math.exp(lo), True, 2
    if g_hi >= 0.0:  # mean T <= U(kappa_hi): narrower than the model at the upper bound
        return math.exp(hi), True, 2
    u, r = brentq(g, lo, hi, xtol=_ROOT_XTOL, rtol=4 * np.finfo(float).eps, maxiter=200, full_output=True)
    if not r.converged:  # pragma: no cover - brentq on a bracketed continuous function converges
        raise RuntimeError(f"brentq did not converge: {r.flag}")
    at_bound = (u - lo) < _AT_BOUND or (hi - u) < _AT_BOUND
    return math.exp(u), at_bound, int(r.function_calls) + 2


def fit_mle(x, dim: int, *, bounds=KAPPA_BOUNDS, n_quad: int | None = None, stats=None) -> KappaFit:
    """Maximum-likelihood kappa of Eq. (8) (dim=2) / Eq. (11) (dim=3) for normalised forces x.

    x : (M,) normalised forces f/f-bar (mean 1; see module docstring).  ``stats`` may be given
    instead of x (from :func:`sufficient_statistics`).  The estimate is the root of the
    likelihood equation U(kappa) = mean T(x) (:func:`score_root`); ``objective`` is -ln L / n there.
    A sample whose mean is not 1 (to 1e-6) is refused: the likelihood equation is U = mean T only
    for mean x = 1 (normalise by the sample's own mean, :func:`pool_normalised`).

    Parameters
    ----------
    x : array_like, shape (M,)
        Normalised forces f/f-bar (ignored when ``stats`` is given).
    dim : int
        Dimension, 2 or 3.
    bounds : tuple of float
        Search interval of kappa.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.
    stats : tuple, optional
        (n, sum x, sum T) of :func:`sufficient_statistics`, instead of ``x``.

    Returns
    -------
    KappaFit
        The estimate, method "mle", without an interval.

    Raises
    ------
    ValueError
        If ``dim`` or ``bounds`` is invalid (two finite positive increasing numbers), the
        sample's mean is not 1, the forces are invalid, or the MLE cannot be bracketed (see
        :func:`score_root`).
    """
    _check_dim(dim)
    _check_bounds(bounds)
    stats = sufficient_statistics(x, dim) if stats is None else stats
    n, s1, sT = stats
    if not abs(s1 / n - 1.0) <= 1e-6:
        raise ValueError(
            f"normalised forces must have mean 1 (x = f / f-bar of the same forces), got mean {s1 / n:.9g}"
        )
    k, at_b, nev = score_root(sT / n, dim, bounds, n_quad)
    return KappaFit(
        kappa=k,
        method="mle",
        dim=dim,
        n=int(n),
        objective=neg_log_likelihood(k, stats, dim, n_quad),
        at_bound=at_b,
        n_eval=nev,
        bounds=tuple(bounds),
    )


def _gl_nodes(edges, n_gl):
    u, w = np.polynomial.legendre.leggauss(n_gl)
    lo, hi = edges[:-1, None], edges[1:, None]
    half = 0.5 * (hi - lo)
    return lo + half * (u + 1.0), 0.5 * w[None, :]  # nodes (nb, n_gl); weights of the bin mean


def bin_model(edges, kappa: float, dim: int, *, n_gl: int = 8, n_quad: int | None = None) -> np.ndarray:
    """Bin-averaged model density (1/w_b) int_bin P(x) dx on each bin: (n_bins,).

    ``n_gl`` Gauss-Legendre nodes per bin (8: exact to < 1e-9 relative for bins of width 0.2
    at kappa <= 10 in 2D; the 3D first bin, where x^(5/3) is not smooth at 0, to ~1e-5).

    Parameters
    ----------
    edges : array_like, shape (n_bins + 1,)
        Bin edges of x = f/f-bar.
    kappa : float
        Inverse mechanical temperature, > 0.
    dim : int
        Dimension, 2 or 3.
    n_gl : int
        Gauss-Legendre nodes per bin.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    ndarray, shape (n_bins,)
        The model's mean density on each bin.
    """
    e = np.asarray(edges, dtype=float)
    xs, w = _gl_nodes(e, n_gl)
    return (maxent.pdf(xs, kappa, dim, n_quad) * w).sum(axis=1)


def lsq_objective(kappa, counts, edges, n_total, dim, *, weighting="poisson", n_gl=8, n_quad=None) -> float:
    """Sum of squared residuals of the normalised histogram against :func:`bin_model`.

    counts : (n_bins,) int; edges : (n_bins + 1,); n_total : all forces (including those outside
    the bins, so that the density estimates P on each bin).  ``weighting`` see module docstring.

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature, > 0.
    counts : array_like of int, shape (n_bins,)
        Histogram counts.
    edges : array_like, shape (n_bins + 1,)
        Bin edges of x = f/f-bar.
    n_total : int
        All forces, including those outside the bins.
    dim : int
        Dimension, 2 or 3.
    weighting : {"poisson", "pearson", "none", "log"}
        Residual weights (module docstring).
    n_gl : int
        Gauss-Legendre nodes per bin of :func:`bin_model`.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    float
        The sum of squared residuals.

    Raises
    ------
    ValueError
        If ``weighting`` is unknown.
    """
    counts = np.asarray(counts, dtype=float)
    width = np.diff(np.asarray(edges, dtype=float))
    dens = counts / (n_total * width)
    model = bin_model(edges, kappa, dim, n_gl=n_gl, n_quad=n_quad)
    if weighting == "poisson":
        ok = counts > 0
        r = (dens[ok] - model[ok]) / (np.sqrt(counts[ok]) / (n_total * width[ok]))
    elif weighting == "pearson":
        expected = np.maximum(model * n_total * width, 1e-300)
        r = (counts - expected) / np.sqrt(expected)
    elif weighting == "none":
        r = dens - model
    elif weighting == "log":
        ok = counts > 0
        r = np.log(dens[ok]) - np.log(np.maximum(model[ok], 1e-300))
    else:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    return float(r @ r)


def fit_lsq(
    counts,
    edges,
    n_total,
    dim: int,
    *,
    weighting: str = "poisson",
    bounds=KAPPA_BOUNDS,
    n_gl: int = 8,
    n_quad: int | None = None,
) -> KappaFit:
    """Least-squares kappa of the normalised histogram (the paper's fits of Figs. 3 and 7).

    Parameters
    ----------
    counts : array_like of int, shape (n_bins,)
        Histogram counts.
    edges : array_like, shape (n_bins + 1,)
        Bin edges of x = f/f-bar.
    n_total : int
        All forces, including those outside the bins.
    dim : int
        Dimension, 2 or 3.
    weighting : {"poisson", "pearson", "none", "log"}
        Residual weights (module docstring).
    bounds : tuple of float
        Search interval of kappa.
    n_gl : int
        Gauss-Legendre nodes per bin.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    KappaFit
        The estimate, method "lsq:<weighting>", without an interval.

    Raises
    ------
    ValueError
        If ``dim``, ``weighting``, ``bounds`` or ``n_gl`` is invalid; ``counts`` are not whole
        numbers >= 0, ``edges`` not len(counts) + 1 increasing values >= 0, ``n_total`` below
        the counts' sum; the histogram is empty, or fewer than :data:`MIN_LSQ_BINS` bins enter
        the fit (such a fit cannot inform kappa).
    TypeError
        If ``n_gl`` is not an integer.
    """
    _check_dim(dim)
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    _check_bounds(bounds)
    _check_int("n_gl", n_gl, 1)
    counts = np.asarray(counts)
    e = np.asarray(edges, dtype=float)
    if counts.ndim != 1 or not np.issubdtype(counts.dtype, np.number) or np.issubdtype(counts.dtype, np.bool_):
        raise ValueError(f"counts must be a 1-D array of bin counts, got shape {counts.shape} ({counts.dtype})")
    if not (np.all(np.isfinite(counts)) and np.all(counts >= 0) and np.all(counts == np.round(counts))):
        raise ValueError("counts must be finite whole numbers >= 0 (bin counts)")
    if e.shape != (counts.size + 1,):
        raise ValueError(f"edges must have len(counts) + 1 = {counts.size + 1} entries, got shape {e.shape}")
    if not (np.all(np.isfinite(e)) and e[0] >= 0 and np.all(np.diff(e) > 0)):
        raise ValueError(f"edges must be finite, >= 0 and strictly increasing, got {e!r}")
    if isinstance(n_total, bool) or not (np.isfinite(n_total) and n_total >= counts.sum() and n_total > 0):
        raise ValueError(
            f"n_total must be the number of all forces, >= sum(counts) = {counts.sum():g} and > 0, got {n_total!r}"
        )
    if counts.sum() == 0:
        raise ValueError("empty histogram")
    n_fit = int(np.sum(counts > 0)) if weighting in ("poisson", "log") else int(counts.size)
    if n_fit < MIN_LSQ_BINS:
        raise ValueError(
            f"counts: only {n_fit} bin(s) enter the fit ({'non-empty ' if weighting in ('poisson', 'log') else ''}"
            f"bins of {counts.size}); a least-squares kappa needs at least {MIN_LSQ_BINS}: use more, narrower bins "
            f"or a wider range"
        )
    k, f, at_b, nev = _minimise_log_kappa(
        lambda k: lsq_objective(k, counts, edges, n_total, dim, weighting=weighting, n_gl=n_gl, n_quad=n_quad), bounds
    )
    n_used = int(np.sum(counts > 0)) if weighting in ("poisson", "log") else int(counts.size)
    return KappaFit(
        kappa=k,
        method=f"lsq:{weighting}",
        dim=dim,
        n=n_used,
        objective=f,
        at_bound=at_b,
        n_eval=nev,
        bounds=tuple(bounds),
    )


# --------------------------------------------------------------------------- pooling, bootstrap
def pool_normalised(force_sets: Sequence) -> np.ndarray:
    """Concatenate force sets, each divided by its own mean (as :func:`mechtemp.analysis.histogram.pool_packings`).

    Parameters
    ----------
    force_sets : sequence of array_like
        Raw contact forces (any units), one array per set.

    Returns
    -------
    ndarray, shape (sum of the set sizes,)
        Normalised forces x, each set of mean 1.

    Raises
    ------
    ValueError
        If a set is empty or its mean is not positive.
    """
    out = []
    for f in force_sets:
        f = np.asarray(f, dtype=float).ravel()
        if f.size == 0 or not f.mean() > 0:
            raise ValueError("every force set needs at least one positive force")
        out.append(f / f.mean())
    return np.concatenate(out)


def _boot_statistic(sets, estimator):
    """The vectorised statistic handed to ``scipy.stats.bootstrap``: one resample of every set
    with two or more contacts (shape (batch, n_k)); sets of one contact enter unchanged (a
    resample of one element is itself; scipy needs two or more per sample).  Each replicate is
    pooled with every set divided by its own mean, and ``estimator`` applied: (..., batch)."""
    varying = [k for k, f in enumerate(sets) if f.size > 1]

    def statistic(*samples, axis=-1):
        out = []
        for b in range(samples[0].shape[0]):
            rs = list(sets)
            for k, smp in zip(varying, samples):
                rs[k] = smp[b]
            out.append(estimator(pool_normalised(rs)))
        return np.asarray(out, dtype=float).T

    return varying, statistic


def _bootstrap(force_sets, estimator, n_boot, seed, ci_level):
    """``scipy.stats.bootstrap`` (percentile) of ``estimator`` over the contacts of each set.

    Returns (replicates (..., n_boot), lo, hi); estimator may return a scalar or a vector."""
    sets = [np.asarray(f, dtype=float).ravel() for f in force_sets]
    n_boot = int(n_boot)
    if n_boot <= 0:
        return None, np.nan, np.nan
    varying, statistic = _boot_statistic(sets, estimator)
    if not varying:  # every set a single contact: each replicate is the data itself
        one = np.asarray(estimator(pool_normalised(sets)), dtype=float)
        reps = np.repeat(one[..., None], n_boot, axis=-1)
        return reps, one, one
    res = bootstrap(
        [sets[k] for k in varying],
        statistic,
        n_resamples=n_boot,
        batch=BOOT_BATCH,
        vectorized=True,
        paired=False,
        confidence_level=ci_level,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return res.bootstrap_distribution, res.confidence_interval.low, res.confidence_interval.high


def bootstrap_kappa(force_sets: Sequence, estimator, *, n_boot: int = 200, seed=0) -> np.ndarray:
    """Bootstrap replicate estimates of kappa: (n_boot,).

    ``estimator(x) -> float`` is applied to each replicate: contacts of every set in
    ``force_sets`` resampled with replacement (``scipy.stats.bootstrap``, one sample per set,
    ``numpy.random.default_rng(seed)``), each set renormalised by its resample's mean.

    Parameters
    ----------
    force_sets : sequence of array_like
        Raw contact forces, one array per set.
    estimator : callable
        ``estimator(x) -> float``, applied to each pooled replicate.
    n_boot : int
        Number of replicates (none if <= 0).
    seed : int or sequence of int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (n_boot,)
        The replicate estimates (empty for ``n_boot`` <= 0).
    """
    reps, _, _ = _bootstrap(force_sets, estimator, n_boot, seed, 0.95)
    return np.zeros(0) if reps is None else np.asarray(reps, dtype=float).ravel()


def _with_ci(fit: KappaFit, boot: np.ndarray, lo: float, hi: float, level: float) -> KappaFit:
    se = float(np.std(np.log(boot), ddof=1) * fit.kappa) if boot.size > 1 else float("nan")
    return KappaFit(
        **{
            **fit.__dict__,
            "kappa_lo": float(lo),
            "kappa_hi": float(hi),
            "kappa_se": se,
            "ci_level": float(level),
            "boot": boot,
        }
    )


def fit_kappa(
    force_sets: Sequence,
    dim: int,
    edges,
    *,
    weighting: str = "poisson",
    n_boot: int = 200,
    seed=0,
    ci_level: float = 0.95,
    bounds=KAPPA_BOUNDS,
    n_gl: int = 8,
    n_quad: int | None = None,
) -> dict:
    """Both estimators with bootstrap intervals for one pool of force sets.

    force_sets : sequence of (Nc_k,) raw contact forces (any units), one per packing x pressure
    in the pool; each is normalised by its own mean.  edges : histogram bin edges of x.
    ``seed``: anything ``numpy.random.default_rng`` takes (an int, or a list such as
    [fit.seed, row]).  Returns ``{"mle": KappaFit, "lsq": KappaFit, "n_forces": int,
    "mean_T": float}``; the same replicates serve both estimators (percentile intervals at
    ``ci_level`` from ``scipy.stats.bootstrap``, module docstring).

    Parameters
    ----------
    force_sets : sequence of array_like
        Raw contact forces, one array per packing x pressure.
    dim : int
        Dimension, 2 or 3.
    edges : array_like, shape (n_bins + 1,)
        Histogram bin edges of x for the LSQ fit.
    weighting : {"poisson", "pearson", "none", "log"}
        Residual weights of the LSQ fit.
    n_boot : int
        Bootstrap replicates (none if <= 0: NaN intervals).
    seed : int or sequence of int
        Seed of ``numpy.random.default_rng``.
    ci_level : float
        Confidence level of the intervals.
    bounds : tuple of float
        Search interval of kappa.
    n_gl : int
        Gauss-Legendre nodes per bin (LSQ).
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    dict
        ``mle`` and ``lsq`` (:class:`KappaFit` with intervals), ``n_forces`` (int) and
        ``mean_T`` (float, mean of T(x) over the pool).

    Raises
    ------
    ValueError
        If ``dim`` or ``bounds`` is invalid, ``ci_level`` is not in (0, 1), ``n_boot`` is
        negative or too few for a percentile interval at ``ci_level`` (:func:`min_boot`),
        ``force_sets`` is empty or one array, or a fit refuses its data (:func:`fit_mle`,
        :func:`fit_lsq`).
    TypeError
        If ``n_boot`` is not an integer.
    """
    _check_dim(dim)
    _check_bounds(bounds)
    _check_int("n_boot", n_boot, 0)
    need = min_boot(ci_level)
    if 0 < n_boot < need:
        raise ValueError(
            f"n_boot = {n_boot} replicates cannot give a {ci_level:g} percentile interval (each end needs one "
            f"replicate beyond it, n_boot (1 - ci_level) / 2 >= 1): give n_boot >= {need}, or 0 for no interval"
        )
    if isinstance(force_sets, np.ndarray) and force_sets.dtype != object and force_sets.ndim == 1:
        raise ValueError("force_sets must be a sequence of force arrays (one per packing x pressure), not one array")
    sets = [np.asarray(f, dtype=float).ravel() for f in force_sets]
    if not sets:
        raise ValueError("force_sets is empty: no forces to fit")
    x = pool_normalised(sets)
    e = np.asarray(edges, dtype=float)

    def lsq(xx):
        c, _ = np.histogram(xx, bins=e)
        return fit_lsq(c, e, xx.size, dim, weighting=weighting, bounds=bounds, n_gl=n_gl, n_quad=n_quad)

    def mle(xx):
        return fit_mle(xx, dim, bounds=bounds, n_quad=n_quad)

    f_mle, f_lsq = mle(x), lsq(x)
    reps, lo, hi = _bootstrap(sets, lambda xx: (mle(xx).kappa, lsq(xx).kappa), n_boot, seed, ci_level)
    if reps is None:
        reps, lo, hi = np.zeros((2, 0)), np.full(2, np.nan), np.full(2, np.nan)
    reps, lo, hi = np.asarray(reps, dtype=float), np.broadcast_to(lo, 2), np.broadcast_to(hi, 2)
    return {
        "mle": _with_ci(f_mle, reps[0].copy(), lo[0], hi[0], ci_level),
        "lsq": _with_ci(f_lsq, reps[1].copy(), lo[1], hi[1], ci_level),
        "n_forces": int(x.size),
        "mean_T": float(energy_statistic(x, dim).mean()),
    }


# --------------------------------------------------------------------------- synthetic data
def sample_model(
    kappa: float,
    dim: int,
    size: int,
    rng,
    *,
    x_max: float | None = None,
    n_grid: int = 20001,
    n_quad: int | None = None,
) -> np.ndarray:
    """Draw ``size`` samples of x from Eq. (8) / (11) by inverse-CDF on a fine grid.

    The CDF is the cumulative trapezoid of P on ``n_grid`` points of [0, x_max] (default: where
    ln P has fallen 40 below its maximum), inverted by linear interpolation.  For tests.

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature, > 0.
    dim : int
        Dimension, 2 or 3.
    size : int
        Number of samples.
    rng : numpy.random.Generator
        Source of the uniform variates.
    x_max : float, optional
        Upper end of the grid (default 1 + 40 max(sd, 1)).
    n_grid : int
        Grid points of the CDF.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D solver.

    Returns
    -------
    ndarray, shape (size,)
        Samples of x = f/f-bar.
    """
    if x_max is None:
        sd = math.sqrt(maxent.solve(kappa, dim, n_quad).variance)
        x_max = 1.0 + 40.0 * max(sd, 1.0)
    x = np.linspace(0.0, x_max, n_grid)
    p = maxent.pdf(x, kappa, dim, n_quad)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(x))])
    cdf /= cdf[-1]
    return np.interp(rng.uniform(size=size), cdf, x)
