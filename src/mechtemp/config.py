"""Config validation at the door: every error names its key path and the bad value and says
what to change, before Snakemake builds the DAG (so before any compute starts).

Two passes.  :func:`config_errors` checks the structure first (the JSON schema, plus: every
number finite); only a config of the right shape goes on to the physical checks (ranges that
depend on other keys, combinations that cannot be built).  :func:`resource_errors` (called
by the Snakefile once the rules' resource model is loaded) refuses sizes whose memory or
run-time estimate does not fit this machine or the per-job limits.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import yaml

from mechtemp.analysis.figure_registry import FIGURES
from mechtemp.dem import laws, settling

# a container side must hold the measurements' bulk region (grains farther than 2 d from every
# wall, mechtemp.measure.bulk_mask) and one largest grain in it
BULK_MARGIN_D = 2.0
# lowest box packing fraction of a settled frictionless packing (tests/test_compaction.py sees
# 0.70-0.86 in 2D, 0.45-0.66 in 3D): bounds the settled height from above (mechtemp.dem.settling,
# which the deposition's at-rest test uses too)
LOOSEST = settling.LOOSEST
RANDOM_CLOSE = {2: 0.86, 3: 0.65}  # densest jammed packing fractions (2D: polydisperse disks)
MIN_PERIODIC_SIDE_D = 6.0  # a periodic cell at least this many mean diameters across
GRAIN_VOLUME = {2: math.pi / 4, 3: math.pi / 6}  # of a grain of the mean diameter d = 1
# validity of the contact laws: a contact carrying the mean force ~ p d^(D-1) at a wall must
# overlap by less than a quarter diameter (the laws are small-strain laws, ~0.1 d; the paper's
# highest loads reach 0.06 d (2D, 10 units) and 0.12 d (3D, 10 GPa) at the mean force)
MAX_MEAN_OVERLAP_D = 0.25
# the engine's precision: float64 positions of a packing ~100 d across resolve overlaps down to
# ~1e-14 d; a contact carrying the mean force must overlap by at least 1e-9 d (the stability
# study's precision floor converges there), else no max_iter makes the compaction converge
MIN_MEAN_OVERLAP_D = 1e-9
MAX_SEED = 2**64 - 1  # the largest seed a result file's attributes can record (uint64)
MIN_PICTURE_REGION_D = 3.0  # a picture region holds at least 3 x 3 grains
MIN_SLAB_D = 1.0  # a 3D picture's slab is at least one mean diameter thick
MAX_JOB_MINUTES = 7 * 24 * 60  # longest job accepted unless --resources runtime=... says


class ConfigError(ValueError):
    """An invalid configuration or sizes that do not fit; the message lists every problem."""

    pass


#: the shipped config of a source checkout (src/mechtemp/config.py -> config/config.yaml)
DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "config" / "config.yaml"


class _StrictLoader(yaml.SafeLoader):
    """YAML's safe loader that refuses a key given twice in one mapping (PyYAML keeps the last
    silently: a second ``fit:`` block would drop the first without a word)."""


def _strict_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"key {key!r} is given twice in one mapping (lines {seen[key] + 1} and "
                f"{key_node.start_mark.line + 1}); "
                f"the second would replace the first: merge them",
                key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _strict_mapping)


def read_config_file(path: str | Path) -> dict:
    """A config file's mapping, or a :class:`ConfigError` naming the file: missing, not YAML, a
    key given twice in one mapping, empty, or not a mapping (a list or a single value).

    Parameters
    ----------
    path : str or Path
        The config file (YAML; JSON is YAML too).

    Returns
    -------
    dict
        The parsed mapping.

    Raises
    ------
    ConfigError
        If the file cannot be read as a YAML mapping, naming it and why.
    """
    f = Path(path)
    if not f.is_file():
        raise ConfigError(f"config file {f}: no such file")
    try:
        data = yaml.load(f.read_text(), Loader=_StrictLoader)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {f} is not valid YAML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config file {f} is not a text file: {exc}") from None
    if data is None:
        raise ConfigError(f"config file {f} is empty: give a mapping of config keys (config/config.yaml shows them)")
    if not isinstance(data, dict):
        kind = "a list" if isinstance(data, list) else "a single value"
        raise ConfigError(
            f"config file {f} holds {kind} ({str(data)[:60]!r}), not a mapping of config keys "
            f"(key: value lines, as config/config.yaml)"
        )
    return data


def check_config_files(paths) -> None:
    """:func:`read_config_file` of each file that exists (the Snakefile calls it on its own
    config file and on every ``--configfile``).

    Parameters
    ----------
    paths : iterable of str or Path
        Config files.
    """
    for p in paths:
        if Path(p).is_file():
            read_config_file(p)


def load_config(path: str | Path | None = None) -> dict:
    """A config file as loaded (YAML, no schema defaults): ``path``, default :data:`DEFAULT_CONFIG`.

    Parameters
    ----------
    path : str or Path, optional
        The config file (default :data:`DEFAULT_CONFIG`).

    Returns
    -------
    dict
        The parsed YAML.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ConfigError
        If the file is not a YAML mapping (:func:`read_config_file`).
    """
    f = Path(DEFAULT_CONFIG if path is None else path)
    if not f.is_file():
        raise FileNotFoundError(
            f"no config at {f}: pass the path of a config.yaml (the shipped one is "
            f"config/config.yaml of the repository)"
        )
    return read_config_file(f)


def _path(parts) -> str:
    return ".".join(str(p) for p in parts) or "<top level>"


def _walk(node, path=()):
    """(path, value) of every leaf of a nested dict / list."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _walk(v, (*path, i))
    else:
        yield path, node


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


# ------------------------------------------------------------------ pass 1: structure
def _validator_class():
    """Draft 2020-12 with "integer" meaning an int: JSON schema counts 300.0 as an integer, which
    then fails deep inside a job (range(300.0)); a count or seed must be written 300."""
    import jsonschema

    base = jsonschema.Draft202012Validator
    checker = base.TYPE_CHECKER.redefine("integer", lambda _, x: isinstance(x, int) and not isinstance(x, bool))
    return jsonschema.validators.extend(base, type_checker=checker)


