"""The chapter-4 force models: LSM, parameter models, PLS; shared splits; saved models;
size reduction; observability; timing statistics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.evaluation.observability import calibration_matrix, grid_observability, observability_indices
from fingernail.evaluation.reduction import kept_count, reduced_subset, reduced_subsets
from fingernail.evaluation.timing import median_ci, time_predictions
from fingernail.evaluation.validation import dataset_splits, repeated_random_splits, validate
from fingernail.models import MODELS, PLS, LinearizedSigmoid, ParameterModel, load_fitted_model
from fingernail.models.parameters import aam_parameter_features
from fingernail.models.pls import kernel_pls_scores


def _forces(rng, n):
    return np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-6, 0, n)])


def _sigmoid_pixels(rng, f, n_responsive=400, n_flat=200, noise=0.5):
    """Pixels p = 100 + 60 / (1 + exp(−u·(F − F_c) / 1.5)) for random directions u, sigmoids
    centred in the force space (F_c = (0, 0, −3) N), plus flat pixels."""
    u = rng.normal(size=(n_responsive, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    resp = 100 + 60 / (1 + np.exp(-((f - [0.0, 0.0, -3.0]) @ u.T) / 1.5))
    flat = np.full((len(f), n_flat), 120.0)
    x = np.hstack([resp, flat]) + rng.normal(0, noise, (len(f), n_responsive + n_flat))
    return x.astype(np.float32)


def test_lsm_recovers_force_from_sigmoid_pixels_and_drops_flat_ones():
    rng = np.random.default_rng(3)
    f = _forces(rng, 500)
    x = _sigmoid_pixels(rng, f)
    model = LinearizedSigmoid().fit(x[:400], f[:400])
    assert not model.keep[400:].any(), "flat (noise-only) pixels must be rejected"
    assert model.keep[:400].mean() > 0.5, "most sigmoid pixels respond and should be kept"
    assert sum(model.rejected.values()) == x.shape[1] - model.n_kept
    rms = np.sqrt(np.mean((model.predict(x[400:]) - f[400:]) ** 2, axis=0))
    assert np.all(rms < 0.3), rms  # N; the sigmoids' curvature over ±3 N bounds any linear model


def test_lsm_thresholds_follow_their_parameters():
    rng = np.random.default_rng(4)
    f = _forces(rng, 300)
    x = _sigmoid_pixels(rng, f, n_responsive=100, n_flat=20, noise=2.0)
    x[:, :100] += rng.normal(size=(300, 100)).astype(np.float32) * np.linspace(0, 8, 100, dtype=np.float32)
    strict = LinearizedSigmoid(min_correlation=0.93).fit(x, f)
    loose = LinearizedSigmoid(min_correlation=0.5).fit(x, f)
    assert strict.n_kept < loose.n_kept
    # 16-bit images: the 5/255 span threshold scales with the full scale (spans of ~60 are then flat)
    with pytest.raises(ValueError, match="'range': 120"):
        LinearizedSigmoid(full_scale=65535.0, min_correlation=0.0).fit(x, f)
    with pytest.raises(ValueError, match="kept 0 of"):
        LinearizedSigmoid().fit(np.full((50, 10), 100, np.float32) + rng.normal(0, 0.1, (50, 10)).astype(np.float32),
                                f[:50])


def test_lsm_gls_weights_by_residual_variance():
    rng = np.random.default_rng(5)
    f = _forces(rng, 400)
    x = _sigmoid_pixels(rng, f, n_responsive=60, n_flat=0, noise=0.2)
    m = LinearizedSigmoid(weights="residual").fit(x, f)
    q = m.gls_operator
    lw = m.coef / m.variance[:, None]
    np.testing.assert_allclose(q, np.linalg.inv(m.coef.T @ lw) @ lw.T, rtol=1e-10)
    # eq. 4.2 applied by hand equals predict
    p = x[:5, m.keep].astype(np.float64)
    np.testing.assert_allclose(m.predict(x[:5]), (q @ (p - m.offset).T).T, atol=1e-4)
    with pytest.raises(ValueError, match="weights"):
        LinearizedSigmoid(weights="none")


@pytest.mark.parametrize("parameter", ["b_s", "b_g", "c"])
def test_parameter_models_recover_a_known_linear_map(parameter):
    rng = np.random.default_rng(6)
    b = rng.normal(size=(200, 7))
    k_true = rng.normal(size=(7, 3))
    f0 = np.array([0.3, -0.2, -2.0])
    m = ParameterModel(parameter=parameter).fit(b, b @ k_true + f0)
    np.testing.assert_allclose(m.coef, k_true, atol=1e-10)
    np.testing.assert_allclose(m.offset, f0, atol=1e-10)
    assert m.name == {"b_s": "shape_params", "b_g": "texture_params", "c": "appearance_params"}[parameter]


def test_parameter_features_follow_the_image_order_and_refuse_mixed_models():
    import pandas as pd

    reg = pd.DataFrame({"image": [3, 1, 2], "b_s": [[3.0, 3.0], [1.0, 1.0], [2.0, 2.0]]})
    np.testing.assert_array_equal(aam_parameter_features(reg, "b_s", np.array([1, 2, 3]))[:, 0], [1, 2, 3])
    with pytest.raises(ValueError, match=r"no b_s for image\(s\) \[9\]"):
        aam_parameter_features(reg, "b_s", np.array([1, 9]))
    reg.loc[0, "b_s"] = [3.0, 3.0, 3.0]
    with pytest.raises(ValueError, match="different AAMs"):
        aam_parameter_features(reg, "b_s", np.array([1, 2, 3]), source="reg.parquet")


def _explicit_pls2(x, y, a):
    """Reference NIPALS PLS2 on explicit X (weights = leading singular vector of XᵀY)."""
    xm, ym = x.mean(0), y.mean(0)
    xc, yc = x - xm, y - ym
    w_, p_, q_ = [], [], []
    for _ in range(a):
        u, s, vt = np.linalg.svd(xc.T @ yc, full_matrices=False)
        w = u[:, 0]
        t = xc @ w
        tt = t @ t
        p = xc.T @ t / tt
        q = yc.T @ t / tt
        xc = xc - np.outer(t, p)
        yc = yc - np.outer(t, q)
        w_.append(w), p_.append(p), q_.append(q)
    w, p, q = map(np.column_stack, (w_, p_, q_))
    b = w @ np.linalg.solve(p.T @ w, q.T)
    return lambda z: (z - xm) @ b + ym


@pytest.mark.parametrize("a", [1, 3, 6])
def test_kernel_pls_equals_explicit_nipals_pls2(a):
    from fingernail.models.gram import centre_gram_blocks, centred_gram
    from fingernail.models.pls import kernel_pls_dual

    rng = np.random.default_rng(7)
    x = rng.normal(size=(40, 25))
    y = x[:, :3] @ rng.normal(size=(3, 3)) + 0.1 * rng.normal(size=(40, 3))
    ref = _explicit_pls2(x[:30], y[:30], a)
    g = centred_gram(x)
    tr, te = np.arange(30), np.arange(30, 40)
    ktt, ktv = centre_gram_blocks(g, tr, te)
    t, u = kernel_pls_scores(ktt, y[:30] - y[:30].mean(0), a)
    pred = ktv.T @ kernel_pls_dual(ktt, y[:30] - y[:30].mean(0), t, u, a) + y[:30].mean(0)
    np.testing.assert_allclose(pred, ref(x[30:]), atol=1e-8)


def test_pls_chooses_components_on_the_training_split_and_shortcut_matches_fit():
    rng = np.random.default_rng(8)
    f = _forces(rng, 120)
    latent = np.hstack([f, rng.normal(size=(120, 4))])
    x = (latent @ rng.normal(size=(7, 300)) + 0.3 * rng.normal(size=(120, 300))).astype(np.float32)
    m = PLS(max_components=12).fit(x, f)
    assert 3 <= m.n_components <= 12
    splits = repeated_random_splits(120, 4, 0.25, np.random.default_rng(0))
    fast = validate(PLS(max_components=12), x, f, splits, progress=False)
    plain = validate(PLS(max_components=12), x, f, splits, progress=False, use_shortcut=False)
    np.testing.assert_allclose(fast.mean_error, plain.mean_error, atol=1e-4)
    assert fast.overall < 0.2


def test_splits_are_shared_by_every_model_and_seeded():
    a = dataset_splits(11, "S01/index_white", 200)
    b = dataset_splits(11, "S01/index_white", 200)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, dataset_splits(12, "S01/index_white", 200))
    assert not np.array_equal(a, dataset_splits(11, "S02/index_white", 200))
    assert a.shape == (100, 200) and np.all(a.sum(axis=1) == 50)


@pytest.mark.parametrize("name", list(MODELS))
def test_saved_models_predict_as_in_memory_with_their_meta(tmp_path, name):
    rng = np.random.default_rng(9)
    spec = MODELS[name]
    f = _forces(rng, 150)
    x = (_sigmoid_pixels(rng, f, 80, 10) if spec.features != "aam_parameters"
         else f @ rng.normal(size=(3, 6)) + 0.05 * rng.normal(size=(150, 6)))
    fitted = spec.make().fit(x, f)
    path = tmp_path / f"{name}.npz"
    fitted.save(path, meta={"variant": "75_rgb", "channel": spec.channel, "n_features": x.shape[1]})
    back, meta = load_fitted_model(path)
    np.testing.assert_array_equal(back.predict(x[:7]), fitted.predict(x[:7]))
    assert meta["variant"] == "75_rgb" and meta["n_features"] == x.shape[1]


@given(n=st.integers(10, 3000), seed=st.integers(0, 2**31 - 1))
@settings(max_examples=40, deadline=None)
def test_reduction_removes_the_stated_fractions(n, seed):
    fractions = [1 / 6, 1 / 3, 1 / 2, 2 / 3]
    subsets = reduced_subsets(n, fractions, seed, "S01/thumb_green")
    assert subsets[0.0].size == n
    for frac in fractions:
        keep = subsets[frac]
        assert keep.size == max(3, round(n * (1 - frac)))
        assert np.unique(keep).size == keep.size and keep.min() >= 0 and keep.max() < n
        np.testing.assert_array_equal(keep, reduced_subset(n, frac, seed, "S01/thumb_green"))


def test_reduction_matches_the_dissertation_counts():
    # §4.5.2.2: 582 → 485, 388, 291, 194 and 750 → 625, 500, 375, 250
    assert [kept_count(582, f) for f in (1 / 6, 1 / 3, 1 / 2, 2 / 3)] == [485, 388, 291, 194]
    assert [kept_count(750, f) for f in (1 / 6, 1 / 3, 1 / 2, 2 / 3)] == [625, 500, 375, 250]


def test_observability_indices_of_a_known_matrix():
    c = np.diag([4.0, 2.0, 1.0, 0.5])
    o = observability_indices(c)
    assert o["O1"] == pytest.approx(np.prod([4, 2, 1, 0.5]) ** 0.25 / 2.0)
    assert o["O2"] == pytest.approx(0.125) and o["O3"] == pytest.approx(0.5)
    assert o["O4"] == pytest.approx(0.0625) and o["condition_number"] == pytest.approx(8.0)
    rng = np.random.default_rng(1)
    f = _forces(rng, 300)
    assert calibration_matrix(f).shape == (300, 4)
    scaled = grid_observability(f, "force_design_scaled")
    raw = grid_observability(f)
    # scaling the force unit (N → 10 N) changes the raw condition number but not the scaled one
    assert grid_observability(f / 10)["condition_number"] != pytest.approx(raw["condition_number"])
    assert grid_observability(f / 10, "force_design_scaled")["condition_number"] == pytest.approx(
        scaled["condition_number"])
    with pytest.raises(ValueError, match="matrix must be"):
        calibration_matrix(f, "hessian")


def test_median_ci_is_an_order_statistic_interval():
    rng = np.random.default_rng(2)
    cover = 0
    for _ in range(300):
        v = rng.exponential(size=100)
        med, lo, hi = median_ci(v)
        assert lo <= med <= hi
        cover += lo <= np.log(2) <= hi
    assert cover / 300 > 0.92  # nominal 95 %, exact and conservative
    t = time_predictions(lambda z: z.sum(axis=1), np.ones((20, 4)), range(20))
    assert t.seconds.size == 20 and t.ci_low_ms <= t.median_ms <= t.ci_high_ms


def test_the_median_intervals_binomial_quantile_is_scipys():
    from scipy import stats

    from fingernail.evaluation.timing import half_binomial_quantile
    assert half_binomial_quantile(0.025, 100) == 40          # the 100 timed images' 95 % interval
    for q in (0.005, 0.025, 0.05, 0.2, 0.4999):
        for n in range(1, 400):
            assert half_binomial_quantile(q, n) == int(stats.binom.ppf(q, n, 0.5)), (q, n)
    # an exact tie (P(X ≤ 2) = 1/2 for n = 5) is resolved exactly, where SciPy's rounding goes one up
    assert half_binomial_quantile(0.5, 5) == 2
    with pytest.raises(ValueError, match=r"q must be in \[0, 1\]"):
        half_binomial_quantile(1.5, 10)


def test_lsm_validation_shortcut_matches_the_plain_fits():
    rng = np.random.default_rng(10)
    f = _forces(rng, 160)
    x = _sigmoid_pixels(rng, f, n_responsive=1500, n_flat=700, noise=1.0)  # > one pixel chunk
    splits = repeated_random_splits(160, 3, 0.25, np.random.default_rng(2))
    fast = validate(LinearizedSigmoid(), x, f, splits, progress=False)
    plain = validate(LinearizedSigmoid(), x, f, splits, progress=False, use_shortcut=False)
    np.testing.assert_allclose(fast.mean_error, plain.mean_error, atol=1e-4)  # N; float32 downdating


def test_eigennail_files_are_compact_unless_the_eigennails_are_asked_for(tmp_path):
    from fingernail.models import EigenNail

    rng = np.random.default_rng(12)
    f = _forces(rng, 120)
    x = _sigmoid_pixels(rng, f, 300, 20)
    m = EigenNail().fit(x, f)
    m.save(tmp_path / "small.npz")
    m.save(tmp_path / "full.npz", eigennails=True)
    with np.load(tmp_path / "small.npz") as z:
        assert "components" not in z.files and z["weights"].shape == (x.shape[1], 3)
    assert (tmp_path / "small.npz").stat().st_size < (tmp_path / "full.npz").stat().st_size
    small, full = EigenNail.load(tmp_path / "small.npz"), EigenNail.load(tmp_path / "full.npz")
    for back in (small, full):
        np.testing.assert_allclose(back.predict(x[:9]), m.predict(x[:9]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(back.maps()["fz"], m.maps()["fz"])
        assert back.n_components == m.n_components
    np.testing.assert_allclose(full.nail_space(x[:3]), m.nail_space(x[:3]))
    with pytest.raises(ValueError, match="saved without its EigenNails"):
        small.nail_space(x[:3])
    refit = small.fit(x[:100], f[:100])  # a loaded model refits from scratch
    np.testing.assert_allclose(refit.predict(x[:5]), EigenNail().fit(x[:100], f[:100]).predict(x[:5]))


# ------------------------------------------------------------------ the dissertation's readings

def test_lsm_clamps_each_pixel_to_its_saturation_limits_and_leaves_out_images_outside_them():
    rng = np.random.default_rng(21)
    f = _forces(rng, 400)
    x = _sigmoid_pixels(rng, f, n_responsive=200, n_flat=50)
    m = LinearizedSigmoid().fit(x, f)
    kept = np.flatnonzero(m.keep)
    assert np.all(m.low < m.high) and m.low.size == kept.size
    # the limits are the extremes of each pixel's training intensities over its response range
    assert np.all(m.low >= x[:, kept].min(axis=0) - 1e-3) and np.all(m.high <= x[:, kept].max(axis=0) + 1e-3)
    probe = x[:1].copy()
    beyond, at_limit = probe.copy(), probe.copy()
    beyond[0, kept[0]] = m.high[0] + 40.0
    at_limit[0, kept[0]] = m.high[0]
    np.testing.assert_allclose(m.predict(beyond), m.predict(at_limit), atol=1e-9)
    unclamped = LinearizedSigmoid(clamp=False, min_in_range=0.0).fit(x, f)
    assert not np.allclose(unclamped.predict(beyond), unclamped.predict(at_limit))
    # an image with most kept pixels outside their limits is left out (NaN), and counted by validation
    outside = x[:3].copy()
    outside[0, kept] = m.high + 10.0
    pred = m.predict(outside)
    assert np.isnan(pred[0]).all() and np.isfinite(pred[1:]).all()
    assert np.isfinite(LinearizedSigmoid(min_in_range=0.0).fit(x, f).predict(outside)).all()
    assert m.fraction_in_range(outside[:1, m.keep])[0] == 0.0


def test_validation_counts_the_predictions_a_model_declines():
    class Declining:
        """The mean force, declined (NaN) for the images with the largest Fz."""
        def fit(self, x, f):
            self.mean = f.mean(axis=0)
            return self

        def predict(self, x):
            out = np.tile(self.mean, (len(x), 1))
            out[x[:, 0] > 0.8] = np.nan
            return out

    rng = np.random.default_rng(22)
    n = 120
    f = _forces(rng, n)
    x = rng.uniform(0, 1, (n, 2))
    splits = repeated_random_splits(n, 20, 0.25, np.random.default_rng(1))
    r = validate(Declining(), x, f, splits, progress=False)
    declined = (x[:, 0] > 0.8)
    assert r.n_unpredicted == int(splits[:, declined].sum()) > 0
    assert np.all(r.held_out_count[declined] == 0) and np.isnan(r.mean_error[declined]).all()
    np.testing.assert_array_equal(r.held_out_count[~declined], splits[:, ~declined].sum(axis=0))
    assert np.isfinite(r.overall) and r.summary()["n_unpredicted"] == r.n_unpredicted


def test_lsm_intensity_weights_are_each_kept_pixels_variance():
    rng = np.random.default_rng(23)
    f = _forces(rng, 300)
    x = _sigmoid_pixels(rng, f, n_responsive=80, n_flat=10)
    m = LinearizedSigmoid().fit(x, f)
    assert m.weights == "intensity"
    np.testing.assert_allclose(m.variance, x[:, m.keep].astype(np.float64).var(axis=0, ddof=1), rtol=1e-4)
    r = LinearizedSigmoid(weights="residual").fit(x, f)
    assert np.all(r.variance[np.isin(np.flatnonzero(r.keep), np.flatnonzero(m.keep))] > 0)


def test_lsm_squared_weighting_is_the_kernel_of_width_over_root_two():
    # rows multiplied by w minimise Σ w² r²: a Gaussian of σ/√2 (same truncation radius here)
    rng = np.random.default_rng(24)
    f = _forces(rng, 250)
    x = _sigmoid_pixels(rng, f, n_responsive=120, n_flat=20)
    squared = LinearizedSigmoid(local_weighting="squared", kernel_width_N=1.0, neighbour_widths=3.0).fit(x, f)
    narrow = LinearizedSigmoid(kernel_width_N=1 / np.sqrt(2), neighbour_widths=3 * np.sqrt(2)).fit(x, f)
    np.testing.assert_array_equal(squared.keep, narrow.keep)
    np.testing.assert_allclose(squared.coef, narrow.coef, rtol=1e-6)
    from fingernail.models.lsm import lwlr_slope_operator
    assert not np.allclose(lwlr_slope_operator(f, 1.0, 3.0, 5, "squared"), lwlr_slope_operator(f, 1.0, 3.0, 5))
    with pytest.raises(ValueError, match="local_weighting"):
        LinearizedSigmoid(local_weighting="rows")
    # the validation shortcut follows the weighting
    splits = repeated_random_splits(250, 2, 0.25, np.random.default_rng(3))
    fast = validate(squared, x, f, splits, progress=False)
    plain = validate(squared, x, f, splits, progress=False, use_shortcut=False)
    np.testing.assert_allclose(fast.mean_error, plain.mean_error, atol=1e-4)


def _latent_pixels(rng, n, variances, d=300):
    """Pixels ``Z A`` of latent columns with the given variances and orthonormal loadings."""
    z = rng.normal(size=(n, len(variances))) * np.sqrt(variances)
    a = np.linalg.qr(rng.normal(size=(d, len(variances))))[0].T
    return z, (z @ a + 100.0).astype(np.float32)


def test_eigennail_inner_cv_keeps_the_force_components_the_99_percent_rule_drops():
    from fingernail.models import EigenNail, get_model
    from fingernail.models.eigennail import cv_components
    from fingernail.models.gram import centred_gram
    from fingernail.models.pls import inner_folds

    rng = np.random.default_rng(25)
    n = 300
    # one large nuisance (99.5 % of the variance), then three small components carrying the force
    z, x = _latent_pixels(rng, n, [4000.0, 8.0, 6.0, 5.0, 0.5, 0.4])
    f = z[:, 1:4] / np.sqrt([8.0, 6.0, 5.0]) + rng.normal(0, 0.02, (n, 3))
    k, rms = cv_components(centred_gram(x), f, 6, inner_folds(n, 5, 0))
    # at least the nuisance and the three force components; what more it adds is noise-level
    assert k >= 4 and rms[4] < 0.05 < rms[1] and rms[k] <= rms[4]
    rule = EigenNail().fit(x, f)
    assert rule.n_components == 1
    cv = get_model("eigennail_cv").make(variance_kept=0.99)
    fitted = cv.fit(x, f)
    assert fitted.n_components >= 4
    splits = repeated_random_splits(n, 10, 0.25, np.random.default_rng(4))
    by_rule = validate(EigenNail(), x, f, splits, progress=False)
    by_cv = validate(cv, x, f, splits, progress=False)
    by_cv_plain = validate(cv, x, f, splits, progress=False, use_shortcut=False)
    assert by_cv.overall < 0.1 < 0.5 < by_rule.overall
    np.testing.assert_allclose(by_cv.mean_error, by_cv_plain.mean_error, atol=1e-8)
    prepared = cv.fit_prepared(cv.prepare(x), x, f)
    np.testing.assert_allclose(prepared.predict(x[:5]), fitted.predict(x[:5]), atol=1e-8)


def test_eigennail_design_observability_is_that_of_the_nail_space_coordinates():
    from fingernail.evaluation.observability import eigennail_design_matrix
    from fingernail.models import EigenNail

    rng = np.random.default_rng(26)
    n = 200
    variances = [4e5, 1e5, 2.5e4, 4e3]      # 0–255 intensities summed over many pixels
    _, x = _latent_pixels(rng, n, variances)
    model = EigenNail(variance_kept=0.999)
    w = model.training_coordinates(model.prepare(x), np.arange(n))
    np.testing.assert_allclose(np.abs(w), np.abs(EigenNail(variance_kept=0.999).fit(x, np.zeros((n, 3))).nail_space(x)),
                               rtol=1e-6, atol=1e-6)
    o = observability_indices(eigennail_design_matrix(w / 255.0))
    lam = w.var(axis=0, ddof=1)
    # the coordinates are orthogonal with zero mean and the constant column is sqrt(n) long: on the
    # 0–1 scale sqrt(n) lies between their singular values, so I = sqrt(λ_1 / λ_k)
    assert o["n_parameters"] == w.shape[1] + 1
    assert o["condition_number"] == pytest.approx(np.sqrt(lam.max() / lam.min()), rel=1e-6)
    # unlike the force design, it depends on the images: same forces, other pixels, another index
    _, x2 = _latent_pixels(rng, n, [4e5, 1e5, 2e3, 1e3])
    w2 = model.training_coordinates(model.prepare(x2), np.arange(n))
    assert observability_indices(eigennail_design_matrix(w2 / 255.0))["condition_number"] > 1.5 * o["condition_number"]
    with pytest.raises(ValueError, match="coordinates"):
        eigennail_design_matrix(np.ones((3, 5)))


def test_timed_images_are_the_same_for_every_registration_of_a_data_set():
    from fingernail.workflow.evaluate import timed_rows

    numbers = np.arange(1, 301)
    rows = timed_rows(numbers, 100, 7, "S01/index_white", 300)
    assert rows.size == 100 and np.all(np.diff(rows) > 0)
    # a registration that set images aside times the same images where it kept them, and others in their place
    kept = np.setdiff1d(numbers, numbers[rows[:10]])
    rows_kept = timed_rows(kept, 100, 7, "S01/index_white", 300)
    assert rows_kept.size == 100
    shared = np.intersect1d(kept[rows_kept], numbers[rows])
    assert shared.size == 90
    assert not np.array_equal(rows, timed_rows(numbers, 100, 7, "S02/index_white", 300))
    assert timed_rows(numbers[:50], 100, 7, "S01/index_white", 300).size == 50
