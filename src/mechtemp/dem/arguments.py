"""Checks of the engine's public arguments: each bad argument is a ValueError or TypeError that
names it and its value, before any work (called at the top of
:func:`mechtemp.dem.compaction.compact`).
"""

from __future__ import annotations

import logging
import numbers
from pathlib import Path

import numpy as np

from mechtemp.dem.contact import check_law

log = logging.getLogger(__name__)


def _real(name: str, value) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    return float(value)


def _array(name: str, value, ndim: int) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from None
    if a.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds a value that is not finite (NaN or inf)")
    return a


def check_compact_arguments(positions, radii, box_lo, box_hi, *, pressure, law, Es, params, checkpoint=None) -> int:
    """Refuse arguments of :func:`mechtemp.dem.compaction.compact` that cannot give a result.

    A checkpoint file that holds a non-finite minimiser state is damaged: it is discarded (with
    a warning naming it), and the compaction starts from the packing.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres, D = 2 or 3, finite.
    radii : array_like, shape (N,)
        Radii, finite and > 0.
    box_lo, box_hi : array_like, shape (D,)
        Wall planes, finite, box_hi > box_lo.
    pressure : float
        Applied stress [E], finite and > 0.
    law : int or str
        Contact law (:func:`mechtemp.dem.contact.check_law`), of dimension D.
    Es : float
        Reduced modulus [E], finite and > 0.
    params : CompactionParams or None
        Engine settings: tolerances in (0, 1), skin >= 0, max_iter, history_every and
        checkpoint_every >= 1, log_every and sort_above >= 0, overlap_warn > 0.
    checkpoint : str or Path, optional
        A checkpoint file (discarded here if damaged).

    Returns
    -------
    int
        The law's id.

    Raises
    ------
    ValueError
        If an argument has the wrong shape or a value out of its range, naming it.
    TypeError
        If an argument is not a number (array) where one is needed, naming it.
    """
    x = _array("positions", positions, 2)
    n, dim = x.shape
    if dim not in (2, 3) or n < 1:
        raise ValueError(f"positions must have shape (N, 2) or (N, 3) with N >= 1, got shape {x.shape}")
    r = _array("radii", radii, 1)
    if r.shape != (n,):
        raise ValueError(f"radii must have shape ({n},) (one per grain of positions), got shape {r.shape}")
    if not np.all(r > 0):
        raise ValueError(f"radii must be > 0, got a smallest radius of {r.min()!r}")
    lo, hi = _array("box_lo", box_lo, 1), _array("box_hi", box_hi, 1)
    for name, a in (("box_lo", lo), ("box_hi", hi)):
        if a.shape != (dim,):
            raise ValueError(f"{name} must have shape ({dim},) (one wall per axis of positions), got shape {a.shape}")
    if not np.all(hi > lo):
        raise ValueError(f"box_hi must exceed box_lo on every axis, got box_lo {lo.tolist()}, box_hi {hi.tolist()}")
    p = _real("pressure", pressure)
    if not (np.isfinite(p) and p > 0):
        raise ValueError(f"pressure must be > 0 and finite, got {pressure!r}")
    e = _real("Es", Es)
    if not (np.isfinite(e) and e > 0):
        raise ValueError(f"Es must be > 0 and finite, got {Es!r}")
    lid = check_law(law, dim)
    if params is not None:
        for name in ("tol_force", "tol_stress"):
            v = _real(f"params.{name}", getattr(params, name))
            if not 0 < v < 1:
                raise ValueError(f"params.{name} must lie in (0, 1), got {v!r}")
        v = _real("params.skin", params.skin)
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"params.skin must be >= 0 and finite [d], got {params.skin!r}")
        v = _real("params.overlap_warn", params.overlap_warn)
        if not v > 0:
            raise ValueError(f"params.overlap_warn must be > 0 [d], got {params.overlap_warn!r}")
        for name, least in (
            ("max_iter", 1),
            ("history_every", 1),
            ("checkpoint_every", 1),
            ("log_every", 0),
            ("sort_above", 0),
        ):
            v = getattr(params, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
                raise TypeError(f"params.{name} must be an integer, got {v!r}")
            if v < least:
                raise ValueError(f"params.{name} must be >= {least}, got {v!r}")
    if checkpoint is not None and Path(checkpoint).is_file():
        discard_damaged_checkpoint(checkpoint)
    return lid


def discard_damaged_checkpoint(path) -> bool:
    """Delete a checkpoint whose minimiser state is not finite (a damaged checkpoint is never
    fatal: the compaction starts from the packing); a warning names it.

    Parameters
    ----------
    path : str or Path
        The checkpoint file (.npz).

    Returns
    -------
    bool
        True if it was discarded.
    """
    path = Path(path)
    try:
        with np.load(path) as z:
            state = [np.asarray(z[k], dtype=float) for k in ("q", "v", "dt", "alpha", "omega") if k in z.files]
    except Exception:  # unreadable: compact() ignores it and starts again
        return False
    if all(np.all(np.isfinite(a)) for a in state):
        return False
    log.warning(
        "checkpoint %s holds a non-finite minimiser state (damaged); discarded, starting from the packing", path
    )
    path.unlink()
    return True


def check_packing_params(prm) -> None:
    """Refuse :class:`mechtemp.dem.deposition.PackingParams` that cannot make a packing, naming
    the field: counts and seeds must be integers, sizes and rates finite and positive.

    Parameters
    ----------
    prm : PackingParams
        The deposition's parameters.

    Raises
    ------
    ValueError
        If a field is out of its range, naming it.
    TypeError
        If a count or seed is not an integer, or a size or rate not a number, naming it.
    """
    for name, least in (("dim", 2), ("n_grains", 1), ("seed", 0), ("block_steps", 1), ("unload_max_iter", 1)):
        v = getattr(prm, name)
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
            raise TypeError(f"{name} must be an integer, got {v!r}")
        if v < least:
            raise ValueError(f"{name} must be >= {least}, got {v!r}")
    if prm.dim > 3:
        raise ValueError(f"dim must be 2 or 3, got {prm.dim!r}")
    check_law(prm.law, prm.dim)
    w = [_real("width", v) for v in prm.width]
    if not all(np.isfinite(v) and v > 0 for v in w):
        raise ValueError(f"width must be finite and > 0 [d], got {prm.width!r}")
    for name in ("gravity", "max_time", "ke_tol", "overlap_tol", "dt_safety", "Es", "phi_start"):
        v = _real(name, getattr(prm, name))
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    v = _real("drag", prm.drag)
    if not (np.isfinite(v) and v >= 0):
        raise ValueError(f"drag must be finite and >= 0 [1/tau], got {v!r}")
    v = _real("restitution", prm.restitution)
    if not 0 < v < 1:
        raise ValueError(f"restitution must lie in (0, 1), got {v!r}")
