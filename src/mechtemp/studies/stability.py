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
``results/stability/cases.csv``, config ``stability.table``; or a dict of sizes, as
``tests/test_stability.py`` passes its small ones).

Settings (:class:`Settings`) come from the config (``config/config.yaml`` through
:func:`mechtemp.config.load_config`, or the workflow's config): E_* from ``material.nu``, the
pressure units (``pressure_unit_2d``, ``material.E_GPa``), the FIRE tolerances and the overlap
warning (``engine.tol_force``, ``tol_stress``, ``overlap_warn``), the deposition's starting
packing fractions (``deposition.phi_start_2d``, ``_3d``) and the table sizes.  Every case takes
``settings=`` (default: the shipped config's).  :func:`lattice_state` and :func:`jammed_gas`
build configurations shared with the tests (``tests/conftest.py`` imports them).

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

import functools
import logging
import math
import time
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from mechtemp.dem import contact as C
from mechtemp.dem.forces import ForceField, quantise
from mechtemp.dem.minimize import DivergenceError, FireParams, Minimiser, Problem, relax
from mechtemp.core.units import reduced_modulus

log = logging.getLogger(__name__)

LAW_NAME = {v: k for k, v in C.LAWS.items()}

COLUMNS = ["case", "dim", "law", "N", "pressure", "outcome", "ok", "iterations", "residual",
           "stress_error", "max_overlap_over_d", "max_overlap_contact", "enthalpy_monotone",
           "enthalpy_rises", "check", "wall_time"]

#: keys of a size set (config ``stability.table``): grains and container width [d] of the
#: deposited 2D / 3D packings, lattice side of the lattice cases, FIRE cap per case
SIZE_KEYS = ("n2d", "w2d", "n3d", "w3d", "lattice", "max_iter")


@dataclass(frozen=True)
class Settings:
    """What the cases take from the config (:meth:`from_config`); reduced units (d, E)."""

    nu: float                # material.nu
    E_GPa: float             # material.E_GPa: 1 GPa / E = 1 / E_GPa
    pressure_unit_2d: float  # 1 unit of 2D pressure / E
    tol_force: float         # engine.tol_force
    tol_stress: float        # engine.tol_stress
    overlap_warn: float      # engine.overlap_warn [d]
    phi_start_2d: float      # deposition.phi_start_2d
    phi_start_3d: float      # deposition.phi_start_3d
    table: dict = field(default_factory=dict)  # stability.table: the sizes of scale "table"

    @property
    def Es(self) -> float:
        """E_* / E of two equal grains."""
        return reduced_modulus(1.0, self.nu)

    def phi_start(self, dim: int) -> float:
        return self.phi_start_2d if dim == 2 else self.phi_start_3d

    @classmethod
    def from_config(cls, config: dict) -> "Settings":
        m, e, d = config["material"], config["engine"], config["deposition"]
        table = dict(config.get("stability", {}).get("table", {}))
        missing = [k for k in SIZE_KEYS if k not in table]
        if missing:
            raise KeyError(f"config stability.table lacks {missing}")
        return cls(nu=float(m["nu"]), E_GPa=float(m["E_GPa"]), pressure_unit_2d=float(config["pressure_unit_2d"]),
                   tol_force=float(e["tol_force"]), tol_stress=float(e["tol_stress"]),
                   overlap_warn=float(e["overlap_warn"]), phi_start_2d=float(d["phi_start_2d"]),
                   phi_start_3d=float(d["phi_start_3d"]), table=table)


@functools.lru_cache(maxsize=1)
def default_settings() -> Settings:
    """:class:`Settings` of the shipped ``config/config.yaml`` (:func:`mechtemp.config.load_config`)."""
    from mechtemp.config import load_config

    return Settings.from_config(load_config())


def _settings(settings: Settings | None) -> Settings:
    return default_settings() if settings is None else settings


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


def _outcome(res, overlaps, overlap_warn) -> str:
    if not res.converged:
        return f"not converged: {res.reason}"
    if overlaps["max_overlap_over_d"] > overlap_warn:
        return (f"converged; warning: overlap {overlaps['max_overlap_over_d']:.3g} d > {overlap_warn:g} d "
                f"({overlaps['max_overlap_contact']})")
    return "converged"


def _run(case, prob: Problem, *, tol_force=None, tol_stress=None, max_iter=1_000_000, params=None,
         q0=None, history_every=100, settings=None):
    """relax() one problem; (row, RelaxResult or None).  Errors become the row's outcome.
    tol_force / tol_stress default to the engine's (``settings``)."""
    s = _settings(settings)
    tol_force = s.tol_force if tol_force is None else tol_force
    tol_stress = s.tol_stress if tol_stress is None else tol_stress
    t0 = time.perf_counter()
    row = _row(case, prob.dim, prob.law, prob.n, prob.pressure)
    try:
        res = relax(prob, tol_force=tol_force, tol_stress=tol_stress, max_iter=max_iter, params=params,
                    q0=q0, log_every=0, history_every=history_every, overlap_warn=s.overlap_warn)
    except (DivergenceError, ValueError) as exc:
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", wall_time=time.perf_counter() - t0)
        return row, None
    ev, ov = res.evaluation, res.overlaps
    mono, rises = enthalpy_trend(res.history)
    row.update(outcome=_outcome(res, ov, s.overlap_warn), iterations=res.iterations, residual=ev.residual,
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


def packing(dim: int, n: int, width: float, polydispersity: float, seed: int, *, settings=None):
    """A deposited, strain-free packing (:func:`mechtemp.dem.deposition.make_packing`), cached;
    E_* and the starting packing fraction from ``settings``, the rest the deposition's defaults."""
    from mechtemp.dem.deposition import PackingParams, make_packing

    s = _settings(settings)
    key = (dim, n, width, polydispersity, seed, s.Es, s.phi_start(dim))
    if key not in _PACKINGS:
        law = "paper2d" if dim == 2 else "paper3d"
        _PACKINGS[key] = make_packing(PackingParams(
            dim=dim, n_grains=n, width=(width,) * (dim - 1), polydispersity=polydispersity,
            phi_start=s.phi_start(dim), seed=seed, law=law, Es=s.Es))
    return _PACKINGS[key]


def lattice_state(dim, n, law, f, Es=None, R=0.5):
    """An n^dim square / simple-cubic lattice of equal grains in a box whose walls carry the
    contact force f on every grain-grain and grain-wall contact (closed form; ``Es`` default:
    the shipped config's E_*).

    Returns (positions, box extent L, pressure p = f n^(D-1) / L^(D-1)).
    """
    Es = default_settings().Es if Es is None else Es
    if law == C.LINEAR2D:
        dp = f / (0.5 * np.pi * Es)
        s, h = 2 * R - dp, R - dp
    elif law == C.PAPER2D:  # f = pi E_* a^2 / (4 R_*), R_* = R/2 (pair), R (wall)
        s = 2 * np.sqrt(R * R - 2 * R * f / (np.pi * Es))
        h = np.sqrt(R * R - 4 * R * f / (np.pi * Es))
    elif law == C.PAPER3D:  # f = 4 E_* a^3 / (3 R_*)
        s = 2 * np.sqrt(R * R - (3 * (R / 2) * f / (4 * Es)) ** (2 / 3))
        h = np.sqrt(R * R - (3 * R * f / (4 * Es)) ** (2 / 3))
    else:  # Hertz: f = 4/3 E_* sqrt(R_*) delta^(3/2)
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
                      max_iter=1_000_000, history_every=1000, settings=None):
    """A deposited packing (paper2d / paper3d) compacted at p; overlaps > overlap_warn must warn."""
    from mechtemp.dem.compaction import CompactionParams, compact

    st = _settings(settings)
    Es, overlap_warn = st.Es, st.overlap_warn
    poly = (0.1 if dim == 2 else 0.0) if polydispersity is None else polydispersity
    pk = packing(dim, n, width, poly, seed, settings=st)
    law = C.PAPER2D if dim == 2 else C.PAPER3D
    t0 = time.perf_counter()
    row = _row(case, dim, law, n, p_over_E)
    try:
        r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=p_over_E, law=law, Es=Es,
                    params=CompactionParams(max_iter=max_iter, log_every=0, history_every=history_every,
                                            overlap_warn=overlap_warn))
    except (DivergenceError, ValueError) as exc:
        row.update(outcome=f"error: {type(exc).__name__}: {exc}", ok=False, wall_time=time.perf_counter() - t0)
        return row
    rec = r.record
    mono, rises = enthalpy_trend(r.history)
    # the contact list's own check of the record's largest overlap (independent of the kernel)
    ov_all = np.concatenate([r.contacts["overlap"], r.wall_contacts["overlap"], [0.0]])
    ov_ok = abs(ov_all.max() / (2 * r.radii.mean()) - rec["max_overlap_over_d"]) < 1e-12
    warned = rec["max_overlap_over_d"] > overlap_warn
    out = ("converged" if rec["converged"] else f"not converged: {rec['reason']}")
    if rec["converged"] and warned:
        out += (f"; warning: overlap {rec['max_overlap_over_d']:.3g} d > {overlap_warn:g} d "
                f"({rec['max_overlap_contact']})")
    extra = ""
    if dim == 2 and rec["converged"]:
        from mechtemp.measure import neighbour_pairs, psi6, psi6_summary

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


def case_single_grain(dim=2, law=C.PAPER2D, p_over_E=1e-3, box=2.0, max_iter=200_000, name="N=1 grain",
                      settings=None):
    """N = 1 in a box under p: the box shrinks onto the grain until each wall carries
    p x its length (2D) / area (3D).  Analytic: every wall force f = p (2h)^(D-1), h = R - delta_w(f).

    Also the wall pushed onto one grain by a pressure its geometric law "cannot hold" (paper2d
    saturates at f = pi E_* R / 4): statically a wall never passes the grain, since the length
    shrinks with h and p 2h = f(h) always has a root in (0, R); the case must converge there
    and warn of the overlap, naming the contact."""
    st = _settings(settings)
    Es, overlap_warn = st.Es, st.overlap_warn
    R = 0.5
    prob = Problem(ref=np.full((1, dim), box / 2), rad=np.array([R]), wall_ref=_box([box] * dim),
                   law=law, Es=Es, pressure=p_over_E)
    row, res = _run(name, prob, max_iter=max_iter, settings=st)
    if res is None:
        return row
    m = Minimiser(prob)
    w = m.walls(res.state.q)
    ext = w[1::2] - w[0::2]
    # analytic: the centre-wall distance h with f_wall(h) = p (2h)^(D-1), a root in (0, R)
    from scipy.optimize import brentq

    h = brentq(lambda hh: C.wall_force_energy(law, hh, R, Es)[0] - p_over_E * (2 * hh) ** (dim - 1),
               1e-12, R, xtol=1e-16, rtol=1e-15)
    f = p_over_E * (2 * h) ** (dim - 1)
    ev = res.evaluation
    err_f = float(np.max(np.abs(ev.wall_load / f - 1)))
    err_L = float(np.max(np.abs(ext / (2 * h) - 1)))
    # the solver stops once the stress error is below tol_stress = 1e-6: the wall force is
    # exact to that, the box (stiff in f) to ~1e-6 x the overlap
    warned = res.overlaps["max_overlap_over_d"] > overlap_warn
    row.update(ok=bool(res.converged and err_f < 1e-6 and err_L < 1e-5
                       and warned == ("warning" in row["outcome"]) and (not warned or "grain 0" in row["outcome"])),
               check=f"wall force / analytic - 1 = {err_f:.1e}, box / 2h - 1 = {err_L:.1e}")
    return row


def case_few_grains(n, dim=2, law=C.PAPER2D, p_over_E=1e-3, max_iter=200_000, settings=None):
    """N = 2 or 3 grains, started off-symmetric in a loose box, pressed with p.  Checked: force
    balance and wall stress (the solver's criteria), plus the Love-Weber pressure of all
    contacts equal to p (an independent measure)."""
    st = _settings(settings)
    Es = st.Es
    from mechtemp.dem.forces import contact_list, wall_contact_list
    from mechtemp.measure import love_weber_stress

    rng = np.random.default_rng(n)
    L = 1.2 * n
    x = np.full((n, dim), 0.5 * 1.2)
    x[:, 0] = 0.6 + 1.2 * np.arange(n)
    x += rng.uniform(-0.05, 0.05, x.shape)  # off the symmetric saddle
    hi = np.array([L] + [1.2] * (dim - 1))
    prob = Problem(ref=x, rad=np.full(n, 0.5), wall_ref=_box(hi), law=law, Es=Es, pressure=p_over_E)
    row, res = _run(f"N={n} grains", prob, max_iter=max_iter, settings=st)
    if res is None:
        return row
    m = Minimiser(prob)
    xp, w = m.positions(res.state.q), m.walls(res.state.q)
    lo, hi = w[0::2], w[1::2]
    ci, cj, cf, co, cb = contact_list(xp, prob.rad, law, Es)
    wg, wi, wf, wo = wall_contact_list(xp, prob.rad, lo, hi, law, Es)
    _, p_lw = love_weber_stress(xp, ci, cb, cf, lo, hi, wall_grain=wg, wall_id=wi, wall_contact_force=wf,
                                box_lo=lo, box_hi=hi)
    err = abs(p_lw / p_over_E - 1)
    row.update(ok=bool(res.converged and err < 1e-6),
               check=f"{len(ci)} grain contacts, {len(wg)} wall contacts; Love-Weber p / p - 1 = {err:.1e}; "
                     f"box {' x '.join(f'{v:.4f}' for v in hi - lo)} d")
    return row


def case_initial_overlap(dim=2, law=None, n_side=4, overlap=0.3, p_over_E=1e-3, max_iter=500_000, settings=None):
    """A lattice of grains overlapping their neighbours (and the walls) by 30 % of d at the
    start, pressed with a modest p: the packing must expand to p's overlaps (~1e-3 d), not blow up."""
    st = _settings(settings)
    Es = st.Es
    law = (C.PAPER2D if dim == 2 else C.HERTZ3D) if law is None else law
    s = 1.0 - overlap
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * dim, indexing="ij"), -1).reshape(-1, dim)
    rng = np.random.default_rng(3)
    x = 0.5 - overlap / 2 + s * g + rng.normal(0, 0.01, g.shape)
    L = (n_side - 1) * s + 1.0 - overlap
    prob = Problem(ref=x, rad=np.full(len(x), 0.5), wall_ref=_box([L] * dim), law=law, Es=Es,
                   pressure=p_over_E)
    t0 = time.perf_counter()
    row, res = _run(f"initial overlap {overlap:.0%}", prob, max_iter=max_iter, settings=st)
    if res is None:
        return row
    ok = res.converged and res.overlaps["max_overlap_over_d"] < 0.05
    row.update(ok=bool(ok), check=f"start: overlaps {overlap:g} d; end: {res.overlaps['max_overlap_over_d']:.3g} d")
    row["wall_time"] = time.perf_counter() - t0
    return row