def _schema_errors(config: dict, schema: dict) -> list[str]:
    validator = _validator_class()(schema)
    out = []
    for e in sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path))):
        bad = "" if e.validator in ("required", "additionalProperties") else f" (got {e.instance!r})"
        out.append(
            f"{_path(e.absolute_path)}: {e.message}{bad}"
            if bad and repr(e.instance) not in e.message
            else f"{_path(e.absolute_path)}: {e.message}"
        )
    return out


def _nonfinite_errors(config: dict) -> list[str]:
    """NaN and infinity pass every schema bound (nan < 0 and nan > 0 are both false)."""
    return [
        f"{_path(p)}: {v!r} is not a finite number; give a finite value"
        for p, v in _walk(config)
        if isinstance(v, float) and not math.isfinite(v)
    ]


def _with_defaults(config: dict, schema: dict) -> dict:
    """A copy of ``config`` with the schema's defaults filled in (as Snakemake's validate)."""
    import jsonschema

    base = _validator_class()

    def properties(validator, props, instance, sch):
        if isinstance(instance, dict):
            for k, sub in props.items():
                if "default" in sub:
                    instance.setdefault(k, copy.deepcopy(sub["default"]))
        yield from base.VALIDATORS["properties"](validator, props, instance, sch)

    out = copy.deepcopy(config)
    jsonschema.validators.extend(base, {"properties": properties})(schema).validate(out)
    return out


# ------------------------------------------------------------------ pass 2: physics, combinations
def _tolerance_errors(config: dict) -> list[str]:
    """Every relative tolerance (a key ending in ``_tol``, wherever it is) lies in (0, 1)."""
    return [
        f"{_path(p)}: {v!r} is not a tolerance in (0, 1); give a value between 0 and 1"
        for p, v in _walk(config)
        if p and str(p[-1]).endswith("_tol") and _is_number(v) and not 0 < v < 1
    ]


def _law_fits(law: str, dim: int) -> bool:
    """Whether ``law`` is a ``dim``-D contact law of the registry (:func:`mechtemp.dem.laws.check_law`,
    the check the engine and the packing files use too)."""
    try:
        laws.check_law(law, dim)
    except (ValueError, TypeError):
        return False
    return True


def _law_error(where: str, law, dim: int) -> str:
    """Why ``law`` is no ``dim``-D contact law (``where`` names the key): unknown, or of the other
    dimension.  The laws are the rows of :data:`mechtemp.dem.laws.REGISTRY` (the schema leaves
    them to this check, so that a new law is one registry row)."""
    if not isinstance(law, str) or law not in laws.LAWS:
        return f"{where}: {law!r} is not a contact law; choose one of {sorted(laws.LAWS)}"
    given = laws.LAW_DIM[laws.LAWS[law]]
    return f"{where}: {law!r} is a {given}D contact law; give a {dim}D one ({laws.names_of_dim(dim)})"


def _law_name_errors(config: dict) -> list[str]:
    """Every ``law`` of the config that names no law of the registry (the schema leaves the names
    to this check, :data:`mechtemp.dem.laws.REGISTRY`): the scenes', the sweeps', the DEM
    convergence systems' and the sensitivity study's levels; for the last two, whose keys name
    their dimension (``2d``, ``3d``), also a law of the other dimension.  Read defensively: it
    runs beside the schema check, on a config that may fail it."""

    def blocks(value):
        return value.items() if isinstance(value, dict) else ()

    def sub(value, key):
        return value.get(key) if isinstance(value, dict) else None

    found = [(f"scenes.{k}.law", sub(b, "law"), None) for k, b in blocks(config.get("scenes"))]
    found += [(f"sweeps.{k}.law", sub(b, "law"), None) for k, b in blocks(config.get("sweeps"))]
    systems = sub(config.get("convergence_dem"), "systems")
    found += [(f"convergence_dem.systems.{k}.law", sub(b, "law"), k) for k, b in blocks(systems)]
    levels = sub(sub(config.get("sensitivity"), "factors"), "law")
    for k, lv in blocks(levels):
        found += [
            (f"sensitivity.factors.law.{k}.{i}", law, k) for i, law in enumerate(lv if isinstance(lv, list) else [])
        ]
    out = []
    for where, law, key in found:
        if not isinstance(law, str):
            continue  # absent, or named by the schema
        if law not in laws.LAWS:
            out.append(f"{where}: {law!r} is not a contact law; choose one of {sorted(laws.LAWS)}")
        elif key in ("2d", "3d") and not _law_fits(law, int(key[0])):
            out.append(_law_error(where, law, int(key[0])))
    return out


def _law_and_width_errors(where: str, block: dict, items_key: str) -> list[str]:
    """A scene's / sweep's contact law must match its dim, and each of its packings / sizes
    (``items_key``) needs dim - 1 container widths (walls) or none (a periodic cell)."""
    out = []
    dim, law = block["dim"], block["law"]
    if not _law_fits(law, dim):
        out.append(_law_error(f"{where}.law", law, dim) + f" ({where}.dim is {dim})")
    periodic = block.get("boundary", "walls") == "periodic"
    for key, item in block[items_key].items():
        if "file" in item:  # a packing from a file: its box is the file's (_packing_file_errors)
            continue
        if periodic:
            if "width" in item:
                out.append(
                    f"{where}.{items_key}.{key}.width: a periodic cell is square (cubic), sized by n_grains; "
                    f"remove width (or set {where}.boundary: walls)"
                )
            continue
        if "width" not in item:
            out.append(f"{where}.{items_key}.{key}.width: missing: a walled container needs {dim - 1} width(s) [d]")
        elif len(item["width"]) != dim - 1:
            out.append(
                f"{where}.{items_key}.{key}.width: a {dim}D container needs {dim - 1} width(s), got {item['width']!r}"
            )
    return out


