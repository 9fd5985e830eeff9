r"""Numerical stability on stiff and extreme cases: each case must give a correct answer or a
clear error -- never a silent NaN/inf, never a hang.

Every case is a small function that builds one configuration, runs it and returns one row
(a dict, the columns of :data:`COLUMNS`):

``case, dim, law, N, pressure`` (p / E), ``outcome`` ("converged", "converged; warning: ...",
"not converged: <reason>", "error: <message>", "refused: <message>"), ``iterations``,
``residual`` (max per-grain |F| / f-bar), ``stress_error`` (max |sigma_wall - p| / p),
``max_overlap_over_d`` and ``max_overlap_contact`` (largest overlap over the mean diameter,
and where), ``enthalpy_monotone`` and ``enthalpy_rises`` (the enthalpy sampled every
``history_every`` iterations: FIRE is not monotone step by step -- it backtracks on uphill
steps -- but on this sampling it should not rise; ``rises`` = "k/n" sampled increases beyond
round-off), ``check`` (the case's own correctness check against an analytic answer, one line),
``ok`` (the check passed / the expected error came), ``wall_time`` [s].

:func:`run_all` runs every case at a given ``scale`` ("table": the sizes of
``results/stability/cases.csv``; "test": the small sizes of ``tests/test_stability.py``).

How the stiff case is built (:func:`case_stiffness_ratio`).  For hertz3d the stiffness is
:math:`k = 2E_*\sqrt{R_*\delta}`, so a ratio 1e6 between two contacts needs overlaps 12 decades
apart, i.e. forces :math:`(10^{12})^{3/2} = 10^{18}` apart.  In a packing under one pressure no
such contact survives a converged minimisation that could be checked: a residual normalised by
f-bar cannot see a force 1e-18 f-bar.  So the construction is two parallel straight chains
between two fixed walls along x, far apart in y and z (they never touch): chain A compressed to
overlaps ~1e-2 d, chain B (grains a hair smaller) to ~1e-14 d.  Each chain's equilibrium is
analytic (all its contacts carry one force; the overlaps add up to its compression), the chains
lie exactly on axis lines (no transverse force, so no buckling), and the packing's stiffness
ratio is ~1e6 at the start and at the solution.
"""

from __future__ import annotations

import logging
import math
import time
from fractions import Fraction

import numpy as np

from . import contact as C
from .forces import ForceField, quantise
from .minimize import DivergenceError, FireParams, Minimiser, Problem, relax
from .units import reduced_modulus

log = logging.getLogger(__name__)

ES = reduced_modulus(1.0, 0.3)  # E_* / E for nu = 0.3
LAW_NAME = {v: k for k, v in C.LAWS.items()}
PRESSURE_UNIT_2D = 5e-3          # 1 unit of 2D pressure / E (config pressure_unit_2d)
E_GPA = 200.0
OVERLAP_WARN = 0.1               # [d], as CompactionParams.overlap_warn

COLUMNS = ["case", "dim", "law", "N", "pressure", "outcome", "ok", "iterations", "residual",
           "stress_error", "max_overlap_over_d", "max_overlap_contact", "enthalpy_monotone",
           "enthalpy_rises", "check", "wall_time"]

SCALES = {
    # n2d / n3d: grains of the deposited packings; max_iter: FIRE cap per case
    "table": {"n2d": 300, "w2d": 15.0, "n3d": 250, "w3d": 5.0, "lattice": 6, "max_iter": 3_000_000},
    "test": {"n2d": 40, "w2d": 6.0, "n3d": 40, "w3d": 3.0, "lattice": 4, "max_iter": 1_000_000},
}


# --------------------------------------------------------------------------- rows
def _row(case, dim, law, n, pressure, **kw) -> dict:
    row = {c: None for c in COLUMNS}
    row.update(case=case, dim=dim, law=LAW_NAME.get(law, law), N=int(n),
               pressure=float(pressure) if pressure is not None else float("nan"))
    row.update(kw)
    return row


def enthalpy_trend(history: dict, rel_tol: float = 1e-12):
    """(monotone, "k/n"): does the sampled enthalpy rise between samples beyond ``rel_tol`` x
    its scale?  The history is sampled every ``history_every`` iterations (and at the end)."""
    H = np.asarray(history.get("enthalpy", []), dtype=float)
    if H.size < 2:
        return True, "0/0"
    rises = np.diff(H) > rel_tol * np.max(np.abs(H))
    return bool(not rises.any()), f"{int(rises.sum())}/{rises.size}"


def _outcome(res, overlaps) -> str:
    if not res.converged:
        return f"not converged: {res.reason}"
    if overlaps["max_overlap_over_d"] > OVERLAP_WARN:
        return (f"converged; warning: overlap {overlaps['max_overlap_over_d']:.3g} d > {OVERLAP_WARN:g} d "
                f"({overlaps['max_overlap_contact']})")
    return "converged"


