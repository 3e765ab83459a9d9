"""Atomic file writes: a temporary file in the target directory, then ``os.replace``.

An interrupted run leaves either the old file or none, never half a file. The Parquet
readers beside them turn a damaged file into a :class:`~fingernail.io.errors.DataError`.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FILE_MODE = 0o666 & ~_umask()
DIR_MODE = 0o777 & ~_umask()
"""A new directory's mode under the process's umask (``tempfile.mkdtemp`` makes 0700)."""


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    The temporary file keeps ``path``'s suffix (or ``suffix``) so writers that infer a
    format from the name (cv2.imwrite, np.savez) behave. On an exception the temporary
    file is removed and ``path`` is untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=suffix if suffix is not None else target.suffix,
        dir=target.parent,
    )
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, _FILE_MODE)  # mkstemp makes 0600; finished files get the usual mode
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented, key-sorted JSON (stable bytes for the same object)."""
    write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


SUMMARY_KEY = b"fingernail.summary"
PARQUET_ZSTD_LEVEL = 6
"""zstd level of every Parquet file: a session's 1 kHz log is 25 % smaller than at pyarrow's
default (1) for ≈ 0.3 s more per write."""


def write_parquet(path: str | os.PathLike[str], table: Any, summary: dict | None = None) -> None:
    """Write a pandas DataFrame or pyarrow Table to Parquet atomically.

    Written without pandas' index and with a fixed writer configuration so that the same
    data gives the same bytes. ``summary`` (JSON-serialisable data-set figures, e.g. the
    RMS of a per-image table) is kept in the file's schema metadata; read it back with
    :func:`read_parquet_summary`.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not isinstance(table, pa.Table):
        table = pa.Table.from_pandas(table, preserve_index=False)
    if summary is not None:
        meta = dict(table.schema.metadata or {})
        meta[SUMMARY_KEY] = json.dumps(summary, sort_keys=True).encode("utf-8")
        table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", compression_level=PARQUET_ZSTD_LEVEL, store_schema=True)


def write_csv(path: str | os.PathLike[str], frame: Any) -> None:
    """Write a pandas DataFrame as CSV (no index) atomically, for people to read."""
    write_text(path, frame.to_csv(index=False, float_format="%.6g"))


def read_parquet_summary(path: str | os.PathLike[str]) -> dict:
    """The ``summary`` stored by :func:`write_parquet` (empty dict if none)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta[SUMMARY_KEY]) if SUMMARY_KEY in meta else {}


def read_parquet_file(path: str | os.PathLike[str], what: str) -> pd.DataFrame:
    """``pd.read_parquet(path)``; DataError naming the file if it is missing or not readable
    Parquet (``what`` names it in the messages, e.g. "truth table")."""
    import pandas as pd

    from fingernail.io.errors import DataError, unreadable

    p = Path(path)
    if not p.is_file():
        raise DataError(p, f"{what} is missing")
    try:
        return pd.read_parquet(p)
    except Exception as exc:  # noqa: BLE001 - whatever pyarrow raises on these bytes, the file is bad
        raise unreadable(p, f"{what} is not a readable Parquet file", exc) from None


def write_figure(path: str | os.PathLike[str], fig: Any, dpi: int = 110, tight: bool = True) -> None:
    """Save a matplotlib figure as PNG atomically, then close it.

    ``tight`` crops the canvas to the drawn content (``bbox_inches="tight"``).
    """
    import matplotlib.pyplot as plt

    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png", **({"bbox_inches": "tight"} if tight else {}))
    plt.close(fig)


NPZ_DATE_TIME = (1980, 1, 1, 0, 0, 0)
"""Every member of an NPZ written here carries this time stamp (``np.savez`` stamps the
wall clock), so the same arrays give the same bytes."""


def write_npz(path: str | os.PathLike[str], compressed: bool = True, **arrays: np.ndarray) -> None:
    """Save arrays to an ``.npz`` file atomically (compressed by default), byte-reproducibly:
    members in the order given, fixed time stamps, the ``.npy`` format of ``np.save``; read
    with ``np.load`` as usual."""
    import zipfile

    method = zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED
    with atomic_path(path, suffix=".npz") as tmp:
        with zipfile.ZipFile(tmp, "w", compression=method, allowZip64=True) as zf:
            for name, value in arrays.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=NPZ_DATE_TIME)
                info.compress_type = method
                info.external_attr = 0o644 << 16
                with zf.open(info, "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
