"""Stability cases of the engine under loads and bad starts: deposited packings at the paper's
lowest and highest loads and beyond, N = 1, 2, 3 grains against their analytic boxes, a lattice
started with 30 % overlaps, grains outside the box, FIRE's time step above its stability limit.

Each case returns one row (:mod:`mechtemp.studies.stability_rows`); its parameters are the
config's ``stability.<case>`` block (:func:`mechtemp.studies.stability.cases` passes them), the
engine's settings come from ``settings`` (default: the shipped config's).
"""

from __future__ import annotations

import time

import numpy as np

from mechtemp.dem import contact as C
from mechtemp.dem.minimize import DivergenceError, FireParams, Minimiser, Problem
from mechtemp.dem.states import box_walls, jammed_gas, lattice_sites
from mechtemp.studies.stability_rows import enthalpy_trend, new_row, overlap_outcome, run_refused, run_relax
from mechtemp.studies.stability_settings import Settings, settings_or_default

_PACKINGS: dict = {}


def packing(dim: int, n: int, width: float, polydispersity: float, seed: int, *, settings: Settings | None = None):
    """A deposited, strain-free packing of the packing cases (cached per parameters).

    Parameters
    ----------
    dim, n, width, polydispersity, seed
        As :meth:`Settings.packing_params`: dimension, grains, container width [d], half-width
        of the diameters [-], deposition seed.
    settings : Settings, optional
        The deposition block, the scene's law and E_*; default the shipped config's.

    Returns
    -------
    mechtemp.dem.deposition.Packing
    """
    from mechtemp.dem.deposition import make_packing

    prm = settings_or_default(settings).packing_params(dim, n, width, polydispersity, seed)
    key = repr(prm)
    if key not in _PACKINGS:
        _PACKINGS[key] = make_packing(prm)
    return _PACKINGS[key]


def case_packing_load(
    case: str,
    dim: int,
    pressure: float,
    *,
    n: int,
    width: float,
    seed: int,
    max_iter: int,
    polydispersity: float | None = None,
    settings: Settings | None = None,
) -> dict:
    """A deposited packing of the scene's law compacted at ``pressure``; overlaps beyond
    ``engine.overlap_warn`` must be warned of, naming the contact.

    Parameters
    ----------
    case : str
        The row's name.
    dim : int
        Dimension, 2 or 3.
    pressure : float
        Hydrostatic stress [E].
    n, width, seed : int, float, int
        Grains, container width [d] and deposition seed of the packing (:func:`packing`).
    max_iter : int
        FIRE iteration cap.
    polydispersity : float, optional
        Default the scene's (``stability.packings.scene_<dim>d``).
    settings : Settings, optional

    Returns
    -------
    dict
        The row; ``check``: the record's largest overlap against the contact list, f-bar and
        (2D) the local psi6.
    """
    from mechtemp.dem.compaction import CompactionParams, compact

    st = settings_or_default(settings)
    scene = st.scene(dim)
    poly = scene["polydispersity"] if polydispersity is None else polydispersity
    pk = packing(dim, n, width, poly, seed, settings=st)
    law = C.law_id(scene["law"], dim)
    t0 = time.perf_counter()
    row = new_row(case, dim, law, n, pressure)
    prm = CompactionParams(
        tol_force=st.tol_force,
        tol_stress=st.tol_stress,
        skin=st.skin,
        max_iter=max_iter,
        log_every=0,
        history_every=st.history_every,
        overlap_warn=st.overlap_warn,
    )
    try:
        r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=pressure, law=law, Es=st.Es, params=prm)
    except (DivergenceError, ValueError) as exc:
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", ok=False, wall_time=time.perf_counter() - t0)
        return row
    rec = r.record
    mono, rises = enthalpy_trend(r.history)
    # the contact list's own check of the record's largest overlap (independent of the kernel)
    ov_all = np.concatenate([r.contacts["overlap"], r.wall_contacts["overlap"], [0.0]])
    ov_ok = abs(ov_all.max() / (2 * r.radii.mean()) - rec["max_overlap_over_d"]) < 1e-12
    warned = rec["max_overlap_over_d"] > st.overlap_warn
    extra = ""
    if dim == 2 and rec["converged"]:
        from mechtemp.measure import neighbour_pairs, psi6, psi6_summary

        src, dst = neighbour_pairs(r.positions, r.radii, r.contacts["i"], r.contacts["j"])
        extra = f"; local psi6 = {psi6_summary(psi6(r.positions, src, dst))['local']:.3f}"
    row.update(
        outcome=overlap_outcome(
            rec["converged"], rec["reason"], rec["max_overlap_over_d"], rec["max_overlap_contact"], st.overlap_warn
        ),
        ok=bool(rec["converged"] and ov_ok and rec["overlap_warning"] == warned),
        iterations=rec["iterations"],
        residual=rec["max_residual"],
        stress_error=rec["stress_error"],
        max_overlap_over_d=rec["max_overlap_over_d"],
        max_overlap_contact=rec["max_overlap_contact"],
        enthalpy_monotone=mono,
        enthalpy_rises=rises,
        check=f"record max_overlap matches the contact list: {ov_ok}; f-bar = {rec['mean_force']:.4g}{extra}",
        wall_time=time.perf_counter() - t0,
    )
    return row


