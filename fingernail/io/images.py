"""Session images: RGB PNGs, 8- or 16-bit, read and written through OpenCV."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from fingernail.io.atomic import atomic_path
from fingernail.io.errors import DataError

IMAGE_NAME_DIGITS = 6


def image_name(number: int) -> str:
    """File name of image ``number`` (1-based, capture order): ``000123.png``."""
    if number < 1:
        raise ValueError(f"image numbers start at 1, got {number}")
    return f"{number:0{IMAGE_NAME_DIGITS}d}.png"


def image_number(name: str | os.PathLike[str]) -> int:
    """Inverse of :func:`image_name`."""
    stem = Path(name).stem
    if not (stem.isdigit() and len(stem) == IMAGE_NAME_DIGITS):
        raise DataError(name, f"not an image name of the form {'0' * (IMAGE_NAME_DIGITS - 1)}1.png")
    return int(stem)


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an RGB PNG exactly as stored (8- or 16-bit); raise DataError if unreadable."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "image file is missing")
    bgr = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if bgr is None:
        raise DataError(p, "image cannot be decoded (corrupt or not a PNG)")
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise DataError(p, f"expected a 3-channel RGB image, got shape {bgr.shape}")
    return np.ascontiguousarray(bgr[:, :, ::-1])


# zlib level 1 with the "up" row filter and Huffman-only coding: measured on 512×384 camera
# frames, 10 ms and 250 kB per image, against 17 ms and 290 kB for level 1 with OpenCV's
# default of trying every filter on every row. Lossless either way.
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_UP,
              cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY]


def write_image(path: str | os.PathLike[str], rgb: np.ndarray) -> None:
    """Write an RGB ``uint8``/``uint16`` image as a lossless PNG atomically (see PNG_PARAMS)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"expected an (h, w, 3) uint8/uint16 image, got {rgb.shape} {rgb.dtype}")
    with atomic_path(path, suffix=".png") as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), PNG_PARAMS):
            raise DataError(path, "OpenCV could not write the image")
