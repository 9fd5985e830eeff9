r"""Stability cases at the edge of floating point: a stiffness ratio of 1e6 between contacts of
one packing, and overlaps of 1e-9 d at 100 d from the origin.  Both are built so that their
equilibrium is known in closed form, and checked against it.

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

The parameters of both cases are the config's ``stability.stiffness_ratio`` and
``stability.precision_floor``; the engine's settings come from ``settings``.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from mechtemp.dem import contact as C
from mechtemp.dem.forces import ForceField, quantise
from mechtemp.dem.minimize import Minimiser, Problem
from mechtemp.dem.states import box_walls, lattice_sites, lattice_state
from mechtemp.studies.stability_rows import number, run_relax
from mechtemp.studies.stability_settings import Settings, settings_or_default


def hertz_overlap(f: float, Rs: float, Es: float) -> float:
    """Overlap of a Hertz contact carrying the force f = 4/3 E_* sqrt(R_*) delta^(3/2).

    Parameters
    ----------
    f : float
        Contact force [E d^2].
    Rs : float
        Reduced radius R_* [d] (R/2 between equal grains, R at a wall).
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    float
        delta [d].
    """
    return (3 * f / (4 * Es * math.sqrt(Rs))) ** (2 / 3)


def hertz_force(delta: float, Rs: float, Es: float) -> float:
    """Force of a Hertz contact, 4/3 E_* sqrt(R_*) delta^(3/2).

    Parameters
    ----------
    delta : float
        Overlap [d].
    Rs : float
        Reduced radius R_* [d].
    Es : float
        Reduced modulus E_* [E].

    Returns
    -------
    float
        f [E d^2].
    """
    return 4 / 3 * Es * math.sqrt(Rs) * delta**1.5


def case_stiffness_ratio(
    *,
    n_grains: int,
    overlap: float,
    decades: int,
    max_iter: int,
    jitter_soft: bool = False,
    settings: Settings | None = None,
) -> dict:
    """Two parallel hertz3d chains between fixed x walls (module doc): stiffness ratio
    ~10^(decades/2) between chain A's and chain B's contacts.  Checked against the analytic
    chain forces; chain B (forces ~1e-18 f-bar) is below what any residual normalised by f-bar
    resolves, so it is reported, and only required to stay finite and repulsive-or-open.

    Parameters
    ----------
    n_grains : int
        Grains per chain.
    overlap : float
        Chain A's overlap per contact [d].
    decades : int
        Chain B's overlaps are ``overlap x 10^-decades`` [d].
    max_iter : int
        FIRE iteration cap.
    jitter_soft : bool
        Start chain B off its equilibrium too (by up to 2e-3 d, as chain A).
    settings : Settings, optional

    Returns
    -------
    dict
        The row, plus ``stiffness_ratio`` (largest chain-A over smallest chain-B stiffness, at
        the end) and ``chain_b_error`` (max relative error of chain B's forces); ``ok``:
        converged, chain A's forces to 1e-7, every coordinate finite, chain B's forces >= 0.
    """
    st = settings_or_default(settings)
    Es, n = st.Es, n_grains
    law, R = C.HERTZ3D, 0.5
    # chain A: its compression gives every contact the overlap `overlap` (pair R* = R/2, wall R* = R)
    fA = hertz_force(overlap, R / 2, Es)
    L = 2 * n * R - (2 * hertz_overlap(fA, R, Es) + (n - 1) * hertz_overlap(fA, R / 2, Es))
    L = float(quantise(L))
    # chain B: radius a hair smaller so that its compression is overlap * 10^-decades per contact
    fB = hertz_force(overlap * 10.0**-decades, R / 2, Es)
    RB = (L + 2 * hertz_overlap(fB, R, Es) + (n - 1) * hertz_overlap(fB, R / 2, Es)) / (2 * n)

    def chain_force(Rg):
        """The analytic force of a chain of the float radius Rg: sum of overlaps = compression."""
        comp = float(Fraction(2 * n) * Fraction(Rg) - Fraction(L))  # exact compression of the floats
        lo, hi = 0.0, 1.0
        for _ in range(200):
            mid = math.sqrt(lo * hi) if lo > 0 else hi * 1e-30
            tot = 2 * hertz_overlap(mid, Rg, Es) + (n - 1) * hertz_overlap(mid, Rg / 2, Es)
            lo, hi = (mid, hi) if tot < comp else (lo, mid)
        return math.sqrt(lo * hi)

    def chain_x(Rg, f):
        """Equilibrium positions x_k = h + k s along a chain carrying f."""
        h = Rg - hertz_overlap(f, Rg, Es)
        s = 2 * Rg - hertz_overlap(f, Rg / 2, Es)
        return h + s * np.arange(n)

    fA_exact, fB_exact = chain_force(R), chain_force(RB)
    W = 10.0  # box extent in y and z; the chains sit at y = z = 2.5 (A) and 7.5 (B)
    xa, xb = chain_x(R, fA_exact), chain_x(RB, fB_exact)
    rng = np.random.default_rng(5)
    xa0 = xa + rng.uniform(-2e-3, 2e-3, n)  # chain A: off its equilibrium
    xb0 = xb + (rng.uniform(-2e-3, 2e-3, n) if jitter_soft else 0.0)
    pos = np.zeros((2 * n, 3))
    pos[:n, 0], pos[:n, 1:] = xa0, 2.5
    pos[n:, 0], pos[n:, 1:] = xb0, 7.5
    rad = np.concatenate([np.full(n, R), np.full(n, RB)])
    # reference = equilibrium quantised, displacement = the offset, so chain B starts exact
    ref = quantise(np.column_stack([np.concatenate([xa, xb]), pos[:, 1:]]))
    q0 = np.zeros(6 * n + 6)
    q0[: 6 * n] = (pos - ref).ravel()
    prob = Problem(ref=ref, rad=rad, wall_ref=box_walls([L, W, W]), law=law, Es=Es, pressure=None, skin=st.skin)
    label = f"stiffness ratio {number(10.0 ** (decades / 2))} (hertz3d chains" + (
        ", soft chain jittered)" if jitter_soft else ")"
    )
    row, res = run_relax(label, prob, q0=q0, max_iter=max_iter, tol_stress=1.0, settings=st)
    if res is None:
        row["ok"] = False
        return row
    m = Minimiser(prob)
    m.evaluate(res.state.q)
    x = m.positions(res.state.q)

    def along_chain(fn, first, Rg):
        """``fn`` (a pair force or stiffness) of each contact of the chain starting at grain ``first``."""
        return np.array([fn(law, r, Rg, Rg, Es) for r in np.diff(x[first : first + n, 0])])

    fa, fb = along_chain(C.pair_force, 0, R), along_chain(C.pair_force, n, RB)
    kmax, kb = along_chain(C.pair_stiffness, 0, R).max(), along_chain(C.pair_stiffness, n, RB)
    ratio = kmax / kb.min() if kb.min() > 0 else float("inf")
    errA = float(np.max(np.abs(fa / fA_exact - 1)))
    errB = float(np.max(np.abs(fb / fB_exact - 1)))
    finite = bool(np.all(np.isfinite(res.state.q)))
    row.update(
        ok=bool(res.converged and errA < 1e-7 and finite and np.all(fb >= 0)),
        check=f"stiffness ratio at the end {ratio:.3g}; chain A force error {errA:.1e}; "
        f"chain B force error {errB:.1e} (f_B / f_A = {fB_exact / fA_exact:.1e})",
    )
    row["stiffness_ratio"] = ratio
    row["chain_b_error"] = errB
    return row


def case_precision_floor(
    *, n: int, offset: float, overlap: float, max_iter: int, law: int = C.PAPER2D, settings: Settings | None = None
) -> dict:
    """A square lattice ``offset`` from the origin whose overlaps are ``overlap``, pressed with
    its analytic p, started dilated by 2 ``overlap`` per spacing: must converge to
    ``engine.tol_force`` with the split x = ref + disp.  Compared: the residual and stress error
    that absolute positions give at the very same (converged) configuration -- the floor they
    could never get below.

    Parameters
    ----------
    n : int
        Grains per side.
    offset : float
        Distance of the box's lower corner from the origin along each axis [d].
    overlap : float
        Overlap of every contact at equilibrium [d].
    max_iter : int
        FIRE iteration cap.
    law : int
        A 2D contact law.
    settings : Settings, optional

    Returns
    -------
    dict
        The row, plus ``absolute_residual`` and ``absolute_stress_error``; ``ok``: converged,
        residual below ``engine.tol_force`` and the mean contact force within
        ``engine.tol_stress`` of the analytic one.
    """
    st = settings_or_default(settings)
    Es, R = st.Es, 0.5
    f = C.pair_force_energy(law, 2 * R - overlap, R, R, Es)[0]  # the pair force at that overlap
    x, L, p = lattice_state(2, n, law, f, Es)
    x0 = x + 2 * overlap * lattice_sites(n, 2) + offset  # every contact opened by ~overlap
    prob = Problem(
        ref=x0,
        rad=np.full(len(x), R),
        law=law,
        Es=Es,
        pressure=p,
        skin=st.skin,
        wall_ref=box_walls([offset + L * (1 + 3 * overlap)] * 2, [offset] * 2),
    )
    row, res = run_relax(f"precision floor: {offset:g} d, overlaps {overlap:g} d", prob, max_iter=max_iter, settings=st)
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
    row.update(
        ok=bool(res.converged and ev.residual < st.tol_force and ferr < st.tol_stress),
        check=f"split: residual {ev.residual:.1e}, contact force error {ferr:.1e}; absolute positions "
        f"at the same state: residual {res_abs:.1e}, stress error {serr_abs:.1e}",
    )
    row["absolute_residual"] = res_abs
    row["absolute_stress_error"] = serr_abs
    return row
