"""The simulated MLHD under its own pose servo, with no finger on the plate: the device the
identification experiments of §2.4.3 run on.

- **Dynamics.** The exact Newton–Euler equations A.3 (H(Θ) of A.6 with ⁰R_f at the current
  angles, the velocity terms V of A.7 in their physical form ``ω × (R I Rᵀ) ω``, gravity A.8),
  not the linearisation the 1 kHz force loop uses, because identification fits exactly these
  terms. Angles integrate as θ̇ = ω (as :class:`~fingernail.acquisition.sim.flotor.SimFlotor`;
  angles < 8°). Semi-implicit Euler at 1 kHz. The coil wrench is the command through the rig's
  :class:`~fingernail.acquisition.sim.flotor.ActuatorModel` (its gain and coupling errors), limited to ±20 N / ±4 N·m.
- **Servo.** A PD pose controller with the nominal model's gravity compensation, tuned to
  10 Hz at damping 0.7 on the nominal inertias (the MLHD's built-in controller; its gains only
  shape the excitation, the identification never uses them). It acts on the measured pose, its
  velocity from a 100 Hz first-order filtered difference.
- **Pose sensing.** The optical sensors' noise: σ = 2 µm per position axis and 60 µrad per
  angle, white at 1 kHz (the order of the Maglev 200's specified resolution).

Compiled with numba (an 80 s identification trajectory is 80 000 ticks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from fingernail.acquisition.sim.flotor import ActuatorModel, FlotorParams, G_WORLD, _FULL_SCALE

DT_S = 1e-3


@dataclass(frozen=True)
class ServoParams:
    """Pose servo and pose-sensor settings (see the module docstring)."""

    bandwidth_hz: float = 10.0
    damping: float = 0.7
    velocity_filter_hz: float = 100.0
    position_noise_m: float = 2e-6
    angle_noise_rad: float = 60e-6


@dataclass
class PoseLog:
    """A logged run of the servo: the measured pose and the wrench command sent, per tick.

    Attributes
    ----------
    t_s
        ``(n,)`` time [s].
    pose
        ``(n, 6)`` measured x, y, z [m], θx, θy, θz [rad].
    command
        ``(n, 6)`` the coil wrench sent to the MLHD (after its limits): F [N], τ [N·m], world frame.
    setpoint
        ``(n, 6)`` the pose the servo was holding.
    true_pose
        ``(n, 6)`` the exact pose (simulated rigs only; None otherwise).
    """

    t_s: np.ndarray
    pose: np.ndarray
    command: np.ndarray
    setpoint: np.ndarray
    true_pose: np.ndarray | None = None


@njit(cache=True)
def _rot(th):
    cx, cy, cz = np.cos(th[0]), np.cos(th[1]), np.cos(th[2])
    sx, sy, sz = np.sin(th[0]), np.sin(th[1]), np.sin(th[2])
    R = np.empty((3, 3))
    R[0, 0] = cz * cy
    R[0, 1] = cz * sy * sx - sz * cx
    R[0, 2] = cz * sy * cx + sz * sx
    R[1, 0] = sz * cy
    R[1, 1] = sz * sy * sx + cz * cx
    R[1, 2] = sz * sy * cx - cz * sx
    R[2, 0] = -sy
    R[2, 1] = cy * sx
    R[2, 2] = cy * cx
    return R


@njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def _run(setpoints, noise, state, true_m, true_r, true_I, act, lim, nom_m, nom_r, kp, kd, g, dt, alpha_v,
         pose_out, cmd_out, true_out):
    """Tick through ``setpoints`` (n, 6); ``state``: p, θ, v, ω, filtered velocity, last measured pose (6 × 6)."""
    n = setpoints.shape[0]
    p, th, v, w = state[0, :3].copy(), state[0, 3:].copy(), state[1, :3].copy(), state[1, 3:].copy()
    vf = state[2].copy()
    last = state[3].copy()
    started = state[4, 0] > 0.5
    for i in range(n):
        meas = np.empty(6)
        meas[:3] = p + noise[i, :3]
        meas[3:] = th + noise[i, 3:]
        if started:
            vf = vf + alpha_v * ((meas - last) / dt - vf)
        started = True
        last = meas
        # PD servo + nominal gravity compensation (A.8 at the measured angles)
        Rm = _rot(meas[3:])
        cmd = np.empty(6)
        for k in range(6):
            cmd[k] = kp[k] * (setpoints[i, k] - meas[k]) - kd[k] * vf[k]
        rn = Rm @ nom_r
        cmd[:3] -= nom_m * g
        cmd[3:] -= nom_m * _cross(rn, g)
        for k in range(6):
            if cmd[k] > lim[k]:
                cmd[k] = lim[k]
            elif cmd[k] < -lim[k]:
                cmd[k] = -lim[k]
        # the coils' actual wrench (errors relative to full scale, as ActuatorModel.apply)
        wrench = cmd + act @ cmd
        # exact A.3: H acc = wrench − V − G
        R = _rot(th)
        c = true_m * (R @ true_r)
        Iw = R @ true_I @ R.T
        H = np.zeros((6, 6))
        for k in range(3):
            H[k, k] = true_m
        S = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        H[:3, 3:] = -S
        H[3:, :3] = S
        H[3:, 3:] = Iw
        rhs = wrench.copy()
        rhs[:3] -= _cross(w, _cross(w, c)) - true_m * g
        rhs[3:] -= _cross(w, Iw @ w) - _cross(c, g)
        acc = np.linalg.solve(H, rhs)
        v = v + acc[:3] * dt
        w = w + acc[3:] * dt
        p = p + v * dt
        th = th + w * dt
        pose_out[i, :3] = meas[:3]
        pose_out[i, 3:] = meas[3:]
        cmd_out[i] = cmd
        true_out[i, :3] = p
        true_out[i, 3:] = th
    state[0, :3], state[0, 3:], state[1, :3], state[1, 3:] = p, th, v, w
    state[2], state[3] = vf, last
    state[4, 0] = 1.0


class SimServoFlotor:
    """One simulated MLHD flotor under pose control (implements
    :class:`~fingernail.acquisition.devices.PoseServo`).

    Parameters
    ----------
    true_params
        The flotor as built (the rig's hardware).
    actuator
        The coils' errors.
    nominal
        The model the servo's gravity compensation uses (Table 2.1).
    rng
        Pose-sensor noise.
    """

    dt_s = DT_S

    def __init__(self, true_params: FlotorParams, actuator: ActuatorModel, rng: np.random.Generator,
                 nominal: FlotorParams = FlotorParams(), params: ServoParams = ServoParams()) -> None:
        self.true_params, self.actuator, self.nominal, self.params = true_params, actuator, nominal, params
        self.rng = rng
        Ho = nominal.inertia_origin
        inertia = np.array([nominal.mass_kg] * 3 + [Ho[0, 0], Ho[1, 1], Ho[2, 2]])
        om = 2 * np.pi * params.bandwidth_hz
        self._kp = inertia * om ** 2
        self._kd = inertia * 2 * params.damping * om
        self._act = _FULL_SCALE[:, None] * actuator.error / _FULL_SCALE[None, :]
        self._lim = np.array([true_params.max_force_N] * 3 + [true_params.max_torque_Nm] * 3)
        self._alpha_v = 1.0 - np.exp(-2 * np.pi * params.velocity_filter_hz * DT_S)
        self._state = np.zeros((5, 6))
        self._t = 0.0

    @property
    def true_pose(self) -> np.ndarray:
        """``(6,)`` the flotor's exact pose now."""
        return self._state[0].copy()

    def run_setpoints(self, setpoints: np.ndarray) -> PoseLog:
        """Servo through ``setpoints`` ``(n, 6)``, one per tick; the log of every tick."""
        sp = np.ascontiguousarray(np.atleast_2d(setpoints), float)
        n = sp.shape[0]
        pr = self.params
        noise = self.rng.standard_normal((n, 6)) * np.array([pr.position_noise_m] * 3 + [pr.angle_noise_rad] * 3)
        pose, cmd, true = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
        tp, nom = self.true_params, self.nominal
        _run(sp, noise, self._state, tp.mass_kg, np.asarray(tp.com_m, float), tp.inertia_origin, self._act,
             self._lim, nom.mass_kg, np.asarray(nom.com_m, float), self._kp, self._kd, G_WORLD, DT_S,
             self._alpha_v, pose, cmd, true)
        t = self._t + DT_S * np.arange(n)
        self._t += DT_S * n
        return PoseLog(t_s=t, pose=pose, command=cmd, setpoint=sp, true_pose=true)

    def hold(self, pose: np.ndarray, settle_s: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
        """Move to ``pose`` ``(6,)`` and settle; returns the measured and the true pose ``(6,)``."""
        n = int(round(settle_s / DT_S))
        log = self.run_setpoints(np.repeat(np.asarray(pose, float)[None], n, 0))
        return log.pose[-1], log.true_pose[-1]
