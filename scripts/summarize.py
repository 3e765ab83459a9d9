"""Snakemake script of rule summarize."""

from fingernail.stages import summarize_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    table = summarize_stage(sm.params.sessions, sm.input.registration, sm.input.regerror, sm.input.eigennail,
                            sm.input.baseline, sm.output.summary, sm.output.csv, sm.output.figure)
    log.info("study summary of %d data sets:\n%s", len(table), table.to_string())
