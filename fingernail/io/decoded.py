"""A session's images decoded once, for every job that reads them all.

At the default scale a data set's 807 PNGs take ≈ 4 s of CPU to decode, and about 35 jobs per
data set read all of them (every AAM registration, prior method, texture extraction, the
dissertation's registration error of a variant, the fixed crops). The first of those jobs
writes the session's images, uncompressed, into a *copy* directory; the others read it:

- ``images.npy``: ``(n, height, width, 3)`` ``uint8`` or ``uint16``, the RGB frames as stored;
- ``numbers.npy``: ``(n,)`` their image numbers; ``stamps.npy``: ``(n, 2)`` each PNG's size and
  modification time (ns) when it was decoded, so a copy of changed PNGs is never used.

The copy is a cache outside the workflow's graph, not an artefact: no rule lists it, so making
or deleting it never makes another job rerun, and a job that finds no usable copy (or no disk
space for one) decodes the PNGs itself — the same pixels either way. At most
:data:`MAX_COPIES` data sets' copies are kept beside each other (writing one deletes the least
recently used beyond that; a job still reading a deleted copy keeps its open file), and the
workflow deletes them all when a run succeeds. Readers take single images with
``os.preadv`` (no memory map, so a job's resident memory stays what it uses).
"""

from __future__ import annotations

import fcntl
import logging
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fingernail.io.atomic import DIR_MODE
from fingernail.io.errors import DataError
from fingernail.io.images import IMAGE_NAME_DIGITS, PrefetchedImages, image_number, read_images

if TYPE_CHECKING:  # pragma: no cover
    from fingernail.io.session import Session

log = logging.getLogger("fingernail")

IMAGES_FILE = "images.npy"
NUMBERS_FILE = "numbers.npy"
STAMPS_FILE = "stamps.npy"
COPY_NAME = "decoded"
"""The copy's directory name, beside the data set's artefacts: ``results/S01/index_white/decoded``."""
MAX_COPIES = 3
"""Data sets' copies kept at once under one results directory (≈ 0.63 GB each at the default scale)."""
CHUNK_IMAGES = 32
"""Images decoded at a time while writing (bounds the job's memory)."""
DISK_MARGIN_BYTES = 512 * 2 ** 20
"""Free space left on the disk after writing, so that the other jobs' outputs still fit."""
STALE_TMP_S = 3600.0
"""A half-written copy this old was left by a killed job, and is removed."""


class DiskSpaceError(DataError):
    """The disk lacks the space for a decoded copy."""


def decoded_size(session: "Session", n_images: int) -> int:
    """Bytes of ``n_images`` decoded frames of ``session``."""
    w, h = session.image_size
    return n_images * h * w * 3 * (2 if session.bits == 16 else 1)


def session_numbers(session: "Session") -> list[int]:
    """The image numbers of the session's PNGs, ascending."""
    d = session.image_path(1).parent
    names = [p.name for p in d.glob("?" * IMAGE_NAME_DIGITS + ".png")]
    return sorted(image_number(n) for n in names)


def png_stamps(session: "Session", numbers: Sequence[int]) -> np.ndarray:
    """``(n, 2)`` size and modification time (ns) of each PNG; a missing file is (-1, -1)."""
    out = np.full((len(numbers), 2), -1, np.int64)
    for i, k in enumerate(numbers):
        try:
            st = os.stat(session.image_path(int(k)))
        except FileNotFoundError:
            continue
        out[i] = st.st_size, st.st_mtime_ns
    return out


