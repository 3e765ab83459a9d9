"""Snakemake script of rule summarize_calibration: the calibration strategies across the study."""

from fingernail.workflow.calibration import summarize_calibration
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    summarize_calibration(list(sm.input.strategies), sm.params.sessions, dict(sm.output.items()),
                          pooled_paths=list(sm.input.pooled), preannotation_paths=list(sm.input.preannotation))
