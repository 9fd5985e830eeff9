"""Write LAMMPS's forces on a packing to an .npz (for the benchmark's same-work check).

Run with the LAMMPS venv's python:  engine_lammps_forces.py IN.npz OUT.npz PAIR
It uses the driver's own set-up (perf/lammps/run_lammps_fire.py, class ``Sim``):
pair style PAIR (``gran/hooke`` or ``granular``), walls ``fix wall/gran granular hooke``,
then ``run 0`` and gathers the per-atom forces in input order.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "lammps"))
import run_lammps_fire as drv  # noqa: E402

src, dst, pair = sys.argv[1:4]
d = drv.load_packing(src)
s = drv.Sim(d, argparse.Namespace(skin=0.3, threads=1, pair=pair, omp=False), walls="gran", pair=pair)
s.cmd("run 0")
np.savez(dst, force=s.forces())
s.close()
