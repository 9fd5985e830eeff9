#!/usr/bin/env python3
"""Thread scaling of a compaction: seconds per FIRE iteration on 1 and 2 threads, 2D and 3D.

    python perf/benchmark_threads.py                                  # -> perf/benchmark_threads.md
    python perf/benchmark_threads.py --sizes 2:10000 --old /path/to/old/src   # beside an older engine
    python perf/benchmark_threads.py --jammed 10000                  # and from the compaction after 10,000 iterations

For each (D, N): a strain-free, disordered start (grains of diameter U[0.9, 1.1] d on a
jittered triangular (2D) or FCC (3D) lattice, radii shrunk until nothing overlaps, walls
touching the outermost grains; cached under $BENCH_CACHE or /tmp/bench_cache), grains in cell
order as ``compact`` puts them, compacted at p = 5e-3 E with the paper's law (2D ``paper2d``,
3D ``paper3d``) between force-controlled walls.  Each run, in a fresh process with
NUMBA_NUM_THREADS set: ``--warm`` untimed iterations (compilation and the first contacts),
then ``--iters`` timed ones, the Verlet rebuilds among them included.  Reported:

* seconds per FIRE iteration and grain-iterations per second;
* the force pass alone (``compute_forces``, forces only, best of 5 calls on the final state);
* the *minimal force pass*: a bare parallel loop over the same Verlet list, a linear spring
  per pair and nothing else: the scaling a force loop can reach on this machine;
* a SHA-256 of the final coordinates: equal on 1 and 2 threads when the trajectory is;
* the contacts per grain of the final state (2 x touching pairs / N, rattlers included).

From the start the compaction's first iterations are the grains' approach: few contacts (0.3
per disk after 500 iterations at 1e5 disks) and a Verlet rebuild every ~10 iterations.  Most of
a compaction's iterations come later, with the contact network formed.  ``--jammed K`` also
times that part, in a second table: those runs start from the compaction's state (coordinates,
velocities and FIRE's step, mixing and counters) after K iterations from the start, made once
in a process with the machine's threads (the trajectory is the same bits on any number) and
cached beside the start (a state to time from, made by whichever engine wrote it first).
``--whole D:N ...`` times whole compactions too (``compact()`` from the start to max|F_i| /
f-bar < 1e-8 and wall stress error < 1e-6, the scenes' tolerances), once on 1 thread and once
on 2, one after the other, in a third table.

Runs alternate the thread counts (``--rounds`` rounds; the best of each is kept), and every
ratio is between runs of one invocation on one machine.  ``--old SRC`` adds 1-thread runs of
another checkout's ``src`` (its Minimiser), for "no slower than before".
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"
CACHE = Path(os.environ.get("BENCH_CACHE", "/tmp/bench_cache"))
P_COMPACT = 5e-3  # E: 1 paper unit in 2D, 1 GPa in 3D
ES = 0.5494505494505495  # E_* / E for nu = 0.3


def start_state(dim: int, n: int, seed: int = 1) -> Path:
    """The cached strain-free start (module doc): positions, radii, box."""
    path = CACHE / f"threads_start_{dim}d_{n}.npz"
    if path.exists():
        return path
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    if dim == 2:
        m = int(np.ceil(np.sqrt(n / 0.866)))
        ii, jj = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        x = np.stack([ii + 0.5 * (jj % 2), jj * np.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    else:
        m = int(np.ceil((n / 4) ** (1 / 3)))
        base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        cells = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), axis=-1).reshape(-1, 1, 3)
        x = ((cells + base) * np.sqrt(2)).reshape(-1, 3)
    x = x[:n] + rng.uniform(-0.1, 0.1, (n, dim))
    rad = 0.5 * rng.uniform(0.9, 1.1, n)
    i, j = cKDTree(x).query_pairs(1.5, output_type="ndarray").T
    s = (1 - 1e-6) * np.min(np.linalg.norm(x[i] - x[j], axis=1) / (rad[i] + rad[j]))
    rad *= s
    lo, hi = (x - rad[:, None]).min(axis=0) - 1e-6, (x + rad[:, None]).max(axis=0) + 1e-6
    CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(path, positions=x, radii=rad, box_lo=lo, box_hi=hi)
    return path


def minimal_pass_factory():
    """A bare parallel force loop over a CSR list: a linear spring per touching pair, gathered
    per grain, scalars only (no allocation), no energy, walls or sums."""
    from numba import njit, prange

    @njit(parallel=True, cache=False)
    def minimal(x, rad, offsets, neigh, force):
        n, dim = x.shape
        for i in prange(n):
            fx = 0.0
            fy = 0.0
            fz = 0.0
            for m in range(offsets[i], offsets[i + 1]):
                j = neigh[m]
                dx = x[j, 0] - x[i, 0]
                dy = x[j, 1] - x[i, 1]
                dz = x[j, 2] - x[i, 2] if dim == 3 else 0.0
                r2 = dx * dx + dy * dy + dz * dz
                rs = rad[i] + rad[j]
                if r2 < rs * rs:
                    r = np.sqrt(r2)
                    s = (rs - r) / r
                    fx -= s * dx
                    fy -= s * dy
                    fz -= s * dz
            force[i, 0] = fx
            force[i, 1] = fy
            if dim == 3:
                force[i, 2] = fz

    return minimal


def jammed_path(dim: int, n: int, k: int) -> Path:
    """Where the compaction's state after ``k`` iterations is cached (:func:`snapshot`)."""
    return CACHE / f"threads_jammed_{dim}d_{n}_{k}.npz"


