"""Simulated maglev flotor: a 6-DOF rigid body (eqs A.3–A.8) with an imperfect actuator.

State per rig of a batch (leading axis ``B``): position ``p`` [m], ZYX Euler angles ``th``
[rad], velocity ``v`` [m/s], angular velocity ``w`` [rad/s], all in the world frame (z up,
the contact surface ``z_s`` above the actuation origin, §2.4.3.1).

Newton–Euler (A.3): ``H(Θ) Θ̈ + V(Θ, Θ̇) + G(Θ) = [F_f; τ_f]`` with H (A.6), V (A.7),
G (A.8); F_f and τ_f (A.4, A.5) are the coil wrench plus the contact force acting at the
contact point. V is taken in its physical form ``ω × (R I_f Rᵀ) ω`` (A.7 prints the body
inertia). Angle rates are integrated as ``θ̇ ≈ ω`` (angles < 8°, where the dissertation
also treats the rotation order as irrelevant, §2.4.2). Semi-implicit Euler at 1 kHz.

The actuator (the MLHD's built-in ``setForce()`` model, §A.1.1) is imperfect: every wrench
command is scaled and cross-coupled by a fixed random matrix (a few percent) before it acts,
then limited to ±20 N and ±4 N·m per axis (§2.3.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

G_WORLD = np.array([0.0, 0.0, -9.81])
"""Gravity [m/s²], world frame."""


@dataclass(frozen=True)
class FlotorParams:
    """Inertial and geometric parameters (Table 2.1, §2.3.1, §2.4.3.1). SI units."""

    mass_kg: float = 0.56
    com_m: tuple[float, float, float] = (1.98e-3, 1.84e-3, -18.7e-3)
    # I_xx, I_yy, I_zz, I_xy, I_xz, I_yz [kg m²] (Table 2.1 gives g·m²)
    inertia: tuple[float, float, float, float, float, float] = (
        0.161e-3, 0.900e-3, 2.65e-3, 0.003e-3, 0.046e-3, 0.037e-3)
    z_s_m: float = 48.1e-3
    max_force_N: float = 20.0
    max_torque_Nm: float = 4.0
    workspace_radius_m: float = 12e-3
    workspace_angle_rad: float = float(np.deg2rad(8.0))

    @property
    def inertia_matrix(self) -> np.ndarray:
        """Table 2.1's inertia matrix I_f (A.2), taken about the centre of mass."""
        xx, yy, zz, xy, xz, yz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    @property
    def inertia_origin(self) -> np.ndarray:
        """Inertia about the actuation origin (parallel-axis theorem), as A.6 needs it.

        Table 2.1's values must be about the centre of mass: about the origin I_xx would
        have to exceed m·(r_y² + r_z²) = 0.198 g·m² > 0.161 g·m², which is not physical.
        """
        r = np.asarray(self.com_m)
        return self.inertia_matrix + self.mass_kg * (r @ r * np.eye(3) - np.outer(r, r))


# one-sigma uncertainties of Table 2.1, used to draw the "true" flotor of a simulated rig
TABLE_2_1_SIGMA = FlotorParams(
    mass_kg=0.01, com_m=(0.02e-3, 0.01e-3, 0.1e-3),
    inertia=(0.050e-3, 0.130e-3, 0.36e-3, 0.004e-3, 0.005e-3, 0.013e-3), z_s_m=0.5e-3)


def perturbed_params(nominal: FlotorParams, rng: np.random.Generator, scale: float = 1.0) -> FlotorParams:
    """A "true" flotor: nominal parameters plus Gaussian errors of Table 2.1's size.

    The diagonal inertias are kept ≥ 30 % of nominal so the body stays physical.
    """
    s = TABLE_2_1_SIGMA
    com = tuple(np.asarray(nominal.com_m) + scale * rng.standard_normal(3) * np.asarray(s.com_m))
    inertia = np.asarray(nominal.inertia) + scale * rng.standard_normal(6) * np.asarray(s.inertia)
    inertia[:3] = np.maximum(inertia[:3], 0.3 * np.asarray(nominal.inertia[:3]))
    return replace(nominal, mass_kg=nominal.mass_kg + scale * rng.standard_normal() * s.mass_kg,
                   com_m=tuple(float(c) for c in com), inertia=tuple(float(i) for i in inertia),
                   z_s_m=nominal.z_s_m + scale * rng.standard_normal() * s.z_s_m)


