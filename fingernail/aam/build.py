"""Building an AAM from training images and landmarks (§3.4.3–3.4.6)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from fingernail.aam.appearance import fit_appearance, shape_weight
from fingernail.aam.model import AAM, AAMParams, Level
from fingernail.aam.refinement import MIN_MODEL_IMAGES, can_refine, refine_training_landmarks
from fingernail.aam.search import _Evaluator, pyramid, search_pyramid, shape_from_bs
from fingernail.aam.shape import compose, fit_shape_model, similarity_fit
from fingernail.aam.texture import CHANNELS, normalise_set
from fingernail.aam.warp import Frame, make_frame, signed_areas, triangulate
from fingernail.landmarks.contours import Landmarks
from fingernail.pca import fit_pca, n_components_for

log = logging.getLogger("fingernail")


def _loo_residual(gn: np.ndarray, variance_kept: float) -> float:
    """Median relative residual of each training texture reconstructed by a texture PCA
    of the others (the residual a well-registered new image can expect).

    Every leave-one-out PCA comes from the ``k × k`` Gram matrix of the textures, computed once
    (the small-sample trick of :func:`fingernail.pca.fit_pca`, with the left-out texture's
    projections and norms as Gram entries): the same residuals as fitting each PCA to the
    textures themselves, to rounding, without ``k`` passes over the pixels."""
    k = len(gn)
    if k < 3:
        return 0.0
    x = np.asarray(gn, np.float64)
    gram = x @ x.T
    out = []
    for i in range(k):
        s = np.delete(np.arange(k), i)
        n = k - 1
        g_ss, g_si = gram[np.ix_(s, s)], gram[s, i]
        h = np.eye(n) - 1.0 / n
        mean_dot = g_ss.sum(axis=1) / n          # x_j · mean of the others, j among them
        mean_sq = g_ss.sum() / n ** 2            # |mean|²
        ev, u = np.linalg.eigh(h @ g_ss @ h)     # centred Gram of the others (× (n − 1))
        order = np.argsort(ev)[::-1]
        ev, u = ev[order], u[:, order]
        total = float(np.clip(ev, 0, None).sum())
        m = min(n_components_for(ev, variance_kept) if total > 0 else 0, n - 1)
        ev, u = np.clip(ev[:m], 1e-300, None), u[:, :m]
        # centred data · (x_i − mean) and · mean, then their coefficients on the unit components
        a = h @ (g_si - mean_dot)
        b = h @ mean_dot
        coef_y, coef_mean = (u.T @ a) / np.sqrt(ev), (u.T @ b) / np.sqrt(ev)
        y_sq = gram[i, i] - 2.0 * float(g_si.sum()) / n + mean_sq
        residual_sq = max(y_sq - float(coef_y @ coef_y), 0.0)
        rec_sq = mean_sq + 2.0 * float(coef_mean @ coef_y) + float(coef_y @ coef_y)
        out.append(np.sqrt(residual_sq) / np.sqrt(max(rec_sq, 1e-300)))
    return float(np.median(out))


def build_aam(images: Sequence[np.ndarray], landmarks: Sequence[np.ndarray | Landmarks],
              channel: str = "rgb", params: AAMParams = AAMParams(),
              n_finger: int | None = None,
              finger_segments: tuple[tuple[int, int], ...] | None = None) -> AAM:
    """Build shape, texture, appearance and search models (§3.4.3–3.4.6).

    Parameters
    ----------
    images
        Training images, ``(H, W, 3)`` RGB.
    landmarks
        Their smoothed landmarks: :class:`~fingernail.landmarks.contours.Landmarks` or ``(n, 2)``
        arrays (then ``n_finger`` is required; finger landmarks first).
    channel
        ``rgb`` (standard), ``gray``, ``red``, ``green`` or ``blue``.
    params
        :class:`AAMParams`. With ``refine_rounds`` > 0 the model is built on the training
        landmarks refined groupwise (:func:`fingernail.aam.refinement.refine_training_landmarks`).
    """
    if channel not in CHANNELS:
        raise ValueError(f"unknown channel {channel!r}; expected one of {CHANNELS}")
    if len(images) != len(landmarks) or len(images) < 2:
        raise ValueError(f"need >= 2 images with one landmark set each, got {len(images)} "
                         f"images and {len(landmarks)} landmark sets")
    if isinstance(landmarks[0], Landmarks):
        n_finger = landmarks[0].n_finger
        finger_segments = landmarks[0].finger_segments
        shapes = np.stack([np.asarray(l.points, np.float64) for l in landmarks])
    else:
        if n_finger is None:
            raise ValueError("n_finger is required when landmarks are plain arrays")
        shapes = np.stack([np.asarray(l, np.float64) for l in landmarks])
    if finger_segments is None:
        finger_segments = ((0, n_finger),)
    if shapes.ndim != 3 or shapes.shape[2] != 2:
        raise ValueError(f"landmarks must all be (n, 2) of one n, got {shapes.shape}")
    if params.refine_rounds > 0:
        shapes = _refined(images, shapes, channel, params, n_finger, finger_segments)

    # shape model (§3.4.3)
    shape_pca, b_s, size = fit_shape_model(shapes, params.variance_kept)
    model = AAM(channel=channel, params=params, n_finger=int(n_finger),
                finger_segments=tuple(finger_segments), triangles=np.zeros((0, 3), np.int64),
                shape=shape_pca, size=size)
    mean_model = model.mean_shape
    triangles = triangulate(mean_model, n_finger, finger_segments)  # §3.4.4 repairs
    model.triangles = triangles
    poses = np.stack([similarity_fit(shape_from_bs(model, b), s) for b, s in zip(b_s, shapes)])
    pyrs = [pyramid(model, im, params.levels) for im in images]
    spyrs = [search_pyramid(model, im, params.levels) for im in images]
    ref_sign = np.sign(signed_areas(mean_model, triangles))

    for l in range(params.levels):
        sc = 0.5 ** l
        frame = make_frame(mean_model * sc, triangles, params.margin)
        nch = pyrs[0][l].shape[2]
        # texture model (§3.4.4): warp every training image to the mean shape
        g = np.stack([sample_level_frame(frame, p[l], s * sc) for p, s in zip(pyrs, shapes)])
        g = g.astype(np.float64)
        bad = np.zeros(g.shape, bool)
        for i, s in enumerate(shapes):  # reversed triangles: pixels dropped for that image
            rev = np.sign(signed_areas(s, triangles)) != ref_sign
            if rev.any():
                px = np.isin(frame.tri_of_pixel, np.flatnonzero(rev))
                bad[i] = np.tile(px, nch)
        if bad.any():  # filled with the other images' mean so the vector keeps its length
            fill = np.where(bad, np.nan, g)
            col = np.nanmean(fill, axis=0)
            g = np.where(bad, np.nan_to_num(col)[None, :], g)
        gn, gbar = normalise_set(g)
        tex = fit_pca(gn, variance_kept=params.variance_kept)
        b_g = tex.project(gn)
        r = shape_weight(shape_pca.variances, tex.variances, params.appearance_weight)
        app, c = fit_appearance(b_s, b_g, r, params.variance_kept)
        lv = Level(frame=frame, gbar=gbar, texture=tex, r=r, appearance=app,
                   regression=np.zeros((app.n_components + 4, g.shape[1])),
                   residual_ref=_loo_residual(gn, params.variance_kept))
        model.levels.append(lv)
        lv.regression = _learn_regression(model, l, [p[l] for p in spyrs], c, poses, params)
        lv.__post_init__()
    return model


def _refined(images: Sequence[np.ndarray], shapes: np.ndarray, channel: str, params: AAMParams, n_finger: int,
             finger_segments: tuple[tuple[int, int], ...]) -> np.ndarray:
    """The training landmarks after ``params``' groupwise refinement of the clicks, logged; the
    clicks as they are, with a warning, where the training set is too small for it."""
    k, folds = len(images), params.refine_folds
    if folds is not None and folds > k:   # a fold per image is leave one out
        log.warning("groupwise refinement of the clicks: %d folds for %d training images, so leave one out", folds, k)
        folds = None
    if not can_refine(k, folds):
        log.warning("groupwise refinement of the clicks skipped: %d training images are too few for models of "
                    ">= %d images each (folds %s); the model is built on the clicks as they are", k, MIN_MODEL_IMAGES,
                    folds)
        return shapes
    plain = replace(params, refine_rounds=0)
    refined = refine_training_landmarks(
        images, shapes, lambda ims, lms: build_aam(ims, lms, channel, plain, n_finger, finger_segments),
        params.refine_rounds, params.refine_weight, folds)
    how = "leave one out" if folds is None else f"{folds} folds"
    log.info("groupwise refinement of the clicks (%d rounds, %s): fits converged %s of %d; median RMS move %s px",
             params.refine_rounds, how, ", ".join(str(int(c)) for c in refined.converged.sum(axis=1)), k,
             ", ".join(f"{m:.2f}" for m in np.median(refined.moved_px, axis=1)))
    if not refined.converged.any():
        log.warning("groupwise refinement of the clicks: no fit converged, so no landmark moved")
    return refined.landmarks


def sample_level_frame(frame: Frame, img_l: np.ndarray, lm_l: np.ndarray) -> np.ndarray:
    """Channel-major texture vector of a level image at level landmarks (B.28)."""
    return np.ascontiguousarray(frame.sample(img_l, lm_l).T).ravel()


def _learn_regression(model: AAM, level: int, imgs: list[np.ndarray], c_train: np.ndarray,
                      poses: np.ndarray, params: AAMParams) -> np.ndarray:
    """Regression matrix from residuals to parameter corrections (Cootes 2001 §4).

    Each parameter is displaced systematically (both signs, several sizes) from its known
    value on every training image; the residual gradient ∂r/∂p is the average central
    difference, and the regression is its pseudo-inverse R = (JᵀJ)⁻¹Jᵀ, so that the
    correction is δp = R·r.
    """
    lv = model.levels[level]
    lv.__post_init__()
    kc = lv.appearance.n_components
    sd_c = np.sqrt(np.maximum(lv.appearance.variances, 1e-300))
    tscale = 2.0 ** level
    deltas: list[list[float]] = []
    for j in range(kc):
        deltas.append([d * sd_c[j] for d in params.c_displacements])
    deltas.append(list(params.scale_displacements))
    deltas.append(list(params.rotation_displacements))
    deltas.append([d * tscale for d in params.translation_displacements])
    deltas.append([d * tscale for d in params.translation_displacements])
    m = lv.n_internal
    # one row per parameter (its residual gradient is contiguous in memory), transposed at the end
    jac_t = np.zeros((kc + 4, m))
    diff = np.empty(m)
    for i, img in enumerate(imgs):
        ev = _Evaluator(model, level, img)
        for j in range(kc + 4):
            for d in deltas[j]:
                diff[:] = 0.0
                for sgn in (1.0, -1.0):
                    p = np.zeros(kc + 4)
                    p[j] = sgn * d
                    c = c_train[i] + p[:kc]
                    dq = np.array([1.0 + p[kc], p[kc + 1], p[kc + 2], p[kc + 3]])
                    q = compose(poses[i], dq)
                    r, _ = ev.residual(c, q)
                    diff += sgn * r
                jac_t[j] += diff / (2 * d)
    jac_t /= len(imgs) * np.array([len(x) for x in deltas])[:, None]
    # the Jacobian rows are in the search's internal layout; store channel-major
    # (padding entries are always zero in the residual, so their columns do not matter)
    return np.linalg.pinv(jac_t[:, lv.int_index].T)