def scene_config(config: dict, scene: str) -> dict:
    """The block ``scenes.<scene>`` of the config, or the scene a sweep stands for
    (:func:`sweep_scenes`), or an error naming the defined scenes.  The config itself is not
    changed: a sweep's scenes are derived from it on each call.

    Parameters
    ----------
    config : dict
        The validated config.
    scene : str
        A scene's name.

    Returns
    -------
    dict
        The scene's block.

    Raises
    ------
    ValueError
        If the scene is not defined under ``scenes:``.
    """
    if scene in config["scenes"]:
        return config["scenes"][scene]
    sweeps = sweep_scenes(config)
    if scene not in sweeps:
        raise ValueError(
            f"scene {scene!r} is not defined under 'scenes:' in the config (defined: {sorted(config['scenes'])}"
            + (f"; the sweeps' scenes: {sorted(sweeps)})" if sweeps else ")")
        )
    return sweeps[scene]


def scene_packing(config: dict, scene: str, packing: str) -> dict:
    """Everything one packing of a scene depends on: the packing rule's params
    (:meth:`mechtemp.dem.deposition.PackingParams.from_config` reads them).

    Parameters
    ----------
    config : dict
        The validated config.
    scene, packing : str
        A scene of ``scenes:`` and one of its ``packings``.

    Returns
    -------
    dict
        ``dim``, ``law``, ``polydispersity``, ``material`` (``nu``), ``deposition`` (the top-level
        block with the scene's overrides) and the packing's ``n_grains``, ``width``, ``seed``.

    Raises
    ------
    ValueError
        If the scene or the packing is not defined.
    """
    sc = scene_config(config, scene)
    if packing not in sc["packings"]:
        raise ValueError(f"packing {packing!r} is not defined in scene {scene!r}")
    out = {
        "dim": sc["dim"],
        "law": sc["law"],
        "polydispersity": sc["polydispersity"],
        "material": {"nu": config["material"]["nu"]},
        "deposition": {**config["deposition"], **sc.get("deposition", {})},
        **sc["packings"][packing],
    }
    if sc.get("boundary", "walls") != "walls":  # (absent for walls: those packings stay valid)
        out["boundary"] = sc["boundary"]
        out.setdefault("width", [])
    return out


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


def pressure_over_E(config: dict, dim: int, p: float) -> float:
    """A pressure in the paper's units (2D: units of pressure_unit_2d E, 3D: GPa) over E.

    Parameters
    ----------
    config : dict
        The config (uses ``pressure_unit_2d`` and ``material.E_GPa``).
    dim : int
        Dimension, 2 or 3.
    p : float
        Pressure in the paper's unit.

    Returns
    -------
    float
        p / E.
    """
    from mechtemp.core.units import pressure_to_reduced

    return pressure_to_reduced(p, dim, E_GPa=config["material"]["E_GPa"], pressure_unit_2d=config["pressure_unit_2d"])


def max_valid_pressure(config: dict, dim: int, law: str) -> float:
    """Largest pressure (paper units) within the contact law's validity: a grain of the mean
    diameter at a wall, loaded by the mean force p d^(D-1), overlaps by MAX_MEAN_OVERLAP_D.

    Parameters
    ----------
    config : dict
        The config (uses ``material.nu`` and the pressure units).
    dim : int
        Dimension, 2 or 3.
    law : str
        Contact law name.

    Returns
    -------
    float
        The pressure, in the paper's unit.
    """
    from mechtemp.core.units import reduced_modulus

    R = 0.5
    Es = reduced_modulus(1.0, config["material"]["nu"])
    f = laws.law_row(law).wall_force(R - MAX_MEAN_OVERLAP_D, R, Es)
    return f / pressure_over_E(config, dim, 1.0)


def min_valid_pressure(config: dict, dim: int, law: str) -> float:
    """Smallest pressure (paper units) the engine resolves: a grain of the mean diameter at a
    wall, loaded by the mean force p d^(D-1), overlaps by MIN_MEAN_OVERLAP_D.

    Parameters
    ----------
    config : dict
        The config (uses ``material.nu`` and the pressure units).
    dim : int
        Dimension, 2 or 3.
    law : str
        Contact law name.

    Returns
    -------
    float
        The pressure, in the paper's unit.
    """
    from mechtemp.core.units import reduced_modulus

    R = 0.5
    Es = reduced_modulus(1.0, config["material"]["nu"])
    f = laws.law_row(law).wall_force(R - MIN_MEAN_OVERLAP_D, R, Es)
    return f / pressure_over_E(config, dim, 1.0)


def _pressure_floor_error(config: dict, key: str, p: float, dim: int, law: str) -> list[str]:
    p_min = min_valid_pressure(config, dim, law)
    if p >= p_min:
        return []
    unit = "GPa" if dim == 3 else f"units ({config['pressure_unit_2d']:g} E)"
    return [
        f"{key}: {p!r} {unit} is below the engine's precision for the contact law {law!r}: a contact "
        f"carrying the mean force would overlap a wall by less than {MIN_MEAN_OVERLAP_D:g} d, which float64 "
        f"positions do not resolve (no engine.max_iter converges it); give at least {p_min:.3g} {unit}"
    ]


def _pressure_errors(config: dict, where: str, block: dict) -> list[str]:
    """Pressures within the contact law's validity, each with its own file name p<label>."""
    out = []
    dim, law = block["dim"], block["law"]
    if not _law_fits(law, dim):
        return out  # named by _law_and_width_errors
    unit = "GPa" if dim == 3 else f"units ({config['pressure_unit_2d']:g} E)"
    p_max = max_valid_pressure(config, dim, law)
    labels = {}
    for i, p in enumerate(block["pressures"]):
        if p > p_max:
            out.append(
                f"{where}.pressures.{i}: {p!r} {unit} is beyond the validity of the contact law "
                f"{law!r}: a contact carrying the mean force would overlap a wall by more than "
                f"{MAX_MEAN_OVERLAP_D:g} d (the law is a small-strain law); give at most "
                f"{p_max:.3g} {unit}"
            )
        out += _pressure_floor_error(config, f"{where}.pressures.{i}", p, dim, law)
        labels.setdefault(f"{p:g}", []).append(p)
    for label, ps in labels.items():
        if len(ps) > 1:
            out.append(
                f"{where}.pressures: {' and '.join(map(repr, ps))} map to the same file name "
                f"p{label}.nc (pressures are labelled f'{{p:g}}', 6 significant digits); make them "
                f"differ within 6 digits or drop one"
            )
    return out


