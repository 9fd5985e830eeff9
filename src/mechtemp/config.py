"""Config validation at the door: every error names its key path and the bad value,
before Snakemake builds the DAG (so before any compute starts)."""

from __future__ import annotations

from pathlib import Path

import yaml

LAW_DIM = {"paper2d": 2, "linear2d": 2, "paper3d": 3, "hertz3d": 3}


class ConfigError(ValueError):
    pass


def _law_and_width_errors(where: str, block: dict, items_key: str) -> list[str]:
    """A scene's / sweep's contact law must match its dim, and each of its packings / sizes
    (``items_key``) needs dim - 1 container widths."""
    out = []
    dim, law = block.get("dim"), block.get("law")
    if law in LAW_DIM and dim in (2, 3) and LAW_DIM[law] != dim:
        out.append(f"{where}.law: {law!r} is a {LAW_DIM[law]}D contact law but {where}.dim is {dim}")
    for key, item in (block.get(items_key) or {}).items():
        if isinstance(item, dict) and dim in (2, 3) and isinstance(item.get("width"), list) \
                and len(item["width"]) != dim - 1:
            out.append(f"{where}.{items_key}.{key}.width: a {dim}D container needs {dim - 1} "
                       f"width(s), got {item['width']!r}")
    return out


def _path(parts) -> str:
    return ".".join(str(p) for p in parts) or "<top level>"


def config_errors(config: dict, schema_file: str | Path) -> list[str]:
    """All schema violations plus the cross-field rules, one line each."""
    import jsonschema

    schema = yaml.safe_load(Path(schema_file).read_text())
    validator = jsonschema.Draft202012Validator(schema)
    out = []
    for e in sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path))):
        bad = "" if e.validator in ("required", "additionalProperties") else f" (got {e.instance!r})"
        out.append(f"{_path(e.absolute_path)}: {e.message}{bad}" if bad and repr(e.instance) not in e.message
                   else f"{_path(e.absolute_path)}: {e.message}")
    for name, sc in (config.get("scenes") or {}).items():
        if isinstance(sc, dict):
            out += _law_and_width_errors(f"scenes.{name}", sc, "packings")
    scenes = config.get("scenes") or {}
    for name, sc in scenes.items():
        src = sc.get("packings_from") if isinstance(sc, dict) else None
        if src is None:
            continue
        if src not in scenes:
            out.append(f"scenes.{name}.packings_from: scene {src!r} is not defined under scenes")
            continue
        for key in ("dim", "law", "polydispersity", "packings"):
            if sc.get(key) != scenes[src].get(key):
                out.append(f"scenes.{name}.{key}: must equal scenes.{src}.{key} (packings_from: {src})")
    for name, sw in (config.get("sweeps") or {}).items():
        if not isinstance(sw, dict):
            continue
        out += _law_and_width_errors(f"sweeps.{name}", sw, "sizes")
        for size in (sw.get("sizes") or {}):
            if f"{name}_{size}" in scenes:
                out.append(f"sweeps.{name}.sizes.{size}: its scene name {name}_{size!s} is already "
                           f"defined under scenes")
    for name in config.get("reproduce", []) or []:
        if name not in (config.get("scenes") or {}):
            out.append(f"reproduce: scene {name!r} is not defined under scenes")
    return out


def check_config(config: dict, schema_file: str | Path,
                 source: str = "config/config.yaml with any --configfile / --config overrides"):
    """Raise :class:`ConfigError` listing every problem, or return None."""
    errors = config_errors(config, schema_file)
    if errors:
        raise ConfigError(f"invalid configuration ({source}):\n  " + "\n  ".join(errors))


def sweep_scenes(config: dict) -> dict:
    """The scenes a sweep stands for (config ``sweeps:``): one per size, named
    ``<sweep>_<size>``, whose packings ``s<seed>`` are every seed of the sweep at that size,
    each compacted at every pressure of the sweep.  Seeds x pressures x sizes jobs."""
    out = {}
    for name, sw in (config.get("sweeps") or {}).items():
        seeds = range(sw["seeds"]["first"], sw["seeds"]["first"] + sw["seeds"]["count"])
        for size, sz in sw["sizes"].items():
            sc = {"outputs": ["summary"], "dim": sw["dim"], "law": sw["law"],
                  "polydispersity": sw["polydispersity"], "pressures": list(sw["pressures"]),
                  "packings": {f"s{s}": {"n_grains": sz["n_grains"], "width": list(sz["width"]), "seed": s}
                               for s in seeds}}
            if sw.get("deposition"):
                sc["deposition"] = dict(sw["deposition"])
            out[f"{name}_{size}"] = sc
    return out
