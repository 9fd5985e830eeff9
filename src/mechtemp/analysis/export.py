"""Packings and compactions as files that OVITO and ParaView open.

- Extended XYZ (:func:`write_extxyz`), one line per grain: ``species`` (X), ``pos`` (x, y, z;
  z = 0 for 2D), ``radius``, ``grain`` (index in the netCDF ``grain`` dimension), ``contacts``
  (grain-grain contacts), ``wall_contacts``, ``force`` (net force on the grain from its grain
  and wall contacts: the equilibrium residual, x, y, z), ``force_sum`` (sum of the magnitudes of
  its contact forces, walls included: how much load the grain carries) and ``rattler`` (T/F, as
  :func:`mechtemp.measure.coordination_summary` finds them).  The comment line carries the box
  (``Lattice`` = its edges, ``Origin`` = its lower corner; a 2D box is given unit thickness in
  z, the disks at its mid-plane z = 0), ``pbc="F F F"`` and the state's scalars (pressure,
  units, git commit, the input's SHA-256).
- VTK XML PolyData (:func:`write_vtp`): the grains as points (radius, contacts, rattler, net
  force) and each grain-grain contact as a line between the two centres, with cell arrays
  ``force``, ``force_over_mean`` (f / f-bar), ``overlap``, ``normal`` (unit vector i -> j),
  ``branch`` (x_j - x_i), ``grain_i``, ``grain_j``; field data: the box and pressure.  ParaView
  opens it as it is (colour the lines by ``force``, Tube filter with radius by ``force``).

Units are those of the netCDF: lengths in d (mean grain diameter), forces in E d (2D, per unit
disk thickness) or E d^2 (3D).  Numbers are written with 17 significant digits, so a file reads
back to the netCDF's values exactly.  Grain-wall contacts appear in the XYZ's counts and net
force, not as lines.  Both files are written atomically (:func:`mechtemp.core.io.atomic_path`); the
full provenance goes to a JSON sidecar beside each (the workflow's rules ``export_compaction``
and ``export_packing``, ``workflow/rules/export.smk``).  A packing stores no contacts: see
:func:`state_arrays` for the ones it is exported with.
"""

from __future__ import annotations

import json

import numpy as np

from mechtemp.core.io import atomic_path
from mechtemp.measure.packing import CONTACT_VARIABLES, GRAIN_VARIABLES

__all__ = ["state_arrays", "grain_table", "contact_table", "write_extxyz", "write_vtp", "export_state"]

XYZ_PROPERTIES = (
    ("species", "S", 1),
    ("pos", "R", 3),
    ("radius", "R", 1),
    ("grain", "I", 1),
    ("contacts", "I", 1),
    ("wall_contacts", "I", 1),
    ("force", "R", 3),
    ("force_sum", "R", 1),
    ("rattler", "L", 1),
)


