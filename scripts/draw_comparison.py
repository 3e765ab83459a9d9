"""Snakemake script of rule draw_comparison."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.statistics import draw_comparison

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    draw_comparison(sm.input.table, sm.wildcards.comparison, sm.output.figure)
