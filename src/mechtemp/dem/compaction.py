"""Hydrostatic compaction (Sec. III A): the walls press a strain-free packing with stress p
until static equilibrium (:mod:`mechtemp.dem.minimize`), then every contact is recorded.

Protocol: every pressure of a scene starts from the same strain-free packing (the paper's
"compaction was performed by uniformly pressing the four sides ... by a given hydrostatic
stress").  A long run checkpoints its minimiser state atomically every
``checkpoint_every`` iterations and when it stops at ``max_iter``; a rerun resumes from the
checkpoint and produces a result bit-identical to an uninterrupted run (the Verlet rows are
sorted, so force sums do not depend on when the list was rebuilt).  A checkpoint is used only
by the same trajectory (:func:`trajectory_key`): the same start, law, pressure, E*, engine
settings (every field of :class:`CompactionParams` but the run control), FIRE parameters (every
field of the :class:`~mechtemp.dem.minimize.FireParams` the run uses), engine code and
numerical libraries.  The run-control settings (:data:`RUN_CONTROL`: ``max_iter``, the log,
history and checkpoint intervals, the overlap warning) are not part of it, so a run stopped at
``max_iter`` resumes with a larger one.

Packings of N >= ``sort_above`` grains (default 4,000: the paper's sizes; the smoke scenes and
the tests' packings keep their input order) are minimised with their grains renumbered in cell
order (:func:`mechtemp.dem.neighbours.cell_order`, computed from the input positions, so a
resumed run renumbers identically); every output is in the input's order.  The renumbering
changes the order of the force sums, hence the round-off, so such a run is not bit-identical to
an unsorted one.  The cell order pays from a few thousand grains on, where the grains' data
outgrow the cache (measured in docs/engine.md).
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from mechtemp.core.io import atomic_path
from mechtemp.core.provenance import code_hash, software_versions
from mechtemp.core.units import LENGTH_UNIT, force_unit, reduced_attrs
from mechtemp.dem.contact_lists import contact_list, wall_contact_list
from mechtemp.dem.minimize import FireParams, FireState, Problem, relax
from mechtemp.dem.neighbours import cell_order

log = logging.getLogger(__name__)


@dataclass
class CompactionParams:
    """Engine settings of a compaction.  The defaults are the config schema's (``engine:`` in
    workflow/schemas/config.schema.yaml; tests/test_reruns.py checks that they agree);
    ``sort_above`` is not a config key.

    Attributes
    ----------
    tol_force : float
        Largest per-grain force imbalance / f-bar at equilibrium.
    tol_stress : float
        Largest |sigma_wall - p| / p at equilibrium.
    max_iter : int
        FIRE iteration cap.
    skin : float
        Verlet skin [d].
    log_every : int
        A progress line every this many iterations.
    history_every : int
        Residual history sampled every this many iterations.
    checkpoint_every : int
        A checkpoint every this many iterations.
    overlap_warn : float
        Warn if the largest overlap exceeds this [d] (the contact law's validity).
    sort_above : int
        Renumber grains in cell order from this N (cache locality).
    """

    tol_force: float = 1e-8  # max per-grain force imbalance / f-bar
    tol_stress: float = 1e-6  # max |sigma_wall - p| / p
    max_iter: int = 20_000_000  # FIRE iteration cap
    skin: float = 0.3  # Verlet skin [d]
    log_every: int = 50_000  # progress line every this many iterations
    history_every: int = 1_000  # residual history sampling
    checkpoint_every: int = 200_000
    overlap_warn: float = 0.1  # warn if the largest overlap exceeds this [d] (law validity)
    sort_above: int = 4_000  # renumber grains in cell order from this N (cache locality)


# How a run stops and reports itself, not where it goes: no part of the checkpoint key, and in
# the workflow no rerun trigger (workflow/rules/common.smk passes the other engine keys as params).
RUN_CONTROL = ("max_iter", "log_every", "history_every", "checkpoint_every", "overlap_warn")
# The numerical libraries whose versions can change a trajectory's bits.
ENGINE_LIBRARIES = ("numpy", "numba", "llvmlite")


@dataclass
class CompactionResult:
    """A compaction at equilibrium (or where it stopped), in the input's grain order.

    Attributes
    ----------
    positions : ndarray, shape (N, D)
        Grain centres [d].
    radii : ndarray, shape (N,)
        Grain radii [d].
    box_lo, box_hi : ndarray, shape (D,)
        Wall planes [d].
    pressure : float
        Applied hydrostatic stress [E].
    law : int
        Contact law id.
    Es : float
        Reduced modulus E_* [E].
    contacts : dict
        Grain-grain contacts: i, j (Nc,), force (Nc,) [E d (2D), E d^2 (3D)], overlap (Nc,)
        [d], branch (Nc, D) [d].
    wall_contacts : dict
        Grain-wall contacts: grain, wall (Nw,), force (Nw,), overlap (Nw,) [d].
    wall_load : ndarray, shape (2D,)
        Total force on each wall [E d (2D), E d^2 (3D)].
    wall_area : ndarray, shape (2D,)
        Length (2D) or area (3D) of each wall [d^(D-1)].
    record : dict
        Convergence, residuals, energies, timings and overlap of the run (:func:`compact`).
    history : dict
        Sampled iteration, residual, stress_error and enthalpy.
    """

    positions: np.ndarray
    radii: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    pressure: float  # applied, units of E
    law: int
    Es: float
    contacts: dict  # i, j, force, overlap, branch
    wall_contacts: dict  # grain, wall, force, overlap
    wall_load: np.ndarray  # (2D,) total force on each wall
    wall_area: np.ndarray  # (2D,)
    record: dict = field(default_factory=dict)
    history: dict = field(default_factory=dict)


def _save_checkpoint(path: Path, state: FireState, history: dict, key: str, n_rebuilds: int = 0):
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                q=state.q,
                v=state.v,
                dt=state.dt,
                alpha=state.alpha,
                omega=state.omega,
                n_pos=state.n_pos,
                n_neg=state.n_neg,
                it=state.it,
                key=key,
                n_rebuilds=n_rebuilds,
                **{f"history_{k}": np.asarray(v) for k, v in history.items()},
            )


def trajectory_settings(params: CompactionParams) -> dict:
    """The fields of ``params`` that shape a trajectory: all but :data:`RUN_CONTROL`.

    Parameters
    ----------
    params : CompactionParams
        Engine settings.

    Returns
    -------
    dict
        Field name -> value, in the dataclass's order.
    """
    return {f.name: getattr(params, f.name) for f in fields(params) if f.name not in RUN_CONTROL}


def trajectory_key(
    positions,
    radii,
    box_lo,
    box_hi,
    *,
    pressure: float,
    law: int,
    Es: float,
    params: CompactionParams,
    extra: str = "",
    boundary: str = "walls",
    fire: FireParams | None = None,
) -> str:
    """SHA-256 of exactly what determines a compaction's trajectory: the start (positions,
    radii, walls), law, pressure (units of E), E*, every field of ``params`` but those of
    :data:`RUN_CONTROL` (read from the dataclass, so a new engine setting counts without a
    word here), the grain order, every field of the FIRE parameters the run uses, the engine's
    code (:func:`mechtemp.core.provenance.code_hash` of this module and what it imports) and the
    versions of :data:`ENGINE_LIBRARIES`; ``extra`` is the caller's.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres of the start [d].
    radii : array_like, shape (N,)
        Grain radii [d].
    box_lo, box_hi : array_like, shape (D,)
        Wall planes of the start [d].
    pressure : float
        Applied hydrostatic stress [E].
    law : int
        Contact law id.
    Es : float
        Reduced modulus E_* [E].
    params : CompactionParams
        Engine settings (those outside :data:`RUN_CONTROL` count).
    extra : str
        The caller's addition.
    boundary : {"walls", "periodic"}
        The container.
    fire : FireParams, optional
        The minimiser's parameters the run uses (default ``FireParams()``).

    Returns
    -------
    str
        The hex digest.
    """
    h = hashlib.sha256()
    for a in (positions, radii, box_lo, box_hi):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    versions = software_versions()
    what = {
        "pressure": float(pressure),
        "law": int(law),
        "Es": float(Es),
        **trajectory_settings(params),
        "cell_sorted": len(radii) >= params.sort_above,
        "fire": asdict(fire if fire is not None else FireParams()),
        "engine_code": code_hash(__name__),
        "libraries": {k: versions[k] for k in ENGINE_LIBRARIES},
        "extra": extra,
    }
    if boundary != "walls":  # (the walls' keys of existing checkpoints stay as they were)
        what["boundary"] = boundary
    h.update(json.dumps(what, sort_keys=True).encode())
    return h.hexdigest()


def _load_checkpoint(path: Path, key: str):
    """(state, history, Verlet rebuilds before the checkpoint), or (None, None, 0)."""
    try:
        with np.load(path) as z:
            if str(z["key"]) != key:
                log.warning(
                    "checkpoint %s was made by another trajectory (start, physics parameters, "
                    "engine code or library versions differ); ignoring it",
                    path,
                )
                return None, None, 0
            state = FireState(
                q=z["q"].copy(),
                v=z["v"].copy(),
                dt=float(z["dt"]),
                alpha=float(z["alpha"]),
                omega=float(z["omega"]),
                n_pos=int(z["n_pos"]),
                n_neg=int(z["n_neg"]),
                it=int(z["it"]),
            )
            hist = {k[len("history_") :]: list(z[k]) for k in z.files if k.startswith("history_")}
            rebuilds = int(z["n_rebuilds"]) if "n_rebuilds" in z.files else 0
        return state, hist, rebuilds
    except Exception as exc:  # a damaged checkpoint is never fatal: start again
        log.warning("cannot read checkpoint %s (%s); starting from the packing", path, exc)
        return None, None, 0


def _renumbered(where: str, order) -> str:
    """``"grains 3-17"`` / ``"grain 5 - wall y hi"`` of the cell-sorted run in input numbering."""
    import re

    return re.sub(
        r"\d+(?= - wall)|(?<=grains )\d+|(?<=-)\d+|(?<=grain )\d+", lambda m: str(int(order[int(m.group())])), where
    )


def compact(
    positions,
    radii,
    box_lo,
    box_hi,
    *,
    pressure: float,
    law: int,
    Es: float,
    params: CompactionParams | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_key: str = "",
    boundary: str = "walls",
    fire: FireParams | None = None,
) -> CompactionResult:
    """Press the packing with hydrostatic stress ``pressure`` (units of E) to equilibrium.

    Returns the result whether or not it converged: ``record["converged"]`` and
    ``record["reason"]`` say which (the workflow refuses to write an unconverged one).  With
    ``checkpoint``, resumes from that file if it holds this trajectory (:func:`trajectory_key`;
    ``checkpoint_key`` is folded into the key) and checkpoints every ``checkpoint_every``
    iterations and on stopping at ``max_iter``; the caller deletes the file once the result is
    kept.  Raises ValueError for a bad pressure or start and
    :class:`mechtemp.dem.minimize.DivergenceError` if the minimiser blows up.

    Parameters
    ----------
    positions : array_like, shape (N, D)
        Grain centres of the strain-free start [d].
    radii : array_like, shape (N,)
        Grain radii [d].
    box_lo, box_hi : array_like, shape (D,)
        Wall planes of the start [d].
    pressure : float
        Applied hydrostatic stress [E], > 0.
    law : int
        Contact law id (:func:`mechtemp.dem.contact.law_id`).
    Es : float
        Reduced modulus E_* [E].
    params : CompactionParams, optional
        Engine settings (default :class:`CompactionParams`).
    checkpoint : str or Path, optional
        Checkpoint file to resume from and write.
    checkpoint_key : str
        Folded into the checkpoint's :func:`trajectory_key`.
    boundary : {"walls", "periodic"}
        Force-controlled walls at ``box_lo``, ``box_hi`` (the paper's), or a periodic cell
        with those faces whose sides are the degrees of freedom (every normal stress = p).
    fire : FireParams, optional
        The minimiser's parameters (default ``FireParams()``); part of the checkpoint's key.

    Returns
    -------
    CompactionResult
        Positions, walls, contacts and the run's record.

    Raises
    ------
    ValueError
        If ``pressure`` is not positive or the start is invalid, or another argument is out of
        its range (:func:`mechtemp.dem.arguments.check_compact_arguments`: shapes, finite values,
        the law against the dimension of ``positions``, ``Es``, ``params``), naming it.
    TypeError
        If an argument is not a number where one is needed, naming it.
    mechtemp.dem.minimize.DivergenceError
        If the minimiser blows up.
    """
    from mechtemp.dem.arguments import check_compact_arguments  # the law by check_law, against the dimension

    check_compact_arguments(
        positions, radii, box_lo, box_hi, pressure=pressure, law=law, Es=Es, params=params, checkpoint=checkpoint
    )
    prm = params or CompactionParams()
    if not pressure > 0:
        raise ValueError(f"pressure must be > 0, got {pressure}")
    t0 = time.perf_counter()
    positions = np.asarray(positions, dtype=float)
    radii = np.asarray(radii, dtype=float)
    dim = positions.shape[1]
    walls = np.ravel(np.stack([np.asarray(box_lo, float), np.asarray(box_hi, float)], axis=1))
    ckpt = Path(checkpoint) if checkpoint else None
    key = (
        trajectory_key(
            positions,
            radii,
            box_lo,
            box_hi,
            pressure=pressure,
            law=law,
            Es=Es,
            params=prm,
            extra=checkpoint_key,
            boundary=boundary,
            fire=fire,
        )
        if ckpt is not None
        else ""
    )
    order = cell_order(positions) if len(radii) >= prm.sort_above else None
    if order is not None:
        positions, radii = positions[order], radii[order]
    prob = Problem(
        ref=positions, rad=radii, wall_ref=walls, law=law, Es=Es, pressure=pressure, skin=prm.skin, boundary=boundary
    )
    state = prev_hist = None
    prev_rebuilds = 0  # Verlet rebuilds before the checkpoint resumed from: n_rebuilds is cumulative
    if ckpt is not None and ckpt.exists():
        state, prev_hist, prev_rebuilds = _load_checkpoint(ckpt, key)
        if state is not None:
            log.info("resuming from checkpoint %s at iteration %d", ckpt, state.it)
    resumed_from = state.it if state is not None else 0

    def on_checkpoint(s, ev, hist, n_rebuilds):
        _save_checkpoint(ckpt, s, hist, key, prev_rebuilds + n_rebuilds)
        log.info("checkpoint written at iteration %d", s.it)

    res = relax(
        prob,
        tol_force=prm.tol_force,
        tol_stress=prm.tol_stress,
        max_iter=prm.max_iter,
        log_every=prm.log_every,
        history_every=prm.history_every,
        state=state,
        history=prev_hist,
        callback=on_checkpoint if ckpt else None,
        callback_every=prm.checkpoint_every,
        overlap_warn=prm.overlap_warn,
        params=fire,
    )
    if ckpt is not None and res.reason == "max_iter":
        # so that a rerun with a larger max_iter goes on from here; relax appends one record
        # after its loop, which an uninterrupted run does not have at this iteration
        on_checkpoint(res.state, res.evaluation, {k: list(v[:-1]) for k, v in res.history.items()}, res.n_rebuilds)
    ev = res.evaluation
    x = prob.positions(res.state.q)
    rad = prob.rad
    if order is not None:  # back to the input's grain numbering
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        x, rad = x[inverse], rad[inverse]
    w = prob.wall_ref + res.state.q[prob.n * dim :]
    lo, hi = w[0::2].copy(), w[1::2].copy()
    ci, cj, cf, co, cb = contact_list(x, rad, law, Es, cell=(lo, hi) if prob.periodic else None)
    wg, wi, wf, wo = wall_contact_list(x, rad, lo, hi, law, Es) if not prob.periodic else _no_wall_contacts()
    record = {
        "converged": bool(res.converged),
        "reason": res.reason,
        "iterations": int(res.iterations),
        "max_residual": float(ev.residual),
        "stress_error": float(ev.stress_error),
        "stress_error_signed": float(np.mean(ev.wall_load / ev.wall_area) / pressure - 1.0),
        "mean_force": float(ev.mean_force),
        "enthalpy": float(ev.enthalpy),
        "elastic_energy": float(ev.energy),
        "n_rebuilds": prev_rebuilds + int(res.n_rebuilds),
        "wall_time": time.perf_counter() - t0,
        "resumed_from_iteration": int(resumed_from),
        # largest overlap (grain-grain or grain-wall) over the mean diameter, where, and whether
        # it is past the contact law's small-strain validity (``overlap_warn``, logged by relax)
        "max_overlap_over_d": res.overlaps["max_overlap_over_d"],
        "max_overlap_contact": (
            res.overlaps["max_overlap_contact"]
            if order is None
            else _renumbered(res.overlaps["max_overlap_contact"], order)
        ),
        "overlap_warning": bool(res.overlaps["max_overlap_over_d"] > prm.overlap_warn),
        "overlap_warn": float(prm.overlap_warn),
        "grain_order": "cell-sorted" if order is not None else "input",
        "boundary": boundary,
    }
    return CompactionResult(
        x,
        rad,
        lo,
        hi,
        pressure,
        law,
        Es,
        {"i": ci, "j": cj, "force": cf, "overlap": co, "branch": cb},
        {"grain": wg, "wall": wi, "force": wf, "overlap": wo},
        ev.wall_load.copy(),
        ev.wall_area.copy(),
        record,
        res.history,
    )


def _no_wall_contacts():
    """The (empty) wall contacts of a periodic cell, typed as :func:`wall_contact_list`'s."""
    e = np.zeros(0, dtype=np.int64)
    return e, e.copy(), np.zeros(0), np.zeros(0)


def result_errors(r: CompactionResult, params: CompactionParams) -> list[str]:
    """Why a converged compaction is still no result ([] if none), each naming the config key
    to change: a wall stress off the applied pressure by more than ``tol_stress``, or no
    load-bearing network (every grain a rattler: the walls press nothing jammed).

    Parameters
    ----------
    r : CompactionResult
        A converged compaction.
    params : CompactionParams
        The settings it ran with (``tol_stress``).

    Returns
    -------
    list of str
        One message per reason; empty if the result is good.
    """
    from mechtemp.measure.network import find_rattlers

    out = []
    err = r.record["stress_error"]
    if not err <= params.tol_stress:
        out.append(
            f"the wall stress is off the applied pressure by {err:.3g} (relative), more than "
            f"engine.tol_stress = {params.tol_stress:g}; tighten engine.tol_stress"
        )
    dim, n = r.positions.shape[1], len(r.radii)
    if find_rattlers(n, r.contacts["i"], r.contacts["j"], dim, wall_grain=r.wall_contacts["grain"]).all():
        out.append(
            f"no load-bearing network: all {n} grains are rattlers (fewer than {dim + 1} contacts; "
            f"{len(r.contacts['i'])} grain-grain contacts in all); tighten engine.tol_force and "
            f"engine.tol_stress so that the walls jam the packing"
        )
    return out


def compaction_dataset(r: CompactionResult, *, pressure_paper: float, pressure_unit: str):
    """The compaction as a self-describing xarray Dataset (units and long names on all).

    Parameters
    ----------
    r : CompactionResult
        The compaction.
    pressure_paper : float
        The applied pressure in the paper's unit (attribute ``pressure``).
    pressure_unit : str
        The name of that unit (attribute ``pressure_unit``).

    Returns
    -------
    xarray.Dataset
        Grains, contacts, walls and history (the data contract of :mod:`mechtemp.measure`),
        with the run's record as attributes.
    """
    import xarray as xr

    from mechtemp.dem.deposition import face_name

    dim = r.positions.shape[1]
    boundary = r.record.get("boundary", "walls")
    axes = ["x", "y", "z"][:dim]
    wall_names = [f"{a}{s}" for a in axes for s in ("lo", "hi")]
    L = reduced_attrs(LENGTH_UNIT)
    F = reduced_attrs(force_unit(dim))
    area = reduced_attrs("d" if dim == 2 else "d^2")
    energy = reduced_attrs(force_unit(dim) + " d")
    ds = xr.Dataset(
        {
            "positions": (("grain", "axis"), r.positions, {**L, "long_name": "grain centre"}),
            "radii": (("grain",), r.radii, {**L, "long_name": "grain radius"}),
            "contact_i": (("contact",), r.contacts["i"], {"long_name": "first grain (i < j)"}),
            "contact_j": (("contact",), r.contacts["j"], {"long_name": "second grain"}),
            "contact_force": (
                ("contact",),
                r.contacts["force"],
                {**F, "long_name": "normal contact force (repulsive > 0)"},
            ),
            "contact_overlap": (
                ("contact",),
                r.contacts["overlap"],
                {**L, "long_name": "overlap R_i + R_j - |x_j - x_i|"},
            ),
            "contact_branch": (
                ("contact", "axis"),
                r.contacts["branch"],
                {**L, "long_name": "branch vector x_j - x_i"},
            ),
            "wall_grain": (("wall_contact",), r.wall_contacts["grain"], {"long_name": "grain touching a wall"}),
            "wall_id": (
                ("wall_contact",),
                r.wall_contacts["wall"],
                {"long_name": "wall index: 2k lower, 2k+1 upper wall of axis k"},
            ),
            "wall_contact_force": (
                ("wall_contact",),
                r.wall_contacts["force"],
                {**F, "long_name": "grain-wall normal force"},
            ),
            "wall_contact_overlap": (
                ("wall_contact",),
                r.wall_contacts["overlap"],
                {**L, "long_name": "grain-wall overlap R - h"},
            ),
            "box_lo": (("axis",), r.box_lo, {**L, "long_name": face_name(boundary, "lower")}),
            "box_hi": (("axis",), r.box_hi, {**L, "long_name": face_name(boundary, "upper")}),
            "wall_load": (("wall",), r.wall_load, {**F, "long_name": "total force on each wall"}),
            "wall_area": (
                ("wall",),
                r.wall_area,
                {**area, "long_name": "wall length (2D) / area (3D)"},
            ),
            "history_residual": (
                ("record",),
                np.asarray(r.history.get("residual", [])),
                {"long_name": "max per-grain force imbalance / mean contact force"},
            ),
            "history_stress_error": (
                ("record",),
                np.asarray(r.history.get("stress_error", [])),
                {"long_name": "max relative wall-stress error"},
            ),
            "history_enthalpy": (
                ("record",),
                np.asarray(r.history.get("enthalpy", [])),
                {**energy, "long_name": "enthalpy U + pV"},
            ),
        },
        coords={
            "axis": ("axis", axes, {"long_name": "Cartesian axis"}),
            "wall": ("wall", wall_names, {"long_name": "wall: lower (lo) and upper (hi) wall of each axis"}),
            "record": (
                "record",
                np.asarray(r.history.get("iteration", []), dtype=np.int64),
                {"units": "1", "long_name": "FIRE iteration"},
            ),
        },
    )
    ds.attrs.update(
        {
            "dim": dim,
            "boundary": boundary,
            "law": int(r.law),
            "Es_over_E": r.Es,
            "pressure": pressure_paper,
            "pressure_unit": pressure_unit,
            "pressure_over_E": r.pressure,
            **{k: (int(v) if isinstance(v, bool) else v) for k, v in r.record.items()},
        }
    )
    return ds
