r"""Static equilibrium: FIRE 2.0 over grains and force-controlled walls.

The minimiser finds a local minimum of the enthalpy

.. math::  H(\{x_i\}, \{w_k\}) = U_{\rm el}(\{x_i\}, \{w_k\}) + p\,V(\{w_k\}),

where U_el is the elastic energy of all grain-grain and grain-wall contacts
(:mod:`mechtemp.dem.contact`) and V the container area (2D) or volume (3D).  Every wall is a
degree of freedom: its generalised force is p x (its current length/area) minus the load
the grains put on it, so at the minimum each wall carries exactly the hydrostatic stress p
and every grain is in force balance.  With ``pressure=None`` the walls are fixed and H = U_el.

Algorithm: FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020)), with the
semi-implicit Euler integrator, the "initial delay", the backtrack x -= dt v / 2 on uphill
steps, and the velocity mixing done in mass-weighted coordinates (so walls and grains of
different masses share one metric).  The step bound comes from the stiffest current
contact: the Gershgorin bound of the mass-weighted Hessian, omega_max^2 <= max_i 2 sum_j
k_ij / m_i, gives dt_max = 1.8 / omega_max, re-evaluated every 16 iterations as the Hertz
stiffness grows with the load.

``init`` / ``step`` are the two pieces (a small state record in, the same record out);
:func:`relax` is the loop that drives them and decides when to stop.

Convergence: the largest per-grain force imbalance divided by the mean grain-grain contact
force f-bar below ``tol_force`` AND the largest relative wall-stress error
|sigma_wall - p| / p below ``tol_stress``.
"""

from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from mechtemp.dem.forces import WALL_NAMES, ForceField, _wall_pair, compute_forces, kernel_mode, overlap_extremes, quantise, wall_loads
from mechtemp.dem.neighbours import build_verlet, half_starts, needs_rebuild

log = logging.getLogger(__name__)


class DivergenceError(RuntimeError):
    """The minimiser blew up (NaN/inf, runaway wall, energy explosion, a contact driven past
    its law's range); nothing was written."""


class UnstableStepError(DivergenceError, ValueError):
    """FIRE parameters whose step exceeds the stability limit: refused before iteration 0.

    A DivergenceError (that step diverges) and a ValueError (a bad parameter), so callers
    catching either see it."""


