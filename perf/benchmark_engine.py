#!/usr/bin/env python3
"""Performance benchmark of the mechtemp DEM engine against LAMMPS and plain NumPy.

    /tmp/venv0/bin/python perf/benchmark_engine.py            # full run, ~15 min
    /tmp/venv0/bin/python perf/benchmark_engine.py --quick    # N = 1e3 only, 1 repeat

Writes perf/engine_benchmark.csv (one row per measurement) and
perf/engine_benchmark.md (the tables, the machine, the settings).  Timings are for
comparison as RATIOS within one run: every measurement is repeated, repeats are
interleaved across engines, and the best repeat is kept.  Never assert on these numbers.

What is measured (see engine_benchmark.md for the full statement):

1. Grain-steps per second of one force + velocity-Verlet step in a fixed box, started at
   rest from a compressed jammed packing (engine_packings.compressed), dt = 0.05
   sqrt(m_min / k), skin 0.3, rebuilds included:
   mechtemp ``VelocityVerlet.run`` (gravity 0, gamma 0) with 1 and 2 numba threads, law
   ``linear2d`` in 2D (= LAMMPS hooke with k = pi E_*/2) and ``hertz3d`` and ``paper3d`` in
   3D (mechtemp has no linear 3D law); LAMMPS ``gran/hooke`` and ``granular hooke`` (1
   thread) and ``gran/hooke/omp`` (2 threads) through perf/lammps/run_lammps_fire.py
   ``steps``; the NumPy reference (engine_numpy_reference.py) at N <= 1e4.
2. One neighbour-list rebuild: ``mechtemp.dem.neighbours.build_verlet`` vs the driver's ``neigh``.
3. Compactions: a separate script, perf/benchmark_compaction.py (one run per dimension, so
   the two can run side by side).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import engine_packings as P  # noqa: E402
import numba  # noqa: E402
from engine_numpy_reference import NumpyDEM  # noqa: E402

from mechtemp.dem import contact as C  # noqa: E402
from mechtemp.dem.forces import NONE, WALLS, ContactSums, compute_forces, quantise, verlet_list, walls_box  # noqa: E402
from mechtemp.dem.gather import forces_gather  # noqa: E402
from mechtemp.dem.integrate import MDState, VelocityVerlet  # noqa: E402
from mechtemp.dem.neighbours import build_verlet, cell_order  # noqa: E402

ES = P.ES
OUR_LAWS = {2: ["linear2d"], 3: ["hertz3d", "paper3d"]}
NUMPY_LAW = {"linear2d": "linear2d", "hertz3d": "hertz3d", "paper3d": "paper3d"}
P_COMPACT = 5e-3  # 1 paper unit of 2D pressure, in E
ROWS: list[dict] = []
LOG: list[str] = []


def log(msg):
    print(msg, flush=True)
    LOG.append(msg)


def row(section, dim, n, engine, variant, threads, metric, value, **extra):
    r = dict(
        section=section,
        dim=dim,
        N=n,
        engine=engine,
        variant=variant,
        threads=threads,
        metric=metric,
        value=value,
        loadavg_1min=round(os.getloadavg()[0], 2),
        extra=json.dumps(extra, default=float) if extra else "",
    )
    ROWS.append(r)
    return r


def threads(t):
    numba.set_num_threads(min(t, numba.config.NUMBA_NUM_THREADS))


def dt_of(d):
    return 0.05 * float(np.sqrt(d["mass"].min() / d["k_normal"]))


def walls_of(d):
    return np.ravel(np.stack([d["box_lo"], d["box_hi"]], axis=1))


def sorted_copy(d):
    """The packing dict with the grains renumbered in cell order (same physics; profiling of
    memory locality): :func:`mechtemp.dem.neighbours.cell_order`, LAMMPS's atom sort."""
    o = cell_order(d["positions"])
    out = dict(d)
    for k in ("positions", "radii", "mass"):
        out[k] = np.asarray(d[k])[o]
    return out


# ----------------------------------------------------------------------------- step timings
def ours_steps(d, law, t, nsteps):
    """Grain-steps/s of VelocityVerlet.run from rest (list build + first forces excluded)."""
    threads(t)
    x = np.array(d["positions"], dtype=float)
    md = VelocityVerlet(d["radii"], walls_of(d), C.LAWS[law], ES, gravity=0.0, gamma=0.0, skin=0.3, mass=d["mass"])
    s = MDState(x, np.zeros_like(x))
    f = np.zeros_like(x)
    md.forces(s.x, f)
    t0 = time.perf_counter()
    md.run(s, dt_of(d), nsteps, f)
    wall = time.perf_counter() - t0
    return len(x) * nsteps / wall, md.n_rebuilds - 1


