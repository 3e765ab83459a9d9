"""PIVF force control with nonlinear compensation (§2.4.4, eqs 2.4–2.7, Table 2.2).

Functions over a batch of rigs; the integrator state is explicit (:class:`ControllerState`).

Conventions and readings (documented because the text leaves room):

- Eq. 2.4 is written for the force the flotor *applies to the finger*, ``F = −F_s`` where
  ``F_s`` is the sensor reading (finger on plate; pressing gives ``F_s,z < 0``). Desired
  forces are given in the sensor convention and negated here.
- ``F_in`` is a force [N] and ``θ_in`` a torque [N·m]: with Table 2.2's gains this gives
  the closed-loop behaviour the dissertation reports (e.g. θ_x: K_P = 30 N·m/rad and
  K_D = 0.15 N·m·s/rad on I_xx = 0.161 g·m² is critically damped at ≈ 70 Hz, near its 33 Hz
  bandwidth), whereas reading them as accelerations would leave the angles almost
  undamped. Table 2.2's K_d is eq. 2.4's K_V.
- Eq. 2.6–2.7 then read: desired accelerations ``a = ⁰R_f F_in / m_f`` and
  ``α = I_w⁻¹ θ_in`` are mapped through the *nominal* model,
  ``[F_m; τ_m] = H [a; α] + V + G + [0; z_s ⁰R_f k̂ × ⁰R_f F_in]``, which cancels gravity,
  the centre-of-mass coupling and the gyroscopic terms, and the torque the contact force
  exerts about the actuation origin (A.5). The wrench is returned force rows first, like
  the flotor's ``[F_m, τ_m]``.
- Angles are held at zero (θ_d = 0, §2.4.4) unless a desired angle is given (the angle
  sweeps of §A.3 use one).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fingernail.acquisition.sim.flotor import FlotorParams, cross, dynamics_terms, gravity_terms_linear, skew


@dataclass(frozen=True)
class Gains:
    """Table 2.2, per axis (x, y, z). Force: K_P [-], K_I [1/s], K_V [N·s/m];
    angle: K_P [N·m/rad], K_I [N·m/(rad·s)], K_D [N·m·s/rad]."""

    force_kp: tuple[float, float, float] = (0.5, 0.5, 0.5)
    force_ki: tuple[float, float, float] = (20.0, 20.0, 40.0)
    force_kv: tuple[float, float, float] = (5.0, 5.0, 20.0)
    angle_kp: tuple[float, float, float] = (30.0, 30.0, 10.0)
    angle_ki: tuple[float, float, float] = (20.0, 20.0, 0.0)
    angle_kd: tuple[float, float, float] = (0.15, 0.15, 0.15)

    def as_dict(self) -> dict[str, list[float]]:
        return {k: list(getattr(self, k)) for k in self.__dataclass_fields__}


TABLE_2_2 = Gains()


FORCE_READINGS = ("force", "acceleration")


@dataclass
class ControllerState:
    """Integrators of eqs 2.4 and 2.5 for a batch: ``(3, B)`` each (component-major)."""

    force_integral: np.ndarray
    angle_integral: np.ndarray

    @classmethod
    def zeros(cls, batch: int) -> "ControllerState":
        return cls(np.zeros((3, batch)), np.zeros((3, batch)))

    def reset(self, mask: np.ndarray) -> None:
        """Restart the controller of the selected rigs."""
        self.force_integral[:, mask] = 0.0
        self.angle_integral[:, mask] = 0.0


def compensate_exact(model: FlotorParams, R: np.ndarray, w: np.ndarray, f_in: np.ndarray,
                     th_in: np.ndarray) -> np.ndarray:
    """Eqs 2.6–2.7 in full for a batch (rows = rigs): wrench ``(B, 6)`` = ``[F_m, τ_m]``.

    ``f_in`` ``(B, 3)`` [N] in the flotor frame, ``th_in`` ``(B, 3)`` [N·m].
    """
    H, V, G = dynamics_terms(model, R, w)
    f_w = np.einsum("bij,bj->bi", R, f_in)                    # ⁰R_f F_in
    alpha = np.linalg.solve(H[:, 3:, 3:], th_in[..., None])[..., 0]
    u = np.concatenate([f_w / model.mass_kg, alpha], -1)
    wrench = np.einsum("bij,bj->bi", H, u) + V + G
    lever = np.einsum("bij,j->bi", R, np.array([0.0, 0.0, model.z_s_m]))   # z_s ⁰R_f k̂
    wrench[:, 3:] += cross(lever, f_w)
    return wrench


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of component-major ``(3, B)`` arrays."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@dataclass
class Controller:
    """PIVF force + PID angle controller with nonlinear compensation (eqs 2.4–2.7).

    Works on component-major arrays ``(3, B)``. The compensator is eqs 2.6–2.7 with the
    model terms evaluated at the centre pose except gravity (first order in θ) and the
    ``⁰R_f`` of eq. 2.7 (first order in θ); :func:`compensate_exact` is the full form
    (the two agree to < 0.1 % at the angles the rig sees, see the tests).

    Parameters
    ----------
    model
        The *nominal* flotor model the compensator uses (Table 2.1).
    gains
        Table 2.2 by default.
    dt_s
        Control period (1 kHz).
    force_reading
        How eq. 2.7 reads ``F_in``: ``"force"`` (a = ⁰R_f F_in / m, the default, see the module
        text) or ``"acceleration"`` (eq. 2.8 literally, a = ⁰R_f F_in: every force gain times m_f).
    """

    model: FlotorParams = field(default_factory=FlotorParams)
    gains: Gains = TABLE_2_2
    dt_s: float = 1e-3
    force_reading: str = "force"

    def __post_init__(self) -> None:
        if self.force_reading not in FORCE_READINGS:
            raise ValueError(f"force_reading must be one of {FORCE_READINGS}, got {self.force_reading!r}")
        g = self.gains
        col = lambda x: np.asarray(x, float)[:, None]  # noqa: E731
        self._kp, self._ki, self._kv = col(g.force_kp), col(g.force_ki), col(g.force_kv)
        self._akp, self._aki, self._akd = col(g.angle_kp), col(g.angle_ki), col(g.angle_kd)
        H0, _, _ = dynamics_terms(self.model, np.eye(3)[None], np.zeros((1, 3)))
        H0 = H0[0]
        scale = np.zeros((6, 6))
        # "force": a = F_in / m (the module's reading); "acceleration": eq. 2.8 literally, a = F_in
        scale[:3, :3] = np.eye(3) / (self.model.mass_kg if self.force_reading == "force" else 1.0)
        scale[3:, 3:] = np.linalg.inv(H0[3:, 3:])
        lever = np.zeros((6, 6))
        lever[3:, :3] = skew(np.array([0.0, 0.0, self.model.z_s_m]))
        self._C = H0 @ scale + lever            # [F_m; τ_m] = C @ [⁰R_f F_in; θ_in] + G(θ)
        self._g0, self._gth = gravity_terms_linear(self.model)
        self._g0 = self._g0[:, None]

    def force_input(self, state: ControllerState, fd_sensor: np.ndarray, f_sensor: np.ndarray,
                    v: np.ndarray) -> np.ndarray:
        """Eq. 2.4: ``F_in = K_P ΔF + K_I ∫ΔF dt − K_V v + F_d`` (N), flotor frame, ``(3, B)``.

        ``fd_sensor``/``f_sensor`` are desired/measured sensor forces (finger on plate).
        Updates ``state.force_integral`` in place.
        """
        fd = -fd_sensor                          # force applied to the finger
        err = fd + f_sensor
        state.force_integral += err * self.dt_s
        return self._kp * err + self._ki * state.force_integral - self._kv * v + fd

    def angle_input(self, state: ControllerState, th: np.ndarray, w: np.ndarray,
                    th_d: np.ndarray | None = None) -> np.ndarray:
        """Eq. 2.5: ``θ_in = −K_P θ̃ − K_I ∫θ̃ dt − K_D ω`` with ``θ̃ = θ − θ_d`` (N·m), ``(3, B)``."""
        e = th if th_d is None else th - th_d
        state.angle_integral += e * self.dt_s
        return -self._akp * e - self._aki * state.angle_integral - self._akd * w

    def step(self, state: ControllerState, fd_sensor: np.ndarray, f_sensor: np.ndarray,
             v: np.ndarray, th: np.ndarray, w: np.ndarray, th_d: np.ndarray | None = None) -> np.ndarray:
        """One control tick: the wrench command ``(6, B)`` for the flotor (before limits)."""
        f_in = self.force_input(state, fd_sensor, f_sensor, v)
        th_in = self.angle_input(state, th, w, th_d)
        f_w = f_in + cross_rows(th, f_in)        # ⁰R_f F_in to first order
        return self._C @ np.concatenate([f_w, th_in]) + self._g0 + self._gth @ th
