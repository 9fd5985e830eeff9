"""Variants of the 2D packing's press and unloading, as whole routes over many deposits.

The press at ``jam_pressure`` and the unloading by decades (mechtemp.dem.deposition.
quasistatic_strain_free) are most of a paper2d packing's time, and a stage's FIRE iteration count
varies several-fold between deposits.  This probe makes each deposit once (the fall and the
open-top release of mechtemp.dem.deposition.make_packing, top cut included) and then runs the
whole press and unloading from it in several ways, each stage to the route's own criterion (max
per-grain imbalance / f-bar and wall-stress error below ``unload_tol``):

- ``engine``: the engine's route (every wall force-controlled at the stage's stress).
- ``lid``: the side walls and the floor held where the release left them, only the lid
  force-controlled (a uniaxial press, as a lid lowered into the paper's fixed container would
  be): is the slow part the box's own sideways motion (the side walls move ~0.1 d at paper size)?
- ``drag=G``: the engine's FIRE with a viscous drag on every coordinate, v <- v exp(-G dt) after
  each step: FIRE sits at alpha ~ 0 for most of a stage, i.e. nearly undamped dynamics whose
  energy leaves only at the rare global resets; does a drag shorten the slow stages?

The cost is compared as FIRE iterations (paired by deposit: the geometric mean of the ratio to
``engine`` and its 95 % t-interval in log space), not seconds.

    NUMBA_NUM_THREADS=1 .venv/bin/python perf/probe_press_variants.py \
        --variants engine,lid,drag=1e-3,drag=3e-3 --seeds 7001-7010
    NUMBA_NUM_THREADS=1 .venv/bin/python perf/probe_press_variants.py --scene-packing w148 \
        --variants engine,drag=1e-3 --out perf/probe_press_variants_w148

The second runs the paper2d scene's packing of that name (config/config.yaml) instead of
1,000-disk deposits.  Writes {out}.csv and {out}.md (atomically).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from validate_strain_free import tinterval, write_atomic  # noqa: E402

import mechtemp.dem.minimize as minimize  # noqa: E402
from mechtemp.config import load_config, scene_packing  # noqa: E402
from mechtemp.core.provenance import code_version  # noqa: E402
from mechtemp.dem import fire_kernels as fk  # noqa: E402
from mechtemp.dem.contact import law_id  # noqa: E402
from mechtemp.dem.deposition import PackingParams, make_packing, quasistatic_strain_free, unload_stages  # noqa: E402
from mechtemp.dem.minimize import FireParams, Minimiser, Problem  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def drag_chunk(gamma: float):
    """:func:`mechtemp.dem.fire_kernels.run_chunk` with v <- v exp(-gamma dt) after every step."""

    @njit
    def run_chunk(s, diag, P, tol, model, nl, work, n_iter, kbits):
        status = 0
        for _ in range(n_iter):
            if fk.has_converged(diag, tol):
                status = 1
                break
            if s.n_neg > P.n_neg_max:
                status = 3
                break
            s, moved2 = fk.fire_step(s, work.force, model, nl.at_build, P)
            damp = np.exp(-gamma * s.dt)
            for i in range(s.v.shape[0]):
                s.v[i] *= damp
            if 4.0 * moved2 > nl.skin * nl.skin:
                status = 2
                break
            stiff = s.it % fk.STIFFNESS_EVERY == 0
            diag = fk.evaluate(s.q, model, nl, work, diag, (2 if stiff else 0) | kbits)
            if stiff:
                s = fk.StepState(s.q, s.v, s.dt, s.alpha, diag.omega_max, s.n_pos, s.n_neg, s.it)
            if not (np.isfinite(diag.max_force) and np.isfinite(diag.stress_error)):
                status = 4
                break
        return s, diag, status

    return run_chunk


@contextlib.contextmanager
def fire_loop(chunk):
    """The minimiser's compiled loop replaced by ``chunk`` inside the block."""
    old = minimize.run_chunk
    minimize.run_chunk = chunk
    try:
        yield
    finally:
        minimize.run_chunk = old


def lid_route(x, rad, lo, hi, *, law, prm, max_iter=3_000_000):
    """The press and unloading with the side walls and the floor fixed; FIRE iterations per stage."""
    dim = x.shape[1]
    lid = 2 * dim - 1
    tol = prm.unload_tol
    its = []
    for p in unload_stages(prm.jam_pressure, prm.unload_pressure):
        prob = Problem(ref=x, rad=rad, wall_ref=np.ravel(np.stack([lo, hi], axis=1)), law=law, Es=prm.Es, pressure=p)
        m = Minimiser(prob, FireParams())
        held = m.nd + np.arange(2 * dim - 1)
        m.inv_m[held] = 0.0  # infinite mass: these walls never move (the model holds these arrays)
        m.sqrt_inv_m[held] = 0.0
        s, _ = m.init()
        while True:
            d = m.diag
            grains = d.force_scale > 0 and d.max_force < tol * d.force_scale
            lid_err = abs(m.ff.wall_load[lid] / m.wall_area[lid] - p) / p
            if grains and lid_err < tol:
                break
            if s.it > max_iter:
                raise RuntimeError(f"lid route: the stage at {p:g} E did not converge in {max_iter} iterations")
            # the grains balanced but not the lid: step on; else run until the grains balance
            s, _, _ = m.run(s, 200, tol_force=0.0) if grains else m.run(s, 20_000, tol_force=tol, tol_stress=1e30)
        x = prob.ref + s.q[: m.nd].reshape(-1, dim)
        w = prob.wall_ref + s.q[m.nd :]
        lo, hi = w[0::2].copy(), w[1::2].copy()
        its.append(int(s.it))
    return its


