"""A packing from a file, checked at the door: GSD, extended XYZ and LAMMPS data files are read
in d with the length unit the config states, and every bad file is refused before any job with
a message naming the file and the problem (the round trip through a whole scene is in
tests/test_export.py)."""

import numpy as np
import pytest
from conftest import ROOT, merged_config

from mechtemp.config import config_errors
from mechtemp.dem.importers import boundary_of, format_of, imported_packing, read_packing_file

SCHEMA = ROOT / "workflow/schemas/config.schema.yaml"


def _grid(n=4, d=1.0, gap=0.25):
    """n x n disks of diameter d on a square grid with surface gaps ``gap``, in a box touching none."""
    a = d + gap
    x = np.array([[a * (i + 0.5), a * (j + 0.5)] for i in range(n) for j in range(n)])
    return x, np.full(n * n, 0.5 * d), np.zeros(2), np.full(2, a * n)


def _lammps(path, x, r, lo, hi, unit=1.0):
    v = lambda a: repr(float(a) * unit)  # noqa: E731
    lines = ["LAMMPS data", "", f"{len(r)} atoms", "", f"{v(lo[0])} {v(hi[0])} xlo xhi"]
    lines += [f"{v(lo[1])} {v(hi[1])} ylo yhi", "-1 1 zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{k + 1} 1 {v(2 * r[k])} 2.5 {v(x[k, 0])} {v(x[k, 1])} 0.0" for k in range(len(r))]
    path.write_text("\n".join(lines) + "\n")
    return path


def _xyz(path, x, r, lo, hi, pbc="F F F"):
    L = hi - lo
    head = f'Lattice="{L[0]} 0 0 0 {L[1]} 0 0 0 1" Origin="{lo[0]} {lo[1]} -0.5" '
    head += f'Properties=species:S:1:pos:R:3:radius:R:1 pbc="{pbc}"'
    body = [f"X {float(a)!r} {float(b)!r} 0.0 {float(rr)!r}" for (a, b), rr in zip(x, r)]
    path.write_text("\n".join([str(len(r)), head, *body]) + "\n")
    return path


def test_the_three_formats_read_the_same_state_in_d(tmp_path):
    gsd_fl = pytest.importorskip("gsd.fl")
    x, r, lo, hi = _grid()
    c = 0.5 * (lo + hi)
    unit = 2e-3  # the files in metres, grains 2 mm across
    with gsd_fl.open(str(tmp_path / "s.gsd"), "w", application="t", schema="hoomd", schema_version=[1, 4]) as f:
        f.write_chunk("configuration/dimensions", np.array([2], np.uint8))
        f.write_chunk("configuration/box", np.array([*(hi - lo) * unit, 0, 0, 0, 0]))
        f.write_chunk("particles/N", np.array([len(r)], np.uint32))
        f.write_chunk("particles/position", np.column_stack([(x - c) * unit, np.zeros(len(r))]))
        f.write_chunk("particles/diameter", 2 * r * unit)
        f.end_frame()
    got = {
        "gsd": read_packing_file(tmp_path / "s.gsd", dim=2, length_unit="mean_diameter"),
        "lammps-data": read_packing_file(_lammps(tmp_path / "s.data", x, r, lo, hi, unit), dim=2, length_unit=500.0),
        "extxyz": read_packing_file(_xyz(tmp_path / "s.xyz", x, r, lo, hi), dim=2, length_unit=1.0),
    }
    for fmt, p in got.items():
        shift = c if fmt == "gsd" else 0.0  # GSD: the box centred on the origin
        np.testing.assert_allclose(p.positions + shift, x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(p.radii, r, rtol=1e-12)
        np.testing.assert_allclose(p.box_hi - p.box_lo, hi - lo, rtol=1e-12)
        assert p.info["format"] == fmt and p.info["n_overlaps"] == 0 and p.info["max_overlap"] == 0.0
        assert len(p.info["sha256"]) == 64
    assert got["extxyz"].periodic == (False, False) and got["gsd"].periodic is None
    assert got["gsd"].info["length_scale"] == pytest.approx(500.0, rel=1e-12)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda p: p.unlink(), r"does not exist"),
        (lambda p: p.write_text("LAMMPS data\n\nfour atoms\n"), r"\(lammps-data\) cannot be read: "),
        (lambda p: p.write_text(p.read_text().replace("\n6 1 1.0 2.5", "\n6 1 -1.0 2.5")), r"grain 5 has radius -0\.5"),
        (
            lambda p: p.write_text(p.read_text().replace("4 1 1.0 2.5 0.625", "4 1 1.0 2.5 9.625")),
            r"grain 3 at .* is outside the box",
        ),
        (
            lambda p: p.write_text(p.read_text().replace("2 1 1.0 2.5 0.625 1.875", "2 1 1.0 2.5 0.625 0.825")),
            r"grains 0 and 1 overlap by 0\.8 d, more than max_overlap = 0\.1 d",
        ),
        (
            lambda p: p.write_text(p.read_text().replace("1 1 1.0 2.5 0.625 0.625 0.0", "1 1 1.0 2.5 0.625 0.625 0.3")),
            r"z differ",
        ),
        (lambda p: p.write_text(p.read_text().replace("Atoms # sphere", "Atoms # atomic")), r"atom_style sphere"),
    ],
    ids=["missing", "unparsable", "negative_radius", "outside_box", "overlap", "not_planar", "atom_style"],
)
def test_bad_files_are_refused_naming_file_and_problem(tmp_path, edit, message):
    x, r, lo, hi = _grid()
    path = _lammps(tmp_path / "bad.data", x, r, lo, hi)
    text = path.read_text()
    assert all(
        s in text for s in ("1 1 1.0 2.5 0.625 0.625 0.0", "2 1 1.0 2.5 0.625 1.875", "4 1 1.0 2.5 0.625 4.375")
    )  # the lines the edits change
    edit(path)
    with pytest.raises(ValueError, match=message) as e:
        read_packing_file(path, dim=2, length_unit=1.0)
    assert str(path) in str(e.value)


