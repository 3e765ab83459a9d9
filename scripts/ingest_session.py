"""Snakemake script of rule ingest_session: a session's 27 ASCII logs -> log.parquet, pixel (1,1)
of every image -> forces.parquet."""

from fingernail.workflow.ingest import ingest_session
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0], threads=sm.threads):
    ingest_session(sm.input.session, sm.output.log, sm.output.forces, workers=sm.threads)