def _start(dim: int, n: int):
    """The cached start (positions, radii, box) and the paper's law of ``dim``."""
    from mechtemp.dem import contact as C

    with np.load(start_state(dim, n)) as z:
        x, rad, lo, hi = z["positions"], z["radii"], z["box_lo"], z["box_hi"]
    return x, rad, lo, hi, C.PAPER2D if dim == 2 else C.PAPER3D


def _problem(dim: int, n: int):
    """The benchmark's compaction: its Problem and Minimiser (module doc)."""
    from mechtemp.dem.minimize import Minimiser, Problem
    from mechtemp.dem.neighbours import cell_order

    x, rad, lo, hi, law = _start(dim, n)
    order = cell_order(x)
    x, rad = x[order], rad[order]
    walls = np.ravel(np.stack([lo, hi], axis=1))
    prob = Problem(ref=x, rad=rad, wall_ref=walls, law=law, Es=ES, pressure=P_COMPACT, skin=0.3)
    return prob, Minimiser(prob)


def snapshot(dim: int, n: int, k: int) -> None:
    """Run the compaction ``k`` iterations from the start and cache its FIRE state."""
    _, m = _problem(dim, n)
    s, _ = m.init()
    s, _, _ = m.run(s, k)
    path = jammed_path(dim, n, k)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, q=s.q, v=s.v, scalars=np.array([s.dt, s.alpha, s.omega, s.n_pos, s.n_neg, s.it]))
    tmp.replace(path)


def whole(dim: int, n: int) -> dict:
    """One whole compaction in this process (NUMBA_NUM_THREADS set by the caller)."""
    import numba

    from mechtemp.dem.compaction import compact

    x, rad, lo, hi, law = _start(dim, n)
    t0 = time.perf_counter()
    r = compact(x, rad, lo, hi, pressure=P_COMPACT, law=law, Es=ES)
    rec = r.record
    return dict(
        dim=dim,
        N=n,
        threads=numba.get_num_threads(),
        seconds=time.perf_counter() - t0,
        iterations=int(rec["iterations"]),
        rebuilds=int(rec["n_rebuilds"]),
        converged=bool(rec["converged"]),
        sha=hashlib.sha256(np.ascontiguousarray(r.positions).tobytes()).hexdigest()[:16],
    )


