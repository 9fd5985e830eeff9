# mechtemp: reproduction of Ngan, Phys. Rev. E 68, 011301 (2003).
# Thin: load and validate the config, then include the rules.
from snakemake.utils import min_version, validate

min_version("9.0")

configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/dem.smk"


rule all:
    default_target: True
    input:
        reproduce_targets(),
