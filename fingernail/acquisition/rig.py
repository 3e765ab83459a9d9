"""The simulated rig closed at 1 kHz: flotor + force sensor + finger contact + subject + controller.

A :class:`SimRig` simulates ``B`` independent rigs at once (vectorised over lanes, arrays
component-major ``(k, B)``): a session runs its 27 trajectories side by side, a
characterisation its test signals. Each lane has its own pad, subject state and noise.

Frames. The flotor/world frame has z up; the plate's contact surface lies ``z_s`` above the
actuation origin. The *data frame* of a finger (the frame of every logged and encoded
force) is the sensor's frame for the index finger: x lateral, y distal, z the plate normal
(towards the nail); the force is the sensor reading, i.e. the force of the finger on the
plate, so pressing gives ``Fz < 0`` (§A.3's "−3 N"). For the thumb the rig stands at 90°
(§2.3.1, Fig. 2.2): its pad faces the flotor's +x, so ``R_thumb = R_y(+90°)`` maps the data
frame onto the flotor frame (data z → flotor +x, data x → flotor −z, data y → flotor y).
Logged ``fs_*``/``ts_*``/``fd_*`` columns and the encoded pixel are in the data frame (the
thumb data rotated back, as the dissertation does); pose and commanded-wrench columns stay
in the flotor frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fingernail.acquisition.control import Controller, ControllerState, Gains, TABLE_2_2, cross_rows
from fingernail.acquisition.sim.contact import ContactParams, contact_arrays, contact_force
from fingernail.acquisition.sim.flotor import ActuatorModel, FlotorParams, SimFlotor, perturbed_params, skew
from fingernail.acquisition.sim.human import HumanParams, SimSubjects
from fingernail.acquisition.sim.sensor import SensorParams, SimForceSensor

DT_S = 1e-3
PAD_THICKNESS_M = 5e-3
"""Rubber pad between the sensor and the contact surface (§2.3.1); torques are about the sensor."""

R_INDEX = np.eye(3)
R_THUMB = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # R_y(+90°)


def finger_rotation(finger: str) -> np.ndarray:
    """Rotation from the data frame to the flotor frame for ``finger`` (index or thumb)."""
    if finger == "index":
        return R_INDEX
    if finger == "thumb":
        return R_THUMB
    raise ValueError(f"finger must be 'index' or 'thumb', got {finger!r}")


@dataclass(frozen=True)
class RigParams:
    """Everything about the simulated hardware (recorded in ``session.json``'s rig dict)."""

    nominal: FlotorParams = field(default_factory=FlotorParams)
    gains: Gains = TABLE_2_2
    sensor: SensorParams = field(default_factory=SensorParams)
    actuator_gain_error: float = 0.03
    actuator_coupling_error: float = 0.003
    inertial_error_scale: float = 1.0   # true flotor = Table 2.1 ± this × its uncertainty

    def as_dict(self) -> dict:
        n = self.nominal
        return {
            "flotor_nominal": {"mass_kg": n.mass_kg, "com_m": list(n.com_m), "inertia_kg_m2": list(n.inertia),
                               "z_s_m": n.z_s_m, "max_force_N": n.max_force_N, "max_torque_Nm": n.max_torque_Nm,
                               "workspace_radius_m": n.workspace_radius_m,
                               "workspace_angle_deg": float(np.rad2deg(n.workspace_angle_rad))},
            "gains": self.gains.as_dict(),
            "sensor": {"cutoff_hz": self.sensor.cutoff_hz, "noise_v": self.sensor.noise_v,
                       "max_normal_N": self.sensor.max_normal_N, "max_shear_N": self.sensor.max_shear_N},
            "actuator_gain_error": self.actuator_gain_error,
            "actuator_coupling_error": self.actuator_coupling_error,
            "inertial_error_scale": self.inertial_error_scale,
            "control_rate_hz": 1.0 / DT_S,
        }


@dataclass
class StepResult:
    """One tick's quantities for all lanes, component-major ``(k, B)``, in the *rig* frame.

    Use :meth:`SimRig.to_data_frame` to rotate forces into the data frame (a no-op for the
    index finger); the session runner does it in bulk per chunk.
    """

    force_true: np.ndarray      # (3,B) exact contact force (finger on plate), sensor frame [N]
    wrench_meas: np.ndarray     # (6,B) sensor reading [N, N·mm]
    command: np.ndarray         # (6,B) limited coil wrench, flotor frame [N, N·m]
    slipping: np.ndarray        # (B,)
    out_of_workspace: np.ndarray
    saturated: np.ndarray


class SimRig:
    """``B`` simulated rigs of one finger stepped together at 1 kHz.

    The devices (:class:`SimFlotor`, :class:`SimForceSensor`, the contact and the subjects)
    and the :class:`Controller` are the modules' own; for speed the linear parts of one tick
    — controller (eqs 2.4–2.7) and rigid body (A.3, linearised) — are fused into a few
    matrix products on the stacked state ``Z = [p; θ; v; ω; ∫ΔF; ∫θ]`` (18, B). The fused
    tick equals ``Controller.step`` followed by ``SimFlotor.step`` except that eq. 2.7's
    ``⁰R_f`` and the sensor frame's tilt are taken at θ = 0 (they rotate forces by the
    flotor's tilt, < 0.5° in operation); the plate normal and contact point do tilt.

    Parameters
    ----------
    finger
        ``index`` or ``thumb`` (sets the rig geometry, see the module docstring).
    contacts, humans
        Pad/friction and subject behaviour per lane.
    fatigue
        Fatigue 0–1 per lane.
    rng
        Generator for the rig's hardware errors and all noise.
    params
        Rig hardware parameters.
    """

    def __init__(self, finger: str, contacts: list[ContactParams], humans: list[HumanParams],
                 fatigue: np.ndarray, rng: np.random.Generator, params: RigParams | None = None) -> None:
        self.params = params or RigParams()
        B = len(contacts)
        self.B = B
        hw_rng, self.noise_rng, subj_rng = rng.spawn(3)
        true = perturbed_params(self.params.nominal, hw_rng, self.params.inertial_error_scale)
        act = ActuatorModel.random(hw_rng, self.params.actuator_gain_error, self.params.actuator_coupling_error)
        self.true_params = true
        self.flotor = SimFlotor(B, true, act, DT_S)
        self.sensor = SimForceSensor(B, self.params.sensor, DT_S)
        self.controller = Controller(self.params.nominal, self.params.gains, DT_S)
        self.subjects = SimSubjects(humans, fatigue, subj_rng, DT_S)
        self.contact_prm = contact_arrays(contacts)
        self._base_mu = (self.contact_prm["mu_s"].copy(), self.contact_prm["mu_k"].copy())
        R_ff = finger_rotation(finger)
        self.finger = finger
        self.R_ff = R_ff                                   # data frame → flotor frame
        self.n0 = R_ff[:, 2]                               # plate normal, flotor frame
        self.t0 = np.stack([R_ff[:, 0], R_ff[:, 1]])       # plate tangents (2,3)
        self.rc = np.array([0.0, 0.0, true.z_s_m])        # contact surface point, flotor frame
        self.rs = np.array([0.0, 0.0, true.z_s_m - PAD_THICKNESS_M])[:, None]   # sensor origin
        # first-order rotations: R u ≈ u + θ × u = u − S(u) θ
        frame0 = np.stack([self.n0, self.t0[0], self.t0[1]])          # (3,3): n, t1, t2
        self._frame0 = frame0[:, :, None]
        self._Mframe = np.concatenate([-skew(u) for u in frame0])      # (9,3): d frame / dθ
        self._Mrc = -skew(self.rc)                                     # θ × rc = −S(rc) θ
        self._Mw = -skew(self.rc)                                      # ω × rc = −S(rc) ω
        self._build_fused()
        self.Z = np.zeros((18, B))
        self.anchor = np.empty((3, B))
        self.stuck = np.zeros((2, B))
        self.slipping = np.zeros(B, bool)
        self.t_s = np.zeros(B)
        self.tick = 0
        self._noise_pos = 1000
        self.reset()

    def _build_fused(self) -> None:
        c = self.controller
        C = c._C
        kp, ki, kv = c._kp[:, 0], c._ki[:, 0], c._kv[:, 0]
        akp, aki, akd = c._akp[:, 0], c._aki[:, 0], c._akd[:, 0]
        Kz = np.zeros((6, 18))
        Kz[:, 3:6] = -C[:, 3:] * akp + c._gth
        Kz[:, 6:9] = -C[:, :3] * kv
        Kz[:, 9:12] = -C[:, 3:] * akd
        Kz[:, 12:15] = C[:, :3] * ki
        Kz[:, 15:18] = -C[:, 3:] * aki
        self._Kz, self._Ke, self._Kf, self._k0 = Kz, C[:, :3] * kp, C[:, :3], c._g0
        self._Kth_d = C[:, 3:] * akp
        fl = self.flotor
        self._Acmd, self._Af, self._a0 = fl._A_cmd, fl._A_f, fl._a0
        Az = np.zeros((6, 18))
        Az[:, 3:6] = fl._A_th
        self._Az = Az
        self._lim = fl._lim

    # ------------------------------------------------------------------ lifecycle
    def reset(self, mask: np.ndarray | None = None, preload_N: float = 0.0) -> None:
        """Re-levitate, restart the controller and place the finger on the plate.

        The pad is placed compressed so that it presses with ``preload_N`` (the subject
        rests the finger on the plate); 0 means just touching.
        """
        m = np.ones(self.B, bool) if mask is None else np.asarray(mask, bool)
        self.Z[:, m] = 0.0
        self.sensor.reset(m)
        self.subjects.reset(m)
        # compression giving preload_N on the stiffening pad: k d (1 + d/d_s) = F
        k, ds = self.contact_prm["k_f"][m], self.contact_prm["d_stiff_m"][m]
        d = (-k + np.sqrt(k * k + 4 * k / ds * preload_N)) / (2 * k / ds)
        # anchor = pad surface at rest, d below the plate's contact point at the centre pose
        self.anchor[:, m] = self.rc[:, None] - d * self.n0[:, None]
        self.stuck[:, m] = 0.0
        self.slipping[m] = False

    @property
    def pose(self) -> np.ndarray:
        """``(6, B)``: position [m] and angles [rad]."""
        return self.Z[0:6]

    def set_friction_scale(self, mask: np.ndarray, scale: float) -> None:
        """Scale the lanes' friction (fault injection); ``scale=1`` restores it."""
        self.contact_prm["mu_s"][mask] = self._base_mu[0][mask] * scale
        self.contact_prm["mu_k"][mask] = self._base_mu[1][mask] * scale

    def to_data_frame(self, x: np.ndarray) -> np.ndarray:
        """Rotate rig-frame vectors ``(3, …)`` into the data frame."""
        return x if self.finger == "index" else np.tensordot(self.R_ff.T, x, axes=1)

    def to_rig_frame(self, x: np.ndarray) -> np.ndarray:
        """Rotate data-frame vectors ``(3, …)`` into the rig frame."""
        return x if self.finger == "index" else np.tensordot(self.R_ff, x, axes=1)

    # ------------------------------------------------------------------ one tick
    def step(self, fd_rig: np.ndarray, th_d: np.ndarray | None = None) -> StepResult:
        """Advance all lanes by one 1 kHz tick towards desired sensor forces ``fd_rig`` ``(3, B)``.

        ``fd_rig`` is in the rig (sensor) frame — :meth:`to_rig_frame` of the data-frame
        target. ``th_d`` ``(3, B)`` [rad] overrides the zero desired angles (angle sweeps).
        """
        if self._noise_pos >= 1000:
            self._noise = self.noise_rng.standard_normal((1000, 6, self.B))
            self._noise_pos = 0
        noise = self._noise[self._noise_pos]
        self._noise_pos += 1
        Z = self.Z
        p, th, v, w = Z[0:3], Z[3:6], Z[6:9], Z[9:12]
        # --- contact (world frame, plate normal and contact point tilt with θ)
        c_rel = self.rc[:, None] + self._Mrc @ th
        frame = self._frame0 + (self._Mframe @ th).reshape(3, 3, -1)
        # relative velocity of plate and pad (the subject moves the anchor at subjects.v);
        # ω × c_rel ≈ ω × r_c (the tilt changes the lever by < 0.5 %)
        f_finger, self.stuck, self.slipping, _ = contact_force(
            p + c_rel - self.anchor, v + self._Mw @ w - self.subjects.v, frame,
            self.stuck, self.slipping, self.contact_prm, DT_S)
        # --- sensor: the finger's force on the plate, torques in N·mm about the sensor origin
        f_s = -f_finger
        true_wrench = np.concatenate([f_s, 1e3 * cross_rows(self.anchor - p - self.rs, f_s)])
        meas = self.sensor.measure(true_wrench, noise)
        # --- controller, eqs 2.4–2.7 (integrators first, as Controller.step)
        err = meas[:3] - fd_rig                      # = F_d − F in the applied convention
        dt = DT_S
        Z[12:15] += err * dt
        if th_d is None:
            Z[15:18] += th * dt
            cmd = self._Kz @ Z + self._Ke @ err - self._Kf @ fd_rig + self._k0
        else:
            Z[15:18] += (th - th_d) * dt
            cmd = self._Kz @ Z + self._Ke @ err - self._Kf @ fd_rig + self._k0 + self._Kth_d @ th_d
        if (np.abs(cmd) > self._lim).any():
            cmd = np.minimum(np.maximum(cmd, -self._lim), self._lim)
        # --- plant (A.3 linearised), semi-implicit Euler
        acc = self._Acmd @ cmd + self._Af @ f_s + self._Az @ Z + self._a0
        Z[6:12] += acc * dt
        Z[0:6] += Z[6:12] * dt
        # --- the subject moves the finger
        self.anchor += dt * self.subjects.velocity(self.tick, p, self.t_s)
        self.t_s += dt
        self.tick += 1
        out = ((p * p).sum(0) > self.flotor._r2) | (np.abs(th).max(0) > self.flotor.params.workspace_angle_rad)
        return StepResult(f_s, meas, cmd, self.slipping, out, self.sensor.saturated(f_s, self.n0))
