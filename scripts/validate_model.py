"""Snakemake script of rule validate_model: one model on one variant's features, repeated splits."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.evaluate import validate_model
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    validate_model(sm.wildcards.model, sm.wildcards.registration, i.textures, sm.output.validation, sm.output.model,
                   sm.params.seed, sm.params.session, registration_path=i.get("registration"),
                   session_dir=i.get("session"), forces_path=i.get("forces"), landmarks_path=i.get("landmarks"),
                   aam_path=i.get("aam"), settings=sm.params.settings, decoded_dir=copy_dir_of(sm.config, sm.wildcards),
                   **sm.params.validation)
