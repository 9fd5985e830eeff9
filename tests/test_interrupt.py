"""Interrupted runs lose nothing: atomic writes, a compaction killed mid-way resumes to the
same result, corrupt or truncated inputs are named."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import xarray as xr

from mechtemp.core import io
from mechtemp.dem.compaction import CompactionParams, compact
from mechtemp.dem.contact import PAPER2D
from mechtemp.dem.deposition import PackingParams, make_packing, packing_dataset

pytestmark = pytest.mark.slow  # killed and resumed runs through Snakemake

ES = 0.5494505494505495


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.nc"

    class Boom(xr.Dataset):
        __slots__ = ()

        def to_netcdf(self, path, **kw):
            open(path, "wb").write(b"half a file")
            raise KeyboardInterrupt("killed mid-write")

    with pytest.raises(KeyboardInterrupt):
        io.write_netcdf(Boom({"a": ("x", np.arange(3.0))}), target)
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary left behind either


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_corrupt_netcdf_is_named(tmp_path, damage):
    good = tmp_path / "packing.nc"
    io.write_netcdf(xr.Dataset({"positions": (("grain", "axis"), np.zeros((4, 2)))}), good)
    data = good.read_bytes()
    good.write_bytes(data[: len(data) // 3] if damage == "truncate" else b"\x00" * len(data))
    with pytest.raises(ValueError, match="packing.nc"):
        io.read_netcdf(good)
    with pytest.raises(FileNotFoundError, match="missing.nc"):
        io.read_netcdf(tmp_path / "missing.nc")


def test_missing_variable_is_named(tmp_path):
    f = tmp_path / "c.nc"
    io.write_netcdf(xr.Dataset({"radii": ("grain", np.ones(3))}), f)
    with pytest.raises(ValueError, match=r"c.nc lacks required variables \['positions'\]"):
        io.read_netcdf(f, required_vars=("positions", "radii"))


RUN = textwrap.dedent("""
    import sys, time
    import xarray as xr
    from mechtemp.dem.compaction import CompactionParams, compact
    ds = xr.load_dataset(sys.argv[1])
    prm = CompactionParams(checkpoint_every=300, history_every=100, log_every=0)
    compact(ds.positions.values, ds.radii.values, ds.box_lo.values, ds.box_hi.values,
            pressure=5e-4, law=0, Es=0.5494505494505495, params=prm,
            checkpoint=sys.argv[2], checkpoint_key="k")
    print("finished", flush=True)
""")


def test_killed_compaction_resumes_to_the_uninterrupted_result(tmp_path):
    # the dynamic strain-free packing: its compaction must re-jam it, thousands of iterations,
    # long enough to be killed after its first checkpoint (from the quasi-static one it ends in ~10^2)
    pk = make_packing(
        PackingParams(
            dim=2, n_grains=120, width=(8.0,), seed=5, law="paper2d", Es=ES, strain_free="dynamic", ke_tol=1e-6
        )
    )
    pfile = tmp_path / "packing.nc"
    io.write_netcdf(packing_dataset(pk, law="paper2d", Es=ES), pfile)
    ck = tmp_path / "ck.npz"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    proc = subprocess.Popen(
        [sys.executable, "-c", RUN, str(pfile), str(ck)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 300
    while not ck.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    out, _ = proc.communicate()
    if "finished" in out:
        pytest.skip("the compaction finished before it could be killed")
    assert ck.exists(), "no checkpoint was written before the kill"
    with np.load(ck) as z:
        killed_at = int(z["it"])
    assert killed_at > 0
    prm = CompactionParams(checkpoint_every=300, history_every=100, log_every=0)
    kw = dict(pressure=5e-4, law=PAPER2D, Es=ES, params=prm)
    ds = xr.load_dataset(pfile)
    args = (ds.positions.values, ds.radii.values, ds.box_lo.values, ds.box_hi.values)
    resumed = compact(*args, checkpoint=ck, checkpoint_key="k", **kw)
    fresh = compact(*args, **kw)
    assert resumed.record["resumed_from_iteration"] == killed_at
    assert resumed.record["converged"] and fresh.record["converged"]
    assert resumed.record["iterations"] == fresh.record["iterations"]
    assert np.array_equal(resumed.positions, fresh.positions)
    assert np.array_equal(resumed.contacts["force"], fresh.contacts["force"])
    assert np.array_equal(resumed.box_hi, fresh.box_hi)


def test_outputs_get_ordinary_file_permissions(tmp_path):
    f = tmp_path / "t.txt"
    io.write_text("x", f)
    umask = os.umask(0)
    os.umask(umask)
    assert (f.stat().st_mode & 0o777) == (0o666 & ~umask)
