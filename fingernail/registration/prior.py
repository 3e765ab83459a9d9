"""Registration methods that came before the AAM (dissertation §3.2.1), for comparison.

Each method estimates, for every image, a similarity transform from a *template* image to
the image; the image's landmarks are the template's landmarks carried by that transform,
so the methods produce the same artefacts as the AAM (landmarks, then textures in the
standard model's frame) and are scored the same way. The finger is assumed a flat plane
moving in the image plane, which is these methods' assumption and their defect: the
finger's deformation under force (the nail moving against the skin edge) is ignored.

- **Scaled rigid body** (``rigid``): threshold the finger against the background (Otsu on
  the gray image), keep the largest connected component, and take its centroid, its major
  axis (second moments) and its width across that axis. Choice: the scale is the ratio of
  the widths (standard deviation across the major axis), because the finger leaves the
  camera's view at its proximal end, so its extent along the axis is cut by the frame.
- **Harris + RANSAC** (``harris``): Harris corners (``cv2.goodFeaturesToTrack``) on the
  finger of the template and of the image, matched by the normalised cross-correlation of
  their neighbourhoods (mutual best matches above a threshold), and a similarity fitted
  robustly (``cv2.estimateAffinePartial2D`` with RANSAC).
- **Canny + RANSAC** (``canny``): the same with Canny edge points (``cv2.Canny`` after a
  Gaussian of standard deviation σ) as the features.
- **Hand-to-Finger Transform** (``hand_to_finger``, [32] in the dissertation): skin pixels are
  those whose colour is within an angle of a skin colour vector; fingertip pixels are skin
  pixels whose square neighbourhood (box sums of the integral image) is mostly skin, the
  fingertip their centroid at the distal end; the finger direction is the radial line that
  bisects the chord where a circle about the fingertip crosses the skin; then the scaled
  rigid body from the tip, that direction and the chord's length. Choices where [32] leaves
  them to the user: the skin colour vector is the template finger's mean colour (so it
  follows the subject and the LED), the circle's radius a multiple of the template finger's
  width, the fingertip the candidates within one neighbourhood of the most distal one, and
  the distal direction the template's (the finger points the same way in every image).

The dissertation tuned these methods' parameters for each data set; :func:`tune_prior` does
the same for the feature methods by a measure that needs no truth: on a sample of the data
set's images, the share registered (enough RANSAC inliers), then the median inlier count,
over a small grid (:data:`TUNING_GRID`); ties keep the grid's first values, the defaults.

The dissertation notes RANSAC made the Harris method unrepeatable; here OpenCV's generator
is seeded per image (:func:`cv2.setRNGSeed`), so a rerun gives the same result. An image for
which a method finds no transform (too few matches or inliers) keeps the template's pose and
is flagged ``converged = False``: it is kept, never dropped, and counted in the log.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
import pandas as pd

from fingernail.vocab import PRIOR_METHODS


@dataclass(frozen=True)
class PriorParams:
    """Settings of the prior registration methods (``analysis.prior_methods``).

    Attributes
    ----------
    blur_sigma_px
        Gaussian σ before thresholding, corner and edge detection (the Canny method's σ).
    opening_px
        Side of the square structuring element of the morphological opening that separates
        the finger from thin fixture parts before the connected-component analysis.
    max_features
        Corners (or edge points, evenly subsampled along the edge list) kept per image.
    harris_quality, harris_min_distance_px, harris_k
        ``cv2.goodFeaturesToTrack``: minimal corner quality relative to the best, minimal
        distance between corners, and the Harris detector's ``k``.
    canny_low, canny_high
        Hysteresis thresholds of ``cv2.Canny`` on the 0–255 gray image.
    patch_radius_px
        Neighbourhood ``(2r+1)²`` correlated between features.
    min_correlation
        Normalised cross-correlation a match needs.
    ransac_threshold_px, ransac_iterations, ransac_confidence
        ``cv2.estimateAffinePartial2D``: inlier reprojection threshold, iterations, confidence.
    min_inliers
        Fewer RANSAC inliers than this is a failed registration.
    hft_max_angle_deg
        Hand-to-Finger Transform: a pixel is skin when the angle between its colour and the
        skin colour vector is below this.
    hft_window_px, hft_min_fraction
        A skin pixel is a fingertip candidate when at least this fraction of its
        ``(2w+1)²`` neighbourhood is skin.
    hft_radius_widths
        Radius of the circle about the fingertip, in template finger widths.
    hft_max_scale
        A Hand-to-Finger fit whose scale is above this (or below its inverse) failed.
    tune
        Before a data set is registered, choose the feature methods' settings for it
        (:func:`tune_prior`, over :data:`TUNING_GRID`); False keeps these settings.
    """

    blur_sigma_px: float = 1.5
    opening_px: int = 5
    max_features: int = 400
    harris_quality: float = 0.001
    harris_min_distance_px: float = 4.0
    harris_k: float = 0.04
    canny_low: float = 10.0
    canny_high: float = 30.0
    patch_radius_px: int = 7
    min_correlation: float = 0.8
    ransac_threshold_px: float = 2.0
    ransac_iterations: int = 2000
    ransac_confidence: float = 0.995
    min_inliers: int = 8
    hft_max_angle_deg: float = 8.0
    hft_window_px: int = 7
    hft_min_fraction: float = 0.6
    hft_radius_widths: float = 0.75
    hft_max_scale: float = 1.3
    tune: bool = True

    def __post_init__(self) -> None:
        if self.patch_radius_px < 1 or self.max_features < 3 or self.min_inliers < 2:
            raise ValueError(f"need patch_radius_px >= 1, max_features >= 3 and min_inliers >= 2, got {self}")
        if not 0 < self.canny_low <= self.canny_high:
            raise ValueError(f"need 0 < canny_low <= canny_high, got {self.canny_low}, {self.canny_high}")


@dataclass(frozen=True)
class PriorFit:
    """The transform of one image: ``matrix`` (2×3, template → image), success, evidence."""

    matrix: np.ndarray
    converged: bool
    n_features: int
    n_matches: int
    n_inliers: int

    @property
    def scale(self) -> float:
        return float(np.hypot(self.matrix[0, 0], self.matrix[1, 0]))

    @property
    def theta_rad(self) -> float:
        return float(np.arctan2(self.matrix[1, 0], self.matrix[0, 0]))


IDENTITY = np.hstack([np.eye(2), np.zeros((2, 1))])


def gray_255(image: np.ndarray, full_scale: float = 255.0) -> np.ndarray:
    """The image's channel mean as float32 on the 0–255 scale (8- or 16-bit input)."""
    img = np.asarray(image)
    if img.ndim == 3:   # exact integer sums in float32 (one pass), then one division
        s = cv2.transform(img[:, :, :3].astype(np.float32), np.ones((1, 3)))
        return s / np.float32(3.0 * float(full_scale) / 255.0)
    return (img * (255.0 / float(full_scale))).astype(np.float32)


def smoothed(gray: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian-smoothed gray image (σ in px; 0 = unchanged)."""
    return cv2.GaussianBlur(gray, (0, 0), sigma_px) if sigma_px > 0 else gray


def finger_mask(gray: np.ndarray, opening_px: int = 5) -> np.ndarray:
    """Boolean mask of the finger: Otsu threshold, an opening, the largest connected component.

    Raises ValueError when nothing stands out of the background.
    """
    u8 = np.clip(gray, 0, 255).astype(np.uint8)
    _, binary = cv2.threshold(u8, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if opening_px > 1:
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((opening_px, opening_px), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    if n < 2:
        raise ValueError("no foreground component: the finger does not stand out of the background")
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == largest


@dataclass(frozen=True)
class BlobPose:
    """Centroid (px), major-axis angle (rad) and width (px, s.d. across the axis) of a mask."""

    centroid: np.ndarray
    angle_rad: float
    width_px: float


def blob_pose(mask: np.ndarray, reference_angle_rad: float | None = None) -> BlobPose:
    """Second-moment pose of a boolean mask (the scaled rigid body's measurements).

    The major axis has two directions; the one nearer ``reference_angle_rad`` is taken (a
    finger cannot turn round between frames), else the one pointing to +y.
    """
    m = cv2.moments(np.asarray(mask, np.uint8), binaryImage=True)   # one pass, in float64
    n = m["m00"]
    if n < 3:
        raise ValueError("mask has fewer than 3 pixels")
    c = np.array([m["m10"], m["m01"]]) / n
    cov = np.array([[m["mu20"], m["mu11"]], [m["mu11"], m["mu02"]]]) / (n - 1)   # np.cov's n − 1
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    angle = float(np.arctan2(major[1], major[0]))
    ref = np.pi / 2 if reference_angle_rad is None else reference_angle_rad
    if np.cos(angle - ref) < 0:
        angle = float(np.arctan2(-major[1], -major[0]))
    return BlobPose(c, angle, float(np.sqrt(max(evals[0], 0.0))))


def similarity_between(template: BlobPose, image: BlobPose) -> np.ndarray:
    """2×3 similarity taking the template's blob onto the image's blob."""
    s = image.width_px / template.width_px
    a = image.angle_rad - template.angle_rad
    r = s * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.hstack([r, (image.centroid - r @ template.centroid)[:, None]])


def harris_points(gray: np.ndarray, mask: np.ndarray, p: PriorParams) -> np.ndarray:
    """``(k, 2)`` Harris corners (x, y) inside ``mask``."""
    pts = cv2.goodFeaturesToTrack(gray, maxCorners=p.max_features, qualityLevel=p.harris_quality,
                                  minDistance=p.harris_min_distance_px, mask=mask.astype(np.uint8),
                                  useHarrisDetector=True, k=p.harris_k)
    return np.zeros((0, 2)) if pts is None else pts.reshape(-1, 2).astype(np.float64)


def canny_points(gray: np.ndarray, mask: np.ndarray, p: PriorParams) -> np.ndarray:
    """``(k, 2)`` Canny edge points (x, y) inside ``mask``, evenly subsampled to ``max_features``."""
    edges = cv2.Canny(np.clip(gray, 0, 255).astype(np.uint8), p.canny_low, p.canny_high) > 0
    ys, xs = np.nonzero(edges & mask)
    if xs.size > p.max_features:
        keep = np.linspace(0, xs.size - 1, p.max_features).round().astype(int)
        xs, ys = xs[keep], ys[keep]
    return np.column_stack([xs, ys]).astype(np.float64)


def patch_descriptors(gray: np.ndarray, points: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Zero-mean, unit-norm ``(2r+1)²`` neighbourhoods of ``points``.

    Returns the descriptors ``(k', (2r+1)²)`` and the indices of the points they belong to
    (flat neighbourhoods, which cannot be correlated, are left out).
    """
    if len(points) == 0:
        return np.zeros((0, (2 * radius + 1) ** 2), np.float32), np.zeros(0, np.int64)
    padded = cv2.copyMakeBorder(gray, radius, radius, radius, radius, cv2.BORDER_REFLECT)
    offs = np.arange(-radius, radius + 1)
    xi = np.rint(points[:, 0]).astype(int) + radius
    yi = np.rint(points[:, 1]).astype(int) + radius
    rows = yi[:, None, None] + offs[None, :, None]
    cols = xi[:, None, None] + offs[None, None, :]
    d = padded[rows, cols].reshape(len(points), -1).astype(np.float32)
    d -= d.mean(axis=1, keepdims=True)
    norm = np.linalg.norm(d, axis=1)
    ok = norm > 1e-3 * d.shape[1]
    return d[ok] / norm[ok, None], np.flatnonzero(ok)


def mutual_matches(d_template: np.ndarray, d_image: np.ndarray, min_correlation: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(i, j)`` of mutually best-correlated descriptors above ``min_correlation``."""
    if len(d_template) == 0 or len(d_image) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ncc = d_template @ d_image.T
    best_j = ncc.argmax(axis=1)
    best_i = ncc.argmax(axis=0)
    i = np.arange(len(d_template))
    keep = (best_i[best_j] == i) & (ncc[i, best_j] >= min_correlation)
    return i[keep], best_j[keep]


def skin_mask(image: np.ndarray, skin_rgb: np.ndarray, max_angle_deg: float, opening_px: int = 5) -> np.ndarray:
    """The Hand-to-Finger Transform's skin: pixels whose colour lies within ``max_angle_deg`` of
    ``skin_rgb`` (and not near black, where the colour's angle is noise), opened, the largest
    connected component. Raises ValueError when no pixel is skin."""
    v = np.asarray(image, np.float32)[..., :3]
    s = np.asarray(skin_rgb, np.float32)
    norm = np.sqrt(np.einsum("hwc,hwc->hw", v, v))
    cos = np.einsum("hwc,c->hw", v, s) / np.maximum(norm * float(np.linalg.norm(s)), 1e-12)
    skin = (cos >= np.cos(np.deg2rad(max_angle_deg))) & (norm > 0.2 * float(np.linalg.norm(s)))
    u8 = skin.astype(np.uint8)
    if opening_px > 1:
        u8 = cv2.morphologyEx(u8, cv2.MORPH_OPEN, np.ones((opening_px, opening_px), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(u8, connectivity=8)
    if n < 2:
        raise ValueError("no pixel within the skin colour angle")
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def fingertip(skin: np.ndarray, distal: np.ndarray, window_px: int, min_fraction: float) -> np.ndarray:
    """Centroid ``(x, y)`` of the fingertip: the skin pixels whose ``(2w+1)²`` neighbourhood
    is at least ``min_fraction`` skin (box sums of the integral image), within one
    neighbourhood of the most distal of them along the unit vector ``distal``."""
    w = int(window_px)
    ii = cv2.integral(skin.astype(np.uint8)).astype(np.int64)
    h, wd = skin.shape
    ys, xs = np.nonzero(skin)
    y0, y1 = np.clip(ys - w, 0, h), np.clip(ys + w + 1, 0, h)
    x0, x1 = np.clip(xs - w, 0, wd), np.clip(xs + w + 1, 0, wd)
    count = ii[y1, x1] - ii[y0, x1] - ii[y1, x0] + ii[y0, x0]
    cand = count >= min_fraction * (2 * w + 1) ** 2
    if not cand.any():
        raise ValueError("no fingertip candidate: no skin neighbourhood is full enough")
    pts = np.column_stack([xs[cand], ys[cand]]).astype(np.float64)
    along = pts @ np.asarray(distal, np.float64)
    return pts[along >= along.max() - (2 * w + 1)].mean(axis=0)


def chord_direction(skin: np.ndarray, centre: np.ndarray, radius_px: float, n_samples: int = 720
                    ) -> tuple[float, float]:
    """Where the circle of ``radius_px`` about ``centre`` crosses the skin: the angle (rad) of the
    radial line bisecting the chord of the longest arc on skin, and the chord's length (px)."""
    phi = np.linspace(0.0, 2 * np.pi, n_samples, endpoint=False)
    x = np.rint(centre[0] + radius_px * np.cos(phi)).astype(int)
    y = np.rint(centre[1] + radius_px * np.sin(phi)).astype(int)
    inside = (x >= 0) & (y >= 0) & (x < skin.shape[1]) & (y < skin.shape[0])
    on = np.zeros(n_samples, bool)
    on[inside] = skin[y[inside], x[inside]]
    if on.all() or not on.any():
        raise ValueError("the circle about the fingertip does not cross the finger's edge")
    # longest run of skin samples on the circle (rolled so that no run wraps round)
    start = int(np.argmin(on))
    r = np.roll(on, -start)
    edges = np.diff(np.r_[0, r.astype(np.int8), 0])
    begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    k = int(np.argmax(ends - begins))
    a, b = phi[(begins[k] + start) % n_samples], phi[(ends[k] - 1 + start) % n_samples]
    p1 = centre + radius_px * np.array([np.cos(a), np.sin(a)])
    p2 = centre + radius_px * np.array([np.cos(b), np.sin(b)])
    mid = 0.5 * (p1 + p2) - centre
    return float(np.arctan2(mid[1], mid[0])), float(np.linalg.norm(p2 - p1))


@dataclass(frozen=True)
class FingerPose:
    """The Hand-to-Finger Transform's measurements: fingertip (px), finger direction (rad,
    pointing from the tip towards the hand) and the chord's length (px)."""

    tip: np.ndarray
    angle_rad: float
    chord_px: float


def finger_pose(image: np.ndarray, skin_rgb: np.ndarray, distal: np.ndarray, radius_px: float,
                p: PriorParams) -> FingerPose:
    """Skin, fingertip and chord of one image (:func:`skin_mask`, :func:`fingertip`, :func:`chord_direction`)."""
    skin = skin_mask(image, skin_rgb, p.hft_max_angle_deg, p.opening_px)
    tip = fingertip(skin, distal, p.hft_window_px, p.hft_min_fraction)
    angle, chord = chord_direction(skin, tip, radius_px)
    return FingerPose(tip, angle, chord)


def similarity_of_fingers(template: FingerPose, image: FingerPose) -> np.ndarray:
    """2×3 similarity taking the template's tip, direction and chord onto the image's."""
    s = image.chord_px / template.chord_px
    a = image.angle_rad - template.angle_rad
    r = s * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.hstack([r, (image.tip - r @ template.tip)[:, None]])


@dataclass(frozen=True)
class Template:
    """What a method measured once on the template image."""

    gray: np.ndarray
    mask: np.ndarray
    pose: BlobPose
    points: np.ndarray
    descriptors: np.ndarray


class PriorRegistration:
    """One prior method with its template: ``fit(image) -> PriorFit``.

    Parameters
    ----------
    method
        ``rigid``, ``harris``, ``canny`` or ``hand_to_finger``.
    template
        The template image (RGB, as read).
    params
        :class:`PriorParams`.
    full_scale
        The images' full-scale value (255 for 8-bit, 65535 for 16-bit).
    """

    def __init__(self, method: str, template: np.ndarray, params: PriorParams = PriorParams(),
                 full_scale: float = 255.0) -> None:
        if method not in PRIOR_METHODS:
            raise ValueError(f"unknown prior method {method!r}; expected one of {PRIOR_METHODS}")
        self.method, self.params, self.full_scale = method, params, float(full_scale)
        self.template = self._measure(template, None)
        if method == "hand_to_finger":
            # the per-data-set adjustments [32] leaves to the user, from the template: its finger's
            # colour, its distal direction (against the major axis, which points to the hand) and width
            rgb = np.asarray(template, np.float32)[..., :3]
            self.skin_rgb = rgb[self.template.mask].mean(axis=0)
            a = self.template.pose.angle_rad
            self.distal = -np.array([np.cos(a), np.sin(a)])
            width = 2.0 * np.sqrt(3.0) * self.template.pose.width_px    # full width of a uniform band
            self.radius_px = params.hft_radius_widths * width
            self.finger = finger_pose(template, self.skin_rgb, self.distal, self.radius_px, params)

    def _measure(self, image: np.ndarray, reference_angle: float | None) -> Template:
        p = self.params
        gray = smoothed(gray_255(image, self.full_scale), p.blur_sigma_px)
        mask = finger_mask(gray, p.opening_px)
        pose = blob_pose(mask, reference_angle)
        if self.method in ("rigid", "hand_to_finger"):
            return Template(gray, mask, pose, np.zeros((0, 2)), np.zeros((0, 0), np.float32))
        # features on the finger and its edge: the mask grown by the patch radius
        grown = cv2.dilate(mask.astype(np.uint8), np.ones((2 * p.patch_radius_px + 1,) * 2, np.uint8)) > 0
        pts = (harris_points if self.method == "harris" else canny_points)(gray, grown, p)
        desc, ok = patch_descriptors(gray, pts, p.patch_radius_px)
        return Template(gray, mask, pose, pts[ok], desc)

    def fit(self, image: np.ndarray, seed: int = 0) -> PriorFit:
        """The template → image similarity; ``seed`` seeds OpenCV's RANSAC."""
        p, t = self.params, self.template
        try:
            m = self._measure(image, t.pose.angle_rad)
        except ValueError:  # no finger found: a failed registration, kept and flagged
            return PriorFit(IDENTITY.copy(), False, 0, 0, 0)
        if self.method == "rigid":
            return PriorFit(similarity_between(t.pose, m.pose), True, 0, 0, 0)
        if self.method == "hand_to_finger":
            try:
                f = finger_pose(image, self.skin_rgb, self.distal, self.radius_px, p)
            except ValueError:
                return PriorFit(IDENTITY.copy(), False, 0, 0, 0)
            fit = PriorFit(similarity_of_fingers(self.finger, f), True, 0, 0, 0)
            # the camera is fixed: a finger that seems to grow or shrink by more than this was
            # not found (a fixture or the background passed the colour test), a check needing no truth
            if not 1 / p.hft_max_scale <= fit.scale <= p.hft_max_scale:
                return PriorFit(IDENTITY.copy(), False, 0, 0, 0)
            return fit
        i, j = mutual_matches(t.descriptors, m.descriptors, p.min_correlation)
        if len(i) < max(p.min_inliers, 2):
            return PriorFit(IDENTITY.copy(), False, len(m.points), len(i), 0)
        cv2.setRNGSeed(int(seed) % (2 ** 31))
        matrix, inliers = cv2.estimateAffinePartial2D(
            t.points[i].astype(np.float32), m.points[j].astype(np.float32), method=cv2.RANSAC,
            ransacReprojThreshold=p.ransac_threshold_px, maxIters=p.ransac_iterations,
            confidence=p.ransac_confidence)
        n_in = int(inliers.sum()) if inliers is not None else 0
        if matrix is None or n_in < p.min_inliers:
            return PriorFit(IDENTITY.copy(), False, len(m.points), len(i), n_in)
        return PriorFit(matrix.astype(np.float64), True, len(m.points), len(i), n_in)


def apply_matrix(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points ``(p, 2)`` carried by a 2×3 affine matrix."""
    return points @ matrix[:, :2].T + matrix[:, 2]


def template_index(forces: np.ndarray, candidates: Sequence[int]) -> int:
    """The template: of ``candidates`` (the annotated training images), the one nearest zero force."""
    cand = np.asarray(list(candidates), int)
    if cand.size == 0:
        raise ValueError("no annotated image to serve as the template")
    return int(cand[np.argmin(np.linalg.norm(np.asarray(forces, float)[cand], axis=1))])


TUNING_GRID: dict[str, tuple[float, ...]] = {
    "blur_sigma_px": (1.5, 2.5, 4.0),          # the camera's noise decides how much smoothing features need
    "ransac_threshold_px": (2.0, 5.0),
    "min_correlation": (0.8, 0.65),
}
"""Settings :func:`tune_prior` tries for the feature methods (``harris``, ``canny``); first = default."""
TUNED_METHODS = ("harris", "canny")


def tune_prior(method: str, template_image: np.ndarray, images: Sequence[np.ndarray], params: PriorParams,
               full_scale: float = 255.0, grid: dict[str, tuple[float, ...]] | None = None
               ) -> tuple[PriorParams, pd.DataFrame]:
    """A feature method's settings for one data set, chosen without truth.

    Every combination of ``grid`` (default :data:`TUNING_GRID`) replaces those settings of
    ``params`` and registers the sample ``images``; the best has the largest share
    registered, then the largest median inlier count (ties: the first combination).

    Returns
    -------
    params, trials
        The chosen settings, and one row per combination (its settings, ``registered``,
        ``median_inliers``).
    """
    if method not in TUNED_METHODS:
        raise ValueError(f"only {TUNED_METHODS} are tuned, not {method!r}")
    grid = TUNING_GRID if grid is None else grid
    rows, best, best_key = [], params, None
    for values in itertools.product(*grid.values()):
        trial = replace(params, **dict(zip(grid, values)))
        reg = PriorRegistration(method, template_image, trial, full_scale)
        fits = [reg.fit(img, seed=i) for i, img in enumerate(images)]
        registered = float(np.mean([f.converged for f in fits])) if fits else 0.0
        inliers = float(np.median([f.n_inliers for f in fits])) if fits else 0.0
        rows.append({**dict(zip(grid, values)), "registered": registered, "median_inliers": inliers})
        key = (registered, inliers)
        if best_key is None or key > best_key:
            best, best_key = trial, key
    return best, pd.DataFrame(rows)


def register_prior(method: str, image_chunks: Iterable[Sequence[np.ndarray]], template_image: np.ndarray,
                   template_landmarks: np.ndarray, seeds: Sequence[int], params: PriorParams = PriorParams(),
                   full_scale: float = 255.0, progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Register a data set by a prior method.

    Parameters
    ----------
    method
        ``rigid``, ``harris`` or ``canny``.
    image_chunks
        The data set's images in capture order, in chunks (bounding memory).
    template_image, template_landmarks
        The template and its ``(p, 2)`` landmarks.
    seeds
        One RANSAC seed per image.
    progress
        Called with the number of images done after each chunk.

    Returns
    -------
    DataFrame
        Per image: ``landmarks`` (flattened), ``tx_px, ty_px, theta_rad, scale`` of the
        template → image similarity, ``converged``, ``n_features, n_matches, n_inliers``.
    """
    reg = PriorRegistration(method, template_image, params, full_scale)
    lm = np.asarray(template_landmarks, np.float64)
    rows, k = [], 0
    for chunk in image_chunks:
        for img in chunk:
            f = reg.fit(img, seeds[k])
            rows.append({"landmarks": apply_matrix(f.matrix, lm).ravel().tolist(),
                         "tx_px": float(f.matrix[0, 2]), "ty_px": float(f.matrix[1, 2]),
                         "theta_rad": f.theta_rad, "scale": f.scale, "converged": f.converged,
                         "n_features": f.n_features, "n_matches": f.n_matches, "n_inliers": f.n_inliers})
            k += 1
        if progress is not None:
            progress(len(chunk))
    if k != len(seeds):
        raise ValueError(f"{k} images but {len(seeds)} seeds")
    return pd.DataFrame(rows)
