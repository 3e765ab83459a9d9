"""Snakemake script of rule annotate_training."""

from fingernail.workflow.register import annotate_training
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    annotate_training(sm.input.session, sm.input.training, sm.params.truth_dir or None,
                             sm.output.annotations, sm.params.allow_simulated, sm.params.seed)
