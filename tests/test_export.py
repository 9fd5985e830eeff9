"""The export for OVITO and ParaView: through Snakemake on smoke2d, `results/smoke2d/export/a/p1.xyz`
(+ .vtp) and `.../strain_free.xyz` are written, outside the default target, and read back to the
netCDF's values: the extended XYZ with ase (the format's reference reader), the VTK PolyData by
parsing its XML.  Every value is compared exactly (the files hold 17 significant digits)."""

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import ase.io
import numpy as np
import pytest
import xarray as xr
from conftest import ROOT, copy_workflow, dry_run, job_stats, run_snakemake

from mechtemp.analysis import export as X
from mechtemp.core import io
from mechtemp.core.provenance import sha256_file
from mechtemp.measure import coordination_summary

pytestmark = pytest.mark.slow  # the export through Snakemake

COMPACTION, PACKING = "results/smoke2d/export/a/p1", "results/smoke2d/export/a/strain_free"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    import shutil

    root = tmp_path_factory.mktemp("export")
    shutil.copytree(ROOT / "src/mechtemp", root / "pkg/mechtemp")  # with its numba cache
    wd = copy_workflow(root / "wf")
    r, _ = run_snakemake(
        wd, [COMPACTION + ".xyz", PACKING + ".xyz"], "-j1", env={"PYTHONPATH": str(root / "pkg")}, timeout=900
    )  # ~1 min: the packing, one compaction, two exports
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    return wd


def _vtp(path):
    """The VTP file parsed: {section: {name: array}}, counts, the provenance comment."""
    text = path.read_text()
    root = ET.fromstring(text)
    assert root.tag == "VTKFile" and root.get("type") == "PolyData"
    piece = root.find("PolyData/Piece")
    out = {"n_points": int(piece.get("NumberOfPoints")), "n_lines": int(piece.get("NumberOfLines"))}

    def arrays(node):
        res = {}
        for da in node.findall("DataArray"):
            dt = float if da.get("type").startswith("Float") else int
            a = np.array([dt(v) for v in (da.text or "").split()])
            nc = int(da.get("NumberOfComponents", "1"))
            res[da.get("Name") or "points"] = a.reshape(-1, nc) if nc > 1 else a
        return res

    for sec, node in (
        ("field", root.find("PolyData/FieldData")),
        ("point", piece.find("PointData")),
        ("cell", piece.find("CellData")),
        ("points", piece.find("Points")),
        ("lines", piece.find("Lines")),
    ):
        out[sec] = arrays(node)
    start = text.index("<!-- mechtemp provenance ") + len("<!-- mechtemp provenance ")
    out["provenance"] = json.loads(text[start : text.index(" -->", start)])
    return out


