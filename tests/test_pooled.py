"""Models that start from other people: the generic frame, the pooled basis and head in inner
products, the adapted head, and leave one subject out against per-subject EigenNail."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fingernail.aam.shape import centre_scale
from fingernail.evaluation.pooled import (PER_SUBJECT, POOLED, DatasetPixels, PooledSettings, compare_pooled,
                                          cross_products, generic_shape, paired_difference, pooled_basis,
                                          ridge_loo_residuals, shrunk_head)


def similarity(shape: np.ndarray, scale: float, theta: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return scale * shape @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


def test_the_generic_shape_is_the_procrustes_mean_at_the_mean_size():
    rng = np.random.default_rng(0)
    base = rng.normal(0, 20, (30, 2))
    scales = [0.8, 1.0, 1.3]
    shapes = [similarity(base, k, rng.uniform(-0.4, 0.4), rng.uniform(-50, 50, 2)) for k in scales]
    g = generic_shape(shapes)
    _, unit, size = centre_scale(g)
    _, base_unit, base_size = centre_scale(base)
    assert size == pytest.approx(np.mean(scales) * base_size)
    # the same shape as each of them up to a similarity: aligned, they coincide
    from fingernail.aam.shape import align_to
    np.testing.assert_allclose(align_to(base, unit), unit, atol=1e-9)


def people(rng: np.random.Generator, n_subjects: int = 6, n: int = 160, m: int = 300, offset: float = 25.0,
           own: float = 0.15) -> list[DatasetPixels]:
    """Data sets whose pixels share one response to force (blanching: a pattern per axis) and
    the same kinds of nuisance (placement, lighting: patterns of random amplitude in every
    image, stronger than the response), with a person's own mean image and a little
    person-specific response, plus noise."""
    shared = rng.normal(0, 1, (3, m)) * 2.0
    nuisance = rng.normal(0, 1, (12, m)) * 6.0
    out = []
    for k in range(n_subjects):
        f = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), -rng.uniform(0.5, 6, n)])
        resp = shared * (1 + own * rng.normal(0, 1, (3, 1))) + own * rng.normal(0, 1, (3, m)) * 2.0
        x = (120 + offset * rng.normal(0, 1, m) + f @ resp + rng.normal(0, 1, (n, 12)) @ nuisance
             + rng.normal(0, 3.0, (n, m)))
        out.append(DatasetPixels(f"S{k + 1:02d}/index_white", f"S{k + 1:02d}", x.astype(np.float16), f))
    return out


def test_inner_products_give_the_pixel_space_pca_of_the_basis():
    rng = np.random.default_rng(1)
    data = people(rng, 3, n=60, m=120)
    cp = cross_products(data, 25, [np.random.default_rng(k) for k in range(3)])
    for d, xb, rows in zip(data, cp.xb, cp.basis_rows):
        assert xb.shape == (60, 75)
        assert np.isin(rows, np.arange(60)).all() and len(rows) == 25
    basis = np.concatenate([d.x[r].astype(np.float64) - d.x.astype(np.float64).mean(axis=0)
                            for d, r in zip(data, cp.basis_rows)])
    np.testing.assert_allclose(cp.bb, basis @ basis.T, rtol=1e-4, atol=1e-2)
    np.testing.assert_allclose(cp.xb[0], data[0].x.astype(np.float64) @ basis.T, rtol=1e-4, atol=1e-1)
    pb = pooled_basis(cp, np.array([1, 2]), [d.forces - d.forces.mean(axis=0) for d in data], 0.99)
    # scores of a vector from its products: its projection on the pixel-space EigenNails
    rows = basis[pb.rows]
    centred = rows - rows.mean(axis=0)
    eigvec = centred.T @ pb.u / np.sqrt(pb.lam)                 # unit-norm EigenNails
    np.testing.assert_allclose(eigvec.T @ eigvec, np.eye(len(pb.lam)), atol=1e-6)
    z = data[0].x[:5].astype(np.float64) - 120.0
    np.testing.assert_allclose(pb.scores(z @ rows.T), z @ eigvec, rtol=1e-6, atol=1e-6)
    # a data set centred on its own mean keeps zero-mean scores (the basis rows' mean drops out)
    own = data[0].x.astype(np.float64)
    own -= own.mean(axis=0)
    np.testing.assert_allclose(pb.scores(own @ rows.T).mean(axis=0), 0, atol=1e-6)
    # the head: least squares on every image of the other data sets, each centred on its own means
    w = np.concatenate([(d.x.astype(np.float64) - d.x.astype(np.float64).mean(axis=0)) @ eigvec for d in data[1:]])
    f = np.concatenate([d.forces - d.forces.mean(axis=0) for d in data[1:]])
    np.testing.assert_allclose(pb.coef, np.linalg.lstsq(w, f, rcond=None)[0], rtol=1e-3, atol=1e-5)


def test_the_adapted_head_is_least_squares_unshrunk_and_the_prior_fully_shrunk():
    rng = np.random.default_rng(3)
    w = rng.normal(0, 1, (80, 5))
    w -= w.mean(axis=0)
    truth = rng.normal(0, 1, (5, 3))
    f = w @ truth + rng.normal(0, 0.05, (80, 3))
    f -= f.mean(axis=0)
    prior = np.zeros((5, 3))
    ls = np.linalg.lstsq(w, f, rcond=None)[0]
    head, alpha = shrunk_head(w, f, prior, [1e-9], 1.0)
    np.testing.assert_allclose(head, ls, atol=1e-6)
    head, _ = shrunk_head(w, f, prior, [1e12], 1.0)
    np.testing.assert_allclose(head, prior, atol=1e-6)
    # leave-one-out prefers little shrinkage when the images carry the head, much when the prior is right
    _, a_data = shrunk_head(w, f, prior, [1e-3, 1e3], 1.0)
    _, a_prior = shrunk_head(w, w @ truth + rng.normal(0, 1.0, (80, 3)), truth, [1e-3, 1e3], 1.0)
    assert a_data == 1e-3 and a_prior == 1e3
    # one image carries no slope: the prior stands
    head, alpha = shrunk_head(w[:1], f[:1], truth, [1.0], 1.0)
    np.testing.assert_array_equal(head, truth)
    assert np.isnan(alpha)
    # its weight is the one refitting without each image, centring included, finds best
    rng2 = np.random.default_rng(9)
    ws = rng2.normal(0, 1, (12, 5)) + 0.3
    fs = ws @ truth + rng2.normal(0, 1.5, (12, 3)) + 1.0
    wc, fc = ws - ws.mean(axis=0), fs - fs.mean(axis=0)
    grid = [0.01, 0.3, 3.0, 30.0, 300.0]

    def brute(a):
        err = []
        for i in range(12):
            keep = np.arange(12) != i
            wk, fk = ws[keep] - ws[keep].mean(axis=0), fs[keep] - fs[keep].mean(axis=0)
            coef = np.linalg.solve(wk.T @ wk + a * np.eye(5), wk.T @ fk)
            err.append(fs[i] - fs[keep].mean(axis=0) - (ws[i] - ws[keep].mean(axis=0)) @ coef)
        return float(np.mean(np.square(err)))

    _, chosen = shrunk_head(wc, fc, np.zeros((5, 3)), grid, 1.0)
    assert chosen == grid[int(np.argmin([brute(a) for a in grid]))]
    uu, sv, _ = np.linalg.svd(wc, full_matrices=False)
    for a in grid:
        assert np.mean(ridge_loo_residuals(uu, sv, fc, a) ** 2) == pytest.approx(brute(a), rel=1e-9)


def test_other_people_lend_a_new_subject_accuracy_when_it_has_few_images():
    rng = np.random.default_rng(4)
    data = people(rng)
    cfg = PooledSettings(counts=(0, 10, 25), n_repeats=2, basis_images=100)
    table = compare_pooled(data, cfg, 7)
    assert set(table["model"]) == {POOLED, PER_SUBJECT}
    assert (table.loc[table["model"] == PER_SUBJECT, "n_images"] >= 3).all()
    mean = table.groupby(["model", "n_images", "whole_pool"])["rms_overall_N"].mean()
    # with 10 images the pooled model, adapted, beats EigenNail fitted on those 10 alone
    assert mean[(POOLED, 10, False)] < 0.7 * mean[(PER_SUBJECT, 10, False)]
    # without any of the subject's images its own mean image is missing: worse than with ten
    assert mean[(POOLED, 0, False)] > mean[(POOLED, 10, False)]
    # the subject's images reach the mean predictor's error only if the model is broken
    f_sd = np.sqrt(np.mean([np.mean(np.var(d.forces, axis=0)) for d in data]))
    assert mean[(POOLED, 25, False)] < 0.5 * f_sd
    tests = paired_difference(table, [10, -1])
    row = tests.set_index("n_images").loc[10]
    assert row["n_subjects"] == 6 and row["pooled_minus_per_subject_N"] < 0 and row["p_t"] < 0.01
    assert row["ci_low_N"] < row["pooled_minus_per_subject_N"] < row["ci_high_N"]


def test_pooling_needs_two_subjects_and_reproduces_itself():
    rng = np.random.default_rng(5)
    data = people(rng, 2, n=60, m=80)
    cfg = PooledSettings(counts=(0, 10), n_repeats=1, basis_images=30)
    a = compare_pooled(data, cfg, 7)
    b = compare_pooled(data, cfg, 7)
    pd.testing.assert_frame_equal(a, b)
    with pytest.raises(ValueError, match="at least two subjects"):
        compare_pooled([data[0], DatasetPixels("S01/thumb_white", "S01", data[1].x, data[1].forces)], cfg, 7)
    with pytest.raises(ValueError, match="counts must be"):
        PooledSettings(counts=(-1,))


def test_the_preannotation_summary_counts_the_clicks_of_images_within_each_tolerance():
    from fingernail.evaluation.pooled import preannotation_summary

    table = pd.DataFrame({"dataset": ["S01/index_white"] * 4 + ["S02/index_white"] * 2,
                          "subject": ["S01"] * 4 + ["S02"] * 2,
                          "contour_rms_px": [0.5, 1.5, 2.5, 8.0, 0.9, 1.1],
                          "landmark_rms_px": [1.0, 3.0, 5.0, 16.0, 1.8, 2.2], "clicks": [38, 40, 36, 38, 30, 30]})
    s = preannotation_summary(table).set_index("dataset")
    a = s.loc["S01/index_white"]
    assert a["n_images"] == 4 and a["clicks"] == 152
    assert a["within_1px"] == 0.25 and a["within_2px"] == 0.5 and a["within_3px"] == 0.75
    assert a["clicks_saved_1px"] == 38 and a["clicks_saved_2px"] == 78 and a["clicks_saved_3px"] == 114
    assert a["contour_rms_median_px"] == pytest.approx(2.0) and a["landmark_rms_median_px"] == pytest.approx(4.0)
    assert s.loc["S02/index_white", "clicks_saved_1px"] == 30
