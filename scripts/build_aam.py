"""Snakemake script of rule build_aam."""

from fingernail.workflow.register import build_aam
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    build_aam(sm.input.session, sm.input.landmarks, sm.wildcards.variant, sm.output.aam, sm.params.aam)
