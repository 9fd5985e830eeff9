import atexit
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
    r = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        cwd=workdir,
        timeout=timeout,
        env=None if env is None else {**os.environ, **env},
    )
    return r, time.time() - t0


def dry_run(workdir: Path, targets, *args, override=None, env=None):
    return run_snakemake(workdir, targets, "-n", *args, override=override, env=env, timeout=300)


def job_stats(out: str) -> dict:
    """{rule: job count, "total": n} from a Snakemake run's "Job stats" table ({} if no job)."""
    if "Job stats:" not in out:
        return {}
    block = out.split("Job stats:")[1].split("\n\n")[0]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", block, re.M)}


# configurations in closed form, shared with the stability study (mechtemp.dem.states)
from mechtemp.dem.states import jammed_gas  # noqa: E402,F401
from mechtemp.dem.states import lattice_state as square_lattice_state  # noqa: E402


@pytest.fixture
def lattice():
    return square_lattice_state
