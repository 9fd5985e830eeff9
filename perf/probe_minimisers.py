"""Two alternatives to the engine's FIRE on the stages of the quasi-static 2D route, and their cost.

The packing's press and unloading (mechtemp.dem.deposition.quasistatic_strain_free) are most of a
paper2d packing's time.  This probe runs each stage of one packing three ways, every way from the
same start (the engine's state at the end of the previous stage) to the same criterion (max per-grain
imbalance / f-bar and wall-stress error below ``--tol``):

- ``fire``: the engine (mechtemp.dem.compaction.compact).
- ``blocks``: FIRE 2.0 with the power check, dt and alpha per spatial block (``--blocks`` x 2 tiles of
  the box and one for the walls) instead of one global check: does a reset in one region, which
  zeroes every velocity, cost the others their momentum?
- ``precon``: preconditioned FIRE 2.0, the mass matrix replaced by P = K + mu M, K the normal-contact
  stiffness matrix (k n n^T per contact, walls included), mu M a floor of ``--mu`` x p / m-bar:
  the stiff network relaxes in O(1) steps, the soft modes (forces ~ p) at dt ~ 1 instead of
  sqrt(m / k).  P is refactorised (scipy SuperLU) whenever a pair touches that P does not hold as a
  contact: a stiffness P does not know makes the step unstable.  Gaps enter P with weight
  ``--wgap`` x k exp(-gap / 0.01 d): with none (``--wgap 0``) contacts that open and close again
  make it refactorise every step.

Then, on the paper-size packing given by ``--packing`` (a strain-free packing written by the
workflow, compressed back by its dilation), the cost of one FIRE iteration against one SuperLU
factorisation and one solve of the same P: what a preconditioned iteration would cost there.

    NUMBA_NUM_THREADS=1 .venv/bin/python perf/probe_minimisers.py \
        --packing results/paper2d/packings/w148.nc

Writes perf/probe_minimisers.{csv,md} (atomically).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from validate_strain_free import write_atomic  # noqa: E402

from mechtemp.core.provenance import code_version  # noqa: E402
from mechtemp.dem.compaction import CompactionParams, compact  # noqa: E402
from mechtemp.dem.contact import law_id  # noqa: E402
from mechtemp.dem.deposition import PackingParams, make_packing, undilate, unload_stages  # noqa: E402
from mechtemp.dem.fire_kernels import Tolerances, evaluate, has_converged  # noqa: E402
from mechtemp.dem.forces import kernel_mode  # noqa: E402
from mechtemp.dem.minimize import Minimiser  # noqa: E402
from mechtemp.dem.neighbours import cell_order  # noqa: E402
from mechtemp.dem.problem import FireParams, Problem  # noqa: E402

HERE = Path(__file__).resolve().parent
LAW = law_id("paper2d", 2)


def released_deposit(prm: PackingParams):
    """The deposit as the quasi-static route receives it (fallen, released, top cut): the dynamic
    route's strain-free packing, which is that deposit with nothing more done to it."""
    pk = make_packing(replace(prm, strain_free="dynamic"))
    return pk.positions, pk.radii, pk.box_lo, pk.box_hi


def minimiser(x, rad, lo, hi, p, Es):
    walls = np.ravel(np.stack([lo, hi], axis=1))
    return Minimiser(Problem(ref=x, rad=rad, wall_ref=walls, law=LAW, Es=Es, pressure=p))


