"""What a finished `snakemake -j2` cost and found: per-rule job times from the benchmark records,
the packings' fall / press / unloading, and the paper-size rows (docs/results.md, docs/history.md).

    .venv/bin/python perf/run_report.py RUN_DIR [--compare OTHER_RUN_DIR]

RUN_DIR is the repository root of the run (it holds benchmarks/, logs/ and results/).
--compare lists the iteration counts and kappa of both runs side by side (a second fresh clone
must reproduce them exactly).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr


def job_times(run: Path) -> pd.DataFrame:
    rows = []
    bench = run / "benchmarks"
    for f in sorted(bench.glob("*/*.tsv")) + sorted(bench.glob("*.tsv")):  # rule/job.tsv, or rule.tsv
        b = pd.read_csv(f, sep="\t")
        rows.append(
            {
                "rule": f.parent.name if f.parent != bench else f.stem,
                "job": f.stem,
                "s": float(b["s"].iloc[-1]),
                "cpu_s": float(b["cpu_time"].iloc[-1]),
                "max_rss_MB": float(b["max_rss"].iloc[-1]),
            }
        )
    return pd.DataFrame(rows)


def packings(run: Path) -> pd.DataFrame:
    rows = []
    for f in sorted((run / "results").glob("*/packings/*.nc")):
        a = xr.open_dataset(f).attrs
        rows.append(
            {
                "packing": f"{f.parent.parent.name}/{f.stem}",
                "n_grains": a.get("n_grains"),
                "fall_steps": a.get("deposition_steps"),
                "fall_s": a.get("deposition_wall_time"),
                "release_its": a.get("relax_iterations"),
                "press_unload_its": a.get("unload_iterations"),
                "packing_s": a.get("wall_time"),
                "phi": a.get("packing_fraction"),
            }
        )
    return pd.DataFrame(rows)


def compactions(run: Path) -> pd.DataFrame:
    frames = []
    for f in sorted((run / "results").glob("*/measurements.csv")):
        m = pd.read_csv(f)
        m.insert(0, "scene", f.parent.name)
        k = pd.read_csv(f.parent / "kappa_fits.csv")
        per = {}
        for _, r in k.iterrows():
            for col in k.columns:
                if col.startswith("kappa_mle_") and col[len("kappa_mle_") :] in set(m["packing"]):
                    per[(col[len("kappa_mle_") :], r["pressure"])] = r[col]
        m["kappa_mle"] = [per.get((p, q)) for p, q in zip(m["packing"], m["pressure"])]
        frames.append(m)
    return pd.concat(frames) if frames else pd.DataFrame()


# docs/results.md's table: its columns, in order, and their digits
RESULTS_COLUMNS = [
    ("scene", "{}"), ("packing", "{}"), ("pressure", "{:g}"), ("n_grains", "{}"), ("Z", "{:.3f}"),
    ("Z_bulk", "{:.3f}"), ("fbar_over_p", "{:.3f}"), ("Z_fbar_over_pi_d_p", "{:.3f}"),
    ("p_love_weber_bulk_over_p", "{:.4f}"), ("phi", "{:.4f}"), ("deformation_max", "{:.4f}"),
    ("crystalline_fraction", "{:.3f}"), ("kappa_mle", "{:.3f}"), ("iterations", "{}"),
    ("max_residual", "{:.1e}"), ("stress_error", "{:.1e}"), ("wall_time", "{:.0f}"),
]  # fmt: skip


def results_rows(c: pd.DataFrame) -> list[str]:
    """The compactions as the markdown rows of docs/results.md's table."""
    return ["| " + " | ".join(f.format(r[k]) for k, f in RESULTS_COLUMNS) + " |" for _, r in c.iterrows()]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("--compare", type=Path, default=None)
    a = ap.parse_args()
    jt = job_times(a.run)
    print(f"## Job times ({a.run})\n")
    print(f"sum of job wall times {jt['s'].sum() / 60:.1f} min, CPU {jt['cpu_s'].sum() / 60:.1f} min, {len(jt)} jobs\n")
    by_rule = jt.groupby("rule")["s"].agg(["count", "sum", "max"]).sort_values("sum", ascending=False)
    print(by_rule.round(1).to_markdown(), "\n")
    print(jt.sort_values("s", ascending=False).head(20).round(1).to_markdown(index=False), "\n")
    log = next((a.run / f for f in ("run.log", "snakemake.out") if (a.run / f).exists()), None)
    if log:
        text = log.read_text()
        t = re.findall(r"Elapsed \(wall clock\) time.*?: (\S+)", text)
        if t:
            print(f"snakemake wall clock (/usr/bin/time): {t[-1]}\n")
        t = re.findall(r"^Elapsed time: (\S+)", text, flags=re.M)
        if t:
            print(f"snakemake's own elapsed time: {t[-1]}\n")
    print("## Packings\n")
    print(packings(a.run).to_markdown(index=False), "\n")
    cols = [k for k, _ in RESULTS_COLUMNS]
    c = compactions(a.run)
    c["fbar_over_p"] = c["mean_force"] / c["pressure_over_E"]  # [d^(D-1)]
    c["Z_fbar_over_pi_d_p"] = c["Z"] * c["fbar_over_p"] / np.pi  # 1 at the grain-level balance (x phi)
    print("## Compactions (the rows of docs/results.md)\n")
    print(c[[k for k in cols if k in c]].to_markdown(index=False, floatfmt=".4g"), "\n")
    print("The same rows as docs/results.md writes them:\n")
    print("\n".join(results_rows(c)), "\n")
    if a.compare:
        o = compactions(a.compare)
        j = c.merge(o, on=["scene", "packing", "pressure"], suffixes=("", "_other"))
        j["same_iterations"] = j["iterations"] == j["iterations_other"]
        j["same_kappa"] = j["kappa_mle"] == j["kappa_mle_other"]
        print(f"## Against {a.compare}\n")
        print(
            j[
                [
                    "scene",
                    "packing",
                    "pressure",
                    "iterations",
                    "iterations_other",
                    "same_iterations",
                    "kappa_mle",
                    "kappa_mle_other",
                    "same_kappa",
                ]
            ].to_markdown(index=False, floatfmt=".6g")
        )


if __name__ == "__main__":
    main()