def case_single_grain(
    *,
    pressure: float,
    box: float,
    max_iter: int,
    dim: int = 2,
    law: int = C.PAPER2D,
    name: str = "N=1 grain",
    settings: Settings | None = None,
) -> dict:
    """N = 1 in a box under p: the box shrinks onto the grain until each wall carries
    p x its length (2D) / area (3D).  Analytic: every wall force f = p (2h)^(D-1), h = R - delta_w(f).

    Also the wall pushed onto one grain by a pressure its geometric law "cannot hold" (paper2d
    saturates at f = pi E_* R / 4): statically a wall never passes the grain, since the length
    shrinks with h and p 2h = f(h) always has a root in (0, R); the case must converge there
    and warn of the overlap, naming the contact.

    Parameters
    ----------
    pressure : float
        Hydrostatic stress [E].
    box : float
        Side of the starting box [d] (the grain, R = 0.5 d, at its centre).
    max_iter : int
        FIRE iteration cap.
    dim : int
        Dimension, 2 or 3.
    law : int
        Contact law.
    name : str
        The row's name.
    settings : Settings, optional

    Returns
    -------
    dict
        The row; ``ok``: converged, wall force and box within the tolerance of the analytic
        ones, the overlap warned of (naming grain 0) exactly when beyond ``engine.overlap_warn``.
    """
    from scipy.optimize import brentq

    st = settings_or_default(settings)
    R = 0.5
    prob = Problem(
        ref=np.full((1, dim), box / 2),
        rad=np.array([R]),
        wall_ref=box_walls([box] * dim),
        law=law,
        Es=st.Es,
        pressure=pressure,
        skin=st.skin,
    )
    row, res = run_relax(name, prob, max_iter=max_iter, settings=st)
    if res is None:
        return row
    m = Minimiser(prob)
    w = m.walls(res.state.q)
    ext = w[1::2] - w[0::2]
    # analytic: the centre-wall distance h with f_wall(h) = p (2h)^(D-1), a root in (0, R)
    h = brentq(
        lambda hh: C.wall_force_energy(law, hh, R, st.Es)[0] - pressure * (2 * hh) ** (dim - 1),
        1e-12,
        R,
        xtol=1e-16,
        rtol=1e-15,
    )
    f = pressure * (2 * h) ** (dim - 1)
    err_f = float(np.max(np.abs(res.evaluation.wall_load / f - 1)))
    err_L = float(np.max(np.abs(ext / (2 * h) - 1)))
    # the solver stops once the stress error is below tol_stress: the wall force is exact to
    # that, the box (stiff in f) to ~tol_stress x the overlap, well inside 10 tol_stress
    warned = res.overlaps["max_overlap_over_d"] > st.overlap_warn
    row.update(
        ok=bool(
            res.converged
            and err_f < st.tol_stress
            and err_L < 10 * st.tol_stress
            and warned == ("warning" in row["outcome"])
            and (not warned or "grain 0" in row["outcome"])
        ),
        check=f"wall force / analytic - 1 = {err_f:.1e}, box / 2h - 1 = {err_L:.1e}",
    )
    return row


