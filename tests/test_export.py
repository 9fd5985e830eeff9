"""The export for OVITO and ParaView: through Snakemake on smoke2d, `results/smoke2d/export/a/p1.xyz`
(+ .vtp, + .gsd) and `.../strain_free.xyz` (+ .gsd) are written, outside the default target, and
the smoke3d strain-free packing likewise; each is read back to the netCDF's values: the extended
XYZ with ase (the format's reference reader) and OVITO, the VTK PolyData by parsing its XML and
with VTK's own reader, the GSD with gsd and OVITO.  Every value is compared exactly (the files
hold 17 significant digits, or float64), except OVITO's float32 radii."""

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
PACKING_3D = "results/smoke3d/export/a/strain_free"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    import shutil

    root = tmp_path_factory.mktemp("export")
    shutil.copytree(ROOT / "src/mechtemp", root / "pkg/mechtemp")  # with its numba cache
    wd = copy_workflow(root / "wf")
    targets = [COMPACTION + ".xyz", COMPACTION + ".gsd", PACKING + ".xyz", PACKING + ".gsd", PACKING_3D + ".xyz"]
    r, _ = run_snakemake(
        wd, targets, "-j1", env={"PYTHONPATH": str(root / "pkg")}, timeout=900
    )  # ~2 min: two packings, one compaction, six exports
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
            res[da.get("Name")] = a.reshape(-1, nc) if nc > 1 else a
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
    assert "force" not in a.arrays  # the residual is not OVITO's Force
    np.testing.assert_allclose(a.arrays["residual_force"], net, rtol=0, atol=1e-15 * f.max())
    np.testing.assert_allclose(a.arrays["force_sum"], fsum, rtol=1e-14)
    # static equilibrium: the net force is the minimiser's residual
    assert np.abs(a.arrays["residual_force"]).max() / f.mean() <= 1.01 * nc.attrs["max_residual"] + 1e-12
    assert np.array_equal(np.diag(a.cell.array)[:2], nc.box_hi.values - nc.box_lo.values)
    assert np.array_equal(a.info["Origin"][:2], nc.box_lo.values)
    assert a.info["pressure"] == nc.attrs["pressure"] == 1.0
    assert a.info["pressure_over_E"] == nc.attrs["pressure_over_E"]
    assert a.info["source_sha256"] == sha256_file(exported / "results/smoke2d/compactions/a/p1.nc")
    assert a.info["scene"] == "smoke2d" and a.info["state"] == "compaction" and a.info["force_unit"] == "E d"
    # VTK PolyData, parsed
    v = _vtp(exported / (COMPACTION + ".vtp"))
    assert v["n_points"] == n and v["n_lines"] == ci.size
    assert np.array_equal(v["points"]["Points"][:, :2], x) and np.all(v["points"]["Points"][:, 2] == 0)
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
    np.testing.assert_allclose(pt["residual_force"], net, rtol=0, atol=1e-15 * f.max())
    assert not set(pt) & set(cell)  # no name is both a point and a cell array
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


def _closed_at_the_last_stage(nc):
    """The contacts of the last unloading stage, found here by brute force: the strain-free
    packing compressed back by its recorded dilation, then every overlapping pair and grain-wall
    pair; and the gaps of the pairs in the strain-free packing itself."""
    x, r = nc.positions.values, nc.radii.values
    lo, hi, eps = nc.box_lo.values, nc.box_hi.values, float(nc.attrs["dilation"])
    c = 0.5 * (lo + hi)
    x0, lo0, hi0 = c + (x - c) / (1 + eps), c + (lo - c) / (1 + eps), c + (hi - c) / (1 + eps)
    overlap0 = r[:, None] + r[None] - np.linalg.norm(x0[:, None] - x0[None], axis=2)
    i, j = np.nonzero(np.triu(overlap0 > 0, 1))
    walls = sum(
        ((x0[:, k] - lo0[k]) < r).astype(int) + ((hi0[k] - x0[:, k]) < r).astype(int) for k in range(x.shape[1])
    )
    gap = np.linalg.norm(x[:, None] - x[None], axis=2) - r[:, None] - r[None]
    return i, j, walls, gap


