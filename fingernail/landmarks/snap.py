"""Snap smoothed annotation landmarks onto the image edge they were clicked along.

This goes beyond the dissertation, whose landmarks are the smoothed clicks themselves
(§3.4.2). A person clicks 10–25 points per contour with 1–2 px scatter, and straight or
spline segments between sparse clicks cut the curved nail and fingertip, so the training
landmarks — and with them every registered shape — sit a pixel or two off the real edge.
Annotation tools commonly "snap" a click to the nearest strong edge; this module does that
for each landmark, along the contour normal:

1. the contour normal at each landmark (central differences; closed for the nail loop);
2. the image (all channels, lightly Gaussian-blurred) sampled along the normal at
   ``step_px`` over ``±radius_px`` (``cv2.remap``, all landmarks at once);
3. the colour gradient magnitude along that profile (norm over channels of the
   derivative), so the edge may change polarity and colour around the contour;
4. the *nearest* local maximum of that profile (smoothed by σ = 0.5 px) that is at least
   ``min_relative`` of the profile's strongest, at least ``min_contour`` of the contour's
   typical edge strength (the median over its landmarks of their strongest) and above a
   noise floor — nearest, because a second, stronger edge close by (the free margin beyond
   the nail bed, the restraint beside the finger) is not the one that was clicked;
   sub-pixel position by the centroid of the peak's upper half;
5. no qualifying edge → the landmark stays where the clicks put it.

Each landmark snaps on its own: overruling moves that differ from the neighbours' median
(landmarks are ~20 px apart and the corner cut varies between them) made the landmarks of
the default study's training images worse, 0.59 → 0.96 px median against truth.

``radius_px = 0`` (the schema default) is the faithful path; the shipped configs use 6 px.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SnapParams:
    """How far and how strictly landmarks snap (image pixels).

    Attributes
    ----------
    radius_px :
        Search half-width along the normal; 0 disables snapping. It should cover the
        clicks' scatter plus the chord cut between them (a few px at paper scale).
    step_px :
        Sampling step along the normal.
    blur_px :
        Gaussian σ applied to the image first (noise, demosaicing).
    min_relative, min_contour :
        Significance of an edge against the profile's strongest, and against the
        contour's typical edge strength (see the module docstring).
    min_absolute :
        Floor of an edge's gradient as a fraction of the image's value range per px, so
        that noise in a flat region is never an edge (0.01: ≈ 2 grey levels/px in 8 bits).
    """

    radius_px: float = 0.0
    step_px: float = 0.25
    blur_px: float = 1.0
    min_relative: float = 0.5
    min_contour: float = 0.25
    min_absolute: float = 0.01

    def __post_init__(self) -> None:
        if not (self.radius_px >= 0 and self.step_px > 0 and self.blur_px >= 0):
            raise ValueError(f"snap radius/blur must be >= 0 and step > 0, got {self}")
        if self.radius_px and self.radius_px < 2 * self.step_px:
            raise ValueError(f"snap radius {self.radius_px} px is below two steps of {self.step_px} px")

    @property
    def enabled(self) -> bool:
        return self.radius_px > 0


def contour_normals(points: np.ndarray, closed: bool) -> np.ndarray:
    """Unit normals ``(n, 2)`` of a polyline (central differences; one-sided at open ends)."""
    p = np.asarray(points, float)
    if len(p) < 2:
        raise ValueError("a contour needs at least 2 points for its normals")
    d = np.roll(p, -1, 0) - np.roll(p, 1, 0) if closed else np.gradient(p, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    return np.column_stack([-d[:, 1], d[:, 0]])


def _prepare(image: np.ndarray, blur_px: float) -> np.ndarray:
    f = np.asarray(image, np.float32)
    return cv2.GaussianBlur(f, (0, 0), blur_px) if blur_px > 0 else f


def snap_contour(image: np.ndarray, points: np.ndarray, closed: bool,
                 params: SnapParams) -> tuple[np.ndarray, np.ndarray]:
    """Move each point of one contour along its normal onto the clicked edge.

    Parameters
    ----------
    image :
        ``(H, W)`` or ``(H, W, C)`` float32 image the contour was clicked on, already
        blurred as wanted (:func:`snap_landmarks` blurs once for all contours of an image).
    points :
        ``(n, 2)`` ``(x, y)`` landmarks of one contour, in order.
    closed :
        ``True`` for the nail loop.
    params :
        :class:`SnapParams`.

    Returns
    -------
    points, offsets :
        The snapped ``(n, 2)`` points and the signed move along each normal (px; 0 where
        no qualifying edge was found).
    """
    pts = np.asarray(points, float)
    if not params.enabled or len(pts) < 2:
        return pts.copy(), np.zeros(len(pts))
    n = contour_normals(pts, closed)
    off = np.arange(-params.radius_px, params.radius_px + params.step_px / 2, params.step_px)
    q = pts[:, None, :] + off[None, :, None] * n[:, None, :]             # (n, K, 2)
    # bicubic sampling: bilinear profiles have piecewise-constant gradients whose flat tops
    # would put the peak anywhere within a pixel
    prof = cv2.remap(image, q[..., 0].astype(np.float32), q[..., 1].astype(np.float32),
                     cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)
    prof = prof.reshape(len(pts), len(off), -1).astype(np.float64)
    g = np.sqrt((np.gradient(prof, params.step_px, axis=1) ** 2).sum(-1))  # (n, K)
    # pixel-period ripples of a quantised image are not edges: smooth the profile (σ 0.5 px)
    from scipy.ndimage import gaussian_filter1d   # here, not at import (≈ 0.1 s per workflow job)

    g = gaussian_filter1d(g, 0.5 / params.step_px, axis=1, mode="nearest")
    peak = g.max(1, keepdims=True)
    typical = float(np.median(peak))
    half = max(1, int(round(1.0 / params.step_px)))
    floor = params.min_absolute * max(float(image.max() - image.min()), 1e-12)
    loc = np.zeros_like(g, bool)
    loc[:, 1:-1] = ((g[:, 1:-1] >= g[:, :-2]) & (g[:, 1:-1] > g[:, 2:])
                    & (g[:, 1:-1] >= params.min_relative * peak[:, :1])
                    & (g[:, 1:-1] >= params.min_contour * typical) & (g[:, 1:-1] > floor))
    found = loc.any(1)
    # nearest wins; an exact tie goes to the outer side (+normal) by a hair
    k = np.argmin(np.where(loc, np.abs(off)[None, :] - 1e-9 * off[None, :], np.inf), axis=1)
    # sub-pixel: centroid of the peak's upper half within ±1 px (robust to flat tops)
    win = np.clip(k[:, None] + np.arange(-half, half + 1)[None, :], 0, len(off) - 1)
    rows = np.arange(len(pts))[:, None]
    gw = g[rows, win]
    w = np.maximum(gw - 0.5 * g[rows[:, 0], k][:, None], 0.0)
    centre = (w * off[win]).sum(1) / np.maximum(w.sum(1), 1e-12)
    o = np.where(found, centre, 0.0)
    return pts + o[:, None] * n, o


def snap_landmarks(image: np.ndarray, points: np.ndarray, n_finger: int, params: SnapParams,
                   finger_segments: tuple[tuple[int, int], ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Snap the finger polylines and the nail loop (the points after ``n_finger``) separately.

    ``finger_segments`` are the ``(start, stop)`` ranges of the finger polylines
    (:class:`fingernail.landmarks.contours.Landmarks`; default one polyline ``(0, n_finger)``).
    Returns the snapped ``(n, 2)`` landmarks and the ``(n,)`` offsets (px).
    """
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not 0 <= n_finger <= len(pts):
        raise ValueError(f"points must be (n, 2) with 0 <= n_finger <= n, got {pts.shape}, {n_finger}")
    if not params.enabled:
        return pts.copy(), np.zeros(len(pts))
    img = _prepare(image, params.blur_px)
    out, offs = pts.copy(), np.zeros(len(pts))
    segs = finger_segments if finger_segments is not None else ((0, n_finger),)
    parts = [(slice(a, b), False) for a, b in segs] + [(slice(n_finger, len(pts)), True)]
    for sl, closed in parts:
        if sl.stop - sl.start >= 2:
            out[sl], offs[sl] = snap_contour(img, pts[sl], closed, params)
    return out, offs
