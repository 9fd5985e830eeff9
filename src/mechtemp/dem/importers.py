"""Packings from files: GSD (HOOMD-blue), extended XYZ (read with ase) and LAMMPS data files
(``atom_style sphere``), as the packing of a scene instead of a deposition.

:func:`read_packing_file` reads one state and checks it at the door, each refusal a
``ValueError`` naming the file and the problem: the file exists and parses; it holds at least
:data:`MIN_GRAINS` grains of the scene's dimension; every radius is positive and finite; every
centre lies inside the box; no grain-grain or grain-wall overlap exceeds ``max_overlap`` (the
largest is named with its grains).  Lengths are converted to the project's d, the mean grain
diameter, with the unit the config states: ``length_unit`` = "mean_diameter" (divide by the
file's own mean diameter) or a number (the file's length unit in d); either way the converted
mean diameter must be 1 (to 1e-6).

Periodic flags: extended XYZ has them (``pbc``); GSD and LAMMPS data files do not (HOOMD treats
every box as periodic, LAMMPS keeps the boundary in its input script), so the scene's boundary
decides.  The walls of a scene are the box faces; a periodic scene's cell is the box, its
centres wrapped into it and its overlaps found by minimum image.  A file whose flags say
periodic needs a periodic scene and the other way round (:func:`boundary_of`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mechtemp.core.provenance import sha256_file

__all__ = [
    "FORMATS",
    "MIN_GRAINS",
    "MAX_OVERLAP_D",
    "ImportedPacking",
    "format_of",
    "boundary_of",
    "read_packing_file",
    "imported_packing",
]

#: formats and the file suffixes that name them
FORMATS = {"gsd": (".gsd",), "extxyz": (".xyz", ".extxyz"), "lammps-data": (".data", ".lmp", ".lammps")}
MIN_GRAINS = 2  # a contact network needs two grains; the scene's own checks ask for more
MEAN_DIAMETER_TOL = 1e-6  # the converted mean diameter is 1 d to this relative tolerance
MAX_OVERLAP_D = 0.1  # default largest overlap accepted [d]: the contact laws are small-strain laws, ~0.1 d


@dataclass
class ImportedPacking:
    """A packing read from a file, in the project's units.

    Attributes
    ----------
    positions : ndarray, shape (N, D)
        Grain centres [d].
    radii : ndarray, shape (N,)
        Grain radii [d].
    box_lo, box_hi : ndarray, shape (D,)
        The box [d]: the walls of a scene with walls.
    periodic : tuple of bool or None
        The file's periodic flags per axis (None: the format has none).
    info : dict
        file, format, sha256, length_scale (file unit -> d), n_overlaps, max_overlap [d].
    """

    positions: np.ndarray
    radii: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    periodic: tuple | None
    info: dict = field(default_factory=dict)


def format_of(path, fmt: str | None = None) -> str:
    """The file's format: ``fmt`` if given, else the one its suffix names.

    Parameters
    ----------
    path : str or Path
        The file.
    fmt : str, optional
        One of :data:`FORMATS`.

    Returns
    -------
    str
        The format.

    Raises
    ------
    ValueError
        If ``fmt`` is not a known format, or it is None and the suffix names none.
    """
    if fmt is not None:
        if fmt not in FORMATS:
            raise ValueError(f"{path}: format {fmt!r} is not one of {sorted(FORMATS)}")
        return fmt
    suffix = Path(path).suffix.lower()
    for name, suffixes in FORMATS.items():
        if suffix in suffixes:
            return name
    raise ValueError(
        f"{path}: the suffix {suffix!r} names no format ({', '.join(f'{k}: {v}' for k, v in FORMATS.items())}); "
        "give the packing's 'format'"
    )


def boundary_of(path, periodic, boundary: str = "walls") -> str:
    """The scene boundary a file's periodic flags ask for, checked against the scene's.

    Parameters
    ----------
    path : str or Path
        The file (for the message).
    periodic : sequence of bool or None
        The file's flags (None: the format has none; the scene decides).
    boundary : str
        The scene's boundary, "walls" (the only one so far) or "periodic".

    Returns
    -------
    str
        "walls" or "periodic".

    Raises
    ------
    ValueError
        If the flags are mixed, or say periodic while the scene has walls (and the other way
        round).
    """
    if periodic is None:
        return boundary
    flags = [bool(p) for p in periodic]
    if any(flags) and not all(flags):
        raise ValueError(f"{path}: periodic along some axes only ({flags}); only all-walls or all-periodic boxes run")
    want = "periodic" if all(flags) else "walls"
    if want != boundary:
        if want == "periodic":
            raise ValueError(
                f"{path}: the file's box is periodic (pbc {flags}); periodic import needs the scene's "
                "'boundary: periodic' (a scene with walls takes a file whose box is not periodic)"
            )
        raise ValueError(f"{path}: the file's box is not periodic, but the scene's boundary is {boundary!r}")
    return want


def _read_gsd(path, frame: int):
    import gsd.hoomd

    with gsd.hoomd.open(str(path), "r") as traj:
        if len(traj) == 0:
            raise ValueError("no frame")
        fr = traj[frame]
    n = int(fr.particles.N)
    box = np.asarray(fr.configuration.box, dtype=float)
    if np.any(box[3:] != 0):
        raise ValueError(f"a triclinic box (tilts {box[3:].tolist()}); only rectangular boxes run")
    dim = int(fr.configuration.dimensions)
    x = np.asarray(fr.particles.position, dtype=float).reshape(n, 3)
    d = fr.particles.diameter
    r = 0.5 * (np.ones(n) if d is None else np.asarray(d, dtype=float).reshape(n))
    L = box[:dim]
    return x[:, :dim], r, -0.5 * L, 0.5 * L, None, dim


def _read_extxyz(path, frame: int):
    import ase.io

    a = ase.io.read(str(path), index=frame, format="extxyz")
    cell = np.asarray(a.cell.array, dtype=float)
    if np.any(cell != np.diag(np.diag(cell))):
        raise ValueError("a triclinic cell; only rectangular boxes run")
    for key, scale in (("radius", 1.0), ("radii", 1.0), ("diameter", 0.5)):
        if key in a.arrays:
            r = scale * np.asarray(a.arrays[key], dtype=float).reshape(len(a))
            break
    else:
        raise ValueError("no per-grain 'radius' (or 'radii', 'diameter') column in its Properties")
    lo = np.asarray(a.info.get("Origin", np.zeros(3)), dtype=float).reshape(3)
    return np.asarray(a.positions, dtype=float), r, lo, lo + np.diag(cell), tuple(bool(p) for p in a.pbc), None


def _read_lammps_data(path):
    """A LAMMPS data file with ``atom_style sphere``: id type diameter density x y z [ix iy iz]."""
    lines = Path(path).read_text().splitlines()
    n, lo, hi = None, np.zeros(3), np.zeros(3)
    atoms_at = None
    for k, raw in enumerate(lines[1:], start=1):  # the first line is a comment
        line = raw.split("#")[0].strip()
        words = line.split()
        if not words:
            continue
        if len(words) == 2 and words[1] == "atoms":
            n = int(words[0])
        for ax, name in enumerate("xyz"):
            if len(words) == 4 and words[2:] == [f"{name}lo", f"{name}hi"]:
                lo[ax], hi[ax] = float(words[0]), float(words[1])
        if len(words) == 6 and words[3:] == ["xy", "xz", "yz"] and any(float(w) != 0 for w in words[:3]):
            raise ValueError("a triclinic box (xy xz yz); only rectangular boxes run")
        if words[0] == "Atoms":
            style = raw.split("#", 1)[1].strip() if "#" in raw else "sphere"
            if style != "sphere":
                raise ValueError(f"Atoms section in style {style!r}; only atom_style sphere is read")
            atoms_at = k
            break
    if n is None or atoms_at is None:
        raise ValueError("no 'N atoms' header line or no 'Atoms' section")
    rows = []
    for raw in lines[atoms_at + 1 :]:
        line = raw.split("#")[0].strip()
        if not line:
            if rows:
                break
            continue
        if line[0].isalpha():  # the next section
            break
        rows.append(line.split())
    if len(rows) != n:
        raise ValueError(f"{n} atoms in the header, {len(rows)} lines in the Atoms section")
    try:
        table = np.array([[float(v) for v in row[:7]] for row in rows])
    except ValueError as exc:
        raise ValueError(f"an Atoms line that is not 'id type diameter density x y z': {exc}") from exc
    if table.shape[1] < 7:
        raise ValueError("Atoms lines need 'id type diameter density x y z' (atom_style sphere)")
    order = np.argsort(table[:, 0], kind="stable")  # by atom id
    table = table[order]
    return table[:, 4:7], 0.5 * table[:, 2], lo, hi, None, None


def read_packing_file(
    path,
    *,
    dim: int,
    length_unit,
    fmt: str | None = None,
    frame: int = -1,
    max_overlap: float = MAX_OVERLAP_D,
    min_grains: int = MIN_GRAINS,
    boundary: str = "walls",
) -> ImportedPacking:
    """Read one state from a file and check it at the door (module doc).

    Parameters
    ----------
    path : str or Path
        The file.
    dim : int
        The scene's dimension, 2 or 3 (a 2D file's z column must be constant; it is dropped).
    length_unit : str or float
        "mean_diameter", or the file's length unit in d (> 0).
    fmt : str, optional
        The format (:data:`FORMATS`); default: the one the suffix names.
    frame : int
        Which frame of a GSD or XYZ trajectory (default the last).
    max_overlap : float
        Largest grain-grain or grain-wall overlap accepted [d].
    min_grains : int
        Fewest grains accepted.
    boundary : {"walls", "periodic"}
        The scene's boundary: periodic, the centres are wrapped into the box (the cell) and the
        overlaps found by minimum image, with no wall overlap.

    Returns
    -------
    ImportedPacking
        The state in d, its periodic flags and where it came from.

    Raises
    ------
    ValueError
        Naming the file and the problem: missing, unreadable, wrong dimension, too few grains,
        a radius <= 0, a grain outside the box, an overlap above ``max_overlap``, a bad
        ``length_unit`` or one that does not make the mean diameter 1 d.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"packing file {path} does not exist")
    fmt = format_of(path, fmt)
    try:
        if fmt == "gsd":
            x, r, lo, hi, periodic, file_dim = _read_gsd(path, frame)
        elif fmt == "extxyz":
            x, r, lo, hi, periodic, file_dim = _read_extxyz(path, frame)
        else:
            x, r, lo, hi, periodic, file_dim = _read_lammps_data(path)
    except Exception as exc:  # each reader raises its own kinds
        raise ValueError(f"packing file {path} ({fmt}) cannot be read: {exc}") from exc
    where = f"packing file {path}"
    if file_dim is not None and file_dim != dim:
        raise ValueError(f"{where}: a {file_dim}D state, but the scene is {dim}D")
    if x.shape[1] > dim:  # 2D from a 3D layout: z must be one plane
        if np.ptp(x[:, dim:], axis=0).max(initial=0.0) != 0:
            raise ValueError(f"{where}: the scene is {dim}D but the grains' z differ (not one plane)")
        x, lo, hi = x[:, :dim], lo[:dim], hi[:dim]
        periodic = None if periodic is None else periodic[:dim]
    n = len(r)
    if n < min_grains:
        raise ValueError(f"{where}: {n} grains, fewer than the {min_grains} a packing needs")
    bad = np.flatnonzero(~(np.isfinite(r) & (r > 0)))
    if bad.size:
        raise ValueError(
            f"{where}: grain {bad[0]} has radius {float(r[bad[0]])!r}; every radius must be > 0 ({bad.size} bad)"
        )
    if not np.all(np.isfinite(x)) or not np.all(hi > lo):
        raise ValueError(f"{where}: non-finite positions or an empty box ({lo.tolist()} to {hi.tolist()})")
    if isinstance(length_unit, str):
        if length_unit != "mean_diameter":
            raise ValueError(f"{where}: length_unit {length_unit!r} is neither 'mean_diameter' nor a number (d)")
        scale = 1.0 / (2.0 * r.mean())
    elif isinstance(length_unit, (int, float)) and not isinstance(length_unit, bool) and length_unit > 0:
        scale = float(length_unit)
    else:
        raise ValueError(f"{where}: length_unit {length_unit!r} must be 'mean_diameter' or a number > 0 (d)")
    x, r, lo, hi = x * scale, r * scale, lo * scale, hi * scale
    mean_d = 2.0 * r.mean()
    if abs(mean_d - 1.0) > MEAN_DIAMETER_TOL:
        raise ValueError(
            f"{where}: with length_unit {length_unit!r} the mean grain diameter is {mean_d:.8g} d, not 1 d "
            "(d is the mean diameter); give length_unit: mean_diameter or the file unit's length in d"
        )
    periodic_box = boundary == "periodic"
    if periodic_box:  # centres in any image: wrapped into the cell
        x = lo + np.mod(x - lo, hi - lo)
    outside = np.flatnonzero(np.any((x < lo) | (x > hi), axis=1))
    if outside.size:
        g = outside[0]
        raise ValueError(
            f"{where}: grain {g} at {x[g].tolist()} d is outside the box {lo.tolist()} to {hi.tolist()} d "
            f"({outside.size} grains outside)"
        )
    from mechtemp.dem.contact_lists import close_pairs

    i, j, _, ov, _ = close_pairs(x, r, 0.0, cell=(lo, hi) if periodic_box else None)
    keep = ov > 0
    i, j, ov = i[keep], j[keep], ov[keep]
    wall_ov = np.maximum(r[:, None] - (x - lo), r[:, None] - (hi - x))  # (N, D), > 0: into a wall
    if periodic_box:
        wall_ov = np.zeros_like(wall_ov)  # a periodic cell has no walls
    n_over = int(ov.size + (wall_ov > 0).sum())
    worst = float(max(ov.max(initial=0.0), wall_ov.max(initial=0.0)))
    if ov.size and ov.max() > max_overlap:
        k = int(np.argmax(ov))
        raise ValueError(
            f"{where}: grains {i[k]} and {j[k]} overlap by {ov[k]:.4g} d, more than max_overlap = "
            f"{max_overlap:g} d ({int((ov > max_overlap).sum())} pairs above it)"
        )
    if wall_ov.max(initial=0.0) > max_overlap:
        g, ax = np.unravel_index(int(np.argmax(wall_ov)), wall_ov.shape)
        raise ValueError(
            f"{where}: grain {g} overlaps a wall of axis {'xyz'[ax]} by {wall_ov[g, ax]:.4g} d, more than "
            f"max_overlap = {max_overlap:g} d"
        )
    info = {
        "file": str(path),
        "format": fmt,
        "sha256": sha256_file(path),
        "length_scale": scale,
        "n_overlaps": n_over,
        "max_overlap": worst,
    }
    return ImportedPacking(x, r, lo, hi, None if periodic is None else tuple(periodic), info)


