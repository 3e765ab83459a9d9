"""Session images: RGB PNGs, 8- or 16-bit. The project's own PNGs are read by a small decoder
of the one layout its rig writes (zlib-ng inflate, the up filter undone by a running sum) and
written Huffman-only with zlib-ng; any other PNG is read through OpenCV."""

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
from fingernail.io.errors import DataError, read_file_bytes, unreadable

if TYPE_CHECKING:  # pragma: no cover
    from fingernail.io.session import Session

IMAGE_NAME_DIGITS = 6


def image_name(number: int) -> str:
    """File name of image ``number`` (1-based, capture order): ``000123.png``."""
    if number < 1:
        raise ValueError(f"image numbers start at 1, got {number}")
    return f"{number:0{IMAGE_NAME_DIGITS}d}.png"


def image_number(name: str | os.PathLike[str]) -> int:
    """Inverse of :func:`image_name`: images are numbered from 1, in ASCII digits."""
    stem = Path(name).stem
    if not (stem.isascii() and stem.isdigit() and len(stem) == IMAGE_NAME_DIGITS and int(stem) >= 1):
        raise DataError(name, f"not an image name of the form {'0' * (IMAGE_NAME_DIGITS - 1)}1.png "
                              "(images are numbered from 1)")
    return int(stem)


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"
"""The closing chunk of every PNG: length 0, type, and its (constant) CRC."""
# what some other formats a damaged or mislabelled file may hold begin with, to name them
_OTHER_FORMATS = ((b"\xff\xd8\xff", "a JPEG"), (b"BM", "a BMP"), (b"II*\x00", "a TIFF"), (b"MM\x00*", "a TIFF"),
                  (b"GIF8", "a GIF"))


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an RGB PNG exactly as stored (8- or 16-bit); raise DataError if unreadable.

    The PNGs this project writes (:func:`png_bytes`) are decoded by :func:`decode_own_png`
    (about 25 % faster than OpenCV's reader: 5.1 against 6.9 ms for a 440×592 frame, most of
    it the inflate); any other PNG by OpenCV.

    Raises
    ------
    DataError
        Naming the file, whatever is wrong with it: missing, unreadable, empty, not a PNG,
        damaged (truncated, bad header, data that do not inflate or do not fill the image,
        a size OpenCV refuses), or not a 3-channel image.
    """
    p = Path(path)
    data = read_file_bytes(p, "image file")
    if not data:
        raise DataError(p, "image file is empty")
    if not data.startswith(PNG_SIGNATURE):
        # checked here because OpenCV decodes any format it knows whatever the file's name,
        # and a JPEG's lossy pixels would corrupt the force pixel without an error
        kind = next((name for magic, name in _OTHER_FORMATS if data.startswith(magic)), None)
        raise DataError(p, "image cannot be decoded (" + (f"{kind} file, not a PNG" if kind else
                                                           "not a PNG: no PNG signature") + ")")
    try:
        own = decode_own_png(data)
    except ValueError as exc:
        raise DataError(p, f"image cannot be decoded ({exc})") from None
    if own is not None:
        return own
    try:
        bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    except Exception as exc:  # noqa: BLE001 - whatever OpenCV raises on these bytes, the file is bad
        size = _declared_size(data)
        raise unreadable(p, "image cannot be decoded" + (f"; its header declares {size[0]}×{size[1]} px"
                                                          if size else ""), exc) from None
    if bgr is None:
        raise DataError(p, "image cannot be decoded (corrupt or not a PNG)")
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise DataError(p, f"expected a 3-channel RGB image, got shape {bgr.shape}")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def _declared_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` from a PNG's header, if it has one, for error messages."""
    if len(data) < 24 or data[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", data[16:24])


_THREADS = 2
"""Threads this process may decode images in (see :func:`decode_with`)."""


def decode_with(threads: int) -> None:
    """Decode images in at most ``threads`` threads in this process: a workflow job sets the
    threads its rule declares, so that two jobs side by side never use more cores than
    Snakemake gave them (2 elsewhere: interactive use on this project's 2-core machine)."""
    global _THREADS
    _THREADS = max(1, int(threads))


def decode_threads() -> int:
    """The threads this process decodes images in (:func:`decode_with`)."""
    return _THREADS


def read_images(session: "Session", numbers: Sequence[int], workers: int | None = None) -> list[np.ndarray]:
    """Images ``numbers`` of ``session`` in that order, decoded in ``workers`` threads (default
    :func:`decode_threads`; OpenCV and zlib-ng release the GIL)."""
    workers = decode_threads() if workers is None else max(1, workers)
    if workers == 1:
        return [read_image(session.image_path(int(k))) for k in numbers]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda k: read_image(session.image_path(int(k))), numbers))