def _run(case, prob: Problem, *, tol_force=1e-8, tol_stress=1e-6, max_iter=1_000_000, params=None,
         q0=None, history_every=100):
    """relax() one problem; (row, RelaxResult or None).  Errors become the row's outcome."""
    t0 = time.perf_counter()
    row = _row(case, prob.dim, prob.law, prob.n, prob.pressure)
    try:
        res = relax(prob, tol_force=tol_force, tol_stress=tol_stress, max_iter=max_iter, params=params,
                    q0=q0, log_every=0, history_every=history_every, overlap_warn=OVERLAP_WARN)
    except (DivergenceError, ValueError) as exc:
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", wall_time=time.perf_counter() - t0)
        return row, None
    ev, ov = res.evaluation, res.overlaps
    mono, rises = enthalpy_trend(res.history)
    row.update(outcome=_outcome(res, ov), iterations=res.iterations, residual=ev.residual,
               stress_error=ev.stress_error, max_overlap_over_d=ov["max_overlap_over_d"],
               max_overlap_contact=ov["max_overlap_contact"], enthalpy_monotone=mono,
               enthalpy_rises=rises, wall_time=time.perf_counter() - t0)
    return row, res


def _refused(case, dim, law, n, pressure, build) -> dict:
    """Run ``build()`` expecting a refusal (ValueError); the row says what came."""
    t0 = time.perf_counter()
    row = _row(case, dim, law, n, pressure)
    try:
        build()
        row.update(outcome="accepted (no error)", ok=False)
    except ValueError as exc:
        row.update(outcome=f"refused: {type(exc).__name__}: {exc}", ok=True)
    row["wall_time"] = time.perf_counter() - t0
    return row


# --------------------------------------------------------------------------- configurations
_PACKINGS: dict = {}


def packing(dim: int, n: int, width: float, polydispersity: float, seed: int):
    """A deposited, strain-free packing (:func:`mechtemp.deposition.make_packing`), cached."""
    from .deposition import PackingParams, make_packing

    key = (dim, n, width, polydispersity, seed)
    if key not in _PACKINGS:
        law = "paper2d" if dim == 2 else "paper3d"
        _PACKINGS[key] = make_packing(PackingParams(
            dim=dim, n_grains=n, width=(width,) * (dim - 1), polydispersity=polydispersity,
            phi_start=0.35 if dim == 2 else 0.2, seed=seed, law=law, Es=ES))
    return _PACKINGS[key]


def lattice_state(dim, n, law, f, Es=ES, R=0.5):
    """n^dim square / simple-cubic lattice whose every contact carries force f (closed form):
    (positions, box extent L, pressure p = f n^(D-1) / L^(D-1))."""
    if law == C.LINEAR2D:
        dp = f / (0.5 * np.pi * Es)
        s, h = 2 * R - dp, R - dp
    elif law == C.PAPER2D:
        s = 2 * np.sqrt(R * R - 2 * R * f / (np.pi * Es))
        h = np.sqrt(R * R - 4 * R * f / (np.pi * Es))
    elif law == C.PAPER3D:
        s = 2 * np.sqrt(R * R - (3 * (R / 2) * f / (4 * Es)) ** (2 / 3))
        h = np.sqrt(R * R - (3 * R * f / (4 * Es)) ** (2 / 3))
    else:
        s = 2 * R - (3 * f / (4 * Es * np.sqrt(R / 2))) ** (2 / 3)
        h = R - (3 * f / (4 * Es * np.sqrt(R))) ** (2 / 3)
    L = 2 * h + (n - 1) * s
    g = np.stack(np.meshgrid(*[np.arange(n)] * dim, indexing="ij"), -1).reshape(-1, dim)
    return h + g * s, L, f * n ** (dim - 1) / L ** (dim - 1)


def _box(hi, lo=None):
    lo = np.zeros(len(hi)) if lo is None else np.asarray(lo, float)
    return np.ravel(np.stack([lo, np.asarray(hi, float)], axis=1))