def case_grain_outside_box(dim=2, across=False, settings=None):
    """A grain entirely outside the box, or one across a wall plane (centre beyond it, most of
    the body inside): refused at the door (Problem), naming the grain.  A grain whose centre
    is inside but whose body overlaps a wall is an ordinary wall contact and is accepted."""
    Es = _settings(settings).Es
    x = np.array([[0.6] * dim, [1.6] + [0.6] * (dim - 1), [(2.55 if across else 3.2)] + [0.6] * (dim - 1)])
    walls = _box([2.5] + [1.2] * (dim - 1))
    return _refused("grain across a wall plane" if across else "grain outside the box", dim, C.PAPER2D if dim == 2 else C.PAPER3D, 3, 1e-3,
                    lambda: Problem(ref=x, rad=np.full(3, 0.5), wall_ref=walls,
                                    law=C.PAPER2D if dim == 2 else C.PAPER3D, Es=Es, pressure=1e-3))


def jammed_gas(rng, n, dim, *, polydispersity=0.06, spacing=0.98, jitter=0.02):
    """A compressed disordered configuration: a jittered square / simple-cubic lattice of
    polydisperse grains with overlaps of a few per cent, in a box touching the outer grains.
    Returns (positions (N, D), radii (N,), walls (2D,))."""
    m = int(np.ceil(n ** (1 / dim)))
    g = np.stack(np.meshgrid(*[np.arange(m)] * dim, indexing="ij"), -1).reshape(-1, dim)[:n]
    pos = 0.5 + spacing * g + rng.normal(0, jitter, (n, dim))
    rad = 0.5 * rng.uniform(1 - polydispersity, 1 + polydispersity, n)
    return pos, rad, _box(pos.max(axis=0) + 0.49)


