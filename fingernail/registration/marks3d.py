"""The 2-D-to-3-D registration (dissertation §3.2.1, its reference [3]): fiducial marks drawn
on the finger, a 3-D model of the finger from a stereo pair, and every image registered to
the model through the marks.

The dissertation gives the method in two sentences ("a stereo image of the finger is used to
generate a 3-D model of the finger. Then, 2-D images are registered to this model by
relating the location of the fiducial marks in the 2-D images to their coordinates in the
3-D model"); the choices it leaves open, each a parameter where reasonable people differ:

1. **Marks** (:func:`detect_marks`): ink dots are small and far darker than the skin around
   them, so they are the pixels whose relative black-hat (the brightness's morphological
   closing by a disc larger than a dot, minus the brightness, over the closing) exceeds
   ``min_contrast``; connected components of ``min_area_px``–``max_area_px`` px on the
   finger (the largest component above Otsu's threshold of the brightness's logarithm, which
   parts skin from the darker background where a linear threshold would part the bright nail
   from the rest; its holes filled: the marks are its holes, and the rig's screws lie outside
   it; very dark skin under the green LED, a few DN above the background, is not parted from
   it, and the method then fails on the data set), ringed by skin (``min_ring_skin`` of the pixels around a component lie on
   the unfilled finger: a dark gap between the finger and the rig is not ringed) and away
   from the image's border (where the closing sees beyond the image),
   each located at its contrast-weighted centroid (sub-pixel). The brightness is the
   brightest channel, which under the green LED is the only one the skin shows in.
2. **The 3-D model** (:func:`triangulate`): the stereo pair is rectified to the first camera
   with the second turned by α about a known axis (weak perspective: the finger is small and
   far), so a point's coordinate along the axis is the same in both views and its lateral
   coordinates are ``u₁`` and ``u₂ = u₁ cos α + h sin α``: its height above the axis is
   ``h = (u₂ − u₁ cos α) / sin α``. Marks are paired by that equal coordinate (the assignment
   that minimises its squared differences, within ``pair_tolerance_px``) among pairs whose
   disparity ``u₂ − u₁ cos α`` is that of a height within ``max_height_px`` (marks drawn
   symmetrically about the finger share the coordinate along the axis). The model is the
   marks' 3-D points and the finger's surface as the quadric ``h(x, y)`` fitted to them (the
   "3-D model of the finger"; a quadric is the fewest terms that bend both ways, fitted from
   ``QUADRIC_MARKS`` or more marks, a plane from fewer; either is kept between the axis and the
   highest mark where it extrapolates beyond them).
3. **Registration** (:func:`register_marks`): an image's marks are matched to the model's by
   the similarity that brings most model marks within ``match_radius_px`` of a detection (all
   pairs of model marks against all pairs of detections), then the finger's 3-D pose under
   weak perspective (scaled orthographic: scale, 3-D rotation, image shift; the least-squares
   affine camera projected onto the nearest scaled rotation) is fitted to the matches, the
   matches are redone at the fitted pose, and the worst-fitting mark is dropped while its
   distance exceeds ``outlier_factor`` × the median and ``outlier_floor_px`` (a dark spot of the
   rig that the stereo pair took for a mark stays where the finger moves away from it). An
   image with fewer than ``min_marks`` fitted marks is not registered: it keeps the template's
   pose, ``converged = False``.
4. **Landmarks**: the standard model's landmarks clicked on the template image are lifted onto
   the model's surface through the template's own pose, and every image's landmarks are the
   model points carried by its pose. The ink hides the skin's colour under the marks; those
   pixels stay in the textures (the dissertation names that cost of the method).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd

from fingernail.io.stereo import StereoCalibration


POSE_MODELS = ("weak_perspective", "similarity")


@dataclass(frozen=True)
class MarksParams:
    """Settings of the 2-D-to-3-D registration (module docstring).

    Attributes
    ----------
    max_radius_px
        Largest ink dot radius; the closing's disc is one pixel wider.
    min_contrast
        Smallest relative black-hat ``(closing − gray) / closing`` of a mark pixel (ink
        transmits ≈ 10 %, skin creases and freckles darken by ≤ 30 %).
    min_area_px, max_area_px
        Size of a mark's component.
    min_ring_skin
        Fraction of the two-pixel ring around a mark that must be skin.
    opening_px
        Opening of the finger's mask (:func:`fingernail.registration.prior.finger_mask`).
    pair_tolerance_px
        Largest difference along the stereo axis of a mark's two views.
    max_height_px
        Largest height of a mark above or below the stereo axis (a finger is ≈ 15 mm across:
        150 px at the paper's 13.6 px/mm is ample).
    match_radius_px
        A model mark matches the detection within this distance of its projection.
    min_marks
        Fewest matched marks to fit a pose (a scaled-orthographic camera has 6 degrees of freedom).
    max_marks
        Most detections kept (the most contrasted): matching tries every pair against every
        pair, so a frame full of dark specks must not make it quadratic in them.
    outlier_factor, outlier_floor_px
        A fitted mark farther from its projection than both (× the median distance, px) is dropped.
    pose
        ``"weak_perspective"`` (the 3-D pose, the method's) or ``"similarity"`` (a flat finger:
        the marks' image positions in the stereo pair's first view carried by a 2-D similarity,
        the other prior methods' assumption; what the 3-D model adds is the difference).
    """

    max_radius_px: float = 8.0
    min_contrast: float = 0.5
    min_area_px: int = 3
    max_area_px: int = 400
    min_ring_skin: float = 0.9
    opening_px: int = 5
    pair_tolerance_px: float = 3.0
    max_height_px: float = 150.0
    match_radius_px: float = 4.0
    min_marks: int = 4
    max_marks: int = 40
    outlier_factor: float = 3.0
    outlier_floor_px: float = 1.0
    pose: str = "weak_perspective"

    def __post_init__(self) -> None:
        if self.pose not in POSE_MODELS:
            raise ValueError(f"pose must be one of {POSE_MODELS}, got {self.pose!r}")
        if self.min_marks < 4:
            raise ValueError(f"min_marks must be >= 4 (a 3-D pose has 6 degrees of freedom), got {self.min_marks}")
        if not 0 < self.min_contrast < 1 or self.max_radius_px <= 0 or self.match_radius_px <= 0:
            raise ValueError(f"invalid 2-D-to-3-D registration settings: {self}")


def detect_marks(image: np.ndarray, params: MarksParams = MarksParams(), full_scale: float = 255.0) -> np.ndarray:
    """Centres ``(k, 2)`` (x, y px) of the ink marks in an RGB image (module docstring, 1)."""
    img = np.asarray(image)
    gray = (img.max(axis=2) if img.ndim == 3 else img).astype(np.float32) * np.float32(255.0 / full_scale)
    r = int(np.ceil(params.max_radius_px)) + 1
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    closed = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, disc)
    contrast = (closed - gray) / np.maximum(closed, 1e-3)
    skin = _finger_mask(gray, params.opening_px)
    from scipy.ndimage import binary_fill_holes  # SciPy's ndimage and optimize: only where marks are used

    on = (contrast > params.min_contrast) & binary_fill_holes(skin)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(on.astype(np.uint8), connectivity=8)
    area = stats[1:, cv2.CC_STAT_AREA]
    x0, y0 = stats[1:, cv2.CC_STAT_LEFT], stats[1:, cv2.CC_STAT_TOP]
    x1, y1 = x0 + stats[1:, cv2.CC_STAT_WIDTH], y0 + stats[1:, cv2.CC_STAT_HEIGHT]
    h, w = gray.shape
    inner = (x0 >= r) & (y0 >= r) & (x1 <= w - r) & (y1 <= h - r)
    # the ring: each component's labels dilated by two pixels, outside every component
    grown = cv2.dilate(labels.astype(np.float32), np.ones((5, 5), np.uint8)).astype(np.int64).ravel()
    ring = (grown > 0) & (labels.ravel() == 0)
    ring_total = np.bincount(grown[ring], minlength=n)[1:]
    ring_skin = np.bincount(grown[ring & skin.ravel()], minlength=n)[1:]
    ringed = ring_skin >= params.min_ring_skin * np.maximum(ring_total, 1)
    good = np.flatnonzero((area >= params.min_area_px) & (area <= params.max_area_px) & inner & ringed) + 1
    if good.size == 0:
        return np.zeros((0, 2))
    # contrast-weighted centroids of the kept components, all at once
    lab = labels.ravel()
    w = np.where(on.ravel(), contrast.ravel(), 0.0)
    ys, xs = np.divmod(np.arange(lab.size), gray.shape[1])
    sw = np.bincount(lab, w, n)
    cx = np.bincount(lab, w * xs, n) / np.maximum(sw, 1e-12)
    cy = np.bincount(lab, w * ys, n) / np.maximum(sw, 1e-12)
    good = good[np.argsort(-sw[good], kind="stable")[:params.max_marks]]   # the most contrasted first
    good.sort()
    return np.column_stack([cx[good], cy[good]])


def _otsu(values: np.ndarray, bins: int = 256) -> float:
    """Otsu's threshold of ``values`` (between-class variance maximised over a histogram)."""
    hist, edges = np.histogram(values, bins=bins)
    mids = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(hist)
    w1 = w0[-1] - w0
    m0 = np.cumsum(hist * mids)
    mean0 = m0 / np.maximum(w0, 1)
    mean1 = (m0[-1] - m0) / np.maximum(w1, 1)
    return float(edges[1:][np.argmax(w0 * w1 * (mean0 - mean1) ** 2)])


def _finger_mask(gray: np.ndarray, opening_px: int) -> np.ndarray:
    """The finger (skin and nail, the marks left as holes): the largest component of the log
    brightness above Otsu's threshold, after an opening."""
    log_gray = np.log1p(gray)
    binary = (log_gray > _otsu(log_gray.ravel())).astype(np.uint8)
    if opening_px > 1:
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((opening_px, opening_px), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    if n < 2:
        return np.zeros(gray.shape, bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def axis_coordinates(points: np.ndarray, cal: StereoCalibration) -> tuple[np.ndarray, np.ndarray]:
    """Lateral ``u`` and along-axis ``v`` coordinates of image points about the stereo axis."""
    d = np.asarray(points, float) - cal.axis_point_px
    return d @ cal.lateral_direction, d @ cal.axis_direction


@dataclass(frozen=True)
class FingerModel:
    """The 3-D model of the finger from the stereo pair (first camera's AOI px at the reference).

    ``points`` ``(n, 3)``: the marks' ``x, y`` in the first view and their height ``h`` above the
    stereo axis (towards the camera); ``surface`` the coefficients of the quadric
    ``h = c₀ + c₁u + c₂v + c₃u² + c₄uv + c₅v²`` in the axis coordinates (of the plane, the first
    three, from fewer than :data:`QUADRIC_MARKS` marks); ``calibration`` the rig's.
    """

    points: np.ndarray
    surface: np.ndarray
    calibration: StereoCalibration

    def height(self, xy: np.ndarray) -> np.ndarray:
        """The surface's height at image points ``(p, 2)`` of the first view, kept between the
        axis and the highest mark: beyond the marks the fitted surface extrapolates, and a
        finger's dorsal surface neither dips below its roll axis nor rises above its nail."""
        u, v = axis_coordinates(xy, self.calibration)
        h = _quadric_terms(u, v)[:, :len(self.surface)] @ self.surface
        return np.clip(h, 0.0, float(self.points[:, 2].max()))

    def lift(self, xy: np.ndarray) -> np.ndarray:
        """Points ``(p, 2)`` of the first view → ``(p, 3)`` on the surface."""
        xy = np.asarray(xy, float)
        return np.column_stack([xy, self.height(xy)])


QUADRIC_MARKS = 8
"""Fewest paired marks for the quadric surface (six coefficients: with fewer than eight it
interpolates the marks, and its curvature between and beyond them is arbitrary)."""


def _quadric_terms(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v])


def triangulate(first: np.ndarray, second: np.ndarray, cal: StereoCalibration,
                params: MarksParams = MarksParams()) -> FingerModel:
    """The finger's 3-D model from the marks detected in the two views (module docstring, 2).

    Raises
    ------
    ValueError
        If fewer than ``params.min_marks`` marks pair up (no pose could be fitted to them).
    """
    u1, v1 = axis_coordinates(first, cal)
    u2, v2 = axis_coordinates(second, cal)
    a = cal.angle_rad
    cost = (v1[:, None] - v2[None, :]) ** 2
    height = (u2[None, :] - u1[:, None] * np.cos(a)) / np.sin(a)
    rows, cols = _assign(cost, (cost <= params.pair_tolerance_px ** 2) & (np.abs(height) <= params.max_height_px))
    if rows.size < params.min_marks:
        raise ValueError(f"only {rows.size} of the {len(first)} marks of the first view pair with the second's "
                         f"{len(second)} (within {params.pair_tolerance_px} px along the stereo axis); "
                         f"the finger's model needs {params.min_marks}")
    h = height[rows, cols]
    points = np.column_stack([np.asarray(first, float)[rows], h])
    terms = _quadric_terms(u1[rows], v1[rows])[:, :6 if rows.size >= QUADRIC_MARKS else 3]
    surface = np.linalg.lstsq(terms, h, rcond=None)[0]
    return FingerModel(points, surface, cal)


# ----------------------------------------------------------------------------- pose

@dataclass(frozen=True)
class MarksPose:
    """Weak-perspective pose of the finger model in an image: ``x = M X + t`` (``M`` 2×3 a
    scaled rotation's first two rows, ``X`` a model point)."""

    matrix: np.ndarray
    shift: np.ndarray

    def project(self, points3: np.ndarray) -> np.ndarray:
        return np.asarray(points3, float) @ self.matrix.T + self.shift

    @property
    def scale(self) -> float:
        return float(np.linalg.norm(self.matrix[0]))

    @property
    def theta_rad(self) -> float:
        """In-plane rotation (the image-plane part of the rotation, clockwise in the y-down frame)."""
        return float(np.arctan2(self.matrix[1, 0] - self.matrix[0, 1], self.matrix[0, 0] + self.matrix[1, 1]))

    @property
    def tilt_rad(self) -> tuple[float, float]:
        """Rotations out of the image plane: the model's depth axis tilted towards image x and
        towards image y (``M``'s third column over the scale, as sines)."""
        c = self.matrix[:, 2] / self.scale
        return float(np.arcsin(np.clip(c[0], -1, 1))), float(np.arcsin(np.clip(c[1], -1, 1)))


IDENTITY_POSE = MarksPose(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), np.zeros(2))


def fit_pose(model_points: np.ndarray, image_points: np.ndarray) -> MarksPose:
    """Scaled-orthographic pose fitted to ``(n ≥ 4)`` correspondences: the least-squares affine
    camera, its 2×3 part replaced by the nearest scaled rotation (SVD), the shift refitted."""
    X = np.asarray(model_points, float)
    x = np.asarray(image_points, float)
    Xc, xc = X - X.mean(0), x - x.mean(0)
    A = np.linalg.lstsq(Xc, xc, rcond=None)[0].T                     # (2, 3)
    u, s, vt = np.linalg.svd(A, full_matrices=False)
    M = s.mean() * (u @ vt)
    return MarksPose(M, x.mean(0) - X.mean(0) @ M.T)


def fit_similarity(model_points: np.ndarray, image_points: np.ndarray) -> MarksPose:
    """Least-squares 2-D similarity of the model's first-view positions onto the image points,
    as a pose with no depth column (the finger taken flat)."""
    X = np.asarray(model_points, float)[:, :2]
    x = np.asarray(image_points, float)
    zs, zd = X[:, 0] + 1j * X[:, 1], x[:, 0] + 1j * x[:, 1]
    ms, md = zs.mean(), zd.mean()
    a = np.vdot(zs - ms, zd - md) / max(float(np.vdot(zs - ms, zs - ms).real), 1e-12)
    M = np.array([[a.real, -a.imag, 0.0], [a.imag, a.real, 0.0]])
    return MarksPose(M, np.array([(md - a * ms).real, (md - a * ms).imag]))


def _similarities(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """All similarities (2×3) taking each ordered pair of ``src`` onto each of ``dst``."""
    i, j = np.triu_indices(len(src), 1)
    k, m = np.nonzero(~np.eye(len(dst), dtype=bool))
    a = (src[j] - src[i])[:, None]                    # (P, 1, 2)
    b = (dst[m] - dst[k])[None, :]                    # (1, Q, 2)
    za = a[..., 0] + 1j * a[..., 1]
    zb = b[..., 0] + 1j * b[..., 1]
    rot = zb / np.where(za == 0, 1, za)               # complex scale-rotation
    t = (dst[k][None, :, 0] + 1j * dst[k][None, :, 1]) - rot * (src[i][:, None, 0] + 1j * src[i][:, None, 1])
    return np.stack([rot.real, rot.imag, t.real, t.imag], axis=-1).reshape(-1, 4)


def match_marks(model_xy: np.ndarray, detected: np.ndarray, radius_px: float,
                max_scale_change: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Model marks ↔ detections: the similarity bringing most model marks within ``radius_px``
    of a detection (ties: the smaller summed distance), then the one-to-one assignment.

    Returns
    -------
    model_index, detection_index
        Matched pairs (empty if fewer than two marks on either side).
    """
    if len(model_xy) < 2 or len(detected) < 2:
        return np.zeros(0, int), np.zeros(0, int)
    sims = _similarities(model_xy, detected)
    scale = np.hypot(sims[:, 0], sims[:, 1])
    sims = sims[np.abs(scale - 1.0) <= max_scale_change]   # the finger does not change size much
    if len(sims) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    zm = model_xy[:, 0] + 1j * model_xy[:, 1]
    proj = (sims[:, 0] + 1j * sims[:, 1])[:, None] * zm[None, :] + (sims[:, 2] + 1j * sims[:, 3])[:, None]
    zd = detected[:, 0] + 1j * detected[:, 1]
    dist = np.abs(proj[:, :, None] - zd[None, None, :]).min(axis=2)      # (H, n)
    within = dist <= radius_px
    score = within.sum(1) - 1e-3 * np.where(within, dist, 0).sum(1) / radius_px
    best = int(np.argmax(score))
    cost = np.abs(proj[best][:, None] - zd[None, :])
    return _assign(cost, cost <= radius_px)


def _assign(cost: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of least total ``cost`` among the ``allowed`` ones (rows and columns matched once)."""
    from scipy.optimize import linear_sum_assignment  # SciPy's optimize: only where marks are paired

    if not cost.size:
        return np.zeros(0, int), np.zeros(0, int)
    big = 1e6
    gated = np.where(allowed, cost, big)
    rows, cols = linear_sum_assignment(gated)
    ok = gated[rows, cols] < big
    return rows[ok], cols[ok]


@dataclass(frozen=True)
class MarksFit:
    """One image's registration: its pose, whether it was found, and the marks behind it
    (detected, matched to the model, fitted after the outliers were dropped)."""

    pose: MarksPose
    converged: bool
    n_detected: int
    n_matched: int
    n_fitted: int
    residual_px: float


def register_image(model: FingerModel, detected: np.ndarray, params: MarksParams = MarksParams()) -> MarksFit:
    """The pose of one image from its detected marks (module docstring, 3); not converged:
    the identity pose."""
    X = model.points
    fit_pose_of = fit_pose if params.pose == "weak_perspective" else fit_similarity
    mi, di = match_marks(X[:, :2], detected, params.match_radius_px)
    if mi.size < params.min_marks:
        return MarksFit(IDENTITY_POSE, False, len(detected), int(mi.size), 0, float("nan"))
    pose = fit_pose_of(X[mi], detected[di])
    # redo the matches at the fitted pose (marks the similarity missed), then refit
    distance = np.linalg.norm(pose.project(X)[:, None] - detected[None], axis=2)
    mi, di = _assign(distance, distance <= params.match_radius_px)
    n_matched = int(mi.size)
    if n_matched < params.min_marks:
        return MarksFit(IDENTITY_POSE, False, len(detected), n_matched, 0, float("nan"))
    pose = fit_pose_of(X[mi], detected[di])
    while True:
        dist = np.linalg.norm(pose.project(X[mi]) - detected[di], axis=1)
        worst = int(np.argmax(dist))
        if mi.size <= params.min_marks or dist[worst] <= max(params.outlier_floor_px,
                                                             params.outlier_factor * float(np.median(dist))):
            break
        mi, di = np.delete(mi, worst), np.delete(di, worst)
        pose = fit_pose_of(X[mi], detected[di])
    return MarksFit(pose, True, len(detected), n_matched, int(mi.size), float(np.sqrt(np.mean(dist ** 2))))


def lift_landmarks(model: FingerModel, pose: MarksPose, landmarks: np.ndarray, iterations: int = 20) -> np.ndarray:
    """Landmarks ``(p, 2)`` of an image with ``pose`` → model points ``(p, 3)`` on the surface.

    Solves ``M [x, y, h(x, y)] + t = ℓ`` by the fixed point ``[x, y] ← B⁻¹(ℓ − t − m₃ h)``
    (``B`` the pose's first two columns, ``m₃`` its depth column; ``|m₃|`` is the small sine
    of the out-of-plane rotation, so it contracts fast).
    """
    lm = np.asarray(landmarks, float)
    B, m3 = pose.matrix[:, :2], pose.matrix[:, 2]
    Binv = np.linalg.inv(B)
    xy = (lm - pose.shift) @ Binv.T
    for _ in range(iterations):
        xy = (lm - pose.shift - np.outer(model.height(xy), m3)) @ Binv.T
    return model.lift(xy)


def register_marks(image_chunks: Iterable[Sequence[np.ndarray]], model: FingerModel, template_image: np.ndarray,
                   template_landmarks: np.ndarray, params: MarksParams = MarksParams(), full_scale: float = 255.0,
                   progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Register a data set by the 2-D-to-3-D method.

    Parameters
    ----------
    image_chunks
        The data set's images in capture order, in chunks (bounding memory).
    model
        The finger's 3-D model (:func:`triangulate`).
    template_image, template_landmarks
        The template and its ``(p, 2)`` landmarks (lifted onto the model through its pose).
    progress
        Called with the number of images done after each chunk.

    Returns
    -------
    DataFrame
        Per image: ``landmarks`` (flattened); ``tx_px, ty_px, theta_rad, scale`` of the pose's
        image-plane part; ``tilt_x_rad, tilt_y_rad`` its out-of-plane rotations; ``converged``;
        ``n_features`` (marks detected), ``n_matches``, ``n_inliers`` (marks fitted) and
        ``residual_px`` (their RMS distance to the fitted projections). An image not
        registered keeps the template's pose and landmarks.

    Raises
    ------
    ValueError
        If the template's own marks give no pose (its landmarks cannot be lifted).
    """
    template = register_image(model, detect_marks(template_image, params, full_scale), params)
    if not template.converged:
        raise ValueError(f"the template image shows {template.n_detected} marks of which {template.n_matched} match "
                         f"the model's {len(model.points)}: its landmarks cannot be lifted onto the model "
                         f"(at least {params.min_marks} are needed)")
    lifted = lift_landmarks(model, template.pose, template_landmarks)
    rows = []
    for chunk in image_chunks:
        for img in chunk:
            f = register_image(model, detect_marks(img, params, full_scale), params)
            pose = f.pose if f.converged else template.pose
            tilt_x, tilt_y = pose.tilt_rad
            rows.append({"landmarks": pose.project(lifted).ravel().tolist(),
                         "tx_px": float(pose.shift[0]), "ty_px": float(pose.shift[1]),
                         "theta_rad": pose.theta_rad, "scale": pose.scale, "tilt_x_rad": tilt_x, "tilt_y_rad": tilt_y,
                         "converged": f.converged, "n_features": f.n_detected, "n_matches": f.n_matched,
                         "n_inliers": f.n_fitted, "residual_px": f.residual_px})
        if progress is not None:
            progress(len(chunk))
    return pd.DataFrame(rows)


def failed_marks_table(n_images: int, template_landmarks: np.ndarray) -> pd.DataFrame:
    """:func:`register_marks`'s table for a data set the method cannot register at all (no
    model, or no pose of the template): every image keeps the template's landmarks, its pose
    columns the identity (the template's pose is unknown), ``converged = False``."""
    lm = np.asarray(template_landmarks, float).ravel().tolist()
    return pd.DataFrame({"landmarks": [lm] * n_images, "tx_px": 0.0, "ty_px": 0.0, "theta_rad": 0.0, "scale": 1.0,
                         "tilt_x_rad": 0.0, "tilt_y_rad": 0.0, "converged": False, "n_features": 0, "n_matches": 0,
                         "n_inliers": 0, "residual_px": np.nan}, index=range(n_images))
