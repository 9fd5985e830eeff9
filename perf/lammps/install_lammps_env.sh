#!/usr/bin/env bash
# Create (or reuse) a benchmark-only virtual environment with the LAMMPS PyPI wheel.
#
#   bash perf/lammps/install_lammps_env.sh            # -> /tmp/venv-lammps
#   LAMMPS_VENV=/some/where bash perf/lammps/install_lammps_env.sh
#
# The venv is deliberately OUTSIDE the repository: LAMMPS is only the reference
# for the performance comparison, never a dependency of the project itself.
# Idempotent: an existing venv is reused, pip only installs what is missing.
set -euo pipefail

VENV="${LAMMPS_VENV:-/tmp/venv-lammps}"
PY="${PYTHON:-python3}"
# Pin the wheel that was validated (override with LAMMPS_SPEC="lammps[mpi]" for latest).
SPEC="${LAMMPS_SPEC:-lammps[mpi]==2025.7.22.4.0}"

if [ ! -x "$VENV/bin/python" ]; then
    echo "[install_lammps_env] creating venv $VENV"
    "$PY" -m venv "$VENV"
fi

if "$VENV/bin/python" -c "import lammps, numpy" 2>/dev/null; then
    echo "[install_lammps_env] lammps and numpy already installed in $VENV"
else
    echo "[install_lammps_env] installing $SPEC numpy"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "$SPEC" numpy
fi

# The wheel's liblammps.so links libmpi.so.12, which the mpich wheel puts in $VENV/lib.
export LD_LIBRARY_PATH="$VENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

"$VENV/bin/python" - <<'PYEOF'
import os, tempfile
import lammps
log = os.path.join(tempfile.mkdtemp(prefix="lammps_ver_"), "log.lammps")
lmp = lammps.lammps(cmdargs=["-log", log, "-screen", "none", "-nocite"])
lmp.flush_buffers()
head = open(log).readline().strip()
print("LAMMPS version:", head, "=", lmp.version())
print("OpenMP/accelerators:", lmp.accelerator_config)
print("GRANULAR package:", lmp.has_package("GRANULAR"), " OPENMP package:", lmp.has_package("OPENMP"))
pairs = sorted(lmp.available_styles("pair"))
print("pair styles (%d):" % len(pairs))
print("  " + " ".join(pairs))
print("granular pair styles:", " ".join(p for p in pairs if "gran" in p))
print("granular wall fixes:", " ".join(f for f in sorted(lmp.available_styles("fix")) if "wall/gran" in f))
print("min styles:", " ".join(sorted(lmp.available_styles("minimize"))))
lmp.close()
os.remove(log); os.rmdir(os.path.dirname(log))
PYEOF
echo "[install_lammps_env] done. Use: LD_LIBRARY_PATH=$VENV/lib $VENV/bin/python perf/lammps/run_lammps_fire.py --help"
