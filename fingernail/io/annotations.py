"""Hand-clicked contours of training images (``annotations/000123.json``).

``{"image": "000123.png", "finger": [[x, y], ...], "nail": [[x, y], ...], "annotator": "..."}``
— finger is an open polyline around the outside edge of the finger, nail a closed loop
along the nail edge inside the free margin (the first point is not repeated).

An annotator who finds the finger not wholly inside the image says so instead of clicking:
``{"image": "000123.png", "finger": [], "nail": [], "annotator": "...", "in_view": false}``.
Such an image is never used for training; the workflow asks for another in its place.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fingernail.io.atomic import write_json
from fingernail.io.errors import DataError, read_json_object, shown
from fingernail.io.images import IMAGE_NAME_DIGITS, image_number

MIN_POINTS = 4


@dataclass
class Annotation:
    """Clicked contours of one image, points ``(n, 2)`` as ``(x, y)`` image pixels."""

    image: str
    finger: np.ndarray
    nail: np.ndarray
    annotator: str
    in_view: bool = True
    """False: the annotator saw the finger partly outside the image and clicked nothing."""

    @classmethod
    def not_in_view(cls, image: str, annotator: str) -> "Annotation":
        """The outcome "the finger is not wholly in this image" (no contours)."""
        return cls(image=image, finger=np.zeros((0, 2)), nail=np.zeros((0, 2)), annotator=annotator, in_view=False)

    @property
    def number(self) -> int:
        return image_number(self.image)

    def to_json(self) -> dict:
        out = {
            "image": self.image,
            "finger": np.asarray(self.finger, float).reshape(-1, 2).round(3).tolist(),
            "nail": np.asarray(self.nail, float).reshape(-1, 2).round(3).tolist(),
            "annotator": self.annotator,
        }
        if not self.in_view:
            out["in_view"] = False
        return out


def annotation_path(session_dir: str | os.PathLike[str], image: str) -> Path:
    """``{session_dir}/annotations/{stem}.json`` for ``image`` = ``000123.png``."""
    return Path(session_dir) / "annotations" / (Path(image).stem + ".json")


def write_annotation(path: str | os.PathLike[str], a: Annotation) -> None:
    """Write one annotation atomically."""
    write_json(path, a.to_json())


def _is_number(v: object) -> bool:
    # bool is an int in Python, and NumPy would read "1.5" as a number: neither is a coordinate
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _points(raw: object, key: str, path: Path) -> np.ndarray:
    if not (isinstance(raw, list) and all(isinstance(p, list) for p in raw)):
        raise DataError(path, f"{key!r} must be a list of [x, y] pairs")
    lengths = {len(p) for p in raw}
    if lengths - {2}:
        raise DataError(path, f"{key!r} must be a list of [x, y] pairs, got points of "
                        f"{' and '.join(map(str, sorted(lengths)))} coordinates")
    if not all(_is_number(v) for p in raw for v in p):
        raise DataError(path, f"{key!r} must hold numbers only")
    try:
        pts = np.array(raw, dtype=np.float64).reshape(-1, 2)
    except OverflowError:
        # a JSON integer of hundreds of digits has no float
        raise DataError(path, f"{key!r} contains a coordinate too large for a number") from None
    if not np.all(np.isfinite(pts)):
        raise DataError(path, f"{key!r} contains non-finite coordinates")
    if len(pts) < MIN_POINTS:
        raise DataError(path, f"{key!r} has {len(pts)} points; at least {MIN_POINTS} are needed")
    return pts


def read_annotation(path: str | os.PathLike[str]) -> Annotation:
    """Read and validate one annotation file.

    Raises
    ------
    DataError
        Naming the file: missing or unreadable, not UTF-8 JSON, a key missing, ``image`` not
        an image name, ``annotator`` not a string, ``in_view`` not a boolean, or (the finger in
        view) a contour that is not a list of at least :data:`MIN_POINTS` ``[x, y]`` pairs of
        finite numbers; the finger not in view but contours clicked.
    """
    p = Path(path)
    raw = read_json_object(p, "annotation file")
    in_view = raw.get("in_view", True)
    if not isinstance(in_view, bool):
        raise DataError(p, f"'in_view' must be true or false, got {shown(str(in_view))}")
    for key in ("image", "annotator") + (("finger", "nail") if in_view else ()):
        if key not in raw:
            raise DataError(p, f"missing key {key!r}")
    if not isinstance(raw["image"], str) or not isinstance(raw["annotator"], str):
        raise DataError(p, "'image' and 'annotator' must be strings")
    try:
        image_number(raw["image"])
    except DataError:
        # image_number's error names the image, but it is this file that is wrong
        raise DataError(p, f"'image' must be an image name of the form "
                        f"{'0' * (IMAGE_NAME_DIGITS - 1)}1.png, got {shown(raw['image'])}") from None
    if not in_view:
        if raw.get("finger") or raw.get("nail"):
            raise DataError(p, "says the finger is not in view ('in_view': false) but has clicked contours; "
                            "keep one or the other")
        return Annotation.not_in_view(raw["image"], raw["annotator"])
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