# ---------------------------------------------------------------- FIRE with one power check per block
@njit(cache=True)
def _block_chunk(q, v, blk, nb, dtb, alb, npos, st, P, tol, model, nl, work, diag, n_iter, kbits):
    """mechtemp.dem.fire_kernels.run_chunk with fire_step's power check, dt, alpha and reset per
    block ``blk[dof]``; ``st`` = [iteration, omega_max].  Returns (diagnostics, status)."""
    inv_m, sqrt_inv_m = model.inv_m, model.sqrt_inv_m
    ndof = q.shape[0]
    n, dim = model.ref.shape
    pw = np.zeros(nb)
    vv = np.zeros(nb)
    ff = np.zeros(nb)
    reset = np.zeros(nb, np.bool_)
    status = 0
    for _ in range(n_iter):
        if has_converged(diag, tol):
            status = 1
            break
        it = int(st[0])
        dtmax = P.dt_safety / max(st[1], P.omega_floor)
        pw[:] = 0.0
        for i in range(ndof):
            pw[blk[i]] += work.force[i] * v[i]
        for b in range(nb):
            reset[b] = pw[b] <= 0.0
            if not reset[b]:
                npos[b] += 1
                if npos[b] > P.n_delay:
                    dtb[b] = min(dtb[b] * P.f_inc, dtmax)
                    alb[b] *= P.f_alpha
            else:
                npos[b] = 0
                if not (P.initial_delay and it < P.n_delay):
                    dtb[b] = max(dtb[b] * P.f_dec, P.dt_min * dtmax)
                    alb[b] = P.alpha0
            dtb[b] = min(dtb[b], dtmax)
        vv[:] = 0.0
        ff[:] = 0.0
        for i in range(ndof):
            b = blk[i]
            if reset[b]:
                q[i] -= 0.5 * dtb[b] * v[i]
                v[i] = 0.0
            v[i] += dtb[b] * work.force[i] * inv_m[i]
            vt = v[i] / sqrt_inv_m[i] if sqrt_inv_m[i] > 0.0 else 0.0
            ft = work.force[i] * sqrt_inv_m[i]
            vv[b] += vt * vt
            ff[b] += ft * ft
        dmax2 = 0.0
        for g in range(n):
            d2 = 0.0
            for k in range(dim):
                i = g * dim + k
                b = blk[i]
                if ff[b] > 0.0 and alb[b] > 0.0:
                    v[i] = (1.0 - alb[b]) * v[i] + alb[b] * np.sqrt(vv[b] / ff[b]) * work.force[i] * inv_m[i]
                q[i] += dtb[b] * v[i]
                d = q[i] - nl.at_build[i]
                d2 += d * d
            dmax2 = max(dmax2, d2)
        for i in range(n * dim, ndof):
            b = blk[i]
            if ff[b] > 0.0 and alb[b] > 0.0:
                v[i] = (1.0 - alb[b]) * v[i] + alb[b] * np.sqrt(vv[b] / ff[b]) * work.force[i] * inv_m[i]
            q[i] += dtb[b] * v[i]
        st[0] = it + 1
        if 4.0 * dmax2 > nl.skin * nl.skin:
            status = 2
            break
        stiff = (it + 1) % 16 == 0
        diag = evaluate(q, model, nl, work, diag, (2 if stiff else 0) | kbits)
        if stiff:
            st[1] = diag.omega_max
    return diag, status


def block_fire(x, rad, lo, hi, p, Es, tol, nbx, max_iter):
    """FIRE with a power check per block (module doc); returns (iterations, enthalpy, factorisations)."""
    m = minimiser(x, rad, lo, hi, p, Es)
    s, _ = m.init()
    dim = m.p.dim
    ref = m.p.ref
    ix = np.clip(((ref[:, 0] - lo[0]) / (hi[0] - lo[0]) * nbx).astype(np.int64), 0, nbx - 1)
    iy = np.clip(((ref[:, 1] - lo[1]) / (hi[1] - lo[1]) * 2).astype(np.int64), 0, 1)
    nb = 2 * nbx + 1
    blk = np.concatenate([np.repeat(ix * 2 + iy, dim), np.full(2 * dim, nb - 1)]).astype(np.int64)
    dtb, alb, npos = np.full(nb, s.dt), np.full(nb, m.params.alpha0), np.zeros(nb, np.int64)
    st = np.array([0.0, s.omega])
    tl = Tolerances(tol, tol, -1.0)
    while st[0] < max_iter:
        m.diag, status = _block_chunk(
            s.q, s.v, blk, nb, dtb, alb, npos, st, m.constants, tl, m.model, m.nl, m.work, m.diag,
            int(max_iter - st[0]), kernel_mode(0),
        )  # fmt: skip
        if status != 2:
            break
        m._rebuild(s.q)
        m.diag = evaluate(s.q, m.model, m.nl, m.work, m.diag, kernel_mode(2))
        st[1] = m.diag.omega_max
    return int(st[0]), m.evaluate(s.q), 0


# ---------------------------------------------------------------- preconditioned FIRE
def _overlaps(x, rad, ii, jj, walls):
    br = x[jj] - x[ii]
    r = np.linalg.norm(br, axis=1)
    dim = x.shape[1]
    wov = np.array([rad - (x[:, k] - walls[2 * k]) if s == 0 else rad - (walls[2 * k + 1] - x[:, k])
                    for k in range(dim) for s in (0, 1)])  # fmt: skip
    return br / r[:, None], rad[ii] + rad[jj] - r, wov


def _weights(ov, k0, wgap, g0):
    return k0 * np.where(ov > 0, 1.0, wgap * np.exp(ov / g0))


