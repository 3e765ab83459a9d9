"""Snakemake script of rule build_generic_frame: one finger's generic frame."""

from fingernail.workflow.calibration import build_generic_frame
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    build_generic_frame(list(sm.input.aams), sm.params.sessions, sm.output.frame)
