"""The config check of the sensitivity budget (config ``sensitivity:``): its systems, factors,
levels and loads.
"""

from __future__ import annotations

from mechtemp.config import _law_error, _law_fits, _packing_errors, _pressure_floor_error, max_valid_pressure

#: sensitivity factors a periodic system cannot vary: only a walled deposit feels them (no fall,
#: no wall, no aspect in a cell sized by n_grains and jammed from a gas by the quasi-static route)
SENSITIVITY_WALLS_ONLY = ("aspect", "restitution", "drag", "gravity", "strain_free", "wall_contacts", "region")


def level_packing(factor: str, level, system: dict, dim: int) -> dict | None:
    """What a packing factor's level changes in the base packing: the PackingParams fields it
    sets (the one place that says so: the budget builds its packings from it, the config check
    checks the containers it gives), or None for a factor that changes no packing.

    Parameters
    ----------
    factor : str
        The factor's name (config ``sensitivity.factors``).
    level
        Its level.
    system : dict
        The sensitivity system (config ``sensitivity.systems.<dim>d``: ``n_grains``, ``width``).
    dim : int
        Dimension D.

    Returns
    -------
    dict or None
    """
    width = [float(w) for w in system.get("width", [])]
    if factor == "n_grains":
        scale = (int(level) / system["n_grains"]) ** (1.0 / dim)  # widths as N^(1/D): the same aspect
        return {"n_grains": int(level), "width": tuple(w * scale for w in width)}
    if factor == "aspect":
        return {"width": tuple(w * float(level) for w in width)}
    if factor == "boundary":
        if str(level) == "periodic":
            return {"boundary": "periodic", "width": ()}  # a cell sized by N
        return {"boundary": "walls", "width": tuple(width)}
    if factor in ("polydispersity", "restitution", "drag", "gravity"):
        return {factor: float(level)}
    if factor == "strain_free":
        return {factor: str(level)}
    return None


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
                change = level_packing(f, v, sysd, dim)
                if change is None or f in ("restitution", "strain_free"):
                    continue  # no container or size to check
                if f == "boundary" and v == boundary:
                    continue  # the base, checked above
                if f == "boundary" and v == "walls" and not w0:
                    out.append(
                        f"sensitivity.factors.boundary.{key}.{i}: the walls level needs a container: give "
                        f"{where}.width ({dim - 1} width(s) [d])"
                    )
                    continue
                item = {"n_grains": change.get("n_grains", n0), "width": list(change.get("width", w0))}
                if change.get("boundary", boundary) == "periodic":
                    del item["width"]
                blk = dict(block, boundary=change.get("boundary", boundary))
                if "polydispersity" in change:
                    blk["polydispersity"] = change["polydispersity"]
                for k in ("gravity", "drag"):
                    if k in change:
                        blk["deposition"] = {**blk["deposition"], k: change[k]}
                out += _packing_errors(
                    config, f"sensitivity.factors.{f}.{key}.{i} ({f} = {v!r})", blk, item, f"scenes.{sysd['scene']}"
                )
    return out