@pytest.mark.parametrize("scene, stem", [("smoke2d", PACKING), ("smoke3d", PACKING_3D)])
def test_strain_free_packing_exports_the_contacts_its_dilation_opened(exported, scene, stem):
    """2D and 3D: the exported contacts are those of the last unloading stage (the dilation
    opened them by gaps of ~5e-6 d in 2D, ~1e-3 d in 3D, where a fixed 1e-5 d finds none)."""
    nc = xr.load_dataset(exported / f"results/{scene}/packings/a.nc")
    x, r, n, dim = nc.positions.values, nc.radii.values, nc.sizes["grain"], nc.sizes["axis"]
    a = ase.io.read(exported / (stem + ".xyz"), format="extxyz")
    assert np.array_equal(a.positions[:, :dim], x) and np.array_equal(a.arrays["radius"], r)
    assert a.info["state"] == "strain-free packing" and a.info["dilation"] == nc.attrs["dilation"] > 0
    i, j, walls, gap = _closed_at_the_last_stage(nc)
    v = _vtp(exported / (stem + ".vtp"))
    assert np.array_equal(v["lines"]["connectivity"].reshape(-1, 2), np.column_stack([i, j]))
    np.testing.assert_allclose(v["cell"]["overlap"], -gap[i, j], rtol=0, atol=1e-13)
    assert i.size > n * dim / 2 * 0.8  # a jammed network (Z ~ 2D), not an empty one
    assert np.all(gap[i, j] > 0) and np.all(v["cell"]["force"] == 0.0)  # strain-free: every contact open
    if dim == 3:
        assert gap[i, j].min() > 1e-5  # the fixed 1e-5 d of the past would have found no contact
    assert np.array_equal(a.arrays["wall_contacts"], walls)
    assert np.array_equal(a.arrays["contacts"], np.bincount(i, minlength=n) + np.bincount(j, minlength=n))
    assert 0 < a.arrays["rattler"].sum() < 0.2 * n


def test_a_packing_without_contacts_is_refused_and_nothing_written(tmp_path):
    """Grains apart by more than the dilation opened (a packing that lost its contacts): no file."""
    x = np.array([[1.0, 1.0], [2.1, 1.0], [1.0, 2.1], [2.1, 2.1]])
    ds = xr.Dataset(
        {
            "positions": (("grain", "axis"), x),
            "radii": ("grain", np.full(4, 0.5)),
            "box_lo": ("axis", [0.5 - 1e-7, 0.5 - 1e-7]),
            "box_hi": ("axis", [2.7, 2.7]),
        },
        attrs={"dim": 2, "law": "paper2d", "Es_over_E": 0.55, "dilation": 1e-6},
    )
    with pytest.raises(ValueError, match=r"no grain-grain contact among 4 grains.*gap of 1\.000e-01 d"):
        X.export_state(ds, tmp_path / "s.xyz", tmp_path / "s.vtp", gsd_path=tmp_path / "s.gsd")
    assert list(tmp_path.iterdir()) == []
    ds.attrs["dilation"] = 0.1  # gaps of 0.1 d at centre distance 1.1 d: closed at the last stage
    grains, contacts = X.export_state(ds, tmp_path / "s.xyz")
    assert np.array_equal(contacts["grain_i"], [0, 0, 1, 2]) and np.array_equal(contacts["grain_j"], [1, 2, 3, 3])
    assert np.array_equal(grains["wall_contacts"], [2, 1, 1, 0])  # the lower walls, 1e-7 d away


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
    assert a.arrays["residual_force"][4, 2] == -5e-4 and a.arrays["wall_contacts"][4] == 1  # upper z wall pushes down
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


# ------------------------------------------------------------------ the field's own readers
def _compaction(exported):
    nc = xr.load_dataset(exported / "results/smoke2d/compactions/a/p1.nc")
    net, fsum, contacts = _expected_grains(
        nc,
        nc.contact_i.values,
        nc.contact_j.values,
        nc.contact_force.values,
        nc.contact_branch.values,
        nc.wall_grain.values,
        nc.wall_id.values,
        nc.wall_contact_force.values,
    )
    rattlers = coordination_summary(
        nc.positions.values,
        nc.radii.values,
        nc.box_lo.values,
        nc.box_hi.values,
        nc.contact_i.values,
        nc.contact_j.values,
        wall_grain=nc.wall_grain.values,
    )["rattlers"]
    return nc, net, fsum, contacts, rattlers


