"""``session.json``: what a session is and how it was recorded."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from fingernail.io.atomic import write_json
from fingernail.io.errors import DataError, read_json_object, shown
from fingernail.io.images import IMAGE_NAME_DIGITS, image_name
from fingernail.io.logs import trajectory_log_name
from fingernail.io.paths import SessionId
from fingernail.vocab import FINGERS, GRID_TYPES, LEDS, N_REGIONS, REGION_ORDER_LENGTH, VISITS_PER_REGION


@dataclass
class Session:
    """Typed view of ``session.json``.

    Attributes
    ----------
    subject, finger, led
        The session id parts.
    grid
        Calibration grid type, ``cartesian`` or ``cylindrical`` (§4.3.2).
    region_order
        27-digit string, digits 1–9, each region three times (Table C.1).
    n_images
        Number of images captured (``images/000001.png`` … in capture order).
    bits
        Bit depth of the images and of the force-pixel codec, 8 or 16.
    camera
        Camera settings: at least ``frame_width``, ``frame_height`` (full sensor) and
        ``aoi`` = ``[x0, y0, width, height]`` (the window actually read out; image size).
    rig
        Rig parameters (controller gains, contact model, …) as recorded by the rig.
    software_version, start_time
        Provenance: ``fingernail`` version and ISO-8601 start time.
    faults
        Faults that occurred, each a dict with at least ``kind``, ``trajectory`` and ``t_s``.
    simulated
        True for sessions written by the simulated rig (their truth is under data/truth).
    path
        Directory the session was read from (not stored in the file).
    """

    subject: str
    finger: str
    led: str
    grid: str
    region_order: str
    n_images: int
    bits: int = 8
    camera: dict[str, Any] = field(default_factory=dict)
    rig: dict[str, Any] = field(default_factory=dict)
    software_version: str = ""
    start_time: str = ""
    faults: list[dict[str, Any]] = field(default_factory=list)
    simulated: bool = False
    path: Path | None = field(default=None, compare=False)

    @property
    def id(self) -> SessionId:
        return SessionId(self.subject, self.finger, self.led)

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the stored images (the AOI)."""
        aoi = self.camera["aoi"]
        return int(aoi[2]), int(aoi[3])

    def image_path(self, number: int) -> Path:
        """Path of image ``number`` (requires ``path``)."""
        if self.path is None:
            raise ValueError("session has no directory")
        return self.path / "images" / image_name(number)

    def log_paths(self) -> list[Path]:
        """``logs/traj_01.txt`` … for the 27 trajectories, in order."""
        if self.path is None:
            raise ValueError("session has no directory")
        return [self.path / "logs" / trajectory_log_name(k) for k in range(1, REGION_ORDER_LENGTH + 1)]

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("path")
        return d


_REQUIRED: dict[str, type | tuple[type, ...]] = {
    "subject": str, "finger": str, "led": str, "grid": str, "region_order": str,
    "n_images": int, "bits": int, "camera": dict, "rig": dict,
    "software_version": str, "start_time": str, "faults": list, "simulated": bool,
}


MAX_IMAGES = 10 ** IMAGE_NAME_DIGITS - 1
"""The most images a session can have: ``999999.png`` is the last image name."""


def validate_region_order(order: str) -> None:
    """Raise ValueError unless ``order`` has each region 1–9 exactly three times."""
    if len(order) != REGION_ORDER_LENGTH or not order.isdigit():
        raise ValueError(f"region order must be {REGION_ORDER_LENGTH} digits, got {order!r}")
    for r in range(1, N_REGIONS + 1):
        if order.count(str(r)) != VISITS_PER_REGION:
            raise ValueError(f"region {r} appears {order.count(str(r))} times in {order!r}, expected 3")


def check_session(s: Session, where: str | os.PathLike[str] | None = None) -> None:
    """Validate field values; raise DataError naming ``where``."""
    problems = []
    if s.finger not in FINGERS:
        problems.append(f"finger {shown(s.finger)} not in {FINGERS}")
    if s.led not in LEDS:
        problems.append(f"led {shown(s.led)} not in {LEDS}")
    if s.grid not in GRID_TYPES:
        problems.append(f"grid {shown(s.grid)} not in {GRID_TYPES}")
    if s.bits not in (8, 16):
        problems.append(f"bits must be 8 or 16, got {s.bits}")
    if s.n_images < 0:
        problems.append(f"n_images is negative ({s.n_images})")
    elif s.n_images > MAX_IMAGES:
        problems.append(f"n_images must be at most {MAX_IMAGES}: image names have {IMAGE_NAME_DIGITS} digits")
    try:
        validate_region_order(s.region_order)
    except ValueError as exc:
        problems.append(str(exc))
    aoi = s.camera.get("aoi")
    # bool is an int in Python; a true/false in the file is no pixel count
    if not (isinstance(aoi, list) and len(aoi) == 4 and all(isinstance(v, int) and not isinstance(v, bool)
                                                            for v in aoi)):
        problems.append("camera.aoi must be [x0, y0, width, height] in integer pixels")
    elif aoi[0] < 0 or aoi[1] < 0 or aoi[2] < 1 or aoi[3] < 1:
        problems.append("camera.aoi must have x0, y0 >= 0 and a width and height of at least 1 px")
    try:
        SessionId(s.subject, s.finger, s.led)
    except ValueError as exc:
        problems.append(str(exc))
    if problems:
        raise DataError(where, "invalid session.json: " + "; ".join(problems))


def write_session(session_dir: str | os.PathLike[str], s: Session) -> Path:
    """Validate and write ``session_dir/session.json`` atomically; return its path."""
    path = Path(session_dir) / "session.json"
    check_session(s, path)
    write_json(path, s.to_json())
    return path


def read_session(session_dir: str | os.PathLike[str]) -> Session:
    """Read and validate ``session_dir/session.json``.

    ``session_dir`` may also be the path of the ``session.json`` itself.

    Raises
    ------
    DataError
        If the file is missing or unreadable, not UTF-8 JSON (or JSON with a repeated key, a
        number too long or nesting too deep), lacks a key, has a key of the wrong type or an
        invalid value, or sits in a directory that does not match its subject/finger/led.
    """
    p = Path(session_dir)
    path = p if p.name == "session.json" else p / "session.json"
    raw = read_json_object(path, "session.json")
    missing = [k for k in _REQUIRED if k not in raw]
    if missing:
        raise DataError(path, f"missing key(s): {', '.join(missing)}")
    for key, typ in _REQUIRED.items():
        # bool is an int in Python; keep them apart
        if not isinstance(raw[key], typ) or (typ is int and isinstance(raw[key], bool)):
            raise DataError(path, f"key {key!r} must be {typ.__name__}, got {type(raw[key]).__name__}")
    unknown = set(raw) - set(_REQUIRED)
    if unknown:
        raise DataError(path, f"unknown key(s): {', '.join(sorted(unknown))}")
    s = Session(**raw, path=path.parent)
    check_session(s, path)
    expected_dir = f"{s.finger}_{s.led}"
    if path.parent.name != expected_dir or path.parent.parent.name != s.subject:
        raise DataError(path, f"describes {s.id} but lies in {path.parent.parent.name}/{path.parent.name}")
    return s
