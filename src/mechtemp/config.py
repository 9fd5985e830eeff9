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

LAW_DIM = {"paper2d": 2, "linear2d": 2, "paper3d": 3, "hertz3d": 3}
# a container side must hold the measurements' bulk region (grains farther than 2 d from every
# wall, mechtemp.measure.bulk_mask) and one largest grain in it
BULK_MARGIN_D = 2.0
# lowest box packing fraction of a settled frictionless packing (tests/test_compaction.py sees
# 0.70-0.86 in 2D, 0.45-0.66 in 3D): bounds the settled height from above
LOOSEST = {2: 0.70, 3: 0.45}
GRAIN_VOLUME = {2: math.pi / 4, 3: math.pi / 6}  # of a grain of the mean diameter d = 1
# validity of the contact laws: a contact carrying the mean force ~ p d^(D-1) at a wall must
# overlap by less than a quarter diameter (the laws are small-strain laws, ~0.1 d; the paper's
# highest loads reach 0.06 d (2D, 10 units) and 0.12 d (3D, 10 GPa) at the mean force)
MAX_MEAN_OVERLAP_D = 0.25
MAX_JOB_MINUTES = 7 * 24 * 60  # longest job accepted unless --resources runtime=... says


class ConfigError(ValueError):
    """An invalid configuration or sizes that do not fit; the message lists every problem."""

    pass


#: the shipped config of a source checkout (src/mechtemp/config.py -> config/config.yaml)
DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "config" / "config.yaml"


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
    """
    f = Path(DEFAULT_CONFIG if path is None else path)
    if not f.is_file():
        raise FileNotFoundError(
            f"no config at {f}: pass the path of a config.yaml (the shipped one is "
            f"config/config.yaml of the repository)"
        )
    return yaml.safe_load(f.read_text())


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
def _schema_errors(config: dict, schema: dict) -> list[str]:
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema)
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

    base = jsonschema.Draft202012Validator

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


def _law_and_width_errors(where: str, block: dict, items_key: str) -> list[str]:
    """A scene's / sweep's contact law must match its dim, and each of its packings / sizes
    (``items_key``) needs dim - 1 container widths."""
    out = []
    dim, law = block["dim"], block["law"]
    if LAW_DIM[law] != dim:
        out.append(f"{where}.law: {law!r} is a {LAW_DIM[law]}D contact law but {where}.dim is {dim}")
    for key, item in block[items_key].items():
        if len(item["width"]) != dim - 1:
            out.append(
                f"{where}.{items_key}.{key}.width: a {dim}D container needs {dim - 1} width(s), got {item['width']!r}"
            )
    return out


def scene_config(config: dict, scene: str) -> dict:
    """The block ``scenes.<scene>`` of the config, or an error naming the defined scenes.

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
    if scene not in config["scenes"]:
        raise ValueError(
            f"scene {scene!r} is not defined under 'scenes:' in the config (defined: {sorted(config['scenes'])})"
        )
    return config["scenes"][scene]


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
    return {
        "dim": sc["dim"],
        "law": sc["law"],
        "polydispersity": sc["polydispersity"],
        "material": {"nu": config["material"]["nu"]},
        "deposition": {**config["deposition"], **sc.get("deposition", {})},
        **sc["packings"][packing],
    }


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
    from mechtemp.dem.contact import LAWS, wall_force_energy

    R = 0.5
    Es = reduced_modulus(1.0, config["material"]["nu"])
    f = float(wall_force_energy.py_func(LAWS[law], R - MAX_MEAN_OVERLAP_D, R, Es)[0])
    return f / pressure_over_E(config, dim, 1.0)


def _pressure_errors(config: dict, where: str, block: dict) -> list[str]:
    """Pressures within the contact law's validity, each with its own file name p<label>."""
    out = []
    dim, law = block["dim"], block["law"]
    if LAW_DIM[law] != dim:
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
        labels.setdefault(f"{p:g}", []).append(p)
    for label, ps in labels.items():
        if len(ps) > 1:
            out.append(
                f"{where}.pressures: {' and '.join(map(repr, ps))} map to the same file name "
                f"p{label}.nc (pressures are labelled f'{{p:g}}', 6 significant digits); make them "
                f"differ within 6 digits or drop one"
            )
    return out