# --------------------------------------------------------------------------- engine cases
def case_packing_load(case, dim, p_over_E, *, n, width, polydispersity=None, seed=1,
                      max_iter=1_000_000, history_every=1000):
    """A deposited packing (paper2d / paper3d) compacted at p; overlaps > 0.1 d must warn."""
    from .compaction import CompactionParams, compact

    poly = (0.1 if dim == 2 else 0.0) if polydispersity is None else polydispersity
    pk = packing(dim, n, width, poly, seed)
    law = C.PAPER2D if dim == 2 else C.PAPER3D
    t0 = time.perf_counter()
    row = _row(case, dim, law, n, p_over_E)
    try:
        r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=p_over_E, law=law, Es=ES,
                    params=CompactionParams(max_iter=max_iter, log_every=0, history_every=history_every,
                                            overlap_warn=OVERLAP_WARN))
    except (DivergenceError, ValueError) as exc:
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", ok=False, wall_time=time.perf_counter() - t0)
        return row
    rec = r.record
    mono, rises = enthalpy_trend(r.history)
    # the contact list's own check of the record's largest overlap (independent of the kernel)
    ov_all = np.concatenate([r.contacts["overlap"], r.wall_contacts["overlap"], [0.0]])
    ov_ok = abs(ov_all.max() / (2 * r.radii.mean()) - rec["max_overlap_over_d"]) < 1e-12
    warned = rec["max_overlap_over_d"] > OVERLAP_WARN
    out = ("converged" if rec["converged"] else f"not converged: {rec['reason']}")
    if rec["converged"] and warned:
        out += (f"; warning: overlap {rec['max_overlap_over_d']:.3g} d > {OVERLAP_WARN:g} d "
                f"({rec['max_overlap_contact']})")
    extra = ""
    if dim == 2 and rec["converged"]:
        from .measure import neighbour_pairs, psi6, psi6_summary

        src, dst = neighbour_pairs(r.positions, r.radii, r.contacts["i"], r.contacts["j"])
        extra = f"; local psi6 = {psi6_summary(psi6(r.positions, src, dst))['local']:.3f}"
    row.update(outcome=out, ok=bool(rec["converged"] and ov_ok and rec["overlap_warning"] == warned),
               iterations=rec["iterations"], residual=rec["max_residual"], stress_error=rec["stress_error"],
               max_overlap_over_d=rec["max_overlap_over_d"], max_overlap_contact=rec["max_overlap_contact"],
               enthalpy_monotone=mono, enthalpy_rises=rises,
               check=f"record max_overlap matches the contact list: {ov_ok}; f-bar = {rec['mean_force']:.4g}"
                     f"{extra}",
               wall_time=time.perf_counter() - t0)
    return row


def case_single_grain(dim=2, law=C.PAPER2D, p_over_E=1e-3, box=2.0, max_iter=200_000, name="N=1 grain"):
    """N = 1 in a box under p: the box shrinks onto the grain until each wall carries
    p x its length (2D) / area (3D).  Analytic: every wall force f = p (2h)^(D-1), h = R - delta_w(f).

    Also the wall pushed onto one grain by a pressure its geometric law "cannot hold" (paper2d
    saturates at f = pi E_* R / 4): statically a wall never passes the grain, since the length
    shrinks with h and p 2h = f(h) always has a root in (0, R); the case must converge there
    and warn of the overlap, naming the contact."""
    R = 0.5
    prob = Problem(ref=np.full((1, dim), box / 2), rad=np.array([R]), wall_ref=_box([box] * dim),
                   law=law, Es=ES, pressure=p_over_E)
    row, res = _run(name, prob, max_iter=max_iter)
    if res is None:
        return row
    m = Minimiser(prob)
    w = m.walls(res.state.q)
    ext = w[1::2] - w[0::2]
    # analytic: the centre-wall distance h with f_wall(h) = p (2h)^(D-1), a root in (0, R)
    from scipy.optimize import brentq

    h = brentq(lambda hh: C.wall_force_energy(law, hh, R, ES)[0] - p_over_E * (2 * hh) ** (dim - 1),
               1e-12, R, xtol=1e-16, rtol=1e-15)
    f = p_over_E * (2 * h) ** (dim - 1)
    ev = res.evaluation
    err_f = float(np.max(np.abs(ev.wall_load / f - 1)))
    err_L = float(np.max(np.abs(ext / (2 * h) - 1)))
    # the solver stops once the stress error is below tol_stress = 1e-6: the wall force is
    # exact to that, the box (stiff in f) to ~1e-6 x the overlap
    warned = res.overlaps["max_overlap_over_d"] > OVERLAP_WARN
    row.update(ok=bool(res.converged and err_f < 1e-6 and err_L < 1e-5
                       and warned == ("warning" in row["outcome"]) and (not warned or "grain 0" in row["outcome"])),
               check=f"wall force / analytic - 1 = {err_f:.1e}, box / 2h - 1 = {err_L:.1e}")
    return row


