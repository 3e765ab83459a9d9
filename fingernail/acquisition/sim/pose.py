"""Finger pose in the image: slow drift and occasional repositioning jumps.

A :class:`FingerPose` is a similarity transform of the finger relative to the subject's
reference placement: rotate by ``theta_rad`` (positive clockwise in the y-down image
frame, as in the dissertation) and scale by ``scale`` about the reference nail centre,
then translate by ``(tx_px, ty_px)`` image pixels. Out-of-plane rotation is neglected:
the restraint guides the proximal phalanx and the camera looks down on the nail (§2.3.2).

:class:`PoseProcess` drifts as an Ornstein–Uhlenbeck process (exact discretisation, so
any ``dt_s`` gives the same statistics) and, as a Poisson process, jumps to a freshly
drawn offset when the subject repositions the finger. Magnitudes: a few px, under 2
degrees, under 2 % scale (a finger resting in its restraint).

:func:`finger_motion_pose` adds the motion the subject makes with the whole finger. The
camera stands on a static frame (§2.2) while the restraint only guides the proximal
phalanx and the subject moves the finger to keep the flotor in the workspace (§2.3.2), so
the finger's displacement at the rig (simulated by :mod:`fingernail.acquisition.sim.rig`)
moves the nail in the image: lateral/distal displacement translates it, the lateral part
also turns the finger about the MCP joint 8 cm proximal (§2.3.2), and motion towards the
camera magnifies it. :func:`compose` stacks that on the restraint drift above; the truth
pose of an image is that composition. The subject places the finger afresh at the start of
each trajectory and after a fault, so its displacement then returns to zero: a step of up
to tens of px that the truth's ``jump`` flag (the restraint process only) does not mark.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FingerPose:
    """Similarity transform relative to the reference placement; ``FingerPose()`` is identity."""

    tx_px: float = 0.0
    ty_px: float = 0.0
    theta_rad: float = 0.0
    scale: float = 1.0


def rotation(theta_rad: float) -> np.ndarray:
    """2×2 rotation by ``theta_rad`` (clockwise on screen in the y-down image frame)."""
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s], [s, c]])


def pose_matrix(pose: FingerPose, centre_xy: tuple[float, float]) -> np.ndarray:
    """2×3 affine matrix ``p' = c + s R(theta) (p - c) + t`` of ``pose`` about ``centre_xy``."""
    r = pose.scale * rotation(pose.theta_rad)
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


def compose(outer: FingerPose, inner: FingerPose) -> FingerPose:
    """The pose of applying ``inner`` and then ``outer`` (both about the same centre), exactly."""
    t = outer.scale * rotation(outer.theta_rad) @ np.array([inner.tx_px, inner.ty_px])
    return FingerPose(float(outer.tx_px + t[0]), float(outer.ty_px + t[1]),
                float(outer.theta_rad + inner.theta_rad), float(outer.scale * inner.scale))


@dataclass(frozen=True)
class FingerMotionParams:
    """How the finger's displacement at the rig shows in the static camera.

    Attributes
    ----------
    enabled :
        ``False`` keeps the finger still in the image (the restraint drift only).
    mcp_lever_mm :
        Distance from the MCP joint to the fingertip, the pivot of lateral motion
        (8 cm, §2.3.2; used for the thumb too, for want of a figure).
    nail_to_tip_mm :
        Distance from the nail centre back from the fingertip (the pad's contact point):
        turning about the MCP, the nail centre moves ``(L − a)/L`` of the tip's lateral
        displacement.
    camera_distance_mm :
        Working distance from the lens to the nail; motion towards the camera magnifies the
        finger by ``D / (D − dz)``. The dissertation does not state it; 150 mm is the
        distance at which a C-mount lens of 25 mm focal length frames the ≈75 mm field of
        its 1024 px image (13.6 px/mm).
    scale :
        Multiplies the displacement the camera sees (1 = the rig's; the sensitivity study's knob).
    """

    enabled: bool = True
    mcp_lever_mm: float = 80.0
    nail_to_tip_mm: float = 8.0
    camera_distance_mm: float = 150.0
    scale: float = 1.0


def finger_motion_pose(displacement_m: np.ndarray, px_per_mm: float, ref_angle_rad: float,
                       params: FingerMotionParams | None = None) -> FingerPose:
    """Image pose of a finger displaced by ``displacement_m`` from where it was placed.

    Parameters
    ----------
    displacement_m :
        ``(3,)`` displacement in the data frame [m]: x lateral, y distal, z towards the
        camera (:meth:`fingernail.acquisition.sim.rig.SimRig.finger_displacement`).
    px_per_mm :
        Image scale at the nail (``Subject.px_per_mm``).
    ref_angle_rad :
        Rotation of the canonical patch (finger pointing up, x lateral) into the frame
        (``Subject.ref_angle_rad``: index up, thumb left).
    params :
        :class:`FingerMotionParams`; defaults if ``None``.
    """
    p = params or FingerMotionParams()
    d_mm = 1e3 * p.scale * np.asarray(displacement_m, float)
    if not p.enabled or not np.all(np.isfinite(d_mm)):
        return FingerPose()
    # a lateral tip displacement about a pivot proximal to the nail turns the finger's
    # distal end towards +x: positive (clockwise, y down) in-plane rotation; the nail
    # centre, nearer the pivot, moves (L − a)/L as far laterally
    theta = float(np.arcsin(np.clip(d_mm[0] / p.mcp_lever_mm, -1.0, 1.0)))
    lateral = d_mm[0] * (p.mcp_lever_mm - p.nail_to_tip_mm) / p.mcp_lever_mm
    # canonical patch: +x lateral, −y distal; then the patch's rotation into the frame.
    # Magnification is taken about the nail centre (the finger fills the middle of the view)
    t = rotation(ref_angle_rad) @ np.array([lateral, -d_mm[1]]) * px_per_mm
    scale = float(p.camera_distance_mm / (p.camera_distance_mm - d_mm[2]))
    return FingerPose(float(t[0]), float(t[1]), theta, scale)


class PoseProcess:
    """FingerPose of the finger over a session.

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
    def pose(self) -> FingerPose:
        """Current pose."""
        v = np.clip(self._base + self._drift, -self._lim, self._lim)
        return FingerPose(float(v[0]), float(v[1]), float(v[2]), float(np.exp(v[3])))

    def step(self, dt_s: float) -> tuple[FingerPose, bool]:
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
