"""The simulated calibration camera: the tape on the flotor's contact surface, seen from above
(§2.4.3.1, Fig. 2.5), rendered at the flotor's true pose with the rig's true geometry.

Physics and its magnitudes:

- **Geometry.** The true camera pose, tape corners and z_s are the rig's (:class:`KinematicTruth`):
  camera pose = Table A.1 ± 2 mm / 0.5° (how far a mounted camera sits from where it was
  measured with a ruler and protractor), corners = Table A.1 ± 0.5 mm (tape cut and placed by
  hand), z_s = the true flotor's (Table 2.1 ± its 0.5 mm). Projection is A.9–A.13 (a pinhole
  camera already calibrated, so no distortion).
- **Image.** White tape (reflectance 0.85) on the dark platform (0.12) under the room light,
  with cos⁴ vignetting; each pixel's tape coverage is the box-filtered distance to the nearest
  edge (exact for an axis-aligned edge and symmetric about every edge, so an edge's 50 % level
  is exactly where the projection puts it); lens blur: Gaussian PSF σ = 0.8 px; sensor: shot noise at a full
  well of 10 000 e⁻ and 10 e⁻ read noise, 8-bit output.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fingernail.acquisition.identify.kinematic import TABLE_A1, CameraIntrinsics, project



@dataclass(frozen=True)
class FiducialParams:
    """Physical settings of the calibration view (see the module docstring)."""

    camera_position_sigma_m: float = 2e-3
    camera_angle_sigma_rad: float = float(np.deg2rad(0.5))
    corner_sigma_m: float = 0.5e-3
    tape_reflectance: float = 0.85
    platform_reflectance: float = 0.12
    exposure: float = 0.9            # fraction of full well for reflectance 1 at the image centre
    full_well_e: float = 10_000.0
    read_noise_e: float = 10.0
    psf_sigma_px: float = 0.8


@dataclass(frozen=True)
class KinematicTruth:
    """The rig's true static parameters φ (A.49's order, m and rad)."""

    phi: np.ndarray

    @classmethod
    def draw(cls, rng: np.random.Generator, z_s_m: float, params: FiducialParams = FiducialParams()) -> "KinematicTruth":
        """Table A.1 plus the build errors of :class:`FiducialParams`; ``z_s_m`` is the true flotor's."""
        phi = TABLE_A1.copy()
        phi[0:3] += rng.standard_normal(3) * params.camera_position_sigma_m
        phi[3:6] += rng.standard_normal(3) * params.camera_angle_sigma_rad
        phi[6] = z_s_m
        phi[7:15] += rng.standard_normal(8) * params.corner_sigma_m
        return cls(phi=phi)


def tape_coverage(uv: np.ndarray, x0: int, x1: int, y0: int, y1: int) -> np.ndarray:
    """Fraction of each pixel of the box ``[x0, x1) × [y0, y1)`` covered by the convex
    quadrilateral ``uv`` ``(4, 2)`` (pixel centres at integer coordinates)."""
    yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float64)
    centre = uv.mean(0)
    d = np.full(xx.shape, np.inf)
    for a, b in zip(uv, np.roll(uv, -1, axis=0)):
        n = np.array([b[1] - a[1], a[0] - b[0]]) / np.hypot(*(b - a))
        if n @ (centre - a) < 0:                     # normal into the tape
            n = -n
        d = np.minimum(d, (xx - a[0]) * n[0] + (yy - a[1]) * n[1])
    return np.clip(d + 0.5, 0.0, 1.0).astype(np.float32)


def render_tape(phi: np.ndarray, pose: np.ndarray, rng: np.random.Generator,
                intrinsics: CameraIntrinsics = CameraIntrinsics(),
                params: FiducialParams = FiducialParams()) -> tuple[np.ndarray, np.ndarray]:
    """One RGB frame ``(H, W, 3)`` uint8 of the tape at the flotor ``pose`` ``(6,)``, and the
    exact corner positions ``(4, 2)`` [px] it shows (NaN for a corner outside the frame)."""
    W, H = intrinsics.width, intrinsics.height
    uv = project(phi, np.asarray(pose, float)[None], intrinsics)[0]          # (4, 2)
    coverage = np.zeros((H, W), np.float32)
    x0 = int(np.clip(np.floor(uv[:, 0].min()) - 2, 0, W))
    x1 = int(np.clip(np.ceil(uv[:, 0].max()) + 2, 0, W))
    y0 = int(np.clip(np.floor(uv[:, 1].min()) - 2, 0, H))
    y1 = int(np.clip(np.ceil(uv[:, 1].max()) + 2, 0, H))
    if x1 > x0 and y1 > y0:
        coverage[y0:y1, x0:x1] = tape_coverage(uv, x0, x1, y0, y1)
    refl = params.platform_reflectance + (params.tape_reflectance - params.platform_reflectance) * coverage
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    r2 = ((xx - W / 2) ** 2 + (yy - H / 2) ** 2) / abs(intrinsics.f_px) ** 2
    vignette = 1.0 / (1.0 + r2) ** 2                                          # cos⁴ of the field angle
    signal = cv2.GaussianBlur(refl * vignette, (0, 0), params.psf_sigma_px) * params.exposure * params.full_well_e
    electrons = rng.poisson(np.maximum(signal, 0.0)) + rng.standard_normal(signal.shape) * params.read_noise_e
    grey = np.clip(np.round(electrons / params.full_well_e * 255.0), 0, 255).astype(np.uint8)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= W - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= H - 1)
    return np.repeat(grey[..., None], 3, axis=2), np.where(inside[:, None], uv, np.nan)


class SimFiducialCamera:
    """The calibration camera of a simulated rig (a :class:`~fingernail.acquisition.devices.CalibrationCamera`):
    renders the tape at the servo's true pose."""

    def __init__(self, truth: KinematicTruth, servo, rng: np.random.Generator,
                 intrinsics: CameraIntrinsics = CameraIntrinsics(), params: FiducialParams = FiducialParams()) -> None:
        self.truth, self.servo, self.rng, self.intrinsics, self.params = truth, servo, rng, intrinsics, params

    def capture(self) -> np.ndarray:
        image, _ = render_tape(self.truth.phi, self.servo.true_pose, self.rng, self.intrinsics, self.params)
        return image
