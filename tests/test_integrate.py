"""Velocity Verlet: energy conservation with error O(dt^2), momentum and damping."""

import numpy as np
import pytest
from conftest import jammed_gas

from mechtemp.dem import contact as C
from mechtemp.dem.integrate import MDState, VelocityVerlet

ES = 0.55


def energy_drift(law, dim, dt, T, seed=0):
    rng = np.random.default_rng(seed)
    x, rad, walls = jammed_gas(rng, 64, dim)
    md = VelocityVerlet(rad, walls, law, ES)
    s = MDState(x.copy(), rng.normal(0, 0.05, x.shape))
    s, f, e = md.run(s, dt, 0)
    e0 = md.energy(s, e)["total"]
    worst = 0.0
    for _ in range(int(round(T / dt / 10))):
        s, f, e = md.run(s, dt, 10, f)
        worst = max(worst, abs(md.energy(s, e)["total"] - e0))
    return worst / e0


@pytest.mark.parametrize("law,dim", [(C.PAPER2D, 2), (C.LINEAR2D, 2), (C.HERTZ3D, 3), (C.PAPER3D, 3)])
def test_energy_error_scales_as_dt_squared(law, dim):
    T = 20.0
    e1 = energy_drift(law, dim, 0.02, T)
    e2 = energy_drift(law, dim, 0.01, T)
    assert e1 < 1e-3
    ratio = e1 / e2
    assert 2.8 < ratio < 5.5, ratio  # 4 for a second-order integrator


def test_gravity_free_fall_is_exact_for_velocity_verlet():
    rad = np.array([0.5])
    md = VelocityVerlet(rad, np.array([0.0, 10.0, 0.0, 100.0]), C.PAPER2D, ES, gravity=1e-3)
    s = MDState(np.array([[5.0, 50.0]]), np.zeros((1, 2)))
    s, _, _ = md.run(s, 0.1, 1000)
    t = s.t
    assert s.x[0, 1] == pytest.approx(50.0 - 0.5e-3 * t * t, rel=1e-12)
    assert s.v[0, 1] == pytest.approx(-1e-3 * t, rel=1e-12)


def test_viscous_drag_dissipates_and_dashpot_removes_energy():
    rng = np.random.default_rng(1)
    x, rad, walls = jammed_gas(rng, 64, 2)
    v0 = rng.normal(0, 0.05, x.shape)
    out = {}
    for name, kw in {"none": {}, "drag": {"gamma": 0.05}, "dashpot": {"gamma_n": 0.5}}.items():
        md = VelocityVerlet(rad, walls, C.PAPER2D, ES, **kw)
        s = MDState(x.copy(), v0.copy())
        s, f, e = md.run(s, 0.02, 0)
        e0 = md.energy(s, e)["total"]
        s, f, e = md.run(s, 0.02, 1000, f)
        out[name] = md.energy(s, e)["total"] / e0
    assert out["none"] == pytest.approx(1.0, abs=1e-3)
    assert out["drag"] < 0.5 and out["dashpot"] < 0.9


def test_trajectory_does_not_depend_on_where_the_runs_end():
    """Runs of 200 steps, 4 x 50 or 28 x 7 + 4, with gravity, drag and dashpot: the same
    bits (a run's end does not move its forces, nor do the Verlet-list rebuilds in between)."""
    rng = np.random.default_rng(3)
    x, rad, walls = jammed_gas(rng, 64, 2)
    v0 = rng.normal(0, 0.05, x.shape)
    out = []
    for chunks in ([200], [50] * 4, [7] * 28 + [4]):
        md = VelocityVerlet(rad, walls, C.PAPER2D, ES, gravity=1e-3, gamma=0.01, gamma_n=0.5)
        s, f = MDState(x.copy(), v0.copy()), None
        for n in chunks:
            s, f, e = md.run(s, 0.02, n, f)
        out.append((s.x, s.v, f, e, s.steps, md.n_rebuilds))
    assert all(o[5] > 1 for o in out)  # the list was rebuilt along the way
    for o in out[1:]:
        assert o[4] == 200
        for a, b in zip(o[:3], out[0][:3]):
            np.testing.assert_array_equal(a, b)
        assert o[3] == out[0][3]
