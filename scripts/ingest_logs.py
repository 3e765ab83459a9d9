"""Snakemake script of rule ingest_logs: a session's 27 ASCII logs -> log.parquet."""

from fingernail.ingest import ingest_session_logs
from fingernail.io import read_session
from fingernail.io.atomic import write_parquet
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    session = read_session(snakemake.input.session)  # noqa: F821
    table = ingest_session_logs(session)
    write_parquet(snakemake.output.log, table)  # noqa: F821
    log.info("%s: %d rows from %d logs", session.id, table.num_rows, len(session.log_paths()))
