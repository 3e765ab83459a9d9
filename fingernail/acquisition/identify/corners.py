"""Tape-corner extraction from a calibration view (§2.4.3.1): Canny edges, the standard Hough
transform, then sub-pixel refinement.

Steps:

1. Canny on the lightly smoothed image (thresholds from Otsu's level), ``cv2.HoughLines``;
   the strongest lines that differ by more than a few pixels or degrees are the tape's sides
   (up to four, in two near-perpendicular families).
2. Each side is refined to sub-pixel accuracy: intensity profiles across it every pixel
   along its length, the 50 % crossing of each profile (for a symmetric lens blur that is
   exactly the edge), and a total-least-squares line through the crossings, away from the
   corners. Profiles without the tape's contrast (beyond a corner, outside the tape) are not used.
3. The corners are the intersections of the sides of the two families, kept when both sides
   have edge support near them and they lie inside the frame; a side out of the frame loses its
   two corners (the dissertation's "missing points").
4. ``refine="cornersubpix"`` polishes the intersections with ``cv2.cornerSubPix`` instead of
   using them as they are (the intersection of the fitted sides is the default: it averages the
   whole edge, where the corner's neighbourhood has a few dozen pixels).

Corners are labelled 1–4 by the nearest *predicted* corner (from the initial parameters and
the measured pose), as the manual measurement of the tape identifies its corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import map_coordinates

REFINEMENTS = ("lines", "cornersubpix")


@dataclass(frozen=True)
class CornerParams:
    """Settings of :func:`find_corners` (pixels, degrees)."""

    hough_rho_px: float = 1.0
    hough_theta_deg: float = 0.25
    min_votes: int = 60
    distinct_rho_px: float = 15.0
    distinct_theta_deg: float = 5.0
    profile_half_px: float = 6.0
    profile_step_px: float = 0.25
    corner_exclusion_px: float = 8.0
    support_px: float = 25.0
    min_contrast: float = 0.5        # of the image's tape–platform contrast
    border_px: float = 3.0
    coarse_match_px: float = 150.0
    match_px: float = 40.0
    refine: str = "lines"


def _grey(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3:
        img = img.mean(axis=2)
    return img.astype(np.float32)


def _hough_sides(grey8: np.ndarray, p: CornerParams) -> list[tuple[float, float]]:
    blur = cv2.GaussianBlur(grey8, (5, 5), 1.0)
    otsu, _ = cv2.threshold(blur, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    edges = cv2.Canny(blur, 0.25 * otsu, 0.5 * otsu)
    lines = cv2.HoughLines(edges, p.hough_rho_px, np.deg2rad(p.hough_theta_deg), p.min_votes)
    if lines is None:
        return []
    kept: list[tuple[float, float]] = []
    for rho, th in lines[:, 0]:
        dup = False
        for r2, t2 in kept:
            dt = abs(th - t2)
            same = dt < np.deg2rad(p.distinct_theta_deg) and abs(rho - r2) < p.distinct_rho_px
            flipped = abs(dt - np.pi) < np.deg2rad(p.distinct_theta_deg) and abs(rho + r2) < p.distinct_rho_px
            if same or flipped:
                dup = True
                break
        if not dup:
            kept.append((float(rho), float(th)))
        if len(kept) == 4:
            break
    return kept


def _families(sides: list[tuple[float, float]]) -> tuple[list[int], list[int]]:
    """Split the sides into two orientation families (angle mod π within 30° of the first)."""
    if not sides:
        return [], []
    t0 = sides[0][1]
    a, b = [], []
    for i, (_, t) in enumerate(sides):
        d = abs((t - t0 + np.pi / 2) % np.pi - np.pi / 2)
        (a if d < np.deg2rad(30) else b).append(i)
    return a, b


def _intersect(l1: tuple[np.ndarray, np.ndarray], l2: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Intersection of two lines given as (unit normal n, offset c) with n·x = c."""
    A = np.array([l1[0], l2[0]])
    return np.linalg.solve(A, np.array([l1[1], l2[1]]))


def _refine_side(grey: np.ndarray, n: np.ndarray, c: float, avoid: list[np.ndarray], contrast: float,
                 p: CornerParams) -> tuple[tuple[np.ndarray, float] | None, np.ndarray]:
    """Sub-pixel edge crossings across the line ``n·x = c`` and the line fitted to them.

    Returns ``((n, c) or None, t)`` with ``t`` the positions along the line of the crossings used.
    """
    H, W = grey.shape
    d = np.array([-n[1], n[0]])
    base = c * n
    # the line's extent inside the image
    ts = []
    for corner in ([0, 0], [W - 1, 0], [0, H - 1], [W - 1, H - 1]):
        ts.append(float((np.asarray(corner) - base) @ d))
    t = np.arange(np.floor(min(ts)), np.ceil(max(ts)) + 1.0)
    pts = base + t[:, None] * d
    inside = (pts[:, 0] >= 0) & (pts[:, 0] <= W - 1) & (pts[:, 1] >= 0) & (pts[:, 1] <= H - 1)
    for q in avoid:
        inside &= np.abs(t - (q - base) @ d) > p.corner_exclusion_px
    t, pts = t[inside], pts[inside]
    s = np.arange(-p.profile_half_px, p.profile_half_px + 1e-9, p.profile_step_px)
    xy = pts[:, None, :] + s[None, :, None] * n
    prof = map_coordinates(grey, [xy[..., 1].ravel(), xy[..., 0].ravel()], order=1, mode="nearest").reshape(xy.shape[:2])
    lo, hi = prof[:, :4].mean(1), prof[:, -4:].mean(1)
    ok = np.abs(hi - lo) >= p.min_contrast * contrast
    level = 0.5 * (lo + hi)
    above = prof > level[:, None]
    change = above[:, 1:] != above[:, :-1]
    # the crossing nearest the line's centre
    centre = np.abs(0.5 * (s[1:] + s[:-1]))
    score = np.where(change, centre[None, :], np.inf)
    k = np.argmin(score, axis=1)
    ok &= np.isfinite(score[np.arange(len(k)), k])
    y0 = prof[np.arange(len(k)), k] - level
    y1 = prof[np.arange(len(k)), k + 1] - level
    frac = np.where(y1 != y0, y0 / np.where(y1 != y0, y0 - y1, 1.0), 0.5)
    off = s[k] + frac * p.profile_step_px
    if ok.sum() < 10:
        return None, t[ok]
    e = pts[ok] + off[ok, None] * n
    mean = e.mean(0)
    _, _, vt = np.linalg.svd(e - mean, full_matrices=False)
    n_new = vt[1] if vt[1] @ n >= 0 else -vt[1]
    return (n_new, float(n_new @ mean)), t[ok]


