"""Snakemake script of rule validate_baseline."""

from fingernail.stages import validate_crop_baseline_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    summary = validate_crop_baseline_stage(sm.input.session, sm.input.forces, sm.input.landmarks,
                                           sm.input.textures, sm.output.validation, sm.params.seed,
                                           sm.params.session, **sm.params.validation)
    log.info("EigenNail on fixed unregistered crops: %s", summary)