def write_decoded(session: "Session", numbers: Sequence[int], out_dir: str | os.PathLike[str],
                  progress: Callable[[int], object] | None = None) -> Path:
    """Decode images ``numbers`` of ``session`` into the copy directory ``out_dir`` (atomic:
    a temporary directory beside it, then a rename; if another job renamed its copy there
    first, that one is kept).

    Raises
    ------
    DiskSpaceError
        ``out_dir``'s disk lacks the space (the message says how much is needed).
    DataError
        An image is missing or unreadable (its file named), or its size is not the session's.
    """
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_tmp(out)
    need = decoded_size(session, len(numbers))
    free = shutil.disk_usage(out.parent).free
    if free < need + DISK_MARGIN_BYTES:
        raise DiskSpaceError(out, f"decoding the session's {len(numbers)} images needs {need / 2 ** 30:.2f} GiB and "
                        f"{DISK_MARGIN_BYTES / 2 ** 30:.1f} GiB to spare; the disk has {free / 2 ** 30:.2f} GiB free "
                        "(each job decodes the PNGs itself meanwhile; analysis.decode_once: false stops trying)")
    w, h = session.image_size
    dtype = np.uint16 if session.bits == 16 else np.uint8
    stamps = png_stamps(session, numbers)        # before decoding: a PNG rewritten meanwhile is caught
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
        np.save(tmp / STAMPS_FILE, stamps)
        os.chmod(tmp, DIR_MODE)               # mkdtemp's 0700 → the usual permissions
        if out.exists() and not _usable(out, session, numbers):
            shutil.rmtree(out, ignore_errors=True)   # a stale or damaged copy
        try:
            os.replace(tmp, out)
        except OSError:                        # another job's copy got there first: keep it
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _remove_stale_tmp(out: Path) -> None:
    now = time.time()
    for p in out.parent.glob(f".{out.name}.*"):
        try:
            if now - p.stat().st_mtime > STALE_TMP_S:
                shutil.rmtree(p, ignore_errors=True)
        except FileNotFoundError:
            pass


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
            self.stamps = np.load(self.directory / STAMPS_FILE)
            with open(path, "rb") as f:
                version = np.lib.format.read_magic(f)
                header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                          else np.lib.format.read_array_header_2_0)
                shape, fortran, dtype = header(f)
                offset = f.tell()
            self._fd = os.open(path, os.O_RDONLY)     # kept open: the copy may be deleted meanwhile
        except (OSError, ValueError) as exc:
            raise DataError(self.directory, f"is not a decoded-image directory ({exc})") from None
        if fortran or len(shape) != 4 or shape[3] != 3 or shape[0] != stored.size or \
                self.stamps.shape != (stored.size, 2):
            self.close()
            raise DataError(path, f"holds {shape} {'Fortran-order ' if fortran else ''}{dtype} for "
                            f"{stored.size} image numbers; expected (n, height, width, 3)")
        self._frame = shape[1:]
        self._dtype = np.dtype(dtype)
        self._nbytes = int(np.prod(self._frame)) * self._dtype.itemsize
        if os.fstat(self._fd).st_size != offset + shape[0] * self._nbytes:
            self.close()
            raise DataError(path, "is truncated: its size does not match its header")
        self._offset = offset
        self._position = {int(k): i for i, k in enumerate(stored)}
        self._order = self._positions(stored if numbers is None else numbers)

    @property
    def numbers(self) -> np.ndarray:
        """The image numbers of the items, in order."""
        inverse = {i: k for k, i in self._position.items()}
        return np.array([inverse[int(i)] for i in self._order], np.int64)

    @property
    def frame(self) -> tuple[tuple[int, int, int], np.dtype]:
        """``((height, width, 3), dtype)`` of every image."""
        return tuple(self._frame), self._dtype

    def has(self, numbers: Sequence[int]) -> bool:
        return all(int(k) in self._position for k in numbers)

    def _positions(self, numbers: Sequence[int]) -> np.ndarray:
        missing = [int(k) for k in numbers if int(k) not in self._position]
        if missing:
            shown = ", ".join(str(k) for k in missing[:10]) + (" …" if len(missing) > 10 else "")
            self.close()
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


def _usable(copy: Path, session: "Session", numbers: Sequence[int]) -> bool:
    """Whether ``copy`` holds ``numbers`` decoded from the PNGs as they are now."""
    try:
        with DecodedImages(copy) as d:
            if not d.has(numbers):
                return False
            w, h = session.image_size
            if d.frame != ((h, w, 3), np.dtype(np.uint16 if session.bits == 16 else np.uint8)):
                return False
            rows = np.array([d._position[int(k)] for k in numbers], np.int64)
            return bool(np.array_equal(d.stamps[rows], png_stamps(session, numbers)))
    except DataError:
        return False


