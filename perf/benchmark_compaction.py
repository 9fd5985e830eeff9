#!/usr/bin/env python3
"""Time to a converged compaction, mechtemp vs LAMMPS, 2D or 3D, N = 1e3 ... 1e5.

    /tmp/venv0/bin/python perf/benchmark_compaction.py --dim 2       # -> perf/engine_compaction_2d.{csv,md}
    /tmp/venv0/bin/python perf/benchmark_compaction.py --dim 3 --sizes 1000 10000

The two dimensions are separate runs so that they can run side by side, one per core (each
is single-threaded); every ratio below is between two timings of the same run.

For each N, on the strain-free start ``engine_packings.touching(dim, N)`` (the compressed
benchmark packing with its radii shrunk until nothing overlaps, walls touching the outermost
grains):

(a) mechtemp's compaction, ``mechtemp.dem.compaction.compact``: force-controlled walls, the
    paper's law (2D ``paper2d``, 3D ``paper3d``) at p = 5e-3 E (1 paper unit in 2D, 1 GPa in
    3D), converged when max_i |F_i| / f-bar < 1e-8 and every wall's stress error < 1e-6;
    end-to-end ``compact()`` wall time, 1 thread.
(b) The fixed-box problem, LAMMPS's nearest route (LAMMPS cannot drive walls by force):
    walls fixed at OUR final box of (a), grains started from the strain-free positions mapped
    affinely into it, the law LAMMPS has (2D linear, f = (pi/2) E_* delta = ``gran/hooke``
    with k = pi E_*/2; 3D Hertz, f = (4/3) E_* sqrt(R_* delta) delta = ``pair_style granular``
    ``hertz`` with k_N = 4/3 E_*), relaxed to max_i |F_i| < ftol = 1e-8 x f-bar of (a).
    mechtemp: ``relax(Problem(..., pressure=None))`` (grains renumbered in cell order above
    ``CompactionParams.sort_above`` grains, as ``compact`` does; LAMMPS sorts its atoms too).
    LAMMPS: the driver's ``fire`` mode (min_style fire, norm max, LAMMPS's default FIRE
    settings, etol 0; walls by a ``fix external`` numpy callback, whose cost LAMMPS books
    under Modify), initial dt = 0.05 sqrt(m_min / k) with k the contact stiffness (3D: the
    Hertz stiffness 2 E_* sqrt(R_* delta) at the mean overlap of (a)'s final state).

Wall times are single runs above N = 1e3 (best of ``--repeats`` at 1e3).  Read them as ratios.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import engine_packings as P  # noqa: E402
import numba  # noqa: E402
from benchmark_engine import machine  # noqa: E402

from mechtemp.dem import contact as C  # noqa: E402
from mechtemp.dem.compaction import CompactionParams, compact  # noqa: E402
from mechtemp.dem.minimize import Problem, relax  # noqa: E402
from mechtemp.dem.neighbours import cell_order  # noqa: E402

ES = P.ES
P_COMPACT = 5e-3  # E: 1 paper unit (2D), 1 GPa (3D, E = 200 GPa)
PAPER_LAW = {2: C.PAPER2D, 3: C.PAPER3D}
FIXED_LAW = {2: C.LINEAR2D, 3: C.HERTZ3D}
K_FIXED = {2: P.K_LINEAR, 3: 4.0 / 3.0 * ES}  # LAMMPS k: hooke k_n, or granular hertz k_N
LAMMPS_ARGS = {2: ["--pair", "gran/hooke"], 3: ["--pair", "granular", "--law", "hertz"]}
LAW_NAME = {v: k for k, v in C.LAWS.items()}
ROWS: list[dict] = []
LOG: list[str] = []


def log(msg):
    print(msg, flush=True)
    LOG.append(msg)


def row(dim, n, engine, problem, wall_s, **extra):
    ROWS.append(
        dict(
            dim=dim,
            N=n,
            engine=engine,
            problem=problem,
            wall_s=wall_s,
            loadavg_1min=round(os.getloadavg()[0], 2),
            extra=json.dumps(extra, default=float),
        )
    )


def ours_compaction(dim, n, d):
    prm = CompactionParams(
        tol_force=1e-8, tol_stress=1e-6, log_every=20_000, history_every=1000, checkpoint_every=10**9
    )
    t0 = time.perf_counter()
    r = compact(
        d["positions"], d["radii"], d["box_lo"], d["box_hi"], pressure=P_COMPACT, law=PAPER_LAW[dim], Es=ES, params=prm
    )
    wall = time.perf_counter() - t0
    rec = r.record
    mean_overlap = float(np.mean(r.contacts["overlap"]))
    vol = np.pi * r.radii**2 if dim == 2 else 4.0 / 3.0 * np.pi * r.radii**3
    phi = float(vol.sum() / np.prod(r.box_hi - r.box_lo))
    log(
        f"  {dim}D N={n} compaction: {rec['iterations']} its, {wall:.1f} s, residual {rec['max_residual']:.2e},"
        f" stress err {rec['stress_error']:.2e}, f-bar {rec['mean_force']:.4e}, rebuilds {rec['n_rebuilds']},"
        f" phi {phi:.4f}"
    )
    row(
        dim,
        n,
        "mechtemp",
        f"compact {LAW_NAME[PAPER_LAW[dim]]} p=5e-3E",
        wall,
        iterations=rec["iterations"],
        residual=rec["max_residual"],
        stress_error=rec["stress_error"],
        mean_force=rec["mean_force"],
        rebuilds=rec["n_rebuilds"],
        converged=rec["converged"],
        packing_fraction=phi,
        mean_overlap=mean_overlap,
    )
    return r, wall, phi, mean_overlap


def fixed_box_file(dim, n, d, r):
    lo0, hi0 = d["box_lo"], d["box_hi"]
    lo, hi = np.asarray(r.box_lo, float), np.asarray(r.box_hi, float)
    x0 = lo + (d["positions"] - lo0) * (hi - lo) / (hi0 - lo0)
    rad, mass = d["radii"], d["mass"]
    if n >= CompactionParams().sort_above:  # cell order, as compact() uses at this size
        o = cell_order(x0)
        x0, rad, mass = x0[o], rad[o], mass[o]
    path = P.CACHE / f"fixedbox_touching_{dim}d_{n}.npz"
    np.savez(path, positions=x0, radii=rad, box_lo=lo, box_hi=hi, k_normal=np.float64(K_FIXED[dim]), mass=mass)
    return path


def ours_fixed(dim, n, path, ftol):
    f = P.load(path)
    prob = Problem(
        ref=f["positions"],
        rad=f["radii"],
        wall_ref=np.ravel(np.stack([f["box_lo"], f["box_hi"]], 1)),
        law=FIXED_LAW[dim],
        Es=ES,
        pressure=None,
        mass=f["mass"],
    )
    t0 = time.perf_counter()
    rr = relax(prob, tol_force=1e-8, tol_stress=1e-6, max_iter=5_000_000, log_every=0, history_every=1000)
    wall = time.perf_counter() - t0
    fmax = float(rr.evaluation.residual * rr.evaluation.mean_force)
    log(
        f"  {dim}D N={n} fixed box mechtemp: {rr.iterations} its, {wall:.1f} s, max|F| {fmax:.3e}"
        f" (ftol {ftol:.3e}), {rr.reason}"
    )
    row(
        dim,
        n,
        "mechtemp",
        f"fixed box {LAW_NAME[FIXED_LAW[dim]]}",
        wall,
        iterations=rr.iterations,
        fmax_final=fmax,
        ftol_abs=ftol,
        converged=rr.converged,
        rebuilds=rr.n_rebuilds,
    )
    return rr, wall, fmax


def lammps_fixed(dim, n, path, ftol, dt, timeout):
    args = ["fire", path, "--ftol", ftol, "--maxiter", 5_000_000, *LAMMPS_ARGS[dim], "--walls", "external", "--dt", dt]
    if n <= 20000:
        args.append("--check-final")
    try:
        j = P.run_driver(*args, timeout=timeout)
    except subprocess.TimeoutExpired:
        log(f"  {dim}D N={n} fixed box LAMMPS: not converged within {timeout:.0f} s (killed)")
        row(dim, n, "LAMMPS", "fixed box", float("nan"), timeout_s=timeout)
        return {"timeout": timeout}
    log(
        f"  {dim}D N={n} fixed box LAMMPS: {j.get('iterations')} its, loop {j.get('loop_time_s'):.1f} s"
        f" (minus Modify {j.get('loop_minus_modify_s', float('nan')):.1f} s), max|F| {j['fmax_final']:.3e},"
        f" {j.get('stopping_criterion')}"
    )
    row(
        dim,
        n,
        "LAMMPS",
        "fixed box " + j["pair_coeff"],
        j["loop_time_s"],
        iterations=j.get("iterations"),
        force_evaluations=j.get("force_evaluations"),
        fmax_final=j["fmax_final"],
        ftol_abs=ftol,
        converged=j["converged"],
        loop_minus_modify_s=j.get("loop_minus_modify_s"),
        stopping=j.get("stopping_criterion"),
        final_check=j.get("final_check_max_abs_diff"),
        dt0=dt,
    )
    return j


def one(dim, n, lammps_timeout, skip_fixed_ours, skip_lammps, reuse=False):
    path = P.touching(dim, n, log=log)
    d = P.load(path)
    phi0 = float(d["packing_fraction"])
    # our compaction's outcome, kept in the cache so that a LAMMPS run cut short by the time
    # budget can be repeated alone (--reuse-compaction) without the hour of our run at 1e5
    saved = P.CACHE / f"compaction_touching_{dim}d_{n}.json"
    if reuse and saved.exists():
        s = json.loads(saved.read_text())
        wall_c, rec, phi, mean_overlap = s["wall_s"], s["record"], s["phi"], s["mean_overlap"]
        fixed = Path(s["fixed_box"])
        log(
            f"  {dim}D N={n} compaction: reused from {saved}: {rec['iterations']} its, {wall_c:.1f} s"
            f" (commit {s.get('git_commit', '?')})"
        )
        row(dim, n, "mechtemp", f"compact {LAW_NAME[PAPER_LAW[dim]]} p=5e-3E", wall_c, reused=str(saved), **rec)
    else:
        r, wall_c, phi, mean_overlap = ours_compaction(dim, n, d)
        rec = {
            k: r.record[k]
            for k in ("iterations", "max_residual", "stress_error", "mean_force", "n_rebuilds", "converged")
        }
        fixed = fixed_box_file(dim, n, d, r)
        tmp = saved.with_suffix(".tmp")
        tmp.write_text(
            json.dumps(
                {
                    "wall_s": wall_c,
                    "record": rec,
                    "phi": phi,
                    "mean_overlap": mean_overlap,
                    "fixed_box": str(fixed),
                    "git_commit": machine().get("git_commit"),
                }
            )
        )
        os.replace(tmp, saved)
    ftol = 1e-8 * rec["mean_force"]
    if dim == 2:
        k = P.K_LINEAR
    else:  # the Hertz stiffness at the mean overlap of the compacted state
        rs = 0.5 * float(np.mean(d["radii"]))  # R_* of two mean grains = R/2
        k = float(2.0 * ES * np.sqrt(rs * mean_overlap))
    dt = 0.05 * float(np.sqrt(np.min(d["mass"]) / k))
    fo = ours_fixed(dim, n, fixed, ftol) if not skip_fixed_ours else None
    lj = {"skipped": True} if skip_lammps else lammps_fixed(dim, n, fixed, ftol, dt, lammps_timeout)
    return dict(phi0=phi0, phi=phi, compact=(wall_c, rec), ftol=ftol, fixed_ours=fo, lammps=lj, dt=dt)


def render(args, res, info, t_total, loads):
    dim = args.dim
    law = "paper2d" if dim == 2 else "paper3d"
    flaw = "linear2d = LAMMPS gran/hooke" if dim == 2 else "hertz3d = LAMMPS granular hertz"
    L = [
        f"# Compaction benchmark, {dim}D: mechtemp vs LAMMPS\n",
        f"Made by `{args.command}` in {t_total / 60:.1f} min. Load average (1, 5, 15 min) at start {loads[0]},"
        f" at end {loads[1]}. Single-threaded, ratios within this run (see the module doc of"
        f" perf/benchmark_compaction.py for the full statement).\n",
        "## Machine\n",
    ]
    L += [f"- {k}: {v}" for k, v in info.items()]
    L += [
        "",
        f"## Time to a converged compaction ({law}, p = 5e-3 E) and the fixed-box problem ({flaw})\n",
        "Start: `engine_packings.touching` (strain-free, nothing overlaps). (a) `compact()`: "
        "max|F_i|/f-bar < 1e-8, wall stress error < 1e-6, force-controlled walls. (b) walls fixed at (a)'s "
        "final box, strain-free positions mapped affinely into it, relaxed to max|F_i| < ftol = 1e-8 f-bar(a) "
        "(mechtemp stops on max|F|/its current f-bar < 1e-8; its final absolute max|F| is listed). LAMMPS: "
        "`min_style fire`, `min_modify norm max dmax 0.1 integrator eulerimplicit tmax 10 halfstepback yes`, "
        "`minimize 0.0 ftol 5000000 50000000`, walls by `fix external` (Modify); LAMMPS time = its Loop time.\n",
        "| N | phi start / compacted | our compaction: its / s | ftol | mechtemp fixed box: its / s / final max\\|F\\| "
        "| LAMMPS FIRE fixed box: its / loop s / minus Modify s / final max\\|F\\| | LAMMPS fixed / our compaction "
        "| LAMMPS fixed / our fixed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n, o in res.items():
        wc, rec = o["compact"]
        fo = o["fixed_ours"]
        lj = o["lammps"]
        lt = lj.get("loop_time_s", float("nan"))
        fo_s = f"{fo[0].iterations} / {fo[1]:.3g} / {fo[2]:.3g}" if fo else "not run"
        if "loop_time_s" in lj:
            lj_s = (
                f"{lj.get('iterations')} / {lt:.3g} / {lj.get('loop_minus_modify_s', float('nan')):.3g} / "
                f"{lj['fmax_final']:.3g}"
            )
        else:
            lj_s = "not run (--lammps-max-n)" if lj.get("skipped") else f"killed after {lj.get('timeout')} s"
        r1 = f"**{lt / wc:.2f}**" if np.isfinite(lt) else "—"
        r2 = f"{lt / fo[1]:.2f}" if fo and np.isfinite(lt) else "—"
        L.append(
            f"| {n:.0e} | {o['phi0']:.4f} / {o['phi']:.4f} | {rec['iterations']} / {wc:.3g} | {o['ftol']:.3g} "
            f"| {fo_s} | {lj_s} | {r1} | {r2} |"
        )
    L += [
        "",
        "Ratios above 1: mechtemp is faster.  The LAMMPS column solves the easier problem (the box is"
        " given; ours finds it), so 'LAMMPS fixed / our compaction' is the conservative comparison.",
        "",
        "## Log\n",
        "```",
        *LOG,
        "```",
        "",
    ]
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, choices=(2, 3), required=True)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--repeats", type=int, default=3, help="repeats at N <= 1e3 (best kept)")
    ap.add_argument("--lammps-timeout", type=float, default=7200.0)
    ap.add_argument(
        "--skip-fixed-ours-above",
        type=int,
        default=10**9,
        help="skip mechtemp's fixed-box run above this N (it is the secondary comparison)",
    )
    ap.add_argument(
        "--lammps-max-n",
        type=int,
        default=10**9,
        help="run LAMMPS only up to this N (its 3D runs at 1e5 take hours on a slow host)",
    )
    ap.add_argument(
        "--reuse-compaction",
        action="store_true",
        help="take our compaction from the cache's record of an earlier run (LAMMPS side only)",
    )
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    args.command = "/tmp/venv0/bin/python perf/benchmark_compaction.py" + "".join(" " + a for a in sys.argv[1:])
    out = Path(args.out or HERE / f"engine_compaction_{args.dim}d")
    logging.basicConfig(level=logging.INFO, format="    %(asctime)s %(message)s", stream=sys.stderr)
    numba.set_num_threads(1)
    loads0 = tuple(round(x, 2) for x in os.getloadavg())
    T0 = time.perf_counter()
    info = machine()
    log(f"compaction benchmark {args.dim}D start, load {loads0}, {info}")
    res = {}
    for n in args.sizes:
        best = None
        for _ in range(args.repeats if n <= 1000 else 1):
            o = one(
                args.dim,
                n,
                args.lammps_timeout,
                n > args.skip_fixed_ours_above,
                n > args.lammps_max_n,
                args.reuse_compaction,
            )
            if best is None:
                best = o
                continue
            if o["compact"][0] < best["compact"][0]:
                best["compact"] = o["compact"]
            if o["fixed_ours"] and o["fixed_ours"][1] < best["fixed_ours"][1]:
                best["fixed_ours"] = o["fixed_ours"]
            if o["lammps"].get("loop_time_s", np.inf) < best["lammps"].get("loop_time_s", np.inf):
                best["lammps"] = o["lammps"]
        res[n] = best
        # written after every size, atomically: an interrupted run keeps what it finished
        loads1 = tuple(round(x, 2) for x in os.getloadavg())
        for suffix, text in (
            (".csv", None),
            (".md", render(args, res, info, time.perf_counter() - T0, (loads0, loads1))),
        ):
            tmp = out.with_suffix(suffix + ".tmp")
            with open(tmp, "w", newline="") as fh:
                if text is None:
                    w = csv.DictWriter(fh, fieldnames=list(ROWS[0]))
                    w.writeheader()
                    w.writerows(ROWS)
                else:
                    fh.write(text)
            os.replace(tmp, out.with_suffix(suffix))
    log(f"compaction benchmark {args.dim}D done in {time.perf_counter() - T0:.0f} s")


if __name__ == "__main__":
    main()