def case_few_grains(
    n: int, *, pressure: float, max_iter: int, dim: int = 2, law: int = C.PAPER2D, settings: Settings | None = None
) -> dict:
    """N = 2 or 3 grains, started off-symmetric in a loose box, pressed with p.  Checked: force
    balance and wall stress (the solver's criteria), plus the Love-Weber pressure of all
    contacts equal to p (an independent measure).

    Parameters
    ----------
    n : int
        Number of grains, in a row along x (box 1.2 d per grain).
    pressure : float
        Hydrostatic stress [E].
    max_iter : int
        FIRE iteration cap.
    dim : int
        Dimension, 2 or 3.
    law : int
        Contact law.
    settings : Settings, optional

    Returns
    -------
    dict
        The row; ``ok``: converged and the Love-Weber pressure within ``engine.tol_stress`` of p.
    """
    from mechtemp.dem.contact_lists import contact_list, wall_contact_list
    from mechtemp.measure import love_weber_stress

    st = settings_or_default(settings)
    rng = np.random.default_rng(n)
    L = 1.2 * n
    x = np.full((n, dim), 0.5 * 1.2)
    x[:, 0] = 0.6 + 1.2 * np.arange(n)
    x += rng.uniform(-0.05, 0.05, x.shape)  # off the symmetric saddle
    hi = np.array([L] + [1.2] * (dim - 1))
    prob = Problem(
        ref=x, rad=np.full(n, 0.5), wall_ref=box_walls(hi), law=law, Es=st.Es, pressure=pressure, skin=st.skin
    )
    row, res = run_relax(f"N={n} grains", prob, max_iter=max_iter, settings=st)
    if res is None:
        return row
    m = Minimiser(prob)
    xp, w = m.positions(res.state.q), m.walls(res.state.q)
    lo, hi = w[0::2], w[1::2]
    ci, cj, cf, co, cb = contact_list(xp, prob.rad, law, st.Es)
    wg, wi, wf, wo = wall_contact_list(xp, prob.rad, lo, hi, law, st.Es)
    _, p_lw = love_weber_stress(
        xp, ci, cb, cf, lo, hi, wall_grain=wg, wall_id=wi, wall_contact_force=wf, box_lo=lo, box_hi=hi
    )
    err = abs(p_lw / pressure - 1)
    row.update(
        ok=bool(res.converged and err < st.tol_stress),
        check=f"{len(ci)} grain contacts, {len(wg)} wall contacts; Love-Weber p / p - 1 = {err:.1e}; "
        f"box {' x '.join(f'{v:.4f}' for v in hi - lo)} d",
    )
    return row


def case_initial_overlap(
    dim: int,
    *,
    n_side: int,
    overlap: float,
    pressure: float,
    max_iter: int,
    law: int | None = None,
    settings: Settings | None = None,
) -> dict:
    """A lattice of grains overlapping their neighbours (and the walls) by ``overlap`` at the
    start, pressed with a modest p: the packing must expand to p's overlaps (~1e-3 d), not blow up.

    Parameters
    ----------
    dim : int
        Dimension, 2 or 3.
    n_side : int
        Grains per side of the square / cubic lattice.
    overlap : float
        Starting overlap of every contact [d].
    pressure : float
        Hydrostatic stress [E].
    max_iter : int
        FIRE iteration cap.
    law : int, optional
        Default paper2d (2D) / hertz3d (3D).
    settings : Settings, optional

    Returns
    -------
    dict
        The row; ``ok``: converged with every overlap below 0.05 d.
    """
    st = settings_or_default(settings)
    law = (C.PAPER2D if dim == 2 else C.HERTZ3D) if law is None else law
    s = 1.0 - overlap
    g = lattice_sites(n_side, dim)
    rng = np.random.default_rng(3)
    x = 0.5 - overlap / 2 + s * g + rng.normal(0, 0.01, g.shape)
    L = (n_side - 1) * s + 1.0 - overlap
    prob = Problem(
        ref=x,
        rad=np.full(len(x), 0.5),
        wall_ref=box_walls([L] * dim),
        law=law,
        Es=st.Es,
        pressure=pressure,
        skin=st.skin,
    )
    t0 = time.perf_counter()
    row, res = run_relax(f"initial overlap {overlap:.0%}", prob, max_iter=max_iter, settings=st)
    if res is None:
        return row
    ok = res.converged and res.overlaps["max_overlap_over_d"] < 0.05
    row.update(ok=bool(ok), check=f"start: overlaps {overlap:g} d; end: {res.overlaps['max_overlap_over_d']:.3g} d")
    row["wall_time"] = time.perf_counter() - t0
    return row


