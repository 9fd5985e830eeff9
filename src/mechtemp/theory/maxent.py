r"""Maximum-entropy force distributions of Sec. II (Eqs. 5, 8, 11; Tables I and II).

In reduced form, :math:`x = f/\bar f \ge 0`, the equilibrium distribution of Eq. (5) is

.. math::

    \text{2D, Eq. (8):}\quad P(x) = A\, e^{-\kappa (x - f_0)^2}, \qquad
    \text{3D, Eq. (11):}\quad P(x) = A\, e^{-\kappa (x^{5/3} - \lambda x)} ,

where for each :math:`\kappa` the two constants (``shift`` = :math:`f_0` or :math:`\lambda`,
and :math:`A`) follow from Eq. (4), :math:`\int_0^\infty P\,dx = 1` and
:math:`\int_0^\infty x P\,dx = 1`.  The tables also list the entropy and the energy

.. math::

    S = -\int_0^\infty P \ln P\, dx, \qquad
    U = \int_0^\infty x^2 P\, dx \ (\text{2D}), \quad U = \int_0^\infty x^{5/3} P\, dx \ (\text{3D}),

(U in units of :math:`c\,\bar f^2/E_*` resp. :math:`(2/5R)(3R/8E_*)^{2/3}\bar f^{5/3}`, see
:mod:`mechtemp.theory.work`).  Limits: :math:`\kappa\to0` gives :math:`P = e^{-x}` (S = 1, U = 2 in 2D,
U = Gamma(8/3) in 3D); :math:`\kappa\to\infty` a Gaussian about x = 1 with
:math:`S \to \tfrac12\ln(\pi e/\kappa_{\rm eff})`, :math:`\kappa_{\rm eff} = \kappa` (2D) and
:math:`5\kappa/9` (3D, the curvature of :math:`x^{5/3} - \tfrac53 x` at x = 1).

How it is solved
----------------
*2D* (closed form).  With :math:`s = \sqrt\kappa` and :math:`t_0 = -s f_0` the moments are those
of a truncated Gaussian; the mean condition reduces to one scalar equation

.. math::  h(t_0) \equiv \frac{1}{\sqrt\pi\,\mathrm{erfcx}(t_0)} - t_0 = s ,

:math:`h` strictly decreasing, bracketed by :math:`[-s-1,\ 1/(2s)]`.  For :math:`t_0 \ge 2` the
difference is evaluated without cancellation by the Laplace continued fraction
:math:`h = \tfrac12/(t_0 + 1/(t_0 + \tfrac32/(t_0 + \dots)))`.  Then, with :math:`g = h + t_0`,
:math:`\ln A = \ln(2s/\sqrt\pi) - \ln\mathrm{erfc}(t_0)`,
:math:`S = -\ln A + \langle t^2\rangle` (:math:`\langle t^2\rangle = \tfrac12 + t_0 g`),
:math:`U = 1 + (\tfrac12 - g h)/\kappa`; every log is taken of ``erfcx`` so nothing overflows.

*3D* (quadrature).  Substituting :math:`x = t^3` makes the integrand
:math:`3t^2 e^{-\kappa(t^5 - \lambda t^3)}` entire (:math:`x^{5/3}` is not smooth at 0).  The
exponent is shifted by its minimum (log-sum-exp), the domain is cut where it has risen by
``TAIL`` = 50 (:math:`e^{-50} \approx 2\times10^{-22}`), and that window is integrated by
``n_quad``-point Gauss-Legendre in t.  :math:`\lambda` is bracketed by
:math:`[-1/\kappa - 1,\ 5/3]` (Brent), then polished by two Newton steps
(:math:`d\langle x\rangle/d\lambda = \kappa\,\mathrm{Var}\,x`).

Accuracy (measured against the independent mpmath solution :func:`reference_solution` at 32
digits, at 25 kappas in [1e-4, 1e4]; ``tests/test_maxent.py`` and
``results/convergence/theory_error_vs_runtime.csv``), worst case over that range:

=========  ==========================================  ===========================================
value      2D (closed form)                            3D (n_quad = 64)
=========  ==========================================  ===========================================
shift      4e-14 rel. (f0 crosses 0 at kappa = 1/pi;   2e-15 rel.
           absolute error < 1e-16)
log A      1.1e-13 absolute (ln A ~ 2500 at 1e-4)      4e-12 absolute (ln A ~ -2000 at kappa ~ 3e3,
                                                       via d ln A/d lambda = -kappa)
S          4e-15 rel.                                  6e-13 rel. (kappa = 1e4; < 2e-14 for kappa <= 10)
U          1.1e-13 rel. (kappa = 1e-4; Var x cancels)  6e-15 rel.
=========  ==========================================  ===========================================

so every value meets the 1e-10 target with two orders to spare.  Each solution carries
``rel_error``, its own estimate (it bounds the true error within a factor 10 in the tests).

Why ``N_QUAD_3D = 64``: in the convergence study (``theory_error_vs_runtime``) the error falls
geometrically with n and reaches the round-off floor at n = 48 for every kappa from 1e-4 to 1e4
(kappa = 1e4, the narrowest peak, is the last to converge: 5e-6 at n = 32); 64 adds a margin of
16 nodes.  The run time (~0.3-0.5 ms per kappa) is flat in n because it is dominated by the
Python-level root finding, so the margin costs nothing.

Tables I-II as frames/datasets, their comparison with the print, the convergence study and
Figs. 1-2 are built from these solutions in :mod:`mechtemp.theory.report`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq
from scipy.special import erfc, erfcx, gammaln

EPS = np.finfo(float).eps
LOG_FLOAT_MAX = math.log(np.finfo(float).max)
LOG_FLOAT_TINY = math.log(np.finfo(float).tiny)
SQRT_PI = math.sqrt(math.pi)

#: Gauss-Legendre nodes of the 3D quadrature (default; chosen from the convergence study).
N_QUAD_3D = 64
#: The 3D integration window ends where the exponent has risen by this much above its minimum.
TAIL = 50.0
#: Depth of the continued fraction for h(t0), used for t0 >= CF_MIN_T (converged to 1e-16).
CF_DEPTH = 100
CF_MIN_T = 2.0


@dataclass(frozen=True)
class MaxEntSolution:
    """Constants and moments of the maximum-entropy distribution for one kappa.

    Attributes
    ----------
    kappa, dim : float, int
        The inverse mechanical temperature (Eq. 8 / Eq. 11), dimensionless (x = f/fbar), and
        the dimension.
    shift : float
        f0 (2D, Eq. 8) or lambda (3D, Eq. 11), in units of fbar.
    log_A, A : float
        The normalisation constant; where exp(log_A) is not a normal float64, ``A``
        is ``inf`` (2D, kappa < ~5e-3) or ``0.0`` (3D, kappa > ~1e3) and ``A_out_of_range``
        is True: use ``log_A`` then.
    A_out_of_range : bool
        Whether exp(log_A) lies outside float64's normal range (then ``A`` is inf or 0).
    S, U : float
        Entropy -int P ln P dx and energy int x^2 P dx (2D) / int x^(5/3) P dx (3D).
    variance : float
        Var(x) = <x^2> - 1.
    residual_norm, residual_mean : float
        int P dx - 1 and int x P dx - 1 as evaluated by the solver.
    rel_error : float
        Estimated relative error of the returned values (absolute for log_A):
        2D from the conditioning of the closed forms, 3D from re-evaluating at the solved
        shift with twice the nodes and a longer tail.
    n_quad : int or None
        Gauss-Legendre nodes (3D), None for the closed form (2D).
    log_p0 : float
        ln P(0) (2D: log_A - kappa f0^2, kept for a cancellation-free :func:`log_pdf`).
    """

    kappa: float
    dim: int
    shift: float
    log_A: float
    A: float
    A_out_of_range: bool
    S: float
    U: float
    variance: float
    residual_norm: float
    residual_mean: float
    rel_error: float
    n_quad: int | None
    log_p0: float  # ln P(0) (2D: log_A - kappa f0^2, kept for a cancellation-free log_pdf)

    @property
    def shift_name(self) -> str:
        """Name of the shift in the paper: ``"f0"`` (2D, Eq. 8) or ``"lambda"`` (3D, Eq. 11)."""
        return "f0" if self.dim == 2 else "lambda"

    def as_dict(self) -> dict:
        """The fields as a dict, with the shift also under its paper name (f0 or lambda).

        Returns
        -------
        dict
            Field name -> value, plus :attr:`shift_name` -> ``shift``.
        """
        d = asdict(self)
        d[self.shift_name] = d["shift"]
        return d


def _check(kappa, dim):
    kappa = float(kappa)
    if not (math.isfinite(kappa) and kappa > 0):
        raise ValueError(f"kappa must be a positive finite number, got {kappa}")
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    return kappa


def _exp_or_inf(log_a):
    """(exp(log_a), out_of_range): inf above float64's range, 0.0 below its normal range."""
    if log_a > LOG_FLOAT_MAX:
        return math.inf, True
    if log_a < LOG_FLOAT_TINY:
        return 0.0, True
    return math.exp(log_a), False


