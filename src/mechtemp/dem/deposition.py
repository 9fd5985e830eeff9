"""Packings as the paper made them (Sec. III A): random disks/spheres fall under gravity
into a rectangular container, come to rest, gravity is switched off and the packing is
relaxed to a strain-free state.

Protocol (:func:`make_packing`), all in reduced units (length d, stress E, density 1):

1. Radii: diameters uniform in [1 - w, 1 + w] (w = ``polydispersity``, 0.1 in 2D), then
   rescaled so that the mean diameter is exactly 1.
2. Random sequential addition of non-overlapping grains in a tall box of the container's
   width (initial packing fraction ``phi_start``).
3. Velocity-Verlet fall under gravity g with a normal dashpot on every contact (restitution
   ``restitution``) and a weak viscous drag, walls fixed, no top wall, until the kinetic
   energy per grain is below ``ke_tol`` x m g d.
4. Gravity off; FIRE relaxation of the elastic energy with the top open until no overlap
   exceeds ``overlap_tol`` d.  With ``top_cut`` > 0 the fall had that many d of grains more
   than ``n_grains`` (:func:`top_cut_grains`), and the ``n_grains`` grains whose tops are lowest
   are kept (:func:`cut_top`): a rectangle with a flat top, "148 d x 70 d" (docs/readings.md).
   The top wall is then placed on the highest grain.  With
   ``strain_free = "dynamic"`` this is the strain-free packing (the release is dynamic: the
   stored elastic energy throws the grains apart, so the packing is left below jamming, with
   gaps everywhere and a rough top, and every compaction must re-jam it).
5. ``strain_free = "quasistatic"`` (default): the released deposit is pressed hydrostatically
   at ``jam_pressure`` (all walls force-controlled, :func:`mechtemp.dem.compaction.compact`), then
   unloaded in decades down to ``unload_pressure``, each stage starting from the previous
   one, and the overlaps left (of order the overlap at ``unload_pressure``) are removed by a
   uniform dilation about the box centre (:func:`dilate_strain_free`).  The result is
   strain-free (no overlap) and at its own jamming point: every contact of the unloaded
   network is closed to within the dilation, the top is flat against the lid, and a
   compaction from it at any pressure is the elastic loading of that network plus whatever
   rearrangement the load itself causes (docs/engine.md, docs/readings.md).  The press must stay in
   the rigid-grain range (default 5e-5 E, 0.01 units in 2D): a packing pressed harder and
   unloaded remembers the largest load it carried, with a broader P(f) at low loads
   (docs/engine.md gives the measured kappa).

The packing is a pure function of (parameters, seed): numpy's PCG64 generator seeded with
``seed`` drives every random draw, and all kernels are deterministic.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from mechtemp.core.units import LENGTH_UNIT, reduced_attrs, reduced_modulus
from mechtemp.dem.integrate import MDState, VelocityVerlet
from mechtemp.dem.minimize import FireParams, Problem, relax

log = logging.getLogger(__name__)


@dataclass
class PackingParams:
    """Parameters of :func:`make_packing` (reduced units: length d, stress E, density rho = 1,
    time tau = d sqrt(rho / E)).

    Attributes
    ----------
    dim : int
        Dimension, 2 or 3.
    n_grains : int
        Number of grains.
    width : tuple of float
        Container extent along the non-vertical axes [d] (D - 1 entries).
    polydispersity : float
        Half-width w of the uniform diameter distribution, in [0, 1).
    phi_start : float
        Packing fraction of the random initial gas.
    gravity : float
        Acceleration of gravity [E / (rho d)].
    restitution : float
        Normal restitution coefficient of the dashpot.
    drag : float
        Viscous drag rate [1/tau].
    ke_tol : float
        The fall stops when the kinetic energy per grain is below ``ke_tol`` x m g d.
    max_time : float
        Longest fall [tau].
    overlap_tol : float
        Strain-free: largest overlap left [d].
    law : str
        Contact law name (:data:`mechtemp.dem.contact.LAWS`).
    Es : float
        Reduced modulus E_* / E (paper: nu = 0.3).
    seed : int
        Seed of numpy's PCG64 generator.
    block_steps : int
        Steps between rest checks / progress lines.
    dt_safety : float
        Time step dt = dt_safety * sqrt(m_min / k_max).
    strain_free : {"quasistatic", "dynamic"}
        The strain-free route (module doc, step 5, or step 4 only).
    jam_pressure : float
        Quasistatic: hydrostatic stress of the jamming press [E].
    unload_pressure : float
        Quasistatic: lowest stress of the unloading [E].
    unload_tol : float
        Quasistatic: FIRE tolerance (force and stress) of every stage.
    unload_max_iter : int
        Quasistatic: FIRE iteration cap of one stage.
    top_cut : float
        Depth of grains deposited above ``n_grains`` and cut off after the release [d]
        (0: no cut; module doc, step 4).
    boundary : {"walls", "periodic"}
        The container: the paper's walls (deposition under gravity), or a periodic cell
        (:func:`make_periodic_packing`: a random gas jammed by the quasi-static route).
    """

    dim: int = 2
    n_grains: int = 300
    width: tuple = (15.0,)  # container extent along the non-vertical axes [d]
    polydispersity: float = 0.1  # half-width of the uniform diameter distribution [-]
    phi_start: float = 0.35  # packing fraction of the random initial gas [-]
    gravity: float = 1e-4  # [E / (rho d)]
    restitution: float = 0.2  # normal restitution coefficient of the dashpot [-]
    drag: float = 1e-3  # viscous drag rate [1/tau], tau = d sqrt(rho / E)
    ke_tol: float = 1e-3  # stop when KE per grain < ke_tol * m g d
    max_time: float = 1e5  # [tau]
    overlap_tol: float = 1e-9  # strain-free: largest overlap left [d]
    law: str = "paper2d"
    Es: float = reduced_modulus(1.0, 0.3)  # E_* / E (paper: nu = 0.3)
    seed: int = 0
    block_steps: int = 500  # steps between rest checks / progress lines
    dt_safety: float = 0.15  # dt = dt_safety * sqrt(m_min / k_max)
    strain_free: str = "quasistatic"  # "quasistatic" (module doc, step 5) or "dynamic" (step 4 only)
    jam_pressure: float = 5e-5  # quasistatic: hydrostatic stress of the jamming press [E]
    unload_pressure: float = 5e-7  # quasistatic: lowest stress of the unloading [E]
    unload_tol: float = 1e-6  # quasistatic: FIRE tolerance (force and stress) of every stage [-]
    unload_max_iter: int = 2_000_000  # quasistatic: FIRE iteration cap of one stage
    top_cut: float = 0.0  # depth of extra grains deposited and cut off the top after the release [d]
    boundary: str = "walls"  # "walls" (the paper's deposition) or "periodic" (make_periodic_packing)

    @classmethod
    def from_config(cls, packing: dict) -> PackingParams:
        """The parameters of one packing as the workflow states them.

        Parameters
        ----------
        packing : dict
            ``dim``, ``law``, ``polydispersity``, ``material`` (its ``nu``), ``deposition`` (the
            top-level block with the scene's overrides, ``phi_start_2d`` / ``phi_start_3d`` among
            them), ``n_grains``, ``width`` and ``seed``: the packing rule's params
            (``packing_params`` in workflow/rules/common.smk).

        Returns
        -------
        PackingParams
            ``phi_start`` the deposition's value for ``dim``; E* from nu.
        """
        dep = dict(packing["deposition"])
        dep["boundary"] = packing.get("boundary", "walls")
        phi_start = dep.pop(f"phi_start_{packing['dim']}d")
        dep.pop(f"phi_start_{5 - packing['dim']}d", None)
        return cls(
            dim=packing["dim"],
            n_grains=packing["n_grains"],
            width=tuple(packing["width"]),
            polydispersity=packing["polydispersity"],
            law=packing["law"],
            Es=reduced_modulus(1.0, packing["material"]["nu"]),
            seed=packing["seed"],
            phi_start=phi_start,
            **dep,
        )


@dataclass
class Packing:
    """A static packing in its container.

    Attributes
    ----------
    positions : ndarray, shape (N, D)
        Grain centres [d].
    radii : ndarray, shape (N,)
        Grain radii [d].
    box_lo, box_hi : ndarray, shape (D,)
        Wall planes [d] (periodic: the cell's faces).
    diagnostics : dict
        How it was made (times, steps, iterations, overlaps; see :func:`make_packing`).
    boundary : {"walls", "periodic"}
        The container.
    """

    positions: np.ndarray
    radii: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    diagnostics: dict = field(default_factory=dict)
    boundary: str = "walls"

    @property
    def packing_fraction(self) -> float:
        """Grain volume over box volume (overlaps ignored), dimensionless."""
        dim = self.positions.shape[1]
        vol = np.pi * self.radii**2 if dim == 2 else 4.0 / 3.0 * np.pi * self.radii**3
        return float(vol.sum() / np.prod(self.box_hi - self.box_lo))


def draw_radii(n: int, polydispersity: float, rng) -> np.ndarray:
    """Diameters uniform within +-polydispersity of the mean, mean diameter exactly 1.

    Parameters
    ----------
    n : int
        Number of grains.
    polydispersity : float
        Half-width w of the uniform diameter distribution, in [0, 1).
    rng : numpy.random.Generator
        Source of the draws (none for w = 0).

    Returns
    -------
    ndarray, shape (n,)
        Radii [d].

    Raises
    ------
    ValueError
        If ``polydispersity`` lies outside [0, 1).
    """
    if not 0.0 <= polydispersity < 1.0:
        raise ValueError(f"polydispersity must lie in [0, 1), got {polydispersity}")
    d = rng.uniform(1.0 - polydispersity, 1.0 + polydispersity, n) if polydispersity else np.ones(n)
    return 0.5 * d / d.mean()


@njit(cache=True)
def _rsa(rad, lo, hi, u, max_tries):
    """Random sequential addition; u (max_tries, D) uniform draws in [0, 1)."""
    n = rad.shape[0]
    dim = lo.shape[0]
    cell = 2.0 * rad.max()
    ncell = np.empty(dim, dtype=np.int64)
    for k in range(dim):
        ncell[k] = max(1, int((hi[k] - lo[k]) / cell))
    total = 1
    for k in range(dim):
        total *= ncell[k]
    cap = 16
    members = -np.ones((total, cap), dtype=np.int64)
    count = np.zeros(total, dtype=np.int64)
    pos = np.zeros((n, dim))
    placed = 0
    t = 0
    ci = np.empty(dim, dtype=np.int64)
    while placed < n and t < max_tries:
        R = rad[placed]
        x = np.empty(dim)
        for k in range(dim):
            x[k] = lo[k] + R + u[t, k] * (hi[k] - lo[k] - 2.0 * R)
            ci[k] = min(int((x[k] - lo[k]) / cell), ncell[k] - 1)
        t += 1
        ok = True
        for s in range(3**dim):
            q = s
            c = 0
            stride = 1
            inside = True
            for k in range(dim):
                ck = ci[k] + q % 3 - 1
                q //= 3
                if ck < 0 or ck >= ncell[k]:
                    inside = False
                    break
                c += ck * stride
                stride *= ncell[k]
            if not inside:
                continue
            for m in range(count[c]):
                j = members[c, m]
                r2 = 0.0
                for k in range(dim):
                    r2 += (pos[j, k] - x[k]) ** 2
                if r2 < (R + rad[j]) ** 2:
                    ok = False
                    break
            if not ok:
                break
        if ok:
            c = 0
            stride = 1
            for k in range(dim):
                c += ci[k] * stride
                stride *= ncell[k]
            if count[c] < cap:
                members[c, count[c]] = placed
                count[c] += 1
                pos[placed] = x
                placed += 1
    return pos, placed


def random_gas(rad, width, phi, rng):
    """Non-overlapping random positions in a box of the given width, height set by phi.

    Parameters
    ----------
    rad : ndarray, shape (N,)
        Grain radii [d].
    width : sequence of float
        Box extent along the non-vertical axes [d] (D - 1 entries).
    phi : float
        Packing fraction of the gas.
    rng : numpy.random.Generator
        Source of the draws.

    Returns
    -------
    pos : ndarray, shape (N, D)
        Grain centres [d].
    hi : ndarray, shape (D,)
        Upper corner of the box [d] (the lower corner is the origin).

    Raises
    ------
    RuntimeError
        If random sequential addition cannot place every grain.
    """
    dim = len(width) + 1
    vol = np.pi * rad**2 if dim == 2 else 4.0 / 3.0 * np.pi * rad**3
    height = vol.sum() / (phi * np.prod(width))
    lo = np.zeros(dim)
    hi = np.array(list(width) + [height], dtype=float)
    tries = 200 * len(rad) + 1000
    pos, placed = _rsa(rad, lo, hi, rng.random((tries, dim)), tries)
    if placed < len(rad):
        raise RuntimeError(
            f"random sequential addition placed only {placed} of {len(rad)} grains at phi = {phi}: lower phi_start"
        )
    return pos, hi


# Settled packing fractions used only to size the extra grains of a top cut (the depth actually
# cut is recorded in the packing's diagnostics): the deposits' phi in 2D (10 % spread) and 3D.
PHI_SETTLED = {2: 0.84, 3: 0.60}


def top_cut_grains(prm: PackingParams) -> int:
    """Number of grains deposited above ``n_grains`` for a top cut of ``prm.top_cut`` d.

    Parameters
    ----------
    prm : PackingParams

    Returns
    -------
    int
        round(top_cut x container cross-section x phi / mean grain volume), with phi from
        :data:`PHI_SETTLED`; 0 without a cut.

    Raises
    ------
    ValueError
        If ``top_cut`` is negative or not finite.
    """
    if not (np.isfinite(prm.top_cut) and prm.top_cut >= 0.0):
        raise ValueError(f"deposition.top_cut must be a finite depth >= 0 [d], got {prm.top_cut!r}")
    if prm.top_cut == 0.0:
        return 0
    w = prm.polydispersity
    # mean grain volume at mean diameter 1: E[d^2] = 1 + w^2 / 3 (2D), E[d^3] = 1 + w^2 (3D)
    vbar = np.pi / 4.0 * (1.0 + w * w / 3.0) if prm.dim == 2 else np.pi / 6.0 * (1.0 + w * w)
    return int(round(prm.top_cut * float(np.prod(prm.width)) * PHI_SETTLED[prm.dim] / vbar))


def cut_top(x, rad, n_keep: int):
    """Keep the ``n_keep`` grains whose tops are lowest, rescaled to mean diameter 1.

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Grain centres, the last axis vertical [d].
    rad : ndarray, shape (N,)
        Radii [d].
    n_keep : int
        Grains kept, at most N.

    Returns
    -------
    x : ndarray, shape (n_keep, D)
        The kept centres, in their original order, times s [d].
    rad : ndarray, shape (n_keep,)
        Their radii times s [d].
    s : float
        The scale factor 1 / (mean kept diameter): a similarity, so no overlap or gap changes
        sign and the length unit stays the mean diameter.
    top : float
        Height of the highest kept top after scaling [d] (the lid goes there).
    """
    tops = x[:, -1] + rad
    keep = np.sort(np.argsort(tops, kind="stable")[:n_keep])
    s = 1.0 / (2.0 * float(rad[keep].mean()))
    xk, rk = x[keep] * s, rad[keep] * s
    return xk, rk, s, float(np.max(xk[:, -1] + rk))


def make_packing(prm: PackingParams, progress=None) -> Packing:
    """Deposit, come to rest, switch gravity off, relax strain-free (module doc).

    Parameters
    ----------
    prm : PackingParams
        The protocol's parameters.
    progress : callable, optional
        ``progress(state, ke)`` after every block of the fall (the MD state and the kinetic
        energy per grain).

    Returns
    -------
    Packing
        The strain-free packing, with its diagnostics.

    Raises
    ------
    ValueError
        If ``strain_free``, ``width``, the law or the unloading pressures are invalid, or another
        field is out of its range (:func:`mechtemp.dem.arguments.check_packing_params`).
    TypeError
        If a count or seed is not an integer (:func:`mechtemp.dem.arguments.check_packing_params`).
    RuntimeError
        If the fall does not come to rest within ``max_time``, or the strain-free
        relaxation leaves an overlap above ``overlap_tol``.
    """
    from mechtemp.dem.arguments import check_packing_params
    from mechtemp.dem.contact import law_id

    check_packing_params(prm)  # each bad field named, before any compute
    if prm.boundary == "periodic":
        return make_periodic_packing(prm)
    if prm.boundary != "walls":
        raise ValueError(f"boundary must be 'walls' or 'periodic', got {prm.boundary!r}")
    t0 = time.perf_counter()
    if prm.strain_free not in ("quasistatic", "dynamic"):
        raise ValueError(f"deposition.strain_free must be 'quasistatic' or 'dynamic', got {prm.strain_free!r}")
    if prm.strain_free == "quasistatic":
        unload_stages(prm.jam_pressure, prm.unload_pressure)  # refuses a bad pair before any compute
    rng = np.random.default_rng(prm.seed)
    dim = prm.dim
    if len(prm.width) != dim - 1:
        raise ValueError(f"width needs {dim - 1} entries for a {dim}D packing, got {prm.width}")
    law = law_id(prm.law, dim)
    n_extra = top_cut_grains(prm)
    rad = draw_radii(prm.n_grains + n_extra, prm.polydispersity, rng)
    pos, top = random_gas(rad, prm.width, prm.phi_start, rng)
    # container: side walls at 0 and width, floor at 0, no lid (far above the gas)
    walls = np.ravel([[0.0, w] for w in prm.width] + [[0.0, 10.0 * top[-1] + 10.0]])
    mass = np.pi * rad**2 if dim == 2 else 4.0 / 3.0 * np.pi * rad**3
    # dashpot rate for the restitution coefficient e of a linear contact of stiffness k between
    # the two lightest grains: damping ratio zeta = -ln e / sqrt(pi^2 + ln^2 e),
    # gamma_n = 2 zeta omega_0.  k: the 2D laws' small-overlap stiffness pi E*/2; in 3D the
    # paper3d stiffness 2^(5/2) E* sqrt(R* delta) at a typical impact overlap delta = 1e-2 d
    # with R* = 1/4 (equal grains of diameter 1), i.e. 4 E* sqrt(0.25 * 1e-2) up to the factor
    # 2^(1/2); e is therefore approximate in 3D (Hertzian contacts have no single restitution).
    k = 0.5 * np.pi * prm.Es if dim == 2 else 4.0 * prm.Es * np.sqrt(0.25 * 1e-2)
    meff = 0.5 * mass.min()
    lne = np.log(prm.restitution)
    zeta = -lne / np.sqrt(np.pi**2 + lne**2)
    gamma_n = 2.0 * zeta * np.sqrt(k / meff)
    md = VelocityVerlet(rad, walls, law, prm.Es, gravity=prm.gravity, gamma=prm.drag, gamma_n=gamma_n, mass=mass)
    s = MDState(pos.copy(), np.zeros_like(pos))
    f = np.zeros_like(pos)
    md.forces(s.x, f)
    dt = md.stable_dt(prm.dt_safety)
    ke_stop = prm.ke_tol * float(mass.mean()) * prm.gravity
    ke = np.inf
    # at rest means fallen and settled (mechtemp.dem.settling): grains that start at rest have no
    # kinetic energy before they have fallen, so not before the top of the gas can have come
    # down to a settled column, and only with the deposit's top below that column's (+ 2 grains)
    from mechtemp.dem import settling

    area = float(np.prod(prm.width))
    t_min = settling.min_fall_time(
        float(mass.sum()), area, dim, phi_start=prm.phi_start, gravity=prm.gravity, drag=prm.drag
    )
    h_max = settling.settled_height_max(float(mass.sum()), area, dim) + 4.0 * float(rad.max())
    top_now = float(np.max(s.x[:, -1] + rad))
    while s.t < prm.max_time:
        s, f, e = md.run(s, dt, prm.block_steps, f)
        ke = 0.5 * float(np.sum(mass[:, None] * s.v**2)) / rad.size
        dt = min(dt, md.stable_dt(prm.dt_safety))
        top_now = float(np.max(s.x[:, -1] + rad))
        if progress:
            progress(s, ke)
        if ke < ke_stop and s.t >= t_min and top_now <= h_max:
            break
    settled = ke < ke_stop and s.t >= t_min and top_now <= h_max
    t_fall = time.perf_counter() - t0
    log.info(
        "deposition: t=%.1f tau, %d steps, KE/grain=%.3e (%s)",
        s.t,
        s.steps,
        ke,
        "at rest" if settled else "max_time reached",
    )
    if not settled:
        raise RuntimeError(
            f"deposition did not come to rest within deposition.max_time = {prm.max_time:g} tau: kinetic "
            f"energy per grain {ke:.3e} (at rest below deposition.ke_tol x m g d = {ke_stop:.3e}), the "
            f"deposit's top at {top_now:.4g} d (settled below {h_max:.4g} d), after {s.t:.4g} tau (the gas "
            f"cannot have settled in less than the minimum fall time {t_min:.4g} tau); raise "
            f"deposition.max_time (or deposition.ke_tol); nothing was written"
        )
    # gravity off: relax overlaps with the lid open
    prob = Problem(ref=s.x, rad=rad, wall_ref=walls, law=law, Es=prm.Es, pressure=None, mass=mass)
    from mechtemp.dem.contact import pair_force_energy

    rmin = float(rad.min())
    e_tol = pair_force_energy(law, 2.0 * rmin - prm.overlap_tol, rmin, rmin, prm.Es)[1]
    res = relax(
        prob, tol_force=0.0, tol_stress=1.0, max_iter=500_000, log_every=0, params=FireParams(), tol_energy=e_tol
    )
    x = prob.ref + res.state.q[: rad.size * dim].reshape(-1, dim)
    from mechtemp.dem.contact_lists import contact_list, wall_contact_list

    top_y = float(np.max(x[:, -1] + rad))
    lo = np.zeros(dim)
    hi = np.array(list(prm.width) + [top_y])
    cut = {}
    if n_extra:
        top_rough = top_y
        x, rad, scale, top_y = cut_top(x, rad, prm.n_grains)
        hi = np.array([w * scale for w in prm.width] + [top_y])
        cut = {"top_cut_grains": n_extra, "top_cut_depth": top_rough * scale - top_y, "top_cut_scale": scale}
    _, _, _, ov, _ = contact_list(x, rad, law, prm.Es)
    _, _, _, wov = wall_contact_list(x, rad, lo, hi, law, prm.Es)
    max_ov = float(max(ov.max(initial=0.0), wov.max(initial=0.0)))
    diag = {
        "deposition_time": s.t,
        "deposition_steps": s.steps,
        "deposition_dt": dt,
        "deposition_wall_time": t_fall,
        "kinetic_energy_per_grain_at_stop": ke,
        "settled": bool(settled),
        "relax_iterations": res.iterations,
        "relax_reason": res.reason,
        "max_overlap": max_ov,
        "n_overlaps": int((ov > prm.overlap_tol).sum()),
        "wall_time": time.perf_counter() - t0,
        "gamma_n": gamma_n,
        **cut,
    }
    if prm.strain_free == "dynamic" and max_ov > prm.overlap_tol:
        raise RuntimeError(
            f"strain-free relaxation stalled ({res.reason} after {res.iterations} FIRE iterations) with a "
            f"largest overlap of {max_ov:.3e} d > deposition.overlap_tol = {prm.overlap_tol:g} d; raise "
            f"deposition.overlap_tol or use deposition.strain_free: quasistatic; nothing was written"
        )
    if prm.strain_free == "quasistatic":
        x, lo, hi, qdiag = quasistatic_strain_free(x, rad, lo, hi, law=law, Es=prm.Es, prm=prm)
        diag.update(qdiag)
        diag["wall_time"] = time.perf_counter() - t0
    return Packing(x, rad, lo, hi, diag)


def periodic_gas(rad, dim: int, phi: float, rng):
    """Non-overlapping random centres in a periodic square (cube) cell at packing fraction ``phi``.

    Random sequential addition inside [R, L - R] of each axis, so that no pair overlaps
    across the cell's faces either.

    Parameters
    ----------
    rad : ndarray, shape (N,)
        Grain radii [d].
    dim : int
        Dimension, 2 or 3.
    phi : float
        Packing fraction of the gas.
    rng : numpy.random.Generator
        Source of the draws.

    Returns
    -------
    pos : ndarray, shape (N, D)
        Grain centres [d].
    L : float
        The cell's side [d] (the cell is [0, L]^D).

    Raises
    ------
    RuntimeError
        If random sequential addition cannot place every grain.
    """
    vol = np.pi * rad**2 if dim == 2 else 4.0 / 3.0 * np.pi * rad**3
    L = float((vol.sum() / phi) ** (1.0 / dim))
    tries = 200 * len(rad) + 1000
    pos, placed = _rsa(rad, np.zeros(dim), np.full(dim, L), rng.random((tries, dim)), tries)
    if placed < len(rad):
        raise RuntimeError(
            f"random sequential addition placed only {placed} of {len(rad)} grains at phi = {phi}: lower phi_start"
        )
    return pos, L


def make_periodic_packing(prm: PackingParams) -> Packing:
    """A strain-free packing in a periodic cell: a random gas jammed quasi-statically.

    Gravity cannot act in a fully periodic cell, so the paper's deposition has no analogue;
    this is the field's jamming protocol instead (O'Hern et al., Phys. Rev. E 68, 011306
    (2003)) on the walled route's own steps: radii as :func:`draw_radii`, a random gas at
    ``phi_start`` in a square (cube) cell (:func:`periodic_gas`), pressed hydrostatically at
    ``jam_pressure`` (the cell's sides are the degrees of freedom, every normal stress = p),
    unloaded in decades to ``unload_pressure`` and dilated strain-free
    (:func:`quasistatic_strain_free`).  Deterministic from ``seed``.

    Parameters
    ----------
    prm : PackingParams
        ``boundary = "periodic"``; ``width``, gravity and the fall's keys are not used.

    Returns
    -------
    Packing
        The strain-free packing (``boundary = "periodic"``, the cell [0, L]^D dilated).
    """
    from mechtemp.dem.contact import law_id

    t0 = time.perf_counter()
    unload_stages(prm.jam_pressure, prm.unload_pressure)  # refuses a bad pair before any compute
    rng = np.random.default_rng(prm.seed)
    dim = prm.dim
    law = law_id(prm.law, dim)
    rad = draw_radii(prm.n_grains, prm.polydispersity, rng)
    pos, L = periodic_gas(rad, dim, prm.phi_start, rng)
    lo, hi = np.zeros(dim), np.full(dim, L)
    x, lo, hi, qdiag = quasistatic_strain_free(pos, rad, lo, hi, law=law, Es=prm.Es, prm=prm, boundary="periodic")
    diag = {"gas_side": L, "phi_start": prm.phi_start, **qdiag, "wall_time": time.perf_counter() - t0}
    return Packing(x, rad, lo, hi, diag, boundary="periodic")


def unload_stages(jam_pressure: float, unload_pressure: float) -> list:
    """Stresses of the quasi-static route: the press, then one stage per decade down to
    ``unload_pressure`` (the last stage may be less than a decade).

    Parameters
    ----------
    jam_pressure : float
        Stress of the press [E].
    unload_pressure : float
        Lowest stress [E], in (0, jam_pressure].

    Returns
    -------
    list of float
        The stresses [E], decreasing.

    Raises
    ------
    ValueError
        Unless 0 < unload_pressure <= jam_pressure.
    """
    if not (0 < unload_pressure <= jam_pressure):
        raise ValueError(f"need 0 < unload_pressure <= jam_pressure, got {unload_pressure!r}, {jam_pressure!r}")
    stages = [float(jam_pressure)]
    while stages[-1] > unload_pressure * (1 + 1e-9):
        nxt = stages[-1] / 10.0
        stages.append(nxt if nxt > unload_pressure * (1 + 1e-6) else float(unload_pressure))
    return stages


def dilate_strain_free(x, rad, lo, hi, *, law: int, Es: float, margin: float = 1e-3, boundary: str = "walls"):
    """Remove every overlap by one uniform dilation about the box centre c.

    x -> c + (1 + eps)(x - c) (walls likewise) multiplies every centre distance r and every
    centre-wall distance h by 1 + eps, so eps = (1 + margin) max(delta / r, delta_w / h) opens
    every grain-grain and grain-wall contact.  Returns (x, lo, hi, eps).

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Grain centres [d].
    rad : ndarray, shape (N,)
        Grain radii [d].
    lo, hi : ndarray, shape (D,)
        Wall planes [d].
    law : int
        Contact law id.
    Es : float
        Reduced modulus E_* [E].
    margin : float
        Relative margin of the dilation.
    boundary : {"walls", "periodic"}
        Periodic: the cell is dilated likewise (minimum-image distances scale by 1 + eps) and
        there are no wall contacts.

    Returns
    -------
    x : ndarray, shape (N, D)
        Dilated centres [d].
    lo, hi : ndarray, shape (D,)
        Dilated wall planes [d].
    eps : float
        The dilation.
    """
    _, _, _, ov, br, wov, g = _overlaps(x, rad, lo, hi, law, Es, boundary)
    ratio = 0.0
    if len(ov):
        ratio = float(np.max(ov / np.linalg.norm(br, axis=1)))
    if len(wov):
        ratio = max(ratio, float(np.max(wov / (rad[g] - wov))))
    eps = (1.0 + margin) * ratio
    c = 0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
    return c + (1 + eps) * (x - c), c + (1 + eps) * (lo - c), c + (1 + eps) * (hi - c), eps


def _overlaps(x, rad, lo, hi, law, Es, boundary):
    """Grain-grain contacts (i, j, f, overlap, branch) and the wall overlaps and their grains
    of a state, for the walls or (no wall contacts) a periodic cell."""
    from mechtemp.dem.contact_lists import contact_list, wall_contact_list

    periodic = boundary == "periodic"
    i, j, f, ov, br = contact_list(x, rad, law, Es, cell=(lo, hi) if periodic else None)
    if periodic:
        return i, j, f, ov, br, np.zeros(0), np.zeros(0, dtype=np.int64)
    g, _, _, wov = wall_contact_list(x, rad, lo, hi, law, Es)
    return i, j, f, ov, br, wov, g


def undilate(x, lo, hi, eps: float):
    """The inverse of :func:`dilate_strain_free`: x -> c + (x - c) / (1 + eps) about the box
    centre c (which the dilation leaves in place), walls likewise.  Applied to the strain-free
    packing with its recorded ``dilation`` it gives back the last unloading stage's state (to
    rounding): the affine start of a compaction that has the contacts closed as they were at
    ``unload_pressure`` (the scene key ``undo_dilation``, docs/engine.md).  Returns (x, lo, hi).

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Grain centres [d].
    lo, hi : ndarray, shape (D,)
        Wall planes [d].
    eps : float
        The dilation to undo, >= 0.

    Returns
    -------
    x : ndarray, shape (N, D)
        Compressed centres [d].
    lo, hi : ndarray, shape (D,)
        Compressed wall planes [d].

    Raises
    ------
    ValueError
        If ``eps`` is negative (or NaN).
    """
    if not eps >= 0:
        raise ValueError(f"a dilation is >= 0, got {eps!r}")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = 0.5 * (lo + hi)
    return c + (np.asarray(x, float) - c) / (1 + eps), c + (lo - c) / (1 + eps), c + (hi - c) / (1 + eps)


def quasistatic_strain_free(x, rad, lo, hi, *, law: int, Es: float, prm: PackingParams, boundary: str = "walls"):
    """Step 5 of the module doc: press, unload by decades, dilate.  Returns (x, lo, hi, diagnostics).

    Parameters
    ----------
    x : ndarray, shape (N, D)
        Grain centres of the released deposit [d].
    rad : ndarray, shape (N,)
        Grain radii [d].
    lo, hi : ndarray, shape (D,)
        Wall planes [d].
    law : int
        Contact law id.
    Es : float
        Reduced modulus E_* [E].
    prm : PackingParams
        Supplies jam_pressure, unload_pressure, unload_tol, unload_max_iter and overlap_tol.
    boundary : {"walls", "periodic"}
        The container (periodic: ``lo``, ``hi`` are the cell's faces).

    Returns
    -------
    x : ndarray, shape (N, D)
        Strain-free grain centres [d].
    lo, hi : ndarray, shape (D,)
        Wall planes [d].
    diagnostics : dict
        FIRE iterations per stage and in all, the dilation, the largest overlap left [d] and
        the number of overlaps.

    Raises
    ------
    RuntimeError
        If a stage does not converge, or the dilation leaves an overlap above ``overlap_tol``.
    """
    from mechtemp.dem.compaction import CompactionParams, compact

    cp = CompactionParams(
        tol_force=prm.unload_tol,
        tol_stress=prm.unload_tol,
        max_iter=prm.unload_max_iter,
        log_every=50_000,
        history_every=10_000,
        checkpoint_every=10**12,
    )
    its = []
    for p in unload_stages(prm.jam_pressure, prm.unload_pressure):
        r = compact(x, rad, lo, hi, pressure=p, law=law, Es=Es, params=cp, boundary=boundary)
        if not r.record["converged"]:
            raise RuntimeError(
                f"quasi-static strain-free route: the stage at {p:.3g} E did not converge "
                f"({r.record['reason']}) within {prm.unload_max_iter} FIRE iterations (residual "
                f"{r.record['max_residual']:.3e}, stress error {r.record['stress_error']:.3e}); raise "
                f"deposition.unload_max_iter or loosen deposition.unload_tol"
            )
        x, lo, hi = r.positions, r.box_lo, r.box_hi
        its.append(int(r.record["iterations"]))
        log.info("quasi-static route: %.3g E converged in %d FIRE iterations", p, its[-1])
    x, lo, hi, eps = dilate_strain_free(x, rad, lo, hi, law=law, Es=Es, boundary=boundary)
    _, _, _, ov, _, wov, _ = _overlaps(x, rad, lo, hi, law, Es, boundary)
    max_ov = float(max(ov.max(initial=0.0), wov.max(initial=0.0)))
    if max_ov > prm.overlap_tol:
        raise RuntimeError(
            f"quasi-static strain-free route: the dilation by {eps:.3e} left an overlap "
            f"of {max_ov:.3e} d > deposition.overlap_tol = {prm.overlap_tol:g} d"
        )
    return (
        x,
        lo,
        hi,
        {
            "strain_free": "quasistatic",
            "unload_iterations": its,
            "unload_iterations_total": int(sum(its)),
            "dilation": eps,
            "max_overlap": max_ov,
            "n_overlaps": int((ov > 0).sum()),
        },
    )


def packing_dataset(pk: Packing, *, law: str, Es: float):
    """A packing as a self-describing xarray Dataset.

    Parameters
    ----------
    pk : Packing
        The packing.
    law : str
        Its contact law's name (stored as an attribute).
    Es : float
        Reduced modulus E_* / E (stored as ``Es_over_E``).

    Returns
    -------
    xarray.Dataset
        positions, radii, box_lo, box_hi [d: units "1", reduced_unit d]; attributes: dim, boundary,
        law, Es_over_E, n_grains, packing_fraction and the diagnostics.
    """
    import xarray as xr

    dim = pk.positions.shape[1]
    axes = ["x", "y", "z"][:dim]
    L = reduced_attrs(LENGTH_UNIT)
    ds = xr.Dataset(
        {
            "positions": (("grain", "axis"), pk.positions, {**L, "long_name": "grain centre"}),
            "radii": (("grain",), pk.radii, {**L, "long_name": "grain radius"}),
            "box_lo": (("axis",), pk.box_lo, {**L, "long_name": face_name(pk.boundary, "lower")}),
            "box_hi": (("axis",), pk.box_hi, {**L, "long_name": face_name(pk.boundary, "upper")}),
        },
        coords={"axis": ("axis", axes, {"long_name": "Cartesian axis"})},
    )
    diag = {k: (int(v) if isinstance(v, (bool, np.bool_)) else v) for k, v in pk.diagnostics.items()}
    ds.attrs.update(
        {
            "dim": dim,
            "boundary": pk.boundary,
            "law": law,
            "Es_over_E": Es,
            "n_grains": int(len(pk.radii)),
            "packing_fraction": pk.packing_fraction,
            **{k: (float(v) if isinstance(v, (np.floating,)) else v) for k, v in diag.items()},
        }
    )
    return ds


def face_name(boundary: str, side: str) -> str:
    """The ``long_name`` of a box bound in a packing or compaction file: the walls' planes or
    the periodic cell's faces.

    Parameters
    ----------
    boundary : {"walls", "periodic"}
        The container.
    side : {"lower", "upper"}
        Which bound (``box_lo`` or ``box_hi``).

    Returns
    -------
    str
        E.g. ``"lower wall positions"``.
    """
    return f"{side} wall positions" if boundary == "walls" else f"{side} faces of the periodic cell"


def packing_from_dataset(ds) -> Packing:
    """The :class:`Packing` of a :func:`packing_dataset` Dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        A packing file's contents.

    Returns
    -------
    Packing
        Its arrays; the diagnostics are the Dataset's attributes.
    """
    return Packing(
        np.asarray(ds["positions"].values, float),
        np.asarray(ds["radii"].values, float),
        np.asarray(ds["box_lo"].values, float),
        np.asarray(ds["box_hi"].values, float),
        dict(ds.attrs),
        boundary=str(ds.attrs.get("boundary", "walls")),
    )