def run_variant(name, pk, prm):
    """FIRE iterations per stage of variant ``name`` from the released deposit ``pk``."""
    law = law_id(prm.law, prm.dim)
    args = (pk.positions, pk.radii, pk.box_lo, pk.box_hi)
    if name == "lid":
        return lid_route(*args, law=law, prm=prm)
    if name == "engine":
        return quasistatic_strain_free(*args, law=law, Es=prm.Es, prm=prm)[3]["unload_iterations"]
    if name.startswith("drag="):
        with fire_loop(drag_chunk(float(name.partition("=")[2]))):
            return quasistatic_strain_free(*args, law=law, Es=prm.Es, prm=prm)[3]["unload_iterations"]
    raise SystemExit(f"unknown variant {name!r} (engine, lid, drag=G)")


def seed_list(text: str) -> list[int]:
    """'7001-7010' or '7001,7003' -> seeds."""
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def summary(table: pd.DataFrame, variants: list[str]) -> pd.DataFrame:
    """Per variant: mean, median and geometric mean of the route's iterations, and the paired
    ratio to ``engine`` (geometric mean, 95 % t-interval of the mean log ratio)."""
    wide = table.pivot(index="seed", columns="variant", values="iterations")
    rows = []
    for v in variants:
        row = {
            "variant": v,
            "deposits": int(wide[v].count()),
            "mean": float(wide[v].mean()),
            "median": float(wide[v].median()),
            "geometric_mean": float(np.exp(np.log(wide[v]).mean())),
        }
        if "engine" in wide and v != "engine":
            lr = np.log(wide[v] / wide["engine"]).to_numpy()
            m, half = tinterval(lr)
            row.update(
                ratio_to_engine=float(np.exp(m)), ratio_lo=float(np.exp(m - half)), ratio_hi=float(np.exp(m + half))
            )
        rows.append(row)
    return pd.DataFrame(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", default="engine,lid,drag=1e-3,drag=3e-3")
    ap.add_argument("--seeds", default="7001-7010", help="1,000-disk deposits (ignored with --scene-packing)")
    ap.add_argument("--n-grains", type=int, default=1000)
    ap.add_argument("--width", type=float, default=30.0, help="[d]")
    ap.add_argument("--scene-packing", default=None, help="a packing of scenes.paper2d instead (e.g. w148)")
    ap.add_argument("--out", default=str(HERE / "probe_press_variants"))
    args = ap.parse_args(argv)
    variants = args.variants.split(",")
    if args.scene_packing:
        cfg = load_config(ROOT / "config" / "config.yaml")
        base = PackingParams.from_config(scene_packing(cfg, "paper2d", args.scene_packing))
        cases = [base]
    else:
        base = PackingParams(dim=2, n_grains=args.n_grains, width=(args.width,), law="paper2d", top_cut=3.0)
        cases = [replace(base, seed=s) for s in seed_list(args.seeds)]
    rows = []
    for prm in cases:
        t = time.perf_counter()
        pk = make_packing(replace(prm, strain_free="dynamic"))  # the fall and the release: the route's start
        print(f"seed {prm.seed}: deposit in {time.perf_counter() - t:.1f} s", flush=True)
        for v in variants:
            t = time.perf_counter()
            its = run_variant(v, pk, prm)
            rows.append(
                {
                    "n_grains": prm.n_grains,
                    "seed": prm.seed,
                    "variant": v,
                    "stages": " + ".join(map(str, its)),
                    "iterations": sum(its),
                    "seconds": round(time.perf_counter() - t, 1),
                }
            )
            print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    summ = summary(table, variants)
    git = code_version()
    made = f"at {git['commit'][:7]}" + (" (dirty)" if git["dirty"] else "")
    cmd = "python perf/probe_press_variants.py " + " ".join(sys.argv[1:] if argv is None else argv)
    md = [
        "# The 2D packing's press and unloading: variants on the same deposits",
        "",
        f"`{cmd}`, {made}; FIRE iterations of the press at {base.jam_pressure:g} E and the unloading to "
        f"{base.unload_pressure:g} E, each stage to {base.unload_tol:g}.",
        "",
        summ.to_markdown(index=False, floatfmt=".4g"),
        "",
        table.to_markdown(index=False),
        "",
    ]
    write_atomic(Path(args.out + ".csv"), table.to_csv(index=False))
    write_atomic(Path(args.out + ".md"), "\n".join(md))


if __name__ == "__main__":
    main()
