"""Packing and compaction files at the door: a scene packing given as a file is read and
checked before any job (:func:`resolve_packing_files`), and every file a job reads is compared
with what the config asks of it (:func:`check_input_file`), so that a file made by another config
is refused by name instead of silently reused.
"""

from __future__ import annotations

from mechtemp.config import scene_packing


def input_file_difference(ds, config: dict, scene: str, packing: str, *, pressure: float | None = None) -> str | None:
    """The first way a packing or compaction file differs from what the config asks of it, or None.

    Compared: the dimension of its grains, its contact law (:func:`mechtemp.dem.contact.check_law`,
    against that dimension and the scene's), its number of grains, the deposition seed and
    size spread it records, its mean grain diameter (the length unit, 1 d) and the spread of its
    diameters (within the scene's polydispersity), and for a compaction (``pressure`` given,
    in the paper's unit) its pressure.

    Parameters
    ----------
    ds : xarray.Dataset
        The file's contents (``positions``, ``radii`` and its attributes).
    config : dict
        The validated config.
    scene, packing : str
        The scene and packing the file stands for.
    pressure : float, optional
        The pressure of a compaction file; None for a packing file.

    Returns
    -------
    str or None
        "its <what> is <recorded>, but <key> is <value>", or None if it matches.
    """
    import json

    import numpy as np

    from mechtemp.dem.laws import LAW_NAMES, check_law

    spec = scene_packing(config, scene, packing)
    where = f"scenes.{scene}"
    key = f"{where}.packings.{packing}"
    x, radii = ds["positions"].values, np.asarray(ds["radii"].values, dtype=float)
    dim = x.shape[1] if x.ndim == 2 else None
    if dim != spec["dim"]:
        return f"its grains are {dim}D, but {where}.dim is {spec['dim']}"
    law = ds.attrs.get("law")
    law = int(law) if isinstance(law, (int, np.integer)) and not isinstance(law, bool) else law
    try:
        lid = check_law(law, dim)
    except (ValueError, TypeError) as exc:
        return f"its contact law {law!r} does not fit its {dim}D grains ({exc})"
    if lid != check_law(spec["law"], dim):
        return f"its contact law is {LAW_NAMES[lid]!r}, but {where}.law is {spec['law']!r}"
    if radii.size != spec["n_grains"]:
        return f"it holds {radii.size} grains, but {key}.n_grains is {spec['n_grains']}"
    try:
        rec = json.loads(ds.attrs.get("config_json", "{}"))
    except (TypeError, ValueError):
        rec = {}
    seed = rec.get("seed", ds.attrs.get("packing_seed"))
    if seed is None:
        seed = ds.attrs.get("seed")
    if seed is not None and int(seed) != spec["seed"]:
        return f"it was deposited with seed {int(seed)}, but {key}.seed is {spec['seed']}"
    poly = rec.get("polydispersity", ds.attrs.get("polydispersity"))
    if poly is not None and float(poly) != float(spec["polydispersity"]):
        return f"its polydispersity is {float(poly)!r}, but {where}.polydispersity is {spec['polydispersity']!r}"
    mean_d = 2.0 * float(radii.mean())
    if not abs(mean_d - 1.0) <= 1e-6:
        return f"its mean grain diameter is {mean_d:.6g} d, but the length unit d is the mean diameter (1 d)"
    w = spec["polydispersity"]
    spread = float(radii.max() / radii.min())
    if spread > (1 + w) / (1 - w) * (1 + 1e-9):
        return (
            f"its diameters spread by a factor {spread:.4g}, more than {where}.polydispersity = {w!r} "
            f"allows ({(1 + w) / (1 - w):.4g})"
        )
    if pressure is not None and "pressure" in ds.attrs and f"{float(ds.attrs['pressure']):g}" != f"{pressure:g}":
        return f"it was compacted at pressure {float(ds.attrs['pressure']):g}, but the file stands for {pressure:g}"
    return None


def check_input_file(path, ds, config: dict, scene: str, packing: str, *, pressure: float | None = None):
    """Refuse a packing or compaction file that another config made (:func:`input_file_difference`).

    Parameters
    ----------
    path : str or Path
        The file, for the message.
    ds : xarray.Dataset
        Its contents.
    config : dict
        The validated config.
    scene, packing : str
        The scene and packing it stands for.
    pressure : float, optional
        The pressure of a compaction file (the paper's unit).

    Raises
    ------
    ValueError
        Naming the file and the first difference.
    """
    diff = input_file_difference(ds, config, scene, packing, pressure=pressure)
    if diff:
        raise ValueError(
            f"{path} is not the {'compaction' if pressure is not None else 'packing'} {scene}/{packing} of this "
            f"config: {diff}; delete the file (Snakemake makes it again) or use the config that made it"
        )


DEPOSITION_KEYS = ("n_grains", "width", "seed")


FILE_KEYS = ("file", "format", "length_unit", "frame", "max_overlap")


def resolve_packing_files(config: dict) -> list[str]:
    """Read every scene packing given as a file, check it at the door and fill in what the
    workflow needs of a packing: ``n_grains``, ``width`` (the box's extent along the first D - 1
    axes), ``seed`` (0) and the file's ``sha256`` (a changed file reruns its packing and
    compactions).  ``config`` is modified in place; a packing without ``file`` is left as it is.

    Parameters
    ----------
    config : dict
        The config, with the schema's defaults.

    Returns
    -------
    list of str
        One message per problem, naming the key path, the file and the problem.
    """
    from mechtemp.dem.importers import boundary_of, read_packing_file

    out = []
    for name, sc in config.get("scenes", {}).items():
        for key, item in sc.get("packings", {}).items():
            where = f"scenes.{name}.packings.{key}"
            has_file = "file" in item
            if not has_file:
                needed = DEPOSITION_KEYS if sc.get("boundary", "walls") == "walls" else ("n_grains", "seed")
                missing = [k for k in needed if k not in item]
                if missing:
                    out.append(f"{where}: needs {missing} (a deposition) or 'file' and 'length_unit' (a file)")
                continue
            mixed = [k for k in ("n_grains", "width") if k in item and "sha256" not in item]
            if mixed:
                out.append(f"{where}: {mixed} belong to a deposition; a packing from 'file' takes them from the file")
                continue
            if "length_unit" not in item:
                out.append(
                    f"{where}.length_unit: missing; say what the file's lengths are in "
                    "(mean_diameter, or the file unit's length in d)"
                )
                continue
            boundary = sc.get("boundary", "walls")
            try:
                imp = read_packing_file(
                    item["file"],
                    dim=sc["dim"],
                    length_unit=item["length_unit"],
                    fmt=item.get("format"),
                    frame=item.get("frame", -1),
                    boundary=boundary,
                    **({"max_overlap": item["max_overlap"]} if "max_overlap" in item else {}),
                )
                boundary_of(item["file"], imp.periodic, boundary)
            except ValueError as exc:
                out.append(f"{where}.file: {exc}")
                continue
            item.update(
                n_grains=len(imp.radii),
                width=[float(w) for w in (imp.box_hi - imp.box_lo)[: sc["dim"] - 1]],
                seed=0,
                sha256=imp.info["sha256"],
            )
    return out
