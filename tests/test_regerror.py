"""Kernel registration error (eqs 3.8–3.9) and landmark error against the true contours."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.registration.error import kernel_weights, landmark_error_vs_truth, registration_error


def _dense_reference(g, f, K=0.25, dc=0.5):
    """Direct transcription of eqs 3.8–3.9 with a double loop (tiny inputs only)."""
    n = len(f)
    out = np.full(n, np.nan)
    for i in range(n):
        num, den = np.zeros(g.shape[1]), 0.0
        for j in range(n):
            d = np.sqrt(np.sum((f[i] - f[j]) ** 2))
            if j != i and d <= dc:
                w = np.exp(-0.5 * (d / K) ** 2)
                num += w * g[j]
                den += w
        if den > 0:
            out[i] = np.sqrt(np.mean((g[i] - num / den) ** 2))
    return out


def test_hand_computed_example():
    f = np.array([[0, 0, 0], [0.25, 0, 0], [0.6, 0, 0], [3, 3, -3]], dtype=float)
    g = np.array([[10, 20, 30, 40], [12, 18, 30, 44], [20, 20, 20, 20], [0, 0, 0, 0]], dtype=float)
    w01, w12 = np.exp(-0.5), np.exp(-0.5 * (0.35 / 0.25) ** 2)
    W = kernel_weights(f).toarray()
    np.testing.assert_allclose(W, [[0, w01, 0, 0], [w01, 0, w12, 0], [0, w12, 0, 0], [0, 0, 0, 0]], rtol=1e-12)
    r = registration_error(g, f)
    avg1 = (w01 * g[0] + w12 * g[2]) / (w01 + w12)
    expect = [np.sqrt(np.mean((g[0] - g[1]) ** 2)), np.sqrt(np.mean((g[1] - avg1) ** 2)),
              np.sqrt(np.mean((g[2] - g[1]) ** 2)), np.nan]
    np.testing.assert_allclose(r.rms, expect, rtol=1e-5)
    assert r.has_neighbour.tolist() == [True, True, True, False]
    assert r.n_neighbours.tolist() == [1, 2, 1, 0]
    assert r.n_isolated == 1
    np.testing.assert_allclose(r.dataset_rms, np.sqrt(np.mean(np.square(expect[:3]))), rtol=1e-5)
    np.testing.assert_allclose(r.mean_rms, np.mean(expect[:3]), rtol=1e-5)
    frame = r.to_frame()
    assert len(frame) == 4 and np.isnan(frame.regerror_rms[3])  # flagged, not dropped


def test_cutoff_inclusive_and_identical_forces():
    f = np.array([[0, 0, 0], [0.5, 0, 0], [0.5, 0, 0]], dtype=float)
    W = kernel_weights(f).toarray()
    assert W[0, 1] == pytest.approx(np.exp(-2.0))  # d = d_c is inside (eq. 3.9 "<=")
    assert W[1, 2] == 1.0  # same force, different images: weight 1, not lost as a zero
    assert np.all(np.diag(W) == 0)


def test_intensity_scale():
    rng = np.random.default_rng(0)
    f = rng.uniform(0, 1, (30, 3))
    g = rng.uniform(0, 255, (30, 50))
    a = registration_error(g, f)
    b = registration_error(g / 255.0, f, intensity_max=1.0)
    c = registration_error(g * 257, f, intensity_max=65535.0)
    np.testing.assert_allclose(a.rms, b.rms, rtol=1e-5)
    np.testing.assert_allclose(a.rms, c.rms, rtol=1e-5)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 25), st.integers(1, 40), st.integers(1, 50), st.integers(0, 2**32 - 1))
def test_matches_direct_formula_for_any_blocking(n, p, block, seed):
    rng = np.random.default_rng(seed)
    f = rng.uniform(-0.6, 0.6, (n, 3))
    g = rng.uniform(0, 255, (n, p)).astype(np.float32)
    r = registration_error(g, f, block_pixels=block)
    ref = _dense_reference(g.astype(float), f)
    np.testing.assert_allclose(r.rms, ref, rtol=1e-4, atol=1e-3)
    assert np.array_equal(np.isnan(r.rms), ~r.has_neighbour)


def test_perfect_registration_of_linear_texture_is_zero():
    # a texture that is an exact affine function of force, with neighbours symmetric
    # around the image, averages back to itself
    f = np.array([[0, 0, 0], [0.1, 0, 0], [-0.1, 0, 0]], dtype=float)
    g = np.outer(f[:, 0], np.ones(5)) + 100
    assert registration_error(g, f).rms[0] == pytest.approx(0, abs=1e-5)


def test_regerror_bad_shapes():
    with pytest.raises(ValueError, match="textures must be"):
        registration_error(np.zeros(5), np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"forces must be \(4, 3\)"):
        registration_error(np.zeros((4, 10)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        kernel_weights(np.array([[0, 0, np.inf]]))


# ---------------------------------------------------------------------------------------


def _square(c, half, m=40):
    t = np.linspace(0, 4, m, endpoint=False)
    side, u = np.floor(t).astype(int), t % 1
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], float) * half + c
    return corners[side] + (corners[side + 1] - corners[side]) * u[:, None]


def test_contour_against_itself_is_zero():
    rng = np.random.default_rng(2)
    fin = np.cumsum(rng.normal(size=(3, 60, 2)), axis=1)
    nail = np.stack([_square((50, 50), 10 + i) for i in range(3)])
    fitted = np.concatenate([fin[:, ::4], nail[:, ::3]], axis=1)
    err = landmark_error_vs_truth(fitted, fin[:, ::4].shape[1], fin, nail)
    np.testing.assert_allclose(err, 0, atol=1e-9)


@given(st.floats(-20, 20), st.floats(0.05, 0.95))
def test_shift_of_straight_segment_equals_shift(shift, frac):
    fin = np.array([[[0.0, 0.0], [50.0, 0.0], [100.0, 0.0]]])
    xs = np.linspace(5, 95, 10)
    pts = np.column_stack([xs, np.full(10, shift)])[None]
    nail = _square((50.0, 200.0), 10.0)[None]
    # one nail landmark on the far side of the loop: the closing segment must count
    nail_pt = np.array([[[40.0, 200.0 - 10.0 + 20 * frac]]])  # on the left edge x=40
    fitted = np.concatenate([pts, nail_pt], axis=1)
    err = landmark_error_vs_truth(fitted, 10, fin, nail)
    np.testing.assert_allclose(err, np.sqrt(10 * shift ** 2 / 11), rtol=1e-9, atol=1e-9)


def test_closed_loop_and_ragged_inputs():
    nail = [_square((0, 0), 10.0, 4), _square((0, 0), 10.0, 16)]  # corners only / dense
    fin = [np.array([[-30.0, -30.0], [30.0, -30.0]]), np.array([[-30.0, -30.0], [0, -30.0], [30.0, -30.0]])]
    # point at (-10, 5) lies on the closing edge (-10,10)->(-10,-10) of the 4-corner loop
    fitted = np.array([[[0.0, -28.0], [-10.0, 5.0], [0.0, 0.0]]] * 2)
    err = landmark_error_vs_truth(fitted, 1, fin, nail)
    np.testing.assert_allclose(err, np.sqrt((4 + 0 + 100) / 3))


def test_landmark_bad_shapes():
    with pytest.raises(ValueError, match="fitted must be"):
        landmark_error_vs_truth(np.zeros((2, 5)), 2, np.zeros((2, 3, 2)), np.zeros((2, 3, 2)))
    with pytest.raises(ValueError, match="n_finger"):
        landmark_error_vs_truth(np.zeros((2, 5, 2)), 6, np.zeros((2, 3, 2)), np.zeros((2, 3, 2)))
    with pytest.raises(ValueError, match="true_nail has 1 images"):
        landmark_error_vs_truth(np.zeros((2, 5, 2)), 2, np.zeros((2, 3, 2)), np.zeros((1, 3, 2)))
    with pytest.raises(ValueError, match=r"true_finger\[1\]"):
        landmark_error_vs_truth(np.zeros((2, 5, 2)), 2, [np.zeros((3, 2)), np.zeros((3,))], np.zeros((2, 3, 2)))


def test_outlying_kernel_errors_by_the_modified_z_score():
    from fingernail.registration.error import outlying

    rms = np.array([10.0, 10.5, 9.5, 10.2, 9.8, 10.1, 9.9, 25.0, 2.0, np.nan])
    flag, z = outlying(rms)
    med = np.nanmedian(rms)
    mad = np.nanmedian(np.abs(rms - med))
    np.testing.assert_allclose(z[:9], 0.6745 * (rms[:9] - med) / mad)
    assert flag.tolist() == [False] * 7 + [True, False, False]   # only the high side; NaN never
    assert np.isnan(z[9])
    assert not outlying(np.full(5, 3.0))[0].any()                  # no spread: nothing flagged
    assert not outlying(np.array([1.0, 50.0]))[0].any()            # too few images to tell