def worker(dim: int, n: int, warm: int, iters: int, with_passes: bool, jammed: int = 0) -> dict:
    """One timed run in this process (NUMBA_NUM_THREADS and PYTHONPATH set by the caller)."""
    import numba

    from mechtemp.dem.problem import FireState

    prob, m = _problem(dim, n)
    if jammed:
        with np.load(jammed_path(dim, n, jammed)) as z:
            q, v, (dt, alpha, omega, n_pos, n_neg, it) = z["q"], z["v"], z["scalars"]
        m.init(q)
        s = FireState(
            q=q.copy(), v=v.copy(), dt=dt, alpha=alpha, omega=omega, n_pos=int(n_pos), n_neg=int(n_neg), it=int(it)
        )
    else:
        s, _ = m.init()
    s, _, _ = m.run(s, warm)
    r0 = m.n_rebuilds
    t0 = time.perf_counter()
    s, ev, _ = m.run(s, iters)
    wall = time.perf_counter() - t0
    out = dict(
        dim=dim,
        N=n,
        threads=numba.get_num_threads(),
        layer=numba.threading_layer(),
        s_per_iter=wall / iters,
        grain_iters_per_s=n * iters / wall,
        rebuilds=m.n_rebuilds - r0,
        residual=float(ev.residual),
        sha=hashlib.sha256(np.ascontiguousarray(s.q).tobytes()).hexdigest()[:16],
        contacts_per_grain=float(m.work.sums.nc.sum()) / n,
    )
    if with_passes:
        from mechtemp.dem.forces import Box, compute_forces

        nd = prob.n * dim
        disp = s.q[:nd].reshape(prob.n, dim)
        box = Box(m.model.kind, m.model.wall_ref, s.q[nd:], m.work.lam, m.nl.image)
        fg = np.zeros((prob.n, dim))
        best = np.inf
        for _ in range(5):
            t = time.perf_counter()
            compute_forces(m.model.ref, disp, m.model.rad, m.nl, m.model.law, m.model.Es, box, fg, m.work.sums, 0)
            best = min(best, time.perf_counter() - t)
        out["force_pass_s"] = best
        out["chunks"] = len(m.nl.chunks) - 1
        minimal = minimal_pass_factory()
        xs = m.model.ref + disp
        minimal(xs, m.model.rad, m.nl.offsets, m.nl.neigh, fg)
        best = np.inf
        for _ in range(5):
            t = time.perf_counter()
            minimal(xs, m.model.rad, m.nl.offsets, m.nl.neigh, fg)
            best = min(best, time.perf_counter() - t)
        out["minimal_pass_s"] = best
    return out


