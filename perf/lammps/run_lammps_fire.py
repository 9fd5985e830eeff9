#!/usr/bin/env python3
"""LAMMPS reference runs for the DEM-engine performance benchmark.

Frictionless, normal-only grains in a fixed box whose faces are walls, in 2D (disks) or
3D (spheres).  Contact law (``--law``): ``hooke`` (default), F = k_normal * overlap, or
``hertz``, F = k_normal * sqrt(R_eff * overlap) * overlap (k_normal = 4/3 E_*, R_eff =
R_i R_j / (R_i + R_j), a wall counting as a grain of infinite radius: R_eff = R_i), with
overlap = R_i + R_j - r (grain-grain) or R_i - d (grain to a planar wall at distance d).
Run it with the python of the LAMMPS venv made by
install_lammps_env.sh (default /tmp/venv-lammps); it preloads the venv's libmpi, so no
LD_LIBRARY_PATH is needed (it re-executes itself with it set if the preload fails).

Sub-commands (each prints ONE JSON line on stdout, LAMMPS's own output goes to a log):

  make-packing  write a jittered-lattice test packing (.npz) in the engine's format
  steps         plain NVE (velocity Verlet) for --nsteps steps, grain-steps/s (setup excluded)
  fire          fixed-box FIRE minimisation (min_style fire, etol 0, --ftol on max |f_i|)
  neigh         cost of one neighbour-list rebuild (grains frozen, rebuild forced every step)
  check         LAMMPS forces (pair + walls) vs an independent numpy k*overlap reference
  selftest      two-grain and grain-wall analytic force checks, 2D and 3D, all settings

Input .npz: positions (N,D), radii (N,), box_lo (D,), box_hi (D,), k_normal (scalar),
mass (N,).  Reduced units (LAMMPS `units lj` performs no conversion for these styles).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import re
import sys
import tempfile
import time

import numpy as np

VENV_DEFAULT = os.environ.get("LAMMPS_VENV", "/tmp/venv-lammps")
AXES = "xyz"


def _g(x):
    """Exact, numpy-2-safe text for a float in a LAMMPS command."""
    return repr(float(x))


# --------------------------------------------------------------------------- loading
def _import_lammps():
    """Import the lammps module, making the wheel's libmpi.so.12 findable."""
    libdir = os.path.join(sys.prefix, "lib")
    for name in ("libmpi.so.12", "libmpi.so"):
        p = os.path.join(libdir, name)
        if os.path.exists(p):
            try:
                ctypes.CDLL(p, mode=ctypes.RTLD_GLOBAL)
                break
            except OSError:
                pass
    try:
        import lammps  # noqa: F401

        lammps.lammps  # noqa: B018
        return lammps
    except (ImportError, OSError):
        if os.environ.get("_RUN_LAMMPS_REEXEC"):
            raise
        env = dict(os.environ, _RUN_LAMMPS_REEXEC="1")
        env["LD_LIBRARY_PATH"] = libdir + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
        os.execve(sys.executable, [sys.executable] + sys.argv, env)


# --------------------------------------------------------------------------- packings
def _grid(n, spacing, max_aspect=1.5):
    """Cell counts (one per axis) with the fewest cells >= n and box aspect <= max_aspect."""
    dim = len(spacing)
    vol = n * np.prod(spacing)
    side = vol ** (1.0 / dim)
    base = [max(1, int(round(side / s))) for s in spacing]
    best = None
    rng_ = range(-3, 4)
    for offs in np.stack(np.meshgrid(*[rng_] * dim, indexing="ij"), -1).reshape(-1, dim):
        c = [max(1, b + int(o)) for b, o in zip(base, offs)]
        if int(np.prod(c)) < n:
            continue
        L = [ci * si for ci, si in zip(c, spacing)]
        if max(L) / min(L) > max_aspect:
            continue
        key = (int(np.prod(c)), max(L) / min(L))
        if best is None or key < best[0]:
            best = (key, c)
    if best is None:
        raise ValueError("no lattice found")
    return best[1]


