"""Conformal 95 % intervals on every force prediction (beyond the dissertation, which gives
point estimates only).

Split conformal prediction (Vovk, Gammerman & Shafer 2005; Lei et al. 2018) turns errors on
images a model was not fitted on into intervals with a finite-sample guarantee: if the
scores ``a_1 … a_n`` of ``n`` calibration images and a new image's score are exchangeable,
the ``⌈(n+1)(1−α)⌉``-th smallest calibration score ``q`` bounds the new one with probability
at least ``1 − α``.

Scores
    Per axis ``k``: ``a_ik = |F_p,ik − F_m,ik| / σ_i``; jointly ``a_i = ‖F_p,i − F_m,i‖ / σ_i``,
    so the 3-D force lies in a ball of radius ``q σ`` about the prediction. ``σ_i`` is the
    image's difficulty, known at prediction time (normalised conformal prediction,
    Papadopoulos et al. 2011): ``(r_i / r̃)^γ`` with ``r_i`` the AAM's texture residual of
    the image, ``r̃`` the data set's median and ``γ`` = ``difficulty_power`` (0: every image
    alike; registrations without a residual use 0).
Mondrian categories
    The predicted normal force's bin (edges at quantiles of the data set's measured Fz), each
    bin with its own quantiles, so that coverage holds at light and at firm presses alike
    (Vovk 2012). A bin is a function of the prediction, never of the measured force.
Where the scores come from
    The validation already fits every model on 75 % of the images 100 times; each image's
    errors in the splits that held it out are out-of-sample errors of a model fitted on 75 %
    (as jackknife+-after-bootstrap uses them, Kim, Xu & Barber 2020). Two calibrations:

    ``images``
        the 100 random splits: for images like the calibration's, as the validation measures
        (held-out images whose neighbours of the same trajectory were fitted);
    ``placements``
        folds of whole trajectories, never every visit of a grid region in one fold
        (:func:`trajectory_folds`): the finger is lifted and placed again before every
        trajectory, so these errors are those of a placement the model has not seen at
        targets it was fitted near — the case a new session meets.

Coverage, measured honestly (:func:`held_out_coverage`): for each split (fold), the intervals
of its held-out images are calibrated on the scores the *other* splits gave the images this
split did not hold out, so no image's own error calibrates its interval.

Written here rather than taken from crepes or MAPIE: the calibration itself is a rank per bin
(a few lines), the scores come from the validation's own splits (MAPIE refits scikit-learn
estimators; these models are not, and their validation shortcut would be lost), and the
leave-split-out check of coverage has no counterpart there; crepes would add scikit-learn.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

ALPHA = 0.05
"""Miscoverage: 95 % intervals."""

AXES = ("fx", "fy", "fz")
COLUMNS = (*AXES, "3d")
"""The four intervals of a prediction: one per axis and the 3-D ball."""

CALIBRATIONS = ("images", "placements")
N_BINS = 3
"""Mondrian bins of the predicted Fz (fewer when a data set is small: :func:`usable_bins`)."""
MIN_PER_BIN = 50
"""Images per bin a data set needs for each of its bins (a 95 % quantile needs ≥ 19 scores;
the placements' folds leave out a ninth of them)."""


def conformal_quantile(scores: np.ndarray, alpha: float = ALPHA, axis: int = 0) -> np.ndarray:
    """The ``⌈(n+1)(1−α)⌉``-th smallest of ``n`` scores along ``axis`` (inf when ``n`` is too small)."""
    s = np.sort(np.asarray(scores, np.float64), axis=axis)
    n = s.shape[axis]
    k = math.ceil((n + 1) * (1 - alpha))
    if k > n or n == 0:
        shape = list(s.shape)
        del shape[axis]
        return np.full(shape, np.inf)
    return np.take(s, k - 1, axis=axis)


def usable_bins(n_images: int, n_bins: int = N_BINS, min_per_bin: int = MIN_PER_BIN) -> int:
    """How many Mondrian bins a data set of ``n_images`` can fill (at least one)."""
    return int(max(1, min(n_bins, n_images // min_per_bin)))


def fz_bin_edges(fz: np.ndarray, n_bins: int) -> np.ndarray:
    """``n_bins − 1`` inner edges at equal-count quantiles of the measured normal forces."""
    if n_bins <= 1:
        return np.zeros(0)
    return np.quantile(np.asarray(fz, np.float64), np.arange(1, n_bins) / n_bins)


def bin_of(pred_fz: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The Mondrian bin of each predicted normal force (0 … len(edges)); NaN goes to bin 0."""
    return np.digitize(np.nan_to_num(np.asarray(pred_fz, np.float64)), edges).astype(np.int64)


def difficulty(residual: np.ndarray | None, scale: float, power: float, n: int) -> np.ndarray:
    """``σ = (r / r̃)^γ`` per image (ones without residuals, for ``γ = 0`` or a non-positive scale)."""
    if residual is None or power == 0 or not np.isfinite(scale) or scale <= 0:
        return np.ones(n)
    r = np.asarray(residual, np.float64)
    sigma = np.power(np.clip(r, 1e-12, None) / scale, power)
    return np.where(np.isfinite(sigma), sigma, 1.0)


def scores(errors: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Nonconformity scores ``(…, 4)``: ``|e_k| / σ`` per axis, then ``‖e‖ / σ``."""
    e = np.asarray(errors, np.float64)
    a = np.concatenate([np.abs(e), np.linalg.norm(e, axis=-1, keepdims=True)], axis=-1)
    return a / np.asarray(sigma, np.float64)[..., None]


def _bin_quantiles(a: np.ndarray, bins: np.ndarray, n_bins: int, alpha: float) -> np.ndarray:
    """``(n_bins, 4)`` conformal quantiles of scores ``a`` ``(m, 4)`` within each bin."""
    return np.stack([conformal_quantile(a[bins == b], alpha) for b in range(n_bins)])


@dataclass(frozen=True)
class IntervalCalibration:
    """What a fitted model needs to give each prediction its intervals.

    Attributes
    ----------
    kind
        ``images`` or ``placements`` (module docstring).
    alpha
        Miscoverage (0.05: 95 % intervals).
    edges
        Inner edges of the predicted-Fz bins [N].
    quantiles
        ``(n_bins, 4)`` score quantiles per bin: Fx, Fy, Fz, 3-D.
    residual_scale
        ``r̃``, the calibration images' median texture residual (NaN without residuals).
    difficulty_power
        ``γ`` of ``σ = (r / r̃)^γ``.
    n_scores
        ``(n_bins,)`` calibration scores per bin.
    """

    kind: str
    alpha: float
    edges: np.ndarray
    quantiles: np.ndarray
    residual_scale: float
    difficulty_power: float
    n_scores: np.ndarray

    def halfwidths(self, pred: np.ndarray, residual: np.ndarray | float | None = None) -> np.ndarray:
        """``(m, 4)`` half-widths [N] of the Fx, Fy, Fz intervals and the 3-D ball's radius for
        predictions ``pred`` ``(m, 3)`` of images with texture residuals ``residual``."""
        pred = np.atleast_2d(np.asarray(pred, np.float64))
        r = None if residual is None else np.broadcast_to(np.asarray(residual, np.float64), (pred.shape[0],))
        sigma = difficulty(r, self.residual_scale, self.difficulty_power, pred.shape[0])
        return self.quantiles[bin_of(pred[:, 2], self.edges)] * sigma[:, None]

    def to_meta(self) -> dict[str, Any]:
        """The calibration as model-file meta entries (``interval_<kind>_…``)."""
        p = f"interval_{self.kind}_"
        return {p + "alpha": self.alpha, p + "edges": self.edges, p + "quantiles": self.quantiles,
                p + "residual_scale": self.residual_scale, p + "difficulty_power": self.difficulty_power,
                p + "n_scores": self.n_scores}

    @classmethod
    def from_meta(cls, meta: Mapping[str, Any], kind: str) -> "IntervalCalibration | None":
        """The calibration ``kind`` stored in a model file's meta, or None if it has none."""
        p = f"interval_{kind}_"
        if p + "quantiles" not in meta:
            return None
        return cls(kind=kind, alpha=float(meta[p + "alpha"]), edges=np.atleast_1d(np.asarray(meta[p + "edges"], float)),
                   quantiles=np.atleast_2d(np.asarray(meta[p + "quantiles"], float)),
                   residual_scale=float(meta[p + "residual_scale"]),
                   difficulty_power=float(meta[p + "difficulty_power"]),
                   n_scores=np.atleast_1d(np.asarray(meta[p + "n_scores"], np.int64)))


def _prepared(errors: np.ndarray, f: np.ndarray, residual: np.ndarray | None, power: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """Held-out mask ``(S, n)``, predictions ``(S, n, 3)``, scores ``(S, n, 4)``, ``r̃`` and ``σ``."""
    errors = np.asarray(errors, np.float64)
    if errors.ndim != 3 or errors.shape[2] != 3:
        raise ValueError(f"errors must be (n_splits, n_images, 3), got {errors.shape}")
    n = errors.shape[1]
    f = np.asarray(f, np.float64)
    if f.shape != (n, 3):
        raise ValueError(f"forces must be ({n}, 3), got {f.shape}")
    held = np.isfinite(errors).all(axis=2)
    scale = float(np.nanmedian(residual)) if residual is not None and np.isfinite(residual).any() else float("nan")
    sigma = difficulty(residual, scale, power, n)
    return held, errors + f[None], scores(np.nan_to_num(errors), sigma[None, :]), scale, sigma


def calibrate(errors: np.ndarray, f: np.ndarray, kind: str, residual: np.ndarray | None = None,
              difficulty_power: float = 0.0, n_bins: int = N_BINS, alpha: float = ALPHA) -> IntervalCalibration:
    """The calibration a model fitted on every image uses: all held-out scores pooled.

    Parameters
    ----------
    errors
        ``(S, n, 3)`` errors ``F_p − F_m`` of each split's held-out images, NaN where a split
        fitted the image (:attr:`fingernail.evaluation.validation.ValidationResult.split_errors`).
    f
        ``(n, 3)`` measured forces (they place the bin edges and, with the errors, the
        predictions that choose each score's bin).
    kind
        ``images`` (random splits) or ``placements`` (folds of trajectories).
    residual
        ``(n,)`` texture residuals of the registration, or None.
    difficulty_power, n_bins, alpha
        ``γ``, the bins wanted (:func:`usable_bins` may lower them) and the miscoverage.
    """
    if kind not in CALIBRATIONS:
        raise ValueError(f"kind must be one of {CALIBRATIONS}, got {kind!r}")
    held, pred, a, scale, _ = _prepared(errors, f, residual, difficulty_power if residual is not None else 0.0)
    k = usable_bins(f.shape[0], n_bins)
    edges = fz_bin_edges(f[:, 2], k)
    bins = bin_of(pred[..., 2], edges)
    q = _bin_quantiles(a[held], bins[held], k, alpha)
    counts = np.bincount(bins[held], minlength=k)
    return IntervalCalibration(kind, float(alpha), edges, q, scale,
                               float(difficulty_power if residual is not None else 0.0), counts)


@dataclass(frozen=True)
class Coverage:
    """Held-out coverage of one data set's intervals (:func:`held_out_coverage`).

    Attributes
    ----------
    covered
        ``(n, 4)`` per image, the fraction of the splits holding it out whose interval covered
        the measured force (Fx, Fy, Fz, 3-D); NaN for an image never held out.
    halfwidth
        ``(n, 4)`` mean half-width [N] (the 3-D column: the ball's radius).
    n_tested
        ``(n,)`` splits that held each image out.
    """

    covered: np.ndarray
    halfwidth: np.ndarray
    n_tested: np.ndarray

    def summary(self, prefix: str) -> dict[str, float]:
        """``<prefix>_coverage_<fx|fy|fz|3d>`` (over every held-out interval) and
        ``<prefix>_halfwidth_<…>_N`` (their mean)."""
        w = self.n_tested.astype(np.float64)
        ok = w > 0
        out: dict[str, float] = {}
        for j, c in enumerate(COLUMNS):
            cov = float(np.sum(self.covered[ok, j] * w[ok]) / w[ok].sum()) if ok.any() else float("nan")
            hw = float(np.sum(self.halfwidth[ok, j] * w[ok]) / w[ok].sum()) if ok.any() else float("nan")
            out[f"{prefix}_coverage_{c}"] = cov
            out[f"{prefix}_halfwidth_{c}_N"] = hw
        return out

    def columns(self, prefix: str) -> dict[str, np.ndarray]:
        """Per-image columns ``<prefix>_covered_<…>`` and ``<prefix>_halfwidth_<…>_N``."""
        out = {f"{prefix}_covered_{c}": self.covered[:, j] for j, c in enumerate(COLUMNS)}
        out |= {f"{prefix}_halfwidth_{c}_N": self.halfwidth[:, j] for j, c in enumerate(COLUMNS)}
        return out


def held_out_coverage(errors: np.ndarray, f: np.ndarray, residual: np.ndarray | None = None,
                      difficulty_power: float = 0.0, n_bins: int = N_BINS, alpha: float = ALPHA) -> Coverage:
    """How often the intervals cover held-out images, each split calibrated without them.

    For split ``s``, the scores are those the other splits gave the images ``s`` fitted on
    (never the held-out images' own), binned and quantiled as :func:`calibrate` does; the
    intervals of ``s``'s held-out images are then checked against their measured forces.
    Arguments as :func:`calibrate`.
    """
    power = difficulty_power if residual is not None else 0.0
    held, pred, a, _, sigma = _prepared(errors, f, residual, power)
    n_splits, n = held.shape
    k = usable_bins(n, n_bins)
    edges = fz_bin_edges(f[:, 2], k)
    bins = bin_of(pred[..., 2], edges)
    covered_sum = np.zeros((n, 4))
    width_sum = np.zeros((n, 4))
    for s in range(n_splits):
        test = held[s]
        if not test.any():
            continue
        pool = held & ~test[None, :]
        pool[s] = False
        q = _bin_quantiles(a[pool], bins[pool], k, alpha)
        idx = np.flatnonzero(test)
        hw = q[bins[s, idx]] * sigma[idx, None]
        err = np.abs(np.nan_to_num(errors[s, idx]))
        covered_sum[idx] += np.column_stack([err <= hw[:, :3], np.linalg.norm(err, axis=1) <= hw[:, 3]])
        width_sum[idx] += hw
    count = held.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = np.where(count[:, None] > 0, covered_sum / np.maximum(count, 1)[:, None], np.nan)
        wid = np.where(count[:, None] > 0, width_sum / np.maximum(count, 1)[:, None], np.nan)
    return Coverage(cov, wid, count.astype(np.int64))


def trajectory_folds(trajectory: np.ndarray, n_folds: int, rng: np.random.Generator,
                     region: np.ndarray | None = None) -> np.ndarray:
    """``(n_folds, n)`` masks holding out whole trajectories, each image exactly once.

    With ``region`` (per image, the grid region its trajectory visits; the dissertation's
    sessions visit each of 9 regions three times, Table C.1) the trajectories are sorted by
    region in a random order within it and dealt round-robin, so that no fold holds out every
    visit of a region: a held-out trajectory is a new placement of targets the model was fitted
    near, as a new session's are, not a force region it never saw. Without ``region`` they
    are dealt in a random order. With fewer trajectories than folds, one fold per trajectory.
    """
    t = np.asarray(trajectory)
    labels, first = np.unique(t, return_index=True)
    if labels.size < 2:
        raise ValueError(f"need at least 2 trajectories to hold one out, got {labels.size}")
    k = min(n_folds, labels.size)
    key = rng.random(labels.size)
    order = np.lexsort((key, np.asarray(region)[first])) if region is not None else np.argsort(key)
    fold_of_label = np.empty(labels.size, np.int64)
    fold_of_label[order] = np.arange(labels.size) % k
    fold = fold_of_label[np.searchsorted(labels, t)]
    return fold[None, :] == np.arange(k)[:, None]