def rotation_zyx(th: np.ndarray) -> np.ndarray:
    """``R_z(θz) R_y(θy) R_x(θx)`` for angles ``(..., 3)``; returns ``(..., 3, 3)``."""
    c, s = np.cos(th), np.sin(th)
    cx, cy, cz = c[..., 0], c[..., 1], c[..., 2]
    sx, sy, sz = s[..., 0], s[..., 1], s[..., 2]
    r = np.empty(th.shape[:-1] + (3, 3))
    r[..., 0, 0] = cz * cy
    r[..., 0, 1] = cz * sy * sx - sz * cx
    r[..., 0, 2] = cz * sy * cx + sz * sx
    r[..., 1, 0] = sz * cy
    r[..., 1, 1] = sz * sy * sx + cz * cx
    r[..., 1, 2] = sz * sy * cx - cz * sx
    r[..., 2, 0] = -sy
    r[..., 2, 1] = cy * sx
    r[..., 2, 2] = cy * cx
    return r


def skew(x: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices ``S(x)`` with ``S(x) y = x × y``; ``(..., 3) -> (..., 3, 3)``."""
    z = np.zeros(x.shape[:-1])
    return np.stack([np.stack([z, -x[..., 2], x[..., 1]], -1),
                     np.stack([x[..., 2], z, -x[..., 0]], -1),
                     np.stack([-x[..., 1], x[..., 0], z], -1)], -2)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of ``(..., 3)`` arrays (faster than ``np.cross`` for small B)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def dynamics_terms(params: FlotorParams, R: np.ndarray, w: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H (A.6), V (A.7) and G (A.8) for a batch: ``(B,6,6), (B,6), (B,6)``.

    Generalised coordinates are ordered ``[p, θ]`` (force rows first) as in A.3.
    """
    m = params.mass_kg
    rw = R @ np.asarray(params.com_m)                     # ⁰R_f r_f, (B,3)
    Iw = R @ params.inertia_origin @ np.swapaxes(R, -1, -2)
    S = skew(rw)
    B = R.shape[0]
    H = np.empty((B, 6, 6))
    H[:, :3, :3] = m * np.eye(3)
    H[:, :3, 3:] = -m * S
    H[:, 3:, :3] = m * S
    H[:, 3:, 3:] = Iw
    V = np.concatenate([m * cross(w, cross(w, rw)), cross(w, np.einsum("bij,bj->bi", Iw, w))], -1)
    G = np.concatenate([np.broadcast_to(-m * G_WORLD, rw.shape), -m * cross(rw, np.broadcast_to(G_WORLD, rw.shape))], -1)
    return H, V, G


_FULL_SCALE = np.array([20.0, 20.0, 20.0, 4.0, 4.0, 4.0])


@dataclass
class ActuatorModel:
    """Imperfect coil model: actual wrench = ``(I + E) @ command``, then limited.

    ``E`` is a fixed 6×6 matrix of gain errors (diagonal, σ = ``gain_error``) and
    cross-coupling (off-diagonal, σ = ``coupling_error``) — the few-percent error of the
    open-loop ``setForce()`` that makes closed-loop control necessary (§A.1.1).
    """

    error: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))

    @classmethod
    def random(cls, rng: np.random.Generator, gain_error: float = 0.03,
               coupling_error: float = 0.003) -> "ActuatorModel":
        e = rng.standard_normal((6, 6)) * coupling_error
        e[np.diag_indices(6)] = rng.standard_normal(6) * gain_error
        return cls(error=e)

    def apply(self, command: np.ndarray) -> np.ndarray:
        """Wrench actually exerted for commands ``(B, 6)`` (force rows first).

        The errors are relative to full scale (20 N, 4 N·m), so a 1 % force→torque coupling
        adds 1 % of 4 N·m per 20 N, not 1 % of the force in N·m.
        """
        return command + ((command / _FULL_SCALE) @ self.error.T) * _FULL_SCALE


def gravity_terms_linear(params: FlotorParams) -> tuple[np.ndarray, np.ndarray]:
    """G (A.8) to first order in the angles: ``G(θ) ≈ g0 + Gθ @ θ``; returns ``(g0 (6,), Gθ (6,3))``."""
    m = params.mass_kg
    r = np.asarray(params.com_m)
    g0 = np.concatenate([-m * G_WORLD, -m * np.cross(r, G_WORLD)])
    # R r ≈ r + θ × r = r − S(r) θ, so −m (R r) × g ≈ g0_τ + m S(g)(−S(r)) θ ... written out:
    # −m ((θ × r) × g) = m S(g) (θ × r) = −m S(g) S(r) θ
    Gth = np.zeros((6, 3))
    Gth[3:] = -m * skew(G_WORLD) @ skew(r)
    return g0, Gth


