"""Packings and compactions as files that OVITO and ParaView open.

- Extended XYZ (:func:`write_extxyz`), one line per grain: ``species`` (X), ``pos`` (x, y, z;
  z = 0 for 2D), ``radius``, ``grain`` (index in the netCDF ``grain`` dimension), ``contacts``
  (grain-grain contacts), ``wall_contacts``, ``residual_force`` (net force on the grain from
  its grain and wall contacts: the equilibrium residual, x, y, z; not named ``force``, which
  OVITO would take for its Force property), ``force_sum`` (sum of the magnitudes of its
  contact forces, walls included: how much load the grain carries) and ``rattler`` (T/F, as
  :func:`mechtemp.measure.coordination_summary` finds them).  The comment line carries the box
  (``Lattice`` = its edges, ``Origin`` = its lower corner; a 2D box is given unit thickness in
  z, the disks at its mid-plane z = 0), ``pbc="F F F"`` and the state's scalars (pressure,
  units, git commit, the input's SHA-256).
- VTK XML PolyData (:func:`write_vtp`): the grains as points (``Points``; point arrays radius,
  grain, contacts, wall_contacts, rattler, residual_force, force_sum) and each grain-grain
  contact as a line between the two centres, with cell arrays ``force``,
  ``force_over_mean`` (f / f-bar), ``overlap``, ``normal`` (unit vector i -> j), ``branch``
  (x_j - x_i), ``grain_i``, ``grain_j``; field data: the box and pressure.  No name is both a
  point and a cell array; integers are Int32, reals Float64.  ParaView opens it as it is
  (colour the lines by ``force``, Tube filter with radius by ``force``).
- GSD (:func:`write_gsd`, HOOMD-blue's format; OVITO opens it): the grains as particles
  (diameter, and the per-grain columns above as ``log/particles/*``), the grain-grain contacts
  as bonds (``log/bonds/force``, ``force_over_mean``, ``overlap``), a 2D box as 2D
  (dimensions 2, Lz = 0); see :func:`gsd_chunks`.

Units are those of the netCDF: lengths in d (mean grain diameter), forces in E d (2D, per unit
disk thickness) or E d^2 (3D).  Numbers are written with 17 significant digits (XYZ, VTP) or as
float64 (GSD), so a file reads back to the netCDF's values exactly.  Grain-wall contacts appear
in the per-grain counts and net force, not as lines or bonds.  Every file is written atomically
(:func:`mechtemp.core.io.atomic_path`); the full provenance goes to a JSON sidecar beside each
(the workflow's rules ``export_compaction``, ``export_packing`` and their ``_gsd`` twins,
``workflow/rules/export.smk``).  A packing stores no contacts: see :func:`state_arrays` for
the ones it is exported with.
"""

from __future__ import annotations

import json

import numpy as np

from mechtemp.core.io import atomic_path
from mechtemp.measure.packing import CONTACT_VARIABLES, GRAIN_VARIABLES

__all__ = [
    "packing_contact_gaps",
    "state_arrays",
    "grain_table",
    "contact_table",
    "write_extxyz",
    "write_vtp",
    "gsd_chunks",
    "write_gsd",
    "export_state",
]

