"""Snakemake script of rule summarize_visits."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.visits import summarize_visits

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    summarize_visits(list(sm.input.tables), list(sm.params.visits), sm.output.table, sm.output.csv, sm.output.figure)
