"""Finger pose in the image: slow drift and occasional repositioning jumps (issue 3).

A :class:`Pose` is a similarity transform of the finger relative to the subject's
reference placement: rotate by ``theta_rad`` (positive clockwise in the y-down image
frame, as in the dissertation) and scale by ``scale`` about the reference nail centre,
then translate by ``(tx_px, ty_px)`` image pixels. Out-of-plane rotation is neglected
(issue 3: "out-of-plane rotation negligible").

:class:`PoseProcess` drifts as an Ornstein–Uhlenbeck process (exact discretisation, so
any ``dt_s`` gives the same statistics) and, as a Poisson process, jumps to a freshly
drawn offset when the subject repositions the finger. Magnitudes follow the issue: a few
px, under 2 degrees, under 2 % scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose:
    """Similarity transform relative to the reference placement; ``Pose()`` is identity."""

    tx_px: float = 0.0
    ty_px: float = 0.0
    theta_rad: float = 0.0
    scale: float = 1.0


def pose_matrix(pose: Pose, centre_xy: tuple[float, float]) -> np.ndarray:
    """2×3 affine matrix ``p' = c + s R(theta) (p - c) + t`` of ``pose`` about ``centre_xy``."""
    c, s = np.cos(pose.theta_rad), np.sin(pose.theta_rad)
    r = pose.scale * np.array([[c, -s], [s, c]])
    cx = np.asarray(centre_xy, float)
    t = cx - r @ cx + np.array([pose.tx_px, pose.ty_px])
    return np.hstack([r, t[:, None]])


@dataclass(frozen=True)
class PoseParams:
    """Statistics of the pose process.

    Attributes
    ----------
    drift_sd_px, drift_sd_rad, drift_sd_scale :
        Stationary standard deviations of the slow drift (translation per axis, rotation,
        relative scale).
    drift_tau_s :
        Correlation time of the drift (the finger settles slowly in the restraint).
    jump_rate_per_s :
        Rate of repositioning jumps (about one every 10 minutes).
    jump_sd_px, jump_sd_rad, jump_sd_scale :
        Standard deviation of the new offset after a jump.
    max_px, max_rad, max_scale :
        Hard limits of the offset (the restraint keeps the finger in place).
    px_scale :
        Multiplies all pixel magnitudes; set it to ``CameraParams.finger_scale``.
    """

    drift_sd_px: float = 1.5
    drift_sd_rad: float = np.deg2rad(0.4)
    drift_sd_scale: float = 0.004
    drift_tau_s: float = 120.0
    jump_rate_per_s: float = 1.0 / 600.0
    jump_sd_px: float = 4.0
    jump_sd_rad: float = np.deg2rad(0.8)
    jump_sd_scale: float = 0.008
    max_px: float = 10.0
    max_rad: float = np.deg2rad(1.9)
    max_scale: float = 0.019
    px_scale: float = 1.0


class PoseProcess:
    """Pose of the finger over a session.

    Parameters
    ----------
    rng :
        The only source of randomness.
    params :
        :class:`PoseParams`; defaults if ``None``.

    The state is the offset ``(tx, ty, theta, log scale)`` = jump offset + OU drift.
    """

    def __init__(self, rng: np.random.Generator, params: PoseParams | None = None) -> None:
        self.rng = rng
        self.params = params or PoseParams()
        p = self.params
        self._sd = np.array([p.drift_sd_px * p.px_scale, p.drift_sd_px * p.px_scale,
                             p.drift_sd_rad, p.drift_sd_scale])
        self._jsd = np.array([p.jump_sd_px * p.px_scale, p.jump_sd_px * p.px_scale,
                              p.jump_sd_rad, p.jump_sd_scale])
        self._lim = np.array([p.max_px * p.px_scale, p.max_px * p.px_scale, p.max_rad, p.max_scale])
        self._drift = self.rng.normal(0.0, 1.0, 4) * self._sd
        self._base = np.zeros(4)

    @property
    def pose(self) -> Pose:
        """Current pose."""
        v = np.clip(self._base + self._drift, -self._lim, self._lim)
        return Pose(float(v[0]), float(v[1]), float(v[2]), float(np.exp(v[3])))

    def step(self, dt_s: float) -> tuple[Pose, bool]:
        """Advance by ``dt_s`` seconds; return the new pose and whether a jump occurred."""
        if dt_s < 0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        p = self.params
        a = np.exp(-dt_s / p.drift_tau_s)  # exact OU discretisation
        self._drift = a * self._drift + np.sqrt(1.0 - a * a) * self._sd * self.rng.normal(size=4)
        jumped = bool(self.rng.random() < -np.expm1(-p.jump_rate_per_s * dt_s))
        if jumped:
            self._base = self.rng.normal(size=4) * self._jsd
        return self.pose, jumped