# --------------------------------------------------------------------------- 2D, Eq. (8)
def _h(t: float) -> float:
    r"""h(t) = 1/(sqrt(pi) erfcx(t)) - t = E[u - t | u > t] for the weight e^{-u^2}."""
    if t < CF_MIN_T:
        return 1.0 / (SQRT_PI * erfcx(t)) - t
    k = 0.0
    for n in range(CF_DEPTH, 0, -1):  # Laplace continued fraction, no cancellation
        k = 0.5 * n / (t + k)
    return k


def _log_erfc(t: float) -> float:
    """ln erfc(t) without underflow for large t."""
    return math.log(erfcx(t)) - t * t if t > 0 else math.log(erfc(t))


def _solve_2d(kappa: float) -> MaxEntSolution:
    s = math.sqrt(kappa)
    t0 = brentq(lambda t: _h(t) - s, -s - 1.0, 0.5 / s, xtol=1e-300, rtol=4 * EPS, maxiter=500)
    h = _h(t0)
    g = h + t0  # = 1/(sqrt(pi) erfcx(t0)) = <t>
    f0 = -t0 / s
    log_erfc = _log_erfc(t0)
    log_A = math.log(2.0 * s / SQRT_PI) - log_erfc
    # S = -ln A + <t^2>, <t^2> = 1/2 + t0 g.  For t0 >= 0 the terms t0^2 inside ln erfc and
    # t0 g cancel analytically: S = ln(sqrt(pi) erfcx(t0) / (2 s)) + t0 h + 1/2.
    if t0 >= 0:
        S = math.log(SQRT_PI * erfcx(t0) / (2.0 * s)) + t0 * h + 0.5
    else:
        S = -log_A + 0.5 + t0 * g
    var_t = 0.5 - g * h  # Var(t) = <t^2> - <t>^2
    variance = var_t / kappa
    A, over = _exp_or_inf(log_A)
    # Conditioning: brentq fixes t0 to ~4 eps relative (h has unit relative condition number);
    # Var(t) loses ~1/(2 Var t) digits to cancellation when t0 >> 1 (kappa -> 0).
    rel_error = 8 * EPS * max(1.0, 0.5 / var_t, abs(log_A), abs(t0 * g) / max(abs(S), 1e-3))
    return MaxEntSolution(
        kappa=kappa,
        dim=2,
        shift=f0,
        log_A=log_A,
        A=A,
        A_out_of_range=over,
        S=S,
        U=1.0 + variance,
        variance=variance,
        residual_norm=0.0,
        residual_mean=h / s - 1.0,
        rel_error=rel_error,
        n_quad=None,
        # ln P(0) = ln A - kappa f0^2; for t0 >= 0 the t0^2 = kappa f0^2 cancels analytically
        log_p0=math.log(2.0 * s / SQRT_PI) - math.log(erfcx(t0)) if t0 >= 0 else log_A - t0 * t0,
    )


