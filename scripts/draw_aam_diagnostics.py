"""Snakemake script of rule draw_aam_diagnostics."""

from pathlib import Path

from fingernail.study.aam_diagnostics import draw_aam_diagnostics
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    draw_aam_diagnostics(sm.input.aam, sm.input.registration, str(Path(sm.input.session).parent),
                         dict(sm.output.items()), seed=sm.params.seed)
