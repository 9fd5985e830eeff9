# Helpers shared by the rules: no physics here.
import json

PAPER_VALUES = "config/paper/paper_values.yaml"


def reproduce_targets():
    """What `snakemake -j2` builds: the full reproduction as far as it exists."""
    return [
        "results/tables/table1.csv",
        "results/tables/table2.csv",
        "results/tables/table_disagreements.md",
        "results/figures/fig1.png",
        "results/figures/fig2.png",
        "results/convergence/theory_error_vs_runtime.csv",
    ]


def config_json(*keys):
    """The resolved config subset under `keys`, as a JSON string (a rule param, so a change
    of any of these values reruns the rule)."""
    return json.dumps({k: config[k] for k in keys}, sort_keys=True)


# ------------------------------------------------------------------ scenes
def scene(name):
    if name not in config["scenes"]:
        raise ValueError(f"scene {name!r} is not defined under 'scenes:' in the config "
                         f"(defined: {sorted(config['scenes'])})")
    return config["scenes"][name]


def pressure_label(p):
    """Canonical file-name label of a pressure in the paper's units: 1e-4 -> '0.0001'."""
    return f"{p:g}"


def scene_pressure(scene_name, label):
    """The scene's pressure whose label is `label` (no float parsing of file names)."""
    for p in scene(scene_name)["pressures"]:
        if pressure_label(p) == label:
            return p
    raise ValueError(f"pressure {label!r} is not in scene {scene_name!r}'s pressures "
                     f"{scene(scene_name)['pressures']}")


def packing_params(wc):
    """Everything a packing depends on (a rule param: changing any value reruns it)."""
    sc = scene(wc.scene)
    if wc.packing not in sc["packings"]:
        raise ValueError(f"packing {wc.packing!r} is not defined in scene {wc.scene!r}")
    return {"dim": sc["dim"], "law": sc["law"], "polydispersity": sc["polydispersity"],
            "material": config["material"], "deposition": config["deposition"],
            **sc["packings"][wc.packing]}


def compaction_params(wc):
    sc = scene(wc.scene)
    return {"dim": sc["dim"], "law": sc["law"], "material": config["material"],
            "pressure_unit_2d": config["pressure_unit_2d"], "engine": config["engine"],
            "pressure": scene_pressure(wc.scene, wc.pressure)}


def compactions_of(scene_name):
    sc = scene(scene_name)
    return [f"results/{scene_name}/compactions/{k}/p{pressure_label(p)}.nc"
            for k in sc["packings"] for p in sc["pressures"]]
