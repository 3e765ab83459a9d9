"""Fiducial ink marks drawn on the finger and the stereo camera that sees them (the
2-D-to-3-D registration of §3.2.1 and its reference [3]: "a stereo image of the finger is
used to generate a 3-D model of the finger ... 2-D images are registered to this model
using fiducial marks that are drawn on the finger").

Only a session that asks for them has marks (``InkParams.enabled``): the ink hides the skin's
colour under it, which is the method's cost the dissertation names.

Physics and its magnitudes:

- **The marks.** Dots of permanent-marker ink, ``radius_mm`` 0.35 (a fine felt tip), drawn by
  the experimenter at fixed places relative to the nail and the finger's outline
  (:func:`mark_centres`): on the skin of the lateral nail folds, proximal to the cuticle (near
  the middle and out on the side, so the marks stand at different heights) and distal to the
  free margin (never on the nail, whose colour is the signal).
  They are drawn on the canonical patch, so they move with the tissue: with the pose, the
  force's deformation and a new placement. The dye film's double-pass transmittance
  ``transmittance`` (0.1) multiplies the skin's reflectance under it; the dot's edge is
  anti-aliased over one pixel.
- **The finger's relief.** The simulator's finger is an image patch whose out-of-plane roll
  moves the nail and the skin near it sideways by ``nail_height · sin(roll)``
  (:mod:`.placement`: the nail 6 mm above the roll axis, the lateral displacement field
  ``disp[0]`` fading to zero at the silhouette). The stereo view uses the same relief: the
  height above the roll axis of a patch point is ``nail_height_mm × disp[0]`` (a plateau over
  the nail whose sides fall over the lateral skin), so the model the stereo pair yields is the
  finger the session's images show.
- **The stereo camera.** A second camera beside the first, turned by ``stereo_angle_deg`` (8°)
  about the finger's long axis at its reference placement, under the same weak perspective
  (the finger is 150 mm from the lens and ≈ 15 mm wide). Its image is delivered rectified
  to the first camera's pixel grid (the stereo rig is calibrated): a surface point at lateral
  coordinate ``u`` and height ``h(u)`` above the axis shows at ``u cos α + h(u) sin α``, the
  coordinate along the axis unchanged. The renderer inverts that map exactly, row by row; where
  the relief falls faster than ``cot α`` (steep sides of some fingers) the skin turned away
  is hidden behind the crest, and a mark there is not seen by the second camera.
  The pair is captured once, at the session's start, the finger resting at its reference
  placement under no force; ``session.json`` records the calibration (:func:`stereo_calibration`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from fingernail.acquisition.sim.subject import Subject

MIN_MARKS = 6
"""Fewest marks that fit on a finger for the session to be recorded (a 3-D pose needs ≥ 4)."""


@dataclass(frozen=True)
class InkParams:
    """The fiducial marks and the stereo camera of a session (module docstring).

    Attributes
    ----------
    enabled
        Draw the marks and capture the stereo pair (off: the session of every other study).
    radius_mm
        Radius of an ink dot.
    transmittance
        Double-pass transmittance of the dye film (the skin's reflectance under it is multiplied by it).
    fold_gap_mm
        Distance of the nail-fold marks outside the nail's lateral edge.
    stereo_angle_deg
        Rotation of the stereo camera about the finger's long axis (8°).
    nail_height_mm
        Height of the nail above the roll axis; a session sets it to its placement's
        (:class:`.placement.PlacementParams`), whose roll moves the nail by the same relief.
    """

    enabled: bool = False
    radius_mm: float = 0.35
    transmittance: float = 0.1
    fold_gap_mm: float = 1.2
    stereo_angle_deg: float = 8.0
    nail_height_mm: float = 6.0

    def __post_init__(self) -> None:
        if self.radius_mm <= 0 or not 0 <= self.transmittance < 1:
            raise ValueError(f"ink marks need radius_mm > 0 and transmittance in [0, 1), got {self}")
        if not 0 < abs(self.stereo_angle_deg) < 45:
            raise ValueError(f"stereo_angle_deg must be in (0, 45) in magnitude, got {self.stereo_angle_deg}")

    def as_dict(self) -> dict:
        return asdict(self)


def _half_width(mask_row: np.ndarray, origin_x: float) -> float:
    """Half the extent (canonical px about x = 0) of a row of a mask; 0 where it is empty."""
    on = np.flatnonzero(mask_row)
    return float(min(-(on[0] + origin_x), on[-1] + origin_x)) if on.size else 0.0


def mark_centres(subject: Subject, params: InkParams) -> np.ndarray:
    """Where the experimenter draws the marks, ``(n, 2)`` patch px (inside the finger only).

    Places relative to the nail bed (canonical ``y`` from ``−b_d`` distal to ``b_p``
    proximal) and the finger's outline, so they suit a narrow index finger and a broad thumb:
    on the lateral nail folds at 30 % and 70 % of the nail's length, ``fold_gap_mm`` outside the
    nail's edge (or half way to the finger's edge if that is nearer); on the side skin three
    quarters of the way from the nail's edge to the finger's at mid-nail (at least 1 mm of skin
    beyond the dot, where the silhouette still frames it); on the skin 2.5 mm
    proximal to the cuticle, at 40 % of the nail's half width and at 75 % of the finger's;
    and half way from the free margin to the fingertip. A place whose dot would not lie on the
    finger with half a millimetre of skin around it is skipped.

    Raises
    ------
    ValueError
        If fewer than :data:`MIN_MARKS` fit.
    """
    ppm, info = subject.px_per_mm, subject.info
    ox, oy = float(subject.origin[0]), float(subject.origin[1])
    a = 0.5 * info["nail_width_px"]
    b_d, b_p = info["nail_half_lengths"]
    finger = subject.alpha > 0.98
    nail = np.asarray(subject.nail_contour, float) + subject.origin        # canonical

    def row(y: float) -> int:
        return int(np.clip(round(y - oy), 0, finger.shape[0] - 1))

    def nail_half(y: float) -> float:
        near = nail[np.abs(nail[:, 1] - y) <= 2.0]
        return float(np.abs(near[:, 0]).max()) if len(near) else a

    places = []
    for t in (0.3, 0.7):
        y = -b_d + t * (b_d + b_p)
        n_half, f_half = nail_half(y), _half_width(finger[row(y)], ox)
        x = min(n_half + params.fold_gap_mm * ppm, 0.5 * (n_half + f_half))
        places += [(-x, y), (x, y)]
    y = 0.5 * (b_p - b_d)      # the side skin near the finger's edge, low on its relief
    n_half, f_half = nail_half(y), _half_width(finger[row(y)], ox)
    x = min(n_half + 0.75 * (f_half - n_half), f_half - (params.radius_mm + 1.0) * ppm)
    places += [(-x, y), (x, y)]
    y = b_p + 2.5 * ppm
    f_half = _half_width(finger[row(y)], ox)
    places += [(s * x, y) for x in (0.4 * a, 0.75 * f_half) for s in (-1, 1)]
    places.append((0.0, 0.5 * (-b_d - info["free_margin_px"] + info["tip_y"])))
    centres = np.asarray(places, float) - subject.origin
    r = (params.radius_mm + 0.5) * ppm + 1.0
    H, W = subject.patch_shape
    keep = []
    for c in centres:
        x0, x1 = int(np.floor(c[0] - r)), int(np.ceil(c[0] + r)) + 1
        y0, y1 = int(np.floor(c[1] - r)), int(np.ceil(c[1] + r)) + 1
        inside = 0 <= x0 and 0 <= y0 and x1 <= W and y1 <= H
        keep.append(inside and bool(np.all(finger[y0:y1, x0:x1])))
    centres = centres[np.asarray(keep, bool)]
    if len(centres) < MIN_MARKS:
        raise ValueError(f"only {len(centres)} fiducial marks fit on the {subject.finger} finger; "
                         f"at least {MIN_MARKS} are needed (ink radius {params.radius_mm} mm)")
    return centres


def ink_factor(subject: Subject, params: InkParams) -> np.ndarray:
    """``(Hp, Wp)`` float32 factor on the patch's reflectance: 1 on bare skin, the
    transmittance under a dot, linear over the one-pixel anti-aliased edge (cached)."""
    key = ("ink", params.radius_mm, params.transmittance, params.fold_gap_mm)
    if key not in subject.cache:
        H, W = subject.patch_shape
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
        r = np.float32(params.radius_mm * subject.px_per_mm)
        cover = np.zeros((H, W), np.float32)
        for c in mark_centres(subject, params):
            d = np.sqrt((xx - np.float32(c[0])) ** 2 + (yy - np.float32(c[1])) ** 2)
            np.maximum(cover, np.clip(r + 0.5 - d, 0.0, 1.0), out=cover)
        subject.cache[key] = (1.0 - cover * np.float32(1.0 - params.transmittance)).astype(np.float32)
    return subject.cache[key]


def relief_px(subject: Subject, params: InkParams) -> np.ndarray:
    """``(Hp, Wp)`` height of the finger's surface above its roll axis, px (module docstring)."""
    return (params.nail_height_mm * subject.px_per_mm * subject.disp[0, ..., 0]).astype(np.float32)


