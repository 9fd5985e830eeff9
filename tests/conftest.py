import atexit
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

# The suite writes only inside the repository and temporary folders: the caches of the tools it
# drives (Snakemake's source cache, matplotlib's font cache) go to a temporary folder too.
_CACHES = Path(tempfile.mkdtemp(prefix="mechtemp-tests-"))
atexit.register(shutil.rmtree, _CACHES, ignore_errors=True)
os.environ["XDG_CACHE_HOME"] = str(_CACHES / "cache")
os.environ["MPLCONFIGDIR"] = str(_CACHES / "matplotlib")


def base_config() -> dict:
    """config/config.yaml as loaded (no schema defaults)."""
    return yaml.safe_load((ROOT / "config/config.yaml").read_text())


def merged_config(override: dict) -> dict:
    """The shipped config with ``override`` merged in, nested dicts key by key."""
    cfg = base_config()

    def deep(a, b):
        for k, v in b.items():
            if isinstance(v, dict) and isinstance(a.get(k), dict):
                deep(a[k], v)
            else:
                a[k] = v
    deep(cfg, override)
    return cfg


def copy_workflow(dst: Path) -> Path:
    """The workflow (Snakefile, config, rules, scripts, profiles) in a fresh directory; the
    mechtemp package is the installed one unless PYTHONPATH says otherwise."""
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy2(ROOT / "Snakefile", dst)
    for sub in ("config", "workflow", "profiles"):
        shutil.copytree(ROOT / sub, dst / sub, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def run_snakemake(workdir: Path, targets, *args, override=None, env=None, timeout=600):
    """`snakemake <targets> <args>` in ``workdir``, with ``override`` (a dict) as an extra
    config file.  Returns (CompletedProcess, wall seconds)."""
    cmd = [sys.executable, "-m", "snakemake", *targets, *args]
    if override is not None:  # last: --configfile takes several values
        f = workdir / "override.yaml"
        f.write_text(yaml.safe_dump(override))
        cmd += ["--configfile", str(f)]
    t0 = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, timeout=timeout,
                       env=None if env is None else {**os.environ, **env})
    return r, time.time() - t0


def dry_run(workdir: Path, targets, *args, override=None, env=None):
    return run_snakemake(workdir, targets, "-n", *args, override=override, env=env, timeout=300)


def job_stats(out: str) -> dict:
    """{rule: job count, "total": n} from a Snakemake run's "Job stats" table ({} if no job)."""
    if "Job stats:" not in out:
        return {}
    block = out.split("Job stats:")[1].split("\n\n")[0]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", block, re.M)}


def square_lattice_state(dim, n, law, f, Es, R=0.5):
    """An n^dim square/simple-cubic lattice of equal grains in a box whose walls carry the
    contact force f on every grain-grain and grain-wall contact (closed form).

    Returns (positions, box extent L, pressure p = f n^(D-1) / L^(D-1)).
    """
    from mechtemp import contact as C

    if law == C.LINEAR2D:
        dp = f / (0.5 * np.pi * Es)
        s, h = 2 * R - dp, R - dp
    elif law == C.PAPER2D:  # f = pi E_* a^2 / (4 R_*), R_* = R/2 (pair), R (wall)
        s = 2 * np.sqrt(R * R - 2 * R * f / (np.pi * Es))
        h = np.sqrt(R * R - 4 * R * f / (np.pi * Es))
    elif law == C.PAPER3D:  # f = 4 E_* a^3 / (3 R_*)
        s = 2 * np.sqrt(R * R - (3 * (R / 2) * f / (4 * Es)) ** (2 / 3))
        h = np.sqrt(R * R - (3 * R * f / (4 * Es)) ** (2 / 3))
    else:  # Hertz: f = 4/3 E_* sqrt(R_*) delta^(3/2)
        s = 2 * R - (3 * f / (4 * Es * np.sqrt(R / 2))) ** (2 / 3)
        h = R - (3 * f / (4 * Es * np.sqrt(R))) ** (2 / 3)
    L = 2 * h + (n - 1) * s
    g = np.stack(np.meshgrid(*[np.arange(n)] * dim, indexing="ij"), -1).reshape(-1, dim)
    return h + g * s, L, f * n ** (dim - 1) / L ** (dim - 1)


@pytest.fixture
def lattice():
    return square_lattice_state


def jammed_gas(rng, n, dim, phi=None, polydispersity=0.06, spacing=0.98, jitter=0.02):
    """A compressed disordered configuration: a jittered square / simple-cubic lattice of
    polydisperse grains with overlaps of a few per cent, in a box touching the outer grains.
    Returns (positions (N, D), radii (N,), walls (2D,))."""
    m = int(np.ceil(n ** (1 / dim)))
    g = np.stack(np.meshgrid(*[np.arange(m)] * dim, indexing="ij"), -1).reshape(-1, dim)[:n]
    pos = 0.5 + spacing * g + rng.normal(0, jitter, (n, dim))
    rad = 0.5 * rng.uniform(1 - polydispersity, 1 + polydispersity, n)
    hi = pos.max(axis=0) + 0.49
    return pos, rad, np.ravel([[0.0, h] for h in hi])