def child(flags: list, threads: int, src: Path = SRC) -> dict:
    """This script with ``flags`` in a fresh process on ``threads`` numba threads and ``src``'s
    package; the JSON of its last line."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), PYTHONPATH=str(src))
    p = subprocess.run([sys.executable, __file__, *map(str, flags)], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-3000:])
    return json.loads(p.stdout.strip().splitlines()[-1])


def run(dim, n, threads, src, args, jammed, with_passes) -> dict:
    flags = ["--worker", dim, n, "--warm", args.warm, "--iters", args.iters, "--jammed", jammed]
    return child(flags + (["--passes"] if with_passes else []), threads, src)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", default=["2:10000", "3:10000", "2:100000", "3:100000"], help="D:N")
    ap.add_argument("--warm", type=int, default=300)
    ap.add_argument("--iters", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--old", default=None, help="src/ of another checkout: 1-thread runs beside ours")
    ap.add_argument(
        "--jammed",
        type=int,
        default=0,
        help="also time the runs from the compaction's state after this many iterations",
    )
    ap.add_argument("--whole", nargs="*", default=[], help="D:N of whole compactions, 1 and 2 threads")
    ap.add_argument("--out", default=str(HERE / "benchmark_threads"))
    ap.add_argument("--worker", nargs=2, type=int, help=argparse.SUPPRESS)
    ap.add_argument("--passes", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--snapshot", nargs=2, type=int, help=argparse.SUPPRESS)
    ap.add_argument("--whole-worker", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.whole_worker:
        print(json.dumps(whole(*args.whole_worker)))
        return
    if args.worker:
        print(json.dumps(worker(*args.worker, args.warm, args.iters, args.passes, args.jammed)))
        return
    if args.snapshot:
        snapshot(*args.snapshot, args.jammed)
        print(json.dumps({"snapshot": str(jammed_path(*args.snapshot, args.jammed))}))
        return
    t_start = time.perf_counter()
    load0 = os.getloadavg()
    regimes = [0] + ([args.jammed] if args.jammed else [])
    tables = {k: [measure(spec, k, args) for spec in args.sizes] for k in regimes}
    wholes = [whole_pair(spec) for spec in args.whole]
    lines = [
        "# Thread scaling of a compaction",
        "",
        f"Made by `python perf/benchmark_threads.py {' '.join(sys.argv[1:])}` in "
        f"{(time.perf_counter() - t_start) / 60:.1f} min; load average at start {load0}, at end {os.getloadavg()}. "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"best of {args.rounds} alternated rounds; "
        f"{args.warm} untimed then {args.iters} timed FIRE iterations per run (module doc).",
    ]
    for k, rows in tables.items():
        lines += ["", f"From the compaction's state after {k} iterations:" if k else "From the start:", ""]
        lines += table(rows)
    if wholes:
        lines += [
            "",
            "Whole compactions from the start (`--whole`), 1 thread then 2:",
            "",
            "| D | N | FIRE iterations | Verlet rebuilds | s, 1 thread | 2 threads | 2 / 1 | same final state |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for one, two in wholes:
            same = one["sha"] == two["sha"] and one["iterations"] == two["iterations"]
            lines.append(
                f"| {one['dim']} | {one['N']} | {one['iterations']} | {one['rebuilds']} | {one['seconds']:.1f} "
                f"| {two['seconds']:.1f} | **{two['seconds'] / one['seconds']:.2f}** | {'yes' if same else 'no'} |"
            )
    first = tables[0][0]
    lines += ["", f"Threading layer: {first['ours-2']['layer']}.", ""]
    Path(args.out + ".md").write_text("\n".join(lines))
    out = {str(k): v for k, v in tables.items()} | {"whole": wholes}
    Path(args.out + ".json").write_text(json.dumps(out, indent=1))
    print("\n".join(lines))


def whole_pair(spec: str) -> tuple:
    """A whole compaction on 1 thread, then on 2 (fresh processes)."""
    dim, n = (int(v) for v in spec.split(":"))
    start_state(dim, n)
    out = []
    for threads in (1, 2):
        out.append(child(["--whole-worker", dim, n], threads))
        r = out[-1]
        print(
            f"{dim}D N={n} whole compaction, {threads} thread(s): {r['seconds']:.1f} s, {r['iterations']} its",
            flush=True,
        )
    return tuple(out)


def measure(spec: str, jammed: int, args) -> dict:
    """One (D, N): the alternated rounds of runs, the best of each variant."""
    dim, n = (int(v) for v in spec.split(":"))
    start_state(dim, n)
    if jammed and not jammed_path(dim, n, jammed).exists():
        t0 = time.perf_counter()
        child(["--snapshot", dim, n, "--jammed", jammed], os.cpu_count())
        print(f"{dim}D N={n}: state after {jammed} iterations in {time.perf_counter() - t0:.0f} s", flush=True)
    best: dict[str, dict] = {}
    for rnd in range(args.rounds):
        variants = [("ours", 1, SRC), ("ours", 2, SRC)]
        if args.old:
            variants.insert(0, ("old", 1, Path(args.old)))
        for name, threads, src in variants:
            r = run(dim, n, threads, src, args, jammed, with_passes=name == "ours" and rnd == 0)
            key = f"{name}-{threads}"
            print(
                f"{dim}D N={n} from {jammed} {key}: {r['s_per_iter'] * 1e3:.2f} ms/iteration ({r['sha']})", flush=True
            )
            if key not in best or r["s_per_iter"] < best[key]["s_per_iter"]:
                best[key] = {**best.get(key, {}), **r}
    return best


def table(rows) -> list:
    lines = [
        "| D | N | ms / iteration, 1 thread | 2 threads | 2 / 1 | grain-iterations/s, 2 threads "
        "| force pass 1 → 2 threads [ms] | minimal pass 1 → 2 threads [ms] | chunks (2 threads) "
        "| same trajectory | contacts / grain | old engine, 1 thread [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for b in rows:
        one, two = b["ours-1"], b["ours-2"]
        old = b.get("old-1")
        old_col = f"{old['s_per_iter'] * 1e3:.2f} ({old['s_per_iter'] / one['s_per_iter']:.2f}× ours)" if old else "—"
        lines.append(
            f"| {one['dim']} | {one['N']} | {one['s_per_iter'] * 1e3:.2f} | {two['s_per_iter'] * 1e3:.2f} "
            f"| **{two['s_per_iter'] / one['s_per_iter']:.2f}** | {two['grain_iters_per_s']:.3g} "
            f"| {one['force_pass_s'] * 1e3:.2f} → {two['force_pass_s'] * 1e3:.2f} "
            f"| {one['minimal_pass_s'] * 1e3:.2f} → {two['minimal_pass_s'] * 1e3:.2f} "
            f"| {two['chunks']} | {'yes' if one['sha'] == two['sha'] else 'no'} "
            f"| {one['contacts_per_grain']:.2f} | {old_col} |"
        )
    return lines


if __name__ == "__main__":
    main()
