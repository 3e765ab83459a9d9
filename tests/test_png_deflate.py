"""The compiled Huffman-only deflate and the PNG writer built on it (fingernail.io._deflate, images.png_bytes)."""

import zlib

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.io import read_image, write_image
from fingernail.io._deflate import _code_lengths, zlib_compress
from fingernail.io.images import png_bytes


def _fibonacci_bytes() -> np.ndarray:
    """Symbol i appears Fib(i) times: an optimal Huffman code would be ~25 bits deep."""
    counts, a, b = [], 1, 1
    for _ in range(26):
        counts.append(a)
        a, b = b, a + b
    return np.repeat(np.arange(26, dtype=np.uint8), counts)


@pytest.mark.parametrize("data", [b"", b"a", b"ab" * 5000, bytes(range(256)) * 40, bytes(70_000)])
def test_zlib_round_trip_edge_cases(data):
    z = zlib_compress(np.frombuffer(data, np.uint8), block=1000)
    assert zlib.decompress(z) == data


def test_code_lengths_are_limited_and_form_a_valid_code():
    data = _fibonacci_bytes()
    freq = np.zeros(257, np.int64)
    freq[:256] = np.bincount(data, minlength=256)
    freq[256] = 1
    lengths = _code_lengths(freq, 15)
    used = lengths[freq > 0]
    assert used.max() <= 15 and np.all(used > 0)
    assert np.sum(2.0 ** -used) == 1.0                       # Kraft: a complete prefix code (inflate needs it)
    assert zlib.decompress(zlib_compress(data)) == data.tobytes()


@settings(max_examples=40, deadline=None)
@given(st.binary(min_size=0, max_size=5000), st.integers(1, 3000))
def test_zlib_round_trip_any_bytes_any_block(data, block):
    assert zlib.decompress(zlib_compress(np.frombuffer(data, np.uint8), block=block)) == data


def test_camera_like_frame_compresses_as_well_as_zlib_huffman():
    """Noisy frame: size within 2 % of zlib's Huffman-only coding of the same filtered rows."""
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:96, 0:128]
    img = np.clip(40 + 100 * np.exp(-((x - 64) ** 2 + (y - 48) ** 2) / 900.0)[..., None]
                  + rng.normal(0, 2, (96, 128, 3)), 0, 255).astype(np.uint8)
    ours = png_bytes(img)
    rows = img.reshape(96, -1)
    raw = np.hstack([np.full((96, 1), 2, np.uint8), np.vstack([rows[:1], rows[1:] - rows[:-1]])])
    co = zlib.compressobj(1, zlib.DEFLATED, 15, 9, zlib.Z_HUFFMAN_ONLY)
    ref = co.compress(raw.tobytes()) + co.flush()
    assert len(ours) <= 1.02 * len(ref) + 100
    assert np.array_equal(cv2.imdecode(np.frombuffer(ours, np.uint8), cv2.IMREAD_UNCHANGED)[:, :, ::-1], img)


@pytest.mark.parametrize("shape", [(1, 1, 3), (3, 7, 3), (384, 512, 3)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_written_png_reads_back_exactly(tmp_path, shape, dtype):
    top = np.iinfo(dtype).max
    img = np.random.default_rng(2).integers(0, top + 1, shape).astype(dtype)
    write_image(tmp_path / "000001.png", img)
    back = read_image(tmp_path / "000001.png")
    assert back.dtype == dtype and np.array_equal(back, img)
