"""Snakemake script of rule smooth_contours."""

from fingernail.stages import smooth_contours_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    table = smooth_contours_stage(sm.input.annotations, sm.wildcards.variant, sm.output.landmarks,
                                  interpolation=sm.params.interpolation)
    log.info("%d training images smoothed to %s landmarks", len(table), sm.wildcards.variant)
