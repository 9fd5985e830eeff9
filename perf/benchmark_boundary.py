#!/usr/bin/env python3
"""Walls against a periodic cell: the cost of a packing, its compactions and one FIRE iteration.

    python perf/benchmark_boundary.py                 # -> perf/benchmark_boundary.{csv,md}
    python perf/benchmark_boundary.py --seeds 1 2 3 4 --jobs 2 --state results/bulk2d/compactions/a/p1.nc

For each seed, the same N disks (the paper2d law and +-10 % spread, one thread):

1. a walled packing (gravity deposition, then the quasi-static press, unloading and dilation:
   ``make_packing``, the container ``--width`` d wide), a periodic one (random gas jammed by
   the same press, unloading and dilation: ``make_periodic_packing``) and, as a control, the
   periodic one's gas and route between walls at the cell's faces (``walls_gas``: the same
   radii and centres, nothing but the boundary different), with their FIRE iterations (the
   press and unloading stages) and wall seconds;
2. each compacted from its strain-free state, compressed back by its dilation (the scenes'
   ``undo_dilation``), at 1e-4 and 1 unit (5e-7 and 5e-3 E): FIRE iterations and seconds;
3. the cost of one FIRE iteration at 1 unit: ``Minimiser.run`` for ``--iters`` iterations
   from each converged state perturbed by 1e-3 d, the two boundaries alternated ``--rounds``
   times, the best time each;
4. with ``--state``: the same per-iteration cost on one given compressed periodic state (a
   compaction file, e.g. bulk2d's at 1 unit) and on the same grains between walls at its faces.

Seeds run in ``--jobs`` processes side by side (one thread each; NUMBA_NUM_THREADS=1).  Every
ratio is between two numbers of one process; the machine's load cancels in them.
"""

from __future__ import annotations

import argparse
import csv
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from mechtemp.core.units import reduced_modulus
from mechtemp.dem import contact as C
from mechtemp.dem.compaction import compact
from mechtemp.dem.deposition import (
    Packing,
    PackingParams,
    draw_radii,
    make_packing,
    periodic_gas,
    quasistatic_strain_free,
    undilate,
)
from mechtemp.dem.minimize import Minimiser, Problem

ES = reduced_modulus(1.0, 0.3)
PRESSURES = {"1e-4 unit": 5e-7, "1 unit": 5e-3}


def packing(kind, n, width, seed):
    """``kind`` walls or periodic: ``make_packing``; walls_gas: ``make_periodic_packing``'s gas
    and route (its radii and centres from the same seed) with walls at the cell's faces."""
    t0 = time.perf_counter()
    boundary = "walls" if kind == "walls" else "periodic"
    prm = PackingParams(dim=2, n_grains=n, width=(width,), seed=seed, law="paper2d", Es=ES, boundary=boundary)
    if kind != "walls_gas":
        return make_packing(prm), time.perf_counter() - t0
    rng = np.random.default_rng(prm.seed)  # make_periodic_packing's draws
    rad = draw_radii(prm.n_grains, prm.polydispersity, rng)
    pos, L = periodic_gas(rad, prm.dim, prm.phi_start, rng)
    lo, hi = np.zeros(prm.dim), np.full(prm.dim, L)
    x, lo, hi, diag = quasistatic_strain_free(pos, rad, lo, hi, law=C.PAPER2D, Es=ES, prm=prm, boundary="walls")
    return Packing(x, rad, lo, hi, {**diag, "gas_side": L}, boundary="walls"), time.perf_counter() - t0


def start(pk):
    return undilate(pk.positions, pk.box_lo, pk.box_hi, pk.diagnostics["dilation"])


def per_iteration(results, iters, rounds):
    """Best seconds per FIRE iteration from each boundary's converged 1-unit state
    (``results``: boundary -> (positions, radii, lo, hi)), perturbed by 1e-3 d, alternated."""
    probs = {}
    for b, (pos, rad, lo, hi) in results.items():
        rng = np.random.default_rng(0)
        x = np.clip(pos + rng.uniform(-1e-3, 1e-3, pos.shape), lo + 1e-3, hi - 1e-3)
        walls = np.ravel(np.stack([lo, hi], axis=1))
        law = C.PAPER2D if pos.shape[1] == 2 else C.PAPER3D
        probs[b] = Problem(ref=x, rad=rad, wall_ref=walls, law=law, Es=ES, pressure=5e-3, boundary=b)
    best = {b: np.inf for b in probs}
    for _ in range(rounds):
        for b, prob in probs.items():
            m = Minimiser(prob)
            s, _ = m.init()
            m.run(s, 50)  # compiled, list built
            t0 = time.perf_counter()
            m.run(s, iters, tol_force=-1.0, tol_stress=-1.0)
            best[b] = min(best[b], (time.perf_counter() - t0) / iters)
    return best


