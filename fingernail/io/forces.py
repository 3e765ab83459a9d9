"""The forces of a session's images: pixel (1,1) decoded and checked against the log (§3.3).

``forces.parquet`` has one row per image in capture order: the force decoded from pixel
(1,1), the sensor force the log recorded at that image's capture row, their difference and
a ``mismatch`` flag for differences above :data:`MISMATCH_STEPS` codec steps.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyarrow as pa

from fingernail.io.atomic import read_parquet_file
from fingernail.io.codec import codec_step, decode_force
from fingernail.io.errors import DataError
from fingernail.io.images import read_image
from fingernail.io.session import Session
from fingernail.vocab import FORCE_COLUMNS

MISMATCH_STEPS = 1.5
"""Decoded and logged force may differ by this many codec steps before an image is flagged."""

LOG_FORCE_COLUMNS = ("fs_x_N", "fs_y_N", "fs_z_N")


def read_forces(path: str | os.PathLike[str]) -> pd.DataFrame:
    """``forces.parquet`` of the decode stage; DataError naming the file if it is missing or
    unreadable or a column is missing."""
    table = read_parquet_file(path, "forces table")
    missing = [c for c in ("image", *FORCE_COLUMNS) if c not in table.columns]
    if missing:
        raise DataError(path, f"forces table lacks column(s) {missing}")
    return table


def capture_rows(log: pa.Table | pd.DataFrame, where: str) -> pd.DataFrame:
    """The log rows at which images were captured, indexed by image number.

    Raises :class:`DataError` if an image number was captured twice.
    """
    df = log.to_pandas() if isinstance(log, pa.Table) else log
    rows = df.loc[df["capture"] > 0, ["capture", "trajectory", "t_s", *LOG_FORCE_COLUMNS]]
    dup = rows["capture"][rows["capture"].duplicated()]
    if len(dup):
        raise DataError(where, f"image(s) {sorted(set(dup.tolist()))[:10]} captured more than once in the log")
    return rows.set_index("capture").sort_index()


@dataclass
class DecodeResult:
    """Outcome of :func:`decode_session_forces`."""

    table: pd.DataFrame
    n_flagged: int
    tolerance_N: float


def _decode_one(session: Session, number: int) -> np.ndarray:
    path = session.image_path(number)
    img = read_image(path)
    w, h = session.image_size
    if img.shape[1] != w or img.shape[0] != h:
        raise DataError(path, f"image is {img.shape[1]}×{img.shape[0]} px, session.json says {w}×{h}",
                        image=number)
    expected = np.uint8 if session.bits == 8 else np.uint16
    if img.dtype != expected:
        raise DataError(path, f"image is {img.dtype.itemsize * 8}-bit, session.json says {session.bits}-bit",
                        image=number)
    return decode_force(img, session.bits, where=str(path))


def decode_session_forces(session: Session, log: pa.Table | pd.DataFrame, workers: int = 2) -> DecodeResult:
    """Decode every image's force and compare it with the log.

    Parameters
    ----------
    session
        The session (its directory must be set).
    log
        The session's ingested log (:func:`ingest_session_logs`).
    workers
        Threads decoding PNGs (OpenCV releases the GIL).

    Raises
    ------
    DataError
        An image is missing, unreadable, of the wrong size or bit depth; the images
        directory holds images the session does not list; or the log's captures do not
        match the images one to one.
    """
    assert session.path is not None
    where = str(session.path / "logs")
    caps = capture_rows(log, where)
    numbers = np.arange(1, session.n_images + 1)
    missing_rows = np.setdiff1d(numbers, caps.index.to_numpy())
    if len(missing_rows):
        raise DataError(where, f"no capture row in the logs for image(s) {missing_rows[:10].tolist()}")
    extra_rows = np.setdiff1d(caps.index.to_numpy(), numbers)
    if len(extra_rows):
        raise DataError(where, f"logs capture image(s) {extra_rows[:10].tolist()} beyond n_images={session.n_images}")
    on_disk = sorted(p.name for p in (session.path / "images").glob("*.png"))
    expected_names = {session.image_path(k).name for k in numbers}
    unlisted = [n for n in on_disk if n not in expected_names]
    if unlisted:
        raise DataError(session.path / "images", f"{len(unlisted)} image(s) not counted in session.json "
                        f"(n_images={session.n_images}), e.g. {unlisted[:3]}")
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        decoded = np.array(list(pool.map(lambda k: _decode_one(session, int(k)), numbers)),
                           dtype=np.float64).reshape(-1, 3)
    logged = caps.loc[numbers, list(LOG_FORCE_COLUMNS)].to_numpy(np.float64)
    diff = decoded - logged
    tol = MISMATCH_STEPS * codec_step(session.bits)
    mismatch = np.any(np.abs(diff) > tol, axis=1)
    table = pd.DataFrame({
        "image": numbers.astype(np.int64),
        "file": [session.image_path(k).name for k in numbers],
        "trajectory": caps.loc[numbers, "trajectory"].to_numpy(np.int16),
        "t_s": caps.loc[numbers, "t_s"].to_numpy(np.float64),
        "fx_N": decoded[:, 0], "fy_N": decoded[:, 1], "fz_N": decoded[:, 2],
        "log_fx_N": logged[:, 0], "log_fy_N": logged[:, 1], "log_fz_N": logged[:, 2],
        "dfx_N": diff[:, 0], "dfy_N": diff[:, 1], "dfz_N": diff[:, 2],
        "mismatch": mismatch,
    })
    return DecodeResult(table=table, n_flagged=int(mismatch.sum()), tolerance_N=tol)
