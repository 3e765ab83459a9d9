"""Frames for live prediction: a video file, a directory of images or a camera.

Every source yields ``(t_s, rgb)``: the frame's time [s] and the frame as ``(H, W, 3)``
uint8/uint16 RGB (OpenCV decodes BGR; it is converted once here).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from fingernail.io.errors import DataError
from fingernail.io.images import read_image

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp")


def frames(source: str, fps: float | None = None) -> Iterator[tuple[float, np.ndarray]]:
    """The frames of ``source``: a camera index (``"0"``), a directory of images (read in
    name order) or a video file.

    Parameters
    ----------
    source
        What to read.
    fps
        Frame rate for the time stamps of a directory (default 30), or to override a video's.
        A camera's frames are stamped with the wall clock since the first frame.
    """
    if source.isdigit():
        yield from _camera(int(source))
        return
    path = Path(source)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise DataError(path, f"no images ({', '.join(IMAGE_SUFFIXES)}) in the directory")
        rate = fps or 30.0
        for k, f in enumerate(files):
            yield k / rate, read_image(f)
        return
    if not path.is_file():
        raise DataError(path, "no such video file, image directory or camera index")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise DataError(path, "OpenCV cannot open it as a video")
    rate = fps or cap.get(cv2.CAP_PROP_FPS) or 30.0
    k = 0
    try:
        while True:
            ok, bgr = cap.read()
            if not ok:
                break
            yield k / rate, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            k += 1
    finally:
        cap.release()
    if k == 0:
        raise DataError(path, "the video has no frames OpenCV can decode")


def _camera(index: int) -> Iterator[tuple[float, np.ndarray]]:
    import time

    cap = cv2.VideoCapture(index)
    if not cap.isOpened():
        raise DataError(f"camera {index}", "cannot be opened (is it connected and free?)")
    t0 = None
    try:
        while True:
            ok, bgr = cap.read()
            if not ok:
                break
            now = time.monotonic()
            t0 = now if t0 is None else t0
            yield now - t0, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    finally:
        cap.release()
