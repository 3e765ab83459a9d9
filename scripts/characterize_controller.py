"""Snakemake script of rule characterize_controller."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.statistics import characterize_controller

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    characterize_controller(sm.output.table, sm.params.seed, sm.params.simulation,
                            sm.input.identification[0] if sm.input.identification else None)
