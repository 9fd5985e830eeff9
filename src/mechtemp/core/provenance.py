"""What made a result: config values, code version, package versions, input hashes.

Every output file of the workflow carries :func:`provenance_attrs` (netCDF global
attributes, or a JSON sidecar for figures and CSV tables).  :func:`code_hash` is the version
of the code a result depends on (the workflow's rerun trigger for code, and part of a
compaction's checkpoint key).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import platform
import socket
import subprocess
import sys
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

from mechtemp import REFERENCE, __version__

# CF-1.8: the newest version the CF checker (cfchecker 4.1) knows; the files follow it
CF_CONVENTIONS = "CF-1.8"
PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "xarray", "netCDF4", "matplotlib", "snakemake")


def sha256_file(path, chunk=1 << 20) -> str:
    """Hex SHA-256 of a file's bytes.

    Parameters
    ----------
    path : str or Path
        The file.
    chunk : int
        Bytes read at a time.

    Returns
    -------
    str
        The hex digest (64 characters).
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(chunk), b""):
            h.update(block)
    return h.hexdigest()


def code_version(root: str | Path | None = None) -> dict:
    """Git commit of the source tree and whether it has uncommitted changes.

    Returns ``{"commit": <sha or "unknown">, "dirty": bool | None}``.

    Parameters
    ----------
    root : str or Path, optional
        A directory in the git work tree (default: this package's).

    Returns
    -------
    dict
        ``commit`` (str) and ``dirty`` (bool; None when git or the repository is not there).
    """
    root = Path(root) if root else Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        return {"commit": commit, "dirty": bool(status.strip())}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": "unknown", "dirty": None}


# Modules that read, write, log and describe results but compute none of them: no part of any
# code version, so editing them reruns nothing; nor are the modules they import for their own
# purposes (the config check reads the figure table) followed into a code version.
PLUMBING = frozenset(
    {
        "mechtemp",
        "mechtemp.config",
        "mechtemp.core",
        "mechtemp.core.io",
        "mechtemp.core.provenance",
        "mechtemp.core.runtime",
    }
)
PACKAGE_DIR = Path(__file__).resolve().parent.parent  # src/mechtemp


def _module_file(module: str) -> Path | None:
    """Source file of a ``mechtemp`` module (this installation's), or None if there is none."""
    parts = module.split(".")
    if parts[0] != "mechtemp":
        return None
    base = PACKAGE_DIR.joinpath(*parts[1:])
    for f in (base.with_suffix(".py"), base / "__init__.py") if len(parts) > 1 else (base / "__init__.py",):
        if f.is_file():  # a module, or a (sub)package
            return f
    return None


def _imported_modules(tree: ast.AST, module: str | None) -> set[str]:
    """The ``mechtemp`` modules a parsed file imports, anywhere in it (also inside functions).
    ``module`` is the file's own module name (for relative imports), None for a script."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # from . import x / from .x import y, inside the package
                is_pkg = _module_file(module) is not None and _module_file(module).name == "__init__.py"
                base = module.rsplit(".", node.level - is_pkg)[0] if node.level - is_pkg else module
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            out.add(target)
            out.update(f"{target}.{a.name}" for a in node.names)  # from mechtemp import fit
    return {m for m in out if _module_file(m) is not None}


def _normalised_source(path: Path) -> str:
    """The file's syntax tree without docstrings: editing a comment, a docstring or the layout
    leaves it unchanged; any change to what the code does changes it."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (
                body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


@functools.cache
def module_closure(*roots: str) -> tuple[str, ...]:
    """``roots`` and every ``mechtemp`` module they import, directly or through each other,
    less :data:`PLUMBING` (whose own imports are not followed); sorted.  A root may be a module
    name or the path of a script.

    Parameters
    ----------
    *roots : str
        Module names (``mechtemp.dem.forces``) or paths of scripts (ending in ``.py``).

    Returns
    -------
    tuple of str
        The module names, sorted.
    """
    seen, todo = set(), []
    for r in roots:
        if r.endswith(".py"):  # a workflow script: start from what it imports
            todo += sorted(_imported_modules(ast.parse(Path(r).read_text()), None))
        else:
            todo.append(r)
    while todo:
        m = todo.pop()
        if m in seen or _module_file(m) is None:
            continue
        seen.add(m)
        if m not in PLUMBING:
            todo += sorted(_imported_modules(ast.parse(_module_file(m).read_text()), m))
    return tuple(sorted(seen - PLUMBING))


@functools.cache
def code_hash(*roots: str) -> str:
    """Version of the code behind ``roots`` (see :func:`module_closure`): SHA-256 over each
    module's name and docstring-free syntax tree.  Changes exactly when the code that computes
    a result changes, whatever the git state; comments, docstrings, layout and the plumbing
    modules do not count.  (The syntax tree's printed form may change with the Python version.)

    Parameters
    ----------
    *roots : str
        Module names or paths of scripts, as for :func:`module_closure`.

    Returns
    -------
    str
        The hex SHA-256 digest.
    """
    h = hashlib.sha256()
    for m in module_closure(*roots):
        h.update(f"{m}\n{_normalised_source(_module_file(m))}\n".encode())
    return h.hexdigest()


def software_versions() -> dict:
    """Versions of Python, this package and the numerical stack.

    Returns
    -------
    dict
        Name -> version string (``"not installed"`` for a missing package), and the platform.
    """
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

    Parameters
    ----------
    config : dict
        The resolved config subset, stored as the ``config_json`` attribute.
    inputs : sequence of str or Path
        Input files, hashed into ``inputs_sha256``.
    title : str
        The file's ``title`` attribute.
    extra : dict, optional
        Further attributes; values that are not str, int or float are stored as JSON.

    Returns
    -------
    dict
        Attribute name -> str, int or float.
    """
    cv = code_version()
    attrs = {
        "Conventions": CF_CONVENTIONS,
        "title": title,
        "source": f"mechtemp {__version__}",
        "references": REFERENCE,
        "history": f"{datetime.now(UTC).isoformat(timespec='seconds')} created by mechtemp",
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
        attrs.update(
            {k: (v if isinstance(v, (str, int, float)) else json.dumps(v, default=_jsonable)) for k, v in extra.items()}
        )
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