def test_gsd_reads_back_exactly(exported):
    """gsd's HOOMD reader: the grains, the 2D box, the contacts as bonds with their forces."""
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    nc, net, fsum, contacts, rattlers = _compaction(exported)
    x, r, lo, hi = nc.positions.values, nc.radii.values, nc.box_lo.values, nc.box_hi.values
    ci, cj, f = nc.contact_i.values, nc.contact_j.values, nc.contact_force.values
    with gsd_hoomd.open(exported / (COMPACTION + ".gsd")) as traj:
        assert len(traj) == 1
        fr = traj[0]
    n = nc.sizes["grain"]
    assert fr.configuration.dimensions == 2
    assert np.array_equal(fr.configuration.box, [*(hi - lo), 0.0, 0.0, 0.0, 0.0])  # 2D: Lz = 0
    c = 0.5 * (lo + hi)
    assert fr.particles.N == n and np.array_equal(fr.particles.position[:, :2], x - c)
    assert np.all(fr.particles.position[:, 2] == 0.0)
    assert np.all(np.abs(fr.particles.position[:, :2]) <= 0.5 * (hi - lo))  # inside the centred box
    assert np.array_equal(fr.particles.diameter, 2 * r) and fr.particles.types == ["grain"]
    assert fr.bonds.N == ci.size and fr.bonds.types == ["contact"]
    assert np.array_equal(fr.bonds.group, np.column_stack([ci, cj]))
    log = fr.log
    assert np.array_equal(log["bonds/force"], f) and np.array_equal(log["bonds/overlap"], nc.contact_overlap.values)
    np.testing.assert_allclose(log["bonds/force_over_mean"], f / f.mean(), rtol=1e-15)
    assert np.array_equal(log["particles/contacts"], contacts)
    assert np.array_equal(log["particles/rattler"].astype(bool), rattlers)
    assert np.array_equal(log["particles/wall_contacts"], np.bincount(nc.wall_grain.values, minlength=n))
    np.testing.assert_allclose(log["particles/residual_force"], net, rtol=0, atol=1e-15 * f.max())
    np.testing.assert_allclose(log["particles/force_sum"], fsum, rtol=1e-14)
    assert np.array_equal(log["box_lo"], lo) and np.array_equal(log["box_hi"], hi)
    assert log["pressure"][0] == nc.attrs["pressure"] and log["pressure_over_E"][0] == nc.attrs["pressure_over_E"]
    prov = json.loads((exported / (COMPACTION + ".gsd.json")).read_text())
    assert json.loads(prov["inputs_sha256"]) == {
        "results/smoke2d/compactions/a/p1.nc": sha256_file(exported / "results/smoke2d/compactions/a/p1.nc")
    }


def test_ovito_reads_the_gsd_with_its_bonds(exported):
    """OVITO: particle count, radii, every property, the box and its 2D flag, bonds = contacts."""
    pytest.importorskip("ovito")
    from ovito.io import import_file

    nc, net, fsum, contacts, rattlers = _compaction(exported)
    x, r, lo, hi = nc.positions.values, nc.radii.values, nc.box_lo.values, nc.box_hi.values
    ci, cj, f = nc.contact_i.values, nc.contact_j.values, nc.contact_force.values
    data = import_file(str(exported / (COMPACTION + ".gsd"))).compute()
    p = data.particles
    assert p.count == nc.sizes["grain"]
    assert {"Position", "Radius", "contacts", "wall_contacts", "rattler", "residual_force", "force_sum"} <= set(p)
    assert "Force" not in p  # the residual is named as one
    np.testing.assert_allclose(np.asarray(p["Radius"]), r, rtol=2e-7)  # OVITO keeps radii as float32
    np.testing.assert_array_equal(np.asarray(p["Position"])[:, :2], x - 0.5 * (lo + hi))
    assert np.array_equal(np.asarray(p["contacts"]), contacts)
    assert np.array_equal(np.asarray(p["rattler"]).astype(bool), rattlers)
    np.testing.assert_allclose(np.asarray(p["residual_force"]), net, rtol=0, atol=1e-15 * f.max())
    np.testing.assert_allclose(np.asarray(p["force_sum"]), fsum, rtol=1e-14)
    assert data.cell.is2D
    cell = np.asarray(data.cell[...])
    assert np.array_equal(np.diag(cell)[:2], hi - lo) and np.array_equal(cell[:2, 3], -0.5 * (hi - lo))
    b = p.bonds
    assert b.count == ci.size
    assert np.array_equal(np.asarray(b.topology), np.column_stack([ci, cj]))
    assert np.array_equal(np.asarray(b["force"]), f)
    assert np.array_equal(np.asarray(b["overlap"]), nc.contact_overlap.values)
    np.testing.assert_allclose(np.asarray(b["force_over_mean"]), f / f.mean(), rtol=1e-15)
    assert data.attributes["pressure"] == nc.attrs["pressure"]
    # the strain-free packing: its contacts are bonds too (open: force 0)
    pk = import_file(str(exported / (PACKING + ".gsd"))).compute()
    i, j, _, _ = _closed_at_the_last_stage(xr.load_dataset(exported / "results/smoke2d/packings/a.nc"))
    assert np.array_equal(np.asarray(pk.particles.bonds.topology), np.column_stack([i, j]))
    assert np.all(np.asarray(pk.particles.bonds["force"]) == 0.0)


