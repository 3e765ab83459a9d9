"""Snakemake script of rule validate_model: one model on one variant's features, repeated splits."""

from fingernail.workflow.evaluate import validate_model
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    inputs = sm.input
    validate_model(sm.wildcards.model, inputs.textures, sm.output.validation, sm.params.seed, sm.params.session,
                   session_dir=inputs.get("session"), forces_path=inputs.get("forces"),
                   landmarks_path=inputs.get("landmarks"), **sm.params.validation)
