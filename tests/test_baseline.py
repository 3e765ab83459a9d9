"""Fixed, unregistered crops (the features of the fixed_crop model: what registration is compared with)."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from fingernail.models.fixed_crop import CropBox, crop_pixels, fixed_crop_box


def test_box_from_mean_landmarks():
    lm = np.array([[[10, 20], [30, 40]], [[12, 22], [32, 42]]], float)  # mean: (11,21)-(31,41)
    b = fixed_crop_box(lm, (100, 200, 3))
    assert (b.x0, b.y0, b.x1, b.y1) == (11, 21, 32, 42)
    b = fixed_crop_box(lm, (100, 200, 3), margin_px=5)
    assert (b.x0, b.y0, b.x1, b.y1) == (6, 16, 37, 47)


def test_box_never_contains_force_pixel_and_is_clipped():
    b = fixed_crop_box(np.array([[-5, -5], [500, 500]], float), (100, 120, 3))
    assert (b.x0, b.y0, b.x1, b.y1) == (1, 1, 120, 100)
    img = np.zeros((1, 100, 120, 3), np.uint8)
    with pytest.raises(ValueError, match="encoded force"):
        crop_pixels(img, CropBox(0, 0, 10, 10))


def test_crop_values_channel_and_downsampling():
    rng = np.random.default_rng(0)
    imgs = rng.integers(0, 256, (3, 40, 50, 3), dtype=np.uint8)
    box = CropBox(5, 4, 25, 20)  # 20 wide, 16 high
    full = crop_pixels(imgs, box)
    assert full.shape == (3, 320) and full.dtype == np.float32
    np.testing.assert_array_equal(full.reshape(3, 16, 20), imgs[:, 4:20, 5:25, 1])
    red = crop_pixels(imgs, box, channel="red")
    np.testing.assert_array_equal(red.reshape(3, 16, 20), imgs[:, 4:20, 5:25, 0])
    small = crop_pixels(imgs, box, target_pixels=80)  # factor 2 -> 8 x 10
    assert small.shape == (3, 80)
    np.testing.assert_allclose(small.reshape(3, 8, 10)[:, 0, 0], imgs[:, 4:6, 5:7, 1].mean(axis=(1, 2)))
    # an iterable (e.g. images read one at a time) gives the same matrix
    np.testing.assert_array_equal(crop_pixels(iter(list(imgs)), box, target_pixels=80), small)


@given(st.integers(1, 5000))
def test_target_pixels_is_approximate(target):
    box = CropBox(1, 1, 61, 41)  # 60 x 40 = 2400 pixels
    n = crop_pixels(np.zeros((1, 50, 70, 3)), box, target_pixels=target).shape[1]
    assert min(target, 2400) / 4 <= n <= 2400
    if target >= 2400:
        assert n == 2400
    if target <= 2400:
        assert n <= 4 * target


def test_errors():
    with pytest.raises(ValueError, match="channel"):
        crop_pixels(np.zeros((1, 10, 10, 3)), CropBox(1, 1, 5, 5), channel="gray")
    with pytest.raises(ValueError, match="exceeds"):
        crop_pixels(np.zeros((1, 10, 10, 3)), CropBox(1, 1, 20, 5))
    with pytest.raises(ValueError, match="invalid crop box"):
        CropBox(5, 1, 5, 5)
    with pytest.raises(ValueError, match="landmarks"):
        fixed_crop_box(np.zeros((3,)), (10, 10))
    with pytest.raises(ValueError, match="RGB"):
        crop_pixels(np.zeros((1, 10, 10)), CropBox(1, 1, 5, 5))
