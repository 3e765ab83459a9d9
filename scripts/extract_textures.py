"""Snakemake script of rule extract_textures."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.register import extract_textures
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    extract_textures(sm.input.session, sm.input.registration, sm.input.aam, sm.input.forces,
                     sm.output.textures, sm.wildcards.registration, decoded_dir=copy_dir_of(sm.config, sm.wildcards))
