"""FIRE 2.0 with force-controlled walls: the analytic state of a compressed square / simple
cubic lattice, one iteration against a NumPy reference, thread independence, divergence, the
stopping rule."""

import numba
import numpy as np
import pytest
from conftest import jammed_gas
from test_forces import numpy_forces

from mechtemp.dem import contact as C
from mechtemp.dem.fire_kernels import PARALLEL_ABOVE, evaluate
from mechtemp.dem.forces import MIN_CHUNK, ContactSums, compute_forces, walls_box
from mechtemp.dem.minimize import Minimiser, relax
from mechtemp.dem.neighbours import cell_order
from mechtemp.dem.problem import DivergenceError, FireParams, Problem

ES = 0.5494505494505495
LAWS = [(C.PAPER2D, 2), (C.LINEAR2D, 2), (C.PAPER3D, 3), (C.HERTZ3D, 3)]


@pytest.mark.parametrize("law,dim", LAWS)
@pytest.mark.parametrize("f", [1e-6, 1e-3])
def test_lattice_under_pressure_reaches_the_analytic_state(lattice, law, dim, f):
    """Every contact force equals f, the box equals L, the walls carry exactly p."""
    n = 5 if dim == 2 else 4
    x, L, p = lattice(dim, n, law, f, ES)
    rng = np.random.default_rng(2)
    x0 = x * 1.01 + rng.normal(0, 0.004, x.shape)  # dilated and jittered start
    prob = Problem(
        ref=x0, rad=np.full(len(x), 0.5), wall_ref=np.ravel([[0.0, 1.01 * L]] * dim), law=law, Es=ES, pressure=p
    )
    res = relax(prob, tol_force=1e-10, tol_stress=1e-10, log_every=0, max_iter=100_000)
    assert res.converged, res.reason
    m = Minimiser(prob)
    ev = m.evaluate(res.state.q)
    assert ev.mean_force / f == pytest.approx(1.0, abs=1e-8)
    assert np.all(np.abs(m.ff.fsum / np.maximum(m.ff.nc, 1) / f - 1)[m.ff.nc > 0] < 1e-8)
    assert np.all(np.abs(ev.wall_load / ev.wall_area / p - 1) < 1e-8)
    w = m.walls(res.state.q)
    np.testing.assert_allclose(w[1::2] - w[0::2], L, rtol=1e-10)
    # relative positions are the lattice's (the whole packing may have translated)
    xr = m.positions(res.state.q) - w[0::2]
    np.testing.assert_allclose(xr, x, atol=1e-9 * L)


def numpy_fire_step(prob, q, v, dt, alpha, force):
    """One FIRE 2.0 iteration (semi-implicit Euler + mass-weighted mixing), in NumPy,
    for a state with positive power and n_pos > n_delay (so dt, alpha only grow/shrink)."""
    inv_m = np.concatenate([np.repeat(1 / prob.mass, prob.dim), 1 / prob.wall_mass])
    v = v + dt * force * inv_m
    vt, ft = v / np.sqrt(inv_m), force * np.sqrt(inv_m)
    v = (1 - alpha) * v + alpha * np.linalg.norm(vt) / np.linalg.norm(ft) * force * inv_m
    return q + dt * v, v


