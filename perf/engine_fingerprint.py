"""Bit-level fingerprint of the engine: deposits and compactions of small 2D and 3D packings.

Prints one line per state: what it is, its iteration / step counts and a SHA-256 of its
positions, box and contact forces.  Run it before and after a change that must not alter any
result (a refactor) and compare the two outputs; any differing line names the state that moved.
One numba thread, so that the order of floating-point sums is fixed:

    NUMBA_NUM_THREADS=1 python perf/engine_fingerprint.py > before.txt
    ... change ...
    NUMBA_NUM_THREADS=1 python perf/engine_fingerprint.py | diff before.txt -
"""

from __future__ import annotations

import hashlib

import numpy as np

from mechtemp.core.units import reduced_modulus
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.contact import law_id
from mechtemp.dem.deposition import PackingParams, make_packing

ES = reduced_modulus(1.0, 0.3)
SYSTEMS = {
    "2d quasistatic": dict(dim=2, n_grains=300, width=(15.0,), seed=11, law="paper2d"),
    "2d dynamic": dict(dim=2, n_grains=300, width=(15.0,), seed=11, law="paper2d", ke_tol=1e-6, strain_free="dynamic"),
    "3d dynamic": dict(
        dim=3,
        n_grains=300,
        width=(6.0, 6.0),
        seed=12,
        law="paper3d",
        polydispersity=0.0,
        phi_start=0.2,
        ke_tol=1e-4,
        max_time=3e4,
        strain_free="dynamic",
    ),
}
PRESSURES = (5e-6, 5e-2)  # [E]: 1e-3 and 10 units (2D) / ~1e-3 and 10 GPa (3D)


def digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def main():
    for name, kw in SYSTEMS.items():
        pk = make_packing(PackingParams(Es=ES, **kw))
        d = pk.diagnostics
        print(
            f"{name:15s} packing       steps {d['deposition_steps']:>7d}  relax {d['relax_iterations']:>7d}  "
            f"unload {d.get('unload_iterations_total', 0):>7d}  {digest(pk.positions, pk.box_lo, pk.box_hi)}"
        )
        for p in PRESSURES:
            r = compact(
                pk.positions,
                pk.radii,
                pk.box_lo,
                pk.box_hi,
                pressure=p,
                law=law_id(kw["law"], kw["dim"]),
                Es=ES,
                params=CompactionParams(log_every=0),
            )
            print(
                f"{name:15s} p={p:.0e} E  iterations {r.record['iterations']:>7d}  "
                f"{digest(r.positions, r.box_lo, r.box_hi, r.contacts['force'], r.wall_contacts['force'])}"
            )


if __name__ == "__main__":
    main()