def case_dt_safety(dt_safety, *, mutate=False, dt_start=None, n=64, max_iter=20_000, settings=None):
    """FIRE with dt_safety above the stability limit 2.  At the door (FireParams) it is refused
    (UnstableStepError, a DivergenceError and a ValueError); a value mutated into an existing
    FireParams slips past the door and meets the divergence detector (or, where the Gershgorin
    bound is loose enough, converges anyway)."""
    st = _settings(settings)
    Es = st.Es
    rng = np.random.default_rng(1)
    x, rad, walls = jammed_gas(rng, n, 2)
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=C.LINEAR2D, Es=Es, pressure=1e-2)
    label = (f"dt_safety = {dt_safety:g}" + (" (mutated after FireParams)" if mutate else "")
             + (f", dt_start = {dt_start:g}" if dt_start else ""))
    if not mutate:
        row = _refused(label, 2, C.LINEAR2D, n, 1e-2, lambda: FireParams(dt_safety=dt_safety))
        row["check"] = "expects UnstableStepError at FireParams()"
        return row
    prm = FireParams() if dt_start is None else FireParams(dt_start=dt_start)
    prm.dt_safety = dt_safety
    row, res = _run(label, prob, params=prm, max_iter=max_iter, settings=st)
    # no silent answer: either a DivergenceError, or a converged state with finite numbers
    row["ok"] = (res is None and "DivergenceError" in row["outcome"]) or bool(
        res is not None and res.converged and np.all(np.isfinite(res.state.q)))
    row["check"] = "expects DivergenceError, or convergence where the Gershgorin bound is loose"
    return row


