"""Snakemake script of rule draw_aam_diagnostics."""

from pathlib import Path

from fingernail.study.aam_diagnostics import draw_aam_diagnostics
from fingernail.workflow.register import refined_aam
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    session_dir = str(Path(sm.input.session).parent)
    refined = refined_aam(session_dir, sm.input.landmarks, sm.input.refined_landmarks, sm.wildcards.variant,
                          sm.input.aam)
    draw_aam_diagnostics(sm.input.aam, sm.input.registration, session_dir, dict(sm.output.items()),
                         seed=sm.params.seed, refined=refined)
