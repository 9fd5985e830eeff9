"""Maximum-entropy distributions, Eqs. (8) and (11): limits, constraints, high-precision reference."""

import math

import numpy as np
import pytest
from scipy import integrate
from scipy.special import gamma

from mechtemp.theory import maxent
from mechtemp.theory import report as theory_report

KAPPAS = np.logspace(-4, 4, 9)


def independent_moments(kappa, dim):
    """int P, int x P, int x^p P, -int P ln P by QUADPACK (scipy.integrate.quad) in x, with P
    from maxent.log_pdf (i.e. only the solved constants are taken from the solver)."""
    sol = maxent.solve(kappa, dim)
    sigma = math.sqrt(sol.variance)
    mode = max(sol.shift, 0.0) if dim == 2 else max(0.6 * sol.shift, 0.0) ** 1.5
    edges = sorted({0.0} | {mode + j * sigma for j in range(-12, 61, 2) if mode + j * sigma > 0})
    p = 2.0 if dim == 2 else 5.0 / 3.0

    def quad(fun):
        return sum(
            integrate.quad(fun, a, b, epsabs=0.0, epsrel=1e-12, limit=200)[0] for a, b in zip(edges[:-1], edges[1:])
        )

    def P(x):
        return float(maxent.pdf(x, kappa, dim))

    return {
        "norm": quad(P),
        "mean": quad(lambda x: x * P(x)),
        "U": quad(lambda x: x**p * P(x)),
        "S": quad(lambda x: -P(x) * float(maxent.log_pdf(x, kappa, dim))),
    }


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kappa", KAPPAS)
def test_constraints_hold_by_independent_quadrature(kappa, dim):
    m = independent_moments(kappa, dim)
    sol = maxent.solve(kappa, dim)
    assert m["norm"] == pytest.approx(1.0, rel=1e-11, abs=0)
    assert m["mean"] == pytest.approx(1.0, rel=1e-11, abs=0)
    assert m["U"] == pytest.approx(sol.U, rel=1e-11, abs=0)
    assert m["S"] == pytest.approx(sol.S, rel=1e-9, abs=1e-11)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kappa", [1e-4, 1e4])
def test_no_overflow_or_nan_at_extreme_kappa(kappa, dim):
    sol = maxent.solve(kappa, dim)
    for name in ("shift", "log_A", "S", "U", "variance", "residual_mean", "rel_error"):
        assert math.isfinite(getattr(sol, name)), name
    assert not math.isnan(sol.A)
    if sol.A_out_of_range:  # 2D kappa=1e-4: A ~ e^2500; 3D kappa=1e4: A ~ e^-6666
        assert sol.A in (0.0, math.inf)
    else:
        assert sol.A == pytest.approx(math.exp(sol.log_A), rel=1e-15)
    x = np.linspace(0, 10, 101)
    lp = maxent.log_pdf(x, kappa, dim)
    assert not np.any(np.isnan(lp)) and np.all(lp < np.inf)


def test_small_kappa_2d_values_from_print_magnitude():
    # Table I, kappa = 0.01: A ~ 1e10, f0 ~ -48 (the reason log space is needed)
    sol = maxent.solve(0.01, 2)
    assert sol.shift == pytest.approx(-48.0365, abs=5e-5)
    assert 1e10 < sol.A < 1.1e10
    assert maxent.solve(1e-4, 2).A_out_of_range


@pytest.mark.parametrize("dim", [2, 3])
def test_exponential_limit(dim):
    """kappa -> 0: P -> e^-x, S -> 1, U -> 2 (2D) or Gamma(8/3) (3D)."""
    u0 = 2.0 if dim == 2 else gamma(8.0 / 3.0)
    assert maxent.exponential_limit(dim)["U"] == pytest.approx(u0, rel=1e-15)
    for kappa in (1e-4, 1e-3):
        sol = maxent.solve(kappa, dim)
        assert abs(sol.S - 1.0) < 10 * kappa**2
        assert 0 < u0 - sol.U < 10 * kappa
        x = np.linspace(0, 5, 11)
        np.testing.assert_allclose(maxent.pdf(x, kappa, dim), np.exp(-x), rtol=30 * kappa)