# --------------------------------------------------------------------------- 3D, Eq. (11)
@lru_cache(maxsize=32)
def _gauss_legendre(n: int):
    return np.polynomial.legendre.leggauss(n)


def _window_3d(kappa: float, lam: float, tail: float):
    """x-interval outside which exp(-phi + phi_min) < e^-tail, and phi_min.

    phi(x) = kappa (x^(5/3) - lam x); minimum at x* = (3 lam / 5)^(3/2) if lam > 0, else at 0.
    """
    if lam > 0:
        x_star = (0.6 * lam) ** 1.5
        phi_min = -0.4 * kappa * lam * x_star
    else:
        x_star, phi_min = 0.0, 0.0

    def rise(x):
        return kappa * (x ** (5.0 / 3.0) - lam * x) - phi_min - tail

    hi = max(x_star, 1.0)
    while rise(hi) < 0:
        hi *= 2.0
    x_hi = brentq(rise, x_star, hi, xtol=1e-12 * hi)
    x_lo = 0.0 if rise(0.0) <= 0 else brentq(rise, 0.0, x_star, xtol=1e-12 * x_star)
    return x_lo, x_hi, phi_min


def _moments_3d(kappa: float, lam: float, n: int, tail: float = TAIL):
    """ln Z, <x>, <x^2>, <x^(5/3)> for P ∝ exp(-kappa (x^(5/3) - lam x)), x = t^3 Gauss-Legendre."""
    x_lo, x_hi, phi_min = _window_3d(kappa, lam, tail)
    t_lo, t_hi = x_lo ** (1.0 / 3.0), x_hi ** (1.0 / 3.0)
    u, wu = _gauss_legendre(n)
    half = 0.5 * (t_hi - t_lo)
    t = t_lo + half * (u + 1.0)
    x = t**3
    x53 = t**5
    w = wu * half * 3.0 * t * t * np.exp(-(kappa * (x53 - lam * x) - phi_min))
    z = w.sum()
    return -phi_min + math.log(z), (w @ x) / z, (w @ (x * x)) / z, (w @ x53) / z