def _periodic_packing_errors(where: str, block: dict, item: dict, skin: float) -> list[str]:
    """A periodic cell must be wide enough for the neighbour list's minimum image and hold
    more than a few grains across: its side at random close packing (the densest a jammed
    packing gets) is checked against both, naming ``n_grains``."""
    dim, n = block["dim"], item["n_grains"]
    d_max = 1.0 + block["polydispersity"]
    side = (n * GRAIN_VOLUME[dim] / RANDOM_CLOSE[dim]) ** (1.0 / dim)
    need = max(2.0 * (d_max + skin), MIN_PERIODIC_SIDE_D)
    if side > need:
        return []
    n_min = math.ceil(RANDOM_CLOSE[dim] * need**dim / GRAIN_VOLUME[dim]) + 1
    return [
        f"{where}.n_grains: {n} grains make a periodic cell about {side:.3g} d wide, under the {need:g} d "
        f"it needs (at least {MIN_PERIODIC_SIDE_D:g} grains across, and twice the neighbour list's reach "
        f"{d_max:g} + engine.skin {skin:g} d); raise n_grains to at least {n_min}"
    ]


def _packing_errors(config: dict, where: str, block: dict, item: dict, dep_where: str) -> list[str]:
    """Can this container settle into a packing the measurements can use?  ``where`` is the
    packing's / size's key path; ``dep_where`` the block holding its deposition overrides."""
    if block.get("boundary", "walls") == "periodic":
        return _periodic_packing_errors(where, block, item, config["engine"]["skin"])
    out = []
    dim, n, width = block["dim"], item["n_grains"], item.get("width", [])
    if len(width) != dim - 1:
        return out  # named by _law_and_width_errors
    d_max = 1.0 + block["polydispersity"]
    extent = 2 * BULK_MARGIN_D + d_max
    for k, w in enumerate(width):
        if w < extent:
            out.append(
                f"{where}.width.{k}: {w!r} d holds too few grains: the container must be at least "
                f"{extent:g} d wide (the measurements' bulk region, farther than {BULK_MARGIN_D:g} d "
                f"from every wall, must hold a grain of diameter {d_max:g} d); widen it"
            )
    if out:
        return out
    area = math.prod(width)
    volume = n * GRAIN_VOLUME[dim]
    h_settled = volume / (LOOSEST[dim] * area)  # the settled column is at most this high
    if h_settled < extent:
        n_min = math.ceil(extent * LOOSEST[dim] * area / GRAIN_VOLUME[dim])
        out.append(
            f"{where}.n_grains: {n} grains in a container {width} d wide settle at most "
            f"{h_settled:.3g} d high, under the {extent:g} d the measurements need; raise n_grains "
            f"to at least {n_min} or narrow {where}.width"
        )
        return out
    dep = {**config["deposition"], **block.get("deposition", {})}
    phi0, g, drag, t_max = (dep.get(k) for k in (f"phi_start_{dim}d", "gravity", "drag", "max_time"))
    if None in (phi0, g, t_max):  # deposition keys renamed: nothing to estimate from
        return out
    # the fall, as the deposition's at-rest test bounds it (mechtemp.dem.settling): every grain
    # deposited (those a top cut adds too), of the mean volume of the size distribution
    n_fall = n + top_cut_count(dim, width, block["polydispersity"], dep.get("top_cut", 0.0))
    volume = n_fall * settling.mean_grain_volume(dim, block["polydispersity"])
    fall = max(volume / (phi0 * area) - settling.settled_height_max(volume, area, dim), 0.0)
    t_fall = settling.min_fall_time(volume, area, dim, phi_start=phi0, gravity=g, drag=drag or 0.0)
    if t_max < t_fall:
        key = f"{dep_where}.deposition.max_time" if "max_time" in block.get("deposition", {}) else "deposition.max_time"
        out.append(
            f"{key}: {t_max!r} tau is too short for {where} ({n} grains, width {width} d) to settle: "
            f"the top of its initial gas falls {fall:.3g} d under gravity {g:g}, which takes at "
            f"least {t_fall:.4g} tau; raise max_time well above that (or gravity)"
        )
    return out


def top_cut_count(dim: int, width, polydispersity: float, top_cut: float) -> int:
    """Grains a top cut of ``top_cut`` d deposits above ``n_grains`` (as the deposition counts
    them, :func:`mechtemp.dem.deposition.top_cut_grains`).

    Parameters
    ----------
    dim : int
        Dimension, 2 or 3.
    width : sequence of float
        Container widths [d].
    polydispersity : float
        Half-width of the diameter distribution.
    top_cut : float
        Depth cut off the top [d] (0: no cut).

    Returns
    -------
    int
        The number of extra grains.
    """
    from types import SimpleNamespace

    from mechtemp.dem.deposition import top_cut_grains

    prm = SimpleNamespace(dim=dim, width=tuple(width), polydispersity=polydispersity, top_cut=float(top_cut or 0.0))
    return top_cut_grains(prm)


