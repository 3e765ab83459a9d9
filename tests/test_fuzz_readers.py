"""Fuzzing the readers of raw files: whatever bytes a recorded session holds, a reader either
returns a valid result or raises the one-line :class:`DataError` naming the file, never any
other exception (which the workflow would show as a traceback).

Per reader: random bytes, the valid file truncated at every length (or at many lengths for
the Parquet files), empty files, and valid headers with broken bodies (PNG: bytes flipped
inside a chunk with its CRC recomputed so the damage reaches the decoder, other header
fields, other chunks; text formats: broken numbers, missing or extra columns, wrong types,
non-UTF-8 bytes, NaN/inf where no such value is allowed).
"""

from __future__ import annotations

import contextlib
import json
import re
import struct
import sys
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fingernail.io import (
    LOG_COLUMNS,
    Annotation,
    DataError,
    Session,
    read_annotation,
    read_image,
    read_session,
    read_truth,
    write_annotation,
    write_session,
    write_trajectory_log,
    write_truth,
)
from fingernail.io.forces import read_forces
from fingernail.io.images import PNG_SIGNATURE, decode_own_png, png_bytes
from fingernail.io.logs import EVENTS, META_RANGES, read_trajectory_log
from fingernail.io.session import _REQUIRED, check_session

T = TypeVar("T")

# deadline=None: the first examples pay for imports and OpenCV's start-up, and the machine
# is shared; the example counts keep the whole file near 30 s on one core
FUZZ = settings(max_examples=60, deadline=None)
FEW = settings(max_examples=30, deadline=None)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """One directory per module: hypothesis runs many examples per test, each overwriting its file."""
    return tmp_path_factory.mktemp("fuzz")


def reads_or_names(read: Callable[[Path], T], path: Path, named: Path | None = None) -> T | None:
    """``read(path)``, or None if it raised a one-line DataError naming ``named`` (default ``path``).

    Any other exception propagates and fails the test: that is the property under test.
    """
    try:
        return read(path)
    except DataError as exc:
        message = str(exc)
        assert str(named or path) in message, message
        assert len(message.splitlines()) == 1, message
        return None