def case_grain_outside_box(dim: int = 2, across: bool = False, settings: Settings | None = None) -> dict:
    """A grain entirely outside the box, or one across a wall plane (centre beyond it, most of
    the body inside): refused at the door (Problem), naming the grain.  A grain whose centre
    is inside but whose body overlaps a wall is an ordinary wall contact and is accepted.

    Parameters
    ----------
    dim : int
        Dimension, 2 or 3.
    across : bool
        The third grain's centre just beyond the upper x wall (2.55 d, wall at 2.5 d) instead
        of wholly outside (3.2 d).
    settings : Settings, optional

    Returns
    -------
    dict
        The row; ``ok``: Problem refused it (ValueError).
    """
    st = settings_or_default(settings)
    law = C.PAPER2D if dim == 2 else C.PAPER3D
    x = np.array([[0.6] * dim, [1.6] + [0.6] * (dim - 1), [(2.55 if across else 3.2)] + [0.6] * (dim - 1)])
    walls = box_walls([2.5] + [1.2] * (dim - 1))
    return run_refused(
        "grain across a wall plane" if across else "grain outside the box",
        dim,
        law,
        3,
        1e-3,
        lambda: Problem(ref=x, rad=np.full(3, 0.5), wall_ref=walls, law=law, Es=st.Es, pressure=1e-3),
    )


def case_dt_safety(
    dt_safety: float,
    *,
    n_grains: int,
    pressure: float,
    max_iter: int,
    mutate: bool = False,
    dt_start: float | None = None,
    settings: Settings | None = None,
) -> dict:
    """FIRE with dt_safety above the stability limit 2.  At the door (FireParams) it is refused
    (UnstableStepError, a DivergenceError and a ValueError); a value mutated into an existing
    FireParams slips past the door and meets the divergence detector (or, where the Gershgorin
    bound is loose enough, converges anyway).

    Parameters
    ----------
    dt_safety : float
        FIRE's step bound dt_max = dt_safety / omega_max [-].
    n_grains : int
        Grains of the jammed linear2d gas (:func:`mechtemp.dem.states.jammed_gas`).
    pressure : float
        Hydrostatic stress [E].
    max_iter : int
        FIRE iteration cap.
    mutate : bool
        False: build FireParams(dt_safety) (must be refused); True: set it on a built one and run.
    dt_start : float, optional
        FIRE's starting dt as a fraction of dt_max (default FIRE's).
    settings : Settings, optional

    Returns
    -------
    dict
        The row; ``ok``: refused at the door, or (mutated) a DivergenceError or a finite converged state.
    """
    st = settings_or_default(settings)
    label = (
        f"dt_safety = {dt_safety:g}"
        + (" (mutated after FireParams)" if mutate else "")
        + (f", dt_start = {dt_start:g}" if dt_start else "")
    )
    if not mutate:
        row = run_refused(label, 2, C.LINEAR2D, n_grains, pressure, lambda: FireParams(dt_safety=dt_safety))
        row["check"] = "expects UnstableStepError at FireParams()"
        return row
    prm = FireParams() if dt_start is None else FireParams(dt_start=dt_start)
    prm.dt_safety = dt_safety
    x, rad, walls = jammed_gas(np.random.default_rng(1), n_grains, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.LINEAR2D, Es=st.Es, pressure=pressure, skin=st.skin)
    row, res = run_relax(label, prob, params=prm, max_iter=max_iter, settings=st)
    # no silent answer: either a DivergenceError, or a converged state with finite numbers
    row["ok"] = (res is None and "DivergenceError" in row["outcome"]) or bool(
        res is not None and res.converged and np.all(np.isfinite(res.state.q))
    )
    row["check"] = "expects DivergenceError, or convergence where the Gershgorin bound is loose"
    return row