def _scene_errors(config: dict) -> list[str]:
    out = []
    scenes = config["scenes"]
    for name, sc in scenes.items():
        where = f"scenes.{name}"
        out += _law_and_width_errors(where, sc, "packings")
        out += _pressure_errors(config, where, sc)
        for i, o in enumerate(sc["outputs"]):
            if o in FIGURES and sc["dim"] not in FIGURES[o].dims:
                out.append(
                    f"{where}.outputs.{i}: {o} is a {FIGURES[o].dims_text} figure but {where}.dim is "
                    f"{sc['dim']}; remove it from the outputs"
                )
        if "packings_from" not in sc:
            for key, item in sc["packings"].items():
                if "file" not in item:  # (a file's packing: resolve_packing_files checks it)
                    out += _packing_errors(config, f"{where}.packings.{key}", sc, item, where)
            continue
        src = sc["packings_from"]
        if src not in scenes:
            out.append(f"{where}.packings_from: scene {src!r} is not defined under scenes")
            continue
        if src == name:  # its packings would be its own, unchecked: name none
            out.append(
                f"{where}.packings_from: {src!r} names the scene itself; remove packings_from (the scene "
                f"then deposits its own packings) or name another scene"
            )
            continue
        if "packings_from" in scenes[src]:
            out.append(
                f"{where}.packings_from: scene {src!r} takes its packings from scene "
                f"{scenes[src]['packings_from']!r}; name the scene that deposits them"
            )
            continue
        for key in ("dim", "law", "polydispersity", "packings", "boundary"):
            if sc.get(key) != scenes[src].get(key):
                out.append(f"{where}.{key}: must equal scenes.{src}.{key} (packings_from: {src})")
    return out


def _sweep_errors(config: dict) -> list[str]:
    out = []
    for name, sw in config["sweeps"].items():
        where = f"sweeps.{name}"
        out += _law_and_width_errors(where, sw, "sizes")
        out += _pressure_errors(config, where, sw)
        for size, item in sw["sizes"].items():
            out += _packing_errors(config, f"{where}.sizes.{size}", sw, item, where)
            if f"{name}_{size}" in config["scenes"]:
                out.append(f"{where}.sizes.{size}: its scene name {name}_{size!s} is already defined under scenes")
    return out


def _other_errors(config: dict) -> list[str]:
    out = []
    scenes = config["scenes"]
    owners = {}
    for name in config["reproduce"]:
        if name not in scenes:
            out.append(f"reproduce: scene {name!r} is not defined under scenes")
            continue
        for o in scenes[name]["outputs"]:
            owners.setdefault(o, []).append(name)
    compared = {config["comparison"]["scene_2d"], config["comparison"]["scene_3d"]}
    for o, names in owners.items():
        # the compared scene owns results/figures/<fig>.png; the others keep theirs under results/<scene>/
        if o != "summary" and len(names) > 1 and len(compared.intersection(names)) != 1:
            out.append(
                f"reproduce: {o} is declared by scenes {names}, but results/figures/{o}.png has one "
                f"owner (the comparison scene of its dimension, if it declares it); remove {o} from all "
                f"but one of their outputs"
            )
    cmp = config["comparison"]
    for key, dim in (("scene_2d", 2), ("scene_3d", 3)):
        if cmp[key] in scenes and scenes[cmp[key]]["dim"] != dim:
            out.append(f"comparison.{key}: scene {cmp[key]!r} is {scenes[cmp[key]]['dim']}D; name a {dim}D scene")
    stab = config.get("stability", {}).get("packings", {})
    for key, dim in (("scene_2d", 2), ("scene_3d", 3)):
        if key not in stab:
            continue
        if stab[key] not in scenes:
            out.append(f"stability.packings.{key}: scene {stab[key]!r} is not defined under scenes")
        elif scenes[stab[key]]["dim"] != dim:
            out.append(
                f"stability.packings.{key}: scene {stab[key]!r} is {scenes[stab[key]]['dim']}D; name a {dim}D scene"
            )
    lo, hi = config["fit"]["kappa_bounds"]
    if not lo < hi:
        out.append(f"fit.kappa_bounds: {[lo, hi]!r} is not an interval [low, high] with low < high")
    for dim, sys in config.get("convergence_dem", {}).get("systems", {}).items():
        if _law_fits(sys["law"], int(dim[0])):  # (else named by _law_name_errors)
            p_max = max_valid_pressure(config, int(dim[0]), sys["law"])
            if sys["pressure"] > p_max:
                out.append(
                    f"convergence_dem.systems.{dim}.pressure: {sys['pressure']!r} is beyond the validity "
                    f"of the contact law {sys['law']!r}; give at most {p_max:.3g}"
                )
            out += _pressure_floor_error(
                config, f"convergence_dem.systems.{dim}.pressure", sys["pressure"], int(dim[0]), sys["law"]
            )
    return out


#: sensitivity factors a periodic system cannot vary: only a walled deposit feels them (no fall,
#: no wall, no aspect in a cell sized by n_grains and jammed from a gas by the quasi-static route)
SENSITIVITY_WALLS_ONLY = ("aspect", "restitution", "drag", "gravity", "strain_free", "wall_contacts", "region")


