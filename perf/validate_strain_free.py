"""Validation of the quasi-static strain-free packing against the dynamic (old) one.

Both strain-free packings are made from the same seed (paired comparison): the dynamic route is
the deposit released with the top open (``strain_free: dynamic``, with the deposition settings
it had), the quasi-static route presses that same released deposit at ``jam_pressure`` and
unloads it by decades (``strain_free: quasistatic``, the 2D default; src/mechtemp/dem/deposition.py).
Each packing is then
compacted at the same pressures from each strain-free start, as the workflow does, and the
measured Z (rattlers removed), phi, fbar/p and kappa_MLE are compared: per packing, as paired
differences with a packing-to-packing 95 % t-interval, and P(f/fbar) pooled over packings
(two-sample Kolmogorov-Smirnov).

    .venv/bin/python perf/validate_strain_free.py --dim 2            # 10 x 1,000 disks
    .venv/bin/python perf/validate_strain_free.py --dim 3            # 5 x 1,000 spheres

Writes perf/strain_free_validation_{2d,3d}.csv (one row per packing x route x pressure) and
.md (the summary tables), atomically, after every packing.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from mechtemp.analysis.fit import fit_mle
from mechtemp.core.units import reduced_modulus
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.contact import law_id
from mechtemp.dem.deposition import PackingParams, make_packing, quasistatic_strain_free
from mechtemp.measure import box_volume, coordination_summary, grain_volumes, normalised_forces

HERE = Path(__file__).resolve().parent
SYSTEMS = {  # one ~1,000-grain container per dimension, the paper's laws and spreads
    2: dict(
        law="paper2d",
        polydispersity=0.1,
        n_grains=1000,
        width=(30.0,),
        unit=5e-3,
        unit_name="units",
        seeds=range(7001, 7011),
        dep={"ke_tol": 1e-6, "unload_tol": 1e-4},
        new_dep={},
    ),  # as measured
    3: dict(
        law="paper3d",
        polydispersity=0.0,
        n_grains=1000,
        width=(9.0, 9.0),
        unit=1 / 200.0,
        unit_name="GPa",
        seeds=range(8001, 8006),
        dep={"ke_tol": 1e-4, "max_time": 3e4, "phi_start": 0.2},
        new_dep={},
    ),
}
OLD_PRESSURES = [1e-3, 1e-2]  # both routes (paper units)
NEW_ONLY = [1e-4, 1.0]  # quasi-static route only (the old one costs 0.5 M its at 1e-4)


def measure(r, dim):
    c = coordination_summary(
        r.positions, r.radii, r.box_lo, r.box_hi, r.contacts["i"], r.contacts["j"], wall_grain=r.wall_contacts["grain"]
    )
    f = r.contacts["force"]
    x = normalised_forces(f)
    return {
        "Z": c["Z"],
        "Z_raw": c["Z_raw"],
        "rattler_fraction": c["rattler_fraction"],
        "phi": float(grain_volumes(r.radii, dim).sum() / box_volume(r.box_lo, r.box_hi)),
        "fbar_over_p": float(f.mean() / r.pressure),
        "kappa_mle": fit_mle(x, dim).kappa,
        "iterations": int(r.record["iterations"]),
        "converged": bool(r.record["converged"]),
        "seconds": float(r.record["wall_time"]),
    }, x


def tinterval(a):
    from scipy import stats

    a = np.asarray(a, float)
    if len(a) < 2:
        return float(a.mean()), float("nan")
    return float(a.mean()), float(stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / np.sqrt(len(a)))


def write_atomic(path: Path, text: str):
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def summary(rows, forces, dim, sysd, command):
    from scipy import stats

    out = [
        f"# Strain-free packing: quasi-static vs dynamic route ({dim}D)",
        "",
        f"Command: `{command}`",
        "",
        f"{len({r['seed'] for r in rows})} packings of {sysd['n_grains']} grains ({sysd['law']}, "
        f"width {sysd['width']} d), each compacted from both strain-free starts made from the same deposit. "
        "Paired differences quasi-static - dynamic with a packing-to-packing 95 % t-interval; KS: two-sample "
        "Kolmogorov-Smirnov test of the pooled P(f/fbar).",
        "",
    ]
    keys = ["Z", "phi", "fbar_over_p", "kappa_mle", "rattler_fraction", "iterations"]
    out += [
        "| p ["
        + sysd["unit_name"]
        + "] | quantity | dynamic (mean ± CI) | quasi-static (mean ± CI) | difference (± CI) |",
        "|---|---|---|---|---|",
    ]
    for p in OLD_PRESSURES:
        for k in keys:
            a = {r["seed"]: r[k] for r in rows if r["route"] == "dynamic" and r["p"] == p}
            b = {r["seed"]: r[k] for r in rows if r["route"] == "quasistatic" and r["p"] == p}
            common = sorted(set(a) & set(b))
            if not common:
                continue
            ma, ca = tinterval([a[s] for s in common])
            mb, cb = tinterval([b[s] for s in common])
            md, cd = tinterval([b[s] - a[s] for s in common])
            out.append(f"| {p:g} | {k} | {ma:.4g} ± {ca:.2g} | {mb:.4g} ± {cb:.2g} | {md:+.3g} ± {cd:.2g} |")
        xa = np.concatenate(forces.get(("dynamic", p), [np.zeros(0)]))
        xb = np.concatenate(forces.get(("quasistatic", p), [np.zeros(0)]))
        if len(xa) and len(xb):
            ks = stats.ks_2samp(xa, xb)
            out.append(
                f"| {p:g} | KS P(f/fbar) | n = {len(xa)} | n = {len(xb)} | "
                f"D = {ks.statistic:.4f}, p-value {ks.pvalue:.3g} |"
            )
    out += ["", "Cost (FIRE iterations, mean over packings):", "", "| route | stage | iterations |", "|---|---|---|"]
    for route in ("dynamic", "quasistatic"):
        for p in sorted({r["p"] for r in rows if r["route"] == route}):
            its = [r["iterations"] for r in rows if r["route"] == route and r["p"] == p]
            out.append(f"| {route} | compaction at {p:g} {sysd['unit_name']} | {np.mean(its):,.0f} |")
    prep = [
        r["unload_iterations_total"] for r in rows if r["route"] == "quasistatic" and "unload_iterations_total" in r
    ]
    if prep:
        out.append(f"| quasistatic | packing: press + unloading (once per packing) | {np.mean(prep):,.0f} |")
    out += low_load_ratio([r for r in rows if r["route"] == "quasistatic"], "quasi-static route", sysd)
    return "\n".join(out) + "\n"


def low_load_ratio(rows, label, sysd):
    """Summary line: FIRE iterations at 1e-4 over those at 1 unit (GPa), same packing (seed)."""
    one = {r["seed"]: r["iterations"] for r in rows if r["p"] == 1.0}
    low = {r["seed"]: r["iterations"] for r in rows if r["p"] == 1e-4}
    ratio = [low[s] / one[s] for s in sorted(set(one) & set(low))]
    if not ratio:
        return []
    return [
        f"\n{label}: iterations at 1e-4 over 1 {sysd['unit_name']}, same packing: "
        f"mean {np.mean(ratio):.2f}, max {np.max(ratio):.2f}"
    ]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dim", type=int, choices=(2, 3), required=True)
    ap.add_argument("--n-packings", type=int, default=None)
    ap.add_argument("--seeds", type=str, default=None, help="comma-separated subset of the seeds")
    ap.add_argument("--tag", type=str, default="", help="suffix of the output files")
    ap.add_argument("--merge", nargs="+", default=None, help="tags of runs to merge into the untagged summary")
    a = ap.parse_args()
    if a.merge:
        return merge(a)
    sysd = SYSTEMS[a.dim]
    Es = reduced_modulus(1.0, 0.3)
    law = law_id(sysd["law"], a.dim)
    seeds = [int(x) for x in a.seeds.split(",")] if a.seeds else list(sysd["seeds"])[: a.n_packings]
    stem = HERE / f"strain_free_validation_{a.dim}d{a.tag}"
    rows, forces = [], {}
    command = "python perf/validate_strain_free.py " + " ".join(sys.argv[1:])
    cp = CompactionParams(log_every=0)
    for seed in seeds:
        t0 = time.perf_counter()
        common = dict(
            dim=a.dim,
            n_grains=sysd["n_grains"],
            width=sysd["width"],
            polydispersity=sysd["polydispersity"],
            law=sysd["law"],
            Es=Es,
            seed=seed,
        )
        prm = PackingParams(**common, strain_free="dynamic", **sysd["dep"])
        try:
            old = make_packing(prm)
        except RuntimeError as exc:  # e.g. a deposit that does not come to rest: say so, go on
            print(f"seed {seed}: no packing ({exc})", flush=True)
            rows.append({"seed": seed, "route": "none", "p": float("nan"), "error": str(exc)})
            continue
        if sysd["new_dep"]:  # the quasi-static route's own deposition settings: deposit again
            new = make_packing(PackingParams(**common, strain_free="quasistatic", **{**sysd["dep"], **sysd["new_dep"]}))
            x, lo, hi, qd = new.positions, new.box_lo, new.box_hi, new.diagnostics
        else:  # same deposit: press and unload the old route's released packing
            x, lo, hi, qd = quasistatic_strain_free(
                old.positions, old.radii, old.box_lo, old.box_hi, law=law, Es=Es, prm=prm
            )
        starts = {"dynamic": (old.positions, old.box_lo, old.box_hi), "quasistatic": (x, lo, hi)}
        for route, (xs, los, his) in starts.items():
            for p in OLD_PRESSURES + (NEW_ONLY if route == "quasistatic" else []):
                r = compact(xs, old.radii, los, his, pressure=p * sysd["unit"], law=law, Es=Es, params=cp)
                m, xf = measure(r, a.dim)
                row = {"seed": seed, "route": route, "p": p, **m}
                if route == "quasistatic":
                    row["unload_iterations_total"] = qd["unload_iterations_total"]
                    row["dilation"] = qd["dilation"]
                rows.append(row)
                forces.setdefault((route, p), []).append(xf)
                print(
                    f"seed {seed} {route:11s} p {p:g}: "
                    + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in m.items()),
                    flush=True,
                )
        print(f"seed {seed}: {time.perf_counter() - t0:.0f} s", flush=True)
        import pandas as pd

        csv = pd.DataFrame(rows).to_csv(index=False)
        write_atomic(stem.with_suffix(".csv"), csv)
        np.savez(
            str(stem) + ".forces.npz",
            **{f"{route}|{p:g}|{i}": x for (route, p), xs in forces.items() for i, x in enumerate(xs)},
        )
        write_atomic(stem.with_suffix(".md"), summary(rows, forces, a.dim, sysd, command))


def read_parts(stems):
    """Rows (list of dicts) and normalised forces {(route or protocol, p): [arrays]} of the parts
    ``stem.csv`` / ``stem.forces.npz`` written side by side."""
    import pandas as pd

    frames, forces = [], {}
    for stem in stems:
        frames.append(pd.read_csv(stem.with_suffix(".csv")))
        with np.load(str(stem) + ".forces.npz") as z:
            for k in z.files:
                label, p, _ = k.split("|")
                forces.setdefault((label, float(p)), []).append(z[k])
    return pd.concat(frames).to_dict("records"), forces


def merge(a):
    """One summary of several tagged runs (seed subsets run side by side)."""
    import pandas as pd

    sysd = SYSTEMS[a.dim]
    rows, forces = read_parts([HERE / f"strain_free_validation_{a.dim}d{tag}" for tag in a.merge])
    stem = HERE / f"strain_free_validation_{a.dim}d"
    write_atomic(stem.with_suffix(".csv"), pd.DataFrame(rows).to_csv(index=False))
    command = (
        f"python perf/validate_strain_free.py --dim {a.dim} --seeds ... --tag ... (x{len(a.merge)}, side by side); "
        f"then --merge {' '.join(a.merge)}"
    )
    write_atomic(stem.with_suffix(".md"), summary(rows, forces, a.dim, sysd, command))


if __name__ == "__main__":
    main()