@dataclass(frozen=True, eq=False)
class StereoView:
    """The stereo camera's view of a patch: the image's displacement and the exact forward map.

    ``displacement`` ``(Hp, Wp, 2)`` is added to the force's deformation by the renderer; the
    truth maps points with :meth:`forward` instead of the renderer's fixed point (``p − D(p) = c``),
    whose contraction ``|D′| < 1`` fails on the relief's falling side. Captured under no force, where
    the sum of the two displacements is their composition.
    """

    displacement: np.ndarray
    relief: np.ndarray
    origin_x: float
    angle_rad: float

    def forward(self, points: np.ndarray) -> np.ndarray:
        """Patch points ``(n, 2)`` → where the stereo view shows them (patch px)."""
        pts = np.asarray(points, float)
        H, W = self.relief.shape
        x = np.clip(pts[:, 0], 0, W - 1)
        y = np.clip(pts[:, 1], 0, H - 1)
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        x1, y1 = np.minimum(x0 + 1, W - 1), np.minimum(y0 + 1, H - 1)
        fx, fy = x - x0, y - y0
        r = self.relief
        h = ((1 - fx) * (1 - fy) * r[y0, x0] + fx * (1 - fy) * r[y0, x1] + (1 - fx) * fy * r[y1, x0]
             + fx * fy * r[y1, x1])
        out = pts.copy()
        u = pts[:, 0] + self.origin_x
        out[:, 0] = u * np.cos(self.angle_rad) + h * np.sin(self.angle_rad) - self.origin_x
        return out