def _sensitivity_errors(config: dict) -> list[str]:
    """The sensitivity study (config ``sensitivity:``): each system's scene exists and has its
    dimension, every contact-law level fits the dimension, every load lies within each law's
    validity, and every container a packing factor asks for can settle (as a scene's packing)."""
    s = config.get("sensitivity")
    if not s:
        return []
    out = []
    for i, job in enumerate(s.get("budget") or []):
        if job.split("/")[0] not in s["systems"]:
            out.append(f"sensitivity.budget.{i}: {job!r}: sensitivity.systems has no {job.split('/')[0]} system")
    for key, sysd in s["systems"].items():
        dim, where = int(key[0]), f"sensitivity.systems.{key}"
        sc = config["scenes"].get(sysd["scene"])
        if sc is None:
            out.append(f"{where}.scene: scene {sysd['scene']!r} is not defined under scenes")
            continue
        if sc["dim"] != dim:
            out.append(f"{where}.scene: scene {sysd['scene']!r} is {sc['dim']}D; name a {dim}D scene")
            continue
        own = {"top_cut": sysd["top_cut"]} if "top_cut" in sysd else {}  # as studies.sensitivity.base_deposition
        boundary = sysd.get("boundary", "walls")
        block = {
            "dim": dim,
            "polydispersity": sc["polydispersity"],
            "deposition": {**sc.get("deposition", {}), **own},
            "boundary": boundary,
        }
        factors = {f: lv[key] for f, lv in s["factors"].items() if key in lv}
        if boundary == "walls" and "width" not in sysd:
            out.append(f"{where}.width: missing: a walled container needs {dim - 1} width(s) [d]")
        else:
            out += _packing_errors(config, where, block, sysd, f"scenes.{sysd['scene']}")
        if boundary == "periodic":
            for f in factors:
                if f in SENSITIVITY_WALLS_ONLY:
                    out.append(
                        f"sensitivity.factors.{f}.{key}: {f} changes nothing in a periodic cell ({where}.boundary: "
                        f"periodic: no fall, no walls, a cell sized by n_grains); remove its {key} levels"
                    )
        laws = [sc["law"]]
        for i, law in enumerate(factors.get("law", [])):
            if not _law_fits(law, dim):
                out.append(_law_error(f"sensitivity.factors.law.{key}.{i}", law, dim))
            else:
                laws.append(law)
        for law in dict.fromkeys(laws):
            p_max = max_valid_pressure(config, dim, law)
            for i, p in enumerate(s["loads"]):
                if p > p_max:
                    out.append(
                        f"sensitivity.loads.{i}: {p!r} is beyond the validity of the contact law {law!r} "
                        f"({dim}D); give at most {p_max:.3g}"
                    )
                out += _pressure_floor_error(config, f"sensitivity.loads.{i}", p, dim, law)
        for i, job in enumerate(s.get("budget") or []):
            d, f = job.split("/")
            if d == key and f not in factors:
                out.append(f"sensitivity.budget.{i}: {job!r} has no levels (no sensitivity.factors.{f}.{d})")
        n0, w0 = sysd["n_grains"], list(sysd.get("width", []))
        for f, levels in factors.items():
            if boundary == "periodic" and f in SENSITIVITY_WALLS_ONLY:
                continue  # refused above
            for i, v in enumerate(levels):
                item, blk = dict(sysd), dict(block)
                if f == "boundary":
                    if v == boundary:
                        continue  # the base, checked above
                    if v == "walls" and not w0:
                        out.append(
                            f"sensitivity.factors.boundary.{key}.{i}: the walls level needs a container: give "
                            f"{where}.width ({dim - 1} width(s) [d])"
                        )
                        continue
                    blk["boundary"] = v
                    item = {"n_grains": n0, **({"width": w0} if v == "walls" else {})}
                elif f == "n_grains":
                    item = {"n_grains": v, "width": [w * (v / n0) ** (1.0 / dim) for w in w0]}
                elif f == "aspect":
                    item = {"n_grains": n0, "width": [w * v for w in w0]}
                elif f == "polydispersity":
                    blk["polydispersity"] = v
                elif f in ("gravity", "drag"):
                    blk["deposition"] = {**blk["deposition"], f: v}
                else:
                    continue
                out += _packing_errors(
                    config, f"sensitivity.factors.{f}.{key}.{i} ({f} = {v!r})", blk, item, f"scenes.{sysd['scene']}"
                )
    return out


def _late_errors(config: dict) -> list[str]:
    """Values that pass the schema but would fail only late, deep inside a job: seeds a result
    file cannot record, picture regions and slabs that hold no grain."""
    out = []

    def seed(key, value):
        if value > MAX_SEED:
            out.append(
                f"{key}: {value!r} is beyond the largest seed a result file records (2^64 - 1 = {MAX_SEED}); "
                f"give a smaller seed"
            )

    for name, sc in config["scenes"].items():
        for key, pk in sc["packings"].items():
            if "seed" in pk:  # (a packing from a file has none)
                seed(f"scenes.{name}.packings.{key}.seed", pk["seed"])
    for name, sw in config["sweeps"].items():
        seed(f"sweeps.{name}.seeds (first + count - 1)", sw["seeds"]["first"] + sw["seeds"]["count"] - 1)
    sens = config.get("sensitivity") or {}
    for d, sysd in (sens.get("systems") or {}).items():
        n = sysd.get("n_packings", sens.get("n_packings", 1))
        seed(f"sensitivity.systems.{d}.first_seed (+ n_packings - 1)", sysd["first_seed"] + n - 1)
    for d, sysd in ((config.get("convergence_dem") or {}).get("systems") or {}).items():
        for i, v in enumerate(sysd["seeds"]):
            seed(f"convergence_dem.systems.{d}.seeds.{i}", v)
    stab = (config.get("stability") or {}).get("packings") or {}
    if "seed" in stab:
        seed("stability.packings.seed", stab["seed"])
    fig = config["figures"]
    if fig["region_size_d"] < MIN_PICTURE_REGION_D:
        out.append(
            f"figures.region_size_d: {fig['region_size_d']!r} d holds too few grains to draw; give at least "
            f"{MIN_PICTURE_REGION_D:g} d"
        )
    if fig["slab_thickness_d"] < MIN_SLAB_D:
        out.append(
            f"figures.slab_thickness_d: {fig['slab_thickness_d']!r} d may hold no grain centre; give at least "
            f"{MIN_SLAB_D:g} d (one mean diameter)"
        )
    return out


