"""Snakemake script of rule sample_generic_textures: a data set's pixels in its finger's generic frame."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.calibration import sample_generic_textures
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    sample_generic_textures(i.session, i.registration, i.forces, i.frame, sm.output.textures, sm.params.session,
                            decoded_dir=copy_dir_of(sm.config, sm.wildcards))