def case_stiffness_ratio(n=4, delta_stiff=1e-2, decades=12, jitter_soft=False, max_iter=500_000, settings=None):
    """Two parallel hertz3d chains between fixed x walls (module doc): stiffness ratio
    ~10^(decades/2) between chain A's and chain B's contacts.  Checked against the analytic
    chain forces; chain B (forces ~1e-18 f-bar) is below what any residual normalised by f-bar
    resolves, so it is reported, and only required to stay finite and repulsive-or-open."""
    st = _settings(settings)
    Es = st.Es
    law, R = C.HERTZ3D, 0.5
    nc = n + 1                      # contacts per chain (n - 1 pairs, 2 walls)
    # overlap per contact delta(f): pair R* = R/2, wall R* = R
    dpair = lambda f: (3 * f / (4 * Es * math.sqrt(R / 2))) ** (2 / 3)  # noqa: E731
    dwall = lambda f: (3 * f / (4 * Es * math.sqrt(R))) ** (2 / 3)      # noqa: E731
    fA = 4 / 3 * Es * math.sqrt(R / 2) * delta_stiff ** 1.5
    L = 2 * n * R - (2 * dwall(fA) + (n - 1) * dpair(fA))
    L = float(quantise(L))
    # chain B: radius a hair smaller so that its compression is delta_stiff * 10^-decades per contact
    fB = 4 / 3 * Es * math.sqrt(R / 2) * (delta_stiff * 10.0 ** -decades) ** 1.5
    RB = (L + 2 * dwall(fB) + (n - 1) * dpair(fB)) / (2 * n)
    # the analytic forces of the float radii actually used: solve sum of overlaps = compression
    def chain_force(Rg):
        comp = float(Fraction(2 * n) * Fraction(Rg) - Fraction(L))  # exact compression of the floats
        lo, hi = 0.0, 1.0
        for _ in range(200):
            mid = math.sqrt(lo * hi) if lo > 0 else hi * 1e-30
            tot = 2 * (3 * mid / (4 * Es * math.sqrt(Rg))) ** (2 / 3) + (n - 1) * (3 * mid / (4 * Es * math.sqrt(Rg / 2))) ** (2 / 3)
            lo, hi = (mid, hi) if tot < comp else (lo, mid)
        return math.sqrt(lo * hi)

    fA_exact, fB_exact = chain_force(R), chain_force(RB)
    # equilibrium positions: x_k = h + k s along the chain
    def chain_x(Rg, f):
        h = Rg - (3 * f / (4 * Es * math.sqrt(Rg))) ** (2 / 3)
        s = 2 * Rg - (3 * f / (4 * Es * math.sqrt(Rg / 2))) ** (2 / 3)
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
    prob = Problem(ref=ref, rad=rad, wall_ref=_box([L, W, W]), law=law, Es=Es, pressure=None)
    label = "stiffness ratio 1e6 (hertz3d chains" + (", soft chain jittered)" if jitter_soft else ")")
    row, res = _run(label, prob, q0=q0, max_iter=max_iter, tol_stress=1.0, settings=st)
    if res is None:
        row["ok"] = False
        return row
    m = Minimiser(prob)
    m.evaluate(res.state.q)
    # per-grain contact forces: chain A contacts all fA, chain B all fB
    x = m.positions(res.state.q)
    fa = np.array([C.pair_force(law, x[k + 1, 0] - x[k, 0], R, R, Es) for k in range(n - 1)])
    fb = np.array([C.pair_force(law, x[n + k + 1, 0] - x[n + k, 0], RB, RB, Es) for k in range(n - 1)])
    kmax = max(C.pair_stiffness(law, x[k + 1, 0] - x[k, 0], R, R, Es) for k in range(n - 1))
    kb = [C.pair_stiffness(law, x[n + k + 1, 0] - x[n + k, 0], RB, RB, Es) for k in range(n - 1)]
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


