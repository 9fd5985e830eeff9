r"""The compiled pieces of FIRE 2.0: one step, the generalised forces, the stopping rule, the loop.

Algorithm: FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020)), with the
semi-implicit Euler integrator, the "initial delay", the backtrack x -= dt v / 2 on uphill
steps, and the velocity mixing done in mass-weighted coordinates (so walls and grains of
different masses share one metric).  The step bound comes from the stiffest current
contact: the Gershgorin bound of the mass-weighted Hessian, omega_max^2 <= max_i 2 sum_j
k_ij / m_i, gives dt_max = dt_safety / omega_max (dt_safety = 1.8 by default), re-evaluated
every :data:`STIFFNESS_EVERY` iterations as the Hertz stiffness grows with the load.

:func:`fire_step` is one iteration of the algorithm (a state record in, the next one out, as
jax-md's ``step``); :func:`evaluate` gives the generalised forces and the diagnostics at a
configuration; :func:`has_converged` is the stopping rule; :func:`run_chunk` is the loop
that calls them until it must stop or the Verlet list expires.  The Python driver around it
is :mod:`mechtemp.dem.minimize`.  (The loop lives here, with what it calls, because numba's
on-disk cache of a function does not follow edits of functions in other files.)  The kernels
take their arguments as named tuples, which numba compiles as plain structs:

* :class:`Model`: the problem, constant during a run;
* :class:`mechtemp.dem.forces.VerletList`: the neighbour list, replaced at each rebuild;
* :class:`Work`: the arrays the evaluation writes;
* :class:`FireConstants`: the FIRE parameters;
* :class:`StepState`: what one step changes;
* :class:`Diagnostics`: the scalars one evaluation returns;
* :class:`Tolerances`: the stopping rule's thresholds.

Coordinates ``q`` (N*D + 2D,): the grain displacements (grain-major), then the 2D wall
displacements [lo_0, hi_0, lo_1, ...], all in d; masses and forces in the same layout.

The boundary (``Model.kind``, :class:`mechtemp.dem.forces.Box`) enters in three places only:
the force kernels (the separation of a pair, the wall contacts), :func:`boundary_terms`
(the volume, each face's load and generalised force, the stress error) and
:func:`list_expired`.  With walls, q's last 2D entries move the wall planes.  With a periodic
cell they are the cell's faces: each lower face is fixed (infinite mass) and the upper face
of axis k sets the side L_k = L0_k + q; the grains' coordinates are scaled, x = lam (ref +
disp) with lam_k = L_k / L0_k, so that stretching the cell moves every grain affinely.  The
face's generalised force is then -dH/dL_k = (1/L_k) sum_pairs f d_k^2 / r - p V / L_k, i.e.
its area V / L_k times (sigma_kk - p), sigma the Love-Weber stress of the pairs: the walls'
"load minus p times area", and at the minimum every normal stress equals p.  A grain's
generalised force is lam_k F_ik (F the real contact force, what the residual measures).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from mechtemp.dem.forces import PERIODIC, WALLS, Box, ContactSums, _wall_pair, compute_forces, wall_loads

STIFFNESS_EVERY = 16  # iterations between updates of the stable-step bound omega_max
PARALLEL_ABOVE = 20_000  # grains: from this N the step's and the evaluation's sums run in blocks, in parallel
BLOCK = 4_096  # grains per block of those sums
# why run_chunk returned
DONE, CONVERGED, LIST_EXPIRED, STALLED, NOT_FINITE = 0, 1, 2, 3, 4


class Model(NamedTuple):
    """The problem as the kernels read it; built once per minimisation.

    Attributes
    ----------
    ref : ndarray of float64, shape (N, D)
        Reference positions (quantised) [d].
    rad : ndarray of float64, shape (N,)
        Radii [d].
    wall_ref : ndarray of float64, shape (2D,)
        Reference wall positions [d].
    law : int
        Contact-law id (:mod:`mechtemp.dem.contact`).
    Es : float
        Reduced modulus E_* [E].
    pressure : float
        Hydrostatic stress p [E] (0 for fixed walls).
    fixed : bool
        Fixed walls: their forces are zeroed and H = U_el.
    mass : ndarray of float64, shape (N + 2D,)
        The N grain masses, then the 2D wall (periodic: face) masses.
    inv_m, sqrt_inv_m : ndarray of float64, shape (N*D + 2D,)
        1/m and 1/sqrt(m) per coordinate (0 for fixed walls: infinite mass).
    kind : int
        The boundary: :data:`mechtemp.dem.forces.WALLS` or :data:`~mechtemp.dem.forces.PERIODIC`.
    reach : float
        2 max(R) + skin [d]: the longest separation the Verlet list holds (its validity
        under a stretch of the periodic cell, :func:`list_expired`).
    threads : int
        numba threads at the build: with one, the blocks of :func:`n_blocks` are summed in a
        plain loop (no parallel region; the same bits).
    """

    ref: np.ndarray
    rad: np.ndarray
    wall_ref: np.ndarray
    law: int
    Es: float
    pressure: float
    fixed: bool
    mass: np.ndarray
    inv_m: np.ndarray
    sqrt_inv_m: np.ndarray
    kind: int = WALLS
    reach: float = 0.0
    threads: int = 1


class Work(NamedTuple):
    """The arrays :func:`evaluate` overwrites.

    Attributes
    ----------
    force : ndarray of float64, shape (N*D + 2D,)
        Generalised forces -dH/dq: the grains' contact forces, then each wall's
        p x (its area) minus the grains' load on it, signed along +q.
    wall_load : ndarray of float64, shape (2D,)
        Total force of the grains on each wall.
    area : ndarray of float64, shape (2D,)
        Each wall's length (2D) or area (3D) [d^(D-1)].
    sums : ContactSums
        The per-grain outputs of :func:`mechtemp.dem.forces.compute_forces`.
    lam : ndarray of float64, shape (D,)
        Periodic: the cell's stretch L_k / L0_k (ones with walls).
    blocks : ndarray of float64, shape (n_blocks(N), 5 + 2D)
        Scratch of the blocked sums (:func:`n_blocks`; unused for one block): the step's, and
        the evaluation's five sums and 2D wall loads per block.
    """

    force: np.ndarray
    wall_load: np.ndarray
    area: np.ndarray
    sums: ContactSums
    lam: np.ndarray
    blocks: np.ndarray


class FireConstants(NamedTuple):
    """FIRE parameters as the step reads them.

    Attributes
    ----------
    dt_safety, dt_min, f_inc, f_dec, alpha0, f_alpha, n_delay, initial_delay, n_neg_max
        As in :class:`mechtemp.dem.problem.FireParams`.
    omega_floor : float
        Lower bound of omega_max: the law's stiffness at the overlap the load makes.
    """

    dt_safety: float
    dt_min: float
    f_inc: float
    f_dec: float
    alpha0: float
    f_alpha: float
    omega_floor: float
    n_delay: int
    initial_delay: bool
    n_neg_max: int


class StepState(NamedTuple):
    """What one FIRE step changes: :class:`mechtemp.dem.problem.FireState` in compiled form.

    Attributes
    ----------
    q, v : ndarray of float64, shape (N*D + 2D,)
        Coordinates [d] and velocities, updated in place: a returned state holds the same arrays.
    dt, alpha, omega, n_pos, n_neg, it
        As in :class:`~mechtemp.dem.problem.FireState`.
    """

    q: np.ndarray
    v: np.ndarray
    dt: float
    alpha: float
    omega: float
    n_pos: int
    n_neg: int
    it: int


class Diagnostics(NamedTuple):
    """The scalars of one :func:`evaluate`.

    Attributes
    ----------
    energy : float
        Elastic energy U_el [E d^D].
    enthalpy : float
        H = U_el + p V [E d^D].
    mean_force : float
        f-bar, the mean grain-grain contact force (0 without contacts) [E d^(D-1)].
    max_force : float
        Largest per-grain force imbalance |F_i| [E d^(D-1)].
    stress_error : float
        max_k |sigma_k - p| / p over the walls (0 for fixed walls).
    omega_max : float
        Gershgorin bound of the highest frequency of the mass-weighted Hessian.
    force_scale : float
        What the residual divides by: f-bar, or with no grain-grain contact (N = 1, or grains
        touching only walls) the mean grain-wall contact force (else the residual test could
        never pass).
    """

    energy: float
    enthalpy: float
    mean_force: float
    max_force: float
    stress_error: float
    omega_max: float
    force_scale: float


@njit(cache=True)
def boundary_geometry(model, wd, area, lam):
    """The container's volume, each face's area and (periodic) the cell's stretch.

    Parameters
    ----------
    model : Model
    wd : ndarray of float64, shape (2D,)
        Wall (face) displacements [d].
    area : ndarray of float64, shape (2D,)
        Output: each wall's length (2D) or area (3D), V / extent_k [d^(D-1)].
    lam : ndarray of float64, shape (D,)
        Output: periodic, L_k / L0_k (left as it is with walls).

    Returns
    -------
    float
        The volume V (2D: area) [d^D].
    """
    wall_ref = model.wall_ref
    dim = lam.shape[0]
    vol = 1.0  # (no array allocated here: this runs every iteration)
    for k in range(dim):
        vol *= (wall_ref[2 * k + 1] - wall_ref[2 * k]) + (wd[2 * k + 1] - wd[2 * k])
    for k in range(dim):
        extent = (wall_ref[2 * k + 1] - wall_ref[2 * k]) + (wd[2 * k + 1] - wd[2 * k])
        area[2 * k] = vol / extent
        area[2 * k + 1] = vol / extent
        if model.kind == PERIODIC:
            lam[k] = extent / (wall_ref[2 * k + 1] - wall_ref[2 * k])
    return vol


@njit(cache=True)
def boundary_terms(model, wd, work, fixed_force):
    """The boundary's generalised forces and the stress error, from the grains' loads.

    Walls: a lower wall is pushed to -e_k by the grains, an upper one to +e_k; its generalised
    force is p x area - load (lower) or load - p x area (upper).  Periodic: ``work.wall_load``
    holds the pair virial sum_pairs f d_k^2 / r on entry; it is turned into the face force
    -dU/dL_k (the virial over L_k) on both faces of axis k, the lower face's generalised force
    is 0 (fixed) and the upper one's load - p x area (module doc).  Either way the stress
    error is max_w |load_w / area_w - p| / p.

    Parameters
    ----------
    model : Model
    wd : ndarray of float64, shape (2D,)
        Wall (face) displacements [d].
    work : Work
        ``wall_load`` (periodic: rewritten as above), ``area``; writes the boundary entries
        of ``force``.
    fixed_force : bool
        Fixed boundary (no pressure): its forces are 0 and the stress error is 0.

    Returns
    -------
    float
        The stress error (0 for a fixed boundary).
    """
    force, area, wall_load = work.force, work.area, work.wall_load
    nd = force.shape[0] - wall_load.shape[0]
    dim = wall_load.shape[0] // 2
    pressure = model.pressure
    if model.kind == PERIODIC:
        wall_ref = model.wall_ref
        for k in range(dim):
            extent = (wall_ref[2 * k + 1] - wall_ref[2 * k]) + (wd[2 * k + 1] - wd[2 * k])
            wall_load[2 * k + 1] /= extent
            wall_load[2 * k] = wall_load[2 * k + 1]
    serr = 0.0
    if fixed_force:
        for w in range(2 * dim):
            force[nd + w] = 0.0
        return serr
    for k in range(dim):
        if model.kind == PERIODIC:
            force[nd + 2 * k] = 0.0
        else:
            force[nd + 2 * k] = pressure * area[2 * k] - wall_load[2 * k]
        force[nd + 2 * k + 1] = wall_load[2 * k + 1] - pressure * area[2 * k + 1]
    for w in range(2 * dim):
        serr = max(serr, abs(wall_load[w] / area[w] - pressure) / pressure)
    return serr


@njit(cache=True)
def wall_rows(model, disp, wd, wall_f, lam):
    """Gershgorin rows of the walls in the step bound: max_w 2 k_w / M_w, with k_w the sum of
    wall w's contact stiffnesses (0 with a periodic cell, which has no contacts of its own).

    At the default wall mass (one layer of grains, each touching the wall at most once) the
    walls' rows are below the grains' (Z > 2 contacts each), so nothing changes there; a
    lighter wall would otherwise be stepped past its own stability limit and FIRE stalled.

    Parameters
    ----------
    model : Model
    disp : ndarray of float64, shape (N, D)
        Grain displacements [d].
    wd : ndarray of float64, shape (2D,)
        Wall displacements [d].
    wall_f : ndarray of float64, shape (N, 2D)
        Each grain's force on each wall.
    lam : float
        The rows so far (the grains').

    Returns
    -------
    float
        ``lam`` or a larger wall row.
    """
    if model.kind != WALLS:
        return lam
    n, dim = disp.shape
    ref, rad, mass = model.ref, model.rad, model.mass
    for w in range(2 * dim):
        kw = 0.0
        for i in range(n):
            if wall_f[i, w] > 0.0:
                _, _, _, k_lo, k_hi = _wall_pair(
                    ref, disp, model.wall_ref, wd, i, w // 2, rad[i], model.law, model.Es, True
                )
                kw += k_hi if w % 2 else k_lo
        lam = max(lam, 2.0 * kw / mass[n + w])
    return lam


@njit(cache=True)
def evaluate(q, model, nl, work, prev, mode):
    """Generalised forces and diagnostics at ``q``.

    Parameters
    ----------
    q : ndarray of float64, shape (N*D + 2D,)
        Grain then wall displacements [d].
    model : Model
    nl : mechtemp.dem.forces.VerletList
        A list valid at ``q``.
    work : Work
        Overwritten: the forces and the per-grain sums.
    prev : Diagnostics
        The previous diagnostics: the entries ``mode`` does not ask for are carried over.
    mode : int
        As in :func:`mechtemp.dem.forces.compute_forces`: without bit 1 the energy and
        enthalpy are ``prev``'s, without bit 2 omega_max is.

    Returns
    -------
    Diagnostics
    """
    ref, rad, mass, pressure, fixed = model.ref, model.rad, model.mass, model.pressure, model.fixed
    force, wall_load, s = work.force, work.wall_load, work.sums
    n, dim = ref.shape
    nd = n * dim
    disp = q[:nd].reshape((n, dim))
    fg = force[:nd].reshape((n, dim))
    wd = q[nd:]
    vol = boundary_geometry(model, wd, work.area, work.lam)
    box = Box(model.kind, model.wall_ref, wd, work.lam, nl.image)
    compute_forces(ref, disp, rad, nl, model.law, model.Es, box, fg, s, mode)
    with_energy = (mode & 1) != 0
    with_stiffness = (mode & 2) != 0
    nblk = n_blocks(n)
    if nblk == 1:
        wall_loads(s.wall_f, wall_load)  # in grain order
        e, fs, ncount, fmax2, lam = _grain_sums(s, fg, mass, 0, n, with_energy, with_stiffness)
    else:
        part = work.blocks
        if model.threads > 1:
            _grain_sums_blocks(s, fg, mass, with_energy, with_stiffness, part, nl.band)
        else:
            _grain_sums_serial(s, fg, mass, with_energy, with_stiffness, part, nl.band)
        e = fs = fmax2 = lam = 0.0
        ncount = 0
        for b in range(nblk):  # block order: the same sums on any number of threads
            e += part[b, 0]
            fs += part[b, 1]
            ncount += int(part[b, 2])
            fmax2 = max(fmax2, part[b, 3])
            lam = max(lam, part[b, 4])
        for w in range(wall_load.shape[0]):
            t = 0.0
            for b in range(nblk):
                t += part[b, 5 + w]
            wall_load[w] = t
    if model.kind == PERIODIC:
        # scaled coordinates: the generalised force lam_k F_ik, the stiffness lam_k^2 k
        lmax = 0.0
        for k in range(dim):
            lmax = max(lmax, work.lam[k])
        lam *= lmax * lmax
        for i in range(n):
            for k in range(dim):
                fg[i, k] *= work.lam[k]
    if with_stiffness and not fixed:
        lam = wall_rows(model, disp, wd, s.wall_f, lam)
    serr = boundary_terms(model, wd, work, fixed)
    h = e if fixed else e + pressure * vol
    fbar = fs / ncount if ncount > 0 else 0.0
    scale = fbar
    if ncount == 0:
        fw = 0.0
        nw = 0
        if model.kind == WALLS:
            for i in range(n):
                for w in range(2 * dim):
                    if s.wall_f[i, w] > 0.0:
                        fw += s.wall_f[i, w]
                        nw += 1
        scale = fw / nw if nw > 0 else 0.0
    return Diagnostics(
        energy=e if with_energy else prev.energy,
        enthalpy=h if with_energy else prev.enthalpy,
        mean_force=fbar,
        max_force=np.sqrt(fmax2),
        stress_error=serr,
        omega_max=np.sqrt(lam) if with_stiffness else prev.omega_max,
        force_scale=scale,
    )


@njit(cache=True)
def list_expired(moved2, q, model, nl):
    """Whether the Verlet list may have missed a contact: two grains may have closed its skin.

    Walls: twice the largest grain displacement since the build exceeds the skin, or that
    displacement plus the farthest a wall has moved inward reaches it (the list's wall band,
    :func:`mechtemp.dem.forces.wall_band`, might then miss a wall contact).  Periodic:
    a pair's real separation lam (s_j - s_i) changes by at most lam_max x twice the largest
    scaled displacement plus the cell's relative stretch since the build times the longest
    listed separation (``model.reach``).

    Parameters
    ----------
    moved2 : float
        Largest squared grain displacement since the build [d^2] (:func:`fire_step`).
    q : ndarray of float64, shape (N*D + 2D,)
        The coordinates now.
    model : Model
    nl : mechtemp.dem.forces.VerletList
        ``at_build``: the coordinates at the build, grains then boundary.

    Returns
    -------
    bool
    """
    if model.kind != PERIODIC:
        if 4.0 * moved2 > nl.skin * nl.skin:
            return True
        if model.kind != WALLS:
            return False
        # the list's wall band (mechtemp.dem.forces.wall_band) holds while a grain's
        # displacement plus the farthest a wall has moved inward stays below the skin
        nd = q.shape[0] - model.wall_ref.shape[0]
        inward = 0.0
        for w in range(model.wall_ref.shape[0]):
            dw = q[nd + w] - nl.at_build[nd + w]
            inward = max(inward, dw if w % 2 == 0 else -dw)
        return np.sqrt(moved2) + inward >= nl.skin
    wall_ref = model.wall_ref
    dim = wall_ref.shape[0] // 2
    nd = q.shape[0] - 2 * dim
    lmax = 0.0
    stretch = 0.0
    for k in range(dim):
        L0 = wall_ref[2 * k + 1] - wall_ref[2 * k]
        L = L0 + (q[nd + 2 * k + 1] - q[nd + 2 * k])
        Lb = L0 + (nl.at_build[nd + 2 * k + 1] - nl.at_build[nd + 2 * k])
        lmax = max(lmax, L / L0)
        stretch = max(stretch, abs(L / Lb - 1.0))
    return 2.0 * lmax * np.sqrt(moved2) + stretch * model.reach > nl.skin


@njit(cache=True)
def fire_step(s, force, model, at_build, P, part):
    """One FIRE 2.0 iteration from state ``s`` with the forces ``force`` at ``s.q``.

    Parameters
    ----------
    s : StepState
        The state; ``s.q`` and ``s.v`` are updated in place.
    force : ndarray of float64, shape (N*D + 2D,)
        Generalised forces at ``s.q`` (:func:`evaluate`).
    model : Model
        Masses (``inv_m``, ``sqrt_inv_m``) and shapes.
    at_build : ndarray of float64, shape (N*D + 2D,)
        Coordinates when the Verlet list was built (the grains' are read).
    P : FireConstants
    part : ndarray of float64, shape (n_blocks(N), >= 2)
        Scratch of the blocked sums (:attr:`Work.blocks`).

    Returns
    -------
    state : StepState
        The next state (the same ``q`` and ``v`` arrays, ``it`` + 1).
    moved2 : float
        The largest squared grain displacement since ``at_build`` [d^2] (the list stays valid
        while twice its square root is below the skin), computed in the position update's pass.
    """
    q, v, inv_m, sqrt_inv_m = s.q, s.v, model.inv_m, model.sqrt_inv_m
    dt, alpha, n_pos, n_neg = s.dt, s.alpha, s.n_pos, s.n_neg
    ndof = q.shape[0]
    n, dim = model.ref.shape
    nd = n * dim
    dtmax = P.dt_safety / max(s.omega, P.omega_floor)
    nblk = n_blocks(n)
    if nblk == 1:
        power = _power(force, v, 0, ndof)
    else:
        if model.threads > 1:
            _power_blocks(force, v, dim, part)
        else:
            _power_serial(force, v, dim, part)
        power = 0.0
        for b in range(nblk):
            power += part[b, 0]
    if power > 0.0:
        n_pos += 1
        n_neg = 0
        if n_pos > P.n_delay:
            dt = min(dt * P.f_inc, dtmax)
            alpha *= P.f_alpha
    else:
        n_pos = 0
        n_neg += 1
        if not (P.initial_delay and s.it < P.n_delay):
            dt = max(dt * P.f_dec, P.dt_min * dtmax)
            alpha = P.alpha0
        for i in range(ndof):
            q[i] -= 0.5 * dt * v[i]
            v[i] = 0.0
    dt = min(dt, dtmax)
    # semi-implicit Euler with mixing in mass-weighted coordinates:
    # v~ <- (1 - alpha) v~ + alpha |v~| F~/|F~|,  v~ = sqrt(m) v, F~ = F / sqrt(m)
    if nblk == 1:
        vv, ff = _kick(v, force, inv_m, sqrt_inv_m, dt, 0, ndof)
    else:
        if model.threads > 1:
            _kick_blocks(v, force, inv_m, sqrt_inv_m, dt, dim, part)
        else:
            _kick_serial(v, force, inv_m, sqrt_inv_m, dt, dim, part)
        vv = ff = 0.0
        for b in range(nblk):
            vv += part[b, 0]
            ff += part[b, 1]
    mix = ff > 0.0 and alpha > 0.0
    scale = alpha * np.sqrt(vv / ff) if mix else 0.0
    # one pass: mixing, position update and the largest grain displacement since the list was built
    if nblk == 1:
        dmax2 = _move(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, 0, n)
    else:
        if model.threads > 1:
            _move_blocks(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part)
        else:
            _move_serial(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part)
        dmax2 = 0.0
        for b in range(nblk):
            dmax2 = max(dmax2, part[b, 0])
    for i in range(nd, ndof):  # the walls
        if mix:
            v[i] = (1.0 - alpha) * v[i] + scale * force[i] * inv_m[i]
        q[i] += dt * v[i]
    return StepState(q, v, dt, alpha, s.omega, n_pos, n_neg, s.it + 1), dmax2


def useful_threads(n_grains: int) -> int:
    """numba threads worth requesting for a minimisation of N grains (a cluster job's
    ``threads``).

    1 below :data:`PARALLEL_ABOVE`: there the FIRE step is serial and two one-thread jobs use
    two cores better than one two-thread job (docs/engine.md, "Threads"); 4 up to 200,000
    grains, 8 above.  The results do not depend on it (:func:`mechtemp.dem.forces.compute_forces`,
    :func:`n_blocks`).

    Parameters
    ----------
    n_grains : int

    Returns
    -------
    int
    """
    if n_grains < PARALLEL_ABOVE:
        return 1
    return 4 if n_grains <= 200_000 else 8


@njit(cache=True)
def n_blocks(n):
    """Blocks of the FIRE step's and the evaluation's sums over N grains: 1 below
    :data:`PARALLEL_ABOVE` (one serial pass in grain order), else ceil(N / :data:`BLOCK`),
    summed in parallel and then in block order.  A function of N only: the sums, and with
    them the trajectory, are the same bits on any number of threads."""
    return 1 if n < PARALLEL_ABOVE else (n + BLOCK - 1) // BLOCK


@njit(cache=True)
def _block(b, nblk, n, dim, ndof):
    """Block b's grains [g0, g1) and coordinates [i0, i1) (the last block also holds the boundary's)."""
    size = (n + nblk - 1) // nblk
    g0 = b * size
    g1 = min(n, g0 + size)
    return g0, g1, g0 * dim, ndof if b == nblk - 1 else g1 * dim


@njit(cache=True)
def _power(force, v, i0, i1):
    """F.v over coordinates i0..i1 - 1."""
    p = 0.0
    for i in range(i0, i1):
        p += force[i] * v[i]
    return p


@njit(cache=True)
def _kick(v, force, inv_m, sqrt_inv_m, dt, i0, i1):
    """v += dt F / m over coordinates i0..i1 - 1; returns |v~|^2 and |F~|^2 there (mass-weighted)."""
    vv = 0.0
    ff = 0.0
    for i in range(i0, i1):
        v[i] += dt * force[i] * inv_m[i]
        vt = v[i] / sqrt_inv_m[i] if sqrt_inv_m[i] > 0.0 else 0.0
        ft = force[i] * sqrt_inv_m[i]
        vv += vt * vt
        ff += ft * ft
    return vv, ff


@njit(cache=True)
def _move(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, g0, g1):
    """Mixing and position update of grains g0..g1 - 1; returns their largest squared
    displacement since the Verlet list was built."""
    dmax2 = 0.0
    for g in range(g0, g1):
        d2 = 0.0
        for k in range(dim):
            i = g * dim + k
            if mix:
                v[i] = (1.0 - alpha) * v[i] + scale * force[i] * inv_m[i]
            q[i] += dt * v[i]
            d = q[i] - at_build[i]
            d2 += d * d
        dmax2 = max(dmax2, d2)
    return dmax2


@njit(cache=True)
def _grain_sums(s, fg, mass, g0, g1, with_energy, with_stiffness):
    """Over grains g0..g1 - 1: energy, sum of contact forces, contacts, max |F_i|^2 and the
    largest 2 k_i / m_i (the energy and the stiffness only if asked for)."""
    e = 0.0
    fs = 0.0
    ncount = 0
    fmax2 = 0.0
    lam = 0.0
    for i in range(g0, g1):
        if with_energy:
            e += s.energy[i]
        fs += s.fsum[i]
        ncount += s.nc[i]
        f2 = 0.0
        for k in range(fg.shape[1]):
            f2 += fg[i, k] * fg[i, k]
        fmax2 = max(fmax2, f2)
        if with_stiffness:
            lam = max(lam, 2.0 * s.ksum[i] / mass[i])
    return e, fs, ncount, fmax2, lam


# Each sum of the step and the evaluation, block b into row b of ``part``; then two loops over
# the blocks, serial (one thread: no parallel region) and parallel, which give the same bits.
@njit(cache=True)
def _power_into(force, v, dim, part, b):
    _, _, i0, i1 = _block(b, part.shape[0], (force.shape[0] - 2 * dim) // dim, dim, force.shape[0])
    part[b, 0] = _power(force, v, i0, i1)


@njit(cache=True)
def _kick_into(v, force, inv_m, sqrt_inv_m, dt, dim, part, b):
    _, _, i0, i1 = _block(b, part.shape[0], (force.shape[0] - 2 * dim) // dim, dim, force.shape[0])
    vv, ff = _kick(v, force, inv_m, sqrt_inv_m, dt, i0, i1)
    part[b, 0] = vv
    part[b, 1] = ff


@njit(cache=True)
def _move_into(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part, b):
    g0, g1, _, _ = _block(b, part.shape[0], n, dim, q.shape[0])
    part[b, 0] = _move(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, g0, g1)


@njit(cache=True)
def _grain_sums_into(s, fg, mass, with_energy, with_stiffness, part, band, b):
    n, dim = fg.shape
    g0, g1, _, _ = _block(b, part.shape[0], n, dim, n * dim)
    e, fs, nc, fmax2, lam = _grain_sums(s, fg, mass, g0, g1, with_energy, with_stiffness)
    part[b, 0] = e
    part[b, 1] = fs
    part[b, 2] = nc
    part[b, 3] = fmax2
    part[b, 4] = lam
    # the block's share of each wall load (periodic: virial), one pass over the list's band (the
    # other grains' rows are zero: skipping them leaves the sums' bits as they are)
    nw = s.wall_f.shape[1]
    for w in range(nw):
        part[b, 5 + w] = 0.0
    for t in range(np.searchsorted(band, g0), np.searchsorted(band, g1)):
        i = band[t]
        for w in range(nw):
            part[b, 5 + w] += s.wall_f[i, w]


@njit(cache=True)
def _power_serial(force, v, dim, part):
    for b in range(part.shape[0]):
        _power_into(force, v, dim, part, b)


@njit(parallel=True, cache=True)
def _power_blocks(force, v, dim, part):
    for b in prange(part.shape[0]):
        _power_into(force, v, dim, part, b)


@njit(cache=True)
def _kick_serial(v, force, inv_m, sqrt_inv_m, dt, dim, part):
    for b in range(part.shape[0]):
        _kick_into(v, force, inv_m, sqrt_inv_m, dt, dim, part, b)


@njit(parallel=True, cache=True)
def _kick_blocks(v, force, inv_m, sqrt_inv_m, dt, dim, part):
    for b in prange(part.shape[0]):
        _kick_into(v, force, inv_m, sqrt_inv_m, dt, dim, part, b)


@njit(cache=True)
def _move_serial(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part):
    for b in range(part.shape[0]):
        _move_into(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part, b)


@njit(parallel=True, cache=True)
def _move_blocks(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part):
    for b in prange(part.shape[0]):
        _move_into(q, v, force, inv_m, at_build, mix, alpha, scale, dt, dim, n, part, b)


@njit(cache=True)
def _grain_sums_serial(s, fg, mass, with_energy, with_stiffness, part, band):
    for b in range(part.shape[0]):
        _grain_sums_into(s, fg, mass, with_energy, with_stiffness, part, band, b)


@njit(parallel=True, cache=True)
def _grain_sums_blocks(s, fg, mass, with_energy, with_stiffness, part, band):
    for b in prange(part.shape[0]):
        _grain_sums_into(s, fg, mass, with_energy, with_stiffness, part, band, b)


class Tolerances(NamedTuple):
    """The stopping rule's thresholds (:func:`has_converged`); a negative value never stops.

    Attributes
    ----------
    force : float
        Of max_i |F_i| / f-bar.
    stress : float
        Of max_k |sigma_k - p| / p.
    energy : float
        Of the elastic energy [E d^D]; < 0: not used.
    """

    force: float
    stress: float
    energy: float


@njit(cache=True)
def has_converged(d, tol):
    """The stopping rule.

    Parameters
    ----------
    d : mechtemp.dem.fire_kernels.Diagnostics
        The current diagnostics (inside a chunk, the energy of the last full evaluation).
    tol : Tolerances

    Returns
    -------
    bool
        The elastic energy is at most ``tol.energy`` (when >= 0), or the largest force
        imbalance is below ``tol.force`` x the force scale (f-bar) AND the wall-stress error
        below ``tol.stress``.
    """
    if tol.energy >= 0.0 and d.energy <= tol.energy:
        return True
    return d.force_scale > 0.0 and d.max_force < tol.force * d.force_scale and d.stress_error < tol.stress


@njit(cache=True)
def run_chunk(s, diag, P, tol, model, nl, work, n_iter):
    """Up to ``n_iter`` FIRE iterations: the stopping rule, the step, the forces, in a loop.

    Inside the loop neither the energy (FIRE needs only F.v) nor, except every
    :data:`STIFFNESS_EVERY` iterations, the stiffness bound omega_max is evaluated.

    Parameters
    ----------
    s : StepState
    diag : Diagnostics
        At ``s.q`` (the forces at ``s.q`` are in ``work.force``).
    P : FireConstants
    tol : Tolerances
    model : Model
    nl : mechtemp.dem.forces.VerletList
    work : Work
    n_iter : int

    Returns
    -------
    state : StepState
    diagnostics : Diagnostics
    status : int
        :data:`DONE` (the ``n_iter`` iterations done), :data:`CONVERGED`, :data:`LIST_EXPIRED`
        (the step is taken, its forces are not evaluated: rebuild, evaluate and call again),
        :data:`STALLED` (more than ``n_neg_max`` uphill steps in a row) or :data:`NOT_FINITE`
        (non-finite forces).
    """
    status = DONE
    for _ in range(n_iter):
        if has_converged(diag, tol):
            status = CONVERGED
            break
        if s.n_neg > P.n_neg_max:
            status = STALLED
            break
        s, moved2 = fire_step(s, work.force, model, nl.at_build, P, work.blocks)
        if list_expired(moved2, s.q, model, nl):
            status = LIST_EXPIRED
            break
        stiff = s.it % STIFFNESS_EVERY == 0
        diag = evaluate(s.q, model, nl, work, diag, 2 if stiff else 0)
        if stiff:
            s = StepState(s.q, s.v, s.dt, s.alpha, diag.omega_max, s.n_pos, s.n_neg, s.it)
        if not (np.isfinite(diag.max_force) and np.isfinite(diag.stress_error)):
            status = NOT_FINITE
            break
    return s, diag, status
