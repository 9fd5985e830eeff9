"""Tests of mechtemp.analysis.fit (kappa by LSQ and MLE, bootstrap CIs) and of theta in mechtemp.analysis.summary.

Synthetic forces are drawn from the model itself (inverse CDF), renormalised by their sample
mean as the simulated forces are; both estimators must recover the kappa they were drawn with.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mechtemp.analysis import fit
from mechtemp.analysis.summary import overlap_from_force, theta_columns
from mechtemp.core.units import reduced_modulus
from mechtemp.dem import contact
from mechtemp.theory import maxent, work

EDGES = np.linspace(0.0, 6.0, 31)


def _sample(kappa, dim, n, seed):
    x = fit.sample_model(kappa, dim, n, np.random.default_rng(seed))
    return x / x.mean()


def test_sampler_matches_model_moments():
    for dim in (2, 3):
        x = fit.sample_model(0.7, dim, 200_000, np.random.default_rng(0))
        sol = maxent.solve(0.7, dim)
        assert x.mean() == pytest.approx(1.0, abs=0.01)
        assert fit.energy_statistic(x, dim).mean() == pytest.approx(sol.U, rel=0.01)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kappa", [0.2, 0.7, 2.0])
def test_lsq_and_mle_recover_kappa_within_ci(dim, kappa):
    x = _sample(kappa, dim, 8000, seed=int(100 * kappa) + dim)
    r = fit.fit_kappa([x[:4000], x[4000:]], dim, EDGES, n_boot=40 if dim == 3 else 60, seed=1)
    for key in ("mle", "lsq"):
        f = r[key]
        assert f.kappa_lo < f.kappa < f.kappa_hi
        # the truth inside the interval widened by a third of its width (30-60 replicates only)
        w = f.kappa_hi - f.kappa_lo
        assert f.kappa_lo - w / 3 <= kappa <= f.kappa_hi + w / 3, (key, f.kappa, f.kappa_lo, f.kappa_hi)
        assert abs(math.log(f.kappa / kappa)) < 0.35
        assert not f.at_bound
    # MLE is the more efficient estimator: its interval is not wider than LSQ's by much
    assert (r["mle"].kappa_hi - r["mle"].kappa_lo) < 1.5 * (r["lsq"].kappa_hi - r["lsq"].kappa_lo)


def test_mle_ci_covers_truth_in_most_repeats():
    kappa, hits, repeats = 0.5, 0, 12
    for rep in range(repeats):
        x = _sample(kappa, 2, 3000, seed=1000 + rep)
        k = fit.fit_mle(x, 2).kappa
        boot = fit.bootstrap_kappa([x], lambda xx: fit.fit_mle(xx, 2).kappa, n_boot=80, seed=rep)
        lo, hi = np.quantile(boot, [0.025, 0.975])
        assert lo < k < hi
        hits += lo <= kappa <= hi
    assert hits >= 9  # nominal 95 %: P(hits <= 8 of 12) ~ 2e-3


def _reference_percentile_bootstrap(sets, estimator, n_boot, seed, level):
    """An independent percentile bootstrap by hand (how fit.py did it before scipy.stats.bootstrap):
    every set resampled with replacement and renormalised by its own mean, pooled, refitted."""
    rng = np.random.default_rng(seed)
    reps = np.array(
        [estimator(fit.pool_normalised([f[rng.integers(0, f.size, f.size)] for f in sets])) for _ in range(n_boot)]
    )
    a = 0.5 * (1.0 - level)
    return reps, np.quantile(reps, [a, 1.0 - a])


def test_scipy_bootstrap_interval_agrees_with_a_hand_written_one():
    """Both percentile bootstraps on the same two sets of 10k forces (kappa = 0.2, the paper's 2D
    value): the interval ends differ by less than 4 x the Monte-Carlo error of a difference of two
    independent 2.5 % quantiles of n_boot replicates, sqrt(2 a (1 - a) / n_boot) / phi(z_a) x sd."""
    from scipy.stats import norm

    n_boot, level = 400, 0.95
    x = _sample(0.2, 2, 20_000, seed=2003)
    sets = [3e-3 * x[:10_000], 5e-3 * x[10_000:]]  # raw forces of two packings, any units
    r = fit.fit_kappa(sets, 2, EDGES, n_boot=n_boot, seed=[2003, 0])["mle"]
    reps, (lo, hi) = _reference_percentile_bootstrap(sets, lambda xx: fit.fit_mle(xx, 2).kappa, n_boot, 17, level)
    assert r.boot.shape == (n_boot,) and r.ci_level == level
    sd = np.std(np.log(reps), ddof=1)
    a = 0.5 * (1 - level)
    mc = math.sqrt(2 * a * (1 - a) / n_boot) / norm.pdf(norm.ppf(a)) * sd  # in ln kappa
    assert abs(math.log(r.kappa_lo / lo)) < 4 * mc and abs(math.log(r.kappa_hi / hi)) < 4 * mc, (r, lo, hi, mc)
    # the spread itself: sd of ln kappa from n_boot replicates has relative error 1 / sqrt(2 n_boot)
    assert r.kappa_se / r.kappa == pytest.approx(sd, rel=4 * math.sqrt(2 / (2 * n_boot)))
    assert r.kappa_lo < r.kappa < r.kappa_hi


def test_bootstrap_resamples_each_set_separately_and_is_seeded():
    x = _sample(0.7, 2, 3000, seed=4)
    sets = [x[:1000], 7.0 * x[1000:2500], x[2500:]]
    # within each replicate the first set occupies the first 1000 values and has mean 1 on its own
    first = fit.bootstrap_kappa(sets, lambda xx: xx[:1000].mean(), n_boot=20, seed=5)
    assert first == pytest.approx(np.ones(20), abs=1e-12)
    b1 = fit.bootstrap_kappa(sets, lambda xx: fit.fit_mle(xx, 2).kappa, n_boot=30, seed=[2003, 1])
    b2 = fit.bootstrap_kappa(sets, lambda xx: fit.fit_mle(xx, 2).kappa, n_boot=30, seed=[2003, 1])
    b3 = fit.bootstrap_kappa(sets, lambda xx: fit.fit_mle(xx, 2).kappa, n_boot=30, seed=[2003, 2])
    assert np.array_equal(b1, b2) and not np.array_equal(b1, b3)
    # a set of one contact is carried unchanged (scipy needs two or more per sample)
    b = fit.bootstrap_kappa([x[:1000], x[1000:1001]], lambda xx: xx[-1], n_boot=5, seed=1)
    assert b == pytest.approx(np.ones(5))
    r = fit.fit_kappa(sets, 2, EDGES, n_boot=0)
    assert np.isnan(r["mle"].kappa_lo) and r["mle"].boot.size == 0


@pytest.mark.parametrize("dim", [2, 3])
def test_mle_matches_model_energy(dim):
    """With mean x = 1, the MLE is the kappa whose model energy U equals the sample mean of T(x)."""
    x = _sample(1.3, dim, 5000, seed=7)
    f = fit.fit_mle(x, dim)
    assert maxent.solve(f.kappa, dim).U == pytest.approx(fit.energy_statistic(x, dim).mean(), rel=1e-6)
    # and it is a minimum of -ln L
    stats = fit.sufficient_statistics(x, dim)
    nll = fit.neg_log_likelihood(f.kappa, stats, dim)
    assert nll < fit.neg_log_likelihood(f.kappa * 1.05, stats, dim)
    assert nll < fit.neg_log_likelihood(f.kappa / 1.05, stats, dim)


def _bounded_minimiser_mle(x, dim, bounds=fit.KAPPA_BOUNDS):
    """The MLE the old way: bounded Brent on -ln L / n over ln kappa (tighter than it ran)."""
    from scipy.optimize import minimize_scalar

    stats = fit.sufficient_statistics(x, dim)
    lo, hi = np.log(bounds)
    r = minimize_scalar(
        lambda u: fit.neg_log_likelihood(math.exp(u), stats, dim),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10, "maxiter": 500},
    )
    return math.exp(r.x)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kappa", [0.05, 0.2, 0.7, 2.0, 8.0])
def test_mle_root_equals_the_likelihood_minimum(dim, kappa):
    """brentq on U(kappa) = mean T gives the kappa that minimises -ln L, to the minimiser's precision."""
    x = _sample(kappa, dim, 4000, seed=int(37 * kappa) + dim)
    f = fit.fit_mle(x, dim)
    assert not f.at_bound and f.n_eval < 60
    assert f.kappa == pytest.approx(_bounded_minimiser_mle(x, dim), rel=1e-6)
    assert maxent.solve(f.kappa, dim).U == pytest.approx(fit.energy_statistic(x, dim).mean(), rel=1e-11)
    assert f.objective == pytest.approx(fit.neg_log_likelihood(f.kappa, fit.sufficient_statistics(x, dim), dim))


