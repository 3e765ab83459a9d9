"""Snakemake script of rule compute_registration_error."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.evaluate import compute_registration_error
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    compute_registration_error(i.textures, i.registration, sm.output.regerror, sm.params.truth_dir or None,
                               **sm.params.kernel, registration=sm.wildcards.registration,
                               standard_registration_path=i.get("standard_registration"),
                               session_dir=i.get("session"), aam_path=i.get("aam"),
                               interpolation=sm.params.interpolation, decoded_dir=copy_dir_of(sm.config, sm.wildcards))