def _write(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


# --------------------------------------------------------------------------------- images

W, H = 16, 12                     # small: truncating at every length stays cheap


def _png_sources() -> dict[str, tuple[bytes, np.ndarray]]:
    rng = np.random.default_rng(7)
    out = {}
    for bits, dtype in ((8, np.uint8), (16, np.uint16)):
        img = rng.integers(0, 2 ** bits, (H, W, 3)).astype(dtype)
        out[f"own {bits}-bit"] = (png_bytes(img), img)
        _, enc = cv2.imencode(".png", np.ascontiguousarray(img[:, :, ::-1]))   # other filters: OpenCV's path
        out[f"OpenCV {bits}-bit"] = (enc.tobytes(), img)
    return out


PNGS = _png_sources()


def chunk(kind: bytes, data: bytes) -> bytes:
    """A PNG chunk with its CRC, so that damage inside it reaches the decoder."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def chunks_of(png: bytes) -> list[tuple[bytes, bytes]]:
    """``(type, data)`` of each chunk of a well-formed PNG."""
    out, i = [], len(PNG_SIGNATURE)
    while i < len(png):
        (n,) = struct.unpack(">I", png[i:i + 4])
        out.append((png[i + 4:i + 8], png[i + 8:i + 8 + n]))
        i += 12 + n
    return out


def assemble(chunks: list[tuple[bytes, bytes]]) -> bytes:
    return PNG_SIGNATURE + b"".join(chunk(k, d) for k, d in chunks)


def valid_image(img: np.ndarray | None) -> None:
    """A result of :func:`read_image` is an RGB image of at least one pixel."""
    if img is not None:
        assert isinstance(img, np.ndarray) and img.ndim == 3 and img.shape[2] == 3, getattr(img, "shape", img)
        assert img.shape[0] >= 1 and img.shape[1] >= 1 and img.dtype in (np.uint8, np.uint16)


def test_the_sources_take_both_decoders_and_read_back_exactly(workdir):
    for name, (data, img) in PNGS.items():
        assert (decode_own_png(data) is None) == name.startswith("OpenCV")
        back = read_image(_write(workdir / "src" / "000001.png", data))
        assert back.dtype == img.dtype and np.array_equal(back, img)


@pytest.mark.parametrize("source", list(PNGS))
def test_every_truncation_of_a_png_is_named(workdir, source):
    data, _ = PNGS[source]
    path = workdir / "trunc" / "000002.png"
    for n in range(len(data)):                         # 0 (an empty file) … all but the last byte
        assert reads_or_names(read_image, _write(path, data[:n])) is None, n


@FUZZ
@given(st.binary(max_size=2048))
@example(b"")
@example(PNG_SIGNATURE)
@example(b"\xff\xd8\xff\xe0\x00\x10JFIF\x00")         # the start of a JPEG
def test_random_bytes_as_a_png(workdir, data):
    valid_image(reads_or_names(read_image, _write(workdir / "random" / "000003.png", data)))


@FUZZ
@given(st.sampled_from(list(PNGS)), st.binary(max_size=1024))
def test_a_valid_header_then_random_bytes(workdir, source, tail):
    data, _ = PNGS[source]
    valid_image(reads_or_names(read_image, _write(workdir / "tail" / "000004.png", data[:33] + tail)))


@FUZZ
@given(st.sampled_from(list(PNGS)), st.data(), st.integers(1, 255), st.booleans())
def test_bytes_flipped_inside_a_chunk(workdir, source, draw, mask, fix_crc):
    data, _ = PNGS[source]
    chunks = chunks_of(data)
    i = draw.draw(st.sampled_from([k for k, (_, d) in enumerate(chunks) if d]), label="chunk")
    kind, body = chunks[i]
    at = draw.draw(st.integers(0, len(body) - 1), label="byte")
    damaged = bytearray(body)
    damaged[at] ^= mask
    chunks[i] = (kind, bytes(damaged))
    png = assemble(chunks)
    if not fix_crc:                                    # the stored CRC of the undamaged chunk
        png = bytearray(png)
        start = len(PNG_SIGNATURE) + sum(12 + len(d) for _, d in chunks[:i])
        png[start + 8 + len(body):start + 12 + len(body)] = struct.pack(">I", zlib.crc32(body, zlib.crc32(kind)))
        png = bytes(png)
    valid_image(reads_or_names(read_image, _write(workdir / "flip" / "000005.png", png)))


dims = st.one_of(st.integers(0, 40), st.integers(0, 5000))


@FUZZ
@given(st.sampled_from(list(PNGS)), dims, dims, st.sampled_from([1, 2, 4, 8, 16, 0, 3, 255]),
       st.sampled_from([0, 2, 3, 4, 6, 1, 7]), st.integers(0, 1), st.integers(0, 1), st.integers(0, 2))
@example("own 8-bit", W, H, 16, 2, 0, 0, 0)           # the 8-bit data declared 16-bit
@example("own 16-bit", W, H, 8, 2, 0, 0, 0)
@example("own 8-bit", 0, H, 8, 2, 0, 0, 0)             # zero width
@example("own 8-bit", W, H, 16, 0, 0, 0, 0)            # a 16-bit grey header
@example("OpenCV 8-bit", 60000, 60000, 8, 2, 0, 0, 0)  # more pixels than OpenCV reads
@example("OpenCV 8-bit", 2 ** 31 - 1, 2 ** 31 - 1, 16, 2, 0, 0, 0)
def test_header_fields_that_do_not_fit_the_data(workdir, source, w, h, depth, colour, comp, filt, interlace):
    data, _ = PNGS[source]
    chunks = chunks_of(data)
    chunks[0] = (b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, comp, filt, interlace))
    valid_image(reads_or_names(read_image, _write(workdir / "header" / "000006.png", assemble(chunks))))


@FUZZ
@given(st.sampled_from(list(PNGS)), st.binary(max_size=1200), st.integers(0, 9), st.booleans())
def test_a_valid_header_with_a_body_that_inflates_to_anything(workdir, source, raw, level, exact):
    """The stream inflates, so the damage is in what it holds: its length and row filters."""
    data, img = PNGS[source]
    chunks = [c for c in chunks_of(data) if c[0] != b"IDAT"]
    if exact:                                          # as many bytes as the image needs, any filters
        need = H * (1 + W * 3 * img.dtype.itemsize)
        raw = (raw * (need // max(len(raw), 1) + 1))[:need] if raw else bytes(need)
    chunks.insert(1, (b"IDAT", zlib.compress(raw, level)))
    valid_image(reads_or_names(read_image, _write(workdir / "body" / "000007.png", assemble(chunks))))


@FUZZ
@given(st.sampled_from(list(PNGS)), st.data())
def test_chunks_dropped_repeated_reordered_or_added(workdir, source, draw):
    data, _ = PNGS[source]
    chunks = chunks_of(data)
    op = draw.draw(st.sampled_from(["drop", "repeat", "swap", "add"]), label="op")
    i = draw.draw(st.integers(0, len(chunks) - 1), label="at")
    if op == "drop":
        del chunks[i]
    elif op == "repeat":
        chunks.insert(i, chunks[i])
    elif op == "swap":
        j = draw.draw(st.integers(0, len(chunks) - 1), label="with")
        chunks[i], chunks[j] = chunks[j], chunks[i]
    else:
        kind = draw.draw(st.sampled_from([b"tEXt", b"PLTE", b"IDAT", b"IHDR", b"IEND", b"gAMA", b"zzzz"]), label="kind")
        chunks.insert(i, (kind, draw.draw(st.binary(max_size=64), label="data")))
    valid_image(reads_or_names(read_image, _write(workdir / "chunks" / "000008.png", assemble(chunks))))


# ----------------------------------------------------------------------------------- logs

N_ROWS = 5
META = {"trajectory": 2, "region": 5, "visit": 1, "session": "S01/index_white"}


def _log_bytes(tmp: Path) -> bytes:
    rng = np.random.default_rng(3)
    cols = {c: rng.normal(0, 1, N_ROWS) for c in LOG_COLUMNS}
    cols["t_s"] = 0.25 + np.arange(N_ROWS) / 1000
    cols["capture"] = np.array([0, 0, 3, 0, 0])
    cols["event"] = np.array([0, 1, 0, 4, 5])
    write_trajectory_log(tmp / "traj_02.txt", META, cols)
    return (tmp / "traj_02.txt").read_bytes()


@pytest.fixture(scope="module")
def log_file(workdir) -> tuple[bytes, pa.Table]:
    """A valid log of :data:`N_ROWS` rows and its table."""
    data = _log_bytes(workdir)
    return data, read_trajectory_log(workdir / "traj_02.txt")


def valid_log(table: pa.Table | None) -> None:
    """What :func:`read_trajectory_log` promises of every table it returns."""
    if table is None:
        return
    assert table.column_names == [*LOG_COLUMNS, "trajectory", "region", "visit"]
    assert table.num_rows >= 1
    for name in LOG_COLUMNS:
        v = table.column(name).to_numpy()
        if name in ("capture", "event"):
            assert v.dtype == np.int32
        else:
            assert v.dtype == np.float64 and np.isfinite(v).all(), name
    assert (np.diff(table.column("t_s").to_numpy()) > 0).all()
    assert set(table.column("event").to_numpy().tolist()) <= set(EVENTS)
    assert (table.column("capture").to_numpy() >= 0).all()
    for key, (lo, hi) in META_RANGES.items():
        assert lo <= table.column(key)[0].as_py() <= hi


def _lines(data: bytes) -> tuple[list[bytes], int]:
    """The log's lines (without newlines) and the index of its first data row."""
    lines = data.split(b"\n")[:-1]
    return lines, next(i for i, line in enumerate(lines) if not line.startswith(b"#")) + 1


def _join(lines: list[bytes]) -> bytes:
    return b"\n".join(lines) + b"\n"


def test_every_truncation_of_a_log_is_named_or_a_shorter_log(workdir, log_file):
    data, full = log_file
    path = workdir / "logs" / "traj_02.txt"
    for n in range(len(data)):
        table = reads_or_names(read_trajectory_log, _write(path, data[:n]))
        valid_log(table)
        if table is not None:                          # cut right after a row: the rows before it
            assert data[:n].endswith(b"\n") and table.equals(full.slice(0, table.num_rows)), n


@FUZZ
@given(st.one_of(st.binary(max_size=1500),
                 st.text(st.sampled_from("0123456789.-+eE\t\n #:naif"), max_size=400).map(str.encode)))
@example(b"")
@example(b"\n")
def test_random_bytes_as_a_log(workdir, data):
    valid_log(reads_or_names(read_trajectory_log, _write(workdir / "logs" / "traj_03.txt", data)))


@FUZZ
@given(st.one_of(st.binary(max_size=600),
                 st.text(st.sampled_from("0123456789.-+eE\t\n naif"), max_size=400).map(str.encode)))
def test_a_valid_header_then_random_rows(workdir, log_file, body):
    lines, first = _lines(log_file[0])
    data = _join(lines[:first]) + body
    valid_log(reads_or_names(read_trajectory_log, _write(workdir / "logs" / "traj_04.txt", data)))


# values a damaged or hand-edited field may hold: broken numbers, NaN/inf, other types
FIELD_TOKENS = st.one_of(
    st.sampled_from(["", "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e400", "-1e400", "1e-400", "abc",
                     "1.0.0", "1,5", "1_0", "0x1F", "+1", " 1", "1 ", "--1", "1e", ".", "-", "9" * 40, "2147483648",
                     "-1", "7", "3.5", "true", "null", "\u0661", "\uff11", "1\x00"]),
    st.integers().map(str),
    st.floats().map(repr),
    st.text(max_size=8),
)


@FUZZ
@given(st.integers(0, N_ROWS - 1), st.integers(0, len(LOG_COLUMNS) - 1), FIELD_TOKENS)
@example(1, 0, "nan")                                  # in time, in force, in an int column
@example(2, 14, "inf")
@example(3, len(LOG_COLUMNS) - 1, "9")
@example(3, len(LOG_COLUMNS) - 2, "-3")
def test_a_damaged_field(workdir, log_file, row, col, token):
    lines, first = _lines(log_file[0])
    fields = lines[first + row].split(b"\t")
    fields[col] = token.encode("utf-8", "surrogatepass")
    lines[first + row] = b"\t".join(fields)
    valid_log(reads_or_names(read_trajectory_log, _write(workdir / "logs" / "traj_05.txt", _join(lines))))


@FUZZ
@given(st.sampled_from(["drop field", "add field", "drop line", "repeat line", "blank line", "swap lines",
                        "insert bytes", "crlf", "drop column", "rename column", "meta value", "drop meta"]),
       st.data())
def test_damaged_structure(workdir, log_file, op, draw):
    lines, first = _lines(log_file[0])
    row = draw.draw(st.integers(first, len(lines) - 1), label="row")
    if op == "drop field":
        lines[row] = b"\t".join(lines[row].split(b"\t")[:-1])
    elif op == "add field":
        lines[row] += b"\t" + draw.draw(FIELD_TOKENS, label="field").encode("utf-8", "surrogatepass")
    elif op == "drop line":
        del lines[draw.draw(st.integers(0, len(lines) - 1), label="line")]
    elif op == "repeat line":
        lines.insert(row, lines[row])
    elif op == "blank line":
        lines.insert(row, b"")
    elif op == "swap lines":
        other = draw.draw(st.integers(first, len(lines) - 1), label="other")
        lines[row], lines[other] = lines[other], lines[row]
    elif op == "insert bytes":                         # non-UTF-8 or control bytes anywhere
        line = draw.draw(st.integers(0, len(lines) - 1), label="line")
        at = draw.draw(st.integers(0, len(lines[line])), label="at")
        junk = draw.draw(st.sampled_from([b"\xff", b"\xc3", b"\x80\x80", b"\x00", b"\r", b"\x0b", b"\x1c", "é".encode()]))
        lines[line] = lines[line][:at] + junk + lines[line][at:]
    elif op == "crlf":
        lines = [line + b"\r" for line in lines]
    elif op == "drop column":                          # from the header and every row
        col = draw.draw(st.integers(0, len(LOG_COLUMNS) - 1), label="column")
        lines[first - 1:] = [b"\t".join(f for k, f in enumerate(line.split(b"\t")) if k != col)
                             for line in lines[first - 1:]]
    elif op == "rename column":
        col = draw.draw(st.sampled_from(LOG_COLUMNS), label="column")
        lines[first - 1] = lines[first - 1].replace(col.encode(), draw.draw(st.sampled_from([b"", b"x", b"t_s"])), 1)
    else:
        meta = draw.draw(st.sampled_from([i for i, line in enumerate(lines[:first - 1])
                                          if line.split(b":")[0][2:] in (b"trajectory", b"region", b"visit")]))
        if op == "drop meta":
            del lines[meta]
        else:
            value = draw.draw(st.one_of(st.integers(-5, 40).map(str), st.sampled_from(["", "x", "1.5", "9" * 5000, "\u0663"]),
                                        st.text(max_size=6)), label="value")
            lines[meta] = lines[meta].split(b":")[0] + b": " + value.encode("utf-8", "surrogatepass")
    valid_log(reads_or_names(read_trajectory_log, _write(workdir / "logs" / "traj_06.txt", _join(lines))))


# ------------------------------------------------------------------------- session.json

GOOD_SESSION = Session(subject="S01", finger="index", led="white", grid="cartesian",
                       region_order="123456789" * 3, n_images=27, bits=8,
                       camera={"frame_width": 32, "frame_height": 24, "aoi": [0, 0, 32, 24]},
                       rig={"gains": "nominal", "k": 1.5}, software_version="test",
                       start_time="2014-01-01T00:00:00", faults=[{"kind": "slip", "trajectory": 3, "t_s": 1.25}],
                       simulated=False)


@pytest.fixture(scope="module")
def session_file(workdir) -> Path:
    d = workdir / "raw" / "S01" / "index_white"
    write_session(d, GOOD_SESSION)
    return d / "session.json"


def valid_session(s: Session | None) -> None:
    """What :func:`read_session` promises of every session it returns."""
    if s is None:
        return
    assert isinstance(s, Session)
    for key, typ in _REQUIRED.items():
        value = getattr(s, key)
        assert isinstance(value, typ) and not (typ is int and isinstance(value, bool)), key
    check_session(s)                                   # raises DataError if a value is invalid
    w, h = s.image_size
    assert w >= 1 and h >= 1


JSON_LEAVES = st.one_of(st.none(), st.booleans(), st.integers(), st.integers(-10 ** 30, 10 ** 30),
                        st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
JSON_VALUES = st.recursive(JSON_LEAVES, lambda kids: st.lists(kids, max_size=4)
                           | st.dictionaries(st.text(max_size=6), kids, max_size=4), max_leaves=8)


def _session_text(d: dict[str, Any]) -> bytes:
    return json.dumps(d, indent=2).encode("utf-8", "surrogatepass")   # NaN/Infinity as Python writes them


def test_every_truncation_of_session_json_is_named(session_file):
    data = session_file.read_bytes()
    try:
        for n in range(len(data)):
            s = reads_or_names(read_session, _write(session_file, data[:n]))
            valid_session(s)
            assert s is None or (s == GOOD_SESSION and data[n:].strip() == b""), n   # only the newline cut
    finally:
        session_file.write_bytes(data)


@FUZZ
@given(st.binary(max_size=1500))
@example(b"")
@example(b"\xef\xbb\xbf{}")                           # a byte-order mark
@example('{"subject": "S01"}'.encode("utf-16"))
def test_random_bytes_as_session_json(session_file, data):
    good = session_file.read_bytes()
    try:
        valid_session(reads_or_names(read_session, _write(session_file, data)))
    finally:
        session_file.write_bytes(good)


# keys whose values a damaged file may change; ("camera", "aoi", 2) is the AOI's width
SESSION_KEYS = [(k,) for k in _REQUIRED] + [("camera", "aoi"), ("camera", "aoi", 0), ("camera", "aoi", 2),
                                             ("camera", "aoi", 3), ("colour",)]
# values that are right for some key, so that a damaged file is sometimes a valid one
PLAUSIBLE = st.sampled_from(["S01", "thumb", "green", "cylindrical", "987654321" * 3, 0, 1, 16, 27, 999999,
                             1000000, -1, True, 24, 32, [0, 0, 32, 24], {}, [], "", float("nan"), float("inf")])


@FUZZ
@given(st.sampled_from(SESSION_KEYS), st.one_of(PLAUSIBLE, JSON_VALUES), st.booleans())
@example(("n_images",), 10 ** 5000, False)               # a number of 5001 digits
@example(("n_images",), 10 ** 15, False)
@example(("camera", "aoi", 2), True, False)
@example(("camera", "aoi", 2), -32, False)
@example(("bits",), float("nan"), False)
def test_a_session_key_with_any_value_or_none(session_file, key, value, drop):
    good = session_file.read_bytes()
    d = json.loads(good)
    *parents, last = key
    target = d
    for k in parents:
        target = target[k]
    if drop and not isinstance(last, int):
        target.pop(last, None)
    else:
        target[last] = value
    with unlimited_int_digits():
        text = _session_text(d)
    try:
        valid_session(reads_or_names(read_session, _write(session_file, text)))
    finally:
        session_file.write_bytes(good)


@contextlib.contextmanager
def unlimited_int_digits() -> Iterator[None]:
    """Lift Python's limit on int-to-text digits while a test writes a huge JSON integer
    (the reader then meets the limit, as it would with such a file)."""
    old = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    try:
        yield
    finally:
        sys.set_int_max_str_digits(old)


NUMBER_LITERALS = st.sampled_from(["NaN", "Infinity", "-Infinity", "1e400", "9" * 5000, "-0", "1.0", "01", "0x10",
                                   "1_000", "+1", "27.0", "2.7e1", "true", "\"27\"", "[27]"])


@FUZZ
@given(st.sampled_from(["number", "bytes", "repeat key", "deep", "cut"]), st.data())
def test_session_json_text_damage(session_file, op, draw):
    good = session_file.read_bytes()
    text = good
    if op == "number":                                 # one literal replaced by another
        spans = [(m.start(), m.end()) for m in re.finditer(rb"-?\d+(\.\d+)?", good)]
        a, b = draw.draw(st.sampled_from(spans), label="number")
        text = good[:a] + draw.draw(NUMBER_LITERALS, label="literal").encode() + good[b:]
    elif op == "bytes":                                # non-UTF-8 or control bytes anywhere
        at = draw.draw(st.integers(0, len(good)), label="at")
        junk = draw.draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80", b"\x00", b"\n", b"\x0b"]))
        text = good[:at] + junk + good[at:]
    elif op == "repeat key":
        text = good.replace(b'"bits": 8', b'"bits": 8, "bits": 16', 1)
    elif op == "deep":                                 # nesting deeper than the parser's recursion
        depth = draw.draw(st.sampled_from([10, 1000, 100_000]), label="depth")
        text = good.replace(b'"rig": {', b'"rig": {"x": ' + b"[" * depth + b"]" * depth + b", ", 1)
    else:
        a = draw.draw(st.integers(0, len(good)), label="from")
        text = good[:a] + good[draw.draw(st.integers(a, len(good)), label="to"):]
    try:
        valid_session(reads_or_names(read_session, _write(session_file, text)))
    finally:
        session_file.write_bytes(good)


# --------------------------------------------------------------------------- annotations

GOOD_ANNOTATION = {"image": "000001.png", "finger": [[2, 23], [2, 5], [16, 1], [30, 5], [30, 23]],
                   "nail": [[10, 8], [22, 8.5], [22, 16], [10, 16]], "annotator": "test"}


@pytest.fixture(scope="module")
def annotation_file(workdir) -> Path:
    p = workdir / "annotations" / "000001.json"
    p.parent.mkdir(parents=True)
    a = GOOD_ANNOTATION
    write_annotation(p, Annotation(a["image"], np.array(a["finger"], float), np.array(a["nail"], float), a["annotator"]))
    return p


def valid_annotation(a: Annotation | None) -> None:
    """What :func:`read_annotation` promises of every annotation it returns."""
    if a is None:
        return
    assert isinstance(a, Annotation) and isinstance(a.annotator, str)
    assert 1 <= a.number <= 999999
    for pts in (a.finger, a.nail):
        assert pts.dtype == np.float64 and pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 4
        assert np.isfinite(pts).all()


def test_every_truncation_of_an_annotation_is_named(annotation_file):
    data = annotation_file.read_bytes()
    for n in range(len(data)):
        a = reads_or_names(read_annotation, _write(annotation_file.with_name("000002.json"), data[:n]))
        valid_annotation(a)
        assert a is None or data[n:].strip() == b"", n


@FUZZ
@given(st.binary(max_size=1000))
@example(b"")
def test_random_bytes_as_an_annotation(workdir, data):
    valid_annotation(reads_or_names(read_annotation, _write(workdir / "annotations" / "000003.json", data)))


COORDS = st.one_of(st.integers(-100, 100), st.floats(allow_nan=True, allow_infinity=True), st.integers(),
                   st.sampled_from([10 ** 400, True, None, "7", [1], {}]))
POINTS = st.one_of(st.lists(st.lists(COORDS, min_size=2, max_size=2), max_size=8),
                   st.lists(st.lists(COORDS, max_size=3), max_size=8), JSON_VALUES)


@FUZZ
@given(st.sampled_from(["image", "finger", "nail", "annotator"]),
       st.one_of(POINTS, st.sampled_from(["000001.png", "1.png", "../000001.png", "00\n0001.png", "000000.png",
                                          "0000001.png", "٠٠٠٠٠١.png"]), JSON_VALUES),
       st.booleans())
@example("finger", [[10 ** 400, 1], [2, 5], [16, 1], [30, 5]], False)   # an integer no float holds
@example("finger", [["2", "23"], [2, 5], [16, 1], [30, 5]], False)      # numbers as strings
@example("nail", [[10, 8], [22, float("nan")], [22, 16], [10, 16]], False)
@example("image", "00\n0001.png", False)
def test_an_annotation_key_with_any_value_or_none(workdir, key, value, drop):
    d = dict(GOOD_ANNOTATION)
    if drop:
        del d[key]
    else:
        d[key] = value
    path = workdir / "annotations" / "000004.json"
    valid_annotation(reads_or_names(read_annotation, _write(path, json.dumps(d).encode("utf-8", "surrogatepass"))))


@FEW
@given(st.integers(0, 200), st.sampled_from([b"\xff", b"\xc3", b"\x00", b"\x0b", b"NaN", b"Infinity", b"1e999"]))
def test_annotation_text_damage(annotation_file, at, junk):
    data = annotation_file.read_bytes()
    at = min(at, len(data))
    path = annotation_file.with_name("000005.json")
    valid_annotation(reads_or_names(read_annotation, _write(path, data[:at] + junk + data[at:])))


# ---------------------------------------------------------------- truth and forces tables

@pytest.fixture(scope="module")
def truth_dir(workdir) -> Path:
    d = workdir / "truth" / "S01" / "index_white"
    n = 3
    table = pd.DataFrame({"image": np.arange(1, n + 1), "fx_N": [0.1, 0.2, 0.3], "fy_N": 0.0, "fz_N": -1.0,
                          "tx_px": 0.0, "ty_px": 0.0, "theta_rad": 0.0, "scale": 1.0, "jump": False})
    rng = np.random.default_rng(5)
    write_truth(d, table, rng.normal(size=(n, 6, 2)), rng.normal(size=(n, 4, 2)))
    return d


def valid_truth(result: tuple[pd.DataFrame, dict[str, np.ndarray]] | None) -> None:
    if result is not None:
        table, contours = result
        assert set(contours) == {"image", "finger", "nail"} and len(table) == len(contours["image"])


@pytest.mark.parametrize("name", ["truth.parquet", "contours.npz"])
@FEW
@given(st.data())
def test_truncated_or_random_truth_files_are_named(truth_dir, name, draw):
    path = truth_dir / name
    good = path.read_bytes()
    kind = draw.draw(st.sampled_from(["cut", "random", "flip"] if name.endswith(".npz") else ["cut", "random"]))
    if kind == "cut":
        data = good[:draw.draw(st.integers(0, len(good) - 1), label="length")]
    elif kind == "random":
        data = draw.draw(st.binary(max_size=2000), label="bytes")
    else:                                              # Parquet is left out: a flip there may make
        at = draw.draw(st.integers(0, len(good) - 1))  # pyarrow allocate what the damage declares
        data = bytearray(good)
        data[at] ^= draw.draw(st.integers(1, 255), label="mask")
        data = bytes(data)
    try:
        _write(path, data)
        valid_truth(reads_or_names(read_truth, truth_dir, named=path))
    finally:
        path.write_bytes(good)


@pytest.mark.parametrize("arrays", [
    {"image": np.arange(1, 4)},                                             # contours missing
    {"image": np.arange(1, 4), "finger": np.zeros((3, 6)), "nail": np.zeros((3, 4, 2))},
    {"image": np.arange(1, 4), "finger": np.zeros((2, 6, 2)), "nail": np.zeros((3, 4, 2))},
    {"image": np.arange(1, 4).astype(float), "finger": np.zeros((3, 6, 2)), "nail": np.zeros((3, 4, 2))},
    {"image": np.arange(1, 4), "finger": np.array([[["a", "b"]]] * 3), "nail": np.zeros((3, 4, 2))},
    None,                                                                   # one .npy, not an archive
])
def test_truth_contours_of_the_wrong_form_are_named(truth_dir, arrays):
    path = truth_dir / "contours.npz"
    good = path.read_bytes()
    try:
        with open(path, "wb") as fh:
            np.save(fh, np.zeros(3)) if arrays is None else np.savez(fh, **arrays)
        assert reads_or_names(read_truth, truth_dir, named=path) is None
    finally:
        path.write_bytes(good)


@FEW
@given(st.data())
def test_truncated_or_random_forces_tables_are_named(workdir, draw):
    path = workdir / "results" / "forces.parquet"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame({"image": [1, 2], "fx_N": [0.0, 1.0], "fy_N": 0.0, "fz_N": -1.0}).to_parquet(path)
    good = path.read_bytes()
    data = draw.draw(st.one_of(st.binary(max_size=500), st.integers(0, len(good) - 1).map(lambda n: good[:n])))
    try:
        table = reads_or_names(read_forces, _write(path, data))
        assert table is None or {"image", "fx_N"} <= set(table.columns)
    finally:
        path.write_bytes(good)


# ------------------------------------------------------------ known damage, with its words

def _session_edit(change: Callable[[dict], Any]) -> Callable[[bytes], bytes]:
    def edit(good: bytes) -> bytes:
        d = json.loads(good)
        change(d)
        with unlimited_int_digits():
            return json.dumps(d).encode()
    return edit


def _log_edit(edit_lines: Callable[[list[bytes], int], Any]) -> Callable[[bytes], bytes]:
    def edit(good: bytes) -> bytes:
        lines, first = _lines(good)
        edit_lines(lines, first)
        return _join(lines)
    return edit


def _set_log_field(row: int, col: int, value: bytes) -> Callable[[list[bytes], int], None]:
    def edit(lines: list[bytes], first: int) -> None:
        fields = lines[first + row].split(b"\t")
        fields[col] = value
        lines[first + row] = b"\t".join(fields)
    return edit


def _annotation_edit(key: str, value: Any) -> Callable[[bytes], bytes]:
    return lambda good: json.dumps({**json.loads(good), key: value}).encode()


# (id, file, edit of its valid bytes, words of the DataError; the log's first data row is
# its line 7). Before these readers caught
# them, the first of each group escaped as another exception: ValueError (a 5000-digit
# integer), RecursionError (deep nesting), OverflowError (a coordinate beyond float, a
# region beyond int8); the others were read as valid.
KNOWN_DAMAGE = [
    ("session: 5000-digit number", "session", _session_edit(lambda d: d.update(n_images=10 ** 5000)),
     "a number has more than"),
    ("session: nested 100000 deep", "session", lambda g: g.replace(b'"rig": {', b'"rig": {"x": ' + b"[" * 100_000
                                                                      + b"]" * 100_000 + b", ", 1), "nested too deeply"),
    ("session: a key twice", "session", lambda g: g.replace(b'"bits": 8', b'"bits": 8, "bits": 16', 1),
     "'bits' appears twice"),
    ("session: not UTF-8", "session", lambda g: g.replace(b'"test"', b'"t\xe9st"', 1), "not UTF-8"),
    ("session: more images than names", "session", _session_edit(lambda d: d.update(n_images=10 ** 15)),
     "n_images must be at most 999999"),
    ("session: true as a pixel count", "session", _session_edit(lambda d: d["camera"]["aoi"].__setitem__(0, True)),
     "integer pixels"),
    ("session: negative AOI width", "session", _session_edit(lambda d: d["camera"]["aoi"].__setitem__(2, -32)),
     "at least 1 px"),
    ("annotation: coordinate beyond float", "annotation",
     _annotation_edit("finger", [[10 ** 400, 1], [2, 5], [16, 1], [30, 5]]), "'finger' contains a coordinate too large"),
    ("annotation: numbers as strings", "annotation", _annotation_edit("nail", [["10", "8"]] * 4), "numbers only"),
    ("annotation: true as a coordinate", "annotation", _annotation_edit("nail", [[True, 8]] * 4), "numbers only"),
    ("annotation: image name with a line break", "annotation", _annotation_edit("image", "00\n0001.png"),
     "'image' must be an image name"),
    ("log: region beyond int8", "log", lambda g: g.replace(b"# region: 5", b"# region: 300"), "'region' must be 1–9"),
    ("log: trajectory beyond int64", "log", lambda g: g.replace(b"# trajectory: 2", b"# trajectory: " + b"9" * 20),
     "'trajectory' must be 1–27"),
    ("log: 5000-digit visit", "log", lambda g: g.replace(b"# visit: 1", b"# visit: " + b"1" * 5000),
     "'visit' must be 1–3"),
    ("log: blank line", "log", _log_edit(lambda lines, first: lines.insert(first + 2, b"")),
     "line 9: expected 24 tab-separated fields, got 1"),
    ("log: unknown event code", "log", _log_edit(_set_log_field(1, -1, b"9")), "line 8: event is 9"),
    ("log: negative image number", "log", _log_edit(_set_log_field(1, -2, b"-5")), "line 8: capture is -5"),
    ("log: capture beyond int32", "log", _log_edit(_set_log_field(1, -2, b"2147483648")), "line 8: column 'capture'"),
    ("log: digits with an underscore", "log", _log_edit(_set_log_field(3, 4, b"1_0")), "line 10: column 'thx_deg': '1_0'"),
    ("log: quoted number", "log", _log_edit(_set_log_field(3, 4, b'"1.0"')), "line 10: column 'thx_deg'"),
    ("log: carriage return in the metadata", "log", lambda g: g.replace(b"# region: 5", b"# region: 5\rx"),
     "carriage return"),
]


@pytest.mark.parametrize("case", KNOWN_DAMAGE, ids=[c[0] for c in KNOWN_DAMAGE])
def test_known_damage_is_named_and_explained(workdir, log_file, session_file, annotation_file, case):
    _, kind, edit, words = case
    path, read = {"session": (session_file, read_session), "annotation": (annotation_file, read_annotation),
                  "log": (workdir / "logs" / "traj_02.txt", read_trajectory_log)}[kind]
    good = log_file[0] if kind == "log" else path.read_bytes()
    try:
        _write(path, edit(good))
        with pytest.raises(DataError) as info:
            read(path)
        message = str(info.value)
        assert message.startswith(str(path)) and words in message, message
        assert len(message.splitlines()) == 1, message
    finally:
        _write(path, good)
