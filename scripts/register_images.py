"""Snakemake script of rule register_images."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.register import register_images
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    register_images(sm.input.session, sm.input.forces, sm.input.landmarks, sm.input.aam,
                    sm.params.truth_dir or None, sm.output.registration, sm.wildcards.variant, sm.params.seed,
                    sm.params.allow_simulated, sm.params.registration, **sm.params.smoothing,
                    decoded_dir=copy_dir_of(sm.config, sm.wildcards), refined_landmarks_path=sm.output.refined_landmarks)
