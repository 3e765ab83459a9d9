"""What the annotation tool works on: a session's images to click, the live preview of the
smoothed landmarks, and saving an image's clicks in the data contract.

The preview and the save use the workflow's own code, so what the page shows is what the
workflow will make of the clicks: :func:`fingernail.landmarks.contours.check_clicks` (the
checks of rule ``annotate_training``), :func:`~fingernail.landmarks.contours.smooth_landmarks`
(§3.4.2, with the configured interpolation) and the edge snapping of
:mod:`fingernail.landmarks.snap` (rule ``smooth_contours``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from fingernail.io import Annotation, DataError, Session, annotation_path, image_name, read_annotation, read_session
from fingernail.io.annotations import MIN_POINTS, write_annotation
from fingernail.io.images import image_number, read_image
from fingernail.landmarks.contours import INTERPOLATIONS, ContourError, check_clicks, smooth_landmarks
from fingernail.landmarks.snap import SnapParams, snap_landmarks
from fingernail.landmarks.sources import NEEDED_FILE
from fingernail.vocab import STANDARD_VARIANT

@dataclass(frozen=True)
class PreviewSettings:
    """How the page smooths the clicks: as the workflow's ``analysis.smoothing`` does.

    Attributes
    ----------
    points :
        Landmark variant drawn (``"75"``, the standard: 30 finger + 45 nail).
    interpolation :
        ``linear`` (the dissertation's), ``spline`` or ``smoothing_spline``.
    snap_radius_px :
        Edge snapping radius; 0 (the faithful path) draws the smoothed clicks unsnapped.
    """

    points: str = "75"
    interpolation: str = "linear"
    snap_radius_px: float = 0.0

    def __post_init__(self) -> None:
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {self.interpolation!r}")
        SnapParams(radius_px=float(self.snap_radius_px))  # validates the radius

    @classmethod
    def from_config(cls, path: str | os.PathLike[str]) -> "PreviewSettings":
        """The ``analysis.smoothing`` settings of a workflow configuration file."""
        import yaml

        p = Path(path)
        try:
            cfg = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise DataError(p, f"configuration cannot be read: {exc}") from None
        smoothing = ((cfg or {}).get("analysis") or {}).get("smoothing") or {}
        return cls(interpolation=str(smoothing.get("interpolation", "linear")),
                   snap_radius_px=float(smoothing.get("snap_radius_px", 0.0)))


@dataclass
class ImageEntry:
    """One image offered for annotation."""

    name: str
    needed: bool
    why: str
    annotated: bool = False

    @property
    def number(self) -> int:
        return image_number(self.name)


def results_dir_of(session: Session, results_root: str | os.PathLike[str]) -> Path:
    """``{results_root}/{subject}/{finger}_{led}``: where the workflow writes the session's data set."""
    return Path(results_root) / session.subject / f"{session.finger}_{session.led}"


def workflow_needs(results_dir: str | os.PathLike[str]) -> dict[str, str]:
    """Images the workflow asked for, name -> why: the chosen training images of
    ``training.parquet`` (rule select_training, §3.4.1), the standard registration's images whose
    kernel registration error is an outlier (``regerror/75_rgb.parquet``: to correct, §3.5) and
    those of ``annotations_needed.json`` (e.g. an image the refinement of §3.4.6 added). Empty
    when none of the files exists."""
    d = Path(results_dir)
    out: dict[str, str] = {}
    training = d / "training.parquet"
    if training.is_file():
        table = pd.read_parquet(training)
        for _, row in table.loc[table["chosen"]].iterrows():
            out[image_name(int(row["image"]))] = f"training image of force group {int(row['group'])}"
    regerror = d / "regerror" / f"{STANDARD_VARIANT}.parquet"
    if regerror.is_file():
        err = pd.read_parquet(regerror)
        if "outlier" in err:
            for _, row in err.loc[err["outlier"]].iterrows():
                out.setdefault(image_name(int(row["image"])),
                               f"registration to correct: its kernel registration error is an outlier of the data "
                               f"set (robust z {row['regerror_z']:.1f}); clicked, it joins the training set")
    needed = d / NEEDED_FILE
    if needed.is_file():
        try:
            raw = json.loads(needed.read_text())
            names = [str(n) for n in raw["images"]]
            rule = str(raw.get("rule", "the workflow"))
        except (ValueError, KeyError, TypeError):
            raise DataError(needed, "expected {\"images\": [\"000123.png\", ...], \"rule\": ...}") from None
        for n in names:
            out.setdefault(n, f"asked for by rule {rule}")
    return out


def parse_image_list(text: str, n_images: int) -> list[str]:
    """``"12, 000345.png 678"`` -> image names; ``"all"`` -> every image of the session.

    Raises
    ------
    ValueError
        Naming the entry that is not an image number of the session.
    """
    if text.strip().lower() == "all":
        return [image_name(k) for k in range(1, n_images + 1)]
    names = []
    for item in text.replace(",", " ").split():
        try:
            k = image_number(item) if item.lower().endswith(".png") else int(item)
        except ValueError:
            raise ValueError(f"--images: {item!r} is not an image number or name such as 000123.png") from None
        if not 1 <= k <= n_images:
            raise ValueError(f"--images: {item!r} is not an image of the session (1–{n_images})")
        if image_name(k) not in names:
            names.append(image_name(k))
    if not names:
        raise ValueError("--images: no images given")
    return names


@dataclass
class Message:
    """A validation message shown on the page."""

    level: str  # "error", "warning" or "info"
    text: str

    def to_json(self) -> dict:
        return {"level": self.level, "text": self.text}


@dataclass
class Preview:
    """What the page draws and says for the current clicks of one image."""

    messages: list[Message] = field(default_factory=list)
    finger: np.ndarray | None = None  # smoothed (and snapped) finger landmarks
    nail: np.ndarray | None = None
    snap_rms_px: float = 0.0
    not_in_view: bool = False   # the outcome saved: the finger is not wholly in view

    @property
    def ok(self) -> bool:
        return (self.finger is not None or self.not_in_view) and not any(m.level == "error" for m in self.messages)



    def to_json(self) -> dict:
        pts = (lambda a: None if a is None else np.round(a, 3).tolist())
        return {"ok": self.ok, "messages": [m.to_json() for m in self.messages], "finger": pts(self.finger),
                "nail": pts(self.nail), "snap_rms_px": round(float(self.snap_rms_px), 3),
                "not_in_view": self.not_in_view}


def _as_points(raw: object, name: str) -> np.ndarray:
    pts = np.asarray(raw if raw is not None else [], dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(pts)):
        raise ContourError(f"{name} contour has non-finite coordinates")
    return pts


class AnnotationWork:
    """A session's images to annotate, with preview and save.

    Parameters
    ----------
    session_dir :
        ``data/raw/{subject}/{finger}_{led}``.
    images :
        The images offered, in order, with why each is needed; ``None``: those the workflow
        asked for (:func:`workflow_needs` of ``results_dir``).
    results_dir :
        The session's data set under ``results/`` (for the default list).
    settings :
        :class:`PreviewSettings`.

    Raises
    ------
    DataError
        If the session cannot be read, or no list of images is given and the workflow has
        asked for none.
    """

    def __init__(self, session_dir: str | os.PathLike[str], images: Sequence[str] | None = None,
                 results_dir: str | os.PathLike[str] | None = None,
                 settings: PreviewSettings = PreviewSettings()) -> None:
        self.session = read_session(session_dir)
        self.settings = settings
        if images is None:
            where = Path(results_dir) if results_dir is not None else None
            needs = workflow_needs(where) if where is not None else {}
            if not needs:
                raise DataError(Path(session_dir), "no images to annotate: the workflow has not said which it needs "
                                f"(no training.parquet or {NEEDED_FILE} in {where}); run it up to rule "
                                "select_training, or pass --images")
            entries = [ImageEntry(n, True, why) for n, why in sorted(needs.items())]
        else:
            entries = [ImageEntry(n, False, "chosen with --images") for n in images]
        for e in entries:
            if not 1 <= e.number <= self.session.n_images:
                raise DataError(Path(session_dir), f"image {e.name} is not in the session (1–{self.session.n_images})")
            e.annotated = annotation_path(self.session.path, e.name).is_file()
        self.entries = entries
        self._by_name = {e.name: e for e in entries}
        self._images: dict[str, np.ndarray] = {}

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the session's images."""
        return self.session.image_size

    def entry(self, name: str) -> ImageEntry:
        """The offered image ``name``; ``KeyError`` for any other (the server answers 404)."""
        return self._by_name[name]

    def image_path(self, name: str) -> Path:
        return self.session.image_path(self.entry(name).number)

    def _image(self, name: str) -> np.ndarray:
        if name not in self._images:
            if len(self._images) >= 8:  # a few recent images for snapping; each preview reuses its image
                self._images.pop(next(iter(self._images)))
            self._images[name] = read_image(self.image_path(name))
        return self._images[name]

    def annotation(self, name: str) -> Annotation | None:
        """The saved annotation of ``name``, if any."""
        path = annotation_path(self.session.path, self.entry(name).name)
        return read_annotation(path) if path.is_file() else None

    def preview(self, name: str, finger: object, nail: object) -> Preview:
        """Check and smooth the current clicks of image ``name`` as the workflow will.

        Incomplete contours give an ``info`` message saying what is still to click; a failed
        check or smoothing an ``error`` naming it. With both contours valid the smoothed
        (and, when configured, snapped) landmarks are returned.
        """
        self.entry(name)
        out = Preview()
        try:
            f, n = _as_points(finger, "finger"), _as_points(nail, "nail")
        except ContourError as exc:
            out.messages.append(Message("error", str(exc)))
            return out
        short = [(what, len(p)) for what, p in (("finger", f), ("nail", n)) if len(p) < MIN_POINTS]
        if short:
            for what, k in short:
                shape = "open, around the outside edge of the finger" if what == "finger" else \
                    "closed, along the nail edge inside the free margin"
                out.messages.append(Message("info", f"{what} contour: {k} point(s); click at least {MIN_POINTS} "
                                                    f"({shape})"))
            return out
        try:
            check_clicks(f, n, self.size)
            lm = smooth_landmarks(f, n, self.settings.points, interpolation=self.settings.interpolation)
        except ContourError as exc:
            out.messages.append(Message("error", str(exc)))
            return out
        pts = lm.points
        snap = SnapParams(radius_px=float(self.settings.snap_radius_px))
        if snap.enabled:
            pts, moved = snap_landmarks(self._image(name), lm.points, lm.n_finger, snap, lm.finger_segments)
            out.snap_rms_px = float(np.sqrt(np.mean(moved ** 2)))
        out.finger, out.nail = pts[: lm.n_finger], pts[lm.n_finger:]
        text = f"{len(pts)} landmarks ({lm.n_finger} finger + {lm.n_nail} nail, {self.settings.interpolation})"
        if snap.enabled:
            text += f"; snapped to edges within {snap.radius_px:g} px, RMS move {out.snap_rms_px:.2f} px"
        out.messages.append(Message("info", text))
        return out

    def save(self, name: str, finger: object, nail: object, annotator: str) -> tuple[Path, Preview]:
        """Write ``annotations/NNNNNN.json`` atomically if the clicks pass the preview's checks.

        Returns the path and the preview; the file is not written (path unchanged on disk)
        when the preview has an error or the annotator is not named.
        """
        preview = self.preview(name, finger, nail)
        path = annotation_path(self.session.path, name)
        if not annotator.strip():
            preview.messages.append(Message("error", "enter your name as annotator before saving"))
        if not preview.ok:
            return path, preview
        a = Annotation(image=name, finger=_as_points(finger, "finger"), nail=_as_points(nail, "nail"),
                       annotator=annotator.strip())
        write_annotation(path, a)
        read_annotation(path)  # what the workflow will read back
        self.entry(name).annotated = True
        preview.messages.append(Message("info", f"saved {path.parent.name}/{path.name}"))
        return path, preview

    def save_not_in_view(self, name: str, annotator: str) -> tuple[Path, Preview]:
        """Write ``annotations/NNNNNN.json`` saying the finger of image ``name`` is not wholly in
        view (nothing clicked): the workflow then asks for another image in its place.

        Returns the path and a preview holding the outcome's message; the file is not written
        when the annotator is not named.
        """
        self.entry(name)
        path = annotation_path(self.session.path, name)
        preview = Preview()
        if not annotator.strip():
            preview.messages.append(Message("error", "enter your name as annotator before saving"))
            return path, preview
        write_annotation(path, Annotation.not_in_view(name, annotator.strip()))
        read_annotation(path)  # what the workflow will read back
        self.entry(name).annotated = True
        preview.not_in_view = True
        preview.messages.append(Message("info", f"saved {path.parent.name}/{path.name}: the finger is not wholly in "
                                                "view; the workflow will ask for another image in its place"))
        return path, preview