@pytest.mark.parametrize("dim", [2, 3])
def test_gaussian_limit_entropy(dim):
    """kappa -> inf: S -> 1/2 ln(pi e / kappa_eff), kappa_eff = kappa (2D), 5 kappa/9 (3D)."""
    dev = [maxent.solve(k, dim).S - maxent.gaussian_limit_entropy(k, dim) for k in (1e2, 1e3, 1e4)]
    if dim == 2:  # truncation at x = 0 is exponentially small
        assert max(map(abs, dev)) < 1e-13
    else:  # anharmonic correction ~ -1/(12 kappa)
        for k, d in zip((1e2, 1e3, 1e4), dev):
            assert abs(d) < 0.2 / k
        assert abs(dev[2]) < abs(dev[1]) / 5 < abs(dev[0]) / 25
    # a wrong curvature (kappa_eff = kappa in 3D) must be far off
    if dim == 3:
        assert abs(maxent.solve(1e4, 3).S - maxent.gaussian_limit_entropy(1e4, 2)) > 0.2
    sol = maxent.solve(1e4, dim)
    assert sol.U == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("dim,kappa", [(2, 1e-4), (2, 0.3), (2, 10.0), (3, 1e-4), (3, 1.0), (3, 1e4)])
def test_against_mpmath_reference(dim, kappa):
    ref = maxent.reference_solution(kappa, dim, dps=32)
    sol = maxent.solve(kappa, dim)
    assert abs(float(ref["residual_mean"])) < 1e-25
    errs = {
        "shift": abs(sol.shift - float(ref["shift"])) / abs(float(ref["shift"])),
        "log_A": abs(sol.log_A - float(ref["log_A"])),
        "S": abs(sol.S - float(ref["S"])) / abs(float(ref["S"])),
        "U": abs(sol.U - float(ref["U"])) / float(ref["U"]),
    }
    for name, err in errs.items():
        assert err <= 1e-10, (name, err)
        assert err <= max(10 * sol.rel_error, 1e-14), (name, err, sol.rel_error)


@pytest.mark.parametrize("dim", [2, 3])
def test_entropy_and_energy_decrease_with_kappa(dim):
    sols = maxent.solve_table(np.logspace(-2, 2, 30), dim)
    S = np.array([s.S for s in sols])
    U = np.array([s.U for s in sols])
    assert np.all(np.diff(S) < 0) and np.all(np.diff(U) < 0)
    assert np.all(S <= 1.0) and np.all(U >= 1.0)  # max-entropy bound; Jensen <x^p> >= <x>^p


def test_table_entries_that_agree_with_print():
    """Rows where the 2003 print is consistent with ours to all printed digits (sanity)."""
    s2 = maxent.solve(1.0, 2)
    assert (round(s2.shift, 6), round(s2.A, 6), round(s2.S, 6), round(s2.U, 5)) == (
        0.843156,
        0.638622,
        0.816198,
        1.34316,
    )
    s3 = maxent.solve(0.5, 3)
    assert (round(s3.shift, 6), round(s3.A, 6), round(s3.S, 6), round(s3.U, 5)) == (
        0.220947,
        0.663589,
        0.965903,
        1.33257,
    )


def test_pdf_vectorised_and_zero_below_zero():
    x = np.array([-1.0, 0.0, 0.5, 2.0])
    for dim in (2, 3):
        p = maxent.pdf(x, 0.7, dim)
        assert p.shape == x.shape and p[0] == 0.0 and np.all(p[1:] > 0)
        np.testing.assert_allclose(np.log(p[1:]), maxent.log_pdf(x[1:], 0.7, dim), rtol=1e-14)


def test_solutions_are_cached():
    assert maxent.solve(0.7, 3) is maxent.solve(0.7, 3)
    assert maxent.solve(0.7, 3, n_quad=48) is not maxent.solve(0.7, 3)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_bad_kappa_rejected(bad):
    with pytest.raises(ValueError):
        maxent.solve(bad, 2)
    with pytest.raises(ValueError):
        maxent.solve(1.0, 4)


def test_disagreement_explanations():
    rows = [
        ["6", "0.999713", "1.38253", "0.174389", "1.08319"],  # A transposed in print
        ["1", "0.843156", "0.638622", "0.816198", "1.34316"],
    ]  # agrees everywhere
    d = theory_report.disagreements(rows, 2, "I")
    assert set(d["kappa"]) == {6.0}
    cat = dict(zip(d["quantity"], d["category"]))
    assert cat["A"] == "OCR/typesetting digit error"
    assert "f0" not in cat
    # a printed U above the kappa -> 0 bound is flagged as impossible
    d = theory_report.disagreements([["0.01", "-48.0365", "1.03028e10", "0.999823", "2.10601"]], 2)
    assert "bound" in d.set_index("quantity").loc["U", "explanation"]