def numpy_steps(d, law, nsteps):
    ref = NumpyDEM(d["positions"], d["radii"], d["mass"], d["box_lo"], d["box_hi"], law, Es=ES)
    t0 = time.perf_counter()
    ref.run(dt_of(d), nsteps)
    wall = time.perf_counter() - t0
    return len(d["radii"]) * nsteps / wall, ref.n_rebuilds - 1


def lammps_steps(path, d, pair, t, nsteps):
    args = ["steps", path, "--nsteps", nsteps, "--pair", pair, "--threads", t, "--dt", dt_of(d)]
    j = P.run_driver(*args, timeout=600)
    return j


# ----------------------------------------------------------------------------- force check
def force_check(path, d):
    """Max |F_a - F_b| / max |F| between engines on the same packing (pairs + walls)."""
    from engine_numpy_reference import NumpyDEM as ND

    dim, n = d["positions"].shape[1], len(d["radii"])
    out = {}
    tmp = P.CACHE / f"lammps_forces_{dim}d_{n}.npz"
    for pair in ("gran/hooke", "granular"):
        subprocess.run(
            [P.LAMMPS_PY, str(HERE / "engine_lammps_forces.py"), str(path), str(tmp), pair],
            check=True,
            capture_output=True,
        )
        with np.load(tmp) as z:
            fl = z["force"]
        fh = ND(d["positions"], d["radii"], d["mass"], d["box_lo"], d["box_hi"], "hooke", k=d["k_normal"]).f
        out[f"LAMMPS {pair} vs NumPy hooke"] = float(np.abs(fl - fh).max() / np.abs(fh).max())
        if dim == 2:
            out["_lammps_f"] = fl
    for law in OUR_LAWS[dim]:
        md = VelocityVerlet(d["radii"], walls_of(d), C.LAWS[law], ES, mass=d["mass"])
        fo = np.zeros_like(d["positions"])
        md.forces(np.array(d["positions"], float), fo)
        fn = ND(d["positions"], d["radii"], d["mass"], d["box_lo"], d["box_hi"], law, Es=ES).f
        out[f"mechtemp {law} vs NumPy {law}"] = float(np.abs(fo - fn).max() / np.abs(fn).max())
        # mechtemp rounds wall positions to multiples of 2^-40 (forces.quantise): with the same
        # rounded walls the NumPy reference agrees to rounding
        fq = ND(d["positions"], d["radii"], d["mass"], quantise(d["box_lo"]), quantise(d["box_hi"]), law, Es=ES).f
        out[f"mechtemp {law} vs NumPy {law}, walls rounded to 2^-40 as mechtemp does"] = float(
            np.abs(fo - fq).max() / np.abs(fq).max()
        )
        if dim == 2:
            fl = out.pop("_lammps_f")
            out[f"mechtemp {law} vs LAMMPS gran/hooke (k = pi E*/2)"] = float(np.abs(fo - fl).max() / np.abs(fl).max())
        nc = int(md.ff.nc.sum()) // 2
        out["contacts"] = nc
        out["wall contacts"] = int((md.ff.wall_f > 0).sum())
    return out


