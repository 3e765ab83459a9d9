import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fingernail.io import CodecError, DataError, codec_step, decode_force, encode_force


def test_step_is_the_dissertations_effective_resolution():
    assert codec_step(8) == pytest.approx(0.047, abs=5e-4)  # §3.3: "0.047 N"
    assert codec_step(8) == 12 / 255
    assert codec_step(16) == 12 / 65535


@pytest.mark.parametrize("bits", [8, 16])
@settings(max_examples=200, deadline=None)
@given(force=arrays(np.float64, 3, elements=st.floats(-6, 6, allow_nan=False)))
def test_round_trip_within_half_a_step(bits, force):
    dtype = np.uint8 if bits == 8 else np.uint16
    img = np.zeros((4, 5, 3), dtype)
    out = encode_force(img, force, bits)
    assert np.all(np.abs(decode_force(out, bits) - force) <= codec_step(bits) / 2 + 1e-12)
    # only pixel (1,1) changes, and the input is not modified
    assert np.array_equal(out[1:], img[1:]) and np.array_equal(out[0, 1:], img[0, 1:])
    assert not img.any()


def test_span_ends_map_to_code_extremes():
    img = np.zeros((2, 2, 3), np.uint8)
    out = encode_force(img, [-6.0, 0.0, 6.0])
    assert out[0, 0].tolist() == [0, 128, 255]


@pytest.mark.parametrize("force", [[6.01, 0, 0], [0, -6.5, 0], [0, 0, np.nan]])
def test_out_of_span_raises_never_clips(force):
    with pytest.raises(CodecError, match="span|finite"):
        encode_force(np.zeros((2, 2, 3), np.uint8), force)


def test_decoding_in_the_other_bit_depth_raises():
    img16 = encode_force(np.zeros((2, 2, 3), np.uint16), [1, 2, 3], bits=16)
    with pytest.raises(CodecError, match="8-bit codec needs a uint8"):
        decode_force(img16, bits=8)
    img8 = encode_force(np.zeros((2, 2, 3), np.uint8), [1, 2, 3], bits=8)
    with pytest.raises(CodecError, match="16-bit codec needs a uint16"):
        decode_force(img8, bits=16)
    with pytest.raises(CodecError, match="8 or 16"):
        decode_force(img8, bits=12)


def test_codec_error_is_a_data_error_naming_the_image():
    with pytest.raises(DataError, match="000007.png"):
        decode_force(np.zeros((2, 2, 3), np.uint16), 8, where="images/000007.png")
    with pytest.raises(CodecError, match="RGB"):
        encode_force(np.zeros((2, 2), np.uint8), [0, 0, 0])


def test_data_errors_cross_a_process_pool_whole():
    # a worker's bad-file error must reach the parent as the same one-line error
    import pickle

    for err in (DataError("data/raw/S01/index_white/img_0003.png", "truncated", image=3),
                CodecError("a.png", "pixel (1,1) out of range", line=2)):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)
        assert (back.path, back.problem, back.line, back.image) == (err.path, err.problem, err.line, err.image)
