"""Snakemake script of rule registration_error."""

from fingernail.workflow.evaluate import compute_registration_error
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compute_registration_error(sm.input.textures, sm.input.registration, sm.output.regerror,
                               sm.params.truth_dir or None, **sm.params.kernel)