def _packing_errors(config: dict, where: str, block: dict, item: dict, dep_where: str) -> list[str]:
    """Can this container settle into a packing the measurements can use?  ``where`` is the
    packing's / size's key path; ``dep_where`` the block holding its deposition overrides."""
    out = []
    dim, n, width = block["dim"], item["n_grains"], item["width"]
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
    fall = max(volume / (phi0 * area) - h_settled, 0.0)  # the top of the initial gas falls at least this far
    t_fall = max(math.sqrt(2 * fall / g), (drag or 0.0) * fall / g)  # free fall, drag-limited fall
    if t_max < t_fall:
        key = f"{dep_where}.deposition.max_time" if "max_time" in block.get("deposition", {}) else "deposition.max_time"
        out.append(
            f"{key}: {t_max!r} tau is too short for {where} ({n} grains, width {width} d) to settle: "
            f"the top of its initial gas falls {fall:.3g} d under gravity {g:g}, which takes at "
            f"least {t_fall:.4g} tau; raise max_time well above that (or gravity)"
        )
    return out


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
                out += _packing_errors(config, f"{where}.packings.{key}", sc, item, where)
            continue
        src = sc["packings_from"]
        if src not in scenes:
            out.append(f"{where}.packings_from: scene {src!r} is not defined under scenes")
            continue
        for key in ("dim", "law", "polydispersity", "packings"):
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
    for o, names in owners.items():
        if o != "summary" and len(names) > 1:
            out.append(
                f"reproduce: {o} is declared by scenes {names}, but results/figures/{o}.png has one "
                f"owner; remove {o} from all but one of their outputs"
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
        if LAW_DIM[sys["law"]] == int(dim[0]):
            p_max = max_valid_pressure(config, int(dim[0]), sys["law"])
            if sys["pressure"] > p_max:
                out.append(
                    f"convergence_dem.systems.{dim}.pressure: {sys['pressure']!r} is beyond the validity "
                    f"of the contact law {sys['law']!r}; give at most {p_max:.3g}"
                )
    return out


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
        block = {"dim": dim, "polydispersity": sc["polydispersity"], "deposition": {**sc.get("deposition", {}), **own}}
        out += _packing_errors(config, where, block, sysd, f"scenes.{sysd['scene']}")
        factors = {f: lv[key] for f, lv in s["factors"].items() if key in lv}
        laws = [sc["law"]]
        for i, law in enumerate(factors.get("law", [])):
            if LAW_DIM[law] != dim:
                out.append(
                    f"sensitivity.factors.law.{key}.{i}: {law!r} is a {LAW_DIM[law]}D contact law; give a {dim}D one"
                )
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
        for i, job in enumerate(s.get("budget") or []):
            d, f = job.split("/")
            if d == key and f not in factors:
                out.append(f"sensitivity.budget.{i}: {job!r} has no levels (no sensitivity.factors.{f}.{d})")
        n0, w0 = sysd["n_grains"], list(sysd["width"])
        for f, levels in factors.items():
            for i, v in enumerate(levels):
                item, blk = dict(sysd), dict(block)
                if f == "n_grains":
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
    errors = _schema_errors(config, schema) + _nonfinite_errors(config)
    if errors:  # the checks below need every block of the right type
        return errors
    cfg = _with_defaults(config, schema)
    cfg.setdefault("scenes", {})
    return (
        _tolerance_errors(cfg) + _scene_errors(cfg) + _sweep_errors(cfg) + _other_errors(cfg) + _sensitivity_errors(cfg)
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
        The config with schema defaults and the sweeps' scenes.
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

    for name, sc in config["scenes"].items():
        n_where, p_where = origin.get(name, (None, f"scenes.{name}"))
        for key, pk in sc["packings"].items():
            n_key = f"{n_where or f'scenes.{name}.packings.{key}'}.n_grains"
            what = f"{pk['n_grains']} grains"
            jobs = (
                []
                if "packings_from" in sc
                else [(n_key, what, "lower n_grains", "packing", {"scene": name, "packing": key})]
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
        The config with schema defaults and the sweeps' scenes.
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


def sweep_scenes(config: dict) -> dict:
    """The scenes a sweep stands for (config ``sweeps:``): one per size, named
    ``<sweep>_<size>``, whose packings ``s<seed>`` are every seed of the sweep at that size,
    each compacted at every pressure of the sweep.  Seeds x pressures x sizes jobs.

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
            sc = {
                "outputs": ["summary"],
                "dim": sw["dim"],
                "law": sw["law"],
                "polydispersity": sw["polydispersity"],
                "pressures": list(sw["pressures"]),
                "packings": {
                    f"s{s}": {"n_grains": sz["n_grains"], "width": list(sz["width"]), "seed": s} for s in seeds
                },
            }
            if sw.get("deposition"):
                sc["deposition"] = dict(sw["deposition"])
            out[f"{name}_{size}"] = sc
    return out
