"""Rule functions of ``rules/ingest.smk``: the rig's logs and the force pixel of every image."""

from __future__ import annotations

import logging

import pyarrow as pa
import pyarrow.parquet as pq

from fingernail.io import read_session
from fingernail.io.atomic import write_parquet
from fingernail.io.forces import DecodeResult, decode_session_forces
from fingernail.io import logs as trajectory_logs

log = logging.getLogger("fingernail")


def ingest_logs(session_dir: str, out_path: str) -> pa.Table:
    """Rule ingest_logs: a session's 27 ASCII trajectory logs -> one typed table, ``log.parquet``."""
    session = read_session(session_dir)
    table = trajectory_logs.ingest_logs(session.log_paths())
    write_parquet(out_path, table)
    log.info("%s: %d rows from %d logs", session.id, table.num_rows, len(session.log_paths()))
    return table


def decode_forces(session_dir: str, log_path: str, out_path: str, workers: int = 2) -> DecodeResult:
    """Rule decode_forces: pixel (1,1) of every image -> ``forces.parquet``, checked against the log."""
    session = read_session(session_dir)
    result = decode_session_forces(session, pq.read_table(log_path), workers=workers)
    write_parquet(out_path, result.table)
    log.info("%s: decoded %d images; %d flagged (|decoded - logged| > %.4f N in some axis)",
             session.id, len(result.table), result.n_flagged, result.tolerance_N)
    if result.n_flagged:
        flagged = result.table.loc[result.table["mismatch"], "file"].tolist()
        log.warning("flagged images: %s", ", ".join(flagged))
    return result
