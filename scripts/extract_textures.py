"""Snakemake script of rule extract_textures."""

from fingernail.stages import extract_textures_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    extract_textures_stage(sm.input.session, sm.input.registration, sm.input.aam, sm.input.forces,
                           sm.output.textures)
    log.info("textures written to %s", sm.output.textures)