def _fit_errors(config: dict) -> list[str]:
    """Fits that cannot inform kappa: too few histogram bins, a fitted range that cannot see the
    decay kappa sets, bounds too narrow to hold an estimate off their ends, too few bootstrap
    replicates for the interval's level, a pooled range that holds no pressure."""
    from mechtemp.analysis import fit as F

    out = []
    h, f = config["histogram"], config["fit"]
    if h["n_bins"] < F.MIN_LSQ_BINS:
        out.append(
            f"histogram.n_bins: {h['n_bins']!r} bin(s) cannot inform kappa (the least-squares fit has one "
            f"parameter and the normalisation ties one bin); give at least {F.MIN_LSQ_BINS}"
        )
    if h["x_max"] < F.MIN_FIT_RANGE:
        out.append(
            f"histogram.x_max: {h['x_max']!r} holds the peak of P(f / fbar) only; the fit needs the bins up to "
            f"at least x = {F.MIN_FIT_RANGE:g} (twice the mean force) to see the decay kappa sets"
        )
    lo, hi = f["kappa_bounds"]
    if lo < hi < 10.0 * lo:
        out.append(
            f"fit.kappa_bounds: {[lo, hi]!r} spans less than a decade: the estimates would sit on its ends "
            f"(pinned, meaning nothing); give bounds at least a factor 10 apart (default [0.001, 1000])"
        )
    need = F.min_boot(f["ci_level"])
    if 0 < f["n_boot"] < need:
        out.append(
            f"fit.n_boot: {f['n_boot']!r} replicates cannot give a {f['ci_level']:g} percentile interval "
            f"(fit.ci_level): each end needs one replicate beyond it; give n_boot >= {need}, or 0 for no interval"
        )
    cdem = config.get("convergence_dem") or {}
    if cdem.get("n_boot") == 1:
        out.append("convergence_dem.n_boot: 1 replicate has no spread; give 0 (none) or at least 2")
    scenes = all_scenes(config)
    for name, sc in scenes.items():
        key = f"fit.pooled_max_pressure_{sc['dim']}d"
        if min(sc["pressures"]) > f[f"pooled_max_pressure_{sc['dim']}d"] * (1 + 1e-12):
            out.append(
                f"{key}: {f[key.split('.')[1]]!r} is below every pressure of scene {name} "
                f"({sorted(sc['pressures'])}): its pooled kappa would pool nothing; raise it to at least "
                f"{min(sc['pressures'])!r} or add a lower pressure"
            )
    s = config.get("sensitivity") or {}
    width0 = h["x_max"] / h["n_bins"]
    for factor, levels in (s.get("factors") or {}).items():
        if factor not in ("bin_width", "bin_range", "fit_range"):
            continue
        for d, vals in levels.items():
            for i, v in enumerate(vals):
                where = f"sensitivity.factors.{factor}.{d}.{i}"
                x_max, width = (h["x_max"], v) if factor == "bin_width" else (v, width0)
                n_bins = max(1, int(round(x_max / width))) if factor != "fit_range" else int(v / width0 + 1e-9)
                if factor != "bin_width" and v < F.MIN_FIT_RANGE:
                    out.append(
                        f"{where}: {v!r}: a fitted range up to x = {v:g} holds the peak of P(f / fbar) only; "
                        f"give at least {F.MIN_FIT_RANGE:g} (twice the mean force)"
                    )
                elif n_bins < F.MIN_LSQ_BINS:
                    out.append(
                        f"{where}: {v!r} leaves {n_bins} bin(s) of width {width:g} on [0, {x_max:g}]; a "
                        f"least-squares kappa needs at least {F.MIN_LSQ_BINS}"
                    )
    return out


