r"""Static equilibrium: the FIRE 2.0 driver over grains and force-controlled walls.

What is minimised (the enthalpy U_el + pV, every wall a degree of freedom) and the solver's
records are in :mod:`mechtemp.dem.problem`; everything numba compiles (the FIRE step, the
forces, the stopping rule and the loop that runs them) in :mod:`mechtemp.dem.fire_kernels`.
Here the Python side: :class:`Minimiser` holds the neighbour list and the work arrays,
starts (:meth:`~Minimiser.init`) and advances (:meth:`~Minimiser.step`,
:meth:`~Minimiser.run`) a minimisation, leaving the compiled loop only to rebuild the
Verlet list, and answers :meth:`~Minimiser.has_converged`; :func:`relax` drives whole
minimisations: logging, progress, checkpoint callbacks and the divergence detector.

Convergence: the largest per-grain force imbalance divided by the mean grain-grain contact
force f-bar below ``tol_force`` AND the largest relative wall-stress error
|sigma_wall - p| / p below ``tol_stress`` (or, when asked, the elastic energy below
``tol_energy``).  The stable-step bound omega_max is re-evaluated every
:data:`~mechtemp.dem.fire_kernels.STIFFNESS_EVERY` iterations.
"""

from __future__ import annotations

import logging
import sys
import time

import numba
import numpy as np

from mechtemp.dem.contact import max_stiffness
from mechtemp.dem.fire_kernels import (
    CONVERGED,
    DONE,
    LIST_EXPIRED,
    NOT_FINITE,
    STALLED,
    STIFFNESS_EVERY,
    Diagnostics,
    FireConstants,
    Model,
    StepState,
    Tolerances,
    Work,
    evaluate,
    has_converged,
    list_expired,
    n_blocks,
    run_chunk,
)
from mechtemp.dem.forces import WALLS, ForceField, verlet_list, wall_band
from mechtemp.dem.problem import (
    DivergenceError,
    Evaluation,
    FireParams,
    FireState,
    Problem,
    RelaxResult,
    UnstableStepError,
)

# the solver's records live in mechtemp.dem.problem; importable from here too
__all__ = [
    "DivergenceError",
    "Evaluation",
    "FireParams",
    "FireState",
    "Minimiser",
    "Problem",
    "RelaxResult",
    "STATUS",
    "UnstableStepError",
    "relax",
]

log = logging.getLogger(__name__)

STATUS = {
    DONE: "chunk done",
    CONVERGED: "converged",
    LIST_EXPIRED: "rebuild",
    STALLED: "stalled (too many uphill steps)",
    NOT_FINITE: "non-finite force or energy",
}