def find_corners(image: np.ndarray, predicted: np.ndarray | None = None,
                 params: CornerParams = CornerParams()) -> np.ndarray:
    """The tape's corners ``(4, 2)`` [px] in a calibration view; NaN where one was not found.

    Parameters
    ----------
    image
        ``(H, W)`` or ``(H, W, 3)`` view of the tape.
    predicted
        ``(4, 2)`` where corners 1–4 are expected (from the initial parameters); each found
        corner takes the label of the nearest prediction within ``params.match_px``. Without
        it the corners are returned anticlockwise from the one nearest the image origin (all
        four must be found).
    """
    if params.refine not in REFINEMENTS:
        raise ValueError(f"refine must be one of {REFINEMENTS}, got {params.refine!r}")
    grey = _grey(image)
    H, W = grey.shape
    grey8 = np.clip(grey, 0, 255).astype(np.uint8) if grey.max() <= 255 else cv2.normalize(
        grey, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    out = np.full((4, 2), np.nan)
    sides = _hough_sides(grey8, params)
    fam_a, fam_b = _families(sides)
    if not fam_a or not fam_b:
        return out
    otsu, _ = cv2.threshold(grey8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    contrast = float(grey[grey > otsu].mean() - grey[grey <= otsu].mean())
    lines = {i: (np.array([np.cos(th), np.sin(th)]), rho) for i, (rho, th) in enumerate(sides)}
    support: dict[int, np.ndarray] = {}
    for _ in range(2):                                   # refine, then refine again from the refined lines
        crossings = {(i, j): _intersect(lines[i], lines[j]) for i in fam_a for j in fam_b}
        new = {}
        for i in lines:
            avoid = [q for (a, b), q in crossings.items() if i in (a, b)]
            fit, t = _refine_side(grey, lines[i][0], lines[i][1], avoid, contrast, params)
            if fit is not None:
                new[i], support[i] = fit, t
        lines = new
        fam_a = [i for i in fam_a if i in lines]
        fam_b = [i for i in fam_b if i in lines]
        if not fam_a or not fam_b:
            return out
    found = []
    for i in fam_a:
        for j in fam_b:
            q = _intersect(lines[i], lines[j])
            if not (params.border_px <= q[0] <= W - 1 - params.border_px
                    and params.border_px <= q[1] <= H - 1 - params.border_px):
                continue
            supported = True
            for k in (i, j):
                n, c = lines[k]
                tq = (q - c * n) @ np.array([-n[1], n[0]])
                if not np.any(np.abs(support[k] - tq) <= params.support_px):
                    supported = False
            if supported:
                found.append(q)
    if not found:
        return out
    found_arr = np.array(found)
    if params.refine == "cornersubpix":
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
        refined = cv2.cornerSubPix(grey, found_arr.astype(np.float32).reshape(-1, 1, 2), (5, 5), (-1, -1), crit)
        found_arr = refined.reshape(-1, 2).astype(np.float64)
    if predicted is None:
        if len(found_arr) != 4:
            return out
        c = found_arr.mean(0)
        order = np.argsort(np.arctan2(found_arr[:, 1] - c[1], found_arr[:, 0] - c[0]))
        ring = found_arr[order]
        start = int(np.argmin(np.hypot(ring[:, 0], ring[:, 1])))
        return np.roll(ring, -start, axis=0)
    pred = np.asarray(predicted, float)
    # the prediction can be off by tens of pixels (camera pose known to a few mm): match once
    # loosely, take the mean offset, and match again tightly
    offset = np.zeros(2)
    for tol in (params.coarse_match_px, params.match_px):
        dist = np.hypot(*(found_arr[:, None, :] - (pred + offset)[None, :, :]).transpose(2, 0, 1))
        dist = np.where(np.isfinite(dist), dist, np.inf)
        pairs = [(int(np.argmin(dist[:, k])), k) for k in range(4)
                 if np.isfinite(dist[:, k]).any() and dist[:, k].min() <= tol
                 and int(np.argmin(dist[int(np.argmin(dist[:, k]))])) == k]
        if not pairs:
            return out
        offset = offset + np.mean([found_arr[j] - (pred[k] + offset) for j, k in pairs], axis=0)
    for j, k in pairs:
        out[k] = found_arr[j]
    return out
