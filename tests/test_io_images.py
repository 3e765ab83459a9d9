import numpy as np
import pytest

from fingernail.io import DataError, image_name, image_number, read_image, write_image


@pytest.mark.parametrize("dtype, top", [(np.uint8, 256), (np.uint16, 65536)])
def test_png_round_trip_is_lossless_and_keeps_rgb_order(tmp_path, dtype, top):
    img = np.random.default_rng(0).integers(0, top, (37, 53, 3)).astype(dtype)
    img[0, 0] = [top - 1, 0, 0]  # pure red stays in the R channel
    write_image(tmp_path / "000001.png", img)
    back = read_image(tmp_path / "000001.png")
    assert back.dtype == dtype and np.array_equal(back, img)
    assert back[0, 0].tolist() == [top - 1, 0, 0]


def test_image_names():
    assert image_name(123) == "000123.png" and image_number("000123.png") == 123
    with pytest.raises(DataError, match="not an image name"):
        image_number("frame7.png")


def test_gray_image_is_rejected(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "000002.png"), np.zeros((4, 4), np.uint8))
    with pytest.raises(DataError, match="000002.png: expected a 3-channel RGB image"):
        read_image(tmp_path / "000002.png")


def test_png_bytes_rejects_what_png_cannot_hold_and_accepts_either_byte_order():
    import cv2

    from fingernail.io.images import png_bytes

    for bad in (np.zeros((4, 5, 3), np.float32), np.zeros((4, 5), np.uint8), np.zeros((4, 5, 3), np.int16)):
        with pytest.raises(ValueError, match="uint8/uint16"):
            png_bytes(bad)
    img = np.arange(4 * 5 * 3, dtype=np.uint16).reshape(4, 5, 3) * 1000
    for arr in (img, img.astype(">u2")):
        back = cv2.imdecode(np.frombuffer(png_bytes(arr), np.uint8), cv2.IMREAD_UNCHANGED)[:, :, ::-1]
        np.testing.assert_array_equal(back, img)


@pytest.mark.parametrize("dtype, top", [(np.uint8, 256), (np.uint16, 65536)])
def test_own_pngs_decode_as_opencv_decodes_them(dtype, top):
    """The fast reader of the project's own PNGs gives OpenCV's pixels; PNGs of another
    form (OpenCV's own writer: other row filters, several chunks) are left to OpenCV."""
    import cv2

    from fingernail.io.images import decode_own_png, png_bytes

    img = np.random.default_rng(1).integers(0, top, (41, 67, 3)).astype(dtype)
    img[10:20] = img[10]                                   # some rows equal: zero "up" differences
    ours = png_bytes(img)
    ref = cv2.imdecode(np.frombuffer(ours, np.uint8), cv2.IMREAD_UNCHANGED)[:, :, ::-1]
    fast = decode_own_png(ours)
    assert fast.dtype == dtype and np.array_equal(fast, ref) and np.array_equal(fast, img)
    ok, theirs = cv2.imencode(".png", np.ascontiguousarray(img[:, :, ::-1]))
    assert decode_own_png(theirs.tobytes()) is None


def test_a_damaged_own_png_is_named_and_explained(tmp_path):
    img = np.random.default_rng(2).integers(0, 256, (30, 40, 3)).astype(np.uint8)
    write_image(tmp_path / "000004.png", img)
    data = bytearray((tmp_path / "000004.png").read_bytes())
    data[60:70] = b"\x00" * 10                             # inside the compressed stream
    (tmp_path / "000005.png").write_bytes(bytes(data))
    with pytest.raises(DataError, match="000005.png: image cannot be decoded .*inflate"):
        read_image(tmp_path / "000005.png")
    data = bytearray((tmp_path / "000004.png").read_bytes())
    data[18] ^= 0xFF                                       # the header's width
    (tmp_path / "000006.png").write_bytes(bytes(data))
    with pytest.raises(DataError, match="000006.png: image cannot be decoded .*CRC"):
        read_image(tmp_path / "000006.png")


def test_prefetched_images_are_the_session_images_and_a_bad_one_is_named(fixture_session):
    from fingernail.io import read_images
    from fingernail.io.images import PrefetchedImages

    numbers = list(range(1, 21))
    plain = read_images(fixture_session, numbers)
    with PrefetchedImages(fixture_session, numbers) as pre:
        assert len(pre) == 20
        assert all(np.array_equal(a, b) for a, b in zip(pre, plain))
        assert np.array_equal(pre[5:7][1], plain[6])
    fixture_session.image_path(12).write_bytes(b"not a png")
    with PrefetchedImages(fixture_session, numbers) as pre:
        assert np.array_equal(pre[10], plain[10])        # the images before it are unaffected
        with pytest.raises(DataError, match="000012.png: image cannot be decoded"):
            pre[11]