def precon_matrix(x, rad, walls, ii, jj, k0, mu_m, wgap, g0):
    """P = K + mu M over the Verlet pairs (weights :func:`_weights`) and the grain-wall pairs;
    returns (P as CSC, weight of every pair, weight of every grain-wall pair (2D, N))."""
    n, dim = x.shape
    nd = n * dim
    nrm, ov, wov = _overlaps(x, rad, ii, jj, walls)
    w, ww = _weights(ov, k0, wgap, g0), _weights(wov, k0, wgap, g0)
    rows, cols, vals = [], [], []
    keep = w > 1e-6 * k0
    i, j, nk, wk = ii[keep], jj[keep], nrm[keep], w[keep]
    for a in range(dim):
        for b in range(dim):
            kab = wk * nk[:, a] * nk[:, b]
            rows += [dim * i + a, dim * j + a, dim * i + a, dim * j + a]
            cols += [dim * i + b, dim * j + b, dim * j + b, dim * i + b]
            vals += [kab, kab, -kab, -kab]
    for wall in range(2 * dim):
        g = np.nonzero(ww[wall] > 1e-6 * k0)[0]
        kw = ww[wall][g]
        gi, wi = dim * g + wall // 2, np.full(len(g), nd + wall)
        rows += [gi, wi, gi, wi]
        cols += [gi, wi, wi, gi]
        vals += [kw, kw, -kw, -kw]
    K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nd + 2 * dim,) * 2)
    return (K + sp.diags(mu_m)).tocsc(), w, ww


def precon_fire(x, rad, lo, hi, p, Es, tol, max_iter, mu=1.0, wgap=0.1, g0=0.01, dt_max=1.0):
    """Preconditioned FIRE 2.0 (module doc); returns (iterations, evaluation, factorisations)."""
    m = minimiser(x, rad, lo, hi, p, Es)
    n, dim = m.p.n, m.p.dim
    M = np.concatenate([np.repeat(m.p.mass, dim), m.p.wall_mass])
    k0 = 0.5 * np.pi * Es  # the paper2d law's small-overlap stiffness
    q = np.zeros(n * dim + 2 * dim)
    v = np.zeros_like(q)
    fp = FireParams()  # the engine's FIRE 2.0 constants; only the metric and dt_max differ
    dt, alpha, n_pos, n_fact, n_build = fp.dt_start * dt_max, fp.alpha0, 0, 0, -1
    P = lu = wP = wPw = None
    for it in range(max_iter):
        ev = m.evaluate(q)
        if ev.residual < tol and ev.stress_error < tol:
            return it, ev, n_fact
        xs, ws = m.positions(q), m.walls(q)
        if m.n_rebuilds != n_build:  # a new Verlet list: new pair arrays
            n_build = m.n_rebuilds
            ii = np.repeat(np.arange(n), np.diff(m.offsets))
            keep = ii < m.neigh
            ii, jj, P = ii[keep], m.neigh[keep], None
        if P is not None:  # a contact that P does not hold?
            _, ov, wov = _overlaps(xs, rad, ii, jj, ws)
            unknown = np.any((ov > 0) & (wP < k0)) or np.any((wov > 0) & (wPw < k0))
        if P is None or unknown:
            P, wP, wPw = precon_matrix(xs, rad, ws, ii, jj, k0, mu * p / m.p.mass.mean() * M, wgap, g0)
            lu = spl.splu(P, permc_spec="COLAMD")
            n_fact += 1
        F = ev.force
        PF = lu.solve(F)
        if F @ v > 0:
            n_pos += 1
            if n_pos > fp.n_delay:
                dt, alpha = min(dt * fp.f_inc, dt_max), alpha * fp.f_alpha
        else:
            n_pos = 0
            if it > fp.n_delay:
                dt = max(dt * fp.f_dec, fp.dt_min * dt_max)
            alpha = fp.alpha0
            q -= 0.5 * dt * v
            v[:] = 0.0
        v += dt * PF
        # mixing in the metric of P: |v|_P = sqrt(v.P v), |P^-1 F|_P = sqrt(F.P^-1 F)
        v = (1 - alpha) * v + alpha * np.sqrt(max(v @ (P @ v), 0.0) / max(PF @ F, 1e-300)) * PF
        q += dt * v
    return max_iter, m.evaluate(q), n_fact