def make_packing(dim, n, phi, rmin, rmax, jitter, k, density, seed, random_centres=False):
    """Jittered triangular (2D) / fcc (3D) lattice, random vacancies, scaled to phi.

    Radii uniform in [rmin, rmax]; mass = density * area (2D) or volume (3D).
    jitter: uniform displacement in [-jitter, jitter] * mean diameter per coordinate.
    random_centres: put the centres uniformly at random in the same box instead (an amorphous
    start with large overlaps; FIRE then finds a jammed packing if phi is above jamming).
    """
    rng = np.random.default_rng(seed)
    if dim == 2:
        # unit nearest-neighbour distance; rows 0.866 apart
        nx, ny = _grid(n, (1.0, math.sqrt(3) / 2))
        j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
        sites = np.stack([i + 0.5 * (j % 2), j * math.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    elif dim == 3:
        m = _grid(int(math.ceil(n / 4)), (1.0, 1.0, 1.0))
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        cells = np.stack(np.meshgrid(*[np.arange(c) for c in m], indexing="ij"), -1).reshape(-1, 3)
        sites = (cells[:, None, :] + basis[None]).reshape(-1, 3) * math.sqrt(2)  # nn distance 1
    else:
        raise ValueError("dim must be 2 or 3")
    keep = np.sort(rng.choice(len(sites), size=n, replace=False))
    sites = sites[keep]
    radii = rng.uniform(rmin, rmax, size=n)
    if random_centres:  # same box, centres uniform at random (large overlaps, amorphous)
        lo = sites.min(0) - 0.5
        hi = sites.max(0) + 0.5
        sites = lo + rng.uniform(size=sites.shape) * (hi - lo)
    vol = np.pi * radii**2 if dim == 2 else 4.0 / 3.0 * np.pi * radii**3
    lo = sites.min(0) - 0.5
    hi = sites.max(0) + 0.5
    s = (vol.sum() / (phi * np.prod(hi - lo))) ** (1.0 / dim)
    pos = (sites - lo) * s
    box_lo = np.zeros(dim)
    box_hi = (hi - lo) * s
    dmean = rmin + rmax
    pos += rng.uniform(-jitter, jitter, size=pos.shape) * dmean
    pos = np.clip(pos, box_lo + 0.5 * radii[:, None], box_hi - 0.5 * radii[:, None])
    return dict(positions=pos, radii=radii, box_lo=box_lo, box_hi=box_hi, k_normal=np.float64(k), mass=density * vol)


def load_packing(path):
    z = np.load(path)
    d = {
        key: np.asarray(z[key], dtype=np.float64)
        for key in ("positions", "radii", "box_lo", "box_hi", "k_normal", "mass")
    }
    d["k_normal"] = float(d["k_normal"])
    n, dim = d["positions"].shape
    assert dim in (2, 3), "positions must be (N,2) or (N,3)"
    assert d["radii"].shape == (n,) and d["mass"].shape == (n,)
    assert d["box_lo"].shape == (dim,) and d["box_hi"].shape == (dim,)
    if np.any(d["positions"] < d["box_lo"]) or np.any(d["positions"] > d["box_hi"]):
        raise SystemExit("some grain centres lie outside [box_lo, box_hi]")
    return d


# --------------------------------------------------------------------------- reference forces
def _pairs(pos, radii, chunk=2048):
    """All overlapping pairs i<j (brute force, chunked); returns i, j, rij vector, r."""
    n = len(pos)
    out_i, out_j = [], []
    rmax = radii.max()
    for a in range(0, n, chunk):
        d = pos[a : a + chunk, None, :] - pos[None, :, :]
        r2 = np.einsum("ijk,ijk->ij", d, d)
        cut = (radii[a : a + chunk, None] + radii[None, :]) ** 2
        ii, jj = np.nonzero((r2 < cut) & (r2 < (2 * rmax) ** 2))
        ii = ii + a
        m = ii < jj
        out_i.append(ii[m])
        out_j.append(jj[m])
    i = np.concatenate(out_i)
    j = np.concatenate(out_j)
    rij = pos[i] - pos[j]
    return i, j, rij, np.linalg.norm(rij, axis=1)


def _law_factor(law, ov, reff):
    """Force per unit k_normal of a contact with overlap ``ov``: ov (hooke) or sqrt(R_eff ov) ov."""
    return ov if law == "hooke" else np.sqrt(reff * ov) * ov


def reference_forces(d, walls=True, law="hooke"):
    pos, radii, k = d["positions"], d["radii"], d["k_normal"]
    f = np.zeros_like(pos)
    i, j, rij, r = _pairs(pos, radii)
    ov = radii[i] + radii[j] - r
    reff = radii[i] * radii[j] / (radii[i] + radii[j])
    fij = (k * _law_factor(law, ov, reff) / r)[:, None] * rij  # on i, pointing away from j
    np.add.at(f, i, fij)
    np.add.at(f, j, -fij)
    stats = {
        "n_contacts": int(len(i)),
        "max_overlap": float(ov.max()) if len(ov) else 0.0,
        "mean_overlap": float(ov.mean()) if len(ov) else 0.0,
    }
    if walls:
        lo = pos - d["box_lo"]
        hi = d["box_hi"] - pos
        R = radii[:, None]
        f += k * _law_factor(law, np.clip(R - lo, 0, None), R)
        f -= k * _law_factor(law, np.clip(R - hi, 0, None), R)
        stats["n_wall_contacts"] = int((radii[:, None] > lo).sum() + (radii[:, None] > hi).sum())
    return f, stats


# --------------------------------------------------------------------------- LAMMPS setup
def normal_model(k, pair, law="hooke"):
    """Model strings.  granular: F_n = k_n*delta exactly (hooke) or k_n*sqrt(R_eff delta)*delta
    (hertz: LAMMPS's F = k_N a delta with a = sqrt(R_eff delta)), zero damping & tangential."""
    if law == "hertz":
        if pair != "granular":
            raise SystemExit("--law hertz needs --pair granular (gran/hooke is Hookean only)")
        m = f"hertz {_g(k)} 0.0 damping mass_velocity tangential linear_nohistory 0.0 0.0"
        return {"pair_style": "pair_style granular", "pair_coeff": f"pair_coeff * * {m}", "wall_model": f"granular {m}"}
    if pair == "granular":
        m = f"hooke {_g(k)} 0.0 damping mass_velocity tangential linear_nohistory 0.0 0.0"
        return {"pair_style": "pair_style granular", "pair_coeff": f"pair_coeff * * {m}", "wall_model": f"granular {m}"}
    if pair == "gran/hooke":
        # kn kt gamma_n gamma_t xmu dampflag
        m = f"{_g(k)} 0.0 0.0 0.0 0.0 0"
        # NB walls use the granular-model hooke: the classic `fix wall/gran hooke kn kt 0 ...`
        # (gamma_n = 0) gives NaN forces on first contact in LAMMPS 22 Jul 2025 (checked).
        w = f"hooke {_g(k)} 0.0 damping mass_velocity tangential linear_nohistory 0.0 0.0"
        return {
            "pair_style": f"pair_style gran/hooke {m}",
            "pair_coeff": "pair_coeff * *",
            "wall_model": f"granular {w}",
        }
    raise ValueError(pair)


class Sim:
    def __init__(self, d, args, walls="gran", pair=None):
        lammps = _import_lammps()
        self.d = d
        self.n, self.dim = d["positions"].shape
        self.args = args
        self.pair = pair or args.pair
        self.walls = walls
        threads = int(getattr(args, "threads", 1) or 1)
        os.environ["OMP_NUM_THREADS"] = str(threads)
        self.logdir = tempfile.mkdtemp(prefix="lammps_bench_")
        self.logfile = os.path.join(self.logdir, "log.lammps")
        cmdargs = ["-log", self.logfile, "-screen", "none", "-nocite"]
        self.suffix = None
        if threads > 1 or getattr(args, "omp", False):
            cmdargs += ["-sf", "omp", "-pk", "omp", str(threads)]
            self.suffix = "omp"
        self.lmp = lammps.lammps(cmdargs=cmdargs)
        self.version = self.lmp.version()
        self.commands = []
        self.threads = threads
        self._setup()

    def cmd(self, c):
        self.commands.append(c)
        self.lmp.command(c)

    def _setup(self):
        d, dim, n = self.d, self.dim, self.n
        lo, hi = d["box_lo"], d["box_hi"]
        pad = float(d["radii"].max())  # simulation box a bit larger than the walls
        k = d["k_normal"]
        self.cmd("units lj")
        self.cmd(f"dimension {dim}")
        self.cmd("atom_style sphere")
        self.cmd("atom_modify map array")
        self.cmd("boundary f f f" if dim == 3 else "boundary f f p")
        self.cmd("comm_modify vel yes")
        b = [f"{_g(lo[a] - pad)} {_g(hi[a] + pad)}" for a in range(dim)]
        if dim == 2:
            b.append("-0.5 0.5")
        self.cmd("region simbox block " + " ".join(b))
        self.cmd("create_box 1 simbox")
        x = np.zeros((n, 3))
        x[:, :dim] = d["positions"]
        made = self.lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, x.ravel().tolist())
        if made != n:
            raise SystemExit(f"LAMMPS created {made} of {n} atoms")
        self.commands.append(f"# create_atoms via python API: {n} atoms; radius, rmass set per atom from npz")
        self._scatter("radius", d["radii"])
        self._scatter("rmass", d["mass"])
        self.law = getattr(self.args, "law", "hooke")
        self.model = normal_model(k, self.pair, self.law)
        self.cmd(self.model["pair_style"])
        self.cmd(self.model["pair_coeff"])
        self.cmd(f"neighbor {_g(self.args.skin)} bin")
        self.cmd("neigh_modify delay 0 every 1 check yes")
        if self.walls == "gran":
            for a in range(dim):
                self.cmd(
                    f"fix wall{AXES[a]} all wall/gran {self.model['wall_model']} {AXES[a]}plane {_g(lo[a])} {_g(hi[a])}"
                )
        elif self.walls == "addforce" and self.law != "hooke":
            raise SystemExit("--walls addforce implements the hooke law only; use --walls external")
        elif self.walls == "addforce":
            # same k*overlap law, as atom-style variables (works during minimisation,
            # where fix wall/gran is NOT applied: it has no min_post_force hook)
            # (minimize requires the energy variable with fix addforce; E = k/2 overlap^2)
            comps, eterms = [], []
            for a in range(dim):
                q, l_, h_ = AXES[a], _g(lo[a]), _g(hi[a])
                olo, ohi = f"(radius-({q}-({l_})))", f"({q}+radius-({h_}))"
                clo, chi = f"({q}-({l_})<radius)", f"({q}+radius>{h_})"
                self.cmd(f"variable wf{q} atom {_g(k)}*({olo}*{clo}-{ohi}*{chi})")
                eterms += [f"{olo}^2*{clo}", f"{ohi}^2*{chi}"]
                comps.append(f"v_wf{q}")
            while len(comps) < 3:
                comps.append("0.0")
            self.cmd(f"variable we atom {_g(0.5 * k)}*(" + "+".join(eterms) + ")")
            self.cmd("fix walls all addforce " + " ".join(comps) + " energy v_we")
        elif self.walls == "external":
            # same k*overlap law computed in numpy in a fix external callback (also applied in
            # minimisation: fix external has a min_post_force hook); cheaper than addforce
            self._lo_col = np.asarray(lo, dtype=float)[:, None]
            self._hi_col = np.asarray(hi, dtype=float)[:, None]
            self.cmd("fix walls all external pf/callback 1 1")
            self.lmp.set_fix_external_callback("walls", self._wall_callback, None)
            self.commands.append(
                "# fix walls: python callback f = k*(g(max(R-(x-lo),0)) - g(max(x+R-hi,0))) per"
                " axis, g(o) = o (hooke) or sqrt(R o) o (hertz)"
            )
        elif self.walls != "none":
            raise ValueError(self.walls)
        if dim == 2:
            self.cmd("fix twod all enforce2d")
        self.cmd("thermo 0")
        self.cmd("thermo_style custom step atoms fmax fnorm")

    def _wall_callback(self, caller, step, nlocal, tag, x, f):
        # f = k*(max(R-(x-lo),0) - max(x+R-hi,0)) per axis; contiguous (D,N) copy is ~2x
        # faster than working on the strided (N,3) view.  In 2D f_z is zeroed by enforce2d,
        # which is defined after this fix.
        d = self.dim
        r = self.lmp.numpy.extract_atom("radius")[:nlocal]
        xx = np.ascontiguousarray(x[:nlocal, :d].T)
        a = r + self._lo_col
        a -= xx
        np.maximum(a, 0.0, out=a)
        xx += r
        xx -= self._hi_col
        np.maximum(xx, 0.0, out=xx)
        if self.law == "hertz":  # F = k sqrt(R o) o for a wall (R_eff = R)
            a *= np.sqrt(r * a)
            xx *= np.sqrt(r * xx)
        a -= xx
        a *= self.d["k_normal"]
        f[:nlocal, :d] = a.T

    def _scatter(self, name, values):
        arr = self.lmp.numpy.extract_atom(name)
        ids = self.lmp.numpy.extract_atom("id")
        nlocal = self.lmp.extract_global("nlocal")
        arr[:nlocal] = values[ids[:nlocal] - 1]

    def gather(self, name, ncol=None):
        arr = self.lmp.numpy.extract_atom(name)
        ids = self.lmp.numpy.extract_atom("id")
        nlocal = self.lmp.extract_global("nlocal")
        out = np.empty((self.n,) + arr.shape[1:])
        out[ids[:nlocal] - 1] = arr[:nlocal]
        return out

    def forces(self):
        return self.gather("f")[:, : self.dim]

    def positions(self):
        return self.gather("x")[:, : self.dim]

    def log_text(self):
        self.lmp.flush_buffers()
        with open(self.logfile) as fh:
            return fh.read()

    def info(self):
        head = self.log_text().splitlines()[0] if self.log_text() else ""
        return {
            "lammps_version": head.strip() or str(self.version),
            "lammps_version_int": self.version,
            "pair_style": self.model["pair_style"],
            "pair_coeff": self.model["pair_coeff"],
            "walls": self.walls,
            "suffix": self.suffix,
            "threads": self.threads,
            "mpi_ranks": 1,
            "N": self.n,
            "dim": self.dim,
            "k_normal": self.d["k_normal"],
            "law": self.law,
            "log": self.logfile if getattr(self.args, "keep_log", False) else None,
            "input_commands": self.commands,
        }

    def close(self):
        self.lmp.close()
        if not getattr(self.args, "keep_log", False):
            import shutil

            shutil.rmtree(self.logdir, ignore_errors=True)


# --------------------------------------------------------------------------- log parsing
_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_run_log(text):
    """Last run/minimize block of a LAMMPS log: loop time, timing breakdown, neighbour stats."""
    out = {}
    loops = re.findall(rf"Loop time of ({_FLOAT}) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    if loops:
        t, _, steps, _ = loops[-1]
        out["loop_time_s"] = float(t)
        out["loop_steps"] = int(steps)
    last = text.rfind("Loop time of")
    block = text[last:] if last >= 0 else text
    br = {}
    for m in re.finditer(
        rf"^(Pair|Neigh|Comm|Output|Modify|Other|Bond|Kspace)\s*\|\s*({_FLOAT})\s*\|\s*({_FLOAT})", block, re.M
    ):
        br[m.group(1).lower()] = float(m.group(3))  # avg over ranks
    m = re.search(r"^Other\s*\|\s*\|\s*({_F})".replace("{_F}", _FLOAT), block, re.M)
    if m:
        br["other"] = float(m.group(1))
    if br:
        out["breakdown_s"] = br
    for key, pat in (
        ("neighbor_list_builds", r"Neighbor list builds = (\d+)"),
        ("dangerous_builds", r"Dangerous builds = (\d+)"),
        ("total_neighbors", r"Total # of neighbors = (\d+)"),
    ):
        m = re.search(pat, block)
        if m:
            out[key] = int(m.group(1))
    m = re.search(r"Stopping criterion = (.*)", text)
    if m:
        out["stopping_criterion"] = m.group(1).strip()
    m = re.search(r"Iterations, force evaluations = (\d+) (\d+)", text)
    if m:
        out["iterations"] = int(m.group(1))
        out["force_evaluations"] = int(m.group(2))
    m = re.search(rf"Force max component initial, final = ({_FLOAT}) ({_FLOAT})", text)
    if m:
        out["fmax_component_initial"] = float(m.group(1))
        out["fmax_component_final"] = float(m.group(2))
    return out


def max_force_norm(f):
    return float(np.sqrt((f * f).sum(1)).max()) if len(f) else 0.0


def default_dt(d):
    return 0.05 * math.sqrt(float(d["mass"].min()) / d["k_normal"])


def emit(obj):
    sys.stdout.write(json.dumps(obj, sort_keys=False) + "\n")
    sys.stdout.flush()


# --------------------------------------------------------------------------- modes
def mode_make_packing(a):
    d = make_packing(a.dim, a.n, a.phi, a.rmin, a.rmax, a.jitter, a.k, a.density, a.seed, random_centres=a.random)
    np.savez(a.output, **d)
    out = {
        "mode": "make-packing",
        "output": a.output,
        "N": a.n,
        "dim": a.dim,
        "phi": a.phi,
        "box_hi": d["box_hi"].tolist(),
        "radii": [a.rmin, a.rmax],
        "jitter": a.jitter,
        "k_normal": a.k,
        "seed": a.seed,
        "random_centres": a.random,
    }
    if a.n <= 20000:
        _, st = reference_forces(d)
        out.update(st)
    emit(out)


def mode_steps(a):
    d = load_packing(a.input)
    s = Sim(d, a, walls=a.walls)
    dt = a.dt or default_dt(d)
    s.cmd(f"fix integrate all {a.integrator}")
    s.cmd(f"timestep {_g(dt)}")
    s.cmd("run 0 post no")  # setup: neighbour list + first forces (not timed)
    t0 = time.perf_counter()
    s.cmd(f"run {a.nsteps} pre no post yes")
    wall = time.perf_counter() - t0
    log = parse_run_log(s.log_text())
    loop = log.get("loop_time_s", wall)
    out = {
        "mode": "steps",
        "nsteps": a.nsteps,
        "dt": dt,
        "integrator": f"fix {a.integrator}",
        "wall_time_s": wall,
        **log,
        "grain_steps_per_s": s.n * a.nsteps / loop,
        "grain_steps_per_s_wall": s.n * a.nsteps / wall,
        "fmax_final": max_force_norm(s.forces()),
        **s.info(),
    }
    s.close()
    emit(out)


def mode_fire(a):
    if a.walls == "gran":
        raise SystemExit(
            "--walls gran is wrong for fire: fix wall/gran has no min_post_force hook, "
            "LAMMPS silently drops the walls during minimisation (see selftest); "
            "use --walls external or --walls addforce"
        )
    d = load_packing(a.input)
    s = Sim(d, a, walls=a.walls)
    dt = a.dt or default_dt(d)
    s.cmd(f"timestep {_g(dt)}")
    s.cmd("min_style fire")
    s.cmd(
        f"min_modify norm max dmax {_g(a.dmax)} integrator {a.fire_integrator} tmax {_g(a.tmax)} "
        f"halfstepback {'yes' if a.halfstepback else 'no'}"
    )
    s.cmd("run 0 post no")
    f0 = max_force_norm(s.forces())
    maxeval = a.maxeval or 10 * a.maxiter
    t0 = time.perf_counter()
    s.cmd(f"minimize 0.0 {_g(a.ftol)} {a.maxiter} {maxeval}")
    wall = time.perf_counter() - t0
    log = parse_run_log(s.log_text())
    f = s.forces()
    fin = max_force_norm(f)
    out = {
        "mode": "fire",
        "ftol": a.ftol,
        "etol": 0.0,
        "maxiter": a.maxiter,
        "maxeval": maxeval,
        "dt0": dt,
        "fire": {
            "min_style": "fire",
            "norm": "max",
            "dmax": a.dmax,
            "tmax": a.tmax,
            "integrator": a.fire_integrator,
            "halfstepback": a.halfstepback,
        },
        "wall_time_s": wall,
        "fmax_initial": f0,
        "fmax_final": fin,
        "converged": bool(fin < a.ftol),
        **log,
        **s.info(),
    }
    br = log.get("breakdown_s", {})
    if "loop_time_s" in log and "modify" in br:
        # fix time = walls (+ enforce2d); with --walls external it is mostly python-callback overhead
        out["loop_minus_modify_s"] = log["loop_time_s"] - br["modify"]
    if a.check_final and s.n <= 20000:
        dd = dict(d)
        dd["positions"] = s.positions()
        fref, st = reference_forces(dd, law=s.law)
        out["final_check_max_abs_diff"] = float(np.abs(fref - f).max())
        out["final_fmax_reference"] = max_force_norm(fref)
        out["final_contacts"] = st
    if a.save_final:
        np.savez(a.save_final, **{**d, "positions": s.positions()})
        out["saved_final"] = a.save_final
    s.close()
    emit(out)


def mode_neigh(a):
    d = load_packing(a.input)
    s = Sim(d, a, walls=a.walls)
    s.cmd("neigh_modify delay 0 every 1 check no")  # rebuild on every step
    s.cmd("run 0 post no")
    t0 = time.perf_counter()
    s.cmd(f"run {a.nsteps} pre no post yes")  # no integrator: grains stay put
    wall = time.perf_counter() - t0
    log = parse_run_log(s.log_text())
    br = log.get("breakdown_s", {})
    builds = log.get("neighbor_list_builds", a.nsteps) or a.nsteps
    out = {
        "mode": "neigh",
        "nsteps": a.nsteps,
        "wall_time_s": wall,
        **log,
        "neigh_rebuild_s": br.get("neigh", float("nan")) / builds,
        "neigh_rebuild_per_grain_s": br.get("neigh", float("nan")) / builds / s.n,
        "comm_per_rebuild_s": br.get("comm", float("nan")) / builds,
        "force_eval_s": br.get("pair", float("nan")) / a.nsteps,
        "note": f"Neigh = binning + half neighbour list build (skin {a.skin:g}) per rebuild; grains frozen"
        " (no integrator), rebuild forced each step with neigh_modify check no",
        **s.info(),
    }
    s.close()
    emit(out)


def mode_check(a):
    d = load_packing(a.input)
    fref, st = reference_forces(d, walls=(a.walls != "none"), law=a.law)
    s = Sim(d, a, walls=a.walls)
    s.cmd("run 0")
    f = s.forces()
    diff = np.abs(f - fref).max()
    scale = np.abs(fref).max()
    out = {
        "mode": "check",
        "max_abs_diff": float(diff),
        "max_abs_ref": float(scale),
        "rel_diff": float(diff / scale) if scale else 0.0,
        "fmax_lammps": max_force_norm(f),
        "fmax_reference": max_force_norm(fref),
        "pass": bool(diff <= 1e-9 * max(scale, 1.0)),
        **st,
        **s.info(),
    }
    del out["input_commands"]
    s.close()
    emit(out)
    if not out["pass"]:
        sys.exit(1)


def _dynamic_checks(dim, pair, walls, k):
    """Head-on elastic collision of two equal grains and a grain bouncing off the lo-x wall
    (NVE, zero damping => velocities reverse), and whether the walls act in FIRE minimisation."""
    L, v0 = 10.0, 0.1
    pos = np.full((3, dim), 5.0)
    pos[0, 0] = 4.45
    pos[1, 0] = 5.55  # gap 0.1 between radius-0.5 grains
    pos[2, 0] = 0.6
    pos[2, 1] = 2.0  # 0.1 from the x=0 wall
    d = dict(
        positions=pos, radii=np.full(3, 0.5), box_lo=np.zeros(dim), box_hi=np.full(dim, L), k_normal=k, mass=np.ones(3)
    )
    ns = argparse.Namespace(skin=0.3, threads=1, pair=pair, omp=False)
    s = Sim(d, ns, walls=walls, pair=pair)
    v = s.lmp.numpy.extract_atom("v")
    ids = s.lmp.numpy.extract_atom("id")
    v0s = np.zeros((3, 3))
    v0s[0, 0] = v0
    v0s[1, 0] = -v0
    v0s[2, 0] = -v0
    v[:3] = v0s[ids[:3] - 1]
    dt = 0.01 * math.sqrt(1.0 / k)
    s.cmd("fix integrate all nve")
    s.cmd(f"timestep {_g(dt)}")
    s.cmd(f"run {int(round(4.0 / v0 / dt))}")  # 4 length units of travel: contact over
    vf = s.gather("v")[:, :dim]
    s.close()
    err = float(np.abs(vf + v0s[:, :dim]).max() / v0)
    # minimisation: grain 2 pressed 0.1 into the wall; do the walls push it out?
    pos2 = pos.copy()
    pos2[2, 0] = 0.4
    d2 = dict(d, positions=pos2)
    s = Sim(d2, ns, walls=walls, pair=pair)
    s.cmd("min_style fire")
    s.cmd("min_modify norm max")
    s.cmd(f"timestep {_g(dt * 5)}")
    s.cmd("minimize 0.0 1e-10 10000 100000")
    x2 = s.positions()[2, 0]
    s.close()
    return {
        "elastic_rel_velocity_err": err,
        "elastic_pass": err < 1e-3,
        "walls_act_in_minimize": bool(x2 >= 0.5 - 1e-6),
        "x_after_min_wall_grain": float(x2),
    }


def mode_selftest(a):
    """Two grains at overlap delta, and one grain pressed into each wall, 2D and 3D."""
    results = []
    ok = True
    k = 123.0
    for dim in (2, 3):
        for pair in ("granular", "gran/hooke"):
            for walls in ("gran", "external", "addforce"):
                L = 10.0
                R1, R2 = 0.5, 0.4
                delta = 0.03
                c = np.full(dim, 5.0)
                p1 = c.copy()
                p2 = c.copy()
                p2[0] += R1 + R2 - delta
                # grains at each wall (lo and hi), overlap 0.02 with the wall
                extra, rad = [], []
                for ax in range(dim):
                    for side, w in ((+1, 0.0), (-1, L)):
                        p = np.full(dim, 2.0 + ax)
                        p[ax] = w + side * (0.3 - 0.02)
                        extra.append(p)
                        rad.append(0.3)
                pos = np.vstack([p1, p2] + extra)
                radii = np.array([R1, R2] + rad)
                d = dict(
                    positions=pos,
                    radii=radii,
                    box_lo=np.zeros(dim),
                    box_hi=np.full(dim, L),
                    k_normal=k,
                    mass=np.ones(len(radii)),
                )
                s = Sim(d, argparse.Namespace(skin=0.3, threads=1, pair=pair, omp=False), walls=walls, pair=pair)
                # compute pair/local for the grain-grain pair (force magnitude)
                s.cmd("compute pl all pair/local dist force")
                s.cmd("run 0")
                f = s.forces()
                fref, _ = reference_forces(d)
                try:
                    pl = np.atleast_2d(s.lmp.numpy.extract_compute("pl", 2, 2))
                    pl_force = [float(v) for v in pl[:, 1]]
                except Exception as e:  # pragma: no cover
                    pl_force = repr(e)
                err = float(np.abs(f - fref).max())
                r = {
                    "dim": dim,
                    "pair": pair,
                    "walls": walls,
                    "k": k,
                    "delta": delta,
                    "F_pair_lammps": float(-f[0, 0]),
                    "F_pair_expected_k_delta": k * delta,
                    "F_wall_lammps": [float(f[2 + 2 * ax, ax]) for ax in range(dim)],
                    "F_wall_expected": k * 0.02,
                    "pair_local_force": pl_force,
                    "max_abs_err_all_atoms": err,
                    "pass": err < 1e-9,
                }
                s.close()
                r.update(_dynamic_checks(dim, pair, walls, k))
                r["pass"] = bool(r["pass"] and r["elastic_pass"])
                ok &= r["pass"]
                results.append(r)
    # Hertz (pair granular hertz + Hertz walls in the fix external callback), against the
    # closed form: pair F = k sqrt(R_eff delta) delta, wall F = k sqrt(R delta) delta
    for dim in (2, 3):
        R1, R2, delta, L = 0.5, 0.4, 0.03, 10.0
        pos = np.full((4, dim), 5.0)
        pos[1, 0] += R1 + R2 - delta
        pos[2] = 2.0
        pos[2, 0] = 0.3 - 0.02  # 0.02 into the x-lo wall
        pos[3] = 3.0
        pos[3, 1] = L - (0.3 - 0.02)  # 0.02 into the y-hi wall
        d = dict(
            positions=pos,
            radii=np.array([R1, R2, 0.3, 0.3]),
            box_lo=np.zeros(dim),
            box_hi=np.full(dim, L),
            k_normal=k,
            mass=np.ones(4),
        )
        s = Sim(
            d,
            argparse.Namespace(skin=0.3, threads=1, pair="granular", omp=False, law="hertz"),
            walls="external",
            pair="granular",
        )
        s.cmd("run 0")
        f = s.forces()
        s.close()
        f_pair = k * math.sqrt(R1 * R2 / (R1 + R2) * delta) * delta
        f_wall = k * math.sqrt(0.3 * 0.02) * 0.02
        err = max(abs(-f[0, 0] - f_pair), abs(f[1, 0] - f_pair), abs(f[2, 0] - f_wall), abs(-f[3, 1] - f_wall))
        r = {
            "dim": dim,
            "pair": "granular",
            "law": "hertz",
            "walls": "external",
            "F_pair_lammps": float(-f[0, 0]),
            "F_pair_expected": f_pair,
            "F_wall_lammps": [float(f[2, 0]), float(-f[3, 1])],
            "F_wall_expected": f_wall,
            "max_abs_err": float(err),
            "pass": bool(err < 1e-9 * k),
        }
        ok &= r["pass"]
        results.append(r)
    emit({"mode": "selftest", "pass": bool(ok), "results": results})
    if not ok:
        sys.exit(1)


# --------------------------------------------------------------------------- CLI
def build_parser():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="mode", required=True)

    def common(sp, walls_default):
        sp.add_argument("input", help=".npz with positions, radii, box_lo, box_hi, k_normal, mass")
        sp.add_argument(
            "--threads",
            type=int,
            default=1,
            help="OpenMP threads, 1 MPI rank (>1 adds -sf omp -pk omp N; pair granular has no"
            " /omp variant, gran/hooke has)",
        )
        sp.add_argument("--omp", action="store_true", help="use the /omp styles even with 1 thread")
        sp.add_argument("--pair", choices=("granular", "gran/hooke"), default="granular")
        sp.add_argument(
            "--walls",
            choices=("gran", "external", "addforce", "none"),
            default=walls_default,
            help="gran: fix wall/gran granular hooke (NOT applied during minimisation);"
            " external: fix external + numpy callback; addforce: fix addforce with"
            " atom-style k*overlap variables (both also work in minimisation)",
        )
        sp.add_argument(
            "--law",
            choices=("hooke", "hertz"),
            default="hooke",
            help="hooke: F = k delta; hertz: F = k sqrt(R_eff delta) delta (pair granular only)",
        )
        sp.add_argument("--skin", type=float, default=0.3, help="neighbour skin (LAMMPS lj default 0.3)")
        sp.add_argument("--keep-log", action="store_true", help="keep the LAMMPS log (path in the JSON)")

    sp = sub.add_parser("make-packing", help="write a jittered-lattice test packing")
    sp.add_argument("-o", "--output", required=True)
    sp.add_argument("--dim", type=int, choices=(2, 3), required=True)
    sp.add_argument("--n", type=int, default=1000)
    sp.add_argument("--phi", type=float, default=None, help="default 0.85 (2D) / 0.64 (3D)")
    sp.add_argument("--rmin", type=float, default=None, help="default 0.45 (2D) / 0.5 (3D)")
    sp.add_argument("--rmax", type=float, default=None, help="default 0.55 (2D) / 0.5 (3D)")
    sp.add_argument("--jitter", type=float, default=None, help="default 0.02 (2D) / 0.06 (3D), x mean diameter")
    sp.add_argument("--k", type=float, default=1.0)
    sp.add_argument("--density", type=float, default=1.0)
    sp.add_argument("--seed", type=int, default=1)
    sp.add_argument("--random", action="store_true", help="random centres instead of a jittered lattice")

    sp = sub.add_parser("steps", help="NVE velocity-Verlet steps, grain-steps/s")
    common(sp, "gran")
    sp.add_argument("--nsteps", type=int, default=1000)
    sp.add_argument("--dt", type=float, default=None, help="default 0.05*sqrt(min mass / k)")
    sp.add_argument("--integrator", choices=("nve", "nve/sphere"), default="nve")

    sp = sub.add_parser("fire", help="fixed-box FIRE minimisation")
    common(sp, "external")
    sp.add_argument("--ftol", type=float, required=True, help="absolute tol on max per-atom |f| (norm max)")
    sp.add_argument("--maxiter", type=int, default=100000)
    sp.add_argument("--maxeval", type=int, default=None, help="default 10*maxiter")
    sp.add_argument("--dt", type=float, default=None, help="initial FIRE dt, default 0.05*sqrt(min mass/k)")
    sp.add_argument("--tmax", type=float, default=10.0, help="dtmax = tmax*dt (LAMMPS default 10)")
    sp.add_argument("--dmax", type=float, default=0.1, help="max displacement per iteration (LAMMPS default 0.1)")
    sp.add_argument(
        "--fire-integrator", default="eulerimplicit", choices=("eulerimplicit", "verlet", "leapfrog", "eulerexplicit")
    )
    sp.add_argument("--no-halfstepback", dest="halfstepback", action="store_false")
    sp.add_argument("--check-final", action="store_true", help="recompute final forces in numpy")
    sp.add_argument("--save-final", default=None, help="write the relaxed packing to this .npz")

    sp = sub.add_parser("neigh", help="time one neighbour-list rebuild")
    common(sp, "gran")
    sp.add_argument("--nsteps", type=int, default=200)

    sp = sub.add_parser("check", help="compare LAMMPS forces with numpy k*overlap")
    common(sp, "gran")

    sub.add_parser("selftest", help="analytic two-grain / grain-wall force checks")
    return p


def main(argv=None):
    a = build_parser().parse_args(argv)
    if a.mode == "make-packing":
        defaults = {2: (0.85, 0.45, 0.55, 0.02), 3: (0.64, 0.5, 0.5, 0.06)}[a.dim]
        for name, v in zip(("phi", "rmin", "rmax", "jitter"), defaults):
            if getattr(a, name) is None:
                setattr(a, name, v)
        return mode_make_packing(a)
    return {
        "steps": mode_steps,
        "fire": mode_fire,
        "neigh": mode_neigh,
        "check": mode_check,
        "selftest": mode_selftest,
    }[a.mode](a)


if __name__ == "__main__":
    main()
