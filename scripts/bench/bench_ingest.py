"""Benchmark the log ingest against pandas.read_csv on the same files.

Writes ~60 MB of realistic 1 kHz trajectory logs (27 files, as one session of the rig
would) to a temporary directory, times :func:`fingernail.io.logs.ingest_logs` and
``pandas.read_csv`` with default options (plus the tab separator and '#' comments the
format needs to parse at all), and prints as its last line
``ingest_MBps=… speedup_vs_pandas=…``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from fingernail.io.logs import LOG_COLUMNS, ingest_logs, write_trajectory_log
from fingernail.vocab import REGION_ORDER_LENGTH


def synthetic_trajectory(rng: np.random.Generator, n: int, t0: float) -> dict[str, np.ndarray]:
    """Smooth ramp-and-hold-like signals with sensor noise, like a real controller log."""
    t = t0 + np.arange(n) / 1000.0
    cols: dict[str, np.ndarray] = {"t_s": t}
    for c in LOG_COLUMNS[1:-2]:
        level = np.repeat(rng.uniform(-3, 3, n // 500 + 1), 500)[:n]
        smooth = np.convolve(level, np.ones(50) / 50, mode="same")
        cols[c] = smooth + rng.normal(0, 0.002, n)
    cols["capture"] = np.zeros(n, np.int64)
    cols["capture"][250::500] = np.arange(1, len(cols["capture"][250::500]) + 1)
    cols["event"] = np.zeros(n, np.int64)
    return cols


def write_logs(directory: Path, target_mb: float, seed: int = 0) -> list[Path]:
    rng = np.random.default_rng(seed)
    paths = []
    # ~190 bytes per row
    rows = int(target_mb * 1e6 / 190 / 27)
    for k in range(1, REGION_ORDER_LENGTH + 1):
        p = directory / f"traj_{k:02d}.txt"
        write_trajectory_log(p, {"trajectory": k, "region": 1 + (k - 1) % 9, "visit": 1 + (k - 1) // 9},
                             synthetic_trajectory(rng, rows, (k - 1) * rows / 1000))
        paths.append(p)
    return paths


def best_time(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mb", type=float, default=60.0, help="total size of the logs to write (default 60)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repetitions; the best is reported")
    args = ap.parse_args()
    # Arrow sizes its thread pool from OMP_NUM_THREADS when set; use every core here
    pa.set_cpu_count(os.cpu_count() or 1)
    with tempfile.TemporaryDirectory() as tmp:
        paths = write_logs(Path(tmp), args.mb)
        total_mb = sum(p.stat().st_size for p in paths) / 1e6
        ours = best_time(lambda: ingest_logs(paths), args.repeats)
        theirs = best_time(lambda: [pd.read_csv(p, sep="\t", comment="#") for p in paths], args.repeats)
        rows = ingest_logs(paths).num_rows
    print(f"files=27 size_MB={total_mb:.1f} rows={rows}")
    print(f"fingernail ingest: {ours:.3f} s   pandas.read_csv: {theirs:.3f} s")
    print(f"ingest_MBps={total_mb / ours:.1f} speedup_vs_pandas={theirs / ours:.2f}")


if __name__ == "__main__":
    main()
