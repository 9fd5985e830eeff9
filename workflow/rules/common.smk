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