def _solve_3d(kappa: float, n: int) -> MaxEntSolution:
    def mean_minus_one(lam):
        return _moments_3d(kappa, lam, n)[1] - 1.0

    # <x>(lo) < 1: kappa lo = -(1 + kappa), so P is e^{-(1+kappa)x} times a decreasing factor
    # and <x> < 1/(1+kappa).  <x>(5/3) > 1 (mode at x = 1, right-skewed) for every kappa
    # tested; the loop only guards that.
    lo, hi = -1.0 / kappa - 1.0, 5.0 / 3.0
    while mean_minus_one(hi) < 0:
        hi += 1.0
    lam = brentq(mean_minus_one, lo, hi, xtol=1e-13 * max(1.0, abs(lo)), rtol=4 * EPS)
    for _ in range(2):  # Newton polish: d<x>/d lam = kappa Var(x)
        _, m1, m2, _ = _moments_3d(kappa, lam, n)
        lam -= (m1 - 1.0) / (kappa * (m2 - m1 * m1))
    log_z, m1, m2, m53 = _moments_3d(kappa, lam, n)
    log_A = -log_z
    # S = -int P ln P = -ln A + kappa (<x^(5/3)> - lam <x>)
    S = -log_A + kappa * (m53 - lam * m1)
    # error estimate: same shift, twice the nodes, longer tail
    log_z2, m1b, m2b, m53b = _moments_3d(kappa, lam, 2 * n, TAIL + 20.0)
    S2 = log_z2 + kappa * (m53b - lam * m1b)
    var = m2 - m1 * m1
    # ... plus the propagated error of lambda (quadrature noise in <x> - 1):
    # d ln A / d lam = -kappa, dS/d lam = kappa^2 Cov(x^(5/3), x) ~ (5/3) kappa^2 Var(x)
    d_lam = max(abs(m1 - 1.0), abs(m1b - 1.0), 4 * EPS) / (kappa * var) + 4 * EPS * abs(lam)
    rel_error = max(
        abs(log_z2 - log_z),
        abs(m1b - m1),
        abs(m53b - m53) / m53,
        abs(S2 - S) / max(abs(S), 1e-3),
        abs(m2b - m2) / m2,
        4 * EPS,
        kappa * d_lam,
        d_lam / max(abs(lam), 1e-3),
        5.0 / 3.0 * kappa**2 * var * d_lam / max(abs(S), 1e-3),
    )
    A, over = _exp_or_inf(log_A)
    return MaxEntSolution(
        kappa=kappa,
        dim=3,
        shift=lam,
        log_A=log_A,
        A=A,
        A_out_of_range=over,
        S=S,
        U=m53,
        variance=var,
        residual_norm=0.0,
        residual_mean=m1 - 1.0,
        rel_error=rel_error,
        n_quad=n,
        log_p0=log_A,
    )


# --------------------------------------------------------------------------- public API
@lru_cache(maxsize=4096)
def _solve_cached(kappa: float, dim: int, n_quad: int) -> MaxEntSolution:
    return _solve_2d(kappa) if dim == 2 else _solve_3d(kappa, n_quad)