def config_errors(config: dict, schema_file: str | Path) -> list[str]:
    """Every problem of the config, one line each naming its key path; [] if none.

    Parameters
    ----------
    config : dict
        The config as given (without schema defaults).
    schema_file : str or Path
        The JSON schema, in YAML (workflow/schemas/config.schema.yaml).

    Returns
    -------
    list of str
        One message per problem.
    """
    schema = yaml.safe_load(Path(schema_file).read_text())
    errors = _schema_errors(config, schema) + _nonfinite_errors(config) + _law_name_errors(config)
    if errors:  # the checks below need every block of the right type and known laws
        return errors
    cfg = _with_defaults(config, schema)
    cfg.setdefault("scenes", {})
    errors = resolve_packing_files(cfg)
    return (
        errors
        + _tolerance_errors(cfg)
        + _scene_errors(cfg)
        + _sweep_errors(cfg)
        + _other_errors(cfg)
        + _sensitivity_errors(cfg)
        + _fit_errors(cfg)
        + _late_errors(cfg)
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


def check_config(
    config: dict, schema_file: str | Path, source: str = "config/config.yaml with any --configfile / --config overrides"
):
    """Raise :class:`ConfigError` listing every problem, or return None.

    Parameters
    ----------
    config : dict
        The config as given.
    schema_file : str or Path
        The JSON schema, in YAML.
    source : str
        Where the config came from, for the message.

    Raises
    ------
    ConfigError
        If :func:`config_errors` finds any problem.
    """
    errors = config_errors(config, schema_file)
    if errors:
        raise ConfigError(f"invalid configuration ({source}):\n  " + "\n  ".join(errors))


# ------------------------------------------------------------------ pass 3: resources
def machine_limits(global_resources: dict | None = None) -> dict:
    """Per-job limits: {resource: (limit, what sets it)}.  ``--resources mem_mb=... runtime=...``
    (command line or a profile's ``resources:``) wins; else this machine's memory and
    :data:`MAX_JOB_MINUTES`.

    Parameters
    ----------
    global_resources : dict, optional
        Snakemake's global resources (values or objects with a ``value``).

    Returns
    -------
    dict
        ``mem_mb`` (MB) and ``runtime`` (minutes), each (limit, what sets it).
    """
    import os

    given = {k: getattr(v, "value", v) for k, v in (global_resources or {}).items()}
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    limits = {
        "mem_mb": (int(mem), "this machine's memory"),
        "runtime": (MAX_JOB_MINUTES, "the 7-day cap on one job (--resources runtime=<minutes> sets another)"),
    }
    for k, how in (("mem_mb", "--resources mem_mb"), ("runtime", "--resources runtime")):
        if isinstance(given.get(k), (int, float)):
            limits[k] = (given[k], how)
    return limits


def resource_errors(config: dict, estimate, limits: dict) -> list[str]:
    """Jobs whose estimate exceeds a limit, each naming the key to change.

    ``estimate(job, scene, packing=None, pressure=None)`` -> {"mem_mb": ..., "runtime": ...}
    for job "packing", "compaction" or "scene" (the analysis of a whole scene), from the
    resource model of workflow/rules/common.smk; ``limits`` as :func:`machine_limits`.

    Parameters
    ----------
    config : dict
        The config with schema defaults (the sweeps' scenes are derived, :func:`all_scenes`).
    estimate : callable
        The resource model, as above.
    limits : dict
        From :func:`machine_limits`.

    Returns
    -------
    list of str
        One message per job (or group of alike jobs) over a limit.
    """
    origin = {
        f"{n}_{s}": (f"sweeps.{n}.sizes.{s}", f"sweeps.{n}") for n, sw in config["sweeps"].items() for s in sw["sizes"]
    }
    out = []

    def first_over(res, jobs):
        """The message of the first job in ``jobs`` over the ``res`` limit, or None."""
        limit, how = limits[res]
        unit = "MB" if res == "mem_mb" else "min"
        for key, what, change, job, kw in jobs:
            value = estimate(job, **kw)[res]
            if value > limit:
                return (
                    f"{key}: {what}: the {job} job needs ~{value:,} {unit} by the resource model "
                    f"(workflow/rules/common.smk), over {how}, {limit:,} {unit}, by {value / limit:.3g}x; "
                    f"{change}"
                )
        return None

    for name, sc in all_scenes(config).items():
        n_where, p_where = origin.get(name, (None, f"scenes.{name}"))
        for key, pk in sc["packings"].items():
            n_key = f"{n_where or f'scenes.{name}.packings.{key}'}.n_grains"
            what = f"{pk['n_grains']} grains"
            dep = {**config["deposition"], **sc.get("deposition", {})}
            periodic = sc.get("boundary", "walls") == "periodic"  # no fall, no top cut
            extra = (
                0 if periodic else top_cut_count(sc["dim"], pk["width"], sc["polydispersity"], dep.get("top_cut", 0.0))
            )
            deposited = f"{what} (+ {extra} deposited above them for deposition.top_cut)" if extra else what
            jobs = (
                []
                if "packings_from" in sc
                else [(n_key, deposited, "lower n_grains (or top_cut)", "packing", {"scene": name, "packing": key})]
            )
            jobs += [
                (
                    f"{n_key} / {p_where}.pressures.{i}",
                    f"{what} at pressure {p!r}",
                    "lower n_grains or raise the pressure",
                    "compaction",
                    {"scene": name, "packing": key, "pressure": p},
                )
                for i, p in enumerate(sc["pressures"])
            ]
            out += [m for m in (first_over("mem_mb", jobs), first_over("runtime", jobs)) if m]
            if n_where:
                break  # a sweep's packings of one size are alike: one message per size
        n_total = sum(p["n_grains"] for p in sc["packings"].values())
        msg = first_over(
            "mem_mb",
            [
                (
                    n_where or f"scenes.{name}",
                    f"{n_total} grains x {len(sc['pressures'])} pressures",
                    "fewer or smaller packings or pressures",
                    "scene",
                    {"scene": name},
                )
            ],
        )
        out += [msg] if msg else []
    return out


def check_resources(config: dict, estimate, limits: dict):
    """Raise :class:`ConfigError` for jobs that cannot fit (see :func:`resource_errors`).

    Parameters
    ----------
    config : dict
        The config with schema defaults (the sweeps' scenes are derived, :func:`all_scenes`).
    estimate : callable
        The resource model (:func:`resource_errors`).
    limits : dict
        From :func:`machine_limits`.

    Raises
    ------
    ConfigError
        If a job's estimate exceeds a limit.
    """
    errors = resource_errors(config, estimate, limits)
    if errors:
        raise ConfigError("these sizes do not fit (config/config.yaml with any overrides):\n  " + "\n  ".join(errors))


def all_scenes(config: dict) -> dict:
    """Every scene the workflow builds: those under ``scenes:`` and those the sweeps stand for
    (:func:`sweep_scenes`), in a new mapping (the config is not changed).

    Parameters
    ----------
    config : dict
        The validated config.

    Returns
    -------
    dict
        Scene name -> scene block.
    """
    return {**config["scenes"], **sweep_scenes(config)}


def sweep_scenes(config: dict) -> dict:
    """The scenes a sweep stands for (config ``sweeps:``): one per size, named
    ``<sweep>_<size>``, whose packings ``s<seed>`` are every seed of the sweep at that size,
    each compacted at every pressure of the sweep.  Seeds x pressures x sizes jobs.  A sweep's
    ``boundary`` (walls when absent) is its scenes'; a periodic sweep's packings have no width.

    Parameters
    ----------
    config : dict
        The config (its ``sweeps:``, if any).

    Returns
    -------
    dict
        Scene name -> scene block, as under ``scenes:``.
    """
    out = {}
    for name, sw in (config.get("sweeps") or {}).items():
        seeds = range(sw["seeds"]["first"], sw["seeds"]["first"] + sw["seeds"]["count"])
        for size, sz in sw["sizes"].items():
            periodic = sw.get("boundary", "walls") == "periodic"  # a cell sized by n_grains: no width
            shape = {} if periodic or "width" not in sz else {"width": list(sz["width"])}  # (missing: refused)
            sc = {
                "outputs": ["summary"],
                "dim": sw["dim"],
                "law": sw["law"],
                "polydispersity": sw["polydispersity"],
                "pressures": list(sw["pressures"]),
                "packings": {f"s{s}": {"n_grains": sz["n_grains"], **shape, "seed": s} for s in seeds},
            }
            if periodic:  # (absent for walls: a walled sweep's scenes stay as they were)
                sc["boundary"] = "periodic"
            if sw.get("deposition"):
                sc["deposition"] = dict(sw["deposition"])
            out[f"{name}_{size}"] = sc
    return out
