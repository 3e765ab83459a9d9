"""EigenNail Magnitude Model (eqs 4.3–4.4) and its Gram-matrix validation shortcut."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.models import EigenNail
from fingernail.pca import fit_pca


def _planted(n=200, d=300, noise=0.5, seed=0):
    rng = np.random.default_rng(seed)
    f = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(-6, 0, n)])
    basis = rng.normal(size=(6, d))
    latent = np.column_stack([f, rng.normal(size=(n, 3)) * 2])  # 3 nuisance modes
    x = 150 + latent @ basis + rng.normal(scale=noise, size=(n, d))
    return x, f


def test_recovers_planted_linear_relation():
    x, f = _planted()
    m = EigenNail().fit(x[:150], f[:150])
    err = m.predict(x[150:]) - f[150:]
    assert np.sqrt(np.mean(err ** 2)) < 0.05 * f.std()
    assert m.coef.shape == (m.n_components, 3) and m.offset.shape == (3,)
    assert m.pca.explained_fraction >= 0.99


def test_fails_on_noise():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(120, 400))
    f = rng.normal(size=(120, 3))
    m = EigenNail().fit(x[:90], f[:90])
    err = m.predict(x[90:]) - f[90:]
    # no information in X: validation error is at least that of predicting the mean
    assert np.sqrt(np.mean(err ** 2)) > 0.9 * f.std()


def test_is_pca_then_least_squares_with_offset():
    x, f = _planted(n=60, d=80, noise=2.0, seed=4)
    m = EigenNail().fit(x, f)
    pca = fit_pca(x, 0.99)
    w = pca.project(x)
    a = np.hstack([w, np.ones((60, 1))])
    sol = np.linalg.lstsq(a, f, rcond=None)[0]
    np.testing.assert_allclose(m.predict(x), a @ sol, atol=1e-8)
    # eq. 4.4 residuals are orthogonal to the regressors
    np.testing.assert_allclose(a.T @ (f - m.predict(x)), 0, atol=1e-6)


def _low_rank_pixels(rng, n, d, dtype):
    """Pixels with a large common offset, 4 strong modes and noise (as registered textures)."""
    return (100 + rng.normal(size=(n, 4)) @ rng.normal(size=(4, d)) * 5 + rng.normal(size=(n, d))).astype(dtype)


@settings(max_examples=20, deadline=None)
@given(st.integers(8, 40), st.integers(5, 120), st.floats(0.8, 0.999), st.integers(0, 2**32 - 1))
def test_gram_shortcut_equals_plain_fit(n, d, keep, seed):
    rng = np.random.default_rng(seed)
    x = _low_rank_pixels(rng, n, d, np.float32)
    f = rng.normal(size=(n, 3))
    test = np.sort(rng.choice(n, size=max(1, n // 4), replace=False))
    train = np.setdiff1d(np.arange(n), test)
    fac = EigenNail(variance_kept=keep)
    fast = fac.fit_predict(fac.prepare(x), train, test, f[train])
    plain = fac.fit(x[train], f[train]).predict(x[test])
    np.testing.assert_allclose(fast, plain, rtol=1e-6, atol=1e-6 * (1 + np.abs(plain).max()))


@settings(max_examples=20, deadline=None)
@given(st.integers(8, 300), st.integers(5, 200), st.floats(0.8, 0.999), st.integers(0, 2**32 - 1))
def test_fit_from_the_validation_gram_equals_the_plain_fit(n, d, keep, seed):
    rng = np.random.default_rng(seed)
    x = _low_rank_pixels(rng, n, d, np.float16)
    f = rng.normal(size=(n, 3)) + x[:, :3].astype(float) * 0.01
    fac = EigenNail(variance_kept=keep)
    fast = fac.fit_prepared(fac.prepare(x), x, f)
    plain = fac.fit(x, f)
    assert fast.n_components == plain.n_components
    scale = 1 + np.abs(plain.predict(x)).max()
    np.testing.assert_allclose(fast.predict(x), plain.predict(x), rtol=1e-6, atol=1e-7 * scale)
    for key in ("fx", "fy", "fz"):
        p = plain.maps()[key]
        np.testing.assert_allclose(fast.maps()[key], p, rtol=1e-6, atol=1e-7 * (1 + np.abs(p).max()))
    np.testing.assert_allclose(fast.mean, plain.mean, rtol=1e-12)


def test_errors():
    with pytest.raises(ValueError, match=r"F must be \(5, 3\)"):
        EigenNail().fit(np.zeros((5, 4)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="X must be"):
        EigenNail().fit(np.zeros(5), np.zeros((5, 3)))
    x, f = _planted(n=20, d=30)
    m = EigenNail().fit(x, f)
    with pytest.raises(ValueError, match="fitted on 30"):
        m.predict(np.zeros((2, 31)))


def test_gram_shortcut_rank_deficient_keep_all():
    # fewer pixels than images and all variance kept: round-off directions must not blow up
    rng = np.random.default_rng(5)
    x = rng.normal(size=(50, 6)) + 100
    f = x[:, :3] * 2 + rng.normal(scale=0.01, size=(50, 3))
    train, test = np.arange(40), np.arange(40, 50)
    fac = EigenNail(variance_kept=1.0)
    fast = fac.fit_predict(fac.prepare(x), train, test, f[train])
    plain = fac.fit(x[train], f[train]).predict(x[test])
    np.testing.assert_allclose(fast, plain, atol=1e-8)


def test_unfitted_model_says_so():
    with pytest.raises(ValueError, match="not fitted"):
        EigenNail().predict(np.zeros((2, 3)))


def test_save_load_round_trip(tmp_path):
    x, f = _planted(n=40, d=50)
    m = EigenNail(variance_kept=0.95).fit(x, f)
    m.save(tmp_path / "m.npz")
    back = EigenNail.load(tmp_path / "m.npz")
    assert back.variance_kept == 0.95 and back.n_components == m.n_components
    np.testing.assert_array_equal(back.predict(x), m.predict(x))
