# mechtemp: reproduction of Ngan, Phys. Rev. E 68, 011301 (2003).
# Thin: load and validate the config, then include the rules.
from snakemake.utils import min_version, validate

min_version("9.0")

configfile: "config/config.yaml"


from mechtemp.config import check_config

check_config(config, "workflow/schemas/config.schema.yaml")  # names every bad key, before any job
validate(config, "workflow/schemas/config.schema.yaml")  # fills the schema's defaults


include: "workflow/rules/common.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/dem.smk"
include: "workflow/rules/stability.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/convergence.smk"
include: "workflow/rules/sweep.smk"


rule all:
    default_target: True
    input:
        reproduce_targets(),
