"""Static kinematic calibration of the flotor and its camera (§2.4.3.1, appendix A.2.1, Table A.1).

A camera looks down at a piece of tape on the flotor's contact surface while the flotor is
held at many poses. Each tape corner ``i`` lies at ``ᶠp_i = [x_i, y_i, z_s]`` in the flotor
frame; it reaches the image through

- ``⁰p_i = ⁰R_f ᶠp_i + d_0f`` (A.9), ``⁰R_f = R_z(θz) R_y(θy) R_x(θx)`` and the measured pose;
- ``ᶜp_i = ⁰R_cᵀ ⁰p_i + d_0c`` (A.11), ``⁰R_c = R_z(θcz) R_y(θcy) R_x(θcx)`` (A.10);
- ``u = f x_c / z_c − u_0``, ``v = f y_c / z_c − v_0`` (A.12–A.13), ``u_0 = −511``, ``v_0 = −384``,
  ``f = −3600`` px from the camera's prior calibration.

The 15 parameters ``φ = [c_x c_y c_z θcx θcy θcz z_s x_1 y_1 … x_4 y_4]`` are found by
Gauss–Newton with the Jacobian of A.15–A.50. Scaling (§2.4.3.1, after Hollerbach [69]): the
task variables u and v are divided by their standard deviations — read here as the residual
standard deviations of u and of v (the measurement errors; 1 px before the first iteration) —
and each parameter column by its Euclidean norm. The condition number of that scaled
calibration matrix is the identifiability figure (53–54 reported, < 100 by Schröer's
heuristic [70]); the observability indices O1–O5 (A.53–A.57) are taken of it too.

Lengths are in metres and angles in radians throughout; tables convert to mm and degrees.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fingernail.acquisition.sim.flotor import rotation_zyx
from fingernail.evaluation.observability import observability_indices

PARAMETER_NAMES = ("c_x", "c_y", "c_z", "theta_cx", "theta_cy", "theta_cz", "z_s",
                   "x_1", "y_1", "x_2", "y_2", "x_3", "y_3", "x_4", "y_4")
ANGLE_PARAMETERS = frozenset({"theta_cx", "theta_cy", "theta_cz"})
N_CORNERS = 4


@dataclass(frozen=True)
class CameraIntrinsics:
    """The previously calibrated camera of A.12–A.13 (pixels) and its frame size."""

    f_px: float = -3600.0
    u0_px: float = -511.0
    v0_px: float = -384.0
    width: int = 1024
    height: int = 768


TABLE_A1 = np.array([-1.3e-3, 2.5e-3, 280e-3, np.deg2rad(186.0), np.deg2rad(-0.9), np.deg2rad(180.0), 48.1e-3,
                     -13.9e-3, 14.7e-3, 13.1e-3, 15.0e-3, 13.6e-3, -8.98e-3, -13.1e-3, -9.48e-3])
"""Table A.1's identified values as a parameter vector φ (m, rad)."""


def corner_points(phi: np.ndarray) -> np.ndarray:
    """The four tape corners ``ᶠp_i = [x_i, y_i, z_s]`` in the flotor frame, ``(4, 3)``."""
    phi = np.asarray(phi, float)
    xy = phi[7:15].reshape(N_CORNERS, 2)
    return np.column_stack([xy, np.full(N_CORNERS, phi[6])])


def _rotation_derivatives(th: np.ndarray) -> np.ndarray:
    """``∂R/∂θ_k`` of ``R = R_z R_y R_x`` for k = x, y, z (A.29–A.31), ``(3, 3, 3)``."""
    cx, cy, cz = np.cos(th)
    sx, sy, sz = np.sin(th)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    dRx = np.array([[0, 0, 0], [0, -sx, -cx], [0, cx, -sx]])
    dRy = np.array([[-sy, 0, cy], [0, 0, 0], [-cy, 0, -sy]])
    dRz = np.array([[-sz, -cz, 0], [cz, -sz, 0], [0, 0, 0]])
    return np.stack([Rz @ Ry @ dRx, Rz @ dRy @ Rx, dRz @ Ry @ Rx])