def solve(kappa: float, dim: int, n_quad: int | None = None) -> MaxEntSolution:
    """Constants (f0 or lambda, A) and S, U of Eq. (8) (dim=2) or Eq. (11) (dim=3).

    ``n_quad``: Gauss-Legendre nodes of the 3D quadrature (default :data:`N_QUAD_3D`; ignored
    in 2D).  Results are cached per (kappa, dim, n_quad), so repeated calls (kappa fits) are
    cheap.  Valid and overflow/NaN-free for 1e-4 <= kappa <= 1e4 (tested); outside that range it
    still runs but is untested.

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature, > 0 (dimensionless: P is a density of x = f/fbar).
    dim : int
        Dimension, 2 (Eq. 8) or 3 (Eq. 11).
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D quadrature, >= 4 (default :data:`N_QUAD_3D`).

    Returns
    -------
    MaxEntSolution
        Constants, moments and error estimate for this kappa.

    Raises
    ------
    ValueError
        If ``kappa`` is not a positive finite number, ``dim`` is neither 2 nor 3, or
        ``n_quad`` < 4.
    """
    kappa = _check(kappa, dim)
    n = N_QUAD_3D if n_quad is None else int(n_quad)
    if n < 4:
        raise ValueError(f"n_quad must be >= 4, got {n_quad}")
    return _solve_cached(kappa, dim, 0 if dim == 2 else n)


def solve_table(kappas, dim: int, n_quad: int | None = None) -> list[MaxEntSolution]:
    """:func:`solve` for each kappa (Tables I and II).

    Parameters
    ----------
    kappas : iterable of float
        Inverse mechanical temperatures, each > 0.
    dim : int
        Dimension, 2 or 3.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D quadrature (default :data:`N_QUAD_3D`).

    Returns
    -------
    list of MaxEntSolution
        One solution per kappa, in order.
    """
    return [solve(k, dim, n_quad) for k in kappas]


def log_pdf(x, kappa: float, dim: int, n_quad: int | None = None) -> np.ndarray:
    """ln P(x) of Eq. (8)/(11), vectorised over x (array of x = f/fbar); -inf for x < 0.

    Written so that nothing overflows: in 2D ln P = ln P(0) - kappa x (x - 2 f0).

    Parameters
    ----------
    x : array_like
        Reduced forces x = f/fbar, any shape.
    kappa : float
        Inverse mechanical temperature, > 0.
    dim : int
        Dimension, 2 or 3.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D quadrature (default :data:`N_QUAD_3D`).

    Returns
    -------
    ndarray, shape of ``x``
        ln P(x), P a density in x (so in units of 1/fbar for f).
    """
    sol = solve(kappa, dim, n_quad)
    x = np.asarray(x, dtype=float)
    xp = np.maximum(x, 0.0)
    if dim == 2:
        if sol.shift > 0:
            val = sol.log_A - sol.kappa * (xp - sol.shift) ** 2
        else:
            val = sol.log_p0 - sol.kappa * xp * (xp - 2.0 * sol.shift)
    else:
        val = sol.log_A - sol.kappa * (xp ** (5.0 / 3.0) - sol.shift * xp)
    return np.where(x >= 0, val, -np.inf)


def pdf(x, kappa: float, dim: int, n_quad: int | None = None) -> np.ndarray:
    """P(x) of Eq. (8) (dim=2) or Eq. (11) (dim=3), vectorised over x; 0 for x < 0.

    Parameters
    ----------
    x : array_like
        Reduced forces x = f/fbar, any shape.
    kappa : float
        Inverse mechanical temperature, > 0.
    dim : int
        Dimension, 2 or 3.
    n_quad : int, optional
        Gauss-Legendre nodes of the 3D quadrature (default :data:`N_QUAD_3D`).

    Returns
    -------
    ndarray, shape of ``x``
        P(x), a density in x (it integrates to 1 over x >= 0).
    """
    return np.exp(log_pdf(x, kappa, dim, n_quad))


def exponential_limit(dim: int) -> dict:
    """kappa -> 0 limit, P = e^{-x}: S = 1, U = 2 (2D) or Gamma(8/3) (3D).

    Parameters
    ----------
    dim : int
        Dimension, 2 or 3.

    Returns
    -------
    dict
        ``S`` and ``U`` (float) of the limit, in the units of the tables.
    """
    return {"S": 1.0, "U": 2.0 if dim == 2 else math.exp(gammaln(8.0 / 3.0))}