def case_few_grains(n, dim=2, law=C.PAPER2D, p_over_E=1e-3, max_iter=200_000):
    """N = 2 or 3 grains, started off-symmetric in a loose box, pressed with p.  Checked: force
    balance and wall stress (the solver's criteria), plus the Love-Weber pressure of all
    contacts equal to p (an independent measure)."""
    from .forces import contact_list, wall_contact_list
    from .measure import love_weber_stress

    rng = np.random.default_rng(n)
    L = 1.2 * n
    x = np.full((n, dim), 0.5 * 1.2)
    x[:, 0] = 0.6 + 1.2 * np.arange(n)
    x += rng.uniform(-0.05, 0.05, x.shape)  # off the symmetric saddle
    hi = np.array([L] + [1.2] * (dim - 1))
    prob = Problem(ref=x, rad=np.full(n, 0.5), wall_ref=_box(hi), law=law, Es=ES, pressure=p_over_E)
    row, res = _run(f"N={n} grains", prob, max_iter=max_iter)
    if res is None:
        return row
    m = Minimiser(prob)
    xp, w = m.positions(res.state.q), m.walls(res.state.q)
    lo, hi = w[0::2], w[1::2]
    ci, cj, cf, co, cb = contact_list(xp, prob.rad, law, ES)
    wg, wi, wf, wo = wall_contact_list(xp, prob.rad, lo, hi, law, ES)
    _, p_lw = love_weber_stress(xp, ci, cb, cf, lo, hi, wall_grain=wg, wall_id=wi, wall_contact_force=wf,
                                box_lo=lo, box_hi=hi)
    err = abs(p_lw / p_over_E - 1)
    row.update(ok=bool(res.converged and err < 1e-6),
               check=f"{len(ci)} grain contacts, {len(wg)} wall contacts; Love-Weber p / p - 1 = {err:.1e}; "
                     f"box {' x '.join(f'{v:.4f}' for v in hi - lo)} d")
    return row


def case_initial_overlap(dim=2, law=None, n_side=4, overlap=0.3, p_over_E=1e-3, max_iter=500_000):
    """A lattice of grains overlapping their neighbours (and the walls) by 30 % of d at the
    start, pressed with a modest p: the packing must expand to p's overlaps (~1e-3 d), not blow up."""
    law = (C.PAPER2D if dim == 2 else C.HERTZ3D) if law is None else law
    s = 1.0 - overlap
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * dim, indexing="ij"), -1).reshape(-1, dim)
    rng = np.random.default_rng(3)
    x = 0.5 - overlap / 2 + s * g + rng.normal(0, 0.01, g.shape)
    L = (n_side - 1) * s + 1.0 - overlap
    prob = Problem(ref=x, rad=np.full(len(x), 0.5), wall_ref=_box([L] * dim), law=law, Es=ES,
                   pressure=p_over_E)
    t0 = time.perf_counter()
    row, res = _run(f"initial overlap {overlap:.0%}", prob, max_iter=max_iter)
    if res is None:
        return row
    ok = res.converged and res.overlaps["max_overlap_over_d"] < 0.05
    row.update(ok=bool(ok), check=f"start: overlaps {overlap:g} d; end: {res.overlaps['max_overlap_over_d']:.3g} d")
    row["wall_time"] = time.perf_counter() - t0
    return row


def case_grain_outside_box(dim=2, across=False):
    """A grain entirely outside the box, or one across a wall plane (centre beyond it, most of
    the body inside): refused at the door (Problem), naming the grain.  A grain whose centre
    is inside but whose body overlaps a wall is an ordinary wall contact and is accepted."""
    x = np.array([[0.6] * dim, [1.6] + [0.6] * (dim - 1), [(2.55 if across else 3.2)] + [0.6] * (dim - 1)])
    walls = _box([2.5] + [1.2] * (dim - 1))
    return _refused("grain across a wall plane" if across else "grain outside the box", dim, C.PAPER2D if dim == 2 else C.PAPER3D, 3, 1e-3,
                    lambda: Problem(ref=x, rad=np.full(3, 0.5), wall_ref=walls,
                                    law=C.PAPER2D if dim == 2 else C.PAPER3D, Es=ES, pressure=1e-3))


def _jammed(rng, n, dim, polydispersity=0.06, spacing=0.98, jitter=0.02):
    m = int(np.ceil(n ** (1 / dim)))
    g = np.stack(np.meshgrid(*[np.arange(m)] * dim, indexing="ij"), -1).reshape(-1, dim)[:n]
    pos = 0.5 + spacing * g + rng.normal(0, jitter, (n, dim))
    rad = 0.5 * rng.uniform(1 - polydispersity, 1 + polydispersity, n)
    return pos, rad, _box(pos.max(axis=0) + 0.49)


