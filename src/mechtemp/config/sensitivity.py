"""The config check of the sensitivity budget (config ``sensitivity:``): its systems, factors,
levels and loads.
"""

from __future__ import annotations

from mechtemp.config import _law_error, _law_fits, _packing_errors, _pressure_floor_error, max_valid_pressure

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
