"""Snakemake script of rule validate_reduced: EigenNail on randomly reduced data sets."""

from fingernail.workflow.evaluate import validate_reduced
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    v = sm.params.validation
    validate_reduced(sm.input.textures, sm.output.reduction, sm.params.seed, sm.params.session, sm.params.removed,
                     session_dir=sm.input.get("session"), n_splits=v["n_splits"], validation_fraction=v["validation_fraction"],
                     variance_kept=v["variance_kept"])