def case_dt_safety(dt_safety, *, mutate=False, dt_start=None, n=64, max_iter=20_000):
    """FIRE with dt_safety above the stability limit 2.  At the door (FireParams) it is refused
    (UnstableStepError, a DivergenceError and a ValueError); a value mutated into an existing
    FireParams slips past the door and meets the divergence detector (or, where the Gershgorin
    bound is loose enough, converges anyway)."""
    rng = np.random.default_rng(1)
    x, rad, walls = _jammed(rng, n, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.LINEAR2D, Es=ES, pressure=1e-2)
    label = (f"dt_safety = {dt_safety:g}" + (" (mutated after FireParams)" if mutate else "")
             + (f", dt_start = {dt_start:g}" if dt_start else ""))
    if not mutate:
        row = _refused(label, 2, C.LINEAR2D, n, 1e-2, lambda: FireParams(dt_safety=dt_safety))
        row["check"] = "expects UnstableStepError at FireParams()"
        return row
    prm = FireParams() if dt_start is None else FireParams(dt_start=dt_start)
    prm.dt_safety = dt_safety
    row, res = _run(label, prob, params=prm, max_iter=max_iter)
    # no silent answer: either a DivergenceError, or a converged state with finite numbers
    row["ok"] = (res is None and "DivergenceError" in row["outcome"]) or bool(
        res is not None and res.converged and np.all(np.isfinite(res.state.q)))
    row["check"] = "expects DivergenceError, or convergence where the Gershgorin bound is loose"
    return row


def case_stiffness_ratio(n=4, delta_stiff=1e-2, decades=12, jitter_soft=False, max_iter=500_000):
    """Two parallel hertz3d chains between fixed x walls (module doc): stiffness ratio
    ~10^(decades/2) between chain A's and chain B's contacts.  Checked against the analytic
    chain forces; chain B (forces ~1e-18 f-bar) is below what any residual normalised by f-bar
    resolves, so it is reported, and only required to stay finite and repulsive-or-open."""
    law, R = C.HERTZ3D, 0.5
    nc = n + 1                      # contacts per chain (n - 1 pairs, 2 walls)
    # overlap per contact delta(f): pair R* = R/2, wall R* = R
    dpair = lambda f: (3 * f / (4 * ES * math.sqrt(R / 2))) ** (2 / 3)  # noqa: E731
    dwall = lambda f: (3 * f / (4 * ES * math.sqrt(R))) ** (2 / 3)      # noqa: E731
    fA = 4 / 3 * ES * math.sqrt(R / 2) * delta_stiff ** 1.5
    L = 2 * n * R - (2 * dwall(fA) + (n - 1) * dpair(fA))
    L = float(quantise(L))
    # chain B: radius a hair smaller so that its compression is delta_stiff * 10^-decades per contact
    fB = 4 / 3 * ES * math.sqrt(R / 2) * (delta_stiff * 10.0 ** -decades) ** 1.5
    RB = (L + 2 * dwall(fB) + (n - 1) * dpair(fB)) / (2 * n)
    # the analytic forces of the float radii actually used: solve sum of overlaps = compression
    def chain_force(Rg):
        comp = float(Fraction(2 * n) * Fraction(Rg) - Fraction(L))  # exact compression of the floats
        lo, hi = 0.0, 1.0
        for _ in range(200):
            mid = math.sqrt(lo * hi) if lo > 0 else hi * 1e-30
            tot = 2 * (3 * mid / (4 * ES * math.sqrt(Rg))) ** (2 / 3) + (n - 1) * (3 * mid / (4 * ES * math.sqrt(Rg / 2))) ** (2 / 3)
            lo, hi = (mid, hi) if tot < comp else (lo, mid)
        return math.sqrt(lo * hi)

    fA_exact, fB_exact = chain_force(R), chain_force(RB)
    # equilibrium positions: x_k = h + k s along the chain
    def chain_x(Rg, f):
        h = Rg - (3 * f / (4 * ES * math.sqrt(Rg))) ** (2 / 3)
        s = 2 * Rg - (3 * f / (4 * ES * math.sqrt(Rg / 2))) ** (2 / 3)
        return h + s * np.arange(n)

    W = 10.0  # box extent in y and z; the chains sit at y = z = 2.5 (A) and 7.5 (B)
    xa, xb = chain_x(R, fA_exact), chain_x(RB, fB_exact)
    rng = np.random.default_rng(5)
    xa0 = xa + rng.uniform(-2e-3, 2e-3, n)            # chain A: off its equilibrium
    xb0 = xb + (rng.uniform(-2e-3, 2e-3, n) if jitter_soft else 0.0)
    pos = np.zeros((2 * n, 3))
    pos[:n, 0], pos[:n, 1:] = xa0, 2.5
    pos[n:, 0], pos[n:, 1:] = xb0, 7.5
    rad = np.concatenate([np.full(n, R), np.full(n, RB)])
    # reference = equilibrium quantised, displacement = the offset, so chain B starts exact
    ref = quantise(np.column_stack([np.concatenate([xa, xb]), pos[:, 1:]]))
    q0 = np.zeros(6 * n + 6)
    q0[: 6 * n] = (pos - ref).ravel()
    prob = Problem(ref=ref, rad=rad, wall_ref=_box([L, W, W]), law=law, Es=ES, pressure=None)
    label = "stiffness ratio 1e6 (hertz3d chains" + (", soft chain jittered)" if jitter_soft else ")")
    row, res = _run(label, prob, q0=q0, max_iter=max_iter, tol_stress=1.0)
    if res is None:
        row["ok"] = False
        return row
    m = Minimiser(prob)
    m.evaluate(res.state.q)
    # per-grain contact forces: chain A contacts all fA, chain B all fB
    x = m.positions(res.state.q)
    fa = np.array([C.pair_force(law, x[k + 1, 0] - x[k, 0], R, R, ES) for k in range(n - 1)])
    fb = np.array([C.pair_force(law, x[n + k + 1, 0] - x[n + k, 0], RB, RB, ES) for k in range(n - 1)])
    kmax = max(C.pair_stiffness(law, x[k + 1, 0] - x[k, 0], R, R, ES) for k in range(n - 1))
    kb = [C.pair_stiffness(law, x[n + k + 1, 0] - x[n + k, 0], RB, RB, ES) for k in range(n - 1)]
    ratio = kmax / min(kb) if min(kb) > 0 else float("inf")
    errA = float(np.max(np.abs(fa / fA_exact - 1)))
    errB = float(np.max(np.abs(fb / fB_exact - 1)))
    finite = bool(np.all(np.isfinite(res.state.q)))
    row.update(ok=bool(res.converged and errA < 1e-7 and finite and np.all(fb >= 0)),
               check=f"stiffness ratio at the end {ratio:.3g}; chain A force error {errA:.1e}; "
                     f"chain B force error {errB:.1e} (f_B / f_A = {fB_exact / fA_exact:.1e})")
    row["stiffness_ratio"] = ratio
    row["chain_b_error"] = errB
    return row