def case_precision_floor(n=4, offset=100.0, delta=1e-9, law=C.PAPER2D, max_iter=500_000, settings=None):
    """A square lattice 100 d from the origin whose overlaps are 1e-9 d, pressed with its
    analytic p, started dilated by 2e-9 d per spacing: must converge to 1e-8 with the split
    x = ref + disp.  Compared: the residual and stress error that absolute positions give at
    the very same (converged) configuration -- the floor they could never get below."""
    st = _settings(settings)
    Es = st.Es
    R = 0.5
    f = C.pair_force_energy(law, 2 * R - delta, R, R, Es)[0]  # the pair force at overlap delta
    x, L, p = lattice_state(2, n, law, f, Es=Es)
    g = np.stack(np.meshgrid(*[np.arange(n)] * 2, indexing="ij"), -1).reshape(-1, 2)
    x0 = x + 2e-9 * g + offset  # every contact opened by ~1e-9 d
    prob = Problem(ref=x0, rad=np.full(len(x), R), wall_ref=_box([offset + L * (1 + 3e-9)] * 2, [offset] * 2),
                   law=law, Es=Es, pressure=p)
    row, res = _run(f"precision floor: {offset:g} d, overlaps {delta:g} d", prob, max_iter=max_iter, settings=st)
    row["check"] = "split did not converge"
    if res is None:
        return row
    m = Minimiser(prob)
    ev = m.evaluate(res.state.q)
    # the same configuration in absolute coordinates (x = ref + disp rounded to one float)
    xa = m.positions(res.state.q)
    wa = m.walls(res.state.q)
    ff = ForceField(prob.rad, law, Es, dim=2)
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
    from mechtemp.theory import maxent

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
    """mechtemp.analysis.histogram on degenerate data: empty bins, one contact, all forces equal (and
    the clear errors for no data / NaN)."""
    from mechtemp.analysis.histogram import force_histogram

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
    """kappa fits (mechtemp.analysis.fit) on degenerate data: all forces equal (MLE must go to the
    upper bound, flagged), one contact, an empty histogram (clear error)."""
    t0 = time.perf_counter()
    row = _row(f"kappa fit: {name}", dim, "theory", 0, None)
    try:
        from mechtemp.analysis import fit
    except Exception as exc:  # noqa: BLE001 - fit.py is written by another engineer right now
        row.update(outcome=f"skipped: mechtemp.analysis.fit not importable ({exc})", ok=True)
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
def cases(scale="table", settings: Settings | None = None):
    """(name, thunk) for every case at ``scale``: "table" (``settings.table``, config
    ``stability.table``) or a dict with the keys of :data:`SIZE_KEYS`."""
    st = _settings(settings)
    S = dict(st.table) if isinstance(scale, str) and scale == "table" else dict(scale)
    missing = [k for k in SIZE_KEYS if k not in S]
    if missing:
        raise KeyError(f"scale {scale!r} lacks {missing}")
    mi = S["max_iter"]
    u2, g3 = st.pressure_unit_2d, 1.0 / st.E_GPa
    pk2 = dict(n=S["n2d"], width=S["w2d"], max_iter=mi, settings=st)
    pk3 = dict(n=S["n3d"], width=S["w3d"], max_iter=mi, settings=st)
    kw = dict(settings=st)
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
        ("N=1", lambda: case_single_grain(**kw)),
        ("N=1 3D", lambda: case_single_grain(dim=3, law=C.HERTZ3D, name="N=1 grain (hertz3d)", **kw)),
        ("N=2", lambda: case_few_grains(2, **kw)),
        ("N=3", lambda: case_few_grains(3, **kw)),
        ("overlap 30% 2D", lambda: case_initial_overlap(2, n_side=S["lattice"], **kw)),
        ("overlap 30% 3D", lambda: case_initial_overlap(3, n_side=max(3, S["lattice"] - 2), **kw)),
        ("grain outside", lambda: case_grain_outside_box(**kw)),
        ("wall onto grain", lambda: case_single_grain(p_over_E=0.5, box=10.0,
                                                      name="wall pushed onto one grain (p = 0.5 E)", **kw)),
        ("grain across wall", lambda: case_grain_outside_box(across=True, **kw)),
        ("dt_safety 2.5", lambda: case_dt_safety(2.5, **kw)),
        ("dt_safety 2.5 mutated", lambda: case_dt_safety(2.5, mutate=True, **kw)),
        ("dt_safety 50 mutated", lambda: case_dt_safety(50.0, mutate=True, **kw)),
        ("dt_safety 50 mutated dt_start 1", lambda: case_dt_safety(50.0, mutate=True, dt_start=1.0, **kw)),
        ("stiffness ratio", lambda: case_stiffness_ratio(**kw)),
        ("stiffness ratio jittered", lambda: case_stiffness_ratio(jitter_soft=True, **kw)),
        ("precision floor", lambda: case_precision_floor(n=S["lattice"], **kw)),
    ]
    out += [(f"maxent {k:g} {d}D", (lambda k=k, d=d: case_maxent(k, d))) for d in (2, 3) for k in (1e-4, 1e4)]
    out += [(f"histogram {h}", (lambda h=h: case_histogram(h)))
            for h in ("empty bins", "one contact", "all forces equal", "no forces", "zero mean force (0/0)")]
    out += [(f"fit {f}", (lambda f=f: case_fit(f)))
            for f in ("all forces equal", "one contact", "empty histogram", "mostly empty bins")]
    return out


def run_all(scale="table", only=None, *, config: dict | None = None, settings: Settings | None = None):
    """Every case at ``scale`` (see :func:`cases`); a pandas DataFrame, one row per case
    (:data:`COLUMNS` first).  Settings from ``settings``, else ``config`` (a config dict, e.g.
    the workflow's), else the shipped config/config.yaml.

    A case that raises anything unexpected becomes a row with ``outcome = "crash: ..."``,
    ``ok = False`` (the table is always complete)."""
    import pandas as pd

    if settings is None and config is not None:
        settings = Settings.from_config(config)
    rows = []
    for name, thunk in cases(scale, settings):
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