class SimFlotor:
    """A batch of ``B`` simulated flotors (implements :class:`~fingernail.acquisition.devices.Flotor`).

    State arrays are stored component-major, ``(3, B)``, so the 1 kHz loop works on rows.
    For speed the tick uses A.3 linearised about the centre pose (angles < 8°, rates of a
    few rad/s): ``H`` at θ = 0, gravity to first order in θ (:func:`gravity_terms_linear`)
    and the velocity terms V dropped (|m ω×(ω×r)| < 1 mN and |ω × Iω| < 1e-5 N·m at the
    rates the controller allows). :func:`dynamics_terms` is the exact form, used by tests.
    """

    def __init__(self, batch: int, true_params: FlotorParams, actuator: ActuatorModel | None = None,
                 dt_s: float = 1e-3) -> None:
        self.params = true_params
        self.actuator = actuator or ActuatorModel()
        self.dt_s = dt_s
        self.p = np.zeros((3, batch))
        self.th = np.zeros((3, batch))
        self.v = np.zeros((3, batch))
        self.w = np.zeros((3, batch))
        self.wrench = np.zeros((6, batch))
        H0, _, _ = dynamics_terms(true_params, np.eye(3)[None], np.zeros((1, 3)))
        self.h_inv = np.linalg.inv(H0[0])
        g0, gth = gravity_terms_linear(true_params)
        # acceleration = A_cmd @ command + A_f @ contact force + a0 + A_th @ θ (point of action
        # of the contact force: the contact surface, z_s above the origin, A.5)
        zs = true_params.z_s_m
        lever = np.zeros((6, 3))
        lever[:3] = np.eye(3)
        lever[3:] = skew(np.array([0.0, 0.0, zs]))
        self._A_cmd = self.h_inv @ (np.eye(6) + _FULL_SCALE[:, None] * self.actuator.error / _FULL_SCALE[None, :])
        self._A_f = self.h_inv @ lever
        self._a0 = (-self.h_inv @ g0)[:, None]
        self._A_th = -self.h_inv @ gth
        self._lim = np.array([true_params.max_force_N] * 3 + [true_params.max_torque_Nm] * 3)[:, None]
        self._r2 = true_params.workspace_radius_m ** 2

    # --- Flotor protocol -------------------------------------------------------------
    def read_pose(self) -> np.ndarray:
        """``(6, B)``: x, y, z [m], θx, θy, θz [rad]."""
        return np.concatenate([self.p, self.th])

    def read_velocity(self) -> np.ndarray:
        """``(6, B)``: v [m/s], ω [rad/s] (world frame)."""
        return np.concatenate([self.v, self.w])

    def command_wrench(self, wrench: np.ndarray) -> np.ndarray:
        """Set the coil wrench ``(6, B)`` = ``[F_m; τ_m]`` (component-major); returns it limited."""
        self.wrench = np.clip(wrench, -self._lim, self._lim)
        return self.wrench

    def levitate(self, mask: np.ndarray | None = None) -> None:
        """Re-levitate (lift off) the selected rigs at the workspace centre, at rest."""
        m = slice(None) if mask is None else mask
        for a in (self.p, self.th, self.v, self.w):
            a[:, m] = 0.0

    def in_workspace(self) -> np.ndarray:
        """``(B,)``: inside the 12 mm sphere and ±8° about every axis."""
        p = self.p
        return ((p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= self._r2)
                & (np.abs(self.th).max(0) <= self.params.workspace_angle_rad))

    # --- simulation ------------------------------------------------------------------
    def step(self, contact_force_w: np.ndarray) -> None:
        """Advance one tick under the commanded wrench and the finger's force on the flotor.

        ``contact_force_w`` ``(3, B)`` [N], world frame, acting at the contact surface.
        """
        acc = self._A_cmd @ self.wrench + self._A_f @ contact_force_w + self._a0 + self._A_th @ self.th
        dt = self.dt_s
        self.v += acc[:3] * dt
        self.w += acc[3:] * dt
        self.p += self.v * dt
        self.th += self.w * dt
