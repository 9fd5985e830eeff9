"""The netCDF files follow the CF conventions as the CF checker reads them: a compaction, a
packing and a histogram file, written by the project's own dataset functions and writer, each
pass `cfchecks` (the cfchecker package) without an error.  The checker's standard-name, area-type
and region tables come from the web by default; the files use none of them, so empty tables are
given (the tests run offline).  Without cfchecker or the UDUNITS-2 library the checks are skipped;
the attribute checks that need neither always run."""

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mechtemp.analysis.histogram import histogram_dataset
from mechtemp.core import io
from mechtemp.core.provenance import CF_CONVENTIONS, provenance_attrs
from mechtemp.dem import contact as C
from mechtemp.dem.compaction import compact, compaction_dataset
from mechtemp.dem.deposition import Packing, packing_dataset
from mechtemp.dem.states import lattice_state

ES = 0.5494505494505495


def _compaction(dim):
    law = C.PAPER2D if dim == 2 else C.PAPER3D
    x, L, _ = lattice_state(dim, 3, law, 1e-3, ES)
    x = x + np.random.default_rng(1).normal(0, 1e-3, x.shape)  # a few FIRE steps, a history
    r = compact(x, np.full(len(x), 0.5), np.zeros(dim), np.full(dim, L), pressure=1e-3, law=law, Es=ES)
    assert r.record["converged"]
    unit = "unit (0.005 E)" if dim == 2 else "GPa"
    return compaction_dataset(r, pressure_paper=0.2 if dim == 2 else 0.2, pressure_unit=unit)


def _packing(dim):
    x, L, _ = lattice_state(dim, 3, C.PAPER2D if dim == 2 else C.PAPER3D, 1e-3, ES)
    pk = Packing(x, np.full(len(x), 0.5), np.zeros(dim), np.full(dim, L), {"dilation": 1e-6, "settled": True})
    return packing_dataset(pk, law="paper2d" if dim == 2 else "paper3d", Es=ES)


def _histograms(dim):
    rng = np.random.default_rng(3)
    forces = [[rng.exponential(p, 300), rng.exponential(p, 200)] for p in (1e-3, 1e-2)]
    ds = histogram_dataset(
        forces, [0.2, 2.0], x_max=4.0, n_bins=20, dim=dim, pressure_units="unit (0.005 E)" if dim == 2 else "GPa"
    )
    return ds.assign_coords(packing=("packing", ["a", "b"], {"long_name": "packing name (config key)"}))


FILES = {"compaction": _compaction, "packing": _packing, "histograms": _histograms}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("cf")
    out = {}
    for dim in (2, 3):
        for name, make in FILES.items():
            path = root / f"{name}{dim}d.nc"
            io.write_netcdf(make(dim), path, provenance_attrs({"what": name}, title=f"{name} {dim}D"))
            out[name, dim] = path
    return out


def _udunits_or_skip():
    pytest.importorskip("cfchecker")
    try:  # cfchecker's units package, which loads the UDUNITS-2 C library on import
        importlib.import_module("cfunits")
    except (ImportError, OSError, FileNotFoundError) as exc:
        pytest.skip(f"cfchecker needs the UDUNITS-2 library: {exc}")
    exe = shutil.which("cfchecks") or str(Path(sys.executable).parent / "cfchecks")
    if not Path(exe).exists():
        pytest.skip("the cfchecks command is not installed")
    return exe


def _tables(tmp_path):
    """Empty standard-name, area-type and region tables in the checker's XML formats."""
    std = tmp_path / "standard_names.xml"
    std.write_text(
        "<standard_name_table><version_number>0</version_number><last_modified>-</last_modified></standard_name_table>"
    )
    area, region = tmp_path / "area_types.xml", tmp_path / "regions.xml"
    for p in (area, region):
        p.write_text("<table><version_number>0</version_number><date>-</date></table>")
    return ["-s", str(std), "-a", str(area), "-r", str(region)]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", list(FILES))
def test_cf_checker_finds_no_error(written, tmp_path, name, dim):
    exe = _udunits_or_skip()
    r = subprocess.run([exe, *_tables(tmp_path), str(written[name, dim])], capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert "Traceback" not in out, out[-3000:]
    errors = [line for line in out.splitlines() if line.startswith("ERROR:")]
    assert not errors and "ERRORS detected: 0" in out, out[-3000:]
    assert "Using CF Checker Version" in out and CF_CONVENTIONS.replace("CF-", "") in out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", list(FILES))
def test_units_coordinates_and_bounds(written, name, dim):
    """What the checker checks, asserted directly: every unit a UDUNITS string (reduced ones "1",
    their scale in reduced_unit), a long_name on every coordinate, strings as char arrays."""
    import netCDF4

    with netCDF4.Dataset(written[name, dim]) as f:
        assert f.getncattr("Conventions") == CF_CONVENTIONS == "CF-1.8"
        for v in f.variables.values():
            assert "long_name" in v.ncattrs(), v.name
            if "units" in v.ncattrs():
                assert v.units in ("1", "GPa"), (v.name, v.units)
                if v.units == "1" and "reduced_unit" in v.ncattrs():
                    assert v.reduced_unit.split()[0] in ("d", "E", "unit", "d^2"), (v.name, v.reduced_unit)
            assert v.dtype is not str, f"{v.name}: a netCDF-4 string (the checker wants char arrays)"
    ds = xr.load_dataset(written[name, dim])
    force = "E d" if dim == 2 else "E d^2"
    if name == "compaction":
        assert ds["positions"].attrs["reduced_unit"] == "d (mean grain diameter)"
        assert ds["contact_force"].attrs == {
            "units": "1",
            "reduced_unit": force,
            "long_name": "normal contact force (repulsive > 0)",
        }
        assert ds["history_enthalpy"].attrs["reduced_unit"] == force + " d"
        assert list(ds["wall"].values) == [f"{a}{s}" for a in "xyz"[:dim] for s in ("lo", "hi")]
        assert list(ds["axis"].values) == list("xyz"[:dim])
        assert ds.sel(axis="x")["box_hi"].item() == ds["box_hi"].values[0]  # still an index
    if name == "histograms":
        e = np.linspace(0, 4, 21)
        assert ds["x"].attrs["bounds"] == "x_bounds"
        np.testing.assert_array_equal(ds["x_bounds"].values, np.column_stack([e[:-1], e[1:]]))
        assert list(ds["packing"].values) == ["a", "b"]
        assert ds["mean_force"].attrs["reduced_unit"] == force
        p = ds["pressure"].attrs
        assert (p["units"], p.get("reduced_unit")) == (("1", "unit (0.005 E)") if dim == 2 else ("GPa", None))