def stereo_view(subject: Subject, params: InkParams) -> StereoView:
    """The stereo view: its displacement of the patch, ``(Hp, Wp, 2)`` px (the image samples
    the patch at ``p − D(p)``), and its forward map.

    The surface point ``c`` (lateral canonical coordinate) shows at ``p(c) = c cos α + h(c) sin α``;
    ``D(p) = p − c(p)``, the map inverted exactly row by row: where ``p(c)`` increases along a
    row, ``c(p)`` is its linear interpolation, all rows at once (each row offset past the
    previous one's range); where the relief falls faster than ``cot α`` the points it turns away
    are hidden behind the crest.
    """
    alpha = np.deg2rad(params.stereo_angle_deg)
    H, W = subject.patch_shape
    relief = relief_px(subject, params).astype(np.float64)
    ox = float(subject.origin[0])
    c = np.arange(W, dtype=np.float64)
    shown = (c + ox) * np.cos(alpha) + relief * np.sin(alpha) - ox           # (H, W) p of each c
    # where the relief falls faster than cot α the turned camera sees its side from behind: those
    # points hide behind the crest (the running maximum), a sliver of zero width in the view
    shown = np.maximum.accumulate(shown, axis=1) + c * 1e-9
    span = float(shown.max() - shown.min()) + W + 1.0
    offset = np.arange(H, dtype=np.float64)[:, None] * span
    inverse = np.interp((c[None, :] + offset).ravel(), (shown + offset).ravel(), np.tile(c, H))
    d = np.zeros((H, W, 2), np.float32)
    d[..., 0] = (c[None, :] - inverse.reshape(H, W)).astype(np.float32)
    return StereoView(d, relief.astype(np.float32), ox, float(alpha))


def stereo_calibration(subject: Subject, aoi_matrix: np.ndarray, params: InkParams) -> dict:
    """The stereo rig's calibration for ``session.json``: the rotation angle and the axis it
    turns about, in the first camera's AOI px.

    Parameters
    ----------
    subject
        The finger (its reference placement defines the axis).
    aoi_matrix
        2×3 patch → AOI affine at the reference pose (:func:`.camera.patch_to_aoi`).
    params
        The marks and the stereo camera.

    Returns
    -------
    dict
        ``angle_deg``, ``axis_point_px`` (a point of the axis), ``axis_direction`` (unit,
        along the finger, proximal) and ``lateral_direction`` (unit, canonical +x), and the
        ink's settings.
    """
    A = np.asarray(aoi_matrix, float)
    point = A[:, :2] @ (-np.asarray(subject.origin, float)) + A[:, 2]
    lateral = A[:, 0] / np.linalg.norm(A[:, 0])
    along = A[:, 1] / np.linalg.norm(A[:, 1])
    return {"angle_deg": float(params.stereo_angle_deg), "axis_point_px": [float(v) for v in point],
            "axis_direction": [float(v) for v in along], "lateral_direction": [float(v) for v in lateral],
            "ink": params.as_dict()}
