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
:mod:`mechtemp.work`).  Limits: :math:`\kappa\to0` gives :math:`P = e^{-x}` (S = 1, U = 2 in 2D,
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
    kappa, dim : the inverse mechanical temperature (Eq. 8 / Eq. 11) and the dimension.
    shift : f0 (2D, Eq. 8) or lambda (3D, Eq. 11).
    log_A, A : the normalisation constant; where exp(log_A) is not a normal float64, ``A``
        is ``inf`` (2D, kappa < ~5e-3) or ``0.0`` (3D, kappa > ~1e3) and ``A_out_of_range``
        is True: use ``log_A`` then.
    S, U : entropy -int P ln P dx and energy int x^2 P dx (2D) / int x^(5/3) P dx (3D).
    variance : Var(x) = <x^2> - 1.
    residual_norm, residual_mean : int P dx - 1 and int x P dx - 1 as evaluated by the solver.
    rel_error : estimated relative error of the returned values (absolute for log_A):
        2D from the conditioning of the closed forms, 3D from re-evaluating at the solved
        shift with twice the nodes and a longer tail.
    n_quad : Gauss-Legendre nodes (3D), None for the closed form (2D).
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
        return "f0" if self.dim == 2 else "lambda"

    def as_dict(self) -> dict:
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
        kappa=kappa, dim=2, shift=f0, log_A=log_A, A=A, A_out_of_range=over, S=S, U=1.0 + variance,
        variance=variance, residual_norm=0.0, residual_mean=h / s - 1.0, rel_error=rel_error,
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
    rel_error = max(abs(log_z2 - log_z), abs(m1b - m1), abs(m53b - m53) / m53,
                    abs(S2 - S) / max(abs(S), 1e-3), abs(m2b - m2) / m2, 4 * EPS,
                    kappa * d_lam, d_lam / max(abs(lam), 1e-3),
                    5.0 / 3.0 * kappa**2 * var * d_lam / max(abs(S), 1e-3))
    A, over = _exp_or_inf(log_A)
    return MaxEntSolution(
        kappa=kappa, dim=3, shift=lam, log_A=log_A, A=A, A_out_of_range=over, S=S, U=m53,
        variance=var, residual_norm=0.0, residual_mean=m1 - 1.0, rel_error=rel_error,
        n_quad=n, log_p0=log_A,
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
    """
    kappa = _check(kappa, dim)
    n = N_QUAD_3D if n_quad is None else int(n_quad)
    if n < 4:
        raise ValueError(f"n_quad must be >= 4, got {n_quad}")
    return _solve_cached(kappa, dim, 0 if dim == 2 else n)


def solve_table(kappas, dim: int, n_quad: int | None = None) -> list[MaxEntSolution]:
    """:func:`solve` for each kappa (Tables I and II)."""
    return [solve(k, dim, n_quad) for k in kappas]


def log_pdf(x, kappa: float, dim: int, n_quad: int | None = None) -> np.ndarray:
    """ln P(x) of Eq. (8)/(11), vectorised over x (array of x = f/fbar); -inf for x < 0.

    Written so that nothing overflows: in 2D ln P = ln P(0) - kappa x (x - 2 f0).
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
    """P(x) of Eq. (8) (dim=2) or Eq. (11) (dim=3), vectorised over x; 0 for x < 0."""
    return np.exp(log_pdf(x, kappa, dim, n_quad))


def exponential_limit(dim: int) -> dict:
    """kappa -> 0 limit, P = e^{-x}: S = 1, U = 2 (2D) or Gamma(8/3) (3D)."""
    return {"S": 1.0, "U": 2.0 if dim == 2 else math.exp(gammaln(8.0 / 3.0))}


def gaussian_limit_entropy(kappa: float, dim: int) -> float:
    """kappa -> infinity: S -> 1/2 ln(pi e / kappa_eff), kappa_eff = kappa (2D), 5 kappa / 9 (3D)."""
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
        return {"shift": shift, "log_A": log_A, "S": S, "U": mw, "variance": m2 - m1 * m1,
                "residual_norm": mp.mpf(0), "residual_mean": m1 - 1, "dps": dps}


# --------------------------------------------------------------------------- Tables I and II
def table_frame(kappas, dim: int, n_quad: int | None = None):
    """Table I (dim=2) or II (dim=3) as a pandas DataFrame, one row per kappa.

    Columns: kappa, f0|lambda, A, S, U, log_A, variance, residual_norm, residual_mean,
    rel_error, A_out_of_range, n_quad.
    """
    import pandas as pd

    rows = []
    for sol in solve_table(kappas, dim, n_quad):
        rows.append({"kappa": sol.kappa, sol.shift_name: sol.shift, "A": sol.A, "S": sol.S,
                     "U": sol.U, "log_A": sol.log_A, "variance": sol.variance,
                     "residual_norm": sol.residual_norm, "residual_mean": sol.residual_mean,
                     "rel_error": sol.rel_error, "A_out_of_range": sol.A_out_of_range,
                     "n_quad": sol.n_quad if sol.n_quad is not None else 0})
    return pd.DataFrame(rows)


def _shift_name(dim):
    return "f0" if dim == 2 else "lambda"


def _printed_columns(dim):
    return [_shift_name(dim), "A", "S", "U"]


def compare_with_print(frame, printed_rows, dim: int):
    """Add paper_<q> and rel_diff_<q> = (paper - ours) / |ours| for q in (f0|lambda, A, S, U).

    ``printed_rows``: the printed table as rows [kappa, shift, A, S, U] (numbers or strings);
    kappas of ``frame`` absent from the print get NaN.
    """
    out = frame.copy()
    printed = {float(r[0]): [float(v) for v in r[1:5]] for r in printed_rows}
    for j, q in enumerate(_printed_columns(dim)):
        paper = []
        for k in out["kappa"]:
            match = [v for pk, v in printed.items() if math.isclose(pk, k, rel_tol=1e-12)]
            paper.append(match[0][j] if match else math.nan)
        out[f"paper_{q}"] = paper
    for q in _printed_columns(dim):
        out[f"rel_diff_{q}"] = (out[f"paper_{q}"] - out[q]) / out[q].abs()
    return out


def _moments_at_shift(kappa: float, dim: int, shift: float, n_quad: int | None = None) -> dict:
    """Normalised P of Eq. (8)/(11) at a GIVEN shift (not solved): log_A, <x>, Var x, S, U."""
    if dim == 2:
        s = math.sqrt(kappa)
        t0 = -s * shift
        h = _h(t0)
        g = h + t0
        log_A = math.log(2.0 * s / SQRT_PI) - _log_erfc(t0)
        mean, var = h / s, (0.5 - g * h) / kappa
        return {"log_A": log_A, "mean": mean, "var": var, "S": -log_A + 0.5 + t0 * g,
                "U": var + mean * mean}
    log_z, m1, m2, m53 = _moments_3d(kappa, shift, n_quad or N_QUAD_3D)
    return {"log_A": -log_z, "mean": m1, "var": m2 - m1 * m1,
            "S": log_z + kappa * (m53 - shift * m1), "U": m53}


def _ulp(printed: str) -> float:
    """One unit in the last printed digit of a decimal string."""
    from decimal import Decimal

    return float(Decimal(1).scaleb(Decimal(printed.strip()).as_tuple().exponent))


def _round_like(value: float, printed: str) -> str:
    """``value`` written with as many decimals (of the mantissa, if 'e') as ``printed``."""
    mant, _, exp = printed.strip().lower().partition("e")
    decimals = len(mant.partition(".")[2])
    if exp:
        m, _, e = f"{float(value):.{decimals}e}".partition("e")
        return f"{m}e{int(e)}"
    return f"{float(value):.{decimals}f}"


def _one_digit_edits(printed: str):
    """Strings differing from ``printed`` by one digit substitution or one adjacent transposition
    (the typical OCR / typesetting slips), excluding the last digit (that is 'last-digit')."""
    s = printed.strip()
    mant, sep, exp = s.partition("e") if "e" in s else (s, "", "")
    pos = [i for i, c in enumerate(mant) if c.isdigit()]
    for i in pos[:-1]:
        for c in "0123456789":
            if c != mant[i]:
                yield mant[:i] + c + mant[i + 1:] + sep + exp, f"digit '{mant[i]}'->'{c}'"
    for i, j in zip(pos[:-1], pos[1:]):
        if mant[i] != mant[j]:
            t = list(mant)
            t[i], t[j] = t[j], t[i]
            yield "".join(t) + sep + exp, f"transposed '{mant[i]}{mant[j]}'"


def explain_disagreement(kappa: float, dim: int, quantity: str, printed: str,
                         printed_row: dict[str, str], ours: float) -> tuple[str, str]:
    """(category, explanation) for a printed entry that disagrees with ``ours`` beyond half a
    unit in its last digit.  Every statement is computed:

    1. bounds: S <= 1 and U <= U(kappa -> 0) for every kappa (dS/dkappa, dU/dkappa <= 0);
    2. 'last digit': off by at most 1.5 units in the last printed digit;
    3. 'OCR digit error': one digit substitution / adjacent transposition makes it agree;
    4. self-consistency with the printed shift: the printed f0|lambda is put into Eq. (4) with
       our exact integrals; an A/S/U entry that follows from the printed shift (within the
       shift's rounding) inherits the shift's error, a shift that violates the mean constraint
       beyond its rounding is a 2003 root-solve error, and S/U entries whose printed constants
       do satisfy Eq. (4) are a 2003 quadrature error of the S/U integral.
    """
    ulp = _ulp(printed)
    p = float(printed)
    n_ulp = (p - ours) / ulp
    notes = []
    lim = exponential_limit(dim)
    if quantity in ("S", "U") and p > lim[quantity] and ours <= lim[quantity]:
        notes.append(f"printed {quantity} exceeds its kappa->0 bound {lim[quantity]:.6g}, "
                     "which no kappa > 0 can reach")
    if abs(n_ulp) <= 1.5:
        trunc = _round_like(math.trunc(ours / ulp) * ulp, printed)
        how = " (ours truncated, not rounded, gives the print)" if float(trunc) == p else ""
        return "last digit", (f"off by {n_ulp:+.2f} units in the last printed digit; ours rounds to "
                              f"{_round_like(ours, printed)}{how}: 2003 precision ~1 unit there"
                              + ("; " + "; ".join(notes) if notes else ""))
    for cand, what in _one_digit_edits(printed):
        if abs(float(cand) - ours) <= 0.5 * ulp:
            return "OCR/typesetting digit error", (
                f"{what} in the print gives {cand}, which agrees with ours "
                f"({_round_like(ours, printed)})" + ("; " + "; ".join(notes) if notes else ""))
    shift_name = _shift_name(dim)
    shift_str = printed_row[shift_name]
    shift_p, shift_ulp = float(shift_str), _ulp(shift_str)
    at_print = _moments_at_shift(kappa, dim, shift_p)
    # sensitivity of everything to the shift, for its rounding allowance
    h = 1e-6 * max(1.0, abs(shift_p))
    up, dn = _moments_at_shift(kappa, dim, shift_p + h), _moments_at_shift(kappa, dim, shift_p - h)

    def allowance(key):
        return abs(up[key] - dn[key]) / (2 * h) * 0.5 * shift_ulp

    if quantity == shift_name:
        r = at_print["mean"] - 1.0
        ratio = abs(r) / max(allowance("mean"), 1e-300)
        return "2003 root-solve error", (
            f"with the printed {shift_name} the mean constraint gives int x P dx - 1 = {r:.2e}, "
            f"{ratio:.0f}x what rounding the printed value allows; absolute error "
            f"{p - ours:+.2e}" + ("; " + "; ".join(notes) if notes else ""))
    if quantity == "A":
        a_impl = math.exp(at_print["log_A"])
        tol = 0.5 * ulp + a_impl * allowance("log_A")
        if abs(p - a_impl) <= tol:
            return "inherited from the printed shift", (
                f"the A that normalises P at the printed {shift_name} is {a_impl:.7g}, matching the "
                f"print: the error comes from the printed {shift_name} ({shift_str})")
        return "2003 normalisation error", (
            f"the printed (shift, A) violate int P dx = 1 by {p / a_impl - 1:+.2e} "
            f"(rounding of the printed {shift_name} allows {tol / a_impl:.1e})"
            + ("; " + "; ".join(notes) if notes else ""))
    impl = at_print[quantity]
    tol = 0.5 * ulp + allowance(quantity)
    if abs(p - impl) <= tol:
        return "inherited from the printed shift", (
            f"{quantity} evaluated at the printed {shift_name} is {impl:.7g}, matching the print: "
            f"the error comes from the printed {shift_name} ({shift_str})")
    r_mean = at_print["mean"] - 1.0
    a_impl = math.exp(at_print["log_A"])
    r_norm = float(printed_row["A"]) / a_impl - 1.0
    tol_mean = allowance("mean")
    tol_norm = 0.5 * _ulp(printed_row["A"]) / a_impl + allowance("log_A")
    verdict = ("satisfy Eq. (4) within their printed precision"
               if abs(r_mean) <= tol_mean and abs(r_norm) <= tol_norm
               else "do not all satisfy Eq. (4) within their printed precision")
    return "2003 quadrature error", (
        f"the printed constants {verdict} (int x P - 1 = {r_mean:.1e}, rounding allows "
        f"{tol_mean:.1e}; int P - 1 = {r_norm:.1e}, allows {tol_norm:.1e}) but {quantity} at the "
        f"printed {shift_name} is {impl:.7g}: the 2003 {quantity} integral is off by "
        f"{p - impl:+.2e} ({(p - impl) / ulp:+.0f} units in the last digit)"
        + ("; " + "; ".join(notes) if notes else ""))


def disagreements(printed_rows, dim: int, table: str = ""):
    """Every printed entry of Table I/II that differs from ours by more than half a unit in its
    last printed digit, with our value, relative difference and a computed explanation.

    ``printed_rows``: rows of STRINGS [kappa, shift, A, S, U] exactly as printed (the number of
    printed digits sets the precision).  Returns a pandas DataFrame.
    """
    import pandas as pd

    names = _printed_columns(dim)
    out = []
    for row in printed_rows:
        row = [str(v) for v in row]
        kappa = float(row[0])
        sol = solve(kappa, dim)
        ours = {names[0]: sol.shift, "A": sol.A, "S": sol.S, "U": sol.U}
        printed_row = dict(zip(names, row[1:5]))
        for q in names:
            pstr = printed_row[q]
            ulp = _ulp(pstr)
            n_ulp = (float(pstr) - ours[q]) / ulp
            if abs(n_ulp) <= 0.5:
                continue
            cat, why = explain_disagreement(kappa, dim, q, pstr, printed_row, ours[q])
            out.append({"table": table, "kappa": kappa, "quantity": q, "printed": pstr,
                        "ours": ours[q], "ours_rounded": _round_like(ours[q], pstr),
                        "rel_diff": (float(pstr) - ours[q]) / abs(ours[q]),
                        "last_digit_units": n_ulp, "category": cat, "explanation": why})
    return pd.DataFrame(out, columns=["table", "kappa", "quantity", "printed", "ours",
                                      "ours_rounded", "rel_diff", "last_digit_units",
                                      "category", "explanation"])


# --------------------------------------------------------------------------- convergence
def convergence_study(kappas, n_values, dps: int = 32, repeats: int = 5):
    """3D solver error against :func:`reference_solution` and run time, per kappa and n_quad.

    Returns a pandas DataFrame with columns kappa, n_quad, time_s (best of ``repeats``
    uncached solves), err_lambda, err_log_A (absolute), err_S, err_U (relative), max_error,
    est_error (the solver's own estimate).
    """
    import time

    import pandas as pd

    rows = []
    for kappa in kappas:
        ref = reference_solution(kappa, 3, dps)
        for n in n_values:
            best = math.inf
            for _ in range(repeats):
                t = time.perf_counter()
                sol = _solve_3d(float(kappa), int(n))
                best = min(best, time.perf_counter() - t)
            err = {"err_lambda": float(abs((sol.shift - ref["shift"]) / ref["shift"])),
                   "err_log_A": float(abs(sol.log_A - ref["log_A"])),
                   "err_S": float(abs((sol.S - ref["S"]) / ref["S"])),
                   "err_U": float(abs((sol.U - ref["U"]) / ref["U"]))}
            rows.append({"kappa": float(kappa), "n_quad": int(n), "time_s": best, **err,
                         "max_error": max(err.values()), "est_error": sol.rel_error})
    return pd.DataFrame(rows)


def table_dataset(frame, dim: int):
    """xarray Dataset (dimension ``kappa``) of a :func:`compare_with_print` frame, with units
    and long_name on every variable (all quantities are dimensionless, reduced x = f/fbar)."""
    import xarray as xr

    shift = _shift_name(dim)
    w = "x^2" if dim == 2 else "x^(5/3)"
    unit_u = "2 fbar^2/(3 pi E_*)" if dim == 2 else "(2 fbar^(5/3)/(5R)) (3R/(8E_*))^(2/3)"
    meta = {
        shift: f"{'f0 of Eq. (8)' if dim == 2 else 'lambda of Eq. (11)'}",
        "A": "normalisation constant A (inf/0 where exp(log_A) leaves float64)",
        "log_A": "natural log of A",
        "S": "entropy S = -int P ln P dx (k = 1)",
        "U": f"energy U = int {w} P dx, in units of {unit_u}",
        "variance": "variance of x = f/fbar",
        "residual_norm": "int P dx - 1 (solver's own integrals)",
        "residual_mean": "int x P dx - 1 (solver's own integrals)",
        "rel_error": "estimated relative error of shift, S, U (absolute for log_A)",
        "A_out_of_range": "1 where exp(log_A) is not a normal float64",
        "n_quad": "Gauss-Legendre nodes (3D); 0 = closed form (2D)",
    }
    ds = xr.Dataset(coords={"kappa": ("kappa", frame["kappa"].to_numpy(),
                                      {"units": "1", "long_name": "kappa, inverse mechanical "
                                       "temperature (Eq. 8 / Eq. 11)"})})
    for col in frame.columns:
        if col == "kappa":
            continue
        base = col.removeprefix("paper_").removeprefix("rel_diff_")
        values = frame[col].to_numpy()
        if values.dtype == bool:
            values = values.astype("int8")
        if col.startswith("paper_"):
            long_name = f"printed value (Ngan 2003, Table {'I' if dim == 2 else 'II'}) of {base}"
        elif col.startswith("rel_diff_"):
            long_name = f"(printed - ours) / |ours| for {base}"
        else:
            long_name = meta.get(col, col)
        ds[col] = ("kappa", values, {"units": "1", "long_name": long_name})
    return ds


def disagreements_markdown(frame) -> str:
    """Markdown report of a :func:`disagreements` frame (both tables)."""
    lines = [
        "# Printed Tables I and II vs this computation",
        "",
        "Every printed entry of Ngan (2003) that differs from our value by more than half a unit",
        "in its last printed digit. rel_diff = (printed - ours)/|ours|; 'units' = difference in",
        "units of the last printed digit. Our values are accurate to < 1e-12 relative",
        "(see results/convergence/ and tests/test_maxent.py); explanations are computed by",
        "`mechtemp.maxent.explain_disagreement`.",
        "",
    ]
    counts = frame.groupby(["table", "category"]).size()
    for (table, cat), n in counts.items():
        lines.append(f"- Table {table}: {n} x {cat}")
    lines += ["", "| table | kappa | quantity | printed | ours | rel_diff | units | category | explanation |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in frame.itertuples():
        lines.append(f"| {r.table} | {r.kappa:g} | {r.quantity} | {r.printed} | {r.ours:.10g} | "
                     f"{r.rel_diff:+.2e} | {r.last_digit_units:+.1f} | {r.category} | {r.explanation} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures
def plot_distributions(kappas, dim: int, x_max: float = 10.0, n_quad: int | None = None):
    """Fig. 1 (dim=2) / Fig. 2 (dim=3): P(x) for each kappa on a log axis, with e^{-x}."""
    import matplotlib.pyplot as plt

    x = np.linspace(0.0, x_max, 1001)
    fig, ax = plt.subplots(figsize=(5.0, 4.0))
    ax.semilogy(x, np.exp(-x), "k--", lw=1.2, label=r"$\kappa\to0$: $e^{-x}$")
    for kappa in kappas:
        ax.semilogy(x, pdf(x, kappa, dim, n_quad), lw=1.2, label=rf"$\kappa={kappa:g}$")
    ax.set_ylim(1e-5, 10.0)
    ax.set_xlim(0.0, x_max)
    ax.set_xlabel(r"normalised contact force $x = f/\bar f$")
    ax.set_ylabel(r"$P(x)$")
    eq = r"$A\,e^{-\kappa(x-f_0)^2}$ (Eq. 8)" if dim == 2 else r"$A\,e^{-\kappa(x^{5/3}-\lambda x)}$ (Eq. 11)"
    ax.set_title(f"{dim}D equilibrium distribution {eq}", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def plot_convergence(frame, default_n: int | None = None):
    """Error vs run time (left) and vs n_quad (right) of a :func:`convergence_study` frame."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 3.8))
    floor = np.finfo(float).tiny
    for kappa, g in frame.groupby("kappa"):
        err = np.maximum(g["max_error"].to_numpy(), 1e-17)
        ax1.loglog(g["time_s"] * 1e3, err, "o", ms=4, label=rf"$\kappa={kappa:g}$")
        ax2.semilogy(g["n_quad"], err, "o-", ms=3, label=rf"$\kappa={kappa:g}$")
        ax2.semilogy(g["n_quad"], np.maximum(g["est_error"], floor), ":", color=ax2.lines[-1].get_color())
    if default_n:
        ax2.axvline(default_n, color="k", lw=0.8, ls="--", label=f"default n = {default_n}")
    ax1.set_xlabel("run time per solve [ms]")
    ax2.set_xlabel("Gauss-Legendre nodes n_quad")
    for ax in (ax1, ax2):
        ax.set_ylabel("max error vs mpmath (rel.; abs. for ln A)")
        ax.axhline(1e-10, color="grey", lw=0.6)
    ax2.legend(fontsize=7)
    ax1.set_title("3D solver: error vs run time (flat: root-finding overhead)", fontsize=9)
    ax2.set_title("solid: true error, dotted: solver's estimate", fontsize=9)
    fig.tight_layout()
    return fig