def open_copy(session: "Session", numbers: Sequence[int], copy_dir: str | os.PathLike[str]
              ) -> DecodedImages | None:
    """Images ``numbers`` of ``session`` from its copy ``copy_dir``, written first if there is
    no usable one (the session's every PNG); None when it cannot be written (too little disk
    space, logged), so that the caller decodes the PNGs itself. A PNG that cannot be read
    raises its DataError, as decoding it directly would."""
    copy = Path(copy_dir)
    copy.parent.mkdir(parents=True, exist_ok=True)
    # one writer per copy: a job that finds another writing waits for its copy instead of
    # decoding the same PNGs beside it (where the file system has no locks, both write; the
    # second rename fails and its copy is dropped)
    with open(copy.parent / f".{COPY_NAME}-lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _usable(copy, session, numbers):
            try:
                t0 = time.perf_counter()
                every = session_numbers(session)
                write_decoded(session, every, copy)
                log.info("%s: %d images decoded into %s in %.1f s (for the jobs that read them all)",
                         session.id, len(every), copy, time.perf_counter() - t0)
            except DiskSpaceError as exc:
                log.warning("%s; decoding the PNGs in this job instead", exc)
                return None
            _evict(copy)
            if not _usable(copy, session, numbers):   # e.g. a PNG changed while it was decoded
                log.warning("%s does not match the session's PNGs; decoding them in this job instead", copy)
                return None
    os.utime(copy)                                # recently used: evicted last
    return DecodedImages(copy, numbers)


def _evict(keep: Path) -> None:
    """Delete the least recently used copies under ``keep``'s results directory beyond :data:`MAX_COPIES`."""
    root = keep.parents[2] if len(keep.parents) > 2 else keep.parent
    copies = []
    for p in root.glob(f"*/*/{COPY_NAME}"):
        try:
            copies.append((p.stat().st_mtime, p))
        except FileNotFoundError:
            pass
    others = sorted((c for c in copies if c[1].resolve() != keep.resolve()), reverse=True)
    for _, p in others[MAX_COPIES - 1:]:
        shutil.rmtree(p, ignore_errors=True)


def copy_dir_of(config: Mapping[str, Any], wildcards: Mapping[str, str]) -> str | None:
    """The decoded copy of a rule's data set, ``<results_dir>/<subject>/<finger>_<led>/decoded``,
    or None when ``analysis.decode_once`` is off. Rule scripts take it from the configuration,
    not from a rule parameter, so that switching it never makes a job rerun."""
    if not config.get("analysis", {}).get("decode_once", True):
        return None
    return f"{config.get('results_dir', 'results')}/{wildcards['subject']}/{wildcards['finger']}_{wildcards['led']}/{COPY_NAME}"


def remove_copies(results_dir: str | os.PathLike[str]) -> int:
    """Delete every data set's copy under ``results_dir`` (when a run has succeeded); their number."""
    n = 0
    for p in Path(results_dir).glob(f"*/*/{COPY_NAME}"):
        shutil.rmtree(p, ignore_errors=True)
        n += 1
    for p in Path(results_dir).glob(f"*/*/.{COPY_NAME}.*"):
        shutil.rmtree(p, ignore_errors=True)
    for p in Path(results_dir).glob(f"*/*/.{COPY_NAME}-lock"):
        p.unlink(missing_ok=True)
    return n


def image_reader(session: "Session", copy_dir: str | os.PathLike[str] | None = None
                 ) -> Callable[[Sequence[int]], list[np.ndarray]]:
    """``read(numbers) -> images`` of ``session``: from its decoded copy ``copy_dir`` (made if
    missing, :func:`open_copy`) when given, else (or without disk space for it) from the PNGs
    — the same pixels either way."""
    if copy_dir:
        every = session_numbers(session)
        copy = open_copy(session, every, copy_dir)
        if copy is not None:
            return copy.read
    return lambda numbers: read_images(session, numbers)


def image_sequence(session: "Session", numbers: Sequence[int], copy_dir: str | os.PathLike[str] | None = None
                   ) -> DecodedImages | PrefetchedImages:
    """Images ``numbers`` of ``session`` as a sequence (a context manager): from its decoded
    copy ``copy_dir`` (made if missing) when given, else decoded from the PNGs in background
    threads."""
    if copy_dir:
        copy = open_copy(session, numbers, copy_dir)
        if copy is not None:
            return copy
    return PrefetchedImages(session, numbers)
