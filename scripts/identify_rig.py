"""Snakemake script of rule identify_rig: identify the study's rig and tune its gains."""

from pathlib import Path

from fingernail.acquisition.identify.rig import IdentificationSettings, identify_rig
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    identify_rig(Path(sm.output.rig).parent, sm.params.seed, IdentificationSettings.from_config(sm.params.identification))