# ----------------------------------------------------------------------------- profiling
def profile_forces(d, law, t, reps=20):
    """Per-call time of the force pass: the per-grain gather over the full list (the check
    kernel, :mod:`mechtemp.dem.gather`) and the scatter the engine runs (each pair once, in
    chunks on several threads; mode 0, forces only, as _verlet_chunk and the FIRE loop call
    it), with and without walls, and the scatter with energy and stiffness (mode 3); seconds
    per call, best of reps."""
    threads(t)
    x = np.array(d["positions"], float)
    rad = np.ascontiguousarray(d["radii"], float)
    n, dim = x.shape
    off, nb = build_verlet(x, rad, 0.3)
    nl = verlet_list(off, nb, x, 0.3)
    walls = walls_of(d)
    z, zw = np.zeros_like(x), np.zeros_like(walls)
    f = np.zeros_like(x)
    sums = ContactSums(np.zeros(n), np.zeros(n), np.zeros(n, np.int64), np.zeros(n), np.zeros((n, 2 * dim)))
    res = {}
    for name, kernel, mode, uw in (
        ("gather_walls", forces_gather, 0, True),
        ("scatter_walls", compute_forces, 0, True),
        ("scatter_nowalls", compute_forces, 0, False),
        ("scatter_mode3_walls", compute_forces, 3, True),
    ):
        best = np.inf
        # the arguments built once, outside the timed calls
        args = (x, z, rad, nl, C.LAWS[law], ES, walls_box(walls, zw, WALLS if uw else NONE), f, sums, mode)
        kernel(*args)
        for _ in range(reps):
            t0 = time.perf_counter()
            kernel(*args)
            best = min(best, time.perf_counter() - t0)
        res[name] = best
    res["full_list_entries_per_grain"] = len(nb) / n
    return res


# ----------------------------------------------------------------------------- main parts
def part_steps(sizes, repeats, log_every=True):
    G = 5.0e6  # grain-steps per timed run (mechtemp, LAMMPS), 1 thread
    G2 = 1.0e6  # ... 2 threads (slow on this loaded machine: spinning OpenMP threads)
    G_NUMPY = 1.0e6
    best: dict = {}
    meta: dict = {}
    cases = [(dim, n) for dim in (2, 3) for n in sizes]
    packs = {c: P.compressed(*c, log=log) for c in cases}
    datas = {c: P.load(packs[c]) for c in cases}
    sdatas = {c: sorted_copy(datas[c]) for c in cases}
    # warm-up (compilation is cached on disk, but load it before timing)
    for dim in (2, 3):
        d = datas[(dim, sizes[0])]
        for law in OUR_LAWS[dim]:
            for t in (1, 2):
                ours_steps(d, law, t, 5)
    for rep in range(repeats):
        log(f"  steps: repeat {rep + 1}/{repeats}, load average {os.getloadavg()[0]:.2f}")
        for dim, n in cases:
            d, path = datas[(dim, n)], packs[(dim, n)]
            for law in OUR_LAWS[dim]:
                for t in (1, 2):
                    nsteps = max(10, int((G if t == 1 else G2) / n))
                    gs, nreb = ours_steps(d, law, t, nsteps)
                    key = (dim, n, "mechtemp", law, t)
                    best[key] = max(best.get(key, 0.0), gs)
                    meta[key] = dict(nsteps=nsteps, rebuilds=nreb)
            # the same packing with the grains renumbered in cell order (profiling: memory locality)
            law = OUR_LAWS[dim][0]
            nsteps = max(10, int(G / n))
            gs, nreb = ours_steps(sdatas[(dim, n)], law, 1, nsteps)
            key = (dim, n, "mechtemp", law + ", cell-sorted copy", 1)
            best[key] = max(best.get(key, 0.0), gs)
            meta[key] = dict(nsteps=nsteps, rebuilds=nreb)
            for pair, t in (("gran/hooke", 1), ("granular", 1), ("gran/hooke", 2)):
                nsteps = max(10, int((G if t == 1 else G2) / n))
                j = lammps_steps(path, d, pair, t, nsteps)
                key = (dim, n, "LAMMPS", pair + ("/omp" if t > 1 else ""), t)
                best[key] = max(best.get(key, 0.0), j["grain_steps_per_s"])
                br = j.get("breakdown_s", {})
                meta[key] = dict(
                    nsteps=nsteps,
                    rebuilds=j.get("neighbor_list_builds"),
                    pair_share=br.get("pair", 0) / j["loop_time_s"],
                    modify_share=br.get("modify", 0) / j["loop_time_s"],
                    neigh_share=br.get("neigh", 0) / j["loop_time_s"],
                    pair_style=j["pair_style"],
                    version=j["lammps_version"],
                )
            if n <= 10_000:
                for law in OUR_LAWS[dim][:1] if dim == 2 else OUR_LAWS[dim]:
                    ns = max(5, int(G_NUMPY / n))
                    gs, nreb = numpy_steps(d, NUMPY_LAW[law], ns)
                    key = (dim, n, "NumPy", law, 1)
                    best[key] = max(best.get(key, 0.0), gs)
                    meta[key] = dict(nsteps=ns, rebuilds=nreb)
            if log_every:
                log(
                    f"    {dim}D N={n}: "
                    + ", ".join(f"{k[2]} {k[3]} {k[4]}t {best[k]:.3g}" for k in best if k[:2] == (dim, n))
                )
    for k, v in best.items():
        row("steps", k[0], k[1], k[2], k[3], k[4], "grain_steps_per_s", v, **meta[k])
    return best, meta, datas, packs, sdatas


