"""Images decoded once (fingernail.io.decoded): the same pixels as the PNGs, a copy never used
once its PNGs changed, at most a few copies kept, errors that name the file."""

from __future__ import annotations

import os
import shutil
import time

import numpy as np
import pytest

from fingernail.io import DataError, SessionId, read_images, write_image
from fingernail.io import decoded as dec
from fingernail.io.decoded import (DecodedImages, DiskSpaceError, copy_dir_of, image_reader, image_sequence,
                                   open_copy, remove_copies, session_numbers, write_decoded)

from conftest import write_fixture_session


def copy_of(tmp_path, subject="S01", finger="index", led="white"):
    return tmp_path / "results" / subject / f"{finger}_{led}" / "decoded"


@pytest.mark.parametrize("bits", [8, 16])
def test_decoded_images_are_the_pngs_pixels_in_any_order(tmp_path, bits):
    session = write_fixture_session(tmp_path / "data", SessionId("S01", "index", "white"), bits=bits)
    numbers = list(range(1, session.n_images + 1))
    assert session_numbers(session) == numbers
    out = write_decoded(session, numbers, copy_of(tmp_path))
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
    assert not list(out.parent.glob(".decoded.*")), "the temporary directory is gone"
    assert (out.stat().st_mode & 0o777) == 0o777 & ~_umask()


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def test_readers_make_the_copy_once_and_give_the_pngs_pixels(fixture_session, tmp_path):
    numbers = [3, 1, 2, 7]
    copy = copy_of(tmp_path)
    plain = read_images(fixture_session, numbers)
    a = image_reader(fixture_session, copy)(numbers)
    assert copy.is_dir(), "the first reader wrote the session's copy"
    np.testing.assert_array_equal(np.load(copy / dec.NUMBERS_FILE), session_numbers(fixture_session))
    written = (copy / dec.IMAGES_FILE).stat().st_mtime_ns
    with image_sequence(fixture_session, numbers, copy) as s1, image_sequence(fixture_session, numbers) as s2:
        assert isinstance(s1, DecodedImages)
        assert all(np.array_equal(s1[i], s2[i]) for i in range(len(numbers)))
    assert all(np.array_equal(x, y) for x, y in zip(a, plain))
    assert (copy / dec.IMAGES_FILE).stat().st_mtime_ns == written, "the second reader reused it"
    b = image_reader(fixture_session, None)(numbers)
    assert all(np.array_equal(x, y) for x, y in zip(b, plain))


def test_a_copy_of_changed_pngs_is_never_used(fixture_session, tmp_path):
    copy = copy_of(tmp_path)
    image_reader(fixture_session, copy)([1])
    new = np.full_like(read_images(fixture_session, [4])[0], 77)
    time.sleep(0.01)
    write_image(fixture_session.image_path(4), new)     # e.g. a session simulated again
    got = image_reader(fixture_session, copy)([4, 5])
    np.testing.assert_array_equal(got[0], new)
    np.testing.assert_array_equal(got[1], read_images(fixture_session, [5])[0])


def test_a_damaged_copy_is_named_and_replaced(fixture_session, tmp_path):
    copy = copy_of(tmp_path)
    out = write_decoded(fixture_session, [1, 2, 3], copy)
    path = out / dec.IMAGES_FILE
    with open(path, "r+b") as f:
        f.truncate(path.stat().st_size - 10)
    with pytest.raises(DataError, match="images.npy: is truncated"):
        DecodedImages(out)
    got = image_reader(fixture_session, copy)([2])           # unusable: written again
    np.testing.assert_array_equal(got[0], read_images(fixture_session, [2])[0])
    shutil.rmtree(out)
    with pytest.raises(DataError, match="decoded: is not a decoded-image directory"):
        DecodedImages(out)


def test_a_number_not_decoded_is_named(fixture_session, tmp_path):
    out = write_decoded(fixture_session, [1, 2, 3], copy_of(tmp_path))
    with pytest.raises(DataError, match=r"decoded: lacks 2 image\(s\) asked for: 4, 9"):
        DecodedImages(out).read([1, 4, 9])
    with pytest.raises(DataError, match="lacks 1 image"):
        DecodedImages(out, [1, 5])