def test_length_unit_must_make_the_mean_diameter_one(tmp_path):
    x, r, lo, hi = _grid()
    path = _lammps(tmp_path / "mm.data", x, r, lo, hi, unit=2.0)  # in mm, grains 2 mm across
    with pytest.raises(ValueError, match=r"mean grain diameter is 2 d, not 1 d"):
        read_packing_file(path, dim=2, length_unit=1.0)
    assert read_packing_file(path, dim=2, length_unit=0.5).radii.mean() == pytest.approx(0.5, rel=1e-15)
    with pytest.raises(ValueError, match=r"length_unit 'mm' is neither 'mean_diameter' nor a number"):
        read_packing_file(path, dim=2, length_unit="mm")


def test_periodic_files_need_a_periodic_scene(tmp_path):
    x, r, lo, hi = _grid()
    path = _xyz(tmp_path / "p.xyz", x, r, lo, hi, pbc="T T T")
    with pytest.raises(ValueError, match=r"periodic import needs the scene's 'boundary: periodic'"):
        imported_packing({"file": str(path), "length_unit": 1.0}, dim=2)
    p = read_packing_file(path, dim=2, length_unit=1.0)
    assert p.periodic == (True, True) and boundary_of(path, p.periodic, "periodic") == "periodic"
    with pytest.raises(ValueError, match=r"periodic along some axes only"):
        boundary_of(path, (True, False), "walls")
    assert boundary_of(path, None, "walls") == "walls"  # GSD, LAMMPS data: the scene decides
    assert format_of("a.lmp") == "lammps-data" and format_of("a.txt", "extxyz") == "extxyz"
    with pytest.raises(ValueError, match=r"suffix '\.txt' names no format"):
        format_of("a.txt")


def _scene(packings):
    return {
        "scenes": {
            "ext": {
                "outputs": ["summary"],
                "dim": 2,
                "law": "paper2d",
                "polydispersity": 0.0,
                "pressures": [1.0],
                "packings": packings,
            }
        }
    }


def test_config_refuses_bad_packing_files_before_any_job(tmp_path):
    x, r, lo, hi = _grid()
    good = _lammps(tmp_path / "good.data", x, r, lo, hi)
    cases = {
        "m": (
            {"file": str(tmp_path / "none.data"), "length_unit": 1.0},
            r"scenes\.ext\.packings\.m\.file: packing file .*none\.data does not exist",
        ),
        "u": (
            {"file": str(good), "length_unit": "inch"},
            r"scenes\.ext\.packings\.u\.length_unit: 'inch' is not valid",
        ),
        "n": ({"file": str(good)}, r"scenes\.ext\.packings\.n\.length_unit: missing"),
        "w": (
            {"file": str(good), "length_unit": 1.0, "n_grains": 16},
            r"scenes\.ext\.packings\.w: \['n_grains'\] belong to a deposition",
        ),
        "f": (
            {"file": str(good), "length_unit": 1.0, "format": "pdb"},
            r"scenes\.ext\.packings\.f\.format: 'pdb' is not one of",
        ),
    }
    for key, (item, message) in cases.items():
        errors = config_errors(merged_config(_scene({key: item})), SCHEMA)
        assert any(__import__("re").search(message, e) for e in errors), (key, errors)
    cfg = merged_config(_scene({"ok": {"file": str(good), "length_unit": 1.0}}))
    assert config_errors(cfg, SCHEMA) == []
    assert list(tmp_path.iterdir()) == [good]  # nothing written
