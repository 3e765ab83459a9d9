"""Snakemake script of rule compute_observability: O1–O4 and condition number of the calibration matrix."""

from fingernail.workflow.evaluate import compute_observability
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compute_observability(sm.input.textures, sm.output.observability, sm.params.seed, sm.params.session,
                          sm.params.removed, sm.params.matrix, session_dir=sm.input.get("session"),
                          variance_kept=sm.params.variance_kept)
