"""Groupwise refinement of the training annotations before the AAM is built (beyond §3.4).

A person's clicks place each training contour a pixel or two off the true edge, independently
from image to image (and the interpolation between sparse clicks cuts the curved parts). An AAM
built on them learns that scatter: its mean texture is blurred across the edges and its modes
carry the annotation noise, so the images it registers land about as far from the truth as the
clicks were. Each refinement round fits every training image with the model of the *other*
training images (leave one out, so that an image's own clicks cannot pull its fit back onto
them), starting from its current landmarks, and moves its landmarks ``weight`` of the way to
that fit. The other images' scatter averages out in the model, so the fit is an estimate of
the contour independent of this image's clicks; blending the two estimates with ``weight`` ½
halves the variance of their independent errors (the error falls by about 1/√2). The
dissertation builds the model on the clicks as they are (``rounds = 0``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fingernail.aam.model import AAM
from fingernail.aam.search import FitParams, fit

MIN_MODEL_IMAGES = 3
"""Images each fitting model needs: with two, its leave-one-out reference residual is 0, so no
fit counts as converged and the refinement would move nothing."""


@dataclass(frozen=True)
class RefinedLandmarks:
    """Training landmarks after the refinement.

    Attributes
    ----------
    landmarks
        ``(k, p, 2)`` refined landmarks, in the order of the training images.
    moved_px
        ``(rounds, k)`` RMS distance each image's landmarks moved in each round (0 where its
        leave-one-out fit did not converge and the landmarks stayed).
    converged
        ``(rounds, k)`` whether each image's fit converged (and so moved it).
    """

    landmarks: np.ndarray
    moved_px: np.ndarray
    converged: np.ndarray


def refine_training_landmarks(images: Sequence[np.ndarray], landmarks: np.ndarray,
                              build: Callable[[list[np.ndarray], np.ndarray], AAM], rounds: int,
                              weight: float = 0.5, folds: int | None = None,
                              fit_params: FitParams = FitParams(max_pixels=None)) -> RefinedLandmarks:
    """Leave-one-out groupwise refinement of training landmarks (module docstring).

    Parameters
    ----------
    images
        The training images.
    landmarks
        ``(k, p, 2)`` their landmarks (the smoothed clicks).
    build
        ``build(images, landmarks) -> AAM``: the model of a subset (the same settings as the
        model the refined landmarks are for, without refinement).
    rounds
        Refinement rounds; 0 returns the landmarks unchanged.
    weight
        How far each round moves an image's landmarks towards its leave-one-out fit
        (0 = not at all, 1 = onto the fit).
    folds
        None = leave one out (a model per training image per round); else the training images
        are dealt into this many folds in turn (image i into fold i mod folds) and each fold
        is fitted by the model of the others: ``folds`` models per round instead of k, each
        of fewer images.
    fit_params
        The search of the leave-one-out fits (default: every pixel, as the dissertation
        searches; training images are few).

    Returns
    -------
    RefinedLandmarks
        A fit that does not converge leaves that image's landmarks as they were in that round.
    """
    lm = np.array(landmarks, np.float64, copy=True)
    k = len(images)
    if lm.ndim != 3 or lm.shape[0] != k or lm.shape[2] != 2:
        raise ValueError(f"landmarks must be (k, p, 2) for k = {k} images, got {lm.shape}")
    if rounds < 0 or not 0.0 <= weight <= 1.0:
        raise ValueError(f"rounds must be >= 0 and weight in [0, 1], got {rounds} and {weight}")
    n_folds = k if folds is None else int(folds)
    if rounds > 0 and not can_refine(k, folds):
        raise ValueError(f"refinement of {k} training images with folds={folds}: each model must hold >= "
                         f"{MIN_MODEL_IMAGES} images and folds lie in 2..{k} (see can_refine)")
    fold = np.arange(k) % n_folds
    moved = np.zeros((rounds, k))
    converged = np.zeros((rounds, k), bool)
    for r in range(rounds):
        new = lm.copy()
        for f in range(n_folds):   # one model per fold, of the other folds' images
            others = np.flatnonzero(fold != f)
            model = build([images[i] for i in others], lm[others])
            for j in np.flatnonzero(fold == f):
                result = fit(model, images[j], lm[j], fit_params)
                if not result.converged or not np.all(np.isfinite(result.landmarks)):
                    continue
                converged[r, j] = True
                new[j] = (1.0 - weight) * lm[j] + weight * result.landmarks
                moved[r, j] = float(np.sqrt(np.mean(np.sum((new[j] - lm[j]) ** 2, axis=1))))
        lm = new
    return RefinedLandmarks(landmarks=lm, moved_px=moved, converged=converged)


def can_refine(n_images: int, folds: int | None = None) -> bool:
    """Whether ``n_images`` training images can be refined with ``folds`` (None: leave one out):
    each fitting model must hold at least :data:`MIN_MODEL_IMAGES` images."""
    n_folds = n_images if folds is None else int(folds)
    return 2 <= n_folds <= n_images and n_images - -(-n_images // n_folds) >= MIN_MODEL_IMAGES
