"""Shape model: generalised Procrustes alignment and PCA (§3.4.3, B.3).

Shapes are ``(n, 2)`` arrays of ``(x, y)``; shape vectors are flattened ``(x1, y1, x2, …)``
(B.16 lists all y then all x; the order is a permutation that changes no PCA result).
"""

from __future__ import annotations

import numpy as np

from fingernail.pca import PCAModel, fit_pca


def centre_scale(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centroid (B.17–B.18), Frobenius scale (B.19) and the centred, unit-scale shape."""
    x = np.asarray(x, dtype=np.float64)
    t = x.mean(axis=0)
    xc = x - t
    s = float(np.sqrt((xc ** 2).sum()))
    if s == 0:
        raise ValueError("degenerate shape: all points coincide")
    return t, xc / s, s


def rotation_onto(x: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation ``R`` (2×2) minimising ``|x @ R − ref|`` for centred shapes (B.20, via the
    SVD of ``x^T ref``). Choice: a reflection is never allowed (det R = +1)."""
    u, _, vt = np.linalg.svd(x.T @ ref)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, d]) @ vt


def align_to(x: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``x`` centred, scaled to unit norm and rotated onto the centred ``ref`` (B.17–B.20)."""
    _, x1, _ = centre_scale(x)
    return x1 @ rotation_onto(x1, ref)


def generalised_procrustes(shapes: np.ndarray, tol: float = 1e-4,
                           max_iter: int = 100) -> tuple[np.ndarray, np.ndarray, int]:
    """Iterative Procrustes alignment (B.3.1).

    The first shape is the initial mean; all shapes are aligned to the mean, the mean is
    re-estimated (B.22) and rescaled to unit norm, until the largest relative change of
    the Procrustes distances (B.21, B.23) is below ``tol`` (0.01 % = 1e-4).

    Returns
    -------
    aligned, mean, iterations
        ``(k, n, 2)`` aligned unit-scale shapes, the ``(n, 2)`` unit-scale mean.
    """
    shapes = np.asarray(shapes, dtype=np.float64)
    _, mean, _ = centre_scale(shapes[0])
    pd = None
    for it in range(1, max_iter + 1):
        aligned = np.stack([align_to(s, mean) for s in shapes])
        pd_new = np.sqrt(((aligned - mean) ** 2).sum(axis=(1, 2)))
        if pd is not None:
            # B.23; distances at round-off level (identical shapes) count as converged
            denom = np.maximum(pd_new, 1e-9)
            if np.max(np.abs((pd_new - pd) / denom)) < tol:
                break
        pd = pd_new
        new_mean = aligned.mean(axis=0)
        # keep the mean's orientation tied to the previous one (no drift)
        _, new_mean, _ = centre_scale(new_mean)
        mean = new_mean @ rotation_onto(new_mean, mean)
    return aligned, mean, it


def similarity_fit(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares similarity ``(a, b, tx, ty)`` with ``dst ≈ [[a, −b], [b, a]] src + t``."""
    src = np.asarray(src, np.float64)
    dst = np.asarray(dst, np.float64)
    ms, md = src.mean(0), dst.mean(0)
    s, d = src - ms, dst - md
    den = (s ** 2).sum()
    a = (s * d).sum() / den
    b = (s[:, 0] * d[:, 1] - s[:, 1] * d[:, 0]).sum() / den
    t = md - np.array([a * ms[0] - b * ms[1], b * ms[0] + a * ms[1]])
    return np.array([a, b, t[0], t[1]])


def apply_similarity(q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``[[a, −b], [b, a]] x + t`` for ``q = (a, b, tx, ty)`` and points ``(n, 2)``."""
    a, b, tx, ty = q
    return np.column_stack([a * x[:, 0] - b * x[:, 1] + tx, b * x[:, 0] + a * x[:, 1] + ty])


def compose(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Similarity ``T_q1 ∘ T_q2`` (apply ``q2`` first)."""
    a1, b1, x1, y1 = q1
    a2, b2, x2, y2 = q2
    return np.array([a1 * a2 - b1 * b2, a1 * b2 + b1 * a2,
                     a1 * x2 - b1 * y2 + x1, b1 * x2 + a1 * y2 + y1])


def invert(q: np.ndarray) -> np.ndarray:
    """Inverse similarity."""
    a, b, tx, ty = q
    d = a * a + b * b
    ai, bi = a / d, -b / d
    return np.array([ai, bi, -(ai * tx - bi * ty), -(bi * tx + ai * ty)])


def fit_shape_model(shapes: np.ndarray, variance_kept: float = 0.99
                    ) -> tuple[PCAModel, np.ndarray, float]:
    """Procrustes-align the training shapes and fit the PCA (3.3–3.4).

    Returns the PCA of the unit-scale aligned shape vectors, the ``(k, n_params)``
    training parameters ``b_s`` and the mean Frobenius size of the training shapes
    (the scale of the model frame, in image pixels).
    """
    shapes = np.asarray(shapes, dtype=np.float64)
    aligned, _, _ = generalised_procrustes(shapes)
    flat = aligned.reshape(len(shapes), -1)
    pca = fit_pca(flat, variance_kept=variance_kept)
    size = float(np.mean([centre_scale(s)[2] for s in shapes]))
    return pca, pca.project(flat), size