# ---------------------------------------------------------------- the probe
def stages(args):
    Es = PackingParams().Es
    prm = PackingParams(n_grains=args.n, width=(args.width,), seed=args.seed, top_cut=3.0)
    x, rad, lo, hi = released_deposit(prm)
    rows = []
    cp = CompactionParams(
        tol_force=args.tol, tol_stress=args.tol, max_iter=args.max_iter, log_every=0, history_every=10**9
    )
    for k, p in enumerate(unload_stages(prm.jam_pressure, prm.unload_pressure)):
        t = time.perf_counter()
        r = compact(x, rad, lo, hi, pressure=p, law=LAW, Es=Es, params=cp)
        base = dict(n_grains=args.n, seed=args.seed, stage=k, pressure_over_E=p)
        H = r.record["enthalpy"]
        rows.append(base | dict(method="fire", iterations=r.record["iterations"], factorisations=0, dH_over_H=0.0,
                                seconds=time.perf_counter() - t))  # fmt: skip
        for method in ("blocks", "precon"):
            t = time.perf_counter()
            if method == "blocks":
                its, ev, nf = block_fire(x, rad, lo, hi, p, Es, args.tol, args.blocks, args.max_iter)
            else:
                its, ev, nf = precon_fire(x, rad, lo, hi, p, Es, args.tol, args.max_iter_precon, wgap=args.wgap)
            rows.append(base | dict(method=method, iterations=its, factorisations=nf, dH_over_H=(ev.enthalpy - H) / H,
                                    seconds=time.perf_counter() - t))  # fmt: skip
            print(rows[-1], flush=True)
        x, lo, hi = r.positions, r.box_lo, r.box_hi
    return pd.DataFrame(rows)


def paper_cost(path):
    """One FIRE iteration against one factorisation and one solve of P, on a paper-size packing."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        x, rad = ds.positions.values, ds.radii.values
        x, lo, hi = undilate(x, ds.box_lo.values, ds.box_hi.values, float(ds.attrs["dilation"]))
        Es = float(ds.attrs["Es_over_E"])
    order = cell_order(x)
    x, rad = x[order], rad[order]
    p = PackingParams().unload_pressure
    m = minimiser(x, rad, lo, hi, p, Es)
    s, ev = m.init()
    m.run(s, 200)  # compiled
    t = time.perf_counter()
    m.run(s, 2000)
    t_fire = (time.perf_counter() - t) / 2000
    n, dim = m.p.n, m.p.dim
    ii = np.repeat(np.arange(n), np.diff(m.offsets))
    keep = ii < m.neigh
    M = np.concatenate([np.repeat(m.p.mass, dim), m.p.wall_mass])
    k0 = 0.5 * np.pi * Es
    P, _, _ = precon_matrix(
        m.positions(s.q), rad, m.walls(s.q), ii[keep], m.neigh[keep], k0, p / m.p.mass.mean() * M, 0.1, 0.01
    )
    t = time.perf_counter()
    lu = spl.splu(P, permc_spec="COLAMD")
    t_fact = time.perf_counter() - t
    F = m.evaluate(s.q).force.copy()
    t = time.perf_counter()
    for _ in range(20):
        lu.solve(F)
    t_solve = (time.perf_counter() - t) / 20
    row = dict(packing=str(path), n_grains=n, dof=P.shape[0], nnz_P=P.nnz, nnz_LU=lu.L.nnz + lu.U.nnz)
    row |= dict(fire_iteration_ms=1e3 * t_fire, factorisation_ms=1e3 * t_fact, solve_ms=1e3 * t_solve)
    return pd.DataFrame([row])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--width", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--tol", type=float, default=1e-6, help="the stages' criterion (deposition.unload_tol)")
    ap.add_argument("--blocks", type=int, default=2, help="blocks along the width (x 2 in height)")
    ap.add_argument("--wgap", type=float, default=0.1, help="weight in P of a pair at zero gap")
    ap.add_argument("--max-iter", type=int, default=2_000_000)
    ap.add_argument("--max-iter-precon", type=int, default=100_000)
    ap.add_argument("--packing", default=None, help="a paper-size strain-free packing (netCDF) for the cost rows")
    ap.add_argument("--out", default=str(HERE / "probe_minimisers"))
    args = ap.parse_args(argv)
    cmd = "python perf/probe_minimisers.py " + " ".join(argv if argv is not None else sys.argv[1:])
    table = stages(args)
    git = code_version()
    made = f"at {git['commit'][:7]}" + (" (dirty)" if git["dirty"] else "")
    md = ["# FIRE, FIRE with a power check per block, preconditioned FIRE: the quasi-static route's stages\n",
          f"`{cmd}`, {made}\n", table.to_markdown(index=False, floatfmt=".4g"), ""]  # fmt: skip
    if args.packing:
        cost = paper_cost(args.packing)
        md += ["\nCost on the paper-size packing (one thread):\n", cost.to_markdown(index=False, floatfmt=".4g"), ""]
    write_atomic(Path(args.out + ".csv"), table.to_csv(index=False))
    write_atomic(Path(args.out + ".md"), "\n".join(md))


if __name__ == "__main__":
    main()
