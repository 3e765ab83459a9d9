"""Snakemake script of rule register_prior_method."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.register import register_prior_method
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    register_prior_method(sm.wildcards.method, sm.input.session, sm.input.forces, sm.input.landmarks,
                             sm.output.registration, sm.params.seed, sm.params.settings,
                             frame_tolerance_px=sm.params.frame_tolerance_px, decoded_dir=copy_dir_of(sm.config, sm.wildcards))