def test_ovito_reads_the_xyz_without_a_force_property(exported):
    pytest.importorskip("ovito")
    from ovito.io import import_file

    nc, net, fsum, contacts, rattlers = _compaction(exported)
    p = import_file(str(exported / (COMPACTION + ".xyz"))).compute().particles
    assert p.count == nc.sizes["grain"] and "Force" not in p
    np.testing.assert_allclose(np.asarray(p["Radius"]), nc.radii.values, rtol=2e-7)  # float32 in OVITO
    assert np.array_equal(np.asarray(p["contacts"]), contacts)
    assert np.array_equal(np.asarray(p["rattler"]).astype(bool), rattlers)
    np.testing.assert_allclose(np.asarray(p["residual_force"]), net, rtol=0, atol=1e-15 * nc.contact_force.values.max())


def test_vtk_reads_the_vtp(exported):
    """VTK's own XML reader: points = grains, lines = contacts, every array as written."""
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    nc, net, fsum, contacts, rattlers = _compaction(exported)
    ci, cj, f = nc.contact_i.values, nc.contact_j.values, nc.contact_force.values
    rd = vtk.vtkXMLPolyDataReader()
    rd.SetFileName(str(exported / (COMPACTION + ".vtp")))
    rd.Update()
    pd = rd.GetOutput()
    assert pd.GetNumberOfPoints() == nc.sizes["grain"] and pd.GetNumberOfLines() == ci.size
    assert pd.GetNumberOfCells() == ci.size and pd.GetPoints().GetData().GetName() == "Points"
    pts = vtk_to_numpy(pd.GetPoints().GetData())
    assert np.array_equal(pts[:, :2], nc.positions.values) and np.all(pts[:, 2] == 0)
    lines = vtk_to_numpy(pd.GetLines().GetConnectivityArray()).reshape(-1, 2)
    assert np.array_equal(lines, np.column_stack([ci, cj]))

    def arrays(d):
        return {d.GetArrayName(k): vtk_to_numpy(d.GetArray(k)) for k in range(d.GetNumberOfArrays())}

    pt, cell, field = arrays(pd.GetPointData()), arrays(pd.GetCellData()), arrays(pd.GetFieldData())
    assert set(pt) == {"radius", "grain", "contacts", "wall_contacts", "rattler", "residual_force", "force_sum"}
    assert set(cell) == {"force", "force_over_mean", "overlap", "normal", "branch", "grain_i", "grain_j"}
    assert np.array_equal(pt["radius"], nc.radii.values) and np.array_equal(pt["contacts"], contacts)
    assert np.array_equal(pt["rattler"].astype(bool), rattlers)
    np.testing.assert_allclose(pt["residual_force"][:, :2], net[:, :2], rtol=0, atol=1e-15 * f.max())
    assert np.array_equal(cell["force"], f) and np.array_equal(cell["overlap"], nc.contact_overlap.values)
    assert np.array_equal(cell["grain_i"], ci) and np.array_equal(cell["grain_j"], cj)
    assert field["pressure"][0] == nc.attrs["pressure"] and np.array_equal(field["box_lo"][0, :2], nc.box_lo.values)


