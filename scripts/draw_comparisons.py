"""Snakemake script of rule draw_comparisons."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.statistics import draw_comparisons

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    draw_comparisons(sm.input.table, list(sm.params.comparisons), sm.output.figures)
