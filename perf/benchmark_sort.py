"""Per-iteration cost of a paper-size compaction in the input order and in cell order.

The start is the ``paper2d/w148`` deposit as the quasi-static route's press receives it (fallen,
released, top cut: the shipped config's packing, ``make_packing`` with ``strain_free="dynamic"``),
pressed at the route's ``jam_pressure`` for ``--iterations`` FIRE iterations with
``CompactionParams.sort_above`` 1 (cell order) and 10**9 (input order), the two alternated
``--repeats`` times in one process.  Writes perf/benchmark_sort.{md,csv}.

    python perf/benchmark_sort.py [--iterations 20000] [--repeats 2]
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from mechtemp.config import load_config, scene_packing
from mechtemp.core.provenance import code_version
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.contact import law_id
from mechtemp.dem.deposition import PackingParams, make_packing

HERE = Path(__file__).resolve().parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "benchmark_sort"))
    a = ap.parse_args()
    cfg = load_config()
    # the scene's packing as the workflow makes it, stopped after the release (the press's start)
    prm = replace(PackingParams.from_config(scene_packing(cfg, "paper2d", "w148")), strain_free="dynamic")
    Es, law, jam = prm.Es, law_id(prm.law, prm.dim), prm.jam_pressure
    t0 = time.perf_counter()
    pk = make_packing(prm)
    t_pack = time.perf_counter() - t0
    rows = []
    for rep in range(a.repeats):
        for order, sort_above in (("input", 10**9), ("cell", 1)):
            cp = CompactionParams(
                tol_force=1e-6, tol_stress=1e-6, max_iter=a.iterations, log_every=10**9,
                checkpoint_every=10**12, sort_above=sort_above,
            )  # fmt: skip
            t0 = time.perf_counter()
            r = compact(pk.positions, pk.radii, pk.box_lo, pk.box_hi, pressure=jam, law=law, Es=Es, params=cp)
            s = time.perf_counter() - t0
            its = int(r.record["iterations"])
            rows.append(
                {
                    "repeat": rep,
                    "order": order,
                    "iterations": its,
                    "seconds": round(s, 2),
                    "ms_per_iteration": round(1e3 * s / its, 3),
                }
            )
            print(rows[-1], flush=True)
    ms = {o: [r["ms_per_iteration"] for r in rows if r["order"] == o] for o in ("input", "cell")}
    with open(a.out + ".csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    git = code_version()
    commit = git["commit"][:7] + (" (dirty)" if git["dirty"] else "")
    host = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    threads = os.environ.get("NUMBA_NUM_THREADS", "unset")
    lines = [
        "# Per-iteration cost: input order against cell order (paper2d/w148 press)",
        "",
        f"Made by `python perf/benchmark_sort.py --iterations {a.iterations} --repeats {a.repeats}` at {commit}; "
        f"{host}, NUMBA_NUM_THREADS={threads}; the deposit took {t_pack:.0f} s. Ratios within this run only.",
        "",
        "| repeat | order | FIRE iterations | s | ms per iteration |",
        "|---|---|---|---|---|",
        *[
            f"| {r['repeat']} | {r['order']} | {r['iterations']:,} | {r['seconds']} | {r['ms_per_iteration']} |"
            for r in rows
        ],
        "",
        f"input / cell, mean ms per iteration: {np.mean(ms['input']) / np.mean(ms['cell']):.3f}",
        "",
    ]
    Path(a.out + ".md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