@pytest.mark.parametrize("law,dim", LAWS)
def test_one_iteration_matches_numpy_reference(law, dim):
    rng = np.random.default_rng(4)
    x, rad, walls = jammed_gas(rng, 100, dim)
    p = 1e-3
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=law, Es=ES, pressure=p)
    m = Minimiser(prob)
    s, ev = m.init()
    # put the state in the "accelerating" branch: P > 0, n_pos beyond the delay
    s.v = 1e-3 * ev.force / np.abs(ev.force).max()
    s.n_pos, s.it = 100, 100
    dt, alpha = s.dt, s.alpha
    F0 = ev.force.copy()
    # reference generalised forces from the NumPy force routine
    xq = prob.ref + s.q[: prob.n * dim].reshape(-1, dim)
    Fg, _, loads = numpy_forces(xq, rad, prob.wall_ref + s.q[prob.n * dim :], law, ES)
    wl = prob.wall_ref + s.q[prob.n * dim :]
    ext = wl[1::2] - wl[0::2]
    area = np.repeat([np.prod(np.delete(ext, k)) for k in range(dim)], 2)
    Fw = np.tile([1.0, -1.0], dim) * (p * area - loads)
    Fref = np.concatenate([Fg.ravel(), Fw])
    np.testing.assert_allclose(F0, Fref, rtol=0, atol=1e-13 * np.abs(Fref).max())
    q_ref, v_ref = numpy_fire_step(prob, s.q.copy(), s.v.copy(), min(dt * 1.1, 1e9), alpha * 0.99, Fref)
    s, ev = m.step(s)
    np.testing.assert_allclose(s.q, q_ref, rtol=0, atol=1e-14 * (1 + np.abs(q_ref).max()))
    np.testing.assert_allclose(s.v, v_ref, rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize(
    "n,dim,law",
    [(400, 2, C.PAPER2D), (5000, 2, C.PAPER2D), (5000, 3, C.HERTZ3D), (PARALLEL_ABOVE + 2000, 2, C.LINEAR2D)],
)
def test_relaxation_independent_of_thread_count(n, dim, law):
    """The same trajectory to the last bit on 1 and 2 threads: serially (400 grains), with
    the force pass in chunks (5,000) and with the FIRE step's sums in blocks too (above
    PARALLEL_ABOVE); the 2-thread runs really are cut into chunks."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs a pool of 2 numba threads")
    rng = np.random.default_rng(8)
    x, rad, walls = jammed_gas(rng, n, dim)
    x, rad = x[cell_order(x)], rad[cell_order(x)]
    out, chunks = [], []
    before = numba.get_num_threads()
    try:
        for t in (1, 2):
            numba.set_num_threads(t)
            prob = Problem(ref=x, rad=rad, wall_ref=walls, law=law, Es=ES, pressure=1e-3)
            r = relax(prob, max_iter=3000 if n < 1000 else 200, log_every=0, tol_force=0, tol_stress=0)
            out.append(r.state.q)
            m = Minimiser(prob)
            m.evaluate(np.zeros(prob.n * dim + 2 * dim))
            chunks.append(len(m.nl.chunks) - 1)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(out[0], out[1])
    assert np.abs(out[0]).max() > 1e-3  # it moved
    assert chunks[0] == 1 and (chunks[1] > 1) == (n >= 2 * MIN_CHUNK)


def test_blocked_sums_agree_with_numpy():
    """Above PARALLEL_ABOVE the evaluation sums in blocks: f-bar, the largest force, the
    energy and the wall loads agree with NumPy's sums of the per-grain outputs to round-off."""
    rng = np.random.default_rng(9)
    x, rad, walls = jammed_gas(rng, PARALLEL_ABOVE + 500, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.PAPER2D, Es=ES, pressure=1e-3)
    m = Minimiser(prob)
    ev = m.evaluate(np.zeros(prob.n * 2 + 4))
    ff = m.ff
    assert ff.nc.sum() > prob.n  # a state with contacts
    assert ev.mean_force == pytest.approx(ff.fsum.sum() / ff.nc.sum(), rel=1e-12)
    assert ev.energy == pytest.approx(ff.energy.sum(), rel=1e-12)
    fmax = np.sqrt((m.work.force[: prob.n * 2].reshape(-1, 2) ** 2).sum(axis=1).max())
    assert m.diag.max_force == fmax
    loads = ff.wall_f.sum(axis=0)
    assert np.all(loads > 0)  # the gas presses on every wall
    np.testing.assert_allclose(m.work.wall_load, loads, rtol=1e-12)


def test_fixed_walls_relax_overlaps_away():
    """Below jamming the energy minimum is overlap-free: tol_energy stops there."""
    rng = np.random.default_rng(3)
    x, rad, walls = jammed_gas(rng, 64, 2, spacing=1.0, jitter=0.03, polydispersity=0.0)
    walls = walls * 1.1  # room to spare: an unjammed system
    prob = Problem(ref=x, rad=rad * 0.95, wall_ref=walls, law=C.PAPER2D, Es=ES, pressure=None)
    res = relax(prob, tol_force=0.0, tol_energy=1e-30, max_iter=100_000, log_every=0)
    assert res.converged
    assert res.evaluation.energy <= 1e-30


def test_divergence_is_detected_and_named():
    """An absurd step size blows the system up: the detector stops with a clear message."""
    rng = np.random.default_rng(1)
    x, rad, walls = jammed_gas(rng, 64, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.LINEAR2D, Es=ES, pressure=1e-2)
    with pytest.raises(DivergenceError, match="iteration"):
        relax(prob, params=FireParams(dt_safety=50.0, dt_start=1.0), max_iter=5000, log_every=0)


def test_progress_bar_when_asked(capsys):
    rng = np.random.default_rng(4)
    x, rad, walls = jammed_gas(rng, 36, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.PAPER2D, Es=ES, pressure=1e-3)
    relax(prob, max_iter=400, history_every=100, progress=True)
    err = capsys.readouterr().err
    assert err.count("\r[") >= 3 and "residual" in err and err.endswith("\n")


@pytest.mark.parametrize("law,dim", [(C.PAPER2D, 2), (C.HERTZ3D, 3)])
@pytest.mark.parametrize("wall_factor", [1.0, 0.05])
def test_step_bound_covers_every_mode_walls_included(law, dim, wall_factor):
    """omega_max (dt_max = dt_safety / omega_max) bounds the highest frequency of the
    mass-weighted Hessian of the enthalpy, the walls' own modes included: with walls lighter
    than their layer of grains the walls' frequency exceeds the grains' bound, and a step set
    by the grains alone was beyond the walls' stability limit (FIRE stalled).  The Hessian is
    taken by central differences of the generalised forces of a compressed 2D / 3D packing.
    Fails without the walls' rows for the light walls; at the default mass they are inactive."""
    rng = np.random.default_rng(5)
    x, rad, walls = jammed_gas(rng, 16 if dim == 2 else 27, dim)
    base = Problem(ref=x, rad=rad, wall_ref=walls, law=law, Es=ES, pressure=1e-3)
    prob = Problem(
        ref=x, rad=rad, wall_ref=walls, law=law, Es=ES, pressure=1e-3, wall_mass=base.wall_mass * wall_factor
    )
    q = relax(prob, max_iter=300, log_every=0, tol_force=0, tol_stress=0).state.q  # contacts settled
    m = Minimiser(prob)
    omega_max = m.evaluate(q).omega_max
    ndof, h = len(q), 1e-7
    H = np.empty((ndof, ndof))
    for a in range(ndof):
        dq = np.zeros(ndof)
        dq[a] = h
        fp = m.evaluate(q + dq).force.copy()
        fm = m.evaluate(q - dq).force.copy()
        H[:, a] = -(fp - fm) / (2 * h)
    H = 0.5 * (H + H.T)
    inv_sqrt_m = np.sqrt(m.inv_m)
    w2 = np.linalg.eigvalsh(inv_sqrt_m[:, None] * H * inv_sqrt_m[None, :]).max()
    assert np.sqrt(w2) <= omega_max * (1 + 1e-6), (np.sqrt(w2), omega_max)
    grains = np.sqrt(np.max(2.0 * m.ff.ksum / prob.mass))  # the grains' rows alone
    if wall_factor == 1.0:  # default wall mass: the walls' rows never set the step (same bits)
        assert omega_max == grains
    else:
        assert omega_max > grains


def test_stopping_rule_is_residual_and_stress_error_below_their_tolerances():
    """has_converged holds exactly when max|F_i| / f-bar < tol_force and the wall-stress error
    < tol_stress (or, when asked, the elastic energy is at most tol_energy)."""
    rng = np.random.default_rng(6)
    x, rad, walls = jammed_gas(rng, 49, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.PAPER2D, Es=ES, pressure=1e-3)
    res = relax(prob, tol_force=1e-6, tol_stress=1e-6, log_every=0)
    assert res.converged
    m = Minimiser(prob)
    start = m.evaluate(np.zeros_like(res.state.q))
    assert start.residual > 1e-6 and not m.has_converged(1e-6, 1e-6)
    ev = m.evaluate(res.state.q)
    assert ev.residual < 1e-6 and ev.stress_error < 1e-6
    assert m.has_converged(1e-6, 1e-6)
    assert not m.has_converged(ev.residual / 2, 1e-6)
    assert not m.has_converged(1e-6, ev.stress_error / 2)
    assert m.has_converged(0.0, 0.0, tol_energy=ev.energy)
    assert not m.has_converged(0.0, 0.0, tol_energy=ev.energy / 2)


def test_forces_only_evaluation_carries_the_energy_and_step_bound_over():
    """The loop's evaluations (mode 0) skip the energy and omega_max: the diagnostics keep the
    previous values; a full evaluation (mode 3) recomputes them, its energy the sum of the
    per-grain energies, and the forces agree with the forces-only ones to rounding."""
    rng = np.random.default_rng(2)
    x, rad, walls = jammed_gas(rng, 64, 3)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.HERTZ3D, Es=ES, pressure=1e-3)
    m = Minimiser(prob)
    m.evaluate(np.zeros(prob.n * 3 + 6))
    before = m.diag
    q = 1e-3 * rng.normal(size=prob.n * 3 + 6)
    forces_only = evaluate(q, m.model, m.nl, m.work, before, 0)
    f0 = m.work.force.copy()
    assert forces_only.energy == before.energy and forces_only.omega_max == before.omega_max
    full = evaluate(q, m.model, m.nl, m.work, before, 3)
    assert full.energy != before.energy and full.omega_max != before.omega_max
    assert full.energy == pytest.approx(float(m.ff.energy.sum()), rel=1e-12)
    assert full.max_force == pytest.approx(forces_only.max_force, rel=1e-12)
    np.testing.assert_allclose(m.work.force, f0, rtol=0, atol=1e-12 * np.abs(f0).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_band_misses_no_wall_contact(dim):
    """The minimiser evaluates wall terms only for its list's wall band (grains within R + skin
    of a wall at the build): walls that close in on grains standing still (a lattice of
    separated grains, no grain moves before a wall reaches it) must expire the list, so the
    wall forces equal those of the same list with every grain in the band, bit for bit, at every
    stage; a band left stale by the walls' travel would miss the first contacts."""
    side = 6 if dim == 2 else 4
    axes = np.meshgrid(*[np.arange(side) * 1.5] * dim, indexing="ij")
    x = np.stack([a.ravel() for a in axes], axis=1)
    rad = np.full(len(x), 0.5)
    gap = 2.0  # each wall starts 2 d from the outermost grains
    walls = np.ravel([[-0.5 - gap, x[:, k].max() + 0.5 + gap] for k in range(dim)])
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.PAPER2D if dim == 2 else C.PAPER3D, Es=ES, pressure=1e-4)
    m = Minimiser(prob)
    s, _ = m.init()
    n, nd = prob.n, prob.n * dim
    touched = 0
    for _ in range(60):
        s, _, _ = m.run(s, 10, tol_force=-1.0, tol_stress=-1.0)
        full = m.nl._replace(band=np.arange(n))
        box = walls_box(prob.wall_ref, s.q[nd:])
        force = np.zeros((n, dim))
        sums = ContactSums(np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros((n, 2 * dim)))
        compute_forces(prob.ref, s.q[:nd].reshape(n, dim), rad, full, prob.law, ES, box, force, sums, 1)
        assert np.array_equal(sums.wall_f, m.ff.wall_f)
        assert np.array_equal(force.ravel(), m.work.force[:nd])
        touched += int((sums.wall_f > 0).any())
    assert len(m.nl.band) < n  # the band leaves out the lattice's interior ...
    assert touched > 10  # ... and the walls reached the grains during the run
    assert np.all(np.abs(s.q[nd:]) > prob.skin)  # every wall travelled farther than the skin
    # a rebuild resets the rows outside the new band (here: stale garbage everywhere)
    m.ff.wall_f[:] = np.nan
    m.q_build = None  # the next evaluation rebuilds the list
    m.evaluate(s.q)
    assert np.array_equal(m.ff.wall_f, sums.wall_f)