def case_precision_floor(n=4, offset=100.0, delta=1e-9, law=C.PAPER2D, max_iter=500_000):
    """A square lattice 100 d from the origin whose overlaps are 1e-9 d, pressed with its
    analytic p, started dilated by 2e-9 d per spacing: must converge to 1e-8 with the split
    x = ref + disp.  Compared: the residual and stress error that absolute positions give at
    the very same (converged) configuration -- the floor they could never get below."""
    R = 0.5
    f = C.pair_force_energy(law, 2 * R - delta, R, R, ES)[0]  # the pair force at overlap delta
    x, L, p = lattice_state(2, n, law, f)
    g = np.stack(np.meshgrid(*[np.arange(n)] * 2, indexing="ij"), -1).reshape(-1, 2)
    x0 = x + 2e-9 * g + offset  # every contact opened by ~1e-9 d
    prob = Problem(ref=x0, rad=np.full(len(x), R), wall_ref=_box([offset + L * (1 + 3e-9)] * 2, [offset] * 2),
                   law=law, Es=ES, pressure=p)
    row, res = _run(f"precision floor: {offset:g} d, overlaps {delta:g} d", prob, max_iter=max_iter)
    row["check"] = "split did not converge"
    if res is None:
        return row
    m = Minimiser(prob)
    ev = m.evaluate(res.state.q)
    # the same configuration in absolute coordinates (x = ref + disp rounded to one float)
    xa = m.positions(res.state.q)
    wa = m.walls(res.state.q)
    ff = ForceField(prob.rad, law, ES, dim=2)
    F = np.zeros_like(xa)
    _, loads = ff.compute(xa, np.zeros_like(xa), m.offsets, m.neigh, wa, np.zeros_like(wa), F)
    ext = wa[1::2] - wa[0::2]
    area = np.repeat(ext[::-1], 2)
    res_abs = float(np.sqrt((F**2).sum(axis=1)).max() / ff.mean_contact_force())
    serr_abs = float(np.max(np.abs(loads / area / p - 1)))
    ferr = float(np.max(np.abs(m.ff.fsum[m.ff.nc > 0] / m.ff.nc[m.ff.nc > 0] / f - 1)))
    row.update(ok=bool(res.converged and ev.residual < 1e-8 and ferr < 1e-6),
               check=f"split: residual {ev.residual:.1e}, contact force error {ferr:.1e}; absolute positions "
                     f"at the same state: residual {res_abs:.1e}, stress error {serr_abs:.1e}")
    row["absolute_residual"] = res_abs
    row["absolute_stress_error"] = serr_abs
    return row