def part_check(datas, packs):
    checks = {}
    for c in datas:
        checks[c] = force_check(packs[c], datas[c])
        log(f"  force check {c[0]}D N={c[1]}: {checks[c]}")
        for k, v in checks[c].items():
            row("force_check", c[0], c[1], "-", k, 1, "max_rel_diff" if "vs" in k else "count", v)
    return checks


def part_neigh(datas, packs, sdatas, repeats):
    best: dict = {}
    meta: dict = {}
    for rep in range(repeats):
        for (dim, n), d in datas.items():
            x = np.array(d["positions"], float)
            for t in (1, 2):
                threads(t)
                build_verlet(x, d["radii"], 0.3)
                b = np.inf
                for _ in range(5 if n >= 100_000 else 20):
                    t0 = time.perf_counter()
                    off, nb = build_verlet(x, d["radii"], 0.3)
                    b = min(b, time.perf_counter() - t0)
                key = (dim, n, "mechtemp", "build_verlet (full list)", t)
                best[key] = min(best.get(key, np.inf), b)
                meta[key] = dict(neighbours_per_grain=len(nb) / n)
            threads(1)
            xs, rs = np.array(sdatas[(dim, n)]["positions"], float), sdatas[(dim, n)]["radii"]
            b = np.inf
            for _ in range(5 if n >= 100_000 else 20):
                t0 = time.perf_counter()
                build_verlet(xs, rs, 0.3)
                b = min(b, time.perf_counter() - t0)
            key = (dim, n, "mechtemp", "build_verlet, cell-sorted copy", 1)
            best[key] = min(best.get(key, np.inf), b)
            meta[key] = {}
            for t in (1, 2):
                nsteps = max(10, int((1e6 if t == 1 else 2e5) / n))
                j = P.run_driver(
                    "neigh", packs[(dim, n)], "--nsteps", nsteps, "--pair", "gran/hooke", "--threads", t, timeout=600
                )
                key = (dim, n, "LAMMPS", "neigh bin (half list)" + (" omp" if t > 1 else ""), t)
                best[key] = min(best.get(key, np.inf), j["neigh_rebuild_s"])
                meta[key] = dict(
                    neighbours_per_grain=(j.get("total_neighbors") or 0) / n, pair_eval_s=j.get("force_eval_s")
                )
        log(f"  neigh: repeat {rep + 1}/{repeats} done, load {os.getloadavg()[0]:.2f}")
    for k, v in best.items():
        row("neigh", k[0], k[1], k[2], k[3], k[4], "rebuild_s", v, **meta[k])
    return best, meta


# ----------------------------------------------------------------------------- report
def slope(ns, ys):
    ns, ys = np.asarray(ns, float), np.asarray(ys, float)
    ok = np.isfinite(ys) & (ys > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns[ok]), np.log(ys[ok]), 1)[0])


