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

from fingernail.io.atomic import read_parquet_file, write_npz, write_parquet
from fingernail.io.errors import DataError, unreadable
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
    """Read ``truth.parquet`` and ``contours.npz``; contours keyed ``image``, ``finger``, ``nail``.

    Raises
    ------
    DataError
        Naming the file: missing, not a readable Parquet file or ``.npz`` archive (truncated,
        damaged), a column or array missing, contours not of shape ``(n, m, 2)``, or image
        numbers that differ between the two files.
    """
    d = Path(truth_dir)
    tp, cp = d / "truth.parquet", d / "contours.npz"
    for p in (tp, cp):
        if not p.is_file():
            raise DataError(p, "truth file is missing (is this a simulated session?)")
    table = read_parquet_file(tp, "truth table")
    missing = [c for c in TRUTH_COLUMNS if c not in table.columns]
    if missing:
        raise DataError(tp, f"missing column(s) {missing}")
    try:
        with np.load(cp) as z:
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise DataError(cp, "not an .npz archive of arrays (a single .npy array?)")
            contours = {k: z[k] for k in ("image", "finger", "nail") if k in z}
    except DataError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever NumPy's zip reader raises, the archive is bad
        raise unreadable(cp, "contours archive cannot be read", exc) from None
    if len(contours) != 3:
        raise DataError(cp, "needs arrays 'image', 'finger' and 'nail'")
    image = contours["image"]
    if image.ndim != 1 or image.dtype.kind not in "iu":
        raise DataError(cp, f"'image' must be a 1-D array of image numbers, got {image.dtype} of shape {image.shape}")
    for key in ("finger", "nail"):
        a = contours[key]
        if a.ndim != 3 or a.shape[0] != len(image) or a.shape[2] != 2 or a.dtype.kind != "f":
            raise DataError(cp, f"{key!r} must be ({len(image)}, m, 2) floating-point contours, "
                            f"got {a.dtype} of shape {a.shape}")
    if not np.array_equal(image, table["image"].to_numpy()):
        raise DataError(cp, "image numbers differ from truth.parquet")
    return table, contours