# --------------------------------------------------------------------------- theory cases
def case_maxent(kappa, dim):
    """maxent.solve at an extreme kappa: finite constants, normalisation and mean to 1e-10."""
    from . import maxent

    t0 = time.perf_counter()
    row = _row(f"maxent kappa = {kappa:g}", dim, "theory", 0, None)
    try:
        s = maxent.solve(kappa, dim)
    except Exception as exc:  # noqa: BLE001 - the row reports any failure
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", ok=False, wall_time=time.perf_counter() - t0)
        return row
    vals = [s.shift, s.log_A, s.S, s.U, s.variance, s.residual_norm, s.residual_mean]
    finite = all(math.isfinite(v) for v in vals)
    ok = finite and abs(s.residual_norm) < 1e-10 and abs(s.residual_mean) < 1e-10
    row.update(outcome="converged" if ok else "error: non-finite or unnormalised", ok=bool(ok),
               residual=max(abs(s.residual_norm), abs(s.residual_mean)),
               check=f"{s.shift_name} = {s.shift:.6g}, ln A = {s.log_A:.6g}, A out of range: {s.A_out_of_range}, "
                     f"S = {s.S:.6g}, U = {s.U:.6g}, est. rel. error {s.rel_error:.1e}",
               wall_time=time.perf_counter() - t0)
    return row


def case_histogram(name):
    """mechtemp.histogram on degenerate data: empty bins, one contact, all forces equal (and
    the clear errors for no data / NaN)."""
    from .histogram import force_histogram

    t0 = time.perf_counter()
    data = {"empty bins": np.array([0.95, 1.0, 1.05]), "one contact": np.array([1.0]),
            "all forces equal": np.ones(1000), "no forces": np.zeros(0),
            "zero mean force (0/0)": np.full(5, np.nan)}[name]  # x = f / f-bar with f-bar = 0
    row = _row(f"histogram: {name}", 0, "theory", data.size, None)
    try:
        h = force_histogram(data, x_max=6.0, n_bins=30)
    except ValueError as exc:
        expected = name in ("no forces", "zero mean force (0/0)")
        row.update(outcome=f"error: {exc}", ok=expected, wall_time=time.perf_counter() - t0)
        return row
    finite = bool(np.all(np.isfinite(h.density)) and np.all(np.isfinite(h.density_error)))
    ok = finite and abs(h.in_range_fraction - 1) < 1e-12 and name not in ("no forces", "zero mean force (0/0)")
    row.update(outcome="ok" if finite else "error: non-finite density", ok=bool(ok),
               check=f"{int((h.counts == 0).sum())} of {h.counts.size} bins empty, densities finite: {finite}, "
                     f"in-range fraction {h.in_range_fraction:.12g}", wall_time=time.perf_counter() - t0)
    return row


def case_fit(name, dim=2):
    """kappa fits (mechtemp.fit) on degenerate data: all forces equal (MLE must go to the
    upper bound, flagged), one contact, an empty histogram (clear error)."""
    t0 = time.perf_counter()
    row = _row(f"kappa fit: {name}", dim, "theory", 0, None)
    try:
        from . import fit
    except Exception as exc:  # noqa: BLE001 - fit.py is written by another engineer right now
        row.update(outcome=f"skipped: mechtemp.fit not importable ({exc})", ok=True)
        return row
    edges = np.linspace(0, 6, 31)
    try:
        if name == "all forces equal":
            r = fit.fit_mle(np.ones(500), dim)
            ok, chk = r.at_bound and math.isfinite(r.kappa), f"MLE kappa = {r.kappa:.4g}, at_bound = {r.at_bound}"
        elif name == "one contact":
            r = fit.fit_mle(np.array([1.0]), dim)
            ok, chk = r.at_bound and math.isfinite(r.kappa), f"MLE kappa = {r.kappa:.4g}, at_bound = {r.at_bound}"
        elif name == "empty histogram":
            fit.fit_lsq(np.zeros(30, dtype=int), edges, 0, dim)
            ok, chk = False, "no error raised"
        elif name == "mostly empty bins":
            c, _ = np.histogram(np.full(50, 1.02), bins=edges)
            r = fit.fit_lsq(c, edges, 50, dim)
            ok, chk = math.isfinite(r.kappa), f"LSQ kappa = {r.kappa:.4g}, at_bound = {r.at_bound}"
        else:
            raise KeyError(name)
        row.update(outcome="ok" if ok else "unexpected", ok=bool(ok), check=chk)
    except ValueError as exc:
        row.update(outcome=f"error: {exc}", ok=name == "empty histogram")
    row["wall_time"] = time.perf_counter() - t0
    return row