def test_a_bad_png_is_named_and_leaves_nothing(fixture_session, tmp_path):
    fixture_session.image_path(4).write_bytes(b"not a png")
    copy = copy_of(tmp_path)
    with pytest.raises(DataError, match="000004.png: image cannot be decoded"):
        write_decoded(fixture_session, list(range(1, 8)), copy)
    with pytest.raises(DataError, match="000004.png: image cannot be decoded"):
        image_reader(fixture_session, copy)([1])             # as decoding it directly would
    assert not copy.exists()
    assert not list(copy.parent.glob(".decoded.*"))


def test_without_disk_space_the_job_decodes_the_pngs_itself(fixture_session, tmp_path, monkeypatch, caplog):
    real = shutil.disk_usage

    def nearly_full(path):
        u = real(path)
        return type(u)(u.total, u.total - 1000, 1000)

    monkeypatch.setattr(dec.shutil, "disk_usage", nearly_full)
    copy = copy_of(tmp_path)
    with pytest.raises(DiskSpaceError, match=r"decoded: decoding the session's 5 images needs .* GiB free"):
        write_decoded(fixture_session, [1, 2, 3, 4, 5], copy)
    assert open_copy(fixture_session, [1, 2], copy) is None
    assert "decoding the PNGs in this job instead" in caplog.text
    got = image_reader(fixture_session, copy)([2, 1])
    assert all(np.array_equal(x, y) for x, y in zip(got, read_images(fixture_session, [2, 1])))
    with image_sequence(fixture_session, [2, 1], copy) as seq:
        assert not isinstance(seq, DecodedImages) and np.array_equal(seq[0], got[0])
    assert not copy.exists()


def test_at_most_a_few_copies_are_kept_the_most_recently_used(tmp_path):
    sessions = [write_fixture_session(tmp_path / "data", SessionId(f"S0{i}", "index", "white"), seed=i,
                                      images_per_trajectory=1) for i in range(1, 6)]
    copies = [copy_of(tmp_path, subject=s.subject) for s in sessions]
    for s, c in zip(sessions, copies):
        image_reader(s, c)([1])
        time.sleep(0.02)                            # distinct modification times
    kept = [c.is_dir() for c in copies]
    assert sum(kept) == dec.MAX_COPIES
    assert kept == [False] * (5 - dec.MAX_COPIES) + [True] * dec.MAX_COPIES
    assert remove_copies(tmp_path / "results") == dec.MAX_COPIES
    assert not any(c.exists() for c in copies)


def test_a_second_writer_keeps_the_first_copy_and_old_leftovers_go(fixture_session, tmp_path):
    copy = copy_of(tmp_path)
    write_decoded(fixture_session, [1, 2, 3], copy)
    first = (copy / dec.IMAGES_FILE).stat().st_ino
    leftover = copy.parent / ".decoded.killed"
    leftover.mkdir()
    old = time.time() - 2 * dec.STALE_TMP_S
    os.utime(leftover, (old, old))
    write_decoded(fixture_session, [1, 2, 3], copy)   # as another job finding no copy at its start
    assert (copy / dec.IMAGES_FILE).stat().st_ino == first
    assert not leftover.exists()


def test_the_copy_of_a_rule_comes_from_the_configuration():
    w = {"subject": "S02", "finger": "thumb", "led": "green"}
    assert copy_dir_of({"results_dir": "res", "analysis": {"decode_once": True}}, w) == "res/S02/thumb_green/decoded"
    assert copy_dir_of({"results_dir": "res", "analysis": {"decode_once": False}}, w) is None


def test_jobs_starting_together_decode_the_session_once(fixture_session, tmp_path, monkeypatch):
    import threading

    writes = []
    real = dec.write_decoded

    def counted(*args, **kwargs):
        writes.append(1)
        time.sleep(0.2)                          # the other job arrives while this one writes
        return real(*args, **kwargs)

    monkeypatch.setattr(dec, "write_decoded", counted)
    copy = copy_of(tmp_path)
    got = []
    jobs = [threading.Thread(target=lambda: got.append(open_copy(fixture_session, [1, 2], copy))) for _ in range(2)]
    for j in jobs:
        j.start()
    for j in jobs:
        j.join()
    assert len(writes) == 1
    assert all(isinstance(g, DecodedImages) for g in got)
    assert (copy.parent / ".decoded-lock").exists()
    remove_copies(tmp_path / "results")
    assert not (copy.parent / ".decoded-lock").exists() and not copy.exists()
