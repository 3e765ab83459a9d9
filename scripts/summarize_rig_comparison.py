"""Snakemake script of rule summarize_rig_comparison."""

from fingernail.workflow.rigs import summarize_rig_comparison
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    summarize_rig_comparison(sm.input.rows, sm.output.table, sm.output.tests, sm.output.figure)
