"""Plumbing shared by the workflow scripts: logging to the rule's log, the thread count, the
numba caches."""

from __future__ import annotations

import hashlib
import logging
import os
import sys
from pathlib import Path


def pin_numba_pool() -> None:
    """Inside a Snakemake ``script:`` job, size numba's thread pool to the rule's ``threads``.

    Called when ``mechtemp`` is first imported, which the workflow scripts do before anything
    imports numba: the pool size (NUMBA_NUM_THREADS) is read once, at numba's import, and
    otherwise defaults to every core of the node, each an OpenMP thread that spins while idle.
    A no-op outside a Snakemake script or once numba is loaded.
    """
    if "numba" in sys.modules:
        return
    threads = getattr(getattr(sys.modules.get("__main__"), "snakemake", None), "threads", None)
    if isinstance(threads, int) and threads > 0:
        os.environ["NUMBA_NUM_THREADS"] = str(threads)


def drop_stale_numba_caches(root=None) -> bool:
    """Drop the package's numba caches when any of its sources changed since they were written.

    numba keys a cached kernel by its own file's time stamp only, so a kernel whose callee in
    another file changed (a contact law called by the FIRE loop) would be loaded stale.  The
    hash of every ``*.py`` of the package is kept in ``__pycache__/numba_sources.sha256``; when it
    differs, every ``__pycache__/*.nbi`` / ``*.nbc`` below ``root`` is deleted (numba recompiles:
    a file gone under a process loading it is a cache miss for numba, not an error) and the hash
    rewritten.  Called when ``mechtemp`` is first imported.  A read-only install keeps numba's own
    rule.

    Parameters
    ----------
    root : str or Path, optional
        The package directory (default: this ``mechtemp``).

    Returns
    -------
    bool
        Whether the caches were dropped.
    """
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes())
    digest = h.hexdigest()
    stamp = root / "__pycache__" / "numba_sources.sha256"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for f in [*root.rglob("__pycache__/*.nbi"), *root.rglob("__pycache__/*.nbc")]:
        try:
            f.unlink()
        except OSError:
            pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:
        pass
    return True


def setup(log_path=None, threads: int | None = None) -> logging.Logger:
    """Log to ``log_path`` (and stderr when interactive) and pin numba's thread count.

    numba's OpenMP layer spins while waiting, so running more threads than the cores a
    job was given slows everything badly: the count follows the rule's ``threads``.

    Parameters
    ----------
    log_path : str or Path, optional
        Log file (overwritten); without it the log goes to stderr.
    threads : int, optional
        numba threads to use (at most the pool's size); left as they are if not given.

    Returns
    -------
    logging.Logger
        The ``mechtemp`` logger.
    """
    handlers = []
    if log_path:
        os.makedirs(os.path.dirname(str(log_path)) or ".", exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    if sys.stderr.isatty() or not handlers:
        handlers.append(logging.StreamHandler())
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", handlers=handlers, force=True
    )
    logger = logging.getLogger("mechtemp")

    def excepthook(exc_type, exc, tb):  # the traceback goes to the rule's log too
        logger.critical("failed: %s: %s", exc_type.__name__, exc, exc_info=(exc_type, exc, tb))
        sys.__excepthook__(exc_type, exc, tb)

    sys.excepthook = excepthook
    if threads:
        if "numba" not in sys.modules:  # (see pin_numba_pool)
            os.environ["NUMBA_NUM_THREADS"] = str(max(1, int(threads)))
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        logger.info(
            "numba threads: %d (rule threads %s, pool %d)",
            numba.get_num_threads(),
            threads,
            numba.config.NUMBA_NUM_THREADS,
        )
    return logger


def snakemake_job(snakemake) -> logging.Logger:
    """`setup` from a Snakemake ``script:`` object (its log and threads).

    Parameters
    ----------
    snakemake : snakemake.script.Snakemake
        The ``snakemake`` object of a rule's script.

    Returns
    -------
    logging.Logger
        The ``mechtemp`` logger, writing to the rule's first log file.
    """
    log = snakemake.log[0] if len(snakemake.log) else None
    return setup(log, snakemake.threads)
