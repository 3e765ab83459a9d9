"""Snakemake script of rule identify_rig: identify the study's rig and tune its gains."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.simulate import identify_rig

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    identify_rig(sm.output.rig, sm.params.seed, sm.params.identification)