def imported_packing(spec: dict, *, dim: int, boundary: str = "walls"):
    """The :class:`mechtemp.dem.deposition.Packing` of a scene's packing given as a file.

    Parameters
    ----------
    spec : dict
        The packing's config: ``file``, ``length_unit``, optional ``format``, ``frame``,
        ``max_overlap``.
    dim : int
        The scene's dimension.
    boundary : str
        The scene's boundary, "walls" or "periodic".

    Returns
    -------
    Packing
        The state; its diagnostics name the source (``source_file``, ``source_format``,
        ``source_sha256``, ``length_scale``), the overlaps found (``n_overlaps``,
        ``max_overlap``), ``boundary`` and ``external`` = 1.

    Raises
    ------
    ValueError
        As :func:`read_packing_file` and :func:`boundary_of`.
    """
    from mechtemp.dem.deposition import Packing

    imp = read_packing_file(
        spec["file"],
        dim=dim,
        length_unit=spec["length_unit"],
        fmt=spec.get("format"),
        frame=spec.get("frame", -1),
        max_overlap=spec.get("max_overlap", MAX_OVERLAP_D),
        boundary=boundary,
    )
    b = boundary_of(spec["file"], imp.periodic, boundary)
    diag = {
        "external": 1,
        "boundary": b,
        "source_file": imp.info["file"],
        "source_format": imp.info["format"],
        "source_sha256": imp.info["sha256"],
        "length_scale": imp.info["length_scale"],
        "n_overlaps": imp.info["n_overlaps"],
        "max_overlap": imp.info["max_overlap"],
    }
    return Packing(imp.positions, imp.radii, imp.box_lo, imp.box_hi, diag, boundary=b)