def machine():
    info = {
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "numba_threading_layer": "(set after the first parallel call)",
        "NUMBA_NUM_THREADS": numba.config.NUMBA_NUM_THREADS,
        "platform": platform.platform(),
    }
    try:
        info["cpu"] = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if "model name" in l)
    except Exception:
        pass
    try:
        info["git_commit"] = subprocess.run(
            ["git", "-C", str(HERE.parent), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
    except Exception:
        pass
    return info


def fmt(v, p=3):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "—"
    return f"{v:.{p}g}"


def render(args, sizes, steps, checks, neigh, prof, info, t_total, loads):
    best, meta = steps
    L = []
    A = L.append
    A("# DEM engine benchmark: mechtemp (numba) vs LAMMPS vs plain NumPy\n")
    A(
        f"Made by `{args.command}` in {t_total / 60:.1f} min. Load average (1, 5, 15 min) at start "
        f"{loads[0]}, at end {loads[1]}. Timings are best-of-{args.repeats} interleaved repeats on a "
        "noisy shared machine: read them as **ratios within this run**, not as absolute speeds.\n"
    )
    A("## Machine\n")
    for k, v in info.items():
        A(f"- {k}: {v}")
    A(
        f"- LAMMPS: {meta.get(next(k for k in meta if k[2] == 'LAMMPS'), {}).get('version', '?')} "
        "(PyPI wheel `lammps[mpi]==2025.7.22.4.0`, 1 MPI rank, OpenMP threads via `-sf omp -pk omp N`)"
    )
    A(
        "- numba thread count set with `numba.set_num_threads` before every measurement "
        "(the OpenMP layer spins: never more threads than cores).\n"
    )

    A("## 1. Force + velocity-Verlet step, grain-steps per second\n")
    A(
        "Fixed box, walls on all faces, started at rest from the compressed packing, "
        "dt = 0.05 sqrt(m_min/k), skin 0.3 d, list rebuilds included, setup (first list + forces) excluded. "
        "N x steps = 5e6 per timed run with 1 thread, 1e6 with 2 threads (NumPy: 1e6). "
        "Ratio columns: mechtemp 1 thread / LAMMPS "
        "`gran/hooke` 1 thread (target >= 2), and mechtemp 2 threads / `gran/hooke/omp` 2 threads. "
        "**The 2-thread columns are only meaningful on an idle machine**: with a load average above the core count "
        "both engines' OpenMP threads spin and get descheduled, and 2 threads can be 10-40x slower than 1.\n"
    )
    A(
        "| dim | N | mechtemp law | mechtemp 1 thr | mechtemp 2 thr | LAMMPS gran/hooke 1 thr | LAMMPS granular 1 thr "
        "| LAMMPS gran/hooke/omp 2 thr | NumPy ref | ours/gran-hooke (1 thr) | "
        "ours/omp (2 thr) | rebuilds ours / LAMMPS "
        "| mechtemp 1 thr, cell-sorted copy (ratio to gran/hooke) |"
    )
    A("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for dim in (2, 3):
        for n in sizes:
            for law in OUR_LAWS[dim]:
                o1 = best.get((dim, n, "mechtemp", law, 1))
                o2 = best.get((dim, n, "mechtemp", law, 2))
                l1 = best.get((dim, n, "LAMMPS", "gran/hooke", 1))
                g1 = best.get((dim, n, "LAMMPS", "granular", 1))
                l2 = best.get((dim, n, "LAMMPS", "gran/hooke/omp", 2))
                npy = best.get((dim, n, "NumPy", law, 1))
                rb = (
                    f"{meta[(dim, n, 'mechtemp', law, 1)]['rebuilds']} / "
                    f"{meta[(dim, n, 'LAMMPS', 'gran/hooke', 1)]['rebuilds']}"
                )
                so = best.get((dim, n, "mechtemp", law + ", cell-sorted copy", 1))
                sc = f"{fmt(so)} ({so / l1:.2f})" if so else "—"
                A(
                    f"| {dim}D | {n:.0e} | {law} | {fmt(o1)} | {fmt(o2)} | {fmt(l1)} | {fmt(g1)} | {fmt(l2)} "
                    f"| {fmt(npy)} "
                    f"| **{o1 / l1:.2f}** | {o2 / l2:.2f} | {rb} | {sc} |"
                )
    A("")
    A(
        "LAMMPS time shares (gran/hooke, 1 thread): "
        + "; ".join(
            f"{k[0]}D N={k[1]:.0e}: Pair {m['pair_share']:.0%} Modify "
            f"{m['modify_share']:.0%} Neigh {m['neigh_share']:.0%}"
            for k, m in meta.items()
            if k[2] == "LAMMPS" and k[3] == "gran/hooke"
        )
    )
    A("")
    A(
        "Cost-per-step exponent (log-log slope of seconds per step vs N over "
        f"{sizes[0]:.0e}..{sizes[-1]:.0e}; 1 = linear):\n"
    )
    A("| series | slope |")
    A("|---|---|")
    series = sorted({k[:1] + k[2:] for k in best})
    for s in series:
        dim, eng, var, t = s
        ns = [n for n in sizes if (dim, n, eng, var, t) in best]
        if len(ns) < 2:
            continue
        A(
            f"| {dim}D {eng} {var} {t} thr ({ns[0]:.0e}..{ns[-1]:.0e}) | "
            f"{slope(ns, [n / best[(dim, n, eng, var, t)] for n in ns]):.3f} |"
        )
    A("")
    A("### Same work: forces on the shared packings (max |F_a - F_b| / max |F|, pairs + walls)\n")
    A(
        "In 3D mechtemp has no linear law: LAMMPS `hooke` is checked against the NumPy hooke reference and "
        "mechtemp `hertz3d`/`paper3d` against the NumPy reference of the same law; all three use the same pair list, "
        "so the contact set (the work) is the same, the force law is not.\n"
    )
    A("| dim | N | contacts | wall contacts | check | max rel diff |")
    A("|---|---|---|---|---|---|")
    for c, ch in checks.items():
        for k, v in ch.items():
            if "vs" in k:
                A(f"| {c[0]}D | {c[1]:.0e} | {ch['contacts']} | {ch['wall contacts']} | {k} | {v:.1e} |")
    A("")
    if prof:
        A("### Where our step time goes (compute_forces per call, 1 thread, best of 20)\n")
        A(
            "The engine runs `compute_forces` (half of each sorted row, Newton's third law, in chunks on several "
            "threads; bit-identical to the per-grain gather over the full list, `mechtemp.dem.gather`). "
            "`_verlet_chunk` and the FIRE loop call mode 0 (forces only).\n"
        )
        A(
            "| dim | N | law | full-list entries/grain | gather, walls | scatter, "
            "walls (as called) | scatter, no walls "
            "| scatter + energy + stiffness | whole step (1 thr) | LAMMPS gran/hooke whole step |"
        )
        A("|---|---|---|---|---|---|---|---|---|---|")
        for (dim, n, law), p in prof.items():
            step = n / best[(dim, n, "mechtemp", law, 1)]
            lst = n / best[(dim, n, "LAMMPS", "gran/hooke", 1)]
            A(
                f"| {dim}D | {n:.0e} | {law} | {p['full_list_entries_per_grain']:.1f} | "
                f"{p['gather_walls'] * 1e3:.3f} ms "
                f"| {p['scatter_walls'] * 1e3:.3f} ms | {p['scatter_nowalls'] * 1e3:.3f} ms "
                f"| {p['scatter_mode3_walls'] * 1e3:.3f} ms | {step * 1e3:.3f} ms | {lst * 1e3:.3f} ms |"
            )
        A("")

    nb, nm = neigh
    A("## 2. Neighbour-list rebuild\n")
    A(
        "mechtemp: `build_verlet(x, R, skin=0.3)` (cell list + FULL Verlet list, CSR, rows sorted), best of 20 "
        "(5 at 1e5). LAMMPS: driver `neigh` (`neighbor 0.3 bin`, rebuild forced every step, half list), "
        "Neigh time / builds.\n"
    )
    A(
        "| dim | N | mechtemp 1 thr | mechtemp 2 thr | mechtemp 1 thr, cell-sorted copy | LAMMPS 1 thr "
        "| LAMMPS omp 2 thr "
        "| ours/LAMMPS (1 thr) | neighbours/grain ours (full) / LAMMPS (half) |"
    )
    A("|---|---|---|---|---|---|---|---|---|")
    for dim in (2, 3):
        for n in sizes:
            o1 = nb.get((dim, n, "mechtemp", "build_verlet (full list)", 1))
            o2 = nb.get((dim, n, "mechtemp", "build_verlet (full list)", 2))
            l1 = nb.get((dim, n, "LAMMPS", "neigh bin (half list)", 1))
            l2 = nb.get((dim, n, "LAMMPS", "neigh bin (half list) omp", 2))
            os_ = nb.get((dim, n, "mechtemp", "build_verlet, cell-sorted copy", 1))
            per_ours = nm[(dim, n, "mechtemp", "build_verlet (full list)", 1)]["neighbours_per_grain"]
            A(
                f"| {dim}D | {n:.0e} | {o1 * 1e3:.3f} ms | {o2 * 1e3:.3f} ms | {os_ * 1e3:.3f} ms | {l1 * 1e3:.3f} ms "
                f"| {l2 * 1e3:.3f} ms | {o1 / l1:.2f}x the time | {per_ours:.1f}"
                f" / {nm[(dim, n, 'LAMMPS', 'neigh bin (half list)', 1)]['neighbours_per_grain']:.1f} |"
            )
    A("")
    A("## 3. Time to a converged compaction\n")
    A(
        "Measured by `perf/benchmark_compaction.py` (2D and 3D, N = 1e3-1e5, mechtemp's compaction and the "
        "fixed-box FIRE of LAMMPS and mechtemp on the same packing): `perf/engine_compaction_2d.md`, "
        "`perf/engine_compaction_3d.md` (N = 1e5: `*_1e5.md`).\n"
    )
    A("## Settings, verbatim\n")
    A(
        "- LAMMPS pair styles: `pair_style gran/hooke K 0.0 0.0 0.0 0.0 0` + `pair_coeff * *`; "
        "`pair_style granular` + `pair_coeff * * hooke K 0.0 damping "
        "mass_velocity tangential linear_nohistory 0.0 0.0`; "
        "walls (steps, neigh) `fix wall/gran granular hooke K 0.0 damping mass_velocity tangential linear_nohistory "
        "0.0 0.0 {x,y,z}plane lo hi`; `neighbor 0.3 bin`, `neigh_modify delay 0 every 1 check yes`, `fix nve`, "
        "2D: `fix enforce2d`; timed run `run NSTEPS pre no post yes` after `run 0 post no`; grain-steps/s from the "
        "LAMMPS Loop time. K = pi E_*/2 = 0.8631 in 2D; in 3D K = 2 E_* sqrt(R_* <delta>) (the Hertz stiffness at the "
        "packing's mean overlap), which also sets dt."
    )
    A(
        "- mechtemp: `VelocityVerlet(rad, walls, law, Es=0.5495, gravity=0, gamma=0, skin=0.3, mass=m)`, "
        "`run(state, dt, nsteps, f)`; masses = density 1 x area/volume (same as the npz's)."
    )
    A(
        "- Packings for sections 1-2: `run_lammps_fire.py make-packing --random` (2D phi 0.85, R U[0.45, 0.55]; "
        "3D phi 0.65, R = 0.5), then <= 3000 iterations of mechtemp fixed-box FIRE (2D linear2d, 3D hertz3d) to "
        "remove the random overlaps (engine_packings.py). Stats:\n"
    )
    A("| packing | FIRE its | residual | contacts | mean overlap | max overlap | k_normal |")
    A("|---|---|---|---|---|---|---|")
    for f in sorted(P.CACHE.glob("compressed_*.npz")):
        z = np.load(f)
        A(
            f"| {f.name} | {int(z['fire_iterations'])} | {float(z['fire_residual']):.2e} | {int(z['n_contacts'])} | "
            f"{float(z['mean_overlap']):.2e} | {float(z['max_overlap']):.2e} | {float(z['k_normal']):.4f} |"
        )
    A("")
    A("## Log\n")
    A("```")
    L.extend(LOG)
    A("```")
    return "\n".join(L) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="N = 1e3 only, 1 repeat (smoke test)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(HERE / "engine_benchmark"))
    args = ap.parse_args()
    args.command = "/tmp/venv0/bin/python perf/benchmark_engine.py" + "".join(" " + a for a in sys.argv[1:])
    if args.quick:
        args.repeats = 1
    sizes = [1000] if args.quick else [1000, 10_000, 100_000]
    loads0 = tuple(round(x, 2) for x in os.getloadavg())
    T0 = time.perf_counter()
    info = machine()
    log(f"benchmark start, load {loads0}, {info}")
    best, meta, datas, packs, sdatas = part_steps(sizes, args.repeats)
    checks = part_check(datas, packs)
    prof = {}
    for dim in (2, 3):
        for n in sizes[-2:] if len(sizes) > 1 else sizes:
            for law in OUR_LAWS[dim]:
                prof[(dim, n, law)] = profile_forces(datas[(dim, n)], law, 1)
    info["numba_threading_layer"] = numba.threading_layer()
    neigh = part_neigh(datas, packs, sdatas, 2 if not args.quick else 1)
    loads1 = tuple(round(x, 2) for x in os.getloadavg())
    t_total = time.perf_counter() - T0
    log(f"benchmark done in {t_total:.0f} s, load {loads1}")
    out = Path(args.out)
    with open(out.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(ROWS[0]))
        w.writeheader()
        w.writerows(ROWS)
    out.with_suffix(".md").write_text(
        render(args, sizes, (best, meta), checks, neigh, prof, info, t_total, (loads0, loads1))
    )
    log(f"wrote {out.with_suffix('.csv')} and {out.with_suffix('.md')}")


if __name__ == "__main__":
    main()
