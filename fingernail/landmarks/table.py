"""The landmarks artefact (``landmarks/{variant}.parquet``): smoothed, optionally snapped
landmarks of the annotated images, one row per image.

Columns: ``image`` (number), ``points`` (flattened ``(p, 2)`` x, y), ``n_finger``, ``n_nail``,
``variant`` (the point set), ``finger_segments`` (the finger polylines' index ranges) and
``snap_rms_px`` (RMS distance the edge snap moved the landmarks; 0 without snapping).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from fingernail.io import Annotation, DataError
from fingernail.landmarks.contours import ContourError, smooth_landmarks
from fingernail.landmarks.snap import SnapParams, snap_landmarks


def smooth_landmarks_table(annotations: Mapping[int, Annotation], points: str,
                           interpolation: str = "linear", images: Mapping[int, np.ndarray] | None = None,
                           snap_radius_px: float = 0.0) -> pd.DataFrame:
    """Landmarks of annotated images as a table (one row per image, by image number).

    ``interpolation`` is passed to :func:`fingernail.landmarks.contours.smooth_landmarks`
    (``linear`` = the dissertation's B.1–B.5). With ``snap_radius_px > 0`` each landmark is
    then snapped onto the image edge (:mod:`fingernail.landmarks.snap`; ``images`` by number
    are required) and the row records ``snap_rms_px``, the RMS distance moved.

    Raises
    ------
    DataError
        Naming the image whose clicked contours cannot be smoothed, and why.
    """
    snap = SnapParams(radius_px=float(snap_radius_px))
    if snap.enabled and images is None:
        raise ValueError("snapping landmarks to edges needs the annotated images")
    rows = []
    for number, a in sorted(annotations.items()):
        try:
            lm = smooth_landmarks(a.finger, a.nail, points, interpolation=interpolation)
        except ContourError as exc:
            raise DataError(a.image, f"clicked contours cannot be smoothed: {exc}") from None
        pts, moved = lm.points, np.zeros(len(lm.points))
        if snap.enabled:
            pts, moved = snap_landmarks(images[int(number)], lm.points, lm.n_finger, snap, lm.finger_segments)
        rows.append({"image": int(number), "points": pts.ravel().tolist(), "n_finger": lm.n_finger,
                     "n_nail": lm.n_nail, "variant": lm.variant,
                     "finger_segments": [list(s) for s in lm.finger_segments],
                     "snap_rms_px": float(np.sqrt(np.mean(moved ** 2)))})
    return pd.DataFrame(rows)


def landmark_points(table: pd.DataFrame, column: str = "points") -> list[np.ndarray]:
    """The ``(p, 2)`` landmarks of every row of a landmarks (or registration) table."""
    return [np.asarray(v, np.float64).reshape(-1, 2) for v in table[column]]


def finger_segments(table: pd.DataFrame) -> tuple[tuple[int, int], ...]:
    """The finger polylines' ``(start, stop)`` ranges, shared by every row of a landmarks table."""
    return tuple(tuple(int(i) for i in s) for s in table["finger_segments"].iloc[0])
