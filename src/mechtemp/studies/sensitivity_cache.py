"""The sensitivity study's cache: packings and compactions on disk, keyed by a hash of everything
they depend on (parameters and the engine's code version), with a lock beside each file so that
two jobs needing the same file compute it once (:mod:`mechtemp.studies.sensitivity`)."""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import logging
import time
from contextlib import contextmanager
from pathlib import Path

log = logging.getLogger(__name__)


def _hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:20]


@contextmanager
def _locked(path: Path):
    """Hold an exclusive lock beside ``path`` (two jobs needing the same file compute it once)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(str(path) + ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


class Cache:
    """Packings and compactions on disk, keyed by what they depend on; counts what it computed.

    Parameters
    ----------
    root : str or Path
        The cache directory.

    Attributes
    ----------
    made : dict
        Packings and compactions computed (not read from the cache), by kind.
    seconds : dict
        Their wall time [s], by kind.
    """

    def __init__(self, root):
        self.root = Path(root)
        self.made = {"packing": 0, "compaction": 0}
        self.seconds = {"packing": 0.0, "compaction": 0.0}

    def packing(self, prm):
        """(dataset, key) of the packing of PackingParams ``prm``.

        Parameters
        ----------
        prm : PackingParams
            The packing's parameters.

        Returns
        -------
        dataset : xarray.Dataset
            The packing (:func:`mechtemp.dem.deposition.packing_dataset`), made if not cached.
        key : str
            Its cache key.
        """
        from mechtemp.core.io import read_netcdf, write_netcdf
        from mechtemp.core.provenance import code_hash
        from mechtemp.dem.deposition import make_packing, packing_dataset

        params = dataclasses.asdict(prm)
        key = _hash({"packing": params, "code": code_hash("mechtemp.dem.deposition")})
        path = self.root / f"{prm.dim}d" / "packings" / f"{key}.nc"
        with _locked(path):
            if not path.exists():
                t0 = time.perf_counter()
                pk = make_packing(prm)
                write_netcdf(
                    packing_dataset(pk, law=prm.law, Es=prm.Es),
                    path,
                    {"params_json": json.dumps(params, sort_keys=True, default=str)},
                )
                self.made["packing"] += 1
                self.seconds["packing"] += time.perf_counter() - t0
                log.info(
                    "packing %s (seed %d, %d grains) made in %.1f s",
                    key,
                    prm.seed,
                    prm.n_grains,
                    time.perf_counter() - t0,
                )
            return read_netcdf(path), key

    def compaction(
        self,
        start,
        start_key,
        *,
        law: str,
        pressure_over_E: float,
        pressure_paper: float,
        pressure_unit: str,
        Es: float,
        engine: dict,
    ):
        """(dataset, key) of ``start`` (a packing or compaction dataset) pressed at ``pressure_over_E``.

        Parameters
        ----------
        start : xarray.Dataset
            The starting packing or compaction; its ``boundary`` attribute (walls if absent) is
            the compaction's.
        start_key : str
            Its cache key.
        law : str
            Contact law name.
        pressure_over_E : float
            Applied hydrostatic stress [E].
        pressure_paper : float
            The same in the paper's unit.
        pressure_unit : str
            The name of that unit.
        Es : float
            Reduced modulus E_* [E].
        engine : dict
            tol_force, tol_stress, skin and max_iter.

        Returns
        -------
        dataset : xarray.Dataset
            The compaction (:func:`mechtemp.dem.compaction.compaction_dataset`).
        key : str
            Its cache key.

        Raises
        ------
        RuntimeError
            If the compaction does not converge or is no result
            (:func:`mechtemp.dem.compaction.result_errors`).
        """
        from mechtemp.core.io import read_netcdf, write_netcdf
        from mechtemp.core.provenance import code_hash
        from mechtemp.dem.compaction import CompactionParams, compact, compaction_dataset, result_errors
        from mechtemp.dem.contact import law_id

        dim = int(start["positions"].shape[1])
        boundary = str(start.attrs.get("boundary", "walls"))  # the packing's, kept by its compactions
        what = {
            "start": start_key,
            "law": law,
            "p_E": pressure_over_E,
            "Es": Es,
            "engine": {k: engine[k] for k in ("tol_force", "tol_stress", "skin")},
            "code": code_hash("mechtemp.dem.compaction"),
        }
        if boundary != "walls":  # (the walled compactions' keys stay as they were)
            what["boundary"] = boundary
        key = _hash(what)
        path = self.root / f"{dim}d" / "compactions" / f"{key}.nc"
        with _locked(path):
            if not path.exists():
                prm = CompactionParams(
                    **{k: engine[k] for k in ("tol_force", "tol_stress", "skin", "max_iter")}, log_every=0
                )
                r = compact(
                    start["positions"].values,
                    start["radii"].values,
                    start["box_lo"].values,
                    start["box_hi"].values,
                    pressure=pressure_over_E,
                    law=law_id(law, dim),
                    Es=Es,
                    params=prm,
                    boundary=boundary,
                )
                bad = ([] if r.record["converged"] else [f"not converged ({r.record['reason']})"]) + result_errors(
                    r, prm
                )
                if bad:
                    raise RuntimeError(
                        f"sensitivity compaction {key} at {pressure_paper:g} {pressure_unit}: "
                        + "; ".join(bad)
                        + " (raise engine.max_iter)"
                    )
                write_netcdf(
                    compaction_dataset(r, pressure_paper=pressure_paper, pressure_unit=pressure_unit),
                    path,
                    {"params_json": json.dumps(what, sort_keys=True, default=str)},
                )
                self.made["compaction"] += 1
                self.seconds["compaction"] += r.record["wall_time"]
                log.info(
                    "compaction %s at %g %s: %d FIRE iterations, %.1f s",
                    key,
                    pressure_paper,
                    pressure_unit,
                    r.record["iterations"],
                    r.record["wall_time"],
                )
            return read_netcdf(path), key


def packing_params(study: dict, seed: int, overrides: dict):
    """PackingParams of the base protocol with ``overrides`` (a packing factor's level).

    Parameters
    ----------
    study : dict
        From :func:`study_config`.
    seed : int
        The packing's seed.
    overrides : dict
        PackingParams fields to change (the ``boundary`` factor's: ``boundary`` and ``width``).

    Returns
    -------
    PackingParams
        The parameters.
    """
    from mechtemp.core.units import reduced_modulus
    from mechtemp.dem.deposition import PackingParams

    dim, sysd = study["dim"], study["system"]
    names = {f.name for f in dataclasses.fields(PackingParams)}
    dep = {k: v for k, v in study["deposition"].items() if k in names}
    periodic = sysd.get("boundary", "walls") == "periodic"
    base = dict(
        dim=dim,
        n_grains=sysd["n_grains"],
        width=() if periodic else tuple(sysd["width"]),  # a periodic cell is sized by n_grains
        boundary=sysd.get("boundary", "walls"),
        polydispersity=sysd["polydispersity"],
        law=sysd["law"],
        Es=reduced_modulus(1.0, study["material"]["nu"]),
        seed=int(seed),
        phi_start=study["deposition"][f"phi_start_{dim}d"],
        **dep,
    )
    return PackingParams(**{**base, **overrides})


def load_over_E(study, load):
    """A study load in reduced units, and the name of its unit.

    Parameters
    ----------
    study : dict
        :func:`mechtemp.studies.sensitivity.study_config`'s dict (dim, material, pressure_unit_2d).
    load : float
        The load in the paper's units (2D: units of pressure_unit_2d E; 3D: GPa).

    Returns
    -------
    tuple of (float, str)
        The load over E, and the unit's name ("unit" or "GPa").
    """
    from mechtemp.core.units import pressure_to_reduced, pressure_unit_name

    dim = study["dim"]
    return (
        pressure_to_reduced(load, dim, E_GPa=study["material"]["E_GPa"], pressure_unit_2d=study["pressure_unit_2d"]),
        pressure_unit_name(dim, study["pressure_unit_2d"]),
    )
