"""Repeated random validation splits (dissertation §3.7, §4.5.1.2).

100 times, 25 % of a data set's images are held out, the model is fitted on the other
75 % and predicts the held-out forces. The validation error of image ``j`` in one split
is ``e_j = F_p,j − F_m,j``; per image, the errors are averaged over the splits that held
it out ("the mean validation error for each image is calculated to estimate the 'true'
validation error for each image"), and the data set's RMS is taken over those per-image
means — per force direction, and ``overall`` pooled over the three directions (so it is on
the same per-direction scale as fig. 3.23's "overall RMS error of 0.55 N"). The RMS of the
per-image error magnitudes ``|ē_j|`` is reported as well (``rms_magnitude``).

An image no split held out has NaN errors and ``held_out_count == 0``; it is counted in
``n_never_held_out`` and excluded from the RMS, never silently. A model may decline to
predict an image (NaN forces: the Linearized Sigmoid Model leaves out an image with too few
pixels inside their saturation limits); such a split does not count as holding the image
out, and the declined predictions are counted (``unpredicted_count``, ``n_unpredicted``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from fingernail.progress import progress as progress_bar

from fingernail.models.base import ForceModel
from fingernail.seeds import derive_rng


def repeated_random_splits(
    n: int,
    n_splits: int = 100,
    validation_fraction: float = 0.25,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Validation masks of repeated random splits.

    Parameters
    ----------
    n
        Number of images.
    n_splits
        Number of validation experiments (§3.7: one hundred).
    validation_fraction
        Fraction held out per split (§4.5.1.2: 25 %); ``round(fraction · n)`` images,
        at least 1 and at most ``n − 2`` (so at least two training images remain).
    rng
        Required source of randomness (same state → same splits).

    Returns
    -------
    ndarray of bool
        ``(n_splits, n)``; ``True`` marks the images held out for validation in that split.
    """
    if rng is None:
        raise ValueError("rng is required: pass a numpy.random.Generator (splits must be seeded)")
    if n < 3:
        raise ValueError(f"need at least 3 images to split, got {n}")
    if n_splits < 1:
        raise ValueError(f"n_splits must be >= 1, got {n_splits}")
    if not 0 < validation_fraction < 1:
        raise ValueError(f"validation_fraction must be in (0, 1), got {validation_fraction}")
    n_val = int(min(max(round(validation_fraction * n), 1), n - 2))
    # one uniform key per image and split; the n_val smallest keys are held out
    order = np.argsort(rng.random((n_splits, n)), axis=1)
    mask = np.zeros((n_splits, n), dtype=bool)
    np.put_along_axis(mask, order[:, :n_val], True, axis=1)
    return mask


def dataset_splits(study_seed: int, session_id: str, n: int, n_splits: int = 100,
                   validation_fraction: float = 0.25, tag: str = "validation_splits") -> np.ndarray:
    """The validation masks of one data set, shared by every model validated on it.

    Seeded by the study seed, the session and ``tag`` only (never the model), so every
    model of a data set sees the same splits and is compared image for image.
    """
    return repeated_random_splits(n, n_splits, validation_fraction, derive_rng(study_seed, session_id, tag))


def kept_image_splits(study_seed: int, session_id: str, n_images: int, numbers: np.ndarray | list[int],
                      n_splits: int = 100, validation_fraction: float = 0.25,
                      tag: str = "validation_splits") -> np.ndarray:
    """The data set's splits drawn over all its ``n_images`` images (numbered 1 … n in capture
    order), restricted to the images ``numbers`` a registration kept.

    Registrations of one data set may set aside different images (a finger outside the frame);
    drawn this way, an image is held out by the same splits whichever registration it is
    validated through, so that registrations are compared image for image on the images all of
    them kept. With nothing set aside this is :func:`dataset_splits` of the data set.
    """
    cols = np.asarray(numbers, dtype=np.int64) - 1
    if cols.size and (cols.min() < 0 or cols.max() >= n_images or np.unique(cols).size != cols.size):
        raise ValueError(f"image numbers must be distinct and within 1..{n_images}")
    return dataset_splits(study_seed, session_id, n_images, n_splits, validation_fraction, tag)[:, cols]


@dataclass(frozen=True)
class ValidationResult:
    """Outcome of :func:`validate` on one data set.

    Attributes
    ----------
    mean_error
        ``(n, 3)`` per-image mean signed error ``F_p − F_m`` (N) over the splits that held
        the image out; NaN rows for images never held out.
    held_out_count
        ``(n,)`` how many splits held each image out.
    split_rms
        ``(n_splits, 3)`` RMS error of the held-out images within each split (secondary).
    rms
        ``(3,)`` RMS over images of ``mean_error`` per direction (Fx, Fy, Fz).
    overall
        RMS pooled over images and the three directions.
    rms_magnitude
        RMS over images of ``|mean_error_j|``.
    split_errors
        ``(n_splits, n, 3)`` each split's errors of its held-out images, NaN for the images it
        fitted (what conformal intervals are calibrated on: :mod:`fingernail.evaluation.intervals`).
    unpredicted_count
        ``(n,)`` how many splits held the image out but got no prediction (the model declined).
    """

    mean_error: np.ndarray
    held_out_count: np.ndarray
    split_rms: np.ndarray
    rms: np.ndarray
    overall: float
    rms_magnitude: float
    split_errors: np.ndarray | None = None
    unpredicted_count: np.ndarray | None = None

    @property
    def n_never_held_out(self) -> int:
        return int((self.held_out_count == 0).sum())

    @property
    def n_unpredicted(self) -> int:
        """Held-out predictions the model declined, over all splits and images."""
        return 0 if self.unpredicted_count is None else int(self.unpredicted_count.sum())

    def to_frame(self) -> pd.DataFrame:
        """Per-image table: ``image_index, err_fx_N, err_fy_N, err_fz_N, err_mag_N, held_out_count,
        unpredicted_count`` (the splits that held the image out but got no prediction)."""
        e = self.mean_error
        unpredicted = (self.unpredicted_count if self.unpredicted_count is not None
                       else np.zeros(e.shape[0], np.int64))
        return pd.DataFrame({
            "image_index": np.arange(e.shape[0], dtype=np.int64),
            "err_fx_N": e[:, 0], "err_fy_N": e[:, 1], "err_fz_N": e[:, 2],
            "err_mag_N": np.linalg.norm(e, axis=1),
            "held_out_count": self.held_out_count,
            "unpredicted_count": unpredicted,
        })

    def summary(self) -> dict[str, float]:
        """Data-set figures: ``rms_fx_N, rms_fy_N, rms_fz_N, rms_overall_N, rms_mag_N,
        n_never_held_out, n_unpredicted``."""
        return {"rms_fx_N": float(self.rms[0]), "rms_fy_N": float(self.rms[1]),
                "rms_fz_N": float(self.rms[2]), "rms_overall_N": self.overall,
                "rms_mag_N": self.rms_magnitude, "n_never_held_out": self.n_never_held_out,
                "n_unpredicted": self.n_unpredicted}


