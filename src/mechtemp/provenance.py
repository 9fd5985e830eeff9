"""What made a result: config values, code version, package versions, input hashes.

Every output file of the workflow carries :func:`provenance_attrs` (netCDF global
attributes, or a JSON sidecar for figures and CSV tables).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import socket
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from . import REFERENCE, __version__

PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "xarray", "netCDF4", "matplotlib", "snakemake")


def sha256_file(path, chunk=1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(chunk), b""):
            h.update(block)
    return h.hexdigest()


def code_version(root: str | Path | None = None) -> dict:
    """Git commit of the source tree and whether it has uncommitted changes.

    Returns ``{"commit": <sha or "unknown">, "dirty": bool | None}``.
    """
    root = Path(root) if root else Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root, capture_output=True, text=True, check=True,
        ).stdout
        return {"commit": commit, "dirty": bool(status.strip())}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": "unknown", "dirty": None}


def software_versions() -> dict:
    """Versions of Python, this package and the numerical stack."""
    out = {"python": sys.version.split()[0], "mechtemp": __version__, "platform": platform.platform()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def provenance_attrs(config: dict, inputs=(), *, title: str = "", extra: dict | None = None) -> dict:
    """Global attributes for an output file (CF-style, config stored as one JSON string).

    ``config`` is the resolved config subset that produced the file; ``inputs`` the input
    file paths, hashed with SHA-256.
    """
    cv = code_version()
    attrs = {
        "Conventions": "CF-1.10",
        "title": title,
        "source": f"mechtemp {__version__}",
        "references": REFERENCE,
        "history": f"{datetime.now(timezone.utc).isoformat(timespec='seconds')} created by mechtemp",
        "config_json": json.dumps(config, sort_keys=True, default=_jsonable),
        "code_version": json.dumps(cv, sort_keys=True),
        "git_commit": cv["commit"],
        "git_dirty": str(cv["dirty"]),
        "software_versions": json.dumps(software_versions(), sort_keys=True),
        "inputs_sha256": json.dumps({str(p): sha256_file(p) for p in inputs}, sort_keys=True),
        "host": socket.gethostname(),
    }
    if os.environ.get("SLURM_JOB_ID"):  # written by a SLURM job (profiles/slurm)
        attrs["slurm_job_id"] = os.environ["SLURM_JOB_ID"]
    if extra:
        attrs.update({k: (v if isinstance(v, (str, int, float)) else json.dumps(v, default=_jsonable))
                      for k, v in extra.items()})
    return attrs


def _jsonable(obj):
    try:
        import numpy as np

        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
    except ImportError:  # pragma: no cover
        pass
    return str(obj)
