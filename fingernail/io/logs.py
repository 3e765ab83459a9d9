"""The rig's 1 kHz trajectory logs: format, writer and the fast ingest to one table.

File layout (``logs/traj_01.txt`` …, ASCII)::

    # fingernail trajectory log
    # session: S03/index_white
    # trajectory: 1
    # region: 5
    # visit: 1
    t_s<TAB>x_mm<TAB>...<TAB>event
    0.000<TAB>...

Metadata lines start with ``#`` and hold ``key: value``; ``trajectory``, ``region`` and
``visit`` are required. Then one header line naming :data:`LOG_COLUMNS` in order, then one
tab-separated row per controller tick.

``event`` codes (:data:`EVENTS`): 0 normal tick; 1 slip fault (finger slipped on the
plate); 2 workspace fault (flotor left the 12 mm / 8° workspace); 3 sensor saturation
fault; 4 reset (flotor re-levitated, controller restarted); 5 resume (trajectory resumed at
the target where it failed); 6 rest (rest break; time passes, nothing is commanded).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from fingernail.io.atomic import atomic_path
from fingernail.io.errors import DataError, shown, unreadable
from fingernail.vocab import N_REGIONS, REGION_ORDER_LENGTH, VISITS_PER_REGION

POSE_COLUMNS = ("x_mm", "y_mm", "z_mm", "thx_deg", "thy_deg", "thz_deg")
COMMAND_COLUMNS = ("fm_x_N", "fm_y_N", "fm_z_N", "tm_x_Nm", "tm_y_Nm", "tm_z_Nm")
SENSOR_COLUMNS = ("fs_x_N", "fs_y_N", "fs_z_N", "ts_x_Nmm", "ts_y_Nmm", "ts_z_Nmm")
DESIRED_COLUMNS = ("fd_x_N", "fd_y_N", "fd_z_N")
LOG_COLUMNS: tuple[str, ...] = (
    ("t_s",) + POSE_COLUMNS + COMMAND_COLUMNS + SENSOR_COLUMNS + DESIRED_COLUMNS + ("capture", "event")
)
INT_COLUMNS = ("capture", "event")
META_KEYS = ("trajectory", "region", "visit")
META_RANGES: dict[str, tuple[int, int]] = {
    "trajectory": (1, REGION_ORDER_LENGTH), "region": (1, N_REGIONS), "visit": (1, VISITS_PER_REGION),
}
"""Allowed values of the required metadata: 27 trajectories, 9 regions, 3 visits of each."""
_INT32 = (-2**31, 2**31 - 1)

EVENTS: dict[int, str] = {
    0: "normal", 1: "fault_slip", 2: "fault_workspace", 3: "fault_sensor_saturation",
    4: "reset", 5: "resume", 6: "rest",
}
EVENT_CODES: dict[str, int] = {v: k for k, v in EVENTS.items()}
_EVENT_RANGE = (min(EVENTS), max(EVENTS))
assert sorted(EVENTS) == list(range(_EVENT_RANGE[0], _EVENT_RANGE[1] + 1)), "event codes are checked as a range"

# Decimals kept per column: 1 ms time stamps, 10 µN / 10 nm otherwise (below the sensor's
# 0.78 mN resolution), which keeps the files compact.
_DECIMALS = {"t_s": 3}
_DEFAULT_DECIMALS = 5


def trajectory_log_name(trajectory: int) -> str:
    """``traj_01.txt`` for trajectory 1."""
    return f"traj_{trajectory:02d}.txt"


def write_trajectory_log(path: str | os.PathLike[str], meta: Mapping[str, object],
                         columns: Mapping[str, np.ndarray]) -> None:
    """Write one trajectory log atomically.

    Parameters
    ----------
    path
        Target file.
    meta
        At least ``trajectory``, ``region`` and ``visit``; more keys are written too.
    columns
        One 1-D array per name in :data:`LOG_COLUMNS`, all of equal length.
    """
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        raise ValueError(f"log metadata lacks {missing}")
    absent = [c for c in LOG_COLUMNS if c not in columns]
    if absent:
        raise ValueError(f"log columns missing: {absent}")
    n = len(columns["t_s"])
    if any(len(columns[c]) != n for c in LOG_COLUMNS):
        raise ValueError("all log columns must have the same length")
    arrays = []
    for c in LOG_COLUMNS:
        v = np.asarray(columns[c])
        if c in INT_COLUMNS:
            arrays.append(pa.array(v.astype(np.int64)))
        else:
            # rounding to the logged precision keeps the text short and deterministic
            arrays.append(pa.array(np.round(v.astype(np.float64), _DECIMALS.get(c, _DEFAULT_DECIMALS)) + 0.0))
    head = ["# fingernail trajectory log"] + [f"# {k}: {v}" for k, v in meta.items()]
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(("\n".join(head) + "\n" + "\t".join(LOG_COLUMNS) + "\n").encode("ascii"))
            if n:
                pacsv.write_csv(pa.Table.from_arrays(arrays, names=list(LOG_COLUMNS)), fh,
                                pacsv.WriteOptions(include_header=False, delimiter="\t",
                                                   quoting_style="none"))


# --------------------------------------------------------------------------- ingest

def _arrow_types() -> dict[str, pa.DataType]:
    return {c: (pa.int32() if c in INT_COLUMNS else pa.float64()) for c in LOG_COLUMNS}


def read_log_header(path: str | os.PathLike[str]) -> tuple[dict[str, str], list[str], int]:
    """Read the metadata lines and the header of one trajectory log.

    Returns
    -------
    meta, header, n_head
        ``key: value`` metadata, the header's column names, and the number of lines before
        the first data row (metadata lines + header).
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "log file is missing")
    try:
        meta, header, lineno = _read_head(p)
    except OSError as exc:
        raise unreadable(p, "log file cannot be read", exc) from None
    for key in META_KEYS:
        if key not in meta:
            raise DataError(p, f"metadata line '# {key}: …' is missing")
        if not (meta[key].isascii() and meta[key].isdigit()):
            raise DataError(p, f"metadata {key!r} must be a whole number, got {shown(meta[key])}")
        lo, hi = META_RANGES[key]
        # the length first: Python refuses to convert digit strings of more than 4300 digits
        if len(meta[key]) > len(str(hi)) + 2 or not lo <= int(meta[key]) <= hi:
            raise DataError(p, f"metadata {key!r} must be {lo}–{hi}, got {shown(meta[key])}")
    if header != list(LOG_COLUMNS):
        missing = [c for c in LOG_COLUMNS if c not in header]
        extra = [c for c in header if c not in LOG_COLUMNS]
        if missing or extra:
            what = "; ".join(filter(None, [missing and f"missing column(s) {missing}",
                                           extra and f"unexpected column(s) {extra}"]))
        else:
            what = "columns are in the wrong order"
        raise DataError(p, f"header does not match the log format: {what}", line=lineno)
    return meta, header, lineno