def camera_points(phi: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World (A.9) and camera-frame (A.11) coordinates of the corners at each pose.

    Parameters
    ----------
    phi
        The 15 parameters.
    poses
        ``(P, 6)`` measured flotor poses: x, y, z [m], θx, θy, θz [rad].

    Returns
    -------
    world, camera
        ``(P, 4, 3)`` each.
    """
    poses = np.atleast_2d(np.asarray(poses, float))
    Rf = rotation_zyx(poses[:, 3:6])                                  # (P,3,3)
    world = np.einsum("pij,cj->pci", Rf, corner_points(phi)) + poses[:, None, 0:3]
    Rc = rotation_zyx(np.asarray(phi[3:6], float)[None])[0]
    cam = world @ Rc + np.asarray(phi[0:3], float)                      # ⁰R_cᵀ ⁰p + d_0c
    return world, cam


def project(phi: np.ndarray, poses: np.ndarray, intrinsics: CameraIntrinsics = CameraIntrinsics()) -> np.ndarray:
    """Image coordinates ``(P, 4, 2)`` [px] of the tape corners (A.12–A.13)."""
    _, cam = camera_points(phi, poses)
    f = intrinsics.f_px
    return np.stack([f * cam[..., 0] / cam[..., 2] - intrinsics.u0_px,
                     f * cam[..., 1] / cam[..., 2] - intrinsics.v0_px], -1)


def jacobian(phi: np.ndarray, poses: np.ndarray, intrinsics: CameraIntrinsics = CameraIntrinsics()) -> np.ndarray:
    """``∂u/∂φ`` ``(P, 4, 2, 15)``: A.15 with the blocks A.20 (camera position), A.32 (camera
    angles) and A.48 (z_s and the corners)."""
    phi = np.asarray(phi, float)
    poses = np.atleast_2d(np.asarray(poses, float))
    world, cam = camera_points(phi, poses)
    P = poses.shape[0]
    Jc = np.zeros((P, N_CORNERS, 3, 15))                               # ∂ᶜp/∂φ
    Jc[..., 0:3] = np.eye(3)                                           # A.19
    dR = _rotation_derivatives(phi[3:6])                                # ∂⁰R_c/∂θck
    for k in range(3):                                                 # (∂⁰R_c/∂θck)ᵀ ⁰p, A.24
        Jc[..., :, 3 + k] = world @ dR[k]
    Rc = rotation_zyx(phi[3:6][None])[0]
    Rf = rotation_zyx(poses[:, 3:6])
    M = np.einsum("ji,pjk->pik", Rc, Rf)                               # ⁰R_cᵀ ⁰R_f, A.38
    Jc[..., 6] = M[:, None, :, 2]                                      # z_s: third flotor axis
    for c in range(N_CORNERS):                                         # A.40–A.47
        Jc[:, c, :, 7 + 2 * c] = M[:, :, 0]
        Jc[:, c, :, 8 + 2 * c] = M[:, :, 1]
    f = intrinsics.f_px
    x, y, z = cam[..., 0], cam[..., 1], cam[..., 2]
    F = np.zeros((P, N_CORNERS, 2, 3))                                 # A.15's F_i
    F[..., 0, 0] = f / z
    F[..., 0, 2] = -f * x / z ** 2
    F[..., 1, 1] = f / z
    F[..., 1, 2] = -f * y / z ** 2
    return F @ Jc


def observability(C: np.ndarray, equations_per_pose: int) -> dict[str, float]:
    """O1–O5 (A.53–A.57) and the condition number of a calibration matrix ``C`` ``(M·P, N)``."""
    return observability_indices(C, equations_per_pose, o5=True)


@dataclass
class KinematicFit:
    """The result of :func:`calibrate`.

    Attributes
    ----------
    phi, std
        Estimates and standard errors (m, rad) in the order of :data:`PARAMETER_NAMES`.
    condition_number
        Of the scaled calibration matrix (task variables by their σ, columns by their norm).
    observability
        O1–O5 of that matrix.
    residual_px
        ``(u, v)`` residual RMS [px]; ``sigma_px`` the task-variable scales used.
    n_points, n_poses, iterations, converged
        Data used and the iteration's outcome; ``history`` the scaled residual norm per iteration.
    """

    phi: np.ndarray
    std: np.ndarray
    condition_number: float
    observability: dict[str, float]
    residual_px: tuple[float, float]
    sigma_px: tuple[float, float]
    n_points: int
    n_poses: int
    iterations: int
    converged: bool
    history: list[float] = field(default_factory=list)

    def interval(self, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Two-sided ``level`` confidence interval of each parameter (Student t)."""
        from scipy.stats import t
        half = t.ppf(0.5 + level / 2, max(1, 2 * self.n_points - len(self.phi))) * self.std
        return self.phi - half, self.phi + half


COVARIANCES = ("image", "jackknife", "iid")


def calibrate(uv: np.ndarray, poses: np.ndarray, phi0: np.ndarray,
              intrinsics: CameraIntrinsics = CameraIntrinsics(), max_iter: int = 30,
              tol: float = 1e-10, covariance: str = "image") -> KinematicFit:
    """Scaled Gauss–Newton estimation of the 15 parameters (A.49–A.52).

    Parameters
    ----------
    uv
        ``(P, 4, 2)`` measured corner coordinates [px]; NaN where a corner was not found
        (out of the frame), which drops its two equations (A.52's "missing points").
    poses
        ``(P, 6)`` measured flotor poses.
    phi0
        Initial parameters (the manual measurements).
    max_iter, tol
        Stop when the scaled step's norm falls below ``tol`` (relative to φ's scale).
    covariance
        ``"image"``: standard errors clustered by view (a sandwich over the views), because
        the four corners of a view share the error of its measured pose; ``"jackknife"``: the
        delete-one-view jackknife of the linearised estimate (a little wider, the usual
        finite-sample correction of the sandwich); ``"iid"``: every coordinate independent
        (too narrow when pose errors matter).

    Raises
    ------
    ValueError
        With fewer equations than parameters, or a singular calibration matrix.
    """
    if covariance not in COVARIANCES:
        raise ValueError(f"covariance must be one of {COVARIANCES}, got {covariance!r}")
    uv = np.asarray(uv, float)
    poses = np.atleast_2d(np.asarray(poses, float))
    if uv.shape != (poses.shape[0], N_CORNERS, 2):
        raise ValueError(f"uv must be (P, 4, 2) for P = {poses.shape[0]} poses, got {uv.shape}")
    seen = np.isfinite(uv).all(-1)                                    # (P, 4)
    n_pts = int(seen.sum())
    if 2 * n_pts < len(PARAMETER_NAMES) + 1:
        raise ValueError(f"{n_pts} corner points give {2 * n_pts} equations for {len(PARAMETER_NAMES)} parameters")
    phi = np.asarray(phi0, float).copy()
    sigma = np.array([1.0, 1.0])
    history: list[float] = []
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        r = (uv - project(phi, poses, intrinsics))[seen]               # (n, 2) ΔU
        sigma = np.maximum(r.std(0), 1e-9) if it > 1 else sigma
        J = jacobian(phi, poses, intrinsics)[seen]                     # (n, 2, 15)
        Cs = (J / sigma[None, :, None]).reshape(-1, len(phi))
        rs = (r / sigma).reshape(-1)
        norms = np.linalg.norm(Cs, axis=0)
        if not np.all(norms > 0):
            raise ValueError("a parameter has no effect on the image points (zero Jacobian column)")
        step, *_ = np.linalg.lstsq(Cs / norms, rs, rcond=None)
        phi = phi + step / norms
        history.append(float(np.linalg.norm(rs)))
        if np.linalg.norm(step) < tol * max(1.0, float(np.linalg.norm(phi * norms))):
            converged = True
            break
    r = (uv - project(phi, poses, intrinsics))[seen]
    sigma = np.maximum(r.std(0), 1e-12)
    J = jacobian(phi, poses, intrinsics)[seen]
    Cs = (J / sigma[None, :, None]).reshape(-1, len(phi))
    norms = np.linalg.norm(Cs, axis=0)
    Cn = Cs / norms
    dof = max(1, Cs.shape[0] - len(phi))
    rs = (r / sigma).reshape(-1)
    bread = np.linalg.inv(Cs.T @ Cs)
    if covariance == "iid":
        cov = float(rs @ rs / dof) * bread
    else:
        view = np.repeat(np.nonzero(seen)[0], 2)                       # the view of each equation
        used_views = np.unique(view)
        used = used_views.size
        if covariance == "image":
            scores = np.zeros((poses.shape[0], len(phi)))
            np.add.at(scores, view, Cs * rs[:, None])
            factor = used / max(1, used - 1) * (Cs.shape[0] - 1) / dof
            cov = factor * bread @ (scores.T @ scores) @ bread
        else:
            # φ without view j, one Gauss–Newton step from φ̂: (CᵀC − C_jᵀC_j)⁻¹ (−C_jᵀ r_j)
            CtC = Cs.T @ Cs
            deltas = np.empty((used, len(phi)))
            for k, j in enumerate(used_views):
                rows = view == j
                Cj, rj = Cs[rows], rs[rows]
                deltas[k] = -np.linalg.solve(CtC - Cj.T @ Cj, Cj.T @ rj)
            d = deltas - deltas.mean(0)
            cov = (used - 1) / used * d.T @ d
    obs = observability(Cn, 2 * N_CORNERS)
    return KinematicFit(phi=phi, std=np.sqrt(np.diag(cov)), condition_number=obs["condition_number"],
                        observability=obs, residual_px=tuple(float(x) for x in np.sqrt(np.mean(r ** 2, 0))),
                        sigma_px=(float(sigma[0]), float(sigma[1])), n_points=n_pts, n_poses=int(poses.shape[0]),
                        iterations=it, converged=converged, history=history)
