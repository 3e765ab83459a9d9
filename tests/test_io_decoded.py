"""Images decoded once (fingernail.io.decoded): the same pixels as the PNGs, errors that name the file."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from fingernail.io import DataError, SessionId, read_images
from fingernail.io import decoded as dec
from fingernail.io.decoded import DecodedImages, image_reader, image_sequence, write_decoded

from conftest import write_fixture_session


@pytest.mark.parametrize("bits", [8, 16])
def test_decoded_images_are_the_pngs_pixels_in_any_order(tmp_path, bits):
    session = write_fixture_session(tmp_path / "data", SessionId("S01", "index", "white"), bits=bits)
    numbers = list(range(1, session.n_images + 1))
    out = write_decoded(session, numbers, tmp_path / "decoded")
    pngs = read_images(session, numbers)
    np.testing.assert_array_equal(np.load(out / dec.IMAGES_FILE), np.stack(pngs))   # a standard .npy
    with DecodedImages(out) as stack:
        assert len(stack) == len(numbers)
        np.testing.assert_array_equal(stack.numbers, numbers)
        assert all(np.array_equal(a, b) and a.dtype == b.dtype for a, b in zip(stack, pngs))
        picked = [9, 2, 40, 2]
        for a, k in zip(stack.read(picked), picked):
            np.testing.assert_array_equal(a, pngs[k - 1])
        assert np.array_equal(stack[3:5][1], pngs[4])
        img = stack[0]
        img[:] = 0                                 # a copy: the file is untouched
        assert np.array_equal(stack[0], pngs[0])
    with DecodedImages(out, [5, 1]) as sub:       # items in the order asked for
        assert len(sub) == 2 and np.array_equal(sub[0], pngs[4]) and np.array_equal(sub[1], pngs[0])
    assert not list(tmp_path.glob(".decoded.*")), "the temporary directory is gone"


def test_readers_give_the_same_images_with_or_without_the_decoded_copy(fixture_session, tmp_path):
    numbers = [3, 1, 2, 7]
    out = write_decoded(fixture_session, list(range(1, 11)), tmp_path / "decoded")
    a = image_reader(fixture_session, out)(numbers)
    b = image_reader(fixture_session, None)(numbers)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    with image_sequence(fixture_session, numbers, out) as s1, image_sequence(fixture_session, numbers) as s2:
        assert all(np.array_equal(s1[i], s2[i]) for i in range(len(numbers)))


def test_a_number_not_decoded_is_named(fixture_session, tmp_path):
    out = write_decoded(fixture_session, [1, 2, 3], tmp_path / "decoded")
    with pytest.raises(DataError, match=r"decoded: lacks 2 image\(s\) asked for: 4, 9"):
        DecodedImages(out).read([1, 4, 9])
    with pytest.raises(DataError, match="lacks 1 image"):
        DecodedImages(out, [1, 5])


def test_a_damaged_or_missing_copy_is_named(fixture_session, tmp_path):
    out = write_decoded(fixture_session, [1, 2, 3], tmp_path / "decoded")
    path = out / dec.IMAGES_FILE
    with open(path, "r+b") as f:
        f.truncate(path.stat().st_size - 10)
    with pytest.raises(DataError, match="images.npy: is truncated"):
        DecodedImages(out)
    shutil.rmtree(out)
    with pytest.raises(DataError, match="decoded: is not a decoded-image directory"):
        DecodedImages(out)


def test_a_bad_png_stops_the_decoding_and_leaves_nothing(fixture_session, tmp_path):
    fixture_session.image_path(4).write_bytes(b"not a png")
    with pytest.raises(DataError, match="000004.png: image cannot be decoded"):
        write_decoded(fixture_session, list(range(1, 8)), tmp_path / "decoded")
    assert not (tmp_path / "decoded").exists()
    assert not list(tmp_path.glob(".decoded.*"))


def test_a_full_disk_is_reported_before_writing(fixture_session, tmp_path, monkeypatch):
    real = shutil.disk_usage

    def nearly_full(path):
        u = real(path)
        return type(u)(u.total, u.total - 1000, 1000)

    monkeypatch.setattr(dec.shutil, "disk_usage", nearly_full)
    with pytest.raises(DataError, match=r"decoded: decoding the session's 5 images needs .* GiB free .*"
                       r"analysis.decode_once: false"):
        write_decoded(fixture_session, [1, 2, 3, 4, 5], tmp_path / "decoded")
    assert not (tmp_path / "decoded").exists()