def _read_head(p: Path) -> tuple[dict[str, str], list[str], int]:
    """Metadata, header and its line number (the checks of :func:`read_log_header` follow)."""
    meta: dict[str, str] = {}
    with open(p, "rb") as fh:
        lineno = 0
        for lineno, raw in enumerate(fh, start=1):
            try:
                line = raw.decode("ascii").rstrip("\r\n")
            except UnicodeDecodeError:
                raise DataError(p, "not an ASCII text line", line=lineno) from None
            if "\r" in line:
                # Arrow ends a line at a lone CR where Python does not: the two would count the
                # lines before the data differently
                raise DataError(p, "carriage return inside a line", line=lineno)
            if line.startswith("#"):
                key, sep, value = line[1:].partition(":")
                if sep:
                    meta[key.strip()] = value.strip()
                continue
            return meta, line.split("\t"), lineno
    if lineno == 0:
        raise DataError(p, "log file is empty")
    raise DataError(p, "no header line (file has only metadata)", line=lineno if meta else None)


def _locate_bad_line(path: Path, first_data_line: int) -> tuple[int, str]:
    """Slow path, only after the fast reader failed: find the first bad line and why."""
    n_cols = len(LOG_COLUMNS)
    with open(path, "rb") as fh:
        for lineno, raw in enumerate(fh, start=1):
            if lineno < first_data_line:
                continue
            fields = raw.decode("ascii", errors="replace").rstrip("\r\n").split("\t")
            if len(fields) != n_cols:
                return lineno, f"expected {n_cols} tab-separated fields, got {len(fields)}"
            for name, value in zip(LOG_COLUMNS, fields):
                try:
                    # Python also reads digits of other scripts and "1_000"; Arrow does not
                    if not value.isascii() or "_" in value:
                        raise ValueError(value)
                    number = int(value) if name in INT_COLUMNS else float(value)
                except ValueError:
                    return lineno, f"column {name!r}: {shown(value)} is not a number"
                if name in INT_COLUMNS and not _INT32[0] <= number <= _INT32[1]:
                    return lineno, f"column {name!r}: {shown(value)} is out of range"
    return -1, "unreadable"


