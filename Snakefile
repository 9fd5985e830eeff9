# mechtemp: reproduction of Ngan, Phys. Rev. E 68, 011301 (2003).
# Thin: load and validate the config, then include the rules.
from snakemake.utils import min_version, validate

min_version("9.0")

from mechtemp.config import check_config, check_config_files, check_resources, machine_limits, resolve_packing_files

# each config file a mapping, no key twice, named if not (Snakemake's own message names no file)
check_config_files(["config/config.yaml", *workflow.overwrite_configfiles])


configfile: "config/config.yaml"


check_config(config, "workflow/schemas/config.schema.yaml")  # names every bad key, before any job
validate(config, "workflow/schemas/config.schema.yaml")  # fills the schema's defaults
resolve_packing_files(config)  # a packing given as a file: its n_grains, box and SHA-256


# File-name parts: scene and packing names as the config schema allows them, pressure labels
# as common.smk's pressure_label writes them (0.0001, 10, 1e-05).
wildcard_constraints:
    scene="[A-Za-z][A-Za-z0-9_]*",
    packing="[A-Za-z][A-Za-z0-9_]*",
    pressure="[0-9][0-9.e+-]*",


# Quick rules (seconds, little memory): with an executor such as SLURM (profiles/slurm) they
# run on the submitting node instead of waiting in the queue.
localrules:
    summary,
    paper_figure,
    comparison,
    comparison_pair,
    sweep_pool,
    theory_table,
    theory_disagreements,
    theory_figure,
    theory_convergence,


include: "workflow/rules/common.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/dem.smk"
include: "workflow/rules/stability.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/convergence.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/export.smk"  # not in the default target
include: "workflow/rules/sensitivity.smk"  # not in the default target


if workflow.is_main_process:  # sizes that cannot fit this machine or the limits: refused before the DAG
    check_resources(config, job_estimate, machine_limits(workflow.global_resources))


rule all:
    default_target: True
    input:
        reproduce_targets(),
