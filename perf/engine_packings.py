"""Packings fed to the engine benchmarks (perf/benchmark_engine.py, perf/benchmark_compaction.py), cached as .npz.

Two kinds, both written in the LAMMPS driver's .npz format (positions (N,D), radii (N,),
box_lo (D,), box_hi (D,), k_normal, mass (N,)), so that the SAME file feeds both engines:

* ``compressed(dim, n)`` -- a compressed, disordered, jammed configuration for the step and
  neighbour-list timings.  The LAMMPS driver's ``make-packing --random`` sets the box and
  radii at a packing fraction a little above the paper's (2D: 0.85, disks with diameters
  U[0.9, 1.1] (+-10 %); 3D: 0.65, monodisperse spheres); the centres are placed in it by
  random sequential addition of grains shrunk to 0.6 of their radius (so no centre lies
  inside another grain, which the minimiser refuses), then a short
  mechtemp FIRE in the fixed box (2D ``linear2d``, 3D ``hertz3d``; at most ``FIRE_ITERS``
  iterations, or max|F|/f-bar < 1e-2) removes the huge random overlaps.  What is left is a
  jammed packing with small overlaps (mean ~1e-2 d) that vibrates gently under NVE.
* ``touching(dim, n)`` -- the ``compressed`` packing with every radius scaled by the same
  factor s < 1, the largest that leaves no grain-grain overlap: s = (1 - 1e-6) min_pairs
  r_ij / (R_i + R_j), and the walls moved out to touch the outermost grains (box =
  [min(x - sR), max(x + sR)] - / + 1e-6 d per axis).  A strain-free, force-free, disordered
  start below jamming (2D phi 0.80-0.82, 3D 0.53-0.60; listed in the tables), for the
  compaction timings at every size and in both dimensions: it costs seconds where a
  deposition of 1e5 grains would cost hours on this machine.  Masses follow the new radii
  (density 1).

Cache directory: ``$BENCH_CACHE`` or /tmp/bench_cache.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CACHE = Path(os.environ.get("BENCH_CACHE", "/tmp/bench_cache"))
LAMMPS_PY = os.environ.get("LAMMPS_PY", "/tmp/venv-lammps/bin/python")
DRIVER = HERE / "lammps" / "run_lammps_fire.py"
ES = 0.5494505494505495  # E_* / E for nu = 0.3 (mechtemp.core.units.reduced_modulus(1, 0.3))
K_LINEAR = 0.5 * np.pi * ES  # linear2d stiffness = LAMMPS hooke k_n
PHI = {2: 0.85, 3: 0.65}  # random-centre start, a little above the paper's 0.84 / 0.64
RADII = {2: (0.45, 0.55), 3: (0.5, 0.5)}
FIRE_ITERS = 3000
RSA_SHRINK = 0.6  # random start: centres by RSA of grains shrunk to 0.6 R (see compressed)


def run_driver(*args, timeout=None) -> dict:
    """Run the LAMMPS driver with the LAMMPS venv's python; return its JSON line."""
    cmd = [LAMMPS_PY, str(DRIVER), *map(str, args)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def load(path) -> dict:
    with np.load(path) as z:
        d = {k: np.asarray(z[k]) for k in z.files}
    d["k_normal"] = float(d["k_normal"])
    return d


def compressed(dim: int, n: int, seed: int = 1, log=print) -> Path:
    """Path of the cached compressed jammed packing (module doc); made if missing."""
    from mechtemp.dem.contact import HERTZ3D, LINEAR2D
    from mechtemp.dem.deposition import _rsa
    from mechtemp.dem.minimize import Problem, relax

    out = CACHE / f"compressed_{dim}d_{n}.npz"
    if out.exists():
        return out
    CACHE.mkdir(parents=True, exist_ok=True)
    raw = CACHE / f"random_{dim}d_{n}.npz"
    rmin, rmax = RADII[dim]
    t0 = time.perf_counter()
    run_driver(
        "make-packing",
        "--dim",
        dim,
        "--n",
        n,
        "--random",
        "--phi",
        PHI[dim],
        "--rmin",
        rmin,
        "--rmax",
        rmax,
        "--k",
        K_LINEAR,
        "--seed",
        seed,
        "-o",
        raw,
    )
    d = load(raw)
    # The driver's uniform random centres include near-coincident pairs (one centre inside
    # the other grain), which relax() refuses since the stability work (ab8c2be).  Redraw
    # them in the same box by random sequential addition of grains shrunk to RSA_SHRINK of
    # their radii: at full size every pair is then at r >= RSA_SHRINK (R_i + R_j) > max R.
    rng = np.random.default_rng(seed)
    tries = 200 * n + 1000
    pos, placed = _rsa(RSA_SHRINK * d["radii"], d["box_lo"], d["box_hi"], rng.random((tries, dim)), tries)
    if placed < n:
        raise RuntimeError(f"RSA placed only {placed} of {n} shrunken grains")
    d["positions"] = pos
    law = LINEAR2D if dim == 2 else HERTZ3D
    walls = np.ravel(np.stack([d["box_lo"], d["box_hi"]], axis=1))
    prob = Problem(ref=d["positions"], rad=d["radii"], wall_ref=walls, law=law, Es=ES, pressure=None, mass=d["mass"])
    res = relax(prob, tol_force=1e-2, tol_stress=1.0, max_iter=FIRE_ITERS, log_every=0, history_every=500)
    x = prob.ref + res.state.q[: n * dim].reshape(n, dim)
    lo, hi = d["box_lo"], d["box_hi"]
    x = np.clip(x, lo + 1e-9, hi - 1e-9)  # centres inside the walls (the driver checks)
    # 3D: LAMMPS hooke k chosen as the Hertz stiffness 2 E_* sqrt(R_* delta) at the mean overlap
    from mechtemp.dem.contact_lists import contact_list

    _, _, _, ov, _ = contact_list(x, d["radii"], law, ES)
    k = K_LINEAR if dim == 2 else float(2.0 * ES * np.sqrt(0.25 * ov.mean()))
    np.savez(
        out,
        positions=x,
        radii=d["radii"],
        box_lo=lo,
        box_hi=hi,
        k_normal=np.float64(k),
        mass=d["mass"],
        phi_start=PHI[dim],
        fire_iterations=res.iterations,
        fire_residual=res.evaluation.residual,
        n_contacts=len(ov),
        mean_overlap=ov.mean(),
        max_overlap=ov.max(),
    )
    log(
        f"  compressed {dim}D N={n}: FIRE {res.iterations} its, residual {res.evaluation.residual:.2e},"
        f" {len(ov)} contacts, mean overlap {ov.mean():.2e}, {time.perf_counter() - t0:.0f} s"
    )
    return out


def touching(dim: int, n: int, log=print) -> Path:
    """Path of the cached strain-free start made by shrinking ``compressed(dim, n)`` (module doc)."""
    out = CACHE / f"touching_{dim}d_{n}.npz"
    if out.exists():
        return out
    from mechtemp.dem.neighbours import build_verlet

    d = load(compressed(dim, n, log=log))
    x, R = d["positions"], d["radii"]
    off, nb = build_verlet(x, R, 0.0)
    i = np.repeat(np.arange(n), np.diff(off))
    ratio = np.linalg.norm(x[nb] - x[i], axis=1) / (R[i] + R[nb])
    s = (1.0 - 1e-6) * (float(ratio.min()) if len(ratio) else 1.0)
    rad = s * R
    lo = (x - rad[:, None]).min(axis=0) - 1e-6
    hi = (x + rad[:, None]).max(axis=0) + 1e-6
    vol = np.pi * rad**2 if dim == 2 else 4.0 / 3.0 * np.pi * rad**3
    phi = float(vol.sum() / np.prod(hi - lo))
    tmp = out.with_suffix(".tmp.npz")
    np.savez(
        tmp,
        positions=x,
        radii=rad,
        box_lo=lo,
        box_hi=hi,
        k_normal=np.float64(d["k_normal"]),
        mass=vol,
        shrink=s,
        packing_fraction=phi,
    )
    os.replace(tmp, out)
    log(f"  touching {dim}D N={n}: radii x {s:.6f}, phi {phi:.4f}")
    return out


if __name__ == "__main__":  # make the cache: python engine_packings.py 2d|3d|touching2d|touching3d 1000 10000
    import numba

    numba.set_num_threads(1)
    kind, *ns = sys.argv[1:]
    for n in map(int, ns):
        if kind.startswith("touching"):
            touching(int(kind[-2]), n)
        else:
            compressed(int(kind[0]), n)