def _check_values(p: Path, table: pa.Table, n_head: int) -> None:
    """Every number finite, time strictly increasing, image numbers not negative and event
    codes known (:data:`EVENTS`); else the first bad line (1-based)."""
    first_line = n_head + 1
    # two reductions per column on the valid files; the row is looked for only when one fails
    for name, lo, hi, what in (("capture", 0, None, "an image number or 0"),
                               ("event", *_EVENT_RANGE, f"an event code {min(EVENTS)}–{max(EVENTS)}")):
        v = table.column(name).to_numpy()
        if v.min() < lo or (hi is not None and v.max() > hi):
            i = int(np.argmax((v < lo) | (v > hi if hi is not None else False)))
            raise DataError(p, f"{name} is {v[i]} (must be {what})", line=first_line + i)
    for name in table.column_names:
        col = table.column(name)
        if not pa.types.is_floating(col.type):
            continue
        v = col.to_numpy()
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argmax(bad))
            raise DataError(p, f"{name} is {v[i]} (every value must be a finite number)", line=first_line + i)
    t = table.column("t_s").to_numpy()
    step = np.diff(t)
    if (step <= 0).any():
        i = int(np.argmax(step <= 0)) + 1
        raise DataError(p, f"t_s does not increase ({t[i - 1]:.6f} then {t[i]:.6f})", line=first_line + i)


def read_trajectory_log(path: str | os.PathLike[str]) -> pa.Table:
    """Read one trajectory log into a typed Arrow table.

    The data rows are parsed by pyarrow's multithreaded CSV reader; the trajectory,
    region and visit metadata become int columns. Any defect — missing, unreadable or
    empty file, missing, malformed or out-of-range metadata, header mismatch, missing/extra
    field, blank line, non-numeric value, NaN or infinite value, time not increasing,
    negative image number, unknown event code, truncated last line (no final newline), no
    data rows — raises :class:`DataError` naming the file and, where it applies, the line.
    """
    p = Path(path)
    meta, _, n_head = read_log_header(p)
    try:
        with open(p, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                with open(p, "rb") as again:
                    n_lines = sum(1 for _ in again)
                raise DataError(p, "last line is truncated (no final newline; was the write interrupted?)",
                                line=n_lines)
    except OSError as exc:
        raise unreadable(p, "log file cannot be read", exc) from None
    try:
        table = pacsv.read_csv(
            p,
            read_options=pacsv.ReadOptions(skip_rows=n_head, column_names=list(LOG_COLUMNS)),
            # the writer never quotes, and a blank line is damage (Arrow would skip it and
            # number the lines after it wrongly); neither option costs the valid files time
            parse_options=pacsv.ParseOptions(delimiter="\t", quote_char=False, ignore_empty_lines=False),
            convert_options=pacsv.ConvertOptions(column_types=_arrow_types(), strings_can_be_null=False,
                                                 quoted_strings_can_be_null=False, null_values=[]),
        )
    except Exception as exc:  # noqa: BLE001 - whatever Arrow raises on these bytes, the file is bad
        line, why = _locate_bad_line(p, n_head + 1)
        if line < 0:
            raise unreadable(p, why, exc) from None
        raise DataError(p, why, line=line) from None
    if table.num_rows == 0:
        raise DataError(p, "log has a header but no data rows")
    _check_values(p, table, n_head)
    n = table.num_rows
    return table.append_column("trajectory", pa.array(np.full(n, int(meta["trajectory"]), np.int16))) \
                .append_column("region", pa.array(np.full(n, int(meta["region"]), np.int8))) \
                .append_column("visit", pa.array(np.full(n, int(meta["visit"]), np.int8)))


def ingest_logs(paths: list[str | os.PathLike[str]]) -> pa.Table:
    """Read a session's trajectory logs into one table (file order kept).

    Raises :class:`DataError` for the first bad file; headers must agree across files
    (each is checked against :data:`LOG_COLUMNS`, the format every file shares).
    """
    if not paths:
        raise DataError(None, "no log files given")
    from concurrent.futures import ThreadPoolExecutor

    from fingernail.io.images import decode_threads

    # Arrow releases the GIL while parsing: as many files at a time as the process has threads
    with ThreadPoolExecutor(max_workers=min(decode_threads(), len(paths))) as pool:
        tables = list(pool.map(read_trajectory_log, paths))
    return pa.concat_tables(tables)