def one_seed(seed, a):
    """Both boundaries' packing, compactions and per-iteration cost for one seed, and the
    walled control from the periodic gas: three rows."""
    rows, done, gas = [], {}, {}
    for b in ("walls", "walls_gas", "periodic"):
        pk, secs = packing(b, a.n, a.width, seed)
        if b != "walls":  # the control must start from the periodic packing's own gas
            gas[b] = (pk.radii, pk.diagnostics["gas_side"])
        row = {"seed": seed, "boundary": b, "packing_iterations": pk.diagnostics["unload_iterations_total"]}
        row["packing_s"] = secs
        row["phi"] = pk.packing_fraction
        x0, lo0, hi0 = start(pk)
        for label, p in PRESSURES.items():
            r = compact(x0, pk.radii, lo0, hi0, pressure=p, law=C.PAPER2D, Es=ES, boundary=pk.boundary)
            assert r.record["converged"], (seed, b, label)
            row[f"iterations_{label}"] = r.record["iterations"]
            row[f"seconds_{label}"] = r.record["wall_time"]
        if b != "walls_gas":
            done[b] = (r.positions, r.radii, r.box_lo, r.box_hi)  # the 1-unit state
        rows.append(row)
        print(row, flush=True)
    (r_ctl, l_ctl), (r_per, l_per) = gas["walls_gas"], gas["periodic"]
    assert np.array_equal(r_ctl, r_per) and l_ctl == l_per, "walls_gas no longer draws make_periodic_packing's gas"
    cost = per_iteration(done, a.iters, a.rounds)
    for row in rows:
        row["s_per_iteration"] = cost.get(row["boundary"], float("nan"))
    return rows


def same_state(path, a):
    """Seconds per FIRE iteration of one compressed periodic state, as a periodic cell and
    between walls at the cell's faces (the same grains)."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        st = tuple(ds[k].values for k in ("positions", "radii", "box_lo", "box_hi"))
    cost = per_iteration({"walls": st, "periodic": st}, a.iters, a.rounds)
    return {"state": path, "N": len(st[1]), "dim": st[0].shape[1], **cost}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--width", type=float, default=30.0, help="walled container width [d]")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--iters", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1, help="seeds run side by side in this many processes")
    ap.add_argument(
        "--state", nargs="+", action="extend", default=[], help="compaction files of periodic states (item 4)"
    )
    ap.add_argument("--out", default=str(Path(__file__).with_name("benchmark_boundary")))
    ap.add_argument("--table-only", action="store_true", help="rewrite the .md from an existing .csv")
    a = ap.parse_args()
    if a.table_only:
        with open(a.out + ".csv") as fh:
            rows = [{k: (v if k == "boundary" else float(v)) for k, v in r.items()} for r in csv.DictReader(fh)]
        for r in rows:
            r["seed"] = int(r["seed"])
        write_table(rows, a, [])
        return
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        rows = [r for part in pool.map(one_seed, a.seeds, [a] * len(a.seeds)) for r in part]
    states = [same_state(p, a) for p in a.state]
    with open(a.out + ".csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    write_table(rows, a, states)


def write_table(rows, a, states):
    keys = list(rows[0])
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    opts = f"--n {a.n} --seeds {' '.join(map(str, a.seeds))} --jobs {a.jobs}"
    opts += "".join(f" --state {st['state']}" for st in states)
    lines = [
        f"# Walls against a periodic cell, {a.n} disks (paper2d law, +-10 %), one thread",
        "",
        f"`python perf/benchmark_boundary.py {opts}` at commit {commit} "
        f"on {platform.node()}; ratios periodic / walls and periodic / walls from the periodic gas "
        "(`walls_gas`: the periodic packing's own gas and route between walls) per seed (the same run).",
        "",
        "| seed | quantity | walls | walls_gas | periodic | periodic / walls | periodic / walls_gas |",
        "|---|---|---|---|---|---|---|",
    ]
    ratios, ratios_gas = {}, {}
    for seed in a.seeds:
        w, g, q = (
            next(r for r in rows if r["seed"] == seed and r["boundary"] == b)
            for b in ("walls", "walls_gas", "periodic")
        )
        for k in keys[2:]:
            if k == "phi":
                lines.append(f"| {seed} | {k} | {w[k]:.4f} | {g[k]:.4f} | {q[k]:.4f} | | |")
                continue
            ratio, ratio_gas = q[k] / w[k], q[k] / g[k]
            ratios.setdefault(k, []).append(ratio)
            if np.isfinite(ratio_gas):
                ratios_gas.setdefault(k, []).append(ratio_gas)
            wv, gv, qv = (
                "—"
                if not np.isfinite(float(v))
                else f"{int(v)}"
                if k.startswith(("iterations", "packing_iterations"))
                else f"{float(v):.3g}"
                for v in (w[k], g[k], q[k])
            )
            gas = f"{ratio_gas:.2f}" if np.isfinite(ratio_gas) else "—"
            lines.append(f"| {seed} | {k} | {wv} | {gv} | {qv} | {ratio:.2f} | {gas} |")
    lines += ["", "Geometric mean of the ratios over the seeds (periodic / walls; periodic / walls_gas):", ""]
    for k, v in ratios.items():
        gas = f"; {float(np.exp(np.mean(np.log(ratios_gas[k])))):.2f}" if k in ratios_gas else ""
        lines.append(f"- {k}: {float(np.exp(np.mean(np.log(v)))):.2f}{gas}")
    if states:
        lines += [
            "",
            "One FIRE iteration of the same compressed periodic state, as a periodic cell and between walls "
            "at its faces (best of the alternated rounds):",
            "",
            "| state | D | N | ms / iteration, walls | periodic | periodic / walls |",
            "|---|---|---|---|---|---|",
        ]
        for st in states:
            w, q = st["walls"] * 1e3, st["periodic"] * 1e3
            lines.append(f"| `{st['state']}` | {st['dim']} | {st['N']} | {w:.3f} | {q:.3f} | {q / w:.2f} |")
    Path(a.out + ".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
