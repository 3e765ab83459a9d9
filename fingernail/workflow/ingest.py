"""Rule functions of ``rules/ingest.smk``: the rig's logs and the force pixel of every image;
and the rig's tracking, from its logs."""

from __future__ import annotations

import logging

import pyarrow as pa
import pyarrow.parquet as pq

import pandas as pd

from fingernail.evaluation.tracking import TrackingParams, tracking_rms
from fingernail.io import DataError, read_session
from fingernail.io.atomic import write_parquet
from fingernail.io.forces import DecodeResult, decode_session_forces
from fingernail.io import logs as trajectory_logs

log = logging.getLogger("fingernail")


def ingest_logs(session_dir: str, out_path: str) -> pa.Table:
    """A session's 27 ASCII trajectory logs -> one typed table, ``log.parquet``."""
    session = read_session(session_dir)
    table = trajectory_logs.ingest_logs(session.log_paths())
    write_parquet(out_path, table)
    log.info("%s: %d rows from %d logs", session.id, table.num_rows, len(session.log_paths()))
    return table


def decode_forces(session_dir: str, log_path: str, out_path: str, workers: int = 2,
                  log_table: pa.Table | None = None) -> DecodeResult:
    """Pixel (1,1) of every image -> ``forces.parquet``, checked against the log (``log_table``:
    the ingested log already in memory, else read from ``log_path``)."""
    session = read_session(session_dir)
    table = log_table if log_table is not None else pq.read_table(log_path)
    result = decode_session_forces(session, table, workers=workers)
    write_parquet(out_path, result.table)
    log.info("%s: decoded %d images; %d flagged (|decoded - logged| > %.4f N in some axis)",
             session.id, len(result.table), result.n_flagged, result.tolerance_N)
    if result.n_flagged:
        flagged = result.table.loc[result.table["mismatch"], "file"].tolist()
        log.warning("flagged images: %s", ", ".join(flagged))
    return result


def ingest_session(session_dir: str, log_path: str, forces_path: str, workers: int = 2) -> DecodeResult:
    """Rule ingest_session: the session's logs into ``log.parquet`` (:func:`ingest_logs`), then
    every image's force pixel into ``forces.parquet`` checked against them (:func:`decode_forces`),
    in one job (the table passed on in memory)."""
    table = ingest_logs(session_dir, log_path)
    return decode_forces(session_dir, log_path, forces_path, workers=workers, log_table=table)


def compute_tracking(log_path: str, output: str, params: TrackingParams = TrackingParams()) -> dict:
    """Rule compute_tracking: the data set's force and angle tracking RMS (one-row Parquet)."""
    table = pd.read_parquet(log_path)
    try:
        row = tracking_rms(table, params)
    except ValueError as exc:
        raise DataError(log_path, str(exc)) from None
    write_parquet(output, pd.DataFrame([row]), summary=row)
    log.info("tracking of %s: %s", log_path, row)
    return row
