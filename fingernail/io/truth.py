"""Ground truth of simulated sessions (``data/truth/{subject}/{finger}_{led}/``).

Never read by the analysis except where an artefact says so (the simulated annotator and
accuracy-vs-truth metrics).

- ``truth.parquet``: one row per image — ``image`` (number), the exact force ``fx_N fy_N
  fz_N``, the pose ``tx_px ty_px theta_rad scale`` relative to the subject's reference
  frame, and flags (``jump``: the subject repositioned just before this image).
- ``contours.npz``: ``image`` (n,), ``finger`` (n, m, 2) and ``nail`` (n, k, 2) dense true
  contours in image coordinates (finger open, nail closed without repeating its first point).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.io.atomic import write_npz, write_parquet
from fingernail.io.errors import DataError
from fingernail.vocab import FORCE_COLUMNS

TRUTH_COLUMNS = ("image", *FORCE_COLUMNS, "tx_px", "ty_px", "theta_rad", "scale", "jump")


def write_truth(truth_dir: str | os.PathLike[str], table: pd.DataFrame,
                finger: np.ndarray, nail: np.ndarray) -> None:
    """Write ``truth.parquet`` and ``contours.npz`` atomically."""
    missing = [c for c in TRUTH_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"truth table lacks columns {missing}")
    n = len(table)
    if finger.shape[0] != n or nail.shape[0] != n:
        raise ValueError("one finger and one nail contour per truth row are required")
    d = Path(truth_dir)
    write_parquet(d / "truth.parquet", table)
    write_npz(d / "contours.npz", image=table["image"].to_numpy(np.int64),
              finger=np.asarray(finger, np.float32), nail=np.asarray(nail, np.float32))


def read_truth(truth_dir: str | os.PathLike[str]) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """Read ``truth.parquet`` and ``contours.npz``; contours keyed ``image``, ``finger``, ``nail``."""
    d = Path(truth_dir)
    tp, cp = d / "truth.parquet", d / "contours.npz"
    for p in (tp, cp):
        if not p.is_file():
            raise DataError(p, "truth file is missing (is this a simulated session?)")
    table = pd.read_parquet(tp)
    missing = [c for c in TRUTH_COLUMNS if c not in table.columns]
    if missing:
        raise DataError(tp, f"missing column(s) {missing}")
    with np.load(cp) as z:
        contours = {k: z[k] for k in ("image", "finger", "nail") if k in z}
    if len(contours) != 3:
        raise DataError(cp, "needs arrays 'image', 'finger' and 'nail'")
    if not np.array_equal(contours["image"], table["image"].to_numpy()):
        raise DataError(cp, "image numbers differ from truth.parquet")
    return table, contours