class PrefetchedImages(Sequence):
    """Images ``numbers`` of ``session``, decoded in background threads in that order while
    the caller already works on the first: item ``i`` waits only for its own image. A file
    that cannot be read raises its :class:`DataError` when its item is asked for.

    ``threads`` is the caller's whole budget (default :func:`decode_threads`): the caller's own
    thread is one of them, so ``threads − 1`` decode in the background; with one thread each
    image is decoded when it is asked for.

    Use as a context manager (or call :meth:`close`) so that no decoding outlives its use.
    """

    def __init__(self, session: "Session", numbers: Sequence[int], threads: int | None = None) -> None:
        background = (decode_threads() if threads is None else max(1, threads)) - 1
        self._paths = [session.image_path(int(k)) for k in numbers]
        self._pool = ThreadPoolExecutor(max_workers=background, thread_name_prefix="decode") if background else None
        self._futures = [self._pool.submit(read_image, p) for p in self._paths] if self._pool else None

    def __len__(self) -> int:
        return len(self._paths)

    def __getitem__(self, i):  # type: ignore[override]
        if self._futures is None:
            return [read_image(p) for p in self._paths[i]] if isinstance(i, slice) else read_image(self._paths[i])
        if isinstance(i, slice):
            return [f.result() for f in self._futures[i]]
        return self._futures[i].result()

    def close(self) -> None:
        """Stop decoding what has not started (decoded images stay available)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "PrefetchedImages":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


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


def decode_own_png(data: bytes) -> np.ndarray | None:
    """Decode a PNG of the form :func:`png_bytes` writes, or return None for any other PNG.

    That form is an RGB 8- or 16-bit image, not interlaced, one IDAT chunk, the "up" filter
    on every row. Its decoding is one inflate (zlib-ng) and one running sum over the rows.

    Raises
    ------
    ValueError
        The file has that form's header but its data are damaged (bad CRC of the header,
        zero width or height, a stream that does not inflate, the wrong number of bytes, or
        a file cut short inside its closing chunk).
    """
    if len(data) < 57 or data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        return None
    (n_ihdr,) = struct.unpack(">I", data[8:12])
    if n_ihdr != 13:
        return None
    ihdr = data[16:29]
    w, h, depth, colour, comp, filt, interlace = struct.unpack(">IIBBBBB", ihdr)
    if colour != 2 or depth not in (8, 16) or interlace != 0 or comp != 0 or filt != 0:
        return None
    if struct.unpack(">I", data[29:33])[0] != zlib.crc32(ihdr, zlib.crc32(b"IHDR")):
        raise ValueError("the header's CRC is wrong")
    if w == 0 or h == 0:
        # the PNG standard forbids it, and an empty array would pass for an image
        raise ValueError(f"the header declares {w}×{h} px; an image has at least one pixel")
    (n_idat,) = struct.unpack(">I", data[33:37])
    end = 41 + n_idat
    if data[37:41] != b"IDAT" or data[end + 4:end + 12] != _IEND[:8]:
        return None                        # several IDAT chunks or ancillary chunks: not ours
    if data[end + 12:end + 16] != _IEND[8:]:
        # the pixels are all there, but a file cut short anywhere is damaged (OpenCV, which
        # reads the other PNGs, rejects such a file too)
        raise ValueError("the file ends inside its last chunk: truncated")
    try:
        raw = zlib_ng.decompress(data[41:end])
    except zlib_ng.error as exc:
        raise ValueError(f"the image data do not inflate: {exc}") from None
    row = 3 * w * depth // 8
    if len(raw) != h * (row + 1):
        raise ValueError(f"{len(raw)} bytes of image data, {h * (row + 1)} expected for {w}×{h}")
    rows = np.frombuffer(raw, np.uint8).reshape(h, row + 1)
    if not np.all(rows[:, 0] == 2):
        return None                        # other row filters: OpenCV decodes it
    out = rows[:, 1:].copy()
    # undo "up": each row adds the one above, modulo 256 per byte (a loop over rows, each a
    # vector operation: 1 ms for 768 rows, where numpy's cumsum along axis 0 takes ten)
    for i in range(1, h):
        np.add(out[i], out[i - 1], out=out[i])
    if depth == 16:
        return out.view(">u2").astype(np.uint16).reshape(h, w, 3)
    return out.reshape(h, w, 3)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def _check_rgb(rgb: np.ndarray) -> None:
    # any byte order of 16-bit samples is fine (PNG stores them big-endian)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype.kind != "u" or rgb.dtype.itemsize not in (1, 2):
        raise ValueError(f"expected an (h, w, 3) uint8/uint16 image, got {rgb.shape} {rgb.dtype}")


def write_image(path: str | os.PathLike[str], rgb: np.ndarray) -> None:
    """Write an RGB ``uint8``/``uint16`` image as a lossless PNG atomically (see :func:`png_bytes`)."""
    write_bytes(path, png_bytes(rgb))
