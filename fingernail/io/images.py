"""Session images: RGB PNGs, 8- or 16-bit, read and written through OpenCV."""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
from zlib_ng import zlib_ng

from fingernail.io.atomic import write_bytes
from fingernail.io.errors import DataError

if TYPE_CHECKING:  # pragma: no cover
    from fingernail.io.session import Session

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


def read_images(session: "Session", numbers: Sequence[int], workers: int = 2) -> list[np.ndarray]:
    """Images ``numbers`` of ``session`` in that order (PNG decoding in threads: OpenCV releases the GIL)."""
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        return list(pool.map(lambda k: read_image(session.image_path(int(k))), numbers))


def png_bytes(rgb: np.ndarray) -> bytes:
    """A lossless PNG of an RGB ``uint8``/``uint16`` image: "up" row filter, Huffman-only deflate.

    Camera frames are pixel noise, so deflate's string matching buys little: Huffman-only
    coding of the up-filtered rows gives the smallest files per unit of time. The coder is
    zlib-ng (measured on 512×384 frames: 2.2 ms and 254 kB per frame, against 4.5 ms for
    Python's zlib with the same strategy and 7–12 ms for OpenCV's PNG writer).
    """
    _check_rgb(rgb)
    h, w, _ = rgb.shape
    rows = np.ascontiguousarray(rgb, ">u2" if rgb.dtype.itemsize == 2 else np.uint8).view(np.uint8).reshape(h, -1)
    raw = np.empty((h, rows.shape[1] + 1), np.uint8)
    raw[:, 0] = 2                                     # filter type 2: up
    raw[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])  # modulo 256
    ihdr = struct.pack(">IIBBBBB", w, h, 8 * rgb.dtype.itemsize, 2, 0, 0, 0)  # RGB, no interlace
    coder = zlib_ng.compressobj(1, zlib_ng.DEFLATED, zlib_ng.MAX_WBITS, 9, zlib_ng.Z_HUFFMAN_ONLY)
    idat = coder.compress(raw) + coder.flush()
    return b"".join([b"\x89PNG\r\n\x1a\n", _chunk(b"IHDR", ihdr), _chunk(b"IDAT", idat), _chunk(b"IEND", b"")])


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def _check_rgb(rgb: np.ndarray) -> None:
    # any byte order of 16-bit samples is fine (PNG stores them big-endian)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype.kind != "u" or rgb.dtype.itemsize not in (1, 2):
        raise ValueError(f"expected an (h, w, 3) uint8/uint16 image, got {rgb.shape} {rgb.dtype}")


def write_image(path: str | os.PathLike[str], rgb: np.ndarray) -> None:
    """Write an RGB ``uint8``/``uint16`` image as a lossless PNG atomically (see :func:`png_bytes`)."""
    write_bytes(path, png_bytes(rgb))
