"""Hand-clicked contours of training images (``annotations/000123.json``).

``{"image": "000123.png", "finger": [[x, y], ...], "nail": [[x, y], ...], "annotator": "..."}``
— finger is an open polyline around the outside edge of the finger, nail a closed loop
along the nail edge inside the free margin (the first point is not repeated).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fingernail.io.atomic import write_json
from fingernail.io.errors import DataError, read_json_object
from fingernail.io.images import image_number

MIN_POINTS = 4


@dataclass
class Annotation:
    """Clicked contours of one image, points ``(n, 2)`` as ``(x, y)`` image pixels."""

    image: str
    finger: np.ndarray
    nail: np.ndarray
    annotator: str

    @property
    def number(self) -> int:
        return image_number(self.image)

    def to_json(self) -> dict:
        return {
            "image": self.image,
            "finger": np.asarray(self.finger, float).round(3).tolist(),
            "nail": np.asarray(self.nail, float).round(3).tolist(),
            "annotator": self.annotator,
        }


def annotation_path(session_dir: str | os.PathLike[str], image: str) -> Path:
    """``{session_dir}/annotations/{stem}.json`` for ``image`` = ``000123.png``."""
    return Path(session_dir) / "annotations" / (Path(image).stem + ".json")


def write_annotation(path: str | os.PathLike[str], a: Annotation) -> None:
    """Write one annotation atomically."""
    write_json(path, a.to_json())


def _points(raw: object, key: str, path: Path) -> np.ndarray:
    try:
        pts = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise DataError(path, f"{key!r} must be a list of [x, y] pairs") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise DataError(path, f"{key!r} must be a list of [x, y] pairs, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise DataError(path, f"{key!r} contains non-finite coordinates")
    if len(pts) < MIN_POINTS:
        raise DataError(path, f"{key!r} has {len(pts)} points; at least {MIN_POINTS} are needed")
    return pts


def read_annotation(path: str | os.PathLike[str]) -> Annotation:
    """Read and validate one annotation file."""
    p = Path(path)
    raw = read_json_object(p, "annotation file")
    for key in ("image", "finger", "nail", "annotator"):
        if key not in raw:
            raise DataError(p, f"missing key {key!r}")
    if not isinstance(raw["image"], str) or not isinstance(raw["annotator"], str):
        raise DataError(p, "'image' and 'annotator' must be strings")
    image_number(raw["image"])  # validates the name
    return Annotation(
        image=raw["image"],
        finger=_points(raw["finger"], "finger", p),
        nail=_points(raw["nail"], "nail", p),
        annotator=raw["annotator"],
    )


def read_annotations(session_dir: str | os.PathLike[str]) -> dict[int, Annotation]:
    """All annotations of a session, keyed by image number (empty if none)."""
    d = Path(session_dir) / "annotations"
    out: dict[int, Annotation] = {}
    for f in sorted(d.glob("*.json")) if d.is_dir() else []:
        a = read_annotation(f)
        if Path(a.image).stem != f.stem:
            raise DataError(f, f"file name does not match its image {a.image!r}")
        out[a.number] = a
    return out
