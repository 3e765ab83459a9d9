"""Registration error (dissertation §3.5, eqs 3.8–3.9) and landmark error against truth.

Kernel registration error: every image is compared with the weighted average of the
*other* images that are nearby in force space. Eq. 3.8 is the Euclidean force distance
``d_ij``, eq. 3.9 the thresholded Gaussian weight ``w_ij = exp(-½ (d_ij / K)²)`` for
``d_ij <= d_c`` (else 0), with ``K = 0.25 N`` and ``d_c = 2K = 0.5 N``. The per-image error
is the RMS pixel-intensity difference (0–255 scale) between the image and that average.

Per data set (§3.5 "for each subject/finger combination, the overall RMS error is also
found"): ``dataset_rms`` is the RMS over all pixels of all images that have a neighbour,
i.e. ``sqrt(mean_i rms_i²)`` (every image has the same pixel count); the mean of the
per-image values is reported beside it as ``mean_rms``. Images with no neighbour within
``d_c`` get NaN and ``has_neighbour = False``; they are counted, never dropped silently.

A second measure the dissertation could not compute: for simulated sessions, the RMS
distance of the fitted landmarks from the dense true contours
(:func:`landmark_error_vs_truth`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import sparse

from fingernail.io.errors import DataError

KERNEL_WIDTH_N = 0.25  # §3.5: K = 0.25
CUTOFF_N = 0.5  # §3.5: d_c = 2K = 0.5


@dataclass(frozen=True)
class RegistrationError:
    """Kernel registration error of one data set (eqs 3.8–3.9).

    Attributes
    ----------
    rms
        ``(n,)`` per-image RMS pixel difference from the neighbour average (0–255); NaN
        where the image has no neighbour.
    n_neighbours
        ``(n,)`` number of other images within ``d_c``.
    weight_sum
        ``(n,)`` sum of the kernel weights of those neighbours.
    has_neighbour
        ``(n,)`` False for images that could not be evaluated.
    dataset_rms
        RMS over all pixels of all evaluable images (``sqrt(nanmean(rms²))``).
    mean_rms
        Mean of the per-image values over evaluable images.
    pixel_rms
        ``(p,)`` per-pixel RMS difference over the evaluable images (0–255): where in the
        reference frame the registration differs from its force neighbours.
    """

    rms: np.ndarray
    n_neighbours: np.ndarray
    weight_sum: np.ndarray
    has_neighbour: np.ndarray
    dataset_rms: float
    mean_rms: float
    pixel_rms: np.ndarray | None = None

    @property
    def n_isolated(self) -> int:
        """Number of images without any neighbour within ``d_c``."""
        return int((~self.has_neighbour).sum())

    def to_frame(self) -> pd.DataFrame:
        """Per-image table: ``image_index, regerror_rms, n_neighbours, weight_sum, has_neighbour``."""
        return pd.DataFrame({
            "image_index": np.arange(self.rms.size, dtype=np.int64),
            "regerror_rms": self.rms,
            "n_neighbours": self.n_neighbours,
            "weight_sum": self.weight_sum,
            "has_neighbour": self.has_neighbour,
        })


def kernel_weights(forces: np.ndarray, kernel_width_N: float = KERNEL_WIDTH_N,
                   cutoff_N: float = CUTOFF_N) -> sparse.csr_matrix:
    """Sparse ``(n, n)`` matrix of the weights ``w_ij`` of eq. 3.9, zero diagonal.

    Neighbour pairs come from a k-d tree (``query_pairs`` with radius ``d_c``), so the cost
    grows with the number of neighbours, not with ``n²``. Two different images at the same
    force are neighbours with weight 1 (the pair is stored explicitly, not lost as a zero
    distance).
    """
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"forces must be (n, 3) Fx, Fy, Fz in N, got shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise ValueError("forces contain non-finite values")
    if not (kernel_width_N > 0 and cutoff_N >= 0):
        raise ValueError(f"need K > 0 and d_c >= 0, got K={kernel_width_N}, d_c={cutoff_N}")
    from scipy.spatial import cKDTree   # here: importing it costs every workflow job ≈ 0.15 s

    n = f.shape[0]
    pairs = cKDTree(f).query_pairs(r=cutoff_N, output_type="ndarray")  # i < j, d <= r
    if pairs.size:
        d = np.linalg.norm(f[pairs[:, 0]] - f[pairs[:, 1]], axis=1)  # eq. 3.8
        keep = d <= cutoff_N  # the tree's radius test, re-applied on the exact distance
        pairs, d = pairs[keep], d[keep]
    else:
        d = np.zeros(0)
    w = np.exp(-0.5 * (d / kernel_width_N) ** 2)  # eq. 3.9
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]]) if pairs.size else np.zeros(0, np.int64)
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]]) if pairs.size else np.zeros(0, np.int64)
    return sparse.csr_matrix((np.concatenate([w, w]), (rows, cols)), shape=(n, n))


def registration_error(
    textures: np.ndarray,
    forces: np.ndarray,
    *,
    kernel_width_N: float = KERNEL_WIDTH_N,
    cutoff_N: float = CUTOFF_N,
    intensity_max: float = 255.0,
    block_pixels: int = 16384,
) -> RegistrationError:
    """Kernel registration error of every image of a data set (eqs 3.8–3.9).

    Parameters
    ----------
    textures
        ``(n, p)`` registered pixel matrix (images × pixels, all channels concatenated).
        Any numeric dtype; it is processed in float32 column blocks, never copied whole.
    forces
        ``(n, 3)`` measured forces in N.
    kernel_width_N, cutoff_N
        ``K`` and ``d_c`` of eq. 3.9.
    intensity_max
        Full-scale value of ``textures`` (255 for 8-bit, 65535 for 16-bit, 1 for [0, 1]);
        errors are reported on the 0–255 scale of the dissertation.
    block_pixels
        Columns per block, bounding the working memory to about ``3·n·block_pixels`` floats.

    Returns
    -------
    RegistrationError
    """
    g = np.asarray(textures)
    if g.ndim != 2:
        raise ValueError(f"textures must be (n_images, n_pixels), got shape {g.shape}")
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 2 or f.shape != (g.shape[0], 3):
        raise ValueError(f"forces must be ({g.shape[0]}, 3) to match textures, got shape {f.shape}")
    if g.shape[1] == 0:
        raise ValueError("textures have no pixels")
    if intensity_max <= 0:
        raise ValueError(f"intensity_max must be positive, got {intensity_max}")
    n, p = g.shape
    w = kernel_weights(f, kernel_width_N, cutoff_N)
    wsum = np.asarray(w.sum(axis=1)).ravel()
    nnb = np.diff(w.indptr)
    has = nnb > 0
    # row-normalised weights: (W_norm @ G)_i is the weighted average of the others
    inv = np.where(wsum > 0, 1.0 / np.where(wsum > 0, wsum, 1.0), 0.0)
    wn = sparse.diags(inv) @ w
    wn = wn.astype(np.float32)
    sq = np.zeros(n, dtype=np.float64)
    sq_pixel = np.zeros(p, dtype=np.float64)
    step = max(1, int(block_pixels))
    for c0 in range(0, p, step):  # blocks of pixels bound memory; the maths is matrix products
        blk = np.asarray(g[:, c0:c0 + step], dtype=np.float32)
        r = blk - wn @ blk
        sq += np.einsum("ij,ij->i", r, r, dtype=np.float64)
        r = r[has]
        sq_pixel[c0:c0 + step] = np.einsum("ij,ij->j", r, r, dtype=np.float64)
    scale = 255.0 / float(intensity_max)
    rms = np.where(has, np.sqrt(sq / p) * scale, np.nan)
    pixel_rms = np.sqrt(sq_pixel / max(int(has.sum()), 1)) * scale if has.any() else np.full(p, np.nan)
    if has.any():
        dataset_rms = float(np.sqrt(np.mean(rms[has] ** 2)))
        mean_rms = float(np.mean(rms[has]))
    else:
        dataset_rms = mean_rms = float("nan")
    return RegistrationError(rms=rms, n_neighbours=nnb.astype(np.int64), weight_sum=wsum,
                             has_neighbour=has, dataset_rms=dataset_rms, mean_rms=mean_rms, pixel_rms=pixel_rms)


OUTLIER_Z = 3.5
"""An image's kernel registration error is an outlier of its data set above this robust z
(Iglewicz & Hoaglin's modified z-score, 0.6745 (x − median) / MAD)."""


def outlying(rms: np.ndarray, z: float = OUTLIER_Z) -> tuple[np.ndarray, np.ndarray]:
    """Which images' kernel registration errors are outliers within their data set (§3.5: such
    registrations "were investigated and corrected").

    Returns ``(outlier, robust_z)``: the modified z-score of every image (NaN where the image
    has no error) and whether it exceeds ``z`` on the high side — a registration much worse
    than its data set's; unusually good ones are not flagged. With a median absolute deviation
    of 0 no image is flagged.
    """
    x = np.asarray(rms, np.float64)
    ok = np.isfinite(x)
    score = np.full(x.shape, np.nan)
    if ok.sum() >= 3:
        med = np.median(x[ok])
        mad = np.median(np.abs(x[ok] - med))
        if mad > 0:
            score[ok] = 0.6745 * (x[ok] - med) / mad
    return np.nan_to_num(score, nan=-np.inf) > z, score


# ---------------------------------------------------------------------------------------
# landmark error against the true contours (simulated sessions only)


def _pad_polylines(lines: Sequence[np.ndarray] | np.ndarray, closed: bool, what: str) -> np.ndarray:
    """Stack polylines into ``(n, L, 2)`` vertex arrays; a closed loop gets its first vertex
    appended; shorter lines are padded by repeating their last vertex (zero-length
    segments, which cannot change a point-to-polyline distance)."""
    if isinstance(lines, np.ndarray) and lines.dtype != object:
        arr = np.asarray(lines, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[2] != 2 or arr.shape[1] < 1:
            raise ValueError(f"{what} must be (n_images, n_points, 2), got shape {arr.shape}")
        if closed:
            arr = np.concatenate([arr, arr[:, :1]], axis=1)
        return arr
    seq = [np.asarray(c, dtype=np.float64) for c in lines]
    for i, c in enumerate(seq):
        if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 1:
            raise ValueError(f"{what}[{i}] must be an (m, 2) array of points, got shape {c.shape}")
    if closed:
        seq = [np.concatenate([c, c[:1]]) for c in seq]
    L = max((c.shape[0] for c in seq), default=1)
    out = np.empty((len(seq), L, 2))
    for i, c in enumerate(seq):  # ragged input needs one copy per image; the maths is stacked
        out[i, :c.shape[0]] = c
        out[i, c.shape[0]:] = c[-1]
    return out


def point_polyline_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance of each point to a polyline, batched over images.

    Parameters
    ----------
    points
        ``(n, p, 2)``.
    vertices
        ``(n, L, 2)``; segments join consecutive vertices (a single vertex is a point).

    Returns
    -------
    ndarray
        ``(n, p)`` Euclidean distance to the nearest point on any segment.
    """
    a = vertices[:, :-1, :] if vertices.shape[1] > 1 else vertices
    b = vertices[:, 1:, :] if vertices.shape[1] > 1 else vertices
    ab = b - a  # (n, S, 2)
    den = np.einsum("nsk,nsk->ns", ab, ab)
    ap = points[:, :, None, :] - a[:, None, :, :]  # (n, p, S, 2)
    t = np.einsum("npsk,nsk->nps", ap, ab) / np.where(den > 0, den, 1.0)[:, None, :]
    t = np.clip(t, 0.0, 1.0)
    diff = ap - t[..., None] * ab[:, None, :, :]
    d2 = np.einsum("npsk,npsk->nps", diff, diff)
    return np.sqrt(d2.min(axis=2))


def landmark_error_vs_truth(
    fitted: np.ndarray,
    n_finger: int,
    true_finger: Sequence[np.ndarray] | np.ndarray,
    true_nail: Sequence[np.ndarray] | np.ndarray,
    *,
    max_elements: int = 4_000_000,
) -> np.ndarray:
    """Per-image RMS distance (px) of fitted landmarks from the dense true contours.

    Parameters
    ----------
    fitted
        ``(n_img, p, 2)`` registered landmarks; the first ``n_finger`` lie on the finger
        contour, the rest on the nail contour.
    n_finger
        Number of finger landmarks.
    true_finger
        ``(n_img, m, 2)`` array or a list of ``(m_i, 2)`` arrays: the open finger polyline.
    true_nail
        ``(n_img, k, 2)`` array or list: the closed nail loop (first point not repeated).
    max_elements
        Work in chunks of images so that the point × segment arrays stay below this size.

    Returns
    -------
    ndarray
        ``(n_img,)`` ``sqrt(mean over landmarks of distance²)`` — each landmark's distance
        is to the nearest point of its own contour (point-to-segment), so sliding along
        the contour is not counted as an error, crossing it is.
    """
    pts = np.asarray(fitted, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[2] != 2:
        raise ValueError(f"fitted must be (n_images, n_landmarks, 2), got shape {pts.shape}")
    n, p, _ = pts.shape
    if not 0 <= n_finger <= p:
        raise ValueError(f"n_finger must be in [0, {p}], got {n_finger}")
    fin = _pad_polylines(true_finger, closed=False, what="true_finger")
    nail = _pad_polylines(true_nail, closed=True, what="true_nail")
    for name, arr in (("true_finger", fin), ("true_nail", nail)):
        if arr.shape[0] != n:
            raise ValueError(f"{name} has {arr.shape[0]} images, fitted has {n}")
    d2 = np.empty((n, p))
    per_img = max(1, n_finger * fin.shape[1] + (p - n_finger) * nail.shape[1]) * 2
    chunk = max(1, int(max_elements // per_img))
    for s in range(0, n, chunk):  # chunks of images bound memory
        e = min(n, s + chunk)
        if n_finger:
            d2[s:e, :n_finger] = point_polyline_distance(pts[s:e, :n_finger], fin[s:e]) ** 2
        if p - n_finger:
            d2[s:e, n_finger:] = point_polyline_distance(pts[s:e, n_finger:], nail[s:e]) ** 2
    return np.sqrt(d2.mean(axis=1)) if p else np.full(n, np.nan)


def landmark_error_vs_truth_dir(numbers: Sequence[int], fitted: np.ndarray, n_finger: int,
                                truth_dir: str | os.PathLike[str]) -> np.ndarray:
    """:func:`landmark_error_vs_truth` of images ``numbers`` against a simulated session's
    true contours (``data/truth/…/contours.npz``); DataError if the truth lacks an image."""
    from fingernail.io.truth import read_truth

    _, contours = read_truth(truth_dir)
    pos = pd.Index(contours["image"]).get_indexer(np.asarray(numbers))
    if (pos < 0).any():
        raise DataError(Path(truth_dir) / "contours.npz", "truth lacks some registered images")
    return landmark_error_vs_truth(fitted, n_finger, contours["finger"][pos], contours["nail"][pos])


def signed_landmark_errors(fitted: np.ndarray, n_finger: int, true_finger: Sequence[np.ndarray],
                           true_nail: Sequence[np.ndarray]) -> np.ndarray:
    """Each landmark's signed distance (px) from its own true contour, ``(n_img, p)``: positive
    outside (the nail loop, or the finger outline closed by the chord between its ends),
    negative inside — which way a registration errs, region by region."""
    from fingernail.landmarks.contours import point_in_polygon

    pts = np.asarray(fitted, np.float64)
    out = np.empty(pts.shape[:2])
    for i in range(len(pts)):   # one image's contours at a time: their lengths differ
        f = np.asarray(true_finger[i], np.float64)
        n = np.asarray(true_nail[i], np.float64)
        df = point_polyline_distance(pts[i:i + 1, :n_finger], f[None])[0]
        dn = point_polyline_distance(pts[i:i + 1, n_finger:], np.vstack([n, n[:1]])[None])[0]
        out[i, :n_finger] = np.where(point_in_polygon(pts[i, :n_finger], f), -df, df)
        out[i, n_finger:] = np.where(point_in_polygon(pts[i, n_finger:], n), -dn, dn)
    return out


def signed_landmark_errors_dir(numbers: Sequence[int], fitted: np.ndarray, n_finger: int,
                               truth_dir: str | os.PathLike[str]) -> np.ndarray:
    """:func:`signed_landmark_errors` of images ``numbers`` against a simulated session's truth."""
    from fingernail.io.truth import read_truth

    _, contours = read_truth(truth_dir)
    pos = pd.Index(contours["image"]).get_indexer(np.asarray(numbers))
    if (pos < 0).any():
        raise DataError(Path(truth_dir) / "contours.npz", "truth lacks some registered images")
    return signed_landmark_errors(fitted, n_finger, contours["finger"][pos], contours["nail"][pos])
