"""Snakemake script of rule register_marks_3d."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.register import register_marks_3d
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    register_marks_3d(sm.input.session, sm.input.forces, sm.input.landmarks, sm.output.registration,
                      sm.params.settings, frame_tolerance_px=sm.params.frame_tolerance_px,
                      decoded_dir=copy_dir_of(sm.config, sm.wildcards))