@pytest.mark.parametrize("dim,kappa", [(2, 0.2), (2, 1.0), (3, 0.7), (3, 1.7)])
def test_mle_recovers_kappa_within_its_statistical_error(dim, kappa):
    """On 40k forces drawn with a known kappa, |ln(kappa_hat / kappa)| < 4 sigma, sigma the delta-method
    error of kappa_hat = U^-1(mean T(x / x-bar)): the influence of one force is
    (T - U) - (e U)(x - 1), e = 2 (2D) or 5/3 (3D), divided by dU / d ln kappa."""
    n = 40_000
    x = _sample(kappa, dim, n, seed=int(10 * kappa) + 5 * dim)
    k = fit.fit_mle(x, dim).kappa
    U = maxent.solve(kappa, dim).U
    h = 1e-4
    dU = (maxent.solve(kappa * math.exp(h), dim).U - maxent.solve(kappa * math.exp(-h), dim).U) / (2 * h)
    e = 2.0 if dim == 2 else 5.0 / 3.0
    psi = (fit.energy_statistic(x, dim) - U) - e * U * (x - 1.0)
    sigma = np.std(psi) / math.sqrt(n) / abs(dU)
    assert 0.002 < sigma < 0.05
    assert abs(math.log(k / kappa)) < 4 * sigma, (k, kappa, sigma)


