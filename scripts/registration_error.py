"""Snakemake script of rule registration_error."""

from fingernail.stages import registration_error_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    k = sm.params.kernel
    summary = registration_error_stage(sm.input.textures, sm.input.registration, sm.output.regerror,
                                       sm.params.truth_dir or None, kernel_width_N=k["kernel_width_N"],
                                       cutoff_N=k["cutoff_N"])
    log.info("registration error: %s", summary)
