"""Plumbing shared by the workflow scripts: logging to the rule's log, the thread count."""

from __future__ import annotations

import logging
import os
import sys


def setup(log_path=None, threads: int | None = None) -> logging.Logger:
    """Log to ``log_path`` (and stderr when interactive) and pin numba's thread count.

    numba's OpenMP layer spins while waiting, so running more threads than the cores a
    job was given slows everything badly: the count follows the rule's ``threads``.
    """
    handlers = []
    if log_path:
        os.makedirs(os.path.dirname(str(log_path)) or ".", exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    if sys.stderr.isatty() or not handlers:
        handlers.append(logging.StreamHandler())
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        handlers=handlers, force=True)
    logger = logging.getLogger("mechtemp")

    def excepthook(exc_type, exc, tb):  # the traceback goes to the rule's log too
        logger.critical("failed: %s: %s", exc_type.__name__, exc, exc_info=(exc_type, exc, tb))
        sys.__excepthook__(exc_type, exc, tb)

    sys.excepthook = excepthook
    if threads:
        # Size numba's pool to the job's threads before numba is first imported (the
        # workflow scripts import it only after this call): on a cluster node the default
        # would be every core of the node, each an OpenMP thread that spins while idle.
        if "numba" not in sys.modules:
            os.environ["NUMBA_NUM_THREADS"] = str(max(1, int(threads)))
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        logger.info("numba threads: %d (rule threads %s, pool %d)", numba.get_num_threads(), threads,
                    numba.config.NUMBA_NUM_THREADS)
    return logger


def snakemake_job(snakemake) -> logging.Logger:
    """`setup` from a Snakemake ``script:`` object (its log and threads)."""
    log = snakemake.log[0] if len(snakemake.log) else None
    return setup(log, snakemake.threads)
