"""Snakemake script of rule compare_adaptive_sessions: every design's calibration on the same later visits."""

from fingernail.workflow.adaptive import compare_adaptive_sessions
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compare_adaptive_sessions(dict(zip(sm.params.designs, sm.input.visits)), dict(sm.params.session_dirs),
                              dict(sm.output.items()), visit_order=list(sm.params.visits))
