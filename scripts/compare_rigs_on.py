"""Snakemake script of rule compare_rigs_on."""

from fingernail.workflow.rigs import compare_rigs_on
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compare_rigs_on(f"{sm.wildcards.subject}/{sm.wildcards.finger}_{sm.wildcards.led}", sm.params.seed,
                    sm.params.simulation, sm.output.row, n_splits=sm.params.n_splits)