def _expected_grains(nc, ci, cj, f, branch, wg, wid, fw):
    """Per-grain values computed here from the netCDF arrays, independently of mechtemp.analysis.export."""
    x = nc.positions.values
    n, dim = x.shape
    net = np.zeros((n, 3))
    fsum = np.zeros(n)
    for a, b, fk, bk in zip(ci, cj, f, branch):
        u = np.zeros(3)
        u[:dim] = bk / np.linalg.norm(bk)
        net[a] -= fk * u
        net[b] += fk * u
        fsum[a] += fk
        fsum[b] += fk
    for g, w, fk in zip(wg, wid, fw):
        net[g, w // 2] += fk if w % 2 == 0 else -fk
        fsum[g] += fk
    contacts = np.array([np.sum(ci == k) + np.sum(cj == k) for k in range(n)])
    return net, fsum, contacts


def test_compaction_round_trips_to_the_netcdf(exported):
    nc = xr.load_dataset(exported / "results/smoke2d/compactions/a/p1.nc")
    x, n = nc.positions.values, nc.sizes["grain"]
    ci, cj, f = nc.contact_i.values, nc.contact_j.values, nc.contact_force.values
    branch = nc.contact_branch.values
    net, fsum, contacts = _expected_grains(
        nc, ci, cj, f, branch, nc.wall_grain.values, nc.wall_id.values, nc.wall_contact_force.values
    )
    rattlers = coordination_summary(
        x, nc.radii.values, nc.box_lo.values, nc.box_hi.values, ci, cj, wall_grain=nc.wall_grain.values
    )["rattlers"]
    # extended XYZ, read by ase
    a = ase.io.read(exported / (COMPACTION + ".xyz"), format="extxyz")
    assert len(a) == n and not a.pbc.any()
    assert np.array_equal(a.positions[:, :2], x) and np.all(a.positions[:, 2] == 0.0)
    assert np.array_equal(a.arrays["radius"], nc.radii.values)
    assert np.array_equal(a.arrays["grain"], np.arange(n))
    assert np.array_equal(a.arrays["contacts"], contacts)
    assert np.array_equal(a.arrays["wall_contacts"], np.bincount(nc.wall_grain.values, minlength=n))
    assert np.array_equal(a.arrays["rattler"], rattlers) and 0 < rattlers.sum() < n
    np.testing.assert_allclose(a.arrays["force"], net, rtol=0, atol=1e-15 * f.max())
    np.testing.assert_allclose(a.arrays["force_sum"], fsum, rtol=1e-14)
    # static equilibrium: the net force is the minimiser's residual
    assert np.abs(a.arrays["force"]).max() / f.mean() <= 1.01 * nc.attrs["max_residual"] + 1e-12
    assert np.array_equal(np.diag(a.cell.array)[:2], nc.box_hi.values - nc.box_lo.values)
    assert np.array_equal(a.info["Origin"][:2], nc.box_lo.values)
    assert a.info["pressure"] == nc.attrs["pressure"] == 1.0
    assert a.info["pressure_over_E"] == nc.attrs["pressure_over_E"]
    assert a.info["source_sha256"] == sha256_file(exported / "results/smoke2d/compactions/a/p1.nc")
    assert a.info["scene"] == "smoke2d" and a.info["state"] == "compaction" and a.info["force_unit"] == "E d"
    # VTK PolyData, parsed
    v = _vtp(exported / (COMPACTION + ".vtp"))
    assert v["n_points"] == n and v["n_lines"] == ci.size
    assert np.array_equal(v["points"]["points"][:, :2], x) and np.all(v["points"]["points"][:, 2] == 0)
    assert np.array_equal(v["lines"]["connectivity"].reshape(-1, 2), np.column_stack([ci, cj]))
    assert np.array_equal(v["lines"]["offsets"], 2 * np.arange(1, ci.size + 1))
    cell = v["cell"]
    assert np.array_equal(cell["force"], f) and np.array_equal(cell["overlap"], nc.contact_overlap.values)
    assert np.array_equal(cell["grain_i"], ci) and np.array_equal(cell["grain_j"], cj)
    assert np.array_equal(cell["branch"][:, :2], branch) and np.all(cell["branch"][:, 2] == 0)
    np.testing.assert_allclose(cell["normal"][:, :2], branch / np.linalg.norm(branch, axis=1)[:, None], rtol=1e-15)
    np.testing.assert_allclose(cell["force_over_mean"], f / f.mean(), rtol=1e-15)
    pt = v["point"]
    assert np.array_equal(pt["radius"], nc.radii.values) and np.array_equal(pt["contacts"], contacts)
    assert np.array_equal(pt["rattler"].astype(bool), rattlers)
    np.testing.assert_allclose(pt["force"], net, rtol=0, atol=1e-15 * f.max())
    assert np.array_equal(v["field"]["box_lo"][0, :2], nc.box_lo.values)
    assert np.array_equal(v["field"]["box_hi"][0, :2], nc.box_hi.values)
    assert v["field"]["pressure"][0] == 1.0
    # provenance: the sidecars, the VTP comment
    for side in (COMPACTION + ".xyz.json", COMPACTION + ".vtp.json"):
        prov = json.loads((exported / side).read_text())
        assert json.loads(prov["inputs_sha256"]) == {"results/smoke2d/compactions/a/p1.nc": a.info["source_sha256"]}
        assert {"code_version", "software_versions", "config_json", "source_provenance"} <= set(prov)
        assert json.loads(prov["source_provenance"])["config_json"] == nc.attrs["config_json"]
    assert v["provenance"]["inputs_sha256"] == prov["inputs_sha256"]


def test_strain_free_packing_round_trips_with_its_near_contacts(exported):
    nc = xr.load_dataset(exported / "results/smoke2d/packings/a.nc")
    x, r, n = nc.positions.values, nc.radii.values, nc.sizes["grain"]
    a = ase.io.read(exported / (PACKING + ".xyz"), format="extxyz")
    assert np.array_equal(a.positions[:, :2], x) and np.array_equal(a.arrays["radius"], r)
    assert a.info["state"] == "strain-free packing" and a.info["contact_gap"] == X.PACKING_CONTACT_GAP
    # contacts: every pair closer than the gap, found here by brute force
    gap = np.linalg.norm(x[:, None] - x[None], axis=2) - r[:, None] - r[None]
    i, j = np.nonzero(np.triu(gap < X.PACKING_CONTACT_GAP, 1))
    v = _vtp(exported / (PACKING + ".vtp"))
    assert np.array_equal(v["lines"]["connectivity"].reshape(-1, 2), np.column_stack([i, j]))
    np.testing.assert_allclose(v["cell"]["overlap"], -gap[i, j], rtol=0, atol=1e-13)
    assert i.size > n  # a jammed network (Z ~ 4), not an empty one
    assert np.all(v["cell"]["force"][gap[i, j] > 0] == 0.0) and np.all(v["cell"]["force"] >= 0)
    lo, hi = nc.box_lo.values, nc.box_hi.values
    walls = sum(
        ((x[:, k] - lo[k]) - r < X.PACKING_CONTACT_GAP).astype(int)
        + ((hi[k] - x[:, k]) - r < X.PACKING_CONTACT_GAP).astype(int)
        for k in range(2)
    )
    assert np.array_equal(a.arrays["wall_contacts"], walls)
    assert np.array_equal(a.arrays["contacts"], np.bincount(i, minlength=n) + np.bincount(j, minlength=n))


def test_export_is_not_part_of_the_default_target(exported):
    r, _ = dry_run(exported, [])
    assert r.returncode == 0, r.stderr[-3000:]
    assert not {k for k in job_stats(r.stdout) if k.startswith("export")}


def test_3d_state_and_atomic_write(tmp_path, monkeypatch):
    """A 3D state keeps its z; a failed write leaves neither the file nor a temporary."""
    rng = np.random.default_rng(0)
    x = rng.uniform(0.5, 3.5, (8, 3))
    i, j = np.array([0, 1, 2]), np.array([1, 2, 3])
    ds = xr.Dataset(
        {
            "positions": (("grain", "axis"), x),
            "radii": ("grain", np.full(8, 0.5)),
            "box_lo": ("axis", np.zeros(3)),
            "box_hi": ("axis", np.full(3, 4.0)),
            "contact_i": ("contact", i),
            "contact_j": ("contact", j),
            "contact_force": ("contact", [1e-3, 2e-3, 3e-3]),
            "contact_overlap": ("contact", [1e-4] * 3),
            "contact_branch": (("contact", "axis"), x[j] - x[i]),
            "wall_grain": ("wall", [4]),
            "wall_id": ("wall", [5]),
            "wall_contact_force": ("wall", [5e-4]),
        }
    )
    grains, contacts = X.export_state(ds, tmp_path / "s.xyz", tmp_path / "s.vtp", info={"pressure": 1.0})
    xyz_args, vtp_args = (grains, np.zeros(3), np.full(3, 4.0)), (grains, contacts, np.zeros(3), np.full(3, 4.0))
    a = ase.io.read(tmp_path / "s.xyz", format="extxyz")
    assert np.array_equal(a.positions, x) and np.array_equal(np.diag(a.cell.array), [4.0, 4.0, 4.0])
    assert a.arrays["force"][4, 2] == -5e-4 and a.arrays["wall_contacts"][4] == 1  # upper z wall pushes down
    assert _vtp(tmp_path / "s.vtp")["n_lines"] == 3

    def cut_short(self, text, *args, **kwargs):  # the disk fills half way through the write
        open(self, "w").write(text[: len(text) // 2])
        raise OSError("No space left on device")

    monkeypatch.setattr(Path, "write_text", cut_short)
    for write in (
        lambda: X.write_extxyz(tmp_path / "bad.xyz", *xyz_args),
        lambda: X.write_vtp(tmp_path / "bad.vtp", *vtp_args),
    ):
        with pytest.raises(OSError, match="No space"):
            write()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.vtp", "s.xyz"]


def test_figure_captions_on_the_built_smoke2d_state(exported):
    """The pictures of the real smoke2d packing (15 d wide) never call their region 30 d."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from test_figures import caption_lengths

    from mechtemp.analysis import pictures as PIC

    d = io.read_netcdf(exported / "results/smoke2d/compactions/a/p1.nc")
    c = PIC.picture_arrays(d)
    c.update(pressure=1.0, pressure_over_E=float(d.attrs["pressure_over_E"]), packing="a")
    box = c["box_hi"] - c["box_lo"]
    for fig in (
        PIC.plot_packings([c], region_size=30.0, scene="smoke2d", n_packings=1, pressure_unit="unit"),
        PIC.plot_force_networks([c], region_size=30.0, scene="smoke2d", n_packings=1, pressure_unit="unit"),
    ):
        lengths = caption_lengths(fig)
        assert lengths and max(lengths) <= box.max() + 0.05, lengths  # printed to 0.1 d
        plt.close(fig)