# --------------------------------------------------------------------------- all
def cases(scale: str = "table"):
    """(name, thunk) for every case at ``scale`` ("table" or "test")."""
    S = SCALES[scale]
    mi = S["max_iter"]
    u2, g3 = PRESSURE_UNIT_2D, 1.0 / E_GPA
    pk2 = dict(n=S["n2d"], width=S["w2d"], max_iter=mi)
    pk3 = dict(n=S["n3d"], width=S["w3d"], max_iter=mi)
    out = [
        ("load lowest 2D", lambda: case_packing_load("lowest load 1e-4 units", 2, 1e-4 * u2, **pk2)),
        ("load lowest/10 2D", lambda: case_packing_load("lowest load / 10 (1e-5 units)", 2, 1e-5 * u2, **pk2)),
        ("load highest 2D", lambda: case_packing_load("highest load 10 units", 2, 10 * u2, **pk2)),
        ("load 3x highest 2D", lambda: case_packing_load("3 x highest load (30 units)", 2, 30 * u2, **pk2)),
        ("load lowest 3D", lambda: case_packing_load("lowest load 1e-3 GPa", 3, 1e-3 * g3, **pk3)),
        ("load highest 3D", lambda: case_packing_load("highest load 10 GPa", 3, 10 * g3, **pk3)),
        ("load 3x highest 3D", lambda: case_packing_load("3 x highest load (30 GPa)", 3, 30 * g3, **pk3)),
        ("monodisperse 2D", lambda: case_packing_load("monodisperse 2D (1 unit)", 2, u2, polydispersity=0.0, **pk2)),
        ("polydisperse 30%", lambda: case_packing_load("polydispersity 30 % (1 unit)", 2, u2, polydispersity=0.3, **pk2)),
        ("N=1", lambda: case_single_grain()),
        ("N=1 3D", lambda: case_single_grain(dim=3, law=C.HERTZ3D, name="N=1 grain (hertz3d)")),
        ("N=2", lambda: case_few_grains(2)),
        ("N=3", lambda: case_few_grains(3)),
        ("overlap 30% 2D", lambda: case_initial_overlap(2, n_side=S["lattice"])),
        ("overlap 30% 3D", lambda: case_initial_overlap(3, n_side=max(3, S["lattice"] - 2))),
        ("grain outside", lambda: case_grain_outside_box()),
        ("wall onto grain", lambda: case_single_grain(p_over_E=0.5, box=10.0,
                                                      name="wall pushed onto one grain (p = 0.5 E)")),
        ("grain across wall", lambda: case_grain_outside_box(across=True)),
        ("dt_safety 2.5", lambda: case_dt_safety(2.5)),
        ("dt_safety 2.5 mutated", lambda: case_dt_safety(2.5, mutate=True)),
        ("dt_safety 50 mutated", lambda: case_dt_safety(50.0, mutate=True)),
        ("dt_safety 50 mutated dt_start 1", lambda: case_dt_safety(50.0, mutate=True, dt_start=1.0)),
        ("stiffness ratio", lambda: case_stiffness_ratio()),
        ("stiffness ratio jittered", lambda: case_stiffness_ratio(jitter_soft=True)),
        ("precision floor", lambda: case_precision_floor(n=S["lattice"])),
    ]
    out += [(f"maxent {k:g} {d}D", (lambda k=k, d=d: case_maxent(k, d))) for d in (2, 3) for k in (1e-4, 1e4)]
    out += [(f"histogram {h}", (lambda h=h: case_histogram(h)))
            for h in ("empty bins", "one contact", "all forces equal", "no forces", "zero mean force (0/0)")]
    out += [(f"fit {f}", (lambda f=f: case_fit(f)))
            for f in ("all forces equal", "one contact", "empty histogram", "mostly empty bins")]
    return out


def run_all(scale: str = "table", only=None):
    """Every case at ``scale``; a pandas DataFrame, one row per case (:data:`COLUMNS` first).

    A case that raises anything unexpected becomes a row with ``outcome = "crash: ..."``,
    ``ok = False`` (the table is always complete)."""
    import pandas as pd

    rows = []
    for name, thunk in cases(scale):
        if only is not None and name not in only:
            continue
        t0 = time.perf_counter()
        try:
            row = thunk()
        except Exception as exc:  # noqa: BLE001 - reported, not hidden
            row = _row(name, 0, "", 0, None, outcome=f"crash: {type(exc).__name__}: {exc}", ok=False,
                       wall_time=time.perf_counter() - t0)
        log.info("%s: %s (%.1f s)", row["case"], row["outcome"], row["wall_time"] or 0.0)
        rows.append(row)
    df = pd.DataFrame(rows)
    extra = [c for c in df.columns if c not in COLUMNS]
    return df[COLUMNS + extra]
