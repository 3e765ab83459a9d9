"""The stereo pair of a session with fiducial marks (the 2-D-to-3-D registration, §3.2.1).

A session whose finger carries ink marks is recorded with one stereo pair of the resting finger
at its reference placement, before the first trajectory:

- ``{session}/stereo/camera1.png``: the session camera's image (the AOI, plain RGB: no force
  is encoded in it);
- ``{session}/stereo/camera2.png``: the stereo camera's image, rectified to the first
  camera's pixel grid;
- ``session.json``'s ``camera.stereo``: the rig's calibration, ``angle_deg`` (the second
  camera's rotation about the axis), ``axis_point_px`` and ``axis_direction`` (the axis in the
  first camera's AOI px) and ``lateral_direction`` (the unit vector across it, the direction
  in which a point above the axis moves in the second view).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fingernail.io.atomic import write_bytes
from fingernail.io.errors import DataError
from fingernail.io.images import png_bytes, read_image
from fingernail.io.paths import STEREO_DIR

STEREO_FILES = ("camera1.png", "camera2.png")


@dataclass(frozen=True)
class StereoCalibration:
    """The stereo rig's calibration (module docstring), in the first camera's AOI px."""

    angle_rad: float
    axis_point_px: np.ndarray
    axis_direction: np.ndarray
    lateral_direction: np.ndarray

    @classmethod
    def from_dict(cls, d: dict, where: str) -> "StereoCalibration":
        """From ``session.json``'s ``camera.stereo``; ``where`` names the file in errors."""
        try:
            angle = float(np.deg2rad(float(d["angle_deg"])))
            point, along, lateral = (np.asarray(d[k], float) for k in
                                     ("axis_point_px", "axis_direction", "lateral_direction"))
        except (KeyError, TypeError, ValueError) as e:
            raise DataError(where, f"camera.stereo needs angle_deg, axis_point_px, axis_direction and "
                                   f"lateral_direction ({e})") from None
        if point.shape != (2,) or along.shape != (2,) or lateral.shape != (2,) or not 0 < abs(angle) < np.pi / 4:
            raise DataError(where, "camera.stereo: points and directions must be 2-vectors and the angle in (0°, 45°)")
        return cls(angle, point, along / np.linalg.norm(along), lateral / np.linalg.norm(lateral))


def stereo_paths(session_dir: str | os.PathLike[str]) -> list[Path]:
    """The stereo pair's two image files of a session directory."""
    return [Path(session_dir) / STEREO_DIR / name for name in STEREO_FILES]


def write_stereo_pair(session_dir: str | os.PathLike[str], first: np.ndarray, second: np.ndarray) -> None:
    """Write the stereo pair's two images atomically."""
    for path, image in zip(stereo_paths(session_dir), (first, second)):
        write_bytes(path, png_bytes(image))


def read_stereo_pair(session_dir: str | os.PathLike[str], camera: dict
                     ) -> tuple[np.ndarray, np.ndarray, StereoCalibration]:
    """The stereo pair and its calibration (``camera``: ``session.json``'s camera settings).

    Raises
    ------
    DataError
        Naming the session: it has no stereo calibration (recorded without fiducial marks) or a
        stereo image is missing or unreadable.
    """
    where = Path(session_dir) / "session.json"
    if "stereo" not in camera:
        raise DataError(where, "the session has no stereo pair (camera.stereo): it was recorded without "
                               "fiducial marks, so the 2-D-to-3-D registration cannot register it")
    calibration = StereoCalibration.from_dict(camera["stereo"], str(where))
    first, second = (read_image(p) for p in stereo_paths(session_dir))
    if first.shape != second.shape:
        raise DataError(stereo_paths(session_dir)[1], f"stereo images differ in size: {first.shape} and {second.shape}")
    return first, second, calibration
