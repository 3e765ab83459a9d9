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
from fingernail.io.errors import DataError

POSE_COLUMNS = ("x_mm", "y_mm", "z_mm", "thx_deg", "thy_deg", "thz_deg")
COMMAND_COLUMNS = ("fm_x_N", "fm_y_N", "fm_z_N", "tm_x_Nm", "tm_y_Nm", "tm_z_Nm")
SENSOR_COLUMNS = ("fs_x_N", "fs_y_N", "fs_z_N", "ts_x_Nmm", "ts_y_Nmm", "ts_z_Nmm")
DESIRED_COLUMNS = ("fd_x_N", "fd_y_N", "fd_z_N")
LOG_COLUMNS: tuple[str, ...] = (
    ("t_s",) + POSE_COLUMNS + COMMAND_COLUMNS + SENSOR_COLUMNS + DESIRED_COLUMNS + ("capture", "event")
)
INT_COLUMNS = ("capture", "event")
META_KEYS = ("trajectory", "region", "visit")

EVENTS: dict[int, str] = {
    0: "normal", 1: "fault_slip", 2: "fault_workspace", 3: "fault_sensor_saturation",
    4: "reset", 5: "resume", 6: "rest",
}
EVENT_CODES: dict[str, int] = {v: k for k, v in EVENTS.items()}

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
