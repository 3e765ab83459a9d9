"""Snakemake script of rule smooth_contours."""

from fingernail.workflow.register import smooth_contours
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    smooth_contours(sm.input.annotations, sm.wildcards.variant, sm.output.landmarks,
                    session_dir=sm.input.session, **sm.params.smoothing)
