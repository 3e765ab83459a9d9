"""Snakemake script of rule build_aam."""

from fingernail.stages import build_aam_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    model = build_aam_stage(sm.input.session, sm.input.landmarks, sm.wildcards.variant, sm.output.aam)
    log.info("AAM %s: %d landmarks, %d pixels per channel", sm.wildcards.variant, model.n_landmarks,
             model.n_pixels)
