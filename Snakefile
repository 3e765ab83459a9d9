# fingernail — from the rig's files (data/raw) to validated force prediction (results/).
# Thin on purpose: configuration, validation, the rule files and the final targets.
from snakemake.utils import min_version, validate

min_version("8.0")


configfile: "config/config.yaml"


validate(config, "config/schema/config.schema.yaml")


include: "rules/common.smk"
include: "rules/ingest.smk"


rule all:
    input:
        get_all_targets(),
    default_target: True