def test_mle_bracket_is_checked_and_unnormalised_data_refused(monkeypatch):
    x = _sample(0.7, 2, 2000, seed=3)
    with pytest.raises(ValueError, match="mean 1"):
        fit.fit_mle(2.0 * x, 2)
    with pytest.raises(ValueError, match="increasing"):
        fit.fit_mle(x, 2, bounds=(10.0, 0.1))
    with pytest.raises(ValueError, match="finite"):
        fit.score_root(float("nan"), 2)
    # a model energy that rose with kappa could not bracket the root: a clear error, not a bound
    from types import SimpleNamespace

    monkeypatch.setattr(fit.maxent, "solve", lambda k, dim, n_quad=None: SimpleNamespace(U=1.0 + k))
    with pytest.raises(ValueError, match="cannot bracket the MLE"):
        fit.score_root(1.5, 2, bounds=(0.1, 10.0))


@pytest.mark.parametrize("dim", [2, 3])
def test_mle_exponential_limit(dim):
    """Exponential (Maxwell-Boltzmann) forces: kappa -> 0; broader data: on the lower bound."""
    n = 20000
    x = -np.log1p(-(np.arange(n) + 0.5) / n)  # exact exponential quantiles
    x /= x.mean()
    f = fit.fit_mle(x, dim)
    assert f.kappa < 0.02
    wide = np.random.default_rng(3).gamma(0.5, size=n)  # <x^2> = 3 > 2 = exponential value
    g = fit.fit_mle(wide / wide.mean(), dim, bounds=(1e-3, 1e3))
    assert g.at_bound and g.kappa == pytest.approx(1e-3, rel=1e-3)


