"""Snakemake script of rule summarize_study."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.study import summarize_study

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    validation = {m: list(sm.input[f"validation_{m}"]) for m in sm.params.models}
    summarize_study(sm.params.sessions, sm.input.registration, sm.input.regerror, validation,
                    sm.output.summary, sm.output.csv, sm.output.figure)
