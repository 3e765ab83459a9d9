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
    for not_ours in ("000000.png", "٠٠٠٠٠١.png", "0000001.png"):   # numbered from 1, six ASCII digits
        with pytest.raises(DataError, match="numbered from 1"):
            image_number(not_ours)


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


def _chunk(kind: bytes, data: bytes) -> bytes:
    import struct
    import zlib

    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def _header(w: int, h: int, depth: int = 8, colour: int = 2) -> bytes:
    import struct

    return _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0))


def _damaged_pngs() -> dict[str, tuple[bytes, str]]:
    """Damaged images, each with the words its DataError must hold. OpenCV raised its own
    assertion for the empty file and the huge declared size (a traceback in the workflow),
    and decoded the JPEG; the fast decoder returned the pixels of a file cut inside its
    closing chunk and an empty array for a zero width."""
    import cv2

    from fingernail.io.images import png_bytes

    img = np.random.default_rng(3).integers(0, 256, (12, 16, 3)).astype(np.uint8)
    own = png_bytes(img)
    sig, idat_on = own[:8], own[33:]                       # the signature; the chunks after IHDR
    return {
        "empty file": (b"", "image file is empty"),
        "huge declared size, OpenCV's path": (sig + _header(60000, 60000) + _chunk(b"tEXt", b"k\0v") + idat_on,
                                              "declares 60000×60000 px"),
        "huge declared size, own path": (sig + _header(60000, 60000) + idat_on, "expected for 60000×60000"),
        "JPEG named .png": (cv2.imencode(".jpg", img)[1].tobytes(), "a JPEG file, not a PNG"),
        "random bytes": (bytes(range(7, 250)), "not a PNG"),
        "16-bit grey": (cv2.imencode(".png", img[..., 0].astype(np.uint16) * 257)[1].tobytes(), "3-channel"),
        "RGBA": (cv2.imencode(".png", np.dstack([img, img[..., :1]]))[1].tobytes(), "3-channel"),
        "8-bit data declared 16-bit": (sig + _header(16, 12, depth=16) + idat_on, "bytes of image data"),
        "zero width": (sig + _header(0, 12) + idat_on, "declares 0×12 px"),
        "cut inside the closing chunk": (own[:-2], "ends inside its last chunk"),
        "stream that does not inflate": (sig + own[8:33] + _chunk(b"IDAT", b"\x78\x01garbage") + own[-12:],
                                         "do not inflate"),
    }


@pytest.mark.parametrize("case", list(_damaged_pngs()))
def test_damaged_images_raise_one_line_naming_the_file(tmp_path, case):
    data, words = _damaged_pngs()[case]
    (tmp_path / "000009.png").write_bytes(data)
    with pytest.raises(DataError) as info:
        read_image(tmp_path / "000009.png")
    message = str(info.value)
    assert message.startswith(f"{tmp_path / '000009.png'}: ") and words in message, message
    assert len(message.splitlines()) == 1 and "OpenCV(" not in message, message