def gaussian_limit_entropy(kappa: float, dim: int) -> float:
    """kappa -> infinity: S -> 1/2 ln(pi e / kappa_eff), kappa_eff = kappa (2D), 5 kappa / 9 (3D).

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature, > 0.
    dim : int
        Dimension, 2 or 3.

    Returns
    -------
    float
        The limiting entropy S.
    """
    k_eff = kappa if dim == 2 else 5.0 * kappa / 9.0
    return 0.5 * math.log(math.pi * math.e / k_eff)


# --------------------------------------------------------------------------- reference
def reference_solution(kappa: float, dim: int, dps: int = 32) -> dict:
    """Independent high-precision solution (mpmath, ``dps`` digits); tests and benchmarks only.

    Different method from :func:`solve`: P ∝ exp(-kappa (w(x) - c x)) with w = x^2, c = 2 f0
    (2D) or w = x^(5/3), c = lambda (3D), integrated in x itself by mpmath's tanh-sinh
    quadrature over [0, inf) split at the mode +- multiples of the width, and Newton iteration
    on c at ``dps`` digits (started from the double-precision solution, converged until the
    step is below 10^-(dps-4)).  Returns a dict of mpmath numbers: shift, log_A, S, U,
    variance, residual_norm, residual_mean.

    Parameters
    ----------
    kappa : float
        Inverse mechanical temperature, > 0.
    dim : int
        Dimension, 2 or 3.
    dps : int
        Decimal digits of the mpmath arithmetic.

    Returns
    -------
    dict
        ``shift``, ``log_A``, ``S``, ``U``, ``variance``, ``residual_norm``, ``residual_mean``
        (mpmath numbers) and ``dps``.

    Raises
    ------
    ValueError
        If ``kappa`` is not a positive finite number or ``dim`` is neither 2 nor 3.
    RuntimeError
        If the Newton iteration has not converged after 20 steps.
    """
    import mpmath as mp

    kappa = _check(kappa, dim)
    start = solve(kappa, dim)
    with mp.workdps(dps):
        k = mp.mpf(kappa)
        p = mp.mpf(2) if dim == 2 else mp.mpf(5) / 3
        c = mp.mpf(2 * start.shift if dim == 2 else start.shift)

        def moments(c):
            if c > 0:  # interior minimum of phi = k (x^p - c x)
                xm = (c / p) ** (1 / (p - 1))
                width = 1 / mp.sqrt(k * p * (p - 1) * xm ** (p - 2))
            else:
                xm = mp.mpf(0)
                width = min(1 / (k * abs(c)) if c < 0 else mp.inf, k ** (-1 / p))
            phi_min = k * (xm**p - c * xm)
            pts = sorted({mp.mpf(0)} | {xm + j * width for j in range(-16, 17, 2) if xm + j * width > 0})
            pts.append(mp.inf)

            def integral(weight):
                return mp.quad(lambda x: weight(x) * mp.exp(-(k * (x**p - c * x) - phi_min)), pts)

            z = integral(lambda x: 1)
            m1 = integral(lambda x: x) / z
            m2 = integral(lambda x: x * x) / z
            mw = integral(lambda x: x**p) / z
            return phi_min, z, m1, m2, mw

        for _ in range(20):
            phi_min, z, m1, m2, mw = moments(c)
            step = (m1 - 1) / (k * (m2 - m1 * m1))
            c -= step
            if abs(step) < mp.mpf(10) ** (4 - dps) * max(1, abs(c)):
                break
        else:  # pragma: no cover
            raise RuntimeError(f"reference Newton iteration did not converge at kappa={kappa}")
        phi_min, z, m1, m2, mw = moments(c)
        log_a_c = phi_min - mp.log(z)  # normalisation of exp(-k (w - c x))
        S = -log_a_c + k * (mw - c * m1)
        if dim == 2:
            shift = c / 2
            log_A = log_a_c + k * shift**2  # A exp(-k (x-f0)^2) = A e^{-k f0^2} e^{-k (x^2 - c x)}
        else:
            shift, log_A = c, log_a_c
        return {
            "shift": shift,
            "log_A": log_A,
            "S": S,
            "U": mw,
            "variance": m2 - m1 * m1,
            "residual_norm": mp.mpf(0),
            "residual_mean": m1 - 1,
            "dps": dps,
        }
