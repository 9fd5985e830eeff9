"""Contact laws: force against the analytic law, energy = integral of the force, stiffness
= derivative of the force, the wall as the infinite-radius limit (both dims, unequal radii)."""

import mpmath as mp
import numpy as np
import pytest

from mechtemp.dem import contact as C

mp.mp.dps = 40
ES = 0.5494505494505495  # E_*/E for nu = 0.3


def mp_force(law, r, R1, R2, Es=ES):
    """Independent high-precision statement of each law (naive lens geometry at 40 digits)."""
    r, R1, R2, Es = (mp.mpf(v) for v in (r, R1, R2, Es))
    delta = R1 + R2 - r
    if delta <= 0:
        return mp.mpf(0)
    Rs = R1 * R2 / (R1 + R2)
    if law == C.LINEAR2D:
        return mp.pi / 2 * Es * delta
    if law == C.HERTZ3D:
        return mp.mpf(4) / 3 * Es * mp.sqrt(Rs) * delta**1.5
    d1 = (r**2 + R1**2 - R2**2) / (2 * r)
    a2 = R1**2 - d1**2
    if law == C.PAPER2D:
        return mp.pi * Es * a2 / (4 * Rs)
    return 4 * Es * a2**1.5 / (3 * Rs)


def mp_wall_force(law, h, R, Es=ES):
    h, R, Es = mp.mpf(h), mp.mpf(R), mp.mpf(Es)
    delta = R - h
    if delta <= 0:
        return mp.mpf(0)
    if law == C.LINEAR2D:
        return mp.pi / 2 * Es * delta
    if law == C.HERTZ3D:
        return mp.mpf(4) / 3 * Es * mp.sqrt(R) * delta**1.5
    a2 = R**2 - h**2
    if law == C.PAPER2D:
        return mp.pi * Es * a2 / (4 * R)
    return 4 * Es * a2**1.5 / (3 * R)


LAWS = [C.PAPER2D, C.LINEAR2D, C.PAPER3D, C.HERTZ3D]
RADII = [(0.5, 0.5), (0.45, 0.55), (0.55, 0.3)]
OVERLAPS = [1e-9, 1e-6, 1e-3, 0.05, 0.15]


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("R1,R2", RADII)
@pytest.mark.parametrize("delta", OVERLAPS)
def test_pair_force_and_energy_against_analytic_law(law, R1, R2, delta):
    r = R1 + R2 - delta
    f, W = C.pair_force_energy(law, r, R1, R2, ES)
    f_ref = mp_force(law, r, R1, R2)
    # energy is the integral of the force over the approach, W = int_r^{R1+R2} f dr'
    W_ref = mp.quad(lambda s: mp_force(law, s, R1, R2), [mp.mpf(r), mp.mpf(R1) + mp.mpf(R2)])
    # the float64 r itself carries a relative error ~1e-16 / delta in the overlap
    tol = 1e-12 + 4e-16 * (R1 + R2) / delta
    assert f == pytest.approx(float(f_ref), rel=tol)
    assert W == pytest.approx(float(W_ref), rel=tol)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("R", [0.45, 0.5, 0.55])
@pytest.mark.parametrize("delta", OVERLAPS)
def test_wall_force_and_energy_against_analytic_law(law, R, delta):
    h = R - delta
    f, W = C.wall_force_energy(law, h, R, ES)
    W_ref = mp.quad(lambda s: mp_wall_force(law, s, R), [mp.mpf(h), mp.mpf(R)])
    tol = 1e-12 + 4e-16 * R / delta
    assert f == pytest.approx(float(mp_wall_force(law, h, R)), rel=tol)
    assert W == pytest.approx(float(W_ref), rel=tol)


@pytest.mark.parametrize("law", LAWS)
def test_wall_is_the_infinite_radius_limit_of_a_pair(law):
    R, delta, R2 = 0.5, 1e-3, 1e7
    f_pair, W_pair = C.pair_force_energy(law, R + R2 - delta, R, R2, ES)
    f_wall, W_wall = C.wall_force_energy(law, R - delta, R, ES)
    assert f_pair == pytest.approx(f_wall, rel=1e-6)
    assert W_pair == pytest.approx(W_wall, rel=1e-6)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("R1,R2", RADII)
def test_stiffness_is_the_derivative_of_the_force(law, R1, R2):
    for delta in (1e-4, 1e-2, 0.1):
        r = R1 + R2 - delta
        k = C.pair_stiffness(law, r, R1, R2, ES)
        k_ref = mp.diff(lambda s: mp_force(law, s, R1, R2), mp.mpf(r)) * -1
        assert k == pytest.approx(float(k_ref), rel=1e-9)
        h = R1 - delta
        kw = C.wall_stiffness(law, h, R1, ES)
        kw_ref = -mp.diff(lambda s: mp_wall_force(law, s, R1), mp.mpf(h))
        assert kw == pytest.approx(float(kw_ref), rel=1e-9)


def test_small_overlap_limits_relate_the_laws():
    """paper2d -> linear2d as delta -> 0; paper3d = 2^{3/2} x hertz3d at equal overlap."""
    R = 0.5
    for delta in (1e-8, 1e-6):
        f2, _ = C.pair_force_energy(C.PAPER2D, 2 * R - delta, R, R, ES)
        fl, _ = C.pair_force_energy(C.LINEAR2D, 2 * R - delta, R, R, ES)
        assert f2 / fl == pytest.approx(1.0, abs=2 * delta)
        fp, _ = C.pair_force_energy(C.PAPER3D, 2 * R - delta, R, R, ES)
        fh, _ = C.pair_force_energy(C.HERTZ3D, 2 * R - delta, R, R, ES)
        assert fp / fh == pytest.approx(2**1.5, rel=3 * delta)


def test_paper3d_energy_is_continuous_across_series_switch():
    R = 0.5
    a2 = 0.25 * R * R  # the switch between series and closed form
    lo = C._paper3d_energy_term(a2 * (1 - 1e-12), R)
    hi = C._paper3d_energy_term(a2 * (1 + 1e-12), R)
    assert lo == pytest.approx(hi, rel=1e-11)


@pytest.mark.parametrize("law", LAWS)
def test_laws_are_symmetric_in_the_radii_to_the_last_bit(law):
    """Force, energy and stiffness are the same bits with the radii swapped, so a pair's law is
    evaluated once for both grains (the naive formulas differ in the last bit for about 40 % of
    unequal pairs of the lens laws)."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        R1, R2 = rng.uniform(0.3, 0.6, 2)
        r = (R1 + R2) * (1.0 - 10.0 ** rng.uniform(-9, -1))
        assert C.pair_force_energy(law, r, R1, R2, ES) == C.pair_force_energy(law, r, R2, R1, ES)
        assert C.pair_force(law, r, R1, R2, ES) == C.pair_force(law, r, R2, R1, ES)
        assert C.pair_stiffness(law, r, R1, R2, ES) == C.pair_stiffness(law, r, R2, R1, ES)


def test_no_force_without_overlap():
    for law in LAWS:
        assert C.pair_force_energy(law, 1.0 + 1e-12, 0.5, 0.5, ES) == (0.0, 0.0)
        assert C.wall_force_energy(law, 0.5, 0.5, ES) == (0.0, 0.0)


def test_law_lookup_checks_dimension():
    assert C.law_id("paper2d", 2) == C.PAPER2D
    with pytest.raises(ValueError, match="3D law"):
        C.law_id("hertz3d", 2)
    with pytest.raises(ValueError, match="unknown contact law"):
        C.law_id("hooke", 2)
