"""Config validation at the door: every error names its key path and the bad value and says
what to change, before Snakemake builds the DAG (so before any compute starts).

Two passes.  :func:`config_errors` checks the structure first (the JSON schema, plus: every
number finite); only a config of the right shape goes on to the physical checks (ranges that
depend on other keys, combinations that cannot be built).  :func:`resource_errors` (called
by the Snakefile once the rules' resource model is loaded) refuses sizes whose memory or
run-time estimate does not fit this machine or the per-job limits.

The package: this module (the schema and the physical checks of scenes, sweeps and the
studies' systems), :mod:`mechtemp.config.reading` (the config files, strict YAML),
:mod:`mechtemp.config.fit` (the fit block), :mod:`mechtemp.config.inputs` (packing and
compaction files: read at the door, checked against the config that asks for them),
:mod:`mechtemp.config.sensitivity` (the sensitivity budget's systems and factors) and
:mod:`mechtemp.config.resources` (pass 3).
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


def _pressure_at_overlap(config: dict, dim: int, law: str, overlap: float) -> float:
    """The pressure (paper units) at which a grain of the mean diameter at a wall, loaded by the
    mean force p d^(D-1), overlaps by ``overlap`` [d] under the contact law ``law``."""
    from mechtemp.core.units import reduced_modulus

    R = 0.5
    Es = reduced_modulus(1.0, config["material"]["nu"])
    return laws.law_row(law).wall_force(R - overlap, R, Es) / pressure_over_E(config, dim, 1.0)


def max_valid_pressure(config: dict, dim: int, law: str) -> float:
    """Largest pressure (paper units) within the contact law's validity: the mean grain at a wall
    overlaps by MAX_MEAN_OVERLAP_D (:func:`_pressure_at_overlap`).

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
    return _pressure_at_overlap(config, dim, law, MAX_MEAN_OVERLAP_D)


def min_valid_pressure(config: dict, dim: int, law: str) -> float:
    """Smallest pressure (paper units) the engine resolves: the mean grain at a wall overlaps by
    MIN_MEAN_OVERLAP_D (:func:`_pressure_at_overlap`).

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
    return _pressure_at_overlap(config, dim, law, MIN_MEAN_OVERLAP_D)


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


def _route_errors(config: dict, where: str, block: dict) -> list[str]:
    """The quasi-static route's stresses (mechtemp.dem.deposition.unload_stages), named at the
    key that sets them: the scene's deposition override or the top-level block."""
    over = block.get("deposition", {})
    dep = {**config["deposition"], **over}

    def key(k):
        return f"{where}.deposition.{k}" if k in over else f"deposition.{k}"

    jam, unload = dep.get("jam_pressure"), dep.get("unload_pressure")
    if None in (jam, unload) or unload <= jam:
        return []
    return [
        f"{key('unload_pressure')}: {unload!r} E is above {key('jam_pressure')} = {jam!r} E for {where}: "
        f"the route unloads from the press down to it; lower it"
    ]


def _scene_errors(config: dict) -> list[str]:
    out = []
    scenes = config["scenes"]
    for name, sc in scenes.items():
        where = f"scenes.{name}"
        out += _law_and_width_errors(where, sc, "packings")
        out += _pressure_errors(config, where, sc)
        out += _route_errors(config, where, sc)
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
        out += _route_errors(config, where, sw)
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


# the parts in their own modules (they use the helpers above), exported here as before
from mechtemp.config.fit import _fit_errors  # noqa: E402, F401
from mechtemp.config.inputs import (  # noqa: E402, F401
    DEPOSITION_KEYS,
    FILE_KEYS,
    check_input_file,
    input_file_difference,
    resolve_packing_files,
)
from mechtemp.config.reading import (  # noqa: E402, F401
    DEFAULT_CONFIG,
    check_config_files,
    load_config,
    read_config_file,
)
from mechtemp.config.resources import check_resources, machine_limits, resource_errors  # noqa: E402, F401
from mechtemp.config.sensitivity import SENSITIVITY_WALLS_ONLY, _sensitivity_errors  # noqa: E402, F401