@pytest.mark.parametrize("weighting", fit.WEIGHTINGS)
def test_lsq_weightings_recover_kappa(weighting):
    x = _sample(0.7, 2, 40000, seed=11)
    c, _ = np.histogram(x, EDGES)
    f = fit.fit_lsq(c, EDGES, x.size, 2, weighting=weighting)
    assert f.kappa == pytest.approx(0.7, rel=0.12)
    with pytest.raises(ValueError):
        fit.fit_lsq(c, EDGES, x.size, 2, weighting="chi")


def test_bin_model_is_bin_average():
    for dim in (2, 3):
        e = np.linspace(0, 12, 61)
        m = fit.bin_model(e, 0.4, dim)
        assert np.sum(m * np.diff(e)) == pytest.approx(1.0, abs=1e-4)
        fine = np.linspace(0.4, 0.6, 20001)
        assert m[2] == pytest.approx(np.trapezoid(maxent.pdf(fine, 0.4, dim), fine) / 0.2, rel=1e-6)


def test_fit_speed_20k_forces():
    """A fit on 20k forces takes well under a second (the bootstrap is n_boot times that)."""
    import time

    x = _sample(0.7, 3, 20000, seed=5)
    t = time.perf_counter()
    fit.fit_mle(x, 3)
    c, _ = np.histogram(x, EDGES)
    fit.fit_lsq(c, EDGES, x.size, 3)
    assert time.perf_counter() - t < 5.0  # ~0.05 s alone; margin for a loaded machine


# --------------------------------------------------------------------------- theta, Eqs. 12-16
def test_theta_scaling_and_prefactors():
    Es = reduced_modulus(1.0, 0.3)
    assert Es == pytest.approx(1 / (2 * (1 - 0.09)))
    k, f, R = 0.2, 3e-3, 0.5
    th2, xi2 = theta_columns(k, f, 2, nu=0.3)
    assert th2 == pytest.approx(2 * f**2 / (3 * math.pi * Es * k), rel=1e-14)  # Eq. (12)
    assert xi2 == pytest.approx(2 / (3 * math.pi * Es * k), rel=1e-14)  # Eq. (14)
    assert theta_columns(k, 2 * f, 2)[0] / th2 == pytest.approx(4.0)  # theta ~ fbar^2
    assert theta_columns(k, f, 2, prefactor_2d="derived")[0] / th2 == pytest.approx(1.5)
    th3, xi3 = theta_columns(k, f, 3, nu=0.3, R=R)
    assert xi3 == pytest.approx(2 / (5 * R * k) * (3 * R / (8 * Es)) ** (2 / 3), rel=1e-14)  # Eq. (16)
    assert th3 == pytest.approx(xi3 * f ** (5 / 3), rel=1e-14)  # Eq. (15)
    assert theta_columns(k, 2 * f, 3)[0] / th3 == pytest.approx(2 ** (5 / 3))
    assert theta_columns(2 * k, f, 3)[0] / th3 == pytest.approx(0.5)
    assert work.theta_2d(k, f, Es) == pytest.approx(th2)


@pytest.mark.parametrize("law", ["paper2d", "linear2d", "paper3d", "hertz3d"])
def test_overlap_from_force_inverts_contact_law(law):
    Es, R = reduced_modulus(1.0, 0.3), 0.5
    lid = contact.LAWS[law]
    for delta in (1e-5, 1e-3, 0.05):
        f = contact.pair_force(lid, 2 * R - delta, R, R, Es)
        assert overlap_from_force(f, law, R, Es) == pytest.approx(delta, rel=1e-6)
