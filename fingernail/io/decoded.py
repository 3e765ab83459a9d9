"""A session's images decoded once, for every rule that reads them all.

At the default scale a data set's 807 PNGs take ≈ 4 s of CPU to decode, and about 35 jobs per
data set read all of them (every AAM registration, prior method, texture extraction and
the dissertation's registration error of a variant). The rule ``decode_images`` writes them
once, uncompressed, as a directory of two NumPy files:

- ``images.npy``: ``(n, height, width, 3)`` ``uint8`` or ``uint16``, the RGB frames as stored;
- ``numbers.npy``: ``(n,)`` the image numbers, in the order of ``images.npy``.

Readers take single images with ``os.preadv`` (no memory map: a job's resident memory stays
what it uses; the operating system's page cache holds the file between jobs). The files are
≈ 0.63 GB per data set at the default scale; the workflow keeps them only until their last
reader has run.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fingernail.io.errors import DataError
from fingernail.io.images import PrefetchedImages, read_images

if TYPE_CHECKING:  # pragma: no cover
    from fingernail.io.session import Session

IMAGES_FILE = "images.npy"
NUMBERS_FILE = "numbers.npy"
CHUNK_IMAGES = 32
"""Images decoded at a time while writing (bounds the job's memory)."""
DISK_MARGIN_BYTES = 512 * 2 ** 20
"""Free space left on the disk after writing, so that the other jobs' outputs still fit."""


def decoded_size(session: "Session", n_images: int) -> int:
    """Bytes of ``n_images`` decoded frames of ``session``."""
    w, h = session.image_size
    return n_images * h * w * 3 * (2 if session.bits == 16 else 1)


def write_decoded(session: "Session", numbers: Sequence[int], out_dir: str | os.PathLike[str],
                  progress: Callable[[int], object] | None = None) -> Path:
    """Decode images ``numbers`` of ``session`` into the directory ``out_dir`` (atomic).

    Raises
    ------
    DataError
        ``out_dir``'s disk lacks the space (the message says how much is needed), an image
        is missing or unreadable (its file named), or an image's size is not the session's.
    """
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    need = decoded_size(session, len(numbers))
    free = shutil.disk_usage(out.parent).free
    if free < need + DISK_MARGIN_BYTES:
        raise DataError(out, f"decoding the session's {len(numbers)} images needs {need / 2 ** 30:.2f} GiB and "
                        f"{DISK_MARGIN_BYTES / 2 ** 30:.1f} GiB to spare; the disk has {free / 2 ** 30:.2f} GiB free "
                        "(free some space, or set analysis.decode_once: false to decode the PNGs in every job)")
    w, h = session.image_size
    dtype = np.uint16 if session.bits == 16 else np.uint8
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        # written image by image (a memory map would count the whole file in the job's memory)
        header = {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)), "fortran_order": False,
                  "shape": (len(numbers), h, w, 3)}
        with open(tmp / IMAGES_FILE, "wb") as f:
            np.lib.format.write_array_header_1_0(f, header)
            for c in range(0, len(numbers), CHUNK_IMAGES):   # decoded in threads, a chunk in memory
                chunk = numbers[c:c + CHUNK_IMAGES]
                for k, img in zip(chunk, read_images(session, chunk)):
                    if img.shape != (h, w, 3) or img.dtype != dtype:
                        raise DataError(session.image_path(int(k)), f"is {img.shape} {img.dtype}; the session's "
                                        f"images are {(h, w, 3)} {np.dtype(dtype)}")
                    f.write(np.ascontiguousarray(img).data)
                if progress is not None:
                    progress(len(chunk))
        np.save(tmp / NUMBERS_FILE, np.asarray(numbers, np.int64))
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)          # mkdtemp's 0700 → the usual permissions
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


class DecodedImages(Sequence):
    """The images of a :func:`write_decoded` directory, read one at a time.

    Item ``i`` is the ``i``-th of ``numbers`` (default: every image, in the file's order);
    :meth:`read` takes any image numbers. Each image is a new, writable array.

    Raises DataError naming the directory when it is incomplete or damaged, or lacks a
    number asked for.
    """

    def __init__(self, directory: str | os.PathLike[str], numbers: Sequence[int] | None = None) -> None:
        self._fd = -1
        self.directory = Path(directory)
        path = self.directory / IMAGES_FILE
        try:
            stored = np.load(self.directory / NUMBERS_FILE)
            with open(path, "rb") as f:
                version = np.lib.format.read_magic(f)
                header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                          else np.lib.format.read_array_header_2_0)
                shape, fortran, dtype = header(f)
                offset = f.tell()
        except (OSError, ValueError) as exc:
            raise DataError(self.directory, f"is not a decoded-image directory ({exc})") from None
        if fortran or len(shape) != 4 or shape[3] != 3 or shape[0] != stored.size:
            raise DataError(path, f"holds {shape} {'Fortran-order ' if fortran else ''}{dtype} for "
                            f"{stored.size} image numbers; expected (n, height, width, 3)")
        self._frame = shape[1:]
        self._dtype = np.dtype(dtype)
        self._nbytes = int(np.prod(self._frame)) * self._dtype.itemsize
        if os.path.getsize(path) != offset + shape[0] * self._nbytes:
            raise DataError(path, "is truncated: its size does not match its header")
        self._offset = offset
        self._position = {int(k): i for i, k in enumerate(stored)}
        self._fd = os.open(path, os.O_RDONLY)
        self._order = self._positions(stored if numbers is None else numbers)

    @property
    def numbers(self) -> np.ndarray:
        """The image numbers of the items, in order."""
        inverse = {i: k for k, i in self._position.items()}
        return np.array([inverse[int(i)] for i in self._order], np.int64)

    def _positions(self, numbers: Sequence[int]) -> np.ndarray:
        missing = [int(k) for k in numbers if int(k) not in self._position]
        if missing:
            shown = ", ".join(str(k) for k in missing[:10]) + (" …" if len(missing) > 10 else "")
            raise DataError(self.directory, f"lacks {len(missing)} image(s) asked for: {shown}")
        return np.array([self._position[int(k)] for k in numbers], np.int64)

    def _load(self, position: int) -> np.ndarray:
        out = np.empty(self._frame, self._dtype)
        got = os.preadv(self._fd, [memoryview(out).cast("B")], self._offset + int(position) * self._nbytes)
        if got != self._nbytes:
            raise DataError(self.directory / IMAGES_FILE, f"image {position} is truncated")
        return out

    def __len__(self) -> int:
        return len(self._order)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self._load(p) for p in self._order[i]]
        return self._load(self._order[i])

    def read(self, numbers: Sequence[int]) -> list[np.ndarray]:
        """Images ``numbers``, in that order."""
        return [self._load(p) for p in self._positions(numbers)]

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> "DecodedImages":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()


def image_reader(session: "Session", decoded_dir: str | os.PathLike[str] | None = None
                 ) -> Callable[[Sequence[int]], list[np.ndarray]]:
    """``read(numbers) -> images`` of ``session``: from its decoded directory when given, else
    from the PNGs (the same pixels either way)."""
    if decoded_dir:
        return DecodedImages(decoded_dir).read
    return lambda numbers: read_images(session, numbers)


def image_sequence(session: "Session", numbers: Sequence[int], decoded_dir: str | os.PathLike[str] | None = None
                   ) -> DecodedImages | PrefetchedImages:
    """Images ``numbers`` of ``session`` as a sequence (a context manager): read from the
    decoded directory when given, else decoded from the PNGs in background threads."""
    if decoded_dir:
        return DecodedImages(decoded_dir, numbers)
    return PrefetchedImages(session, numbers)
