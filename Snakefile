# fingernail — from the rig's files (data/raw) to validated force prediction (results/).
# Thin on purpose: configuration, validation, the rule files and the final targets.
from snakemake.utils import min_version, validate

from fingernail.threads import one_blas_thread

min_version("8.0")
# every job runs on one core (fingernail/threads.py); set before any job imports NumPy
one_blas_thread()


configfile: "config/config.yaml"


validate(config, "config/schema/config.schema.yaml")


report: "rules/report/workflow.rst"


include: "rules/common.smk"
include: "rules/simulate.smk"
include: "rules/ingest.smk"
include: "rules/register.smk"
include: "rules/evaluate.smk"
include: "rules/study.smk"
include: "rules/sensitivity.smk"
include: "rules/rigs.smk"
include: "rules/visits.smk"
include: "rules/calibration.smk"
include: "rules/adaptive.smk"


rule all:
    input:
        get_all_targets(),
    default_target: True


# `snakemake -j2 sensitivity`: which physics limits force prediction (rules/sensitivity.smk)
rule sensitivity:
    input:
        rules.summarize_sensitivity.output,


# `snakemake -j2 calibration_efficiency`: which images to calibrate on, and adaptive sessions
# (rules/calibration.smk, rules/adaptive.smk)
rule calibration_efficiency:
    input:
        rules.summarize_calibration.output,
        get_adaptive_comparison(),


# `snakemake -j2 compare_rigs`: the maglev rig against a fixed force sensor (rules/rigs.smk)
rule compare_rigs:
    input:
        rules.summarize_rig_comparison.output,


# `snakemake -j2 subject_S03` recomputes one subject (all its fingers and LEDs) alone.
for _subject in config["study"]["subjects"]:

    rule:
        name:
            f"subject_{_subject}"
        input:
            get_all_targets(subject=_subject),


# Each data set's images decoded once (fingernail/io/decoded.py: a cache outside the graph,
# made by the first job that reads them all, at most a few kept at a time) are deleted when
# the run has succeeded.
onsuccess:
    if config["analysis"]["decode_once"]:
        from fingernail.io.decoded import remove_copies

        remove_copies(RESULTS)
        # the adaptive designs' copies of the study (rules/adaptive.smk) keep theirs beneath
        for _design in ADAPTIVE_DESIGNS:
            remove_copies(design_dir(RESULTS, design_name(config, _design)))
