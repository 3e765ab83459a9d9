"""Snakemake script of rule ingest_logs: a session's 27 ASCII logs -> log.parquet."""

from fingernail.workflow.ingest import ingest_logs
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    ingest_logs(sm.input.session, sm.output.log)
