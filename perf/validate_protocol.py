"""Paired comparison of two packing protocols (any deposition settings) on the same seeds.

Each protocol is a set of overrides of :class:`mechtemp.dem.deposition.PackingParams` (the keys of the
config's ``deposition:`` block), and optionally ``undo_dilation=1`` (the scene key: each compaction
starts from the strain-free packing compressed back by its dilation).

For every seed, both protocols make their own packing from the same
random gas (same seed: the fall is the same trajectory until the earlier of the two rest criteria),
and each packing is compacted at the same pressures, as the workflow does.  Z (rattlers removed),
phi, fbar/p and kappa_MLE are compared as paired differences with a packing-to-packing 95 %
t-interval, P(f/fbar) pooled over packings by a two-sample Kolmogorov-Smirnov test, and the cost
(MD steps of the fall, FIRE iterations of the packing and of each compaction, seconds) is tabled.

    NUMBA_NUM_THREADS=1 .venv/bin/python perf/validate_protocol.py --name fast_packing \
        --reference ke_tol=1e-6,unload_tol=1e-4 --candidate ke_tol=1e-3,unload_tol=1e-6 \
        --seeds 7001,7002,7003,7004,7005 --tag _a     # and the other half beside it, then
    .venv/bin/python perf/validate_protocol.py --name fast_packing --merge _a _b

Writes perf/protocol_{name}{tag}.{csv,md} and .forces.npz, atomically, after every seed; --merge
writes the pooled perf/protocol_{name}.{csv,md}, with the protocols and commands of the parts (parts
run with different protocols are refused).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from validate_strain_free import SYSTEMS, low_load_ratio, measure, read_parts, tinterval, write_atomic  # noqa: E402

from mechtemp.core.units import reduced_modulus  # noqa: E402
from mechtemp.dem.compaction import CompactionParams, compact  # noqa: E402
from mechtemp.dem.contact import law_id  # noqa: E402
from mechtemp.dem.deposition import PackingParams, make_packing, undilate  # noqa: E402

HERE = Path(__file__).resolve().parent
QUANTITIES = ["Z", "phi", "fbar_over_p", "kappa_mle", "rattler_fraction", "iterations"]


def overrides(text: str) -> dict:
    """'key=value,key=value' -> dict with the PackingParams field types."""
    out = {}
    fields = PackingParams.__dataclass_fields__
    for item in filter(None, (s.strip() for s in text.split(","))):
        key, _, val = item.partition("=")
        if key == "undo_dilation":  # a compaction setting (the scene key of that name), not a PackingParams field
            out[key] = bool(float(val))
            continue
        if key not in fields:
            raise SystemExit(f"unknown deposition key {key!r} (PackingParams has {sorted(fields)})")
        default = getattr(PackingParams(), key)
        out[key] = type(default)(float(val)) if isinstance(default, (int, float)) else val
    return out


def part_protocols(stems, args):
    """(reference, candidate, commands) read from the parts' summaries: the protocols a merge
    pools are those the parts were run with, and parts run with different ones are refused."""
    specs, commands = set(), []
    for stem in stems:
        lines = stem.with_suffix(".md").read_text().splitlines()
        m = re.fullmatch(r"# Packing protocol: (.*) against (.*) \((\d)D\)", lines[0])
        c = re.fullmatch(r"Command: `(.*)`", lines[2])
        if not (m and c):
            raise SystemExit(f"{stem.with_suffix('.md')}: not a part written by this script")
        specs.add((m[2], m[1], int(m[3])))
        commands.append(c[1])
    if len(specs) != 1:
        raise SystemExit(f"the parts were run with different protocols: {sorted(specs)}")
    ((ref, cand, dim),) = specs
    for key, given, found in (("--reference", args.reference, ref), ("--candidate", args.candidate, cand)):
        if given and given != found:
            raise SystemExit(f"{key} {given!r} given, but the parts were run with {found!r}")
    if dim != args.dim:
        raise SystemExit(f"--dim {args.dim} given, but the parts are {dim}D")
    return ref, cand, commands


def summary(rows, forces, args, sysd, command):
    from scipy import stats

    ref, cand = "reference", "candidate"
    out = [
        f"# Packing protocol: {args.candidate} against {args.reference} ({args.dim}D)",
        "",
        f"Command: `{command}`",
        "",
        f"{len({r['seed'] for r in rows})} seeds, {sysd['n_grains']} grains ({sysd['law']}, width "
        f"{sysd['width']} d); both protocols make their own packing from the same seed. Paired differences "
        "candidate - reference with a packing-to-packing 95 % t-interval; KS: two-sample Kolmogorov-Smirnov "
        "test of the pooled P(f/fbar).",
        "",
        f"| p [{sysd['unit_name']}] | quantity | reference (mean ± CI) | candidate (mean ± CI) | difference (± CI) |",
        "|---|---|---|---|---|",
    ]
    for p in sorted({r["p"] for r in rows}):
        for k in QUANTITIES:
            a = {r["seed"]: r[k] for r in rows if r["protocol"] == ref and r["p"] == p}
            b = {r["seed"]: r[k] for r in rows if r["protocol"] == cand and r["p"] == p}
            common = sorted(set(a) & set(b))
            if not common:
                continue
            (ma, ca), (mb, cb) = tinterval([a[s] for s in common]), tinterval([b[s] for s in common])
            md, cd = tinterval([b[s] - a[s] for s in common])
            out.append(f"| {p:g} | {k} | {ma:.4g} ± {ca:.2g} | {mb:.4g} ± {cb:.2g} | {md:+.3g} ± {cd:.2g} |")
        xa, xb = forces.get((ref, p)), forces.get((cand, p))
        if xa and xb:
            ks = stats.ks_2samp(np.concatenate(xa), np.concatenate(xb))
            out.append(
                f"| {p:g} | KS P(f/fbar) | n = {sum(map(len, xa))} | n = {sum(map(len, xb))} | "
                f"D = {ks.statistic:.4f}, p-value {ks.pvalue:.3g} |"
            )
    out += ["", "Cost (mean over seeds):", "", "| stage | reference | candidate |", "|---|---|---|"]
    per = {pr: {} for pr in (ref, cand)}
    for r in rows:
        per[r["protocol"]].setdefault(r["seed"], r)
    for key, label in (
        ("deposition_steps", "fall: MD steps"),
        ("deposition_seconds", "fall: seconds"),
        ("packing_iterations", "packing: FIRE iterations (release, press, unloading)"),
        ("packing_seconds", "packing: seconds in all"),
    ):
        vals = [np.mean([r[key] for r in per[pr].values()]) for pr in (ref, cand)]
        out.append(f"| {label} | {vals[0]:,.1f} | {vals[1]:,.1f} |")
    for p in sorted({r["p"] for r in rows}):
        vals = [np.mean([r["iterations"] for r in rows if r["protocol"] == pr and r["p"] == p]) for pr in (ref, cand)]
        out.append(f"| compaction at {p:g} {sysd['unit_name']}: FIRE iterations | {vals[0]:,.0f} | {vals[1]:,.0f} |")
    for pr in (ref, cand):
        out += low_load_ratio([r for r in rows if r["protocol"] == pr], pr, sysd)
    return "\n".join(out) + "\n"


def write(stem, rows, forces, args, sysd, command, save_forces=True):
    import pandas as pd

    write_atomic(stem.with_suffix(".csv"), pd.DataFrame(rows).to_csv(index=False))
    if save_forces:  # a merged summary reads the parts' forces, and writes none of its own
        np.savez(
            str(stem) + ".forces.npz",
            **{f"{pr}|{p:g}|{i}": x for (pr, p), xs in forces.items() for i, x in enumerate(xs)},
        )
    write_atomic(stem.with_suffix(".md"), summary(rows, forces, args, sysd, command))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--name", required=True, help="output stem: perf/protocol_{name}")
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2)
    ap.add_argument("--reference", default="", help="deposition overrides, key=value,...")
    ap.add_argument("--candidate", default="", help="deposition overrides, key=value,...")
    ap.add_argument("--pressures", default="1e-4,1e-3,1e-2,1", help="compaction pressures [units / GPa]")
    ap.add_argument("--seeds", default=None, help="comma-separated seeds (default: the system's ten)")
    ap.add_argument("--tag", default="", help="suffix of the output files (halves run side by side)")
    ap.add_argument("--merge", nargs="+", default=None, help="tags of runs to merge into the untagged summary")
    a = ap.parse_args()
    sysd = SYSTEMS[a.dim]
    stem = HERE / f"protocol_{a.name}"
    if a.merge:
        parts = [HERE / f"protocol_{a.name}{tag}" for tag in a.merge]
        a.reference, a.candidate, commands = part_protocols(parts, a)
        rows, forces = read_parts(parts)
        merge = f"python perf/validate_protocol.py --name {a.name} --merge " + " ".join(a.merge)
        command = "; ".join(commands) + "; then " + merge
        return write(stem, rows, forces, a, sysd, command, save_forces=False)
    stem = HERE / f"protocol_{a.name}{a.tag}"
    Es = reduced_modulus(1.0, 0.3)
    law = law_id(sysd["law"], a.dim)
    protocols = {
        "reference": {**sysd["dep"], **overrides(a.reference)},
        "candidate": {**sysd["dep"], **overrides(a.candidate)},
    }
    pressures = [float(p) for p in a.pressures.split(",")]
    seeds = [int(s) for s in a.seeds.split(",")] if a.seeds else list(sysd["seeds"])
    command = "python perf/validate_protocol.py " + " ".join(sys.argv[1:])
    rows, forces = [], {}
    cp = CompactionParams(log_every=0)
    for seed in seeds:
        for pr, dep in protocols.items():
            dep = dict(dep)
            undo = dep.pop("undo_dilation", False)
            t0 = time.perf_counter()
            pk = make_packing(
                PackingParams(
                    dim=a.dim,
                    n_grains=sysd["n_grains"],
                    width=sysd["width"],
                    polydispersity=sysd["polydispersity"],
                    law=sysd["law"],
                    Es=Es,
                    seed=seed,
                    **dep,
                )
            )
            d = pk.diagnostics
            info = {
                "deposition_steps": d["deposition_steps"],
                "packing_seconds": time.perf_counter() - t0,
                "deposition_seconds": d.get("deposition_wall_time", float("nan")),
                "packing_iterations": d["relax_iterations"] + d.get("unload_iterations_total", 0),
            }
            x0, lo0, hi0 = pk.positions, pk.box_lo, pk.box_hi
            if undo:
                x0, lo0, hi0 = undilate(x0, lo0, hi0, d.get("dilation", 0.0))
            for p in pressures:
                r = compact(x0, pk.radii, lo0, hi0, pressure=p * sysd["unit"], law=law, Es=Es, params=cp)
                m, xf = measure(r, a.dim)
                rows.append({"seed": seed, "protocol": pr, "p": p, **m, **info})
                forces.setdefault((pr, p), []).append(xf)
                print(
                    f"seed {seed} {pr} p {p:g}: "
                    + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in m.items()),
                    flush=True,
                )
        write(stem, rows, forces, a, sysd, command)


if __name__ == "__main__":
    main()
