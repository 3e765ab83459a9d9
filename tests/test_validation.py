"""Repeated random splits and validation (§3.7, §4.5.1.2)."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from fingernail.models import EigenNail
from fingernail.evaluation.validation import repeated_random_splits, validate


def test_splits_reproducible_and_balanced():
    a = repeated_random_splits(600, 100, 0.25, np.random.default_rng(5))
    b = repeated_random_splits(600, 100, 0.25, np.random.default_rng(5))
    c = repeated_random_splits(600, 100, 0.25, np.random.default_rng(6))
    assert a.shape == (100, 600) and a.dtype == bool
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all(a.sum(axis=1) == 150)
    held = a.sum(axis=0)
    assert held.mean() == pytest.approx(25)
    assert held.min() > 5 and held.max() < 50  # binomial(100, 1/4): ~25 ± 4.3


@given(st.integers(3, 200), st.integers(1, 20), st.floats(0.01, 0.99))
def test_split_sizes(n, k, frac):
    m = repeated_random_splits(n, k, frac, np.random.default_rng(0))
    v = m.sum(axis=1)
    assert np.all(v == v[0]) and 1 <= v[0] <= n - 2


def test_split_errors():
    with pytest.raises(ValueError, match="rng is required"):
        repeated_random_splits(10)
    with pytest.raises(ValueError, match="validation_fraction"):
        repeated_random_splits(10, rng=np.random.default_rng(0), validation_fraction=1.0)
    with pytest.raises(ValueError, match="at least 3"):
        repeated_random_splits(2, rng=np.random.default_rng(0))


class MeanModel:
    """A ForceModel predicting the training mean: the validation error is known in closed form."""

    name = "mean"

    def fit(self, x, f, **aux):
        fitted = MeanModel()
        fitted.m = f.mean(axis=0)
        return fitted

    def predict(self, x):
        return np.tile(self.m, (len(x), 1))

    def save(self, path):
        np.save(path, self.m)


def test_per_image_mean_error_known_values():
    f = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], float)
    splits = np.array([[1, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0]], bool)
    r = validate(MeanModel(), np.zeros((4, 2)), f, splits, progress=False)
    # image 0 held out twice: prediction mean of images 1–3 = 2 → error +2
    # image 1 held out once: prediction mean of 0, 2, 3 = 5/3 → error 2/3
    np.testing.assert_allclose(r.mean_error[0], [2, 0, 0])
    np.testing.assert_allclose(r.mean_error[1], [2 / 3, 0, 0])
    assert np.isnan(r.mean_error[2:]).all()
    assert r.held_out_count.tolist() == [2, 1, 0, 0]
    assert np.flatnonzero(r.held_out_count == 0).tolist() == [2, 3] and r.n_never_held_out == 2
    np.testing.assert_allclose(r.rms, [np.sqrt((4 + 4 / 9) / 2), 0, 0])
    np.testing.assert_allclose(r.overall, np.sqrt((4 + 4 / 9) / 6))
    np.testing.assert_allclose(r.rms_magnitude, np.sqrt((4 + 4 / 9) / 2))
    frame = r.to_frame()
    assert len(frame) == 4 and frame.held_out_count.tolist() == [2, 1, 0, 0]


def _data(n, d, seed):
    rng = np.random.default_rng(seed)
    f = rng.uniform(-3, 3, (n, 3))
    x = 120 + np.column_stack([f, rng.normal(size=(n, 2))]) @ rng.normal(size=(5, d)) \
        + rng.normal(scale=0.3, size=(n, d))
    return x.astype(np.float32), f


def test_shortcut_equals_plain_path():
    x, f = _data(80, 200, 1)
    splits = repeated_random_splits(80, 10, 0.25, np.random.default_rng(2))
    fast = validate(EigenNail(), x, f, splits, progress=False)
    plain = validate(EigenNail(), x, f, splits, progress=False, use_shortcut=False)
    np.testing.assert_allclose(fast.mean_error, plain.mean_error, atol=1e-6)
    np.testing.assert_allclose(fast.rms, plain.rms, rtol=1e-6)


def test_eigennail_validation_signal_vs_noise_and_seeded():
    x, f = _data(200, 400, 3)
    splits = repeated_random_splits(200, 30, 0.25, np.random.default_rng(4))
    good = validate(EigenNail(), x, f, splits, progress=False)
    assert good.overall < 0.1
    again = validate(EigenNail(), x, f, repeated_random_splits(200, 30, 0.25, np.random.default_rng(4)),
                     progress=False)
    assert np.array_equal(good.mean_error, again.mean_error, equal_nan=True)
    noise = np.random.default_rng(9).normal(size=x.shape).astype(np.float32)
    bad = validate(EigenNail(), noise, f, splits, progress=False)
    # the per-image mean over splits cannot beat predicting the mean when X is pure noise
    assert bad.overall > 0.8 * f.std()


def test_validate_errors():
    x, f = np.zeros((10, 3)), np.zeros((10, 3))
    with pytest.raises(ValueError, match=r"F must be \(10, 3\)"):
        validate(MeanModel(), x, f[:9], np.zeros((2, 10), bool), progress=False)
    with pytest.raises(ValueError, match="boolean"):
        validate(MeanModel(), x, f, np.zeros((2, 10), int), progress=False)
    with pytest.raises(ValueError, match="boolean"):
        validate(MeanModel(), x, f, np.zeros((2, 9), bool), progress=False)


def test_kept_image_splits_hold_an_image_out_in_the_same_splits_whichever_registration_kept_it():
    from fingernail.evaluation.validation import dataset_splits, kept_image_splits

    full = dataset_splits(3, "S01/index_white", 40, 20, 0.25)
    every = kept_image_splits(3, "S01/index_white", 40, np.arange(1, 41), 20, 0.25)
    np.testing.assert_array_equal(every, full)            # nothing set aside: the data set's splits
    kept_a = np.array([k for k in range(1, 41) if k not in (5, 17)])
    kept_b = np.array([k for k in range(1, 41) if k not in (9,)])
    a = kept_image_splits(3, "S01/index_white", 40, kept_a, 20, 0.25)
    b = kept_image_splits(3, "S01/index_white", 40, kept_b, 20, 0.25)
    both = np.intersect1d(kept_a, kept_b)
    np.testing.assert_array_equal(a[:, np.searchsorted(kept_a, both)], b[:, np.searchsorted(kept_b, both)])
    with pytest.raises(ValueError, match="within 1..40"):
        kept_image_splits(3, "S01/index_white", 40, [0, 3], 20, 0.25)
    with pytest.raises(ValueError, match="distinct"):
        kept_image_splits(3, "S01/index_white", 40, [3, 3], 20, 0.25)
