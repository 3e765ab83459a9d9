"""Where the clicks of a training image come from, and the annotations artefact.

A session's own ``annotations/`` (hand-clicked) come first. For a simulated session, and
only when the configuration allows it, the simulated annotator supplies the clicks from
the ground truth. Otherwise :class:`AnnotationsNeeded` lists exactly which images need
annotating and in what format.

The annotations artefact (``results/…/annotations/``) is a flat directory of the clicks
actually used, one ``NNNNNN.json`` per image in the data contract's format, and
``sources.json`` mapping each image to where its clicks came from.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from fingernail.io import (Annotation, DataError, Session, annotation_path, image_name, read_annotation,
                           read_annotations, read_session, write_annotation)
from fingernail.io.atomic import write_json
from fingernail.io.truth import read_truth
from fingernail.seeds import derive_rng

SOURCE_SESSION = "session"
SOURCE_SIMULATED = "simulated"


class AnnotationsNeeded(DataError):
    """Training images without clicks, and no allowed way to get them."""

    def __init__(self, session_dir: Path, images: Sequence[str]) -> None:
        self.images = list(images)
        example = (
            '{"image": "%s", "finger": [[x, y], ...], "nail": [[x, y], ...], "annotator": "your name"}'
            % self.images[0]
        )
        super().__init__(
            session_dir / "annotations",
            f"{len(self.images)} training image(s) need hand-clicked contours: "
            + ", ".join(self.images)
            + ". Write one JSON file per image, annotations/<image number>.json, as " + example
            + " — finger: an open polyline (at least 4 points) around the outside edge of the finger;"
            " nail: a closed loop (at least 4 points, first point not repeated) along the nail edge"
            " inside the free margin. `fingernail-annotate %s` opens these images in the browser." % session_dir,
        )


NEEDED_FILE = "annotations_needed.json"
"""In a data set's results directory: the images the workflow last stopped for, read by
``fingernail-annotate`` for its default list."""


def write_needed(results_dir: str | os.PathLike[str], images: Sequence[str], rule: str) -> Path:
    """Record the images a rule stopped for (``{results_dir}/annotations_needed.json``)."""
    path = Path(results_dir) / NEEDED_FILE
    write_json(path, {"images": list(images), "rule": rule})
    return path


@dataclass
class AnnotationSource:
    """Supplies the clicks of any image of one session.

    Parameters
    ----------
    session
        The session (its ``annotations/`` are read once).
    truth_dir
        ``data/truth/...`` of a simulated session, or None.
    allow_simulated
        Whether the simulated annotator may click where the session has no annotation.
    study_seed
        Seeds the simulated annotator per image (stable whatever order images are asked in).
    """

    session: Session
    truth_dir: Path | None
    allow_simulated: bool
    study_seed: int

    def __post_init__(self) -> None:
        assert self.session.path is not None
        self._own = read_annotations(self.session.path)
        self._truth = None
        self._check_own()

    def _check_own(self) -> None:
        """Every hand-clicked file is for an image of the session and passes the smoothing's
        checks, else a :class:`DataError` naming the annotation file."""
        from fingernail.landmarks.contours import ContourError, check_clicks

        size = self._size()
        for number, a in sorted(self._own.items()):
            path = annotation_path(self.session.path, a.image)
            if not 1 <= number <= self.session.n_images:
                raise DataError(path, f"annotates image {a.image}, but the session has images 1–{self.session.n_images}")
            try:
                check_clicks(a.finger, a.nail, size)
            except ContourError as exc:
                raise DataError(path, f"clicked contours cannot be used: {exc}") from None

    @classmethod
    def for_session(cls, session_dir: str | os.PathLike[str], truth_dir: str | os.PathLike[str] | None,
                    allow_simulated: bool, study_seed: int) -> "AnnotationSource":
        """The source of a session directory; ``truth_dir`` counts only if it exists."""
        tdir = Path(truth_dir) if truth_dir and Path(truth_dir).is_dir() else None
        return cls(read_session(session_dir), tdir, allow_simulated, study_seed)

    @property
    def can_simulate(self) -> bool:
        return bool(self.allow_simulated and self.session.simulated and self.truth_dir is not None)

    def missing(self, numbers: Sequence[int]) -> list[int]:
        """Images among ``numbers`` that can get no clicks."""
        if self.can_simulate:
            return []
        return [int(k) for k in numbers if int(k) not in self._own]

    def require(self, numbers: Sequence[int]) -> None:
        """Raise :class:`AnnotationsNeeded` unless every image can be annotated."""
        missing = self.missing(numbers)
        if missing:
            assert self.session.path is not None
            raise AnnotationsNeeded(self.session.path, [image_name(k) for k in missing])

    def get(self, number: int) -> tuple[Annotation, str]:
        """The clicks of image ``number`` and their source (``session`` or ``simulated``)."""
        number = int(number)
        if number in self._own:
            return self._own[number], SOURCE_SESSION
        self.require([number])
        return self._simulate(number), SOURCE_SIMULATED

    def in_view(self, number: int) -> bool:
        """Whether the whole finger of image ``number`` is in the image, as an annotator sees it:
        hand clicks are (they were checked to lie inside); the simulated annotator looks at the
        true contours."""
        number = int(number)
        if number in self._own or not self.can_simulate:
            return True
        size = self._size()
        a = self._truth_of(number)
        pts = np.vstack([a.finger, a.nail])
        return size is None or bool(np.all((pts >= 0) & (pts <= [size[0] - 1, size[1] - 1])))

    def _size(self) -> tuple[int, int] | None:
        aoi = (self.session.camera or {}).get("aoi")
        return (int(aoi[2]), int(aoi[3])) if aoi else None

    def _truth_of(self, number: int):
        from fingernail.acquisition.sim import FingerPose, RenderTruth

        if self._truth is None:
            self._truth = read_truth(self.truth_dir)
        table, contours = self._truth
        rows = np.flatnonzero(table["image"].to_numpy() == number)
        if rows.size != 1:
            raise DataError(Path(self.truth_dir) / "truth.parquet", f"no truth row for image {number}")
        r = table.iloc[rows[0]]
        return RenderTruth(
            force_N=np.array([r["fx_N"], r["fy_N"], r["fz_N"]], dtype=np.float64),
            pose=FingerPose(tx_px=float(r["tx_px"]), ty_px=float(r["ty_px"]), theta_rad=float(r["theta_rad"]),
                      scale=float(r["scale"])),
            finger=np.asarray(contours["finger"][rows[0]], np.float64),
            nail=np.asarray(contours["nail"][rows[0]], np.float64),
        )

    def _simulate(self, number: int) -> Annotation:
        from fingernail.acquisition.sim import simulate_annotation

        truth = self._truth_of(number)
        rng = derive_rng(self.study_seed, str(self.session.id), "simulated_annotator", str(number))
        return simulate_annotation(truth, rng, image_name(number))


def annotation_file(directory: str | os.PathLike[str], number: int) -> Path:
    """Where the annotations artefact (a flat directory) keeps image ``number``'s clicks."""
    return Path(directory) / (Path(image_name(number)).stem + ".json")


def write_used_annotations(directory: str | os.PathLike[str], used: Mapping[int, tuple[Annotation, str]]) -> dict[str, str]:
    """Write the annotations artefact: each image's clicks and ``sources.json``; returns the sources."""
    out = Path(directory)
    sources = {}
    for number, (a, source) in used.items():
        write_annotation(annotation_file(out, number), a)
        sources[a.image] = source
    write_json(out / "sources.json", sources)
    return sources


def read_used_annotations(directory: str | os.PathLike[str]) -> dict[int, Annotation]:
    """The annotations artefact, keyed by image number."""
    d = Path(directory)
    sources_path = d / "sources.json"
    if not sources_path.is_file():
        raise DataError(sources_path, "annotations artefact has no sources.json")
    sources = json.loads(sources_path.read_text())
    return {int(Path(name).stem): read_annotation(d / (Path(name).stem + ".json")) for name in sources}