class Minimiser:
    """FIRE 2.0 on one :class:`~mechtemp.dem.problem.Problem`: :meth:`init`, :meth:`step`, :meth:`run`.

    Holds the neighbour list and the work arrays.  The iterations run in numba: :meth:`run`
    advances up to ``n`` iterations, leaving the compiled loop only to rebuild the Verlet list.

    Parameters
    ----------
    problem : Problem
    params : FireParams, optional
        Read here, once (default ``FireParams()``).

    Attributes
    ----------
    ff : mechtemp.dem.forces.ForceField
        The per-grain sums of the last evaluation (``ff.fsum``, ``ff.nc``, ``ff.ksum``, ...).
    inv_m : ndarray, shape (N*D + 2D,)
        1/m per coordinate (0 for fixed walls).
    offsets, neigh : ndarray of int64
        The current Verlet list.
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
            self.inv_m[self.nd :] = 0.0  # fixed walls: infinite mass
        self.sqrt_inv_m = np.sqrt(self.inv_m)
        self.mass_all = np.concatenate([problem.mass, problem.wall_mass])  # grains, then walls
        self.force = np.zeros(self.nd + 2 * dim)
        self.wall_area = np.zeros(2 * dim)
        self.lam = np.ones(dim)
        self.model = Model(
            ref=problem.ref,
            rad=problem.rad,
            wall_ref=problem.wall_ref,
            law=int(problem.law),
            Es=float(problem.Es),
            pressure=float(problem.pressure or 0.0),
            fixed=self.fixed,
            mass=self.mass_all,
            inv_m=self.inv_m,
            sqrt_inv_m=self.sqrt_inv_m,
            kind=problem.kind,
            reach=2.0 * float(problem.rad.max()) + float(problem.skin),
            threads=numba.get_num_threads(),
        )
        if problem.periodic:
            self.inv_m[self.nd :: 2] = 0.0  # the cell's lower faces are fixed: its sides are the variables
            self.sqrt_inv_m[:] = np.sqrt(self.inv_m)
        self.work = Work(
            force=self.force,
            wall_load=self.ff.wall_load,
            area=self.wall_area,
            sums=self.ff.sums,
            lam=self.lam,
            blocks=np.zeros((n_blocks(problem.n), 5 + 2 * problem.dim)),
        )
        self.diag = Diagnostics(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.n_rebuilds = 0
        self.q_build = None
        Rs = float(problem.rad.min()) / 2.0
        delta_ref = max((problem.pressure or 1e-6) / problem.Es, 1e-12)
        k_floor = max_stiffness(problem.law, Rs, problem.Es, delta_ref)
        self.omega_floor = float(np.sqrt(2.0 * k_floor / float(problem.mass.min())))
        P = self.params
        self.constants = FireConstants(
            dt_safety=float(P.dt_safety),
            dt_min=float(P.dt_min),
            f_inc=float(P.f_inc),
            f_dec=float(P.f_dec),
            alpha0=float(P.alpha0),
            f_alpha=float(P.f_alpha),
            omega_floor=self.omega_floor,
            n_delay=int(P.n_delay),
            initial_delay=bool(P.initial_delay),
            n_neg_max=int(P.n_neg_max),
        )

    # ------------------------------------------------------------------ helpers
    def positions(self, q):
        """Grain positions at displacement ``q`` (:meth:`mechtemp.dem.problem.Problem.positions`).

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)

        Returns
        -------
        ndarray of float64, shape (N, D)
            [d]
        """
        return self.p.positions(q)

    def walls(self, q):
        """Wall positions at displacement ``q``.

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)

        Returns
        -------
        ndarray of float64, shape (2D,)
            [lo_0, hi_0, lo_1, ...] [d]
        """
        return self.p.wall_ref + q[self.nd :]

    def _rebuild(self, q):
        self.offsets, self.neigh, self.image = self.p.neighbour_list(q, self.p.skin)
        self.q_build = np.array(q, dtype=np.float64)
        band = None
        if self.model.kind == WALLS:  # wall terms only for the grains that may reach a wall
            band = wall_band(self.p.positions(q), self.p.rad, self.walls(q), float(self.p.skin))
            self.ff.sums.wall_f[:] = 0.0  # the rows outside the band stay zero until the next rebuild
        self.nl = verlet_list(self.offsets, self.neigh, self.q_build, float(self.p.skin), self.image, band=band)
        self.n_rebuilds += 1

    def _expired(self, q) -> bool:
        """Whether the Verlet list must be rebuilt at ``q`` (none yet, or it may miss a contact)."""
        if self.q_build is None:
            return True
        d = q[: self.nd] - self.q_build[: self.nd]
        moved2 = float(np.max(np.sum(d.reshape(-1, self.p.dim) ** 2, axis=1), initial=0.0))
        return bool(list_expired(moved2, np.ascontiguousarray(q, dtype=np.float64), self.model, self.nl))

    def _evaluation(self) -> Evaluation:
        d = self.diag
        fmax, fscale = d.max_force, d.force_scale
        residual = fmax / fscale if fscale > 0 else (0.0 if fmax == 0 else np.inf)
        return Evaluation(
            self.force,
            d.energy,
            d.enthalpy,
            self.ff.wall_load.copy(),
            self.wall_area.copy(),
            d.mean_force,
            residual,
            d.stress_error,
            d.omega_max,
        )

    def overlaps(self, q) -> dict:
        """:meth:`mechtemp.dem.problem.Problem.overlaps`, with the minimiser's Verlet list while
        it is valid; does not touch the minimiser's state.

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)

        Returns
        -------
        dict
            As :meth:`~mechtemp.dem.problem.Problem.overlaps`.
        """
        if not self._expired(q):
            return self.p.overlaps(q, self.offsets, self.neigh, self.image)
        return self.p.overlaps(q)  # the list has expired (or none yet): the problem builds its own

    def evaluate(self, q) -> Evaluation:
        """Forces and diagnostics at displacement ``q`` (rebuilds the Verlet list if needed).

        Parameters
        ----------
        q : ndarray of float64, shape (N*D + 2D,)
            Grain then wall displacements [d].

        Returns
        -------
        Evaluation
            Energy and enthalpy, omega_max and all forces computed.  Its ``force`` is the
            minimiser's work array, overwritten by the next evaluation.
        """
        if self._expired(q):
            self._rebuild(q)
        self.diag = evaluate(q, self.model, self.nl, self.work, self.diag, 3)
        return self._evaluation()

    def init(self, q=None) -> tuple[FireState, Evaluation]:
        """Start at displacement ``q`` with zero velocity.

        Parameters
        ----------
        q : array_like, shape (N*D + 2D,), optional
            Grain then wall displacements [d] (default: the reference, zeros).

        Returns
        -------
        state : FireState
            dt = dt_start x dt_safety / omega_max, alpha = alpha0.
        evaluation : Evaluation
            At ``q``.
        """
        q = np.zeros_like(self.force) if q is None else np.array(q, dtype=float)
        ev = self.evaluate(q)
        dt = self.params.dt_start * self.params.dt_safety / max(ev.omega_max, self.omega_floor)
        return FireState(q=q, v=np.zeros_like(q), dt=dt, alpha=self.params.alpha0, omega=ev.omega_max), ev

    def run(self, s: FireState, n: int, tol_force=0.0, tol_stress=0.0, tol_energy=-1.0):
        """Up to ``n`` FIRE iterations, fewer if converged or stalled.

        Parameters
        ----------
        s : FireState
            Updated in place (and returned).
        n : int
            Most iterations to run.
        tol_force, tol_stress, tol_energy : float
            The stopping rule (:func:`~mechtemp.dem.fire_kernels.has_converged`); negative values
            never stop.

        Returns
        -------
        state : FireState
        evaluation : Evaluation
            At the end, energy and enthalpy included.
        status : int
            A key of :data:`STATUS`: ``DONE`` (the ``n`` iterations), ``CONVERGED``, ``STALLED``,
            ``NOT_FINITE`` (the constants of :mod:`mechtemp.dem.fire_kernels`).
        """
        tol = Tolerances(float(tol_force), float(tol_stress), float(tol_energy))
        k = StepState(s.q, s.v, float(s.dt), float(s.alpha), float(s.omega), int(s.n_pos), int(s.n_neg), int(s.it))
        target = s.it + n
        while True:
            k, self.diag, status = run_chunk(
                k, self.diag, self.constants, tol, self.model, self.nl, self.work, target - k.it
            )
            if status == LIST_EXPIRED:  # rebuild, re-evaluate, carry on
                self._rebuild(s.q)
                stiff = k.it % STIFFNESS_EVERY == 0
                self.diag = evaluate(s.q, self.model, self.nl, self.work, self.diag, 2 if stiff else 0)
                if stiff:
                    k = k._replace(omega=self.diag.omega_max)
                if k.it < target:
                    continue
                status = DONE
            break
        s.dt, s.alpha, s.omega, s.n_pos, s.n_neg, s.it = k.dt, k.alpha, k.omega, k.n_pos, k.n_neg, k.it
        # energy and enthalpy at the end of the chunk (diagnostics; same forces, no state change)
        self.diag = evaluate(s.q, self.model, self.nl, self.work, self.diag, 1)
        return s, self._evaluation(), int(status)

    def step(self, s: FireState, ev: Evaluation | None = None) -> tuple[FireState, Evaluation]:
        """Exactly one FIRE 2.0 iteration, convergence not tested (:meth:`run` with ``n = 1``).

        Parameters
        ----------
        s : FireState
            Updated in place.
        ev : Evaluation, optional
            Unused (the forces at ``s.q`` are the minimiser's own).

        Returns
        -------
        state : FireState
        evaluation : Evaluation
        """
        s, ev, _ = self.run(s, 1, tol_force=-1.0, tol_stress=-1.0, tol_energy=-1.0)
        return s, ev

    def has_converged(self, tol_force: float = 1e-8, tol_stress: float = 1e-6, tol_energy: float | None = None) -> bool:
        """The stopping rule (:func:`~mechtemp.dem.fire_kernels.has_converged`) at the last evaluation.

        Parameters
        ----------
        tol_force, tol_stress : float
            Thresholds of max_i |F_i| / f-bar and of max_k |sigma_k - p| / p.
        tol_energy : float, optional
            Also converged once the elastic energy is at most this [E d^D].

        Returns
        -------
        bool
        """
        tol = Tolerances(float(tol_force), float(tol_stress), -1.0 if tol_energy is None else float(tol_energy))
        return bool(has_converged(self.diag, tol))


def relax(
    problem: Problem,
    *,
    tol_force: float = 1e-8,
    tol_stress: float = 1e-6,
    max_iter: int = 1_000_000,
    params: FireParams | None = None,
    q0=None,
    log_every: int = 10_000,
    history_every: int = 100,
    state: FireState | None = None,
    callback=None,
    callback_every: int = 10_000,
    tol_energy: float | None = None,
    history: dict | None = None,
    overlap_warn: float | None = 0.1,
    progress: bool | None = None,
) -> RelaxResult:
    """Minimise the enthalpy of ``problem`` until static equilibrium (see the module doc).

    Parameters
    ----------
    problem : Problem
    tol_force, tol_stress : float
        Converged when max_i |F_i| / f-bar is below ``tol_force`` and max_k |sigma_k - p| / p
        below ``tol_stress``.
    max_iter : int
        Stop (``reason`` "max_iter") after this many iterations in all, a resumed run's included.
    params : FireParams, optional
    q0 : array_like, shape (N*D + 2D,), optional
        Start from these displacements [d] (default: the reference).
    log_every, history_every : int
        Log a progress line (0: never) / record iteration, residual, stress error, enthalpy and
        dt every so many iterations.
    state : FireState, optional
        Resume this (checkpointed) state; ``history`` its record so far.
    callback, callback_every : callable, int
        ``callback(state, evaluation, history, n_rebuilds)`` every ``callback_every``
        iterations (e.g. to checkpoint; ``n_rebuilds``: Verlet rebuilds so far).
    tol_energy : float, optional
        Fixed walls: also stop once the elastic energy is at most this [E d^D], i.e. once no
        overlap is left (the strain-free relaxation).
    history : dict, optional
        The history of a resumed run (lists per key), continued.
    overlap_warn : float or None
        Log a warning if the final largest overlap exceeds this fraction of the mean diameter
        (Hertz and the paper's geometric laws are small-strain laws: ~0.1 d is their validity
        limit).
    progress : bool, optional
        Draw a self-overwriting progress bar on stderr (default: only when stderr is a terminal).

    Returns
    -------
    RelaxResult
        ``reason`` says why it stopped ("converged", "max_iter" or "stalled ..."); the largest
        overlap and its contact are in ``overlaps``; ``history`` holds arrays.

    Raises
    ------
    DivergenceError
        On NaN/inf, a runaway wall, an enthalpy explosion or a contact driven past its law's
        range (a wall pushed past a grain centre, two grains through each other), naming the
        iteration.
    ValueError
        If the start is already past a law's range.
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
        state, ev, status = m.run(state, n, tol_force, tol_stress, -1.0 if tol_energy is None else tol_energy)
        if status == NOT_FINITE:
            _check_divergence(m, state, ev, extent0, H0, scale_H)
            raise DivergenceError(f"non-finite energy at iteration {state.it}")
        _check_divergence(m, state, ev, extent0, H0, scale_H)
        if state.it % history_every == 0:
            record()
        if status in (CONVERGED, STALLED):
            reason = STATUS[status]
            break
        if log_every and state.it % log_every == 0:
            el = time.perf_counter() - t0
            log.info(
                "FIRE it=%d residual=%.3e (tol %.0e) stress_err=%.3e (tol %.0e) H=%.12e dt=%.3e "
                "rebuilds=%d elapsed=%.0fs (%.0f it/s)",
                state.it,
                ev.residual,
                tol_force,
                ev.stress_error,
                tol_stress,
                ev.enthalpy,
                state.dt,
                m.n_rebuilds,
                el,
                state.it / el,
            )
        if progress and state.it % history_every == 0:
            _progress_bar(state.it, ev.residual, tol_force, ev.stress_error, tol_stress, t0)
        if callback is not None and state.it % callback_every == 0:
            callback(state, ev, hist, m.n_rebuilds)
    if progress:
        sys.stderr.write("\n")
    record()
    overlaps = m.overlaps(state.q)
    if overlap_warn is not None and overlaps["max_overlap_over_d"] > overlap_warn:
        log.warning(
            "largest overlap %.4g d (%s) exceeds %.3g d: beyond the small-strain validity "
            "of the contact law (overlaps of ~10-20 %% of d); forces there are not physical",
            overlaps["max_overlap_over_d"],
            overlaps["max_overlap_contact"],
            overlap_warn,
        )
    wall = time.perf_counter() - t0
    log.info(
        "FIRE stopped: %s after %d iterations, residual %.3e, stress error %.3e, %.1f s",
        reason,
        state.it,
        ev.residual,
        ev.stress_error,
        wall,
    )
    return RelaxResult(
        state,
        ev,
        reason == "converged",
        reason,
        state.it,
        wall,
        m.n_rebuilds,
        {k: np.asarray(v) for k, v in hist.items()},
        overlaps,
    )


def _progress_bar(it, residual, tol_force, serr, tol_stress, t0, width=30):
    """One self-overwriting terminal line; the bar is the fraction of the ten decades of
    residual above the tolerance that are already gone."""

    def frac(r, tol):
        if not np.isfinite(r):
            return 0.0
        return 1.0 if r <= tol else float(np.clip(1.0 - np.log10(r / tol) / 10.0, 0.0, 1.0))

    done = min(frac(residual, tol_force), frac(serr, tol_stress))
    bar = "#" * int(round(done * width))
    sys.stderr.write(
        f"\r[{bar:<{width}}] it {it:>9d}  residual {residual:.2e}/{tol_force:.0e}  "
        f"stress {serr:.2e}/{tol_stress:.0e}  {time.perf_counter() - t0:7.0f} s"
    )
    sys.stderr.flush()


def _check_divergence(m: Minimiser, s: FireState, ev: Evaluation, extent0, H0, scale_H):
    if np.all(np.isfinite(s.q)):
        # before the NaN test: a collapsed contact is the usual cause of the NaN, name it
        collapsed = m.overlaps(s.q)["collapsed"]
        if collapsed:
            raise DivergenceError(f"contact driven past its law's range at iteration {s.it}: {collapsed}")
    if not np.all(np.isfinite(ev.force)) or not np.isfinite(ev.enthalpy):
        bad = np.nonzero(~np.isfinite(ev.force))[0]
        where = (
            f"grain {bad[0] // m.p.dim}"
            if len(bad) and bad[0] < m.nd
            else f"wall {bad[0] - m.nd}"
            if len(bad)
            else "energy"
        )
        raise DivergenceError(f"non-finite force/energy at iteration {s.it} ({where})")
    w = m.walls(s.q)
    extent = w[1::2] - w[0::2]
    if np.any(extent <= 0) or np.any(extent > 4 * extent0):
        k = int(np.argmax(np.abs(np.log(np.maximum(extent, 1e-300) / extent0))))
        raise DivergenceError(
            f"runaway wall along axis {k} at iteration {s.it}: extent {extent[k]:.6g} d (started at {extent0[k]:.6g} d)"
        )
    if ev.enthalpy - H0 > 1e3 * scale_H:
        raise DivergenceError(f"enthalpy exploded at iteration {s.it}: {ev.enthalpy:.6g} (started at {H0:.6g})")
