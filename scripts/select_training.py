"""Snakemake script of rule select_training."""

from fingernail.workflow.register import select_training
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    select_training(sm.input.forces, sm.output.training, sm.params.seed, sm.params.session,
                           core_shear_N=sm.params.core_shear_N)
