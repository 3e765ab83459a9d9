"""Snakemake script of rule summarize_sensitivity."""

from fingernail.workflow.sensitivity import summarize_sensitivity
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    summarize_sensitivity(list(sm.input.points), sm.output.table, sm.output.ranking, sm.output.figure)
