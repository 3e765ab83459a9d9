"""Conformal intervals (fingernail.evaluation.intervals): finite-sample quantiles, held-out
coverage with and without Mondrian bins, the model-file round trip, trajectory folds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.evaluation.intervals import (IntervalCalibration, calibrate, conformal_quantile, held_out_coverage,
                                             trajectory_folds)
from fingernail.evaluation.validation import repeated_random_splits


def test_the_quantile_is_the_ceil_n_plus_one_rank_and_infinite_when_too_few_scores():
    scores = np.arange(1.0, 20.0)               # 19 scores: rank ⌈20 · 0.95⌉ = 19
    assert conformal_quantile(scores, 0.05) == 19.0
    assert conformal_quantile(np.arange(1.0, 41.0), 0.05) == 39.0    # ⌈41 · 0.95⌉ = 39
    assert np.isinf(conformal_quantile(np.arange(1.0, 19.0), 0.05))  # 18 scores cannot give 95 %


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0, 100, allow_nan=False), min_size=1, max_size=60), st.sampled_from([0.05, 0.1, 0.2]))
def test_at_least_one_minus_alpha_of_the_scores_lie_at_or_below_the_quantile(values, alpha):
    q = conformal_quantile(np.array(values), alpha)
    if np.isfinite(q):
        assert np.mean(np.array(values) <= q) >= (1 - alpha) * (len(values) + 1) / len(values) - 1e-12


def _heteroscedastic(n=600, n_splits=100, seed=0):
    """Held-out errors of 100 splits whose spread grows with the measured Fz (3× at firm presses)."""
    rng = np.random.default_rng(seed)
    f = np.column_stack([rng.normal(0, 1, n), rng.normal(0, 1, n), -rng.uniform(0, 6, n)])
    scale = 0.05 + 0.25 * (-f[:, 2] > 4)
    splits = repeated_random_splits(n, n_splits, 0.25, rng)
    errors = np.where(splits[:, :, None], rng.standard_t(4, (n_splits, n, 3)) * scale[None, :, None], np.nan)
    return errors, f, scale


def test_held_out_coverage_is_95_percent_and_the_mondrian_bins_keep_it_at_firm_presses():
    errors, f, scale = _heteroscedastic()
    firm = f[:, 2] < -4.6          # well inside the firmest bin (a bin is chosen by the prediction)
    mondrian = held_out_coverage(errors, f, n_bins=3)
    pooled = held_out_coverage(errors, f, n_bins=1)
    for cov in (mondrian, pooled):
        s = cov.summary("images")
        for c in ("fx", "fy", "fz", "3d"):
            assert 0.93 <= s[f"images_coverage_{c}"] <= 0.97, s
    # a single bin spends its misses on the firm presses; the bins cover them as well
    assert np.nanmean(pooled.covered[firm, 2]) < 0.90
    assert np.nanmean(mondrian.covered[firm, 2]) >= 0.92
    light = f[:, 2] > -3.5
    assert np.nanmean(mondrian.halfwidth[light, 2]) < np.nanmean(pooled.halfwidth[light, 2])


def test_an_image_never_calibrates_its_own_interval():
    """One image with a huge error in every split: it is left uncovered, not covered by itself."""
    errors, f, _ = _heteroscedastic(n=200)
    errors[:, 0, :] = np.where(np.isfinite(errors[:, 0, :]), 50.0, np.nan)
    cov = held_out_coverage(errors, f, n_bins=1)
    assert cov.covered[0, 0] == 0.0 and cov.n_tested[0] > 0


def test_the_calibration_round_trips_through_model_meta_and_sizes_each_prediction():
    errors, f, _ = _heteroscedastic()
    cal = calibrate(errors, f, "images", n_bins=3)
    back = IntervalCalibration.from_meta(cal.to_meta(), "images")
    assert IntervalCalibration.from_meta(cal.to_meta(), "placements") is None
    pred = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -5.5]])
    np.testing.assert_allclose(back.halfwidths(pred), cal.halfwidths(pred))
    light, firm = cal.halfwidths(pred)
    assert firm[2] > 3 * light[2]                  # the firm press's bin is the wide one
    assert firm[3] >= firm[2]                      # the ball's radius bounds each axis


def test_the_difficulty_scales_intervals_with_the_texture_residual():
    errors, f, _ = _heteroscedastic()
    residual = np.full(f.shape[0], 0.1)
    cal = calibrate(errors, f, "images", residual=residual, difficulty_power=1.0, n_bins=1)
    a, b = cal.halfwidths(np.zeros((2, 3)), np.array([0.1, 0.3]))
    np.testing.assert_allclose(b, 3 * a)


def test_trajectory_folds_hold_out_whole_trajectories_once_and_never_every_visit_of_a_region():
    order = "716413515963242457297893688"
    trajectory = np.repeat(np.arange(1, 28), 5)
    region = np.array([int(c) for c in order])[trajectory - 1]
    folds = trajectory_folds(trajectory, 9, np.random.default_rng(1), region)
    assert folds.shape == (9, trajectory.size)
    assert (folds.sum(axis=0) == 1).all()                          # each image held out once
    for fold in folds:
        held = np.unique(trajectory[fold])
        assert all(fold[trajectory == t].all() for t in held)       # whole trajectories
        assert len(held) == 3 and len(set(region[fold])) == 3        # three regions, one visit each
    with pytest.raises(ValueError, match="at least 2 trajectories"):
        trajectory_folds(np.ones(5), 9, np.random.default_rng(0))
