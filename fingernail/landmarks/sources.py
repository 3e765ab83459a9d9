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
from typing import Any, Sequence


from fingernail.io import (Annotation, DataError, Session, annotation_path, image_name, read_annotation,
                           read_annotations, read_session, write_annotation)
from fingernail.io.atomic import write_json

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
            " inside the free margin. Where the finger is not wholly in the image, write"
            ' {"image": ..., "finger": [], "nail": [], "annotator": ..., "in_view": false} instead and'
            " another image is asked for. `fingernail-annotate %s` opens these images in the browser." % session_dir,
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
    """Supplies the annotation of any image of one session: its clicks, or the annotator's
    word that the finger is not wholly in view.

    Parameters
    ----------
    session
        The session (its ``annotations/`` are read once).
    simulated
        The simulated annotator of a simulated session
        (:class:`fingernail.acquisition.sim.annotator.SimulatedAnnotator`), used for images the
        session has no annotation of; None when there is none or it is not allowed. Nothing
        else here looks at a session's ground truth.
    """

    session: Session
    simulated: Any = None

    def __post_init__(self) -> None:
        assert self.session.path is not None
        self._own = read_annotations(self.session.path)
        self._check_own()

    def _check_own(self) -> None:
        """Every hand-made file is for an image of the session and its clicks pass the
        smoothing's checks, else a :class:`DataError` naming the annotation file."""
        from fingernail.landmarks.contours import ContourError, check_clicks

        size = self._size()
        for number, a in sorted(self._own.items()):
            path = annotation_path(self.session.path, a.image)
            if not 1 <= number <= self.session.n_images:
                raise DataError(path, f"annotates image {a.image}, but the session has images 1–{self.session.n_images}")
            if not a.in_view:
                continue
            try:
                check_clicks(a.finger, a.nail, size)
            except ContourError as exc:
                raise DataError(path, f"clicked contours cannot be used: {exc}") from None

    @classmethod
    def for_session(cls, session_dir: str | os.PathLike[str], truth_dir: str | os.PathLike[str] | None,
                    allow_simulated: bool, study_seed: int) -> "AnnotationSource":
        """The source of a session directory: with ``allow_simulated``, a simulated session and
        an existing ``truth_dir``, the simulated annotator clicks what has no annotation."""
        session = read_session(session_dir)
        simulated = None
        if allow_simulated and session.simulated and truth_dir and Path(truth_dir).is_dir():
            from fingernail.acquisition.sim.annotator import SimulatedAnnotator

            aoi = (session.camera or {}).get("aoi")
            simulated = SimulatedAnnotator(truth_dir, str(session.id), study_seed,
                                           (int(aoi[2]), int(aoi[3])) if aoi else None)
        return cls(session, simulated)

    @property
    def can_simulate(self) -> bool:
        return self.simulated is not None

    def missing(self, numbers: Sequence[int]) -> list[int]:
        """Images among ``numbers`` that can get no annotation."""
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
        """The annotation of image ``number`` and its source (``session`` or ``simulated``);
        it may say the finger is not in view (``Annotation.in_view``)."""
        number = int(number)
        if number in self._own:
            return self._own[number], SOURCE_SESSION
        self.require([number])
        return self.simulated.annotate(number), SOURCE_SIMULATED

    def in_view(self, number: int) -> bool:
        """Whether the finger of image ``number`` is wholly in the image, as its annotator
        said; an image nobody has annotated yet counts as in view (its annotator is asked)."""
        number = int(number)
        if number in self._own:
            return self._own[number].in_view
        if self.can_simulate:
            return self.simulated.in_view(number)
        return True

    def clicked(self) -> list[int]:
        """The images the session's own annotations click (finger in view), ascending."""
        return sorted(k for k, a in self._own.items() if a.in_view)

    def _size(self) -> tuple[int, int] | None:
        aoi = (self.session.camera or {}).get("aoi")
        return (int(aoi[2]), int(aoi[3])) if aoi else None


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
