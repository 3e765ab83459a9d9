"""Where things live: session ids and the directory layout of the data contract (docs/architecture.md)."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from fingernail.io.errors import DataError
from fingernail.vocab import FINGERS, LEDS, SUBJECT_PATTERN

STEREO_DIR = "stereo"
"""A session's stereo pair (sessions drawn with fiducial marks; :mod:`fingernail.io.stereo`)."""
SESSION_RE = re.compile(rf"^(?P<subject>{SUBJECT_PATTERN})/(?P<finger>{'|'.join(FINGERS)})_(?P<led>{'|'.join(LEDS)})$")


@dataclass(frozen=True, order=True)
class SessionId:
    """One subject × finger × LED colour, written ``S03/index_white``."""

    subject: str
    finger: str
    led: str

    def __post_init__(self) -> None:
        if not re.fullmatch(SUBJECT_PATTERN, self.subject):
            raise ValueError(f"subject must look like S03, got {self.subject!r}")
        if self.finger not in FINGERS:
            raise ValueError(f"finger must be one of {FINGERS}, got {self.finger!r}")
        if self.led not in LEDS:
            raise ValueError(f"led must be one of {LEDS}, got {self.led!r}")

    @classmethod
    def parse(cls, text: str) -> "SessionId":
        """Parse ``"S03/index_white"``."""
        m = SESSION_RE.match(text)
        if m is None:
            raise ValueError(f"not a session id of the form S03/index_white: {text!r}")
        return cls(**m.groupdict())

    @property
    def dataset(self) -> str:
        """The ``{finger}_{led}`` part."""
        return f"{self.finger}_{self.led}"

    def __str__(self) -> str:
        return f"{self.subject}/{self.dataset}"


def raw_dir(data_root: str | os.PathLike[str], sid: SessionId) -> Path:
    """``data/raw/{subject}/{finger}_{led}``."""
    return Path(data_root) / "raw" / sid.subject / sid.dataset


def truth_dir(data_root: str | os.PathLike[str], sid: SessionId) -> Path:
    """``data/truth/{subject}/{finger}_{led}`` (simulated sessions only)."""
    return Path(data_root) / "truth" / sid.subject / sid.dataset


def discover_sessions(raw_root: str | os.PathLike[str]) -> list[SessionId]:
    """All sessions under ``raw_root`` (the ``data/raw`` directory), sorted.

    A directory counts as a session when it has a ``session.json``. Directories whose
    names do not follow the data contract raise :class:`DataError` rather than being
    skipped silently.
    """
    root = Path(raw_root)
    if not root.is_dir():
        raise DataError(root, "raw data directory does not exist")
    found = []
    for meta in sorted(root.glob("*/*/session.json")):
        rel = meta.parent.relative_to(root).as_posix()
        try:
            found.append(SessionId.parse(rel))
        except ValueError as exc:
            raise DataError(meta.parent, f"session directory does not follow the data contract ({exc})") from None
    return sorted(found)
