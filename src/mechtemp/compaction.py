"""Hydrostatic compaction (Sec. III A): the walls press a strain-free packing with stress p
until static equilibrium (:mod:`mechtemp.minimize`), then every contact is recorded.

Protocol: every pressure of a scene starts from the same strain-free packing (the paper's
"compaction was performed by uniformly pressing the four sides ... by a given hydrostatic
stress").  A long run checkpoints its minimiser state atomically every
``checkpoint_every`` iterations; a rerun resumes from the checkpoint and produces a result
bit-identical to an uninterrupted run (the Verlet rows are sorted, so force sums do not
depend on when the list was rebuilt).

Large packings (N >= ``sort_above``, default 20,000: above the paper's sizes) are minimised with
their grains renumbered in cell order (:func:`mechtemp.neighbours.cell_order`, computed from the
input positions, so a resumed run renumbers identically); every output is in the input's order.
The renumbering changes the order of the force sums, hence the round-off, so such a run is not
bit-identical to an unsorted one; it is 1.5-1.6x faster per iteration at N = 1e5.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .forces import contact_list, wall_contact_list
from .io import atomic_path
from .minimize import FireState, Problem, relax
from .neighbours import cell_order

log = logging.getLogger(__name__)


@dataclass
class CompactionParams:
    tol_force: float = 1e-8        # max per-grain force imbalance / f-bar
    tol_stress: float = 1e-6       # max |sigma_wall - p| / p
    max_iter: int = 5_000_000
    skin: float = 0.3              # Verlet skin [d]
    log_every: int = 20_000        # progress line every this many iterations
    history_every: int = 1_000     # residual history sampling
    checkpoint_every: int = 200_000
    overlap_warn: float = 0.1      # warn if the largest overlap exceeds this [d] (law validity)
    sort_above: int = 20_000       # renumber grains in cell order from this N (cache locality)


@dataclass
class CompactionResult:
    positions: np.ndarray
    radii: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    pressure: float                  # applied, units of E
    law: int
    Es: float
    contacts: dict                   # i, j, force, overlap, branch
    wall_contacts: dict              # grain, wall, force, overlap
    wall_load: np.ndarray            # (2D,) total force on each wall
    wall_area: np.ndarray            # (2D,)
    record: dict = field(default_factory=dict)
    history: dict = field(default_factory=dict)


def _save_checkpoint(path: Path, state: FireState, history: dict, key: str):
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, q=state.q, v=state.v, dt=state.dt, alpha=state.alpha, omega=state.omega,
                     n_pos=state.n_pos,
                     n_neg=state.n_neg, it=state.it, key=key,
                     **{f"history_{k}": np.asarray(v) for k, v in history.items()})


def _load_checkpoint(path: Path, key: str):
    try:
        with np.load(path) as z:
            if str(z["key"]) != key:
                log.warning("checkpoint %s belongs to other inputs; ignoring it", path)
                return None, None
            state = FireState(q=z["q"].copy(), v=z["v"].copy(), dt=float(z["dt"]), alpha=float(z["alpha"]),
                              omega=float(z["omega"]),
                              n_pos=int(z["n_pos"]), n_neg=int(z["n_neg"]), it=int(z["it"]))
            hist = {k[len("history_"):]: list(z[k]) for k in z.files if k.startswith("history_")}
        return state, hist
    except Exception as exc:  # a damaged checkpoint is never fatal: start again
        log.warning("cannot read checkpoint %s (%s); starting from the packing", path, exc)
        return None, None


def _renumbered(where: str, order) -> str:
    """``"grains 3-17"`` / ``"grain 5 - wall y hi"`` of the cell-sorted run in input numbering."""
    import re

    return re.sub(r"\d+(?= - wall)|(?<=grains )\d+|(?<=-)\d+|(?<=grain )\d+",
                  lambda m: str(int(order[int(m.group())])), where)


def compact(positions, radii, box_lo, box_hi, *, pressure: float, law: int, Es: float,
            params: CompactionParams | None = None, checkpoint: str | Path | None = None,
            checkpoint_key: str = "") -> CompactionResult:
    """Press the packing with hydrostatic stress ``pressure`` (units of E) to equilibrium.

    Raises ValueError if the result is not converged (nothing is returned as if it were a
    result); the caller decides whether to keep the checkpoint.
    """
    prm = params or CompactionParams()
    if not pressure > 0:
        raise ValueError(f"pressure must be > 0, got {pressure}")
    t0 = time.perf_counter()
    positions = np.asarray(positions, dtype=float)
    radii = np.asarray(radii, dtype=float)
    dim = positions.shape[1]
    walls = np.ravel(np.stack([np.asarray(box_lo, float), np.asarray(box_hi, float)], axis=1))
    order = cell_order(positions) if len(radii) >= prm.sort_above else None
    if order is not None:
        positions, radii = positions[order], radii[order]
    prob = Problem(ref=positions, rad=radii, wall_ref=walls, law=law, Es=Es, pressure=pressure,
                   skin=prm.skin)
    state = prev_hist = None
    ckpt = Path(checkpoint) if checkpoint else None
    if ckpt is not None and ckpt.exists():
        state, prev_hist = _load_checkpoint(ckpt, checkpoint_key)
        if state is not None:
            log.info("resuming from checkpoint %s at iteration %d", ckpt, state.it)
    resumed_from = state.it if state is not None else 0

    def on_checkpoint(s, ev, hist):
        if ckpt is not None:
            _save_checkpoint(ckpt, s, hist, checkpoint_key)
            log.info("checkpoint written at iteration %d", s.it)

    res = relax(prob, tol_force=prm.tol_force, tol_stress=prm.tol_stress, max_iter=prm.max_iter,
                log_every=prm.log_every, history_every=prm.history_every, state=state,
                history=prev_hist, callback=on_checkpoint if ckpt else None,
                callback_every=prm.checkpoint_every, overlap_warn=prm.overlap_warn)
    ev = res.evaluation
    x = prob.ref + res.state.q[: prob.n * dim].reshape(-1, dim)
    rad = prob.rad
    if order is not None:  # back to the input's grain numbering
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        x, rad = x[inverse], rad[inverse]
    w = prob.wall_ref + res.state.q[prob.n * dim:]
    lo, hi = w[0::2].copy(), w[1::2].copy()
    ci, cj, cf, co, cb = contact_list(x, rad, law, Es)
    wg, wi, wf, wo = wall_contact_list(x, rad, lo, hi, law, Es)
    record = {
        "converged": bool(res.converged), "reason": res.reason, "iterations": int(res.iterations),
        "max_residual": float(ev.residual), "stress_error": float(ev.stress_error),
        "stress_error_signed": float(np.mean(ev.wall_load / ev.wall_area) / pressure - 1.0),
        "mean_force": float(ev.mean_force), "enthalpy": float(ev.enthalpy),
        "elastic_energy": float(ev.energy), "n_rebuilds": int(res.n_rebuilds),
        "wall_time": time.perf_counter() - t0,
        "resumed_from_iteration": int(resumed_from),
        # largest overlap (grain-grain or grain-wall) over the mean diameter, where, and whether
        # it is past the contact law's small-strain validity (``overlap_warn``, logged by relax)
        "max_overlap_over_d": res.overlaps["max_overlap_over_d"],
        "max_overlap_contact": (res.overlaps["max_overlap_contact"] if order is None
                                else _renumbered(res.overlaps["max_overlap_contact"], order)),
        "overlap_warning": bool(res.overlaps["max_overlap_over_d"] > prm.overlap_warn),
        "grain_order": "cell-sorted" if order is not None else "input",
    }
    return CompactionResult(x, rad, lo, hi, pressure, law, Es,
                            {"i": ci, "j": cj, "force": cf, "overlap": co, "branch": cb},
                            {"grain": wg, "wall": wi, "force": wf, "overlap": wo},
                            ev.wall_load.copy(), ev.wall_area.copy(), record, res.history)


def compaction_dataset(r: CompactionResult, *, pressure_paper: float, pressure_unit: str):
    """The compaction as a self-describing xarray Dataset (units and long names on all)."""
    import xarray as xr

    dim = r.positions.shape[1]
    axes = ["x", "y", "z"][:dim]
    wall_names = [f"{a}{s}" for a in axes for s in ("lo", "hi")]
    L = "d (mean grain diameter)"
    F = "E d" if dim == 2 else "E d^2"
    ds = xr.Dataset(
        {
            "positions": (("grain", "axis"), r.positions, {"units": L, "long_name": "grain centre"}),
            "radii": (("grain",), r.radii, {"units": L, "long_name": "grain radius"}),
            "contact_i": (("contact",), r.contacts["i"], {"long_name": "first grain (i < j)"}),
            "contact_j": (("contact",), r.contacts["j"], {"long_name": "second grain"}),
            "contact_force": (("contact",), r.contacts["force"],
                              {"units": F, "long_name": "normal contact force (repulsive > 0)"}),
            "contact_overlap": (("contact",), r.contacts["overlap"],
                                {"units": L, "long_name": "overlap R_i + R_j - |x_j - x_i|"}),
            "contact_branch": (("contact", "axis"), r.contacts["branch"],
                               {"units": L, "long_name": "branch vector x_j - x_i"}),
            "wall_grain": (("wall_contact",), r.wall_contacts["grain"], {"long_name": "grain touching a wall"}),
            "wall_id": (("wall_contact",), r.wall_contacts["wall"],
                        {"long_name": "wall index: 2k lower, 2k+1 upper wall of axis k"}),
            "wall_contact_force": (("wall_contact",), r.wall_contacts["force"],
                                   {"units": F, "long_name": "grain-wall normal force"}),
            "wall_contact_overlap": (("wall_contact",), r.wall_contacts["overlap"],
                                     {"units": L, "long_name": "grain-wall overlap R - h"}),
            "box_lo": (("axis",), r.box_lo, {"units": L, "long_name": "lower wall positions"}),
            "box_hi": (("axis",), r.box_hi, {"units": L, "long_name": "upper wall positions"}),
            "wall_load": (("wall",), r.wall_load, {"units": F, "long_name": "total force on each wall"}),
            "wall_area": (("wall",), r.wall_area,
                          {"units": L if dim == 2 else "d^2", "long_name": "wall length (2D) / area (3D)"}),
            "history_residual": (("record",), np.asarray(r.history.get("residual", [])),
                                 {"long_name": "max per-grain force imbalance / mean contact force"}),
            "history_stress_error": (("record",), np.asarray(r.history.get("stress_error", [])),
                                     {"long_name": "max relative wall-stress error"}),
            "history_enthalpy": (("record",), np.asarray(r.history.get("enthalpy", [])),
                                 {"units": F + " d", "long_name": "enthalpy U + pV"}),
        },
        coords={
            "axis": ("axis", axes),
            "wall": ("wall", wall_names),
            "record": ("record", np.asarray(r.history.get("iteration", []), dtype=np.int64),
                       {"long_name": "FIRE iteration"}),
        },
    )
    ds.attrs.update({
        "dim": dim, "law": int(r.law), "Es_over_E": r.Es,
        "pressure": pressure_paper, "pressure_unit": pressure_unit,
        "pressure_over_E": r.pressure,
        **{k: (int(v) if isinstance(v, bool) else v) for k, v in r.record.items()},
    })
    return ds