def test_gsd_of_a_3d_state(tmp_path):
    """A 3D state: dimensions 3, the box's three edges, z kept; a failed write leaves nothing."""
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    x = np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [0.5, 1.5, 0.5]])
    s = {
        "positions": x,
        "radii": np.full(3, 0.5),
        "box_lo": np.zeros(3),
        "box_hi": np.array([2.0, 3.0, 4.0]),
        "contact_i": np.array([0, 0]),
        "contact_j": np.array([1, 2]),
        "contact_force": np.array([1e-3, 3e-3]),
        "contact_overlap": np.array([1e-4, 2e-4]),
        "contact_branch": x[[1, 2]] - x[0],
        "wall_grain": np.array([0]),
        "wall_id": np.array([4]),
        "wall_contact_force": np.array([2e-3]),
    }
    g, c = X.grain_table(s), X.contact_table(s)
    X.write_gsd(tmp_path / "s.gsd", g, c, s["box_lo"], s["box_hi"], {"pressure": 10.0})
    with gsd_hoomd.open(tmp_path / "s.gsd") as t:
        fr = t[0]
    assert fr.configuration.dimensions == 3 and np.array_equal(fr.configuration.box, [2, 3, 4, 0, 0, 0])
    assert np.array_equal(fr.particles.position, x - [1.0, 1.5, 2.0])
    np.testing.assert_allclose(fr.log["bonds/force_over_mean"], [0.5, 1.5], rtol=1e-15)
    assert np.array_equal(fr.log["particles/residual_force"][0], [-1e-3, -3e-3, 2e-3])  # pushed by 1, 2 and z-lo
    with pytest.raises(ValueError, match="GSD log value 'box_lo'"):
        X.write_gsd(tmp_path / "bad.gsd", g, c, s["box_lo"], s["box_hi"], {"box_lo": 1.0})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.gsd"]


# ------------------------------------------------------------------ and back in: a file as a scene's packing
def _lammps_data(path, nc):
    """The compaction as a LAMMPS data file (atom_style sphere), written here by hand."""
    x, r, lo, hi = nc.positions.values, nc.radii.values, nc.box_lo.values, nc.box_hi.values
    lines = ["LAMMPS data file (mechtemp test)", "", f"{len(r)} atoms", "1 atom types", ""]
    lines += [f"{float(lo[0])!r} {float(hi[0])!r} xlo xhi", f"{float(lo[1])!r} {float(hi[1])!r} ylo yhi"]
    lines += ["-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    order = np.random.default_rng(0).permutation(len(r))  # any order: the ids say which grain
    lines += [f"{k + 1} 1 {float(2 * r[k])!r} 1.0 {float(x[k, 0])!r} {float(x[k, 1])!r} 0.0" for k in order]
    path.write_text("\n".join(lines) + "\n")


def test_exported_state_imported_as_a_scene_compacts_to_the_same_network(exported):
    """The compaction at 1 unit, exported as GSD and XYZ (and written as a LAMMPS data file), is
    the packing of a new scene; compacted at the same pressure it ends in the same contact
    network with the same forces (to 1e-8 f-bar), and the file's SHA-256 is in the provenance."""
    ref = xr.load_dataset(exported / "results/smoke2d/compactions/a/p1.nc")
    _lammps_data(exported / "state.data", ref)
    files = {"g": COMPACTION + ".gsd", "x": COMPACTION + ".xyz", "l": "state.data"}
    override = {
        "scenes": {
            "ext2d": {
                "outputs": ["summary"],
                "dim": 2,
                "law": "paper2d",
                "polydispersity": 0.1,
                "pressures": [1.0],
                "packings": {
                    k: {"file": f, "length_unit": 1.0 if k != "l" else "mean_diameter"} for k, f in files.items()
                },
            }
        }
    }
    targets = [f"results/ext2d/compactions/{k}/p1.nc" for k in files]
    r, _ = run_snakemake(exported, targets, "-j1", override=override, timeout=900)
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    f = ref.contact_force.values
    for k, src in files.items():
        d = xr.load_dataset(exported / f"results/ext2d/compactions/{k}/p1.nc")
        assert np.array_equal(d.contact_i.values, ref.contact_i.values), k
        assert np.array_equal(d.contact_j.values, ref.contact_j.values), k
        np.testing.assert_allclose(d.contact_force.values, f, rtol=0, atol=1e-8 * f.mean())
        assert np.array_equal(d.wall_grain.values, ref.wall_grain.values)
        sha = sha256_file(exported / src)
        assert json.loads(d.attrs["config_json"])["packing_file_sha256"] == sha
        p = xr.load_dataset(exported / f"results/ext2d/packings/{k}.nc")
        assert p.attrs["external"] == 1 and p.attrs["boundary"] == "walls" and p.attrs["source_sha256"] == sha
        assert json.loads(p.attrs["inputs_sha256"]) == {src: sha}
        assert p.attrs["n_overlaps"] > 0.9 * f.size  # the compacted state's contacts, reported
