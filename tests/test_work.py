"""W(f) of Eqs. (7) and (10): exact vs stable forms, symbolic small-force limits, W = int f dr,
and theta (Eqs. 12-16)."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy import integrate

from mechtemp.theory import work

R, ESTAR = 1.5, 0.55  # d = 3 length units; E_* = 1/(2(1-0.3^2)) in units of E


# --------------------------------------------------------------------------- symbolic
f, a, Rs, E = sp.symbols("f a R E_star", positive=True)


def symbolic_work(force_of_a):
    """W = int_0^a f(a') (-dr/da') da' with r = 2 sqrt(R^2 - a'^2)."""
    ap = sp.symbols("ap", positive=True)
    r = 2 * sp.sqrt(Rs**2 - ap**2)
    return sp.integrate(force_of_a.subs(a, ap) * (-sp.diff(r, ap)), (ap, 0, a))


def test_eq7_follows_from_the_2d_contact_law():
    W = symbolic_work(sp.pi * E * a**2 / (2 * Rs))  # Eq. (6), R* = R/2
    eq7 = 2 * sp.pi * E / 3 * (Rs**2 - (Rs * f / (sp.pi * E) + Rs**2) * sp.sqrt(1 - 2 * f / (sp.pi * E * Rs)))
    a_of_f = sp.sqrt(2 * Rs * f / (sp.pi * E))
    diff = (W.subs(a, a_of_f) - eq7).subs({Rs: sp.Rational(3, 2), E: sp.Rational(11, 20)})
    for fv in (sp.Rational(1, 100), sp.Rational(1, 3), 1):
        assert abs(sp.N(diff.subs(f, fv), 30)) < 1e-25


def test_2d_small_force_limit_printed_prefactor_fails():
    """Series of the exact Eq. (7) in f: W = f^2/(pi E_*) + O(f^3); the printed 2 f^2/(3 pi E_*)
    is 2/3 of that."""
    eq7 = 2 * sp.pi * E / 3 * (Rs**2 - (Rs * f / (sp.pi * E) + Rs**2) * sp.sqrt(1 - 2 * f / (sp.pi * E * Rs)))
    series = sp.series(eq7, f, 0, 3).removeO()
    lead = sp.simplify(series)
    assert sp.simplify(lead - f**2 / (sp.pi * E)) == 0
    assert sp.simplify(lead - 2 * f**2 / (3 * sp.pi * E)) != 0
    assert sp.simplify(lead / (2 * f**2 / (3 * sp.pi * E))) == sp.Rational(3, 2)
    assert work.work_prefactor_2d("derived") == pytest.approx(float(lead / f**2 * E), rel=1e-15)
    assert work.work_prefactor_2d("paper") == pytest.approx(2 / (3 * math.pi), rel=1e-15)


def test_eq10_and_its_3d_small_force_limit_holds():
    W = symbolic_work(8 * E * a**3 / (3 * Rs))  # Eq. (9), R* = R/2
    eq10 = (
        2
        * E
        / (3 * Rs)
        * (3 * Rs**4 * sp.atan(a / sp.sqrt(Rs**2 - a**2)) - a * sp.sqrt(Rs**2 - a**2) * (3 * Rs**2 + 2 * a**2))
    )
    num = {Rs: sp.Rational(3, 2), E: sp.Rational(11, 20)}
    for av in (sp.Rational(1, 10), sp.Rational(1, 2), sp.Rational(7, 5)):
        assert abs(sp.N((W - eq10).subs(num).subs(a, av), 30)) < 1e-25
    lead = sp.series(eq10, a, 0, 6).removeO()
    assert sp.simplify(lead - 16 * E * a**5 / (15 * Rs**2)) == 0
    printed = sp.Rational(2, 5) / Rs * (3 * Rs / (8 * E)) ** sp.Rational(2, 3) * f ** sp.Rational(5, 3)
    a_of_f = (3 * Rs * f / (8 * E)) ** sp.Rational(1, 3)
    assert sp.simplify(lead.subs(a, a_of_f) - printed) == 0
    assert work.work_prefactor_3d(R, ESTAR) == pytest.approx(
        float((printed / f ** sp.Rational(5, 3)).subs({Rs: R, E: ESTAR})), rel=1e-14
    )


# --------------------------------------------------------------------------- numerics
def test_2d_stable_form_matches_eq7_and_small_force_series():
    f_max = math.pi * ESTAR * R / 2
    fs = f_max * np.array([1e-3, 0.1, 0.5, 0.9, 1.0])
    np.testing.assert_allclose(work.work_2d(fs, R, ESTAR), work.work_2d_eq7(fs, R, ESTAR), rtol=1e-10)
    tiny = f_max * np.array([1e-12, 1e-9, 1e-6])
    ratio = work.work_2d(tiny, R, ESTAR) / work.work_small_force_2d(tiny, ESTAR, "derived")
    np.testing.assert_allclose(ratio, 1.0, rtol=1e-5)
    # the print's prefactor is off by 3/2 at small f
    ratio_paper = work.work_2d(tiny, R, ESTAR) / work.work_small_force_2d(tiny, ESTAR, "paper")
    np.testing.assert_allclose(ratio_paper, 1.5, rtol=1e-5)
    # the naive Eq. (7) loses everything there (why the stable form exists)
    assert work.work_2d_eq7(1e-12, R, ESTAR) != pytest.approx(float(work.work_2d(1e-12, R, ESTAR)), rel=0.1, abs=0)


def test_3d_series_matches_closed_form_and_mpmath():
    import mpmath as mp

    f_max = 8 * ESTAR * R**2 / 3
    fs = f_max * np.array([1e-9, 1e-6, 1e-3, 0.3, 0.353, 0.354, 0.36, 0.7, 1.0])  # u = 1/2 at ~0.354
    w = work.work_3d(fs, R, ESTAR)
    with mp.workdps(40):
        for fv, wv in zip(fs, w):
            av = mp.cbrt(3 * mp.mpf(R) * mp.mpf(fv) / (8 * mp.mpf(ESTAR)))
            s = mp.sqrt(R**2 - av**2)
            ref = 2 * ESTAR / (3 * mp.mpf(R)) * (3 * mp.mpf(R) ** 4 * mp.atan2(av, s) - av * s * (3 * R**2 + 2 * av**2))
            assert float(abs(wv - ref) / ref) < 1e-13
    mid = fs[3:]
    np.testing.assert_allclose(w[3:], work.work_3d_eq10(mid, R, ESTAR), rtol=1e-12)
    tiny = f_max * np.array([1e-12, 1e-9])
    np.testing.assert_allclose(work.work_3d(tiny, R, ESTAR) / work.work_small_force_3d(tiny, R, ESTAR), 1.0, rtol=1e-5)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("frac", [1e-4, 0.05, 0.5, 0.95])
def test_work_is_the_integral_of_force_over_approach(dim, frac):
    """W(f) = int_r^{2R} f(r') dr' with f(r') from the contact law and a(r') = sqrt(R^2 - r'^2/4).

    Integrated over the approach delta = 2R - r', with a^2 = (delta/2)(2R - delta/2) (no
    cancellation at small delta)."""
    a_f = frac * R
    if dim == 2:
        force = lambda a: math.pi * ESTAR * a * a / (2 * R)  # noqa: E731
        W = work.work_2d
    else:
        force = lambda a: 8 * ESTAR * a**3 / (3 * R)  # noqa: E731
        W = work.work_3d
    delta_f = 2 * a_f * a_f / (R + math.sqrt(R * R - a_f * a_f))  # = 2R - r, stably
    val, _ = integrate.quad(
        lambda d: force(math.sqrt(0.5 * d * (2 * R - 0.5 * d))), 0.0, delta_f, epsabs=0, epsrel=1e-13
    )
    assert float(W(force(a_f), R, ESTAR)) == pytest.approx(val, rel=1e-11)


def test_theta_and_xi():
    kappa, fbar = 0.2, 3e-3
    th = work.theta_2d(kappa, fbar, ESTAR, "paper")
    assert th == pytest.approx(2 * fbar**2 / (3 * math.pi * ESTAR * kappa), rel=1e-15)  # Eq. (12)
    assert work.theta_2d(kappa, fbar, ESTAR, "derived") == pytest.approx(1.5 * th, rel=1e-15)
    assert work.xi_2d(kappa, ESTAR) * fbar**2 == pytest.approx(th, rel=1e-15)  # Eqs. (13)-(14)
    th3 = work.theta_3d(0.7, fbar, ESTAR, R)
    xi3 = 2 / (5 * R * 0.7) * (3 * R / (8 * ESTAR)) ** (2 / 3)  # Eq. (16)
    assert th3 == pytest.approx(xi3 * fbar ** (5 / 3), rel=1e-14)  # Eq. (15)
    # theta is the temperature of P ∝ exp(-W_small(f)/theta): kappa = c fbar^p / theta
    assert work.work_small_force_2d(fbar, ESTAR, "paper") / th == pytest.approx(kappa, rel=1e-14)
    assert work.work_small_force_3d(fbar, R, ESTAR) / th3 == pytest.approx(0.7, rel=1e-14)
    np.testing.assert_allclose(work.theta_2d(np.array([0.2, 0.4]), fbar, ESTAR), [th, th / 2], rtol=1e-15)


def test_bad_inputs_rejected():
    with pytest.raises(ValueError):
        work.work_2d(-1.0, R, ESTAR)
    with pytest.raises(ValueError):
        work.work_2d(math.pi * ESTAR * R, R, ESTAR)  # a > R
    with pytest.raises(ValueError):
        work.work_3d(1.0, -R, ESTAR)
    with pytest.raises(ValueError):
        work.work_prefactor_2d("printed")