def _aggregate(f: np.ndarray, splits: np.ndarray, err_sum: np.ndarray,
               split_rms: np.ndarray, split_errors: np.ndarray | None = None,
               unpredicted: np.ndarray | None = None) -> ValidationResult:
    count = splits.sum(axis=0).astype(np.int64)
    if unpredicted is not None:
        count = count - unpredicted
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_err = np.where(count[:, None] > 0, err_sum / np.maximum(count, 1)[:, None], np.nan)
    ok = count > 0
    if ok.any():
        e = mean_err[ok]
        rms = np.sqrt(np.mean(e ** 2, axis=0))
        overall = float(np.sqrt(np.mean(e ** 2)))
        rms_mag = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
    else:
        rms, overall, rms_mag = np.full(3, np.nan), float("nan"), float("nan")
    return ValidationResult(mean_error=mean_err, held_out_count=count, split_rms=split_rms,
                            rms=rms, overall=overall, rms_magnitude=rms_mag, split_errors=split_errors,
                            unpredicted_count=unpredicted)


def validate(
    model: ForceModel,
    x: np.ndarray,
    f: np.ndarray,
    splits: np.ndarray,
    *,
    progress: bool = True,
    desc: str = "validate",
    use_shortcut: bool = True,
    state: object | None = None,
) -> ValidationResult:
    """Repeated-split validation of a force model.

    Parameters
    ----------
    model
        An unfitted :class:`~fingernail.models.base.ForceModel`: each split fits it on the
        training rows (``model.fit(X_train, F_train)``) and predicts the held-out ones.
        If it also has ``prepare(X, F)`` and ``fit_predict(state, train, test, F_train)``
        (e.g. :class:`fingernail.models.EigenNail`, whose state is the Gram matrix) and
        ``use_shortcut`` is true, that path is used: ``prepare`` once, then per split only
        small ``n × n`` algebra.
    x
        ``(n, d)`` pixel (or parameter) matrix.
    f
        ``(n, 3)`` measured forces.
    splits
        ``(n_splits, n)`` boolean validation masks from :func:`repeated_random_splits`.
    progress
        Show a tqdm bar over splits.
    desc
        Label of the bar.
    use_shortcut
        Set False to force the plain fit/predict path (for checking the shortcut).
    state
        A precomputed ``prepare`` result of these rows (e.g. a block of a larger Gram
        matrix), used instead of calling ``prepare``.

    Returns
    -------
    ValidationResult
    """
    x = np.asarray(x)
    f = np.asarray(f, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"X must be (n_images, n_features), got shape {x.shape}")
    n = x.shape[0]
    if f.shape != (n, 3):
        raise ValueError(f"F must be ({n}, 3) to match X, got shape {f.shape}")
    splits = np.asarray(splits)
    if splits.dtype != bool or splits.ndim != 2 or splits.shape[1] != n:
        raise ValueError(f"splits must be a boolean (n_splits, {n}) mask, got {splits.dtype} {splits.shape}")
    shortcut = use_shortcut and hasattr(model, "prepare") and hasattr(model, "fit_predict")
    if shortcut and state is None:
        state = model.prepare(x, f)
    err_sum = np.zeros((n, 3))
    split_rms = np.empty((splits.shape[0], 3))
    split_errors = np.full((splits.shape[0], n, 3), np.nan)
    unpredicted = np.zeros(n, np.int64)
    for s, val_mask in enumerate(progress_bar(splits, desc=desc, unit="split", disable=not progress, leave=False)):
        test = np.flatnonzero(val_mask)
        train = np.flatnonzero(~val_mask)
        if shortcut:
            pred = model.fit_predict(state, train, test, f[train])
        else:
            pred = model.fit(x[train], f[train]).predict(x[test])
        e = np.asarray(pred, dtype=np.float64) - f[test]
        made = np.isfinite(e).all(axis=1)      # a declined prediction is NaN (counted, not held out)
        unpredicted[test[~made]] += 1
        test, e = test[made], e[made]
        err_sum[test] += e
        split_errors[s, test] = e
        split_rms[s] = np.sqrt(np.mean(e ** 2, axis=0)) if test.size else np.nan
    return _aggregate(f, splits, err_sum, split_rms, split_errors, unpredicted)