def _pad3(a):
    """(N, D) -> (N, 3), zeros in the missing columns."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    out = np.zeros((a.shape[0], 3))
    out[:, : a.shape[1]] = a
    return out


PACKING_CONTACT_GAP = 1.0e-5  # [d] a packing's contacts: pairs (grain-wall pairs) closer than this


def state_arrays(ds, contact_gap: float = PACKING_CONTACT_GAP) -> dict:
    """The arrays of a compaction or packing Dataset that the export needs.

    A compaction's contacts are its own (every grain-grain and grain-wall contact at
    equilibrium).  A packing stores none: the quasi-static route ends with a dilation that
    leaves every gap positive, ~5e-6 d (the dynamic route, overlaps of at most 1e-9 d), so its
    contacts here are the pairs closer than ``contact_gap`` [d], with the contact law's force
    (0 where they do not overlap) and ``overlap`` = R_i + R_j - |x_j - x_i| (negative: a gap).

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction (with contacts) or a packing (attributes ``law`` and ``Es_over_E``).
    contact_gap : float
        Largest gap [d] of a packing's contacts (grain-grain and grain-wall).

    Returns
    -------
    dict
        positions (N, D), radii (N,), box_lo and box_hi (D,) [d]; contact_i, contact_j (Nc,);
        contact_force (Nc,) [E d (2D), E d^2 (3D)]; contact_overlap (Nc,) [d]; contact_branch
        (Nc, D) [d]; wall_grain, wall_id, wall_contact_force (Nw,).
    """
    out = {k: np.asarray(ds[k].values) for k in GRAIN_VARIABLES}
    if "contact_i" in ds.variables:  # a compaction: its contacts are stored
        out.update({k: np.asarray(ds[k].values) for k in CONTACT_VARIABLES})
        return out
    from mechtemp.dem.contact import law_id, pair_force_energy, wall_force_energy
    from mechtemp.dem.forces import close_pairs

    x, r = out["positions"].astype(float), out["radii"].astype(float)
    dim = x.shape[1]
    law = ds.attrs["law"]
    law = law_id(law, dim) if isinstance(law, str) else int(law)
    Es = float(ds.attrs["Es_over_E"])
    i, j, dist, _, branch = close_pairs(x, r, contact_gap)
    f = np.array([pair_force_energy(law, d, r[a], r[b], Es)[0] for a, b, d in zip(i, j, dist)], dtype=float)
    g, w, fw = [], [], []
    for k in range(dim):
        for side, h in ((0, x[:, k] - out["box_lo"][k]), (1, out["box_hi"][k] - x[:, k])):
            for a in np.flatnonzero(h - r < contact_gap):
                g.append(a)
                w.append(2 * k + side)
                fw.append(wall_force_energy(law, h[a], r[a], Es)[0])
    worder = np.lexsort((np.asarray(w, dtype=np.int64), np.asarray(g, dtype=np.int64)))
    out.update(
        contact_i=i.astype(np.int64),
        contact_j=j.astype(np.int64),
        contact_force=f,
        contact_overlap=r[i] + r[j] - dist,
        contact_branch=branch.reshape(-1, dim),
        wall_grain=np.asarray(g, dtype=np.int64)[worder],
        wall_id=np.asarray(w, dtype=np.int64)[worder],
        wall_contact_force=np.asarray(fw, dtype=float)[worder],
    )
    return out


def grain_table(s: dict) -> dict:
    """Per-grain columns of the XYZ file from :func:`state_arrays` output.

    Parameters
    ----------
    s : dict
        From :func:`state_arrays`.

    Returns
    -------
    dict
        pos (N, 3) [d], radius (N,) [d], grain (N,), contacts (N,), wall_contacts (N,),
        force (N, 3) and force_sum (N,) [E d (2D), E d^2 (3D)], rattler (N,) bool.
    """
    from mechtemp.measure.network import find_rattlers

    x = np.asarray(s["positions"], dtype=float)
    n, dim = x.shape
    ci, cj = np.asarray(s["contact_i"], dtype=np.int64), np.asarray(s["contact_j"], dtype=np.int64)
    f = np.asarray(s["contact_force"], dtype=float)
    br = np.asarray(s["contact_branch"], dtype=float).reshape(-1, dim)
    length = np.linalg.norm(br, axis=1)
    nrm = br / np.where(length > 0, length, 1.0)[:, None]
    net = np.zeros((n, dim))
    np.add.at(net, ci, -f[:, None] * nrm)  # repulsive: pushes i away from j
    np.add.at(net, cj, f[:, None] * nrm)
    wg, wid = np.asarray(s["wall_grain"], dtype=np.int64), np.asarray(s["wall_id"], dtype=np.int64)
    fw = np.asarray(s["wall_contact_force"], dtype=float)
    axis, sign = wid // 2, np.where(wid % 2 == 0, 1.0, -1.0)  # lower wall pushes +, upper -
    np.add.at(net, (wg, axis), sign * fw)
    fsum = np.zeros(n)
    np.add.at(fsum, ci, np.abs(f))
    np.add.at(fsum, cj, np.abs(f))
    np.add.at(fsum, wg, np.abs(fw))
    return {
        "pos": _pad3(x),
        "radius": np.asarray(s["radii"], dtype=float),
        "grain": np.arange(n, dtype=np.int64),
        "contacts": np.bincount(ci, minlength=n) + np.bincount(cj, minlength=n),
        "wall_contacts": np.bincount(wg, minlength=n),
        "force": _pad3(net),
        "force_sum": fsum,
        "rattler": find_rattlers(n, ci, cj, dim, wall_grain=wg),
    }


def contact_table(s: dict) -> dict:
    """Per-contact (line) columns of the VTP file.

    Parameters
    ----------
    s : dict
        From :func:`state_arrays`.

    Returns
    -------
    dict
        grain_i, grain_j (Nc,); force (Nc,) [E d (2D), E d^2 (3D)]; force_over_mean (Nc,)
        (f / f-bar; zeros if f-bar is 0); overlap (Nc,) [d]; normal (Nc, 3) unit vectors;
        branch (Nc, 3) [d].
    """
    dim = np.asarray(s["positions"]).shape[1]
    f = np.asarray(s["contact_force"], dtype=float)
    br = np.asarray(s["contact_branch"], dtype=float).reshape(-1, dim)
    length = np.linalg.norm(br, axis=1)
    fbar = float(f.mean()) if f.size else 0.0
    return {
        "grain_i": np.asarray(s["contact_i"], dtype=np.int64),
        "grain_j": np.asarray(s["contact_j"], dtype=np.int64),
        "force": f,
        "force_over_mean": f / fbar if fbar > 0 else np.zeros_like(f),
        "overlap": np.asarray(s["contact_overlap"], dtype=float),
        "normal": _pad3(br / np.where(length > 0, length, 1.0)[:, None]),
        "branch": _pad3(br),
    }


def _num(v) -> str:
    """A number as written: integers as such, floats with 17 significant digits (exact)."""
    if isinstance(v, (bool, np.bool_)):
        return "T" if v else "F"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def _info_value(v) -> str:
    s = _num(v) if isinstance(v, (int, float, np.integer, np.floating, bool, np.bool_)) else str(v)
    s = s.replace('"', "'")
    return f'"{s}"' if (" " in s or "=" in s or not s) else s


def box_cell(box_lo, box_hi):
    """(Lattice 3x3, Origin 3) of the box; a 2D box gets thickness 1 d in z, centred on z = 0.

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].

    Returns
    -------
    lattice : ndarray, shape (3, 3)
        Diagonal matrix of the box edges [d].
    origin : ndarray, shape (3,)
        Lower corner [d].
    """
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    L = np.ones(3)
    L[: lo.size] = hi - lo
    origin = np.full(3, -0.5)
    origin[: lo.size] = lo
    return np.diag(L), origin


def write_extxyz(path, grains: dict, box_lo, box_hi, info: dict | None = None):
    """Write the per-grain table (:func:`grain_table`) as extended XYZ, atomically.

    Parameters
    ----------
    path : str or Path
        The XYZ file.
    grains : dict
        From :func:`grain_table`.
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    info : dict, optional
        Scalars for the comment line (key=value).
    """
    cell, origin = box_cell(box_lo, box_hi)
    n = len(grains["radius"])
    props = ":".join(f"{name}:{t}:{k}" for name, t, k in XYZ_PROPERTIES)
    head = [
        f'Lattice="{" ".join(_num(v) for v in cell.ravel())}"',
        f'Origin="{" ".join(_num(v) for v in origin)}"',
        f"Properties={props}",
        'pbc="F F F"',
    ]
    head += [f"{k}={_info_value(v)}" for k, v in (info or {}).items()]
    cols = []
    for name, _, k in XYZ_PROPERTIES:
        if name == "species":
            cols.append(np.full(n, "X", dtype=object))
            continue
        a = np.asarray(grains[name])
        a = a.reshape(n, -1) if k > 1 else a[:, None]
        for c in range(k):
            if name == "rattler":
                cols.append(np.where(a[:, c], "T", "F").astype(object))
            elif a.dtype.kind in "iu":
                cols.append(a[:, c].astype(np.int64).astype(str).astype(object))
            else:
                cols.append(np.array([repr(float(v)) for v in a[:, c]], dtype=object))
    lines = [str(n), " ".join(head)] + [" ".join(row) for row in zip(*cols)] if n else [str(n), " ".join(head)]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


def _data_array(name, a, vtk_type, comps=1, indent="        "):
    a = np.asarray(a)
    body = " ".join(repr(float(v)) if vtk_type.startswith("Float") else str(int(v)) for v in a.ravel())
    nc = f' NumberOfComponents="{comps}"' if comps > 1 else ""
    nm = f' Name="{name}"' if name else ""
    return f'{indent}<DataArray type="{vtk_type}"{nm}{nc} format="ascii">{body}</DataArray>'


def write_vtp(path, grains: dict, contacts: dict, box_lo, box_hi, field: dict | None = None, comment: str = ""):
    """Write the grains as points and the grain-grain contacts as lines (VTK XML PolyData),
    atomically.  ``field``: scalars stored as FieldData (one tuple each); ``comment``: text
    put in an XML comment after the declaration (provenance).

    Parameters
    ----------
    path : str or Path
        The VTP file.
    grains : dict
        From :func:`grain_table`.
    contacts : dict
        From :func:`contact_table`.
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    field : dict, optional
        Numeric scalars stored as FieldData.
    comment : str
        Text of an XML comment after the declaration.
    """
    n, m = len(grains["radius"]), len(contacts["force"])
    lo, hi = np.zeros(3), np.zeros(3)
    lo[: np.size(box_lo)], hi[: np.size(box_hi)] = box_lo, box_hi
    conn = np.column_stack([contacts["grain_i"], contacts["grain_j"]]).ravel()
    fd = [
        _data_array("box_lo", lo[None], "Float64", 3, "      "),
        _data_array("box_hi", hi[None], "Float64", 3, "      "),
    ]
    fd += [_data_array(k, [v], "Float64", 1, "      ") for k, v in (field or {}).items()]
    fd = [s.replace(" format=", ' NumberOfTuples="1" format=') for s in fd]
    txt = ['<?xml version="1.0"?>']
    if comment:
        txt.append("<!-- " + comment.replace("--", "- -") + " -->")
    txt += [
        '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "  <PolyData>",
        "    <FieldData>",
        *fd,
        "    </FieldData>",
        f'    <Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="{m}" NumberOfStrips="0" NumberOfPolys="0">',
        '      <PointData Scalars="radius" Vectors="force">',
        _data_array("radius", grains["radius"], "Float64"),
        _data_array("grain", grains["grain"], "Int64"),
        _data_array("contacts", grains["contacts"], "Int64"),
        _data_array("wall_contacts", grains["wall_contacts"], "Int64"),
        _data_array("rattler", np.asarray(grains["rattler"], dtype=np.uint8), "UInt8"),
        _data_array("force", grains["force"], "Float64", 3),
        _data_array("force_sum", grains["force_sum"], "Float64"),
        "      </PointData>",
        '      <CellData Scalars="force" Vectors="normal">',
        _data_array("force", contacts["force"], "Float64"),
        _data_array("force_over_mean", contacts["force_over_mean"], "Float64"),
        _data_array("overlap", contacts["overlap"], "Float64"),
        _data_array("normal", contacts["normal"], "Float64", 3),
        _data_array("branch", contacts["branch"], "Float64", 3),
        _data_array("grain_i", contacts["grain_i"], "Int64"),
        _data_array("grain_j", contacts["grain_j"], "Int64"),
        "      </CellData>",
        "      <Points>",
        _data_array("", grains["pos"], "Float64", 3),
        "      </Points>",
        "      <Lines>",
        _data_array("connectivity", conn, "Int64"),
        _data_array("offsets", 2 * np.arange(1, m + 1), "Int64"),
        "      </Lines>",
        "    </Piece>",
        "  </PolyData>",
        "</VTKFile>",
    ]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(txt) + "\n")


def export_state(ds, xyz_path, vtp_path, *, info: dict | None = None, provenance: dict | None = None):
    """Write a compaction or packing Dataset as extended XYZ + VTP.  ``info``: scalars for the
    XYZ comment line and the VTP field data (numbers only there); ``provenance``: the JSON put
    in the VTP's XML comment.

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction or packing (see :func:`state_arrays`).
    xyz_path, vtp_path : str or Path
        The two output files.
    info : dict, optional
        Scalars for the XYZ comment line and (numeric ones) the VTP field data.
    provenance : dict, optional
        Provenance, as JSON in the VTP's XML comment.

    Returns
    -------
    grains : dict
        The per-grain table (:func:`grain_table`).
    contacts : dict
        The per-contact table (:func:`contact_table`).
    """
    s = state_arrays(ds)
    grains, contacts = grain_table(s), contact_table(s)
    info = dict(info or {})
    write_extxyz(xyz_path, grains, s["box_lo"], s["box_hi"], info)
    numeric = {
        k: v
        for k, v in info.items()
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
    }
    write_vtp(
        vtp_path,
        grains,
        contacts,
        s["box_lo"],
        s["box_hi"],
        numeric,
        comment="mechtemp provenance " + json.dumps(provenance or {}, sort_keys=True, default=str),
    )
    return grains, contacts