XYZ_PROPERTIES = (
    ("species", "S", 1),
    ("pos", "R", 3),
    ("radius", "R", 1),
    ("grain", "I", 1),
    ("contacts", "I", 1),
    ("wall_contacts", "I", 1),
    ("residual_force", "R", 3),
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


CONTACT_MARGIN = 1.0e-6  # relative slack of a packing's contact rule (rounding of the dilated positions)


def packing_contact_gaps(dilation: float, distance, margin: float = CONTACT_MARGIN):
    """Largest gap [d] of a contact closed at the last unloading stage, for a packing dilated by
    ``dilation``.

    The strain-free packing is the last unloading stage's state dilated by 1 + eps about the box
    centre: a centre distance r0 becomes r = (1 + eps) r0, so a contact with overlap delta >= 0
    there has a gap g = eps r0 - delta <= eps r / (1 + eps) now (the same with the centre-wall
    distance h for a grain-wall contact).  A pair is a contact when its gap is at most
    eps r / (1 + eps) (1 + ``margin``); eps = 0 (no dilation: the dynamic route) leaves the
    overlapping pairs.

    Parameters
    ----------
    dilation : float
        The packing's recorded dilation eps (attribute ``dilation``), >= 0.
    distance : array_like
        Centre distance r of each pair, or centre-wall distance h of each grain-wall pair [d].
    margin : float
        Relative slack for the rounding of the dilated positions.

    Returns
    -------
    ndarray
        The largest gap of each pair that still counts as a contact [d].
    """
    eps = float(dilation)
    return eps * np.asarray(distance, dtype=float) / (1.0 + eps) * (1.0 + margin)


def state_arrays(ds, margin: float = CONTACT_MARGIN) -> dict:
    """The arrays of a compaction or packing Dataset that the export needs.

    A compaction's contacts are its own (every grain-grain and grain-wall contact at
    equilibrium).  A packing stores none: the quasi-static route ends with a uniform dilation
    (attribute ``dilation``) that opens every contact of the last unloading stage by a gap
    of up to ``dilation`` times the centre distance (2D ~5e-6 d, 3D ~1e-3 d).  Its contacts here
    are the pairs (and grain-wall pairs) those contacts became, found with
    :func:`packing_contact_gaps`; the contact law's force is 0 where they do not overlap and
    ``overlap`` = R_i + R_j - |x_j - x_i| is negative (a gap).

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction (with contacts) or a packing (attributes ``law``, ``Es_over_E`` and,
        for the quasi-static route, ``dilation``).
    margin : float
        Relative slack of a packing's contact rule (:func:`packing_contact_gaps`).

    Returns
    -------
    dict
        positions (N, D), radii (N,), box_lo and box_hi (D,) [d]; contact_i, contact_j (Nc,);
        contact_force (Nc,) [E d (2D), E d^2 (3D)]; contact_overlap (Nc,) [d]; contact_branch
        (Nc, D) [d]; wall_grain, wall_id, wall_contact_force (Nw,).

    Raises
    ------
    ValueError
        If a packing of two grains or more has no grain-grain contact (a jammed packing
        always has some: the export would be wrong), or its dilation is negative.
    """
    out = {k: np.asarray(ds[k].values) for k in GRAIN_VARIABLES}
    if "contact_i" in ds.variables:  # a compaction: its contacts are stored
        out.update({k: np.asarray(ds[k].values) for k in CONTACT_VARIABLES})
        return out
    from mechtemp.dem.contact import law_id, pair_force_energy, wall_force_energy
    from mechtemp.dem.contact_lists import close_pairs

    where = ds.encoding.get("source", "the packing")
    x, r = out["positions"].astype(float), out["radii"].astype(float)
    n, dim = x.shape
    periodic = ds.attrs.get("boundary", "walls") == "periodic"
    cell = (out["box_lo"], out["box_hi"]) if periodic else None
    eps = float(ds.attrs.get("dilation", 0.0))
    if not eps >= 0:
        raise ValueError(f"{where}: attribute dilation = {eps!r}, expected >= 0")
    law = ds.attrs["law"]
    law = law_id(law, dim) if isinstance(law, str) else int(law)
    Es = float(ds.attrs["Es_over_E"])
    reach = 2.0 * float(r.max(initial=0.0)) + 1.0
    i, j, dist, overlap, branch = close_pairs(x, r, float(packing_contact_gaps(eps, reach, margin)), cell=cell)
    keep = -overlap <= packing_contact_gaps(eps, dist, margin)
    i, j, dist, overlap, branch = i[keep], j[keep], dist[keep], overlap[keep], branch[keep]
    if n > 1 and i.size == 0:
        near = close_pairs(x, r, 0.5, cell=cell)[3]
        closest = f"; the closest pair has a gap of {-near.max():.3e} d" if near.size else ""
        raise ValueError(
            f"{where}: no grain-grain contact among {n} grains with the contact rule of its dilation "
            f"{eps:.3e} (gap <= dilation r / (1 + dilation)){closest}; a jammed packing has contacts, "
            "so nothing is exported"
        )
    f = np.array([pair_force_energy(law, d, r[a], r[b], Es)[0] for a, b, d in zip(i, j, dist)], dtype=float)
    g, w, fw = [], [], []
    for k in range(0 if periodic else dim):  # a periodic cell has no wall contacts
        for side, h in ((0, x[:, k] - out["box_lo"][k]), (1, out["box_hi"][k] - x[:, k])):
            for a in np.flatnonzero(h - r <= packing_contact_gaps(eps, h, margin)):
                g.append(a)
                w.append(2 * k + side)
                fw.append(wall_force_energy(law, h[a], r[a], Es)[0])
    worder = np.lexsort((np.asarray(w, dtype=np.int64), np.asarray(g, dtype=np.int64)))
    out.update(
        contact_i=i.astype(np.int64),
        contact_j=j.astype(np.int64),
        contact_force=f,
        contact_overlap=overlap,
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
        residual_force (N, 3: the net contact force on each grain, walls included) and
        force_sum (N,) [E d (2D), E d^2 (3D)], rattler (N,) bool.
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
        "residual_force": _pad3(net),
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


def write_extxyz(path, grains: dict, box_lo, box_hi, info: dict | None = None, periodic: bool = False):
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
    periodic : bool
        A periodic cell: ``pbc`` true along the state's axes (a 2D state's third axis is not).
    """
    cell, origin = box_cell(box_lo, box_hi)
    dim = np.asarray(box_lo).size
    pbc = " ".join("T" if periodic and k < dim else "F" for k in range(3))
    n = len(grains["radius"])
    props = ":".join(f"{name}:{t}:{k}" for name, t, k in XYZ_PROPERTIES)
    head = [
        f'Lattice="{" ".join(_num(v) for v in cell.ravel())}"',
        f'Origin="{" ".join(_num(v) for v in origin)}"',
        f"Properties={props}",
        f'pbc="{pbc}"',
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
        '      <PointData Scalars="radius" Vectors="residual_force">',
        _data_array("radius", grains["radius"], "Float64"),
        _data_array("grain", grains["grain"], "Int32"),
        _data_array("contacts", grains["contacts"], "Int32"),
        _data_array("wall_contacts", grains["wall_contacts"], "Int32"),
        _data_array("rattler", np.asarray(grains["rattler"], dtype=np.int32), "Int32"),
        _data_array("residual_force", grains["residual_force"], "Float64", 3),
        _data_array("force_sum", grains["force_sum"], "Float64"),
        "      </PointData>",
        '      <CellData Scalars="force" Vectors="normal">',
        _data_array("force", contacts["force"], "Float64"),
        _data_array("force_over_mean", contacts["force_over_mean"], "Float64"),
        _data_array("overlap", contacts["overlap"], "Float64"),
        _data_array("normal", contacts["normal"], "Float64", 3),
        _data_array("branch", contacts["branch"], "Float64", 3),
        _data_array("grain_i", contacts["grain_i"], "Int32"),
        _data_array("grain_j", contacts["grain_j"], "Int32"),
        "      </CellData>",
        "      <Points>",
        _data_array("Points", grains["pos"], "Float64", 3),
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


GSD_SCHEMA_VERSION = (1, 4)  # the HOOMD schema version of the frame written


def gsd_chunks(grains: dict, contacts: dict, box_lo, box_hi, log: dict | None = None) -> dict:
    """The chunks of the one frame of the GSD file (HOOMD schema), name -> array.

    The box is centred on the origin (the HOOMD convention): the particle positions are
    x - c, with c = (box_lo + box_hi) / 2, and ``log/box_lo``, ``log/box_hi`` hold the walls in
    the netCDF's frame.  A 2D state has ``configuration/dimensions`` = 2, Lz = 0 and z = 0.
    Positions, diameters and the box are float64 (the schema's float32 would round the
    contacts' overlaps; gsd and OVITO read float64 chunks as they are).

    Parameters
    ----------
    grains : dict
        From :func:`grain_table`.
    contacts : dict
        From :func:`contact_table`.
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    log : dict, optional
        Numeric scalars, written as ``log/<name>`` (OVITO: global attributes).

    Returns
    -------
    dict
        Chunk name -> ndarray: ``configuration/*``; ``particles/N``, ``position``,
        ``diameter``, ``types`` (one: grain), ``typeid``; ``bonds/N``, ``types`` (one: contact),
        ``typeid``, ``group`` (grain_i, grain_j); per grain ``log/particles/contacts``,
        ``wall_contacts``, ``rattler`` (0/1), ``residual_force`` (N, 3), ``force_sum``; per
        contact ``log/bonds/force``, ``force_over_mean``, ``overlap``; ``log/box_lo``,
        ``log/box_hi`` and the ``log`` scalars.

    Raises
    ------
    ValueError
        If a ``log`` name holds a '/' or is one of the file's own (``box_lo``, ``box_hi``).
    """
    lo, hi = np.asarray(box_lo, dtype=float), np.asarray(box_hi, dtype=float)
    dim, n, m = lo.size, len(grains["radius"]), len(contacts["force"])
    centre = np.zeros(3)
    centre[:dim] = 0.5 * (lo + hi)
    box = np.zeros(6)
    box[:dim] = hi - lo
    pos = np.asarray(grains["pos"], dtype=float) - centre
    chunks = {
        "configuration/step": np.array([0], dtype=np.uint64),
        "configuration/dimensions": np.array([dim], dtype=np.uint8),
        "configuration/box": box,
        "particles/N": np.array([n], dtype=np.uint32),
        "particles/position": pos,
        "particles/diameter": 2.0 * np.asarray(grains["radius"], dtype=float),
        "particles/types": _gsd_names(["grain"]),
        "particles/typeid": np.zeros(n, dtype=np.uint32),
        "bonds/N": np.array([m], dtype=np.uint32),
        "bonds/types": _gsd_names(["contact"]),
        "bonds/typeid": np.zeros(m, dtype=np.uint32),
        "bonds/group": np.column_stack([contacts["grain_i"], contacts["grain_j"]]).astype(np.uint32).reshape(m, 2),
        "log/particles/contacts": np.asarray(grains["contacts"], dtype=np.int32),
        "log/particles/wall_contacts": np.asarray(grains["wall_contacts"], dtype=np.int32),
        "log/particles/rattler": np.asarray(grains["rattler"], dtype=np.int32),
        "log/particles/residual_force": np.asarray(grains["residual_force"], dtype=float).reshape(n, 3),
        "log/particles/force_sum": np.asarray(grains["force_sum"], dtype=float),
        "log/bonds/force": np.asarray(contacts["force"], dtype=float),
        "log/bonds/force_over_mean": np.asarray(contacts["force_over_mean"], dtype=float),
        "log/bonds/overlap": np.asarray(contacts["overlap"], dtype=float),
        "log/box_lo": lo,
        "log/box_hi": hi,
    }
    for k, v in (log or {}).items():
        if "/" in k or f"log/{k}" in chunks:
            raise ValueError(f"GSD log value {k!r}: a name without '/' that is not one of the file's own")
        chunks[f"log/{k}"] = np.array([v], dtype=np.int64 if isinstance(v, (int, np.integer)) else float)
    return chunks


def _gsd_names(names):
    """Type names as the HOOMD schema stores them: int8 rows, NUL-padded."""
    width = max(len(s) for s in names) + 1
    out = np.zeros((len(names), width), dtype=np.int8)
    for k, s in enumerate(names):
        out[k, : len(s)] = np.frombuffer(s.encode("ascii"), dtype=np.int8)
    return out


def write_gsd(path, grains: dict, contacts: dict, box_lo, box_hi, log: dict | None = None):
    """Write the state as a one-frame GSD file (HOOMD-blue's format, :func:`gsd_chunks`), atomically.

    Parameters
    ----------
    path : str or Path
        The GSD file.
    grains : dict
        From :func:`grain_table`.
    contacts : dict
        From :func:`contact_table`.
    box_lo, box_hi : array_like, shape (D,)
        Wall planes [d].
    log : dict, optional
        Numeric scalars (``log/<name>``).

    Raises
    ------
    ImportError
        If the ``gsd`` package is not installed.
    ValueError
        As :func:`gsd_chunks` (nothing is written then).
    """
    try:
        import gsd.fl
    except ImportError as exc:  # pragma: no cover - gsd is a dependency
        raise ImportError("the GSD export needs the gsd package (pip install gsd)") from exc
    chunks = gsd_chunks(grains, contacts, box_lo, box_hi, log)
    with atomic_path(path) as tmp:
        with gsd.fl.open(str(tmp), "w", application="mechtemp", schema="hoomd", schema_version=GSD_SCHEMA_VERSION) as f:
            for name, a in chunks.items():
                f.write_chunk(name, np.ascontiguousarray(a))
            f.end_frame()


def export_state(
    ds,
    xyz_path=None,
    vtp_path=None,
    *,
    gsd_path=None,
    info: dict | None = None,
    provenance: dict | None = None,
):
    """Write a compaction or packing Dataset as extended XYZ, VTP and / or GSD (the paths
    given).  ``info``: scalars for the XYZ comment line, the VTP field data and the GSD log
    (numbers only there); ``provenance``: the JSON put in the VTP's XML comment.  The state's
    contacts are found (:func:`state_arrays`) before any file is written.

    Parameters
    ----------
    ds : xarray.Dataset
        A compaction or packing (see :func:`state_arrays`).
    xyz_path, vtp_path : str or Path, optional
        The extended XYZ and VTK PolyData files.
    gsd_path : str or Path, optional
        The GSD file (:func:`write_gsd`).
    info : dict, optional
        Scalars for the XYZ comment line and (numeric ones) the VTP field data and GSD log.
    provenance : dict, optional
        Provenance, as JSON in the VTP's XML comment.

    Returns
    -------
    grains : dict
        The per-grain table (:func:`grain_table`).
    contacts : dict
        The per-contact table (:func:`contact_table`).

    Raises
    ------
    ValueError
        As :func:`state_arrays` (nothing is written then).
    """
    s = state_arrays(ds)
    grains, contacts = grain_table(s), contact_table(s)
    periodic = ds.attrs.get("boundary", "walls") == "periodic"
    info = {"boundary": "periodic" if periodic else "walls", **dict(info or {})}
    numeric = {
        k: v
        for k, v in info.items()
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    }
    if xyz_path is not None:
        write_extxyz(xyz_path, grains, s["box_lo"], s["box_hi"], info, periodic=periodic)
    if vtp_path is not None:
        write_vtp(
            vtp_path,
            grains,
            contacts,
            s["box_lo"],
            s["box_hi"],
            numeric,
            comment="mechtemp provenance " + json.dumps(provenance or {}, sort_keys=True, default=str),
        )
    if gsd_path is not None:
        write_gsd(gsd_path, grains, contacts, s["box_lo"], s["box_hi"], {**numeric, "periodic": int(periodic)})
    return grains, contacts