@dataclass
class FireParams:
    """FIRE 2.0 parameters (Guénolé et al. 2020, Table 1) and our step bound."""

    dt_safety: float = 1.8       # dt_max = dt_safety / omega_max (stability limit is 2)
    dt_start: float = 0.1        # initial dt as a fraction of dt_max
    dt_min: float = 0.002        # smallest dt as a fraction of dt_max
    n_delay: int = 20
    f_inc: float = 1.1
    f_dec: float = 0.5
    alpha0: float = 0.25
    f_alpha: float = 0.99
    n_neg_max: int = 2000
    initial_delay: bool = True

    def __post_init__(self):
        # Checked at the door.  The semi-implicit Euler step is stable for dt omega < 2 and
        # dt_max = dt_safety / omega_bound with omega_bound >= omega_max (Gershgorin), so
        # dt_safety < 2 guarantees stability; above 2 it holds only where the bound is loose,
        # i.e. by luck.  A value mutated after construction is not re-checked: the divergence
        # detector in :func:`relax` is the second line.
        if not (0.0 < self.dt_safety < 2.0):
            raise UnstableStepError(
                f"FireParams.dt_safety = {self.dt_safety!r} refused: the step dt = dt_safety / omega_max "
                f"is stable only for dt_safety < 2 (stability limit of the semi-implicit Euler step); "
                f"it would diverge from the first iteration.  Use a value in (0, 2), default 1.8")
        checks = {"dt_start": 0.0 < self.dt_start <= 1.0, "dt_min": 0.0 < self.dt_min <= self.dt_start,
                  "f_inc": self.f_inc >= 1.0, "f_dec": 0.0 < self.f_dec < 1.0,
                  "alpha0": 0.0 < self.alpha0 < 1.0, "f_alpha": 0.0 < self.f_alpha <= 1.0,
                  "n_delay": self.n_delay >= 0, "n_neg_max": self.n_neg_max >= 1}
        bad = [f"{k} = {getattr(self, k)!r}" for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError("invalid FireParams: " + ", ".join(bad) + " (need 0 < dt_min <= dt_start <= 1, "
                             "f_inc >= 1, 0 < f_dec < 1, 0 < alpha0 < 1, 0 < f_alpha <= 1, "
                             "n_delay >= 0, n_neg_max >= 1)")


@dataclass
class Problem:
    """What is minimised.  Shapes: ref (N, D), rad (N,), mass (N,), wall_ref (2D,)."""

    ref: np.ndarray
    rad: np.ndarray
    wall_ref: np.ndarray
    law: int
    Es: float
    pressure: float | None = None      # hydrostatic stress in units of E; None: fixed walls
    mass: np.ndarray | None = None
    wall_mass: np.ndarray | None = None
    skin: float = 0.3                  # Verlet skin, in d

    def __post_init__(self):
        self.ref = quantise(self.ref)
        self.wall_ref = quantise(self.wall_ref)
        self.rad = np.ascontiguousarray(self.rad, dtype=np.float64)
        n, dim = self.ref.shape
        self._validate()
        if self.mass is None:
            self.mass = (np.pi * self.rad**2) if dim == 2 else (4.0 / 3.0 * np.pi * self.rad**3)
        if self.wall_mass is None:
            # one layer of grains per wall: its frequency then matches a grain's
            extent = self.wall_ref[1::2] - self.wall_ref[0::2]
            dmin = 2.0 * self.rad.min()
            layer = np.array([np.prod(np.delete(extent, k)) for k in range(dim)]) / dmin ** (dim - 1)
            self.wall_mass = np.repeat(np.maximum(layer, 1.0) * self.mass.mean(), 2)

    def _validate(self):
        """Refuse inputs the engine would turn into NaN or a silently wrong answer."""
        n, dim = self.ref.shape
        if self.rad.shape != (n,) or self.wall_ref.shape != (2 * dim,):
            raise ValueError(f"shapes: ref {self.ref.shape}, rad {self.rad.shape}, wall_ref "
                             f"{self.wall_ref.shape}; need (N, D), (N,), (2D,)")
        for name, a in (("ref", self.ref), ("rad", self.rad), ("wall_ref", self.wall_ref)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"Problem.{name} contains NaN or inf (first at flat index "
                                 f"{int(np.argmin(np.isfinite(a).ravel()))})")
        if n and not np.all(self.rad > 0):
            raise ValueError(f"grain {int(np.argmin(self.rad > 0))} has radius "
                             f"{self.rad[np.argmin(self.rad > 0)]!r}; radii must be > 0")
        if self.pressure is not None and not (np.isfinite(self.pressure) and self.pressure > 0):
            raise ValueError(f"pressure must be a finite number > 0 (or None: fixed walls), got {self.pressure!r}")
        lo, hi = self.wall_ref[0::2], self.wall_ref[1::2]
        if np.any(hi <= lo):
            k = int(np.argmax(hi <= lo))
            raise ValueError(f"container axis {k}: upper wall {hi[k]!r} is not above the lower wall {lo[k]!r}")
        # A grain centre on or beyond a wall plane: the geometric laws' wall force then shrinks
        # with the overlap and turns attractive past h = -R (the grain is pulled out), Hertz's
        # pushes with the overlap of the far side.  Refused, naming the grain.
        h = np.minimum(self.ref - lo, hi - self.ref)
        if n and not np.all(h > 0):
            i, k = np.unravel_index(int(np.argmin(h)), h.shape)
            side = "lower" if self.ref[i, k] - lo[k] <= hi[k] - self.ref[i, k] else "upper"
            raise ValueError(
                f"grain {i} lies outside the container or across a wall plane: its centre "
                f"x[{k}] = {self.ref[i, k]:.12g} d, {side} wall of axis {k} at "
                f"{(lo if side == 'lower' else hi)[k]:.12g} d (radius {self.rad[i]:.6g} d); "
                f"every centre must lie strictly inside the box")

    @property
    def n(self):
        return self.ref.shape[0]

    @property
    def dim(self):
        return self.ref.shape[1]


@dataclass
class FireState:
    """Everything that changes during a minimisation (also what a checkpoint holds)."""

    q: np.ndarray            # (N*D + 2D,) grain displacements then wall displacements
    v: np.ndarray            # velocities, same layout
    dt: float
    alpha: float
    omega: float = 0.0       # stiffness bound omega_max in use (updated every STIFFNESS_EVERY its)
    n_pos: int = 0
    n_neg: int = 0
    it: int = 0


@dataclass
class Evaluation:
    """Forces and diagnostics at one configuration."""

    force: np.ndarray        # (N*D + 2D,) generalised forces
    energy: float            # elastic energy
    enthalpy: float
    wall_load: np.ndarray    # (2D,) force of the grains on each wall
    wall_area: np.ndarray    # (2D,) wall length (2D) / area (3D)
    mean_force: float
    residual: float          # max_i |F_i| / f-bar (mean wall-contact force if no grain contacts)
    stress_error: float      # max_k |sigma_k - p| / p  (0 for fixed walls)
    omega_max: float


@dataclass
class RelaxResult:
    """What :func:`relax` returns."""

    state: FireState
    evaluation: Evaluation
    converged: bool
    reason: str
    iterations: int
    wall_time: float
    n_rebuilds: int
    history: dict = field(default_factory=dict)
    overlaps: dict = field(default_factory=dict)  # Minimiser.overlaps at the end


STIFFNESS_EVERY = 16  # iterations between updates of the stable-step bound omega_max

STATUS = {0: "chunk done", 1: "converged", 2: "rebuild", 3: "stalled (too many uphill steps)",
          4: "non-finite force or energy"}


class Minimiser:
    """Holds the neighbour list and work arrays; :meth:`init` and :meth:`step` do FIRE.

    The iterations themselves run in numba (:func:`_fire_chunk`): :meth:`run` advances up
    to ``n`` iterations, leaving the compiled loop only to rebuild the Verlet list.
    """

    def __init__(self, problem: Problem, params: FireParams | None = None):
        self.p = problem
        self.params = params or FireParams()
        n, dim = problem.n, problem.dim
        self.nd = n * dim
        self.ff = ForceField(problem.rad, problem.law, problem.Es, walls=True, dim=dim)
        self.inv_m = np.concatenate([np.repeat(1.0 / problem.mass, dim), 1.0 / problem.wall_mass])
        self.fixed = problem.pressure is None
        if self.fixed:
            self.inv_m[self.nd:] = 0.0  # fixed walls: infinite mass
        self.sqrt_inv_m = np.sqrt(self.inv_m)
        self.mass_all = np.concatenate([problem.mass, problem.wall_mass])  # grains, then walls
        self.force = np.zeros(self.nd + 2 * dim)
        self.wall_area = np.zeros(2 * dim)
        self.ev_raw = np.zeros(7)
        self.n_rebuilds = 0
        self.q_build = None
        from mechtemp.dem.contact import max_stiffness

        Rs = float(problem.rad.min()) / 2.0
        delta_ref = max((problem.pressure or 1e-6) / problem.Es, 1e-12)
        k_floor = max_stiffness(problem.law, Rs, problem.Es, delta_ref)
        self.omega_floor = float(np.sqrt(2.0 * k_floor / float(problem.mass.min())))
        P = self.params
        self.fpar = np.array([P.dt_safety, P.dt_min, P.f_inc, P.f_dec, P.alpha0, P.f_alpha,
                              self.omega_floor])
        self.ipar = np.array([P.n_delay, int(P.initial_delay), P.n_neg_max, 0], dtype=np.int64)

    # ------------------------------------------------------------------ helpers
    def positions(self, q):
        return self.p.ref + q[: self.nd].reshape(self.p.n, self.p.dim)

    def walls(self, q):
        return self.p.wall_ref + q[self.nd:]

    def _rebuild(self, q):
        self.offsets, self.neigh = build_verlet(self.positions(q), self.p.rad, self.p.skin)
        self.half = half_starts(self.offsets, self.neigh)
        self.q_build = q[: self.nd].copy()
        self.n_rebuilds += 1

    def _args(self):
        p, ff = self.p, self.ff
        return (p.ref, self.nd, p.rad, self.offsets, self.neigh, self.half, p.law, p.Es, p.wall_ref,
                p.pressure or 0.0, self.fixed, self.mass_all, self.force, ff.energy, ff.fsum, ff.nc,
                ff.ksum, ff.wall_f, ff.wall_load, self.wall_area, self.ev_raw)

    def _evaluation(self) -> Evaluation:
        e, h, fbar, fmax, serr, omega, fscale = self.ev_raw
        residual = fmax / fscale if fscale > 0 else (0.0 if fmax == 0 else np.inf)
        return Evaluation(self.force, e, h, self.ff.wall_load.copy(), self.wall_area.copy(),
                          fbar, residual, serr, omega)

    def overlaps(self, q) -> dict:
        """Largest grain-grain and grain-wall overlaps at displacement ``q``, and the first
        contact driven past its law's range (:func:`mechtemp.dem.forces.overlap_extremes`).

        Keys: ``max_overlap`` (length d), ``max_overlap_over_d`` (over the mean diameter
        2 <R>), ``max_overlap_contact`` (e.g. "grains 3-17", "grain 5 - wall y hi"),
        ``collapsed`` (a message, or "" if none).  Does not touch the minimiser's state."""
        p = self.p
        disp = q[: self.nd].reshape(p.n, p.dim)
        if self.q_build is not None and not needs_rebuild(disp, self.q_build.reshape(-1, p.dim), p.skin):
            offsets, neigh = self.offsets, self.neigh
        else:  # the minimiser's list has expired (or none yet): a private one, no skin needed
            offsets, neigh = build_verlet(self.positions(q), p.rad, 0.0)
        o = np.empty(10)
        overlap_extremes(p.ref, disp, p.rad, offsets, neigh, p.law, p.wall_ref, q[self.nd:], o)
        pair, wall = o[0], o[3]
        if pair >= wall and o[1] >= 0:
            where = f"grains {int(o[1])}-{int(o[2])}"
        elif o[4] >= 0:
            where = f"grain {int(o[4])} - wall {WALL_NAMES[int(o[5])]}"
        else:
            where = ""
        biggest = max(pair, wall)
        collapsed = ""
        if o[6] >= 0:
            i, j = int(o[6]), int(o[7])
            r = float(np.linalg.norm(self.positions(q)[j] - self.positions(q)[i]))
            collapsed = (f"grains {i} and {j} (radii {p.rad[i]:.6g}, {p.rad[j]:.6g} d) are at centre "
                         f"distance {r:.6g} d, overlap {p.rad[i] + p.rad[j] - r:.6g} d: one centre lies inside "
                         f"the other grain, past the range of the contact law")
        elif o[8] >= 0:
            i, w = int(o[8]), int(o[9])
            collapsed = (f"grain {i} (radius {p.rad[i]:.6g} d) has its centre on or beyond wall "
                         f"{WALL_NAMES[w]} (the wall was pushed past the grain)")
        return {"max_overlap": float(biggest), "max_overlap_over_d": float(biggest / (2.0 * p.rad.mean())),
                "max_overlap_contact": where, "collapsed": collapsed}

    def evaluate(self, q) -> Evaluation:
        """Forces and diagnostics at displacement ``q`` (rebuilds the list if needed)."""
        if self.q_build is None or needs_rebuild(q[: self.nd].reshape(-1, self.p.dim),
                                                 self.q_build.reshape(-1, self.p.dim), self.p.skin):
            self._rebuild(q)
        _evaluate(q, *self._args(), kernel_mode(3))
        return self._evaluation()

    def init(self, q=None) -> tuple[FireState, Evaluation]:
        """Start at displacement ``q`` (default: the reference) with zero velocity."""
        q = np.zeros_like(self.force) if q is None else np.array(q, dtype=float)
        ev = self.evaluate(q)
        dt = self.params.dt_start * self.params.dt_safety / max(ev.omega_max, self.omega_floor)
        return FireState(q=q, v=np.zeros_like(q), dt=dt, alpha=self.params.alpha0,
                         omega=ev.omega_max), ev

    def run(self, s: FireState, n: int, tol_force=0.0, tol_stress=0.0, tol_energy=-1.0):
        """Up to ``n`` FIRE iterations (fewer if converged or stalled); returns
        (state, evaluation, status) with status a key of :data:`STATUS`."""
        fst = np.array([s.dt, s.alpha, s.omega])
        ist = np.array([s.n_pos, s.n_neg, s.it], dtype=np.int64)
        target = s.it + n
        self.ipar[3] = kernel_mode(0)  # the force kernel for this thread count (same bits)
        while True:
            status = _fire_chunk(s.q, s.v, self.inv_m, self.sqrt_inv_m, fst, ist, self.fpar, self.ipar,
                                 self.q_build, self.p.skin, tol_force, tol_stress, tol_energy,
                                 target - ist[2], *self._args())
            if status == 2:  # Verlet list expired: rebuild, re-evaluate, carry on
                self._rebuild(s.q)
                _evaluate(s.q, *self._args(), kernel_mode(2 if ist[2] % STIFFNESS_EVERY == 0 else 0))
                if ist[2] % STIFFNESS_EVERY == 0:
                    fst[2] = self.ev_raw[5]
                if ist[2] < target:
                    continue
                status = 0
            break
        s.dt, s.alpha, s.omega = float(fst[0]), float(fst[1]), float(fst[2])
        s.n_pos, s.n_neg, s.it = int(ist[0]), int(ist[1]), int(ist[2])
        # energy and enthalpy at the end of the chunk (diagnostics; same forces, no state change)
        _evaluate(s.q, *self._args(), kernel_mode(1))
        return s, self._evaluation(), int(status)

    def step(self, s: FireState, ev: Evaluation | None = None) -> tuple[FireState, Evaluation]:
        """Exactly one FIRE 2.0 iteration (convergence is not tested)."""
        s, ev, _ = self.run(s, 1, tol_force=-1.0, tol_stress=-1.0, tol_energy=-1.0)
        return s, ev


@njit(cache=True)
def _evaluate(q, ref, nd, rad, offsets, neigh, half, law, Es, wall_ref, pressure, fixed, mass,
              force, energy, fsum, nc, ksum, wall_f, wall_load, area, ev, mode=3):
    """Generalised forces at ``q``; ev <- [U_el, H, f-bar, max|F_grain|, stress error, omega_max,
    force scale of the residual].  ``mass`` holds the N grain masses followed by the 2D wall
    masses.

    The force scale is f-bar, or, with no grain-grain contact at all (N = 1, or grains that
    touch only walls), the mean grain-wall contact force: with f-bar = 0 the residual test
    could never pass and a single grain in a box ran to max_iter.
    ``mode`` as in :func:`mechtemp.dem.forces.compute_forces`: without bit 1 the energy entries
    are left unchanged, without bit 2 omega_max is."""
    n, dim = ref.shape
    disp = q[:nd].reshape((n, dim))
    fg = force[:nd].reshape((n, dim))
    wd = q[nd:]
    compute_forces(ref, disp, rad, offsets, neigh, half, law, Es, wall_ref, wd, True,
                   fg, energy, fsum, nc, ksum, wall_f, mode)
    wall_loads(wall_f, wall_load)
    vol = 1.0  # (no array allocated here: this runs every iteration)
    for k in range(dim):
        vol *= (wall_ref[2 * k + 1] - wall_ref[2 * k]) + (wd[2 * k + 1] - wd[2 * k])
    for k in range(dim):
        extent = (wall_ref[2 * k + 1] - wall_ref[2 * k]) + (wd[2 * k + 1] - wd[2 * k])
        area[2 * k] = vol / extent
        area[2 * k + 1] = vol / extent
    e = 0.0
    fs = 0.0
    ncount = 0
    fmax2 = 0.0
    lam = 0.0
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    for i in range(n):
        if with_energy:
            e += energy[i]
        fs += fsum[i]
        ncount += nc[i]
        f2 = 0.0
        for k in range(dim):
            f2 += fg[i, k] * fg[i, k]
        fmax2 = max(fmax2, f2)
        if with_stiffness:
            lam = max(lam, 2.0 * ksum[i] / mass[i])
    if with_stiffness and not fixed:
        # Gershgorin on the rows of M^-1 H (same eigenvalues as the mass-weighted Hessian):
        # a grain's row is 2 k_i / m_i above (k_i = ksum, its wall contacts included), a
        # wall's row 2 k_w / M_w with k_w the sum of its contact stiffnesses.  At the default
        # wall mass (one layer of grains, each touching the wall at most once) the walls' rows
        # are below the grains' (Z > 2 contacts each), so nothing changes there; a lighter
        # wall would otherwise be stepped past its own stability limit and FIRE stalled.
        for w in range(2 * dim):
            kw = 0.0
            for i in range(n):
                if wall_f[i, w] > 0.0:
                    _, _, _, k_lo, k_hi = _wall_pair(ref, disp, wall_ref, wd, i, w // 2, rad[i], law, Es, True)
                    kw += k_hi if w % 2 else k_lo
            lam = max(lam, 2.0 * kw / mass[n + w])
    serr = 0.0
    if fixed:
        for w in range(2 * dim):
            force[nd + w] = 0.0
        h = e
    else:
        for k in range(dim):
            # lower walls are pushed to -e_k by the grains, upper walls to +e_k
            force[nd + 2 * k] = pressure * area[2 * k] - wall_load[2 * k]
            force[nd + 2 * k + 1] = wall_load[2 * k + 1] - pressure * area[2 * k + 1]
        for w in range(2 * dim):
            serr = max(serr, abs(wall_load[w] / area[w] - pressure) / pressure)
        h = e + pressure * vol
    if mode & 1:
        ev[0] = e
        ev[1] = h
    ev[2] = fs / ncount if ncount > 0 else 0.0
    ev[6] = ev[2]
    if ncount == 0:
        fw = 0.0
        nw = 0
        for i in range(n):
            for w in range(2 * dim):
                if wall_f[i, w] > 0.0:
                    fw += wall_f[i, w]
                    nw += 1
        ev[6] = fw / nw if nw > 0 else 0.0
    ev[3] = np.sqrt(fmax2)
    ev[4] = serr
    if mode & 2:
        ev[5] = np.sqrt(lam)


@njit(cache=True)
def _fire_chunk(q, v, inv_m, sqrt_inv_m, fst, ist, fpar, ipar, q_build, skin,
                tol_force, tol_stress, tol_energy, n_iter,
                ref, nd, rad, offsets, neigh, half, law, Es, wall_ref, pressure, fixed, mass,
                force, energy, fsum, nc, ksum, wall_f, wall_load, area, ev):
    """Up to n_iter FIRE 2.0 iterations; returns 0 done, 1 converged, 2 rebuild needed,
    3 stalled, 4 non-finite.  fst = [dt, alpha, omega_max], ist = [n_pos, n_neg, it].

    Inside the loop neither the energy (FIRE needs only F.v) nor, except every
    ``STIFFNESS_EVERY`` iterations, the stiffness bound omega_max is evaluated."""
    dt_safety, dt_min, f_inc, f_dec, alpha0, f_alpha, omega_floor = (
        fpar[0], fpar[1], fpar[2], fpar[3], fpar[4], fpar[5], fpar[6])
    n_delay, initial_delay, n_neg_max, kbits = ipar[0], ipar[1], ipar[2], ipar[3]
    dt, alpha, omega = fst[0], fst[1], fst[2]
    n_pos, n_neg, it = ist[0], ist[1], ist[2]
    status = 0
    ndof = q.shape[0]
    for _ in range(n_iter):
        fbar = ev[6]  # f-bar, or the mean wall-contact force without grain-grain contacts
        if tol_energy >= 0.0 and ev[0] <= tol_energy:
            status = 1
            break
        if fbar > 0.0 and ev[3] < tol_force * fbar and ev[4] < tol_stress:
            status = 1
            break
        if n_neg > n_neg_max:
            status = 3
            break
        dtmax = dt_safety / max(omega, omega_floor)
        power = 0.0
        for i in range(ndof):
            power += force[i] * v[i]
        if power > 0.0:
            n_pos += 1
            n_neg = 0
            if n_pos > n_delay:
                dt = min(dt * f_inc, dtmax)
                alpha *= f_alpha
        else:
            n_pos = 0
            n_neg += 1
            if not (initial_delay and it < n_delay):
                dt = max(dt * f_dec, dt_min * dtmax)
                alpha = alpha0
            for i in range(ndof):
                q[i] -= 0.5 * dt * v[i]
                v[i] = 0.0
        dt = min(dt, dtmax)
        # semi-implicit Euler with mixing in mass-weighted coordinates:
        # v~ <- (1 - alpha) v~ + alpha |v~| F~/|F~|,  v~ = sqrt(m) v, F~ = F / sqrt(m)
        vv = 0.0
        ff = 0.0
        for i in range(ndof):
            v[i] += dt * force[i] * inv_m[i]
            vt = v[i] / sqrt_inv_m[i] if sqrt_inv_m[i] > 0.0 else 0.0
            ft = force[i] * sqrt_inv_m[i]
            vv += vt * vt
            ff += ft * ft
        mix = ff > 0.0 and alpha > 0.0
        scale = alpha * np.sqrt(vv / ff) if mix else 0.0
        # one pass: mixing, position update and the largest grain displacement since the
        # Verlet list was built (the list stays valid while twice it is below the skin)
        dmax2 = 0.0
        dim = ref.shape[1]
        for g in range(nd // dim):
            d2 = 0.0
            for k in range(dim):
                i = g * dim + k
                if mix:
                    v[i] = (1.0 - alpha) * v[i] + scale * force[i] * inv_m[i]
                q[i] += dt * v[i]
                d = q[i] - q_build[i]
                d2 += d * d
            dmax2 = max(dmax2, d2)
        for i in range(nd, ndof):  # the walls
            if mix:
                v[i] = (1.0 - alpha) * v[i] + scale * force[i] * inv_m[i]
            q[i] += dt * v[i]
        it += 1
        if 4.0 * dmax2 > skin * skin:
            status = 2
            break
        stiff = it % STIFFNESS_EVERY == 0
        _evaluate(q, ref, nd, rad, offsets, neigh, half, law, Es, wall_ref, pressure, fixed, mass,
                  force, energy, fsum, nc, ksum, wall_f, wall_load, area, ev, (2 if stiff else 0) | kbits)
        if stiff:
            omega = ev[5]
        if not (np.isfinite(ev[3]) and np.isfinite(ev[4])):
            status = 4
            break
    fst[0] = dt
    fst[1] = alpha
    fst[2] = omega
    ist[0] = n_pos
    ist[1] = n_neg
    ist[2] = it
    return status


def relax(problem: Problem, *, tol_force: float = 1e-8, tol_stress: float = 1e-6,
          max_iter: int = 1_000_000, params: FireParams | None = None, q0=None,
          log_every: int = 10_000, history_every: int = 100, state: FireState | None = None,
          callback=None, callback_every: int = 10_000, tol_energy: float | None = None,
          history: dict | None = None, overlap_warn: float | None = 0.1,
          progress: bool | None = None) -> RelaxResult:
    """Minimise the enthalpy of ``problem`` until static equilibrium (see module doc).

    ``q0`` starts from given displacements; ``state`` (and its ``history``) resumes a
    checkpointed run.  ``callback(state, evaluation, history, n_rebuilds)`` is called every
    ``callback_every`` iterations (e.g. to checkpoint; ``n_rebuilds``: Verlet rebuilds so far).  ``tol_energy`` (fixed walls): also stop once the elastic energy is below
    it, i.e. once no overlap is left (the strain-free relaxation).  Raises
    :class:`DivergenceError` on NaN/inf, a runaway wall, an energy explosion or a contact
    driven past its law's range (a wall pushed past a grain centre, two grains through each
    other); ValueError if the start is already past it.  ``overlap_warn``: log a warning if
    the final largest overlap exceeds this fraction of the mean diameter (Hertz and the
    paper's geometric laws are small-strain laws: ~0.1 d is their validity limit); the
    largest overlap and its contact are in ``RelaxResult.overlaps``.  Returns a
    :class:`RelaxResult` whose ``reason`` says why it stopped.  ``progress`` draws a
    self-overwriting progress bar on stderr (default: only when stderr is a terminal).
    """
    t0 = time.perf_counter()
    if progress is None:  # a progress bar only when a person is watching
        progress = bool(log_every) and sys.stderr.isatty()
    m = Minimiser(problem, params)
    # before any force evaluation: a collapsed start (coincident grains: r = 0) divides by zero
    q_start = state.q if state is not None else (np.zeros_like(m.force) if q0 is None else np.asarray(q0, float))
    start = m.overlaps(q_start)
    if start["collapsed"]:
        raise ValueError(f"refused: at the start {start['collapsed']}")
    if state is None:
        state, ev = m.init(q0)
    else:
        m.init(state.q)
        ev = m.evaluate(state.q)
    keys = ("iteration", "residual", "stress_error", "enthalpy", "dt")
    hist = {k: list(history.get(k, [])) if history else [] for k in keys}
    extent0 = problem.wall_ref[1::2] - problem.wall_ref[0::2]
    H0 = ev.enthalpy
    scale_H = abs(H0) + (problem.pressure or 0.0) * float(np.prod(extent0)) + 1e-300
    chunk = max(1, min(history_every, log_every or history_every, callback_every))

    def record():
        for k, val in zip(hist, (state.it, ev.residual, ev.stress_error, ev.enthalpy, state.dt)):
            hist[k].append(val)

    reason = "max_iter"
    if not history:
        record()
    while True:
        n = min(chunk - state.it % chunk, max_iter - state.it)
        if n <= 0:
            break
        state, ev, status = m.run(state, n, tol_force, tol_stress,
                                  -1.0 if tol_energy is None else tol_energy)
        if status == 4:
            _check_divergence(m, state, ev, extent0, H0, scale_H)
            raise DivergenceError(f"non-finite energy at iteration {state.it}")
        _check_divergence(m, state, ev, extent0, H0, scale_H)
        if state.it % history_every == 0:
            record()
        if status in (1, 3):
            reason = STATUS[status]
            break
        if log_every and state.it % log_every == 0:
            el = time.perf_counter() - t0
            log.info("FIRE it=%d residual=%.3e (tol %.0e) stress_err=%.3e (tol %.0e) H=%.12e dt=%.3e "
                     "rebuilds=%d elapsed=%.0fs (%.0f it/s)", state.it, ev.residual, tol_force,
                     ev.stress_error, tol_stress, ev.enthalpy, state.dt, m.n_rebuilds, el, state.it / el)
        if progress and state.it % history_every == 0:
            _progress_bar(state.it, ev.residual, tol_force, ev.stress_error, tol_stress, t0)
        if callback is not None and state.it % callback_every == 0:
            callback(state, ev, hist, m.n_rebuilds)
    if progress:
        sys.stderr.write("\n")
    record()
    overlaps = m.overlaps(state.q)
    if overlap_warn is not None and overlaps["max_overlap_over_d"] > overlap_warn:
        log.warning("largest overlap %.4g d (%s) exceeds %.3g d: beyond the small-strain validity "
                    "of the contact law (overlaps of ~10-20 %% of d); forces there are not physical",
                    overlaps["max_overlap_over_d"], overlaps["max_overlap_contact"], overlap_warn)
    wall = time.perf_counter() - t0
    log.info("FIRE stopped: %s after %d iterations, residual %.3e, stress error %.3e, %.1f s",
             reason, state.it, ev.residual, ev.stress_error, wall)
    return RelaxResult(state, ev, reason == "converged", reason, state.it, wall, m.n_rebuilds,
                       {k: np.asarray(v) for k, v in hist.items()}, overlaps)


def _progress_bar(it, residual, tol_force, serr, tol_stress, t0, width=30):
    """One self-overwriting terminal line; the bar is the fraction of the ten decades of
    residual above the tolerance that are already gone."""
    def frac(r, tol):
        if not np.isfinite(r):
            return 0.0
        return 1.0 if r <= tol else float(np.clip(1.0 - np.log10(r / tol) / 10.0, 0.0, 1.0))

    done = min(frac(residual, tol_force), frac(serr, tol_stress))
    bar = "#" * int(round(done * width))
    sys.stderr.write(f"\r[{bar:<{width}}] it {it:>9d}  residual {residual:.2e}/{tol_force:.0e}  "
                     f"stress {serr:.2e}/{tol_stress:.0e}  {time.perf_counter() - t0:7.0f} s")
    sys.stderr.flush()


def _check_divergence(m: Minimiser, s: FireState, ev: Evaluation, extent0, H0, scale_H):
    if np.all(np.isfinite(s.q)):
        # before the NaN test: a collapsed contact is the usual cause of the NaN, name it
        collapsed = m.overlaps(s.q)["collapsed"]
        if collapsed:
            raise DivergenceError(f"contact driven past its law's range at iteration {s.it}: {collapsed}")
    if not np.all(np.isfinite(ev.force)) or not np.isfinite(ev.enthalpy):
        bad = np.nonzero(~np.isfinite(ev.force))[0]
        where = (f"grain {bad[0] // m.p.dim}" if len(bad) and bad[0] < m.nd
                 else f"wall {bad[0] - m.nd}" if len(bad) else "energy")
        raise DivergenceError(f"non-finite force/energy at iteration {s.it} ({where})")
    w = m.walls(s.q)
    extent = w[1::2] - w[0::2]
    if np.any(extent <= 0) or np.any(extent > 4 * extent0):
        k = int(np.argmax(np.abs(np.log(np.maximum(extent, 1e-300) / extent0))))
        raise DivergenceError(f"runaway wall along axis {k} at iteration {s.it}: extent "
                              f"{extent[k]:.6g} d (started at {extent0[k]:.6g} d)")
    if ev.enthalpy - H0 > 1e3 * scale_H:
        raise DivergenceError(f"enthalpy exploded at iteration {s.it}: {ev.enthalpy:.6g} "
                              f"(started at {H0:.6g})")
