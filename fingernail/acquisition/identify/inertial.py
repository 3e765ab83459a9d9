"""Inertial identification of the flotor (§2.4.3.2, eqs 2.1–2.3, Table 2.1, Table A.2).

The flotor, free of the finger, is stepped through a grid of poses by its servo while the pose
and the wrench command are logged at 1 kHz. The Newton–Euler equations (A.3) are linear in ten
parameters, ``φ = [m, m r_x, m r_y, m r_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz]`` — the mass, its
first moments and the inertia about the actuation origin, all in the flotor frame — so each
tick gives six equations ``w = A(Θ, Θ̇, Θ̈) φ`` (eq. 2.3) and ordinary least squares solves them.

With ``c = ⁰R_f (m r)`` and ``I_w = ⁰R_f I_o ⁰R_fᵀ``:
``F = m (a − g) + α × c + ω × (ω × c)`` and ``τ = c × (a − g) + I_w α + ω × I_w ω``.

Choices the text leaves open (each a parameter of :class:`InertialParams`):

- **Differentiation.** Velocities and accelerations are central differences of the logged
  pose; each regressor column and the wrench are then low-pass filtered alike (4th-order
  Butterworth at 20 Hz, zero phase: "parallel filtering"), which keeps eq. 2.3 exact while
  removing the pose noise that double differentiation amplifies ~10⁶-fold. Then every 5th
  tick is kept.
- **Weighting.** The force rows (N) and torque rows (N·m) are weighted by the inverse of each
  equation's residual spread from a first unweighted pass (``weighting="none"`` is the plain
  OLS of the dissertation).
- **Confidence intervals.** The filtered residuals are correlated over tens of milliseconds,
  so the standard errors are heteroscedasticity-and-autocorrelation consistent (Newey–West)
  over the decimated ticks (lags up to 0.5 s), not the i.i.d. OLS ones (``covariance="iid"``),
  which are up to ~2× too narrow for the inertias on the simulated rig.
- **Table 2.1's form.** ``r = (m r)/m`` and ``I_f = I_o − m(|r|² 𝟙 − r rᵀ)`` (about the centre
  of mass, see :class:`~fingernail.acquisition.sim.flotor.FlotorParams`); their intervals by the
  delta method.

The condition number (4.4 reported) and the observability indices O1–O5 (Table A.2) are those of
the regressor with each column scaled to unit norm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.signal import butter, filtfilt

from fingernail.acquisition.identify.kinematic import observability
from fingernail.acquisition.sim.flotor import G_WORLD, FlotorParams, rotation_zyx, skew

PHI_NAMES = ("m", "mr_x", "mr_y", "mr_z", "Io_xx", "Io_yy", "Io_zz", "Io_xy", "Io_xz", "Io_yz")
TABLE_NAMES = ("mass_kg", "r_x_m", "r_y_m", "r_z_m", "I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz")
WEIGHTINGS = ("equation", "none")
COVARIANCES = ("hac", "iid")


@dataclass(frozen=True)
class InertialParams:
    """Settings of :func:`identify_inertial` (see the module docstring)."""

    filter_hz: float = 20.0
    filter_order: int = 4
    decimate: int = 5
    weighting: str = "equation"
    covariance: str = "hac"
    hac_lag_s: float = 0.5
    trim_s: float = 0.5           # ends dropped (filter transients)
    velocity: str = "backward"


def excitation_setpoints(rng: np.random.Generator, duration_s: float = 80.0, hold_s: float = 0.5,
                         position_m: float = 6e-3, angle_rad: float = float(np.deg2rad(4.0)),
                         step_m: float = 3e-3, step_rad: float = float(np.deg2rad(2.0)),
                         dt_s: float = 1e-3) -> np.ndarray:
    """The identification trajectory (§2.4.3.2): steps between grid poses, held ``hold_s`` each.

    The grid covers ±6 mm and ±4° at 3 mm and 2°; the text gives the grid, not the order, so
    each hold is a random grid pose (every axis drawn from its 5 levels), which excites all six
    directions and their couplings at once. Returns ``(n, 6)`` setpoints, one per tick, starting
    and ending at the centre pose.
    """
    levels_p = np.arange(-position_m, position_m + 1e-12, step_m)
    levels_a = np.arange(-angle_rad, angle_rad + 1e-12, step_rad)
    n_hold = int(round(hold_s / dt_s))
    n_steps = max(2, int(round(duration_s / hold_s)))
    poses = np.column_stack([rng.choice(levels_p, (n_steps, 3)), rng.choice(levels_a, (n_steps, 3))])
    poses[0] = 0.0
    poses[-1] = 0.0
    return np.repeat(poses, n_hold, axis=0)


def _L(x: np.ndarray) -> np.ndarray:
    """``(n, 3, 6)`` with ``I x = L(x) [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` for symmetric I."""
    n = x.shape[0]
    L = np.zeros((n, 3, 6))
    L[:, 0, 0], L[:, 0, 3], L[:, 0, 4] = x[:, 0], x[:, 1], x[:, 2]
    L[:, 1, 1], L[:, 1, 3], L[:, 1, 5] = x[:, 1], x[:, 0], x[:, 2]
    L[:, 2, 2], L[:, 2, 4], L[:, 2, 5] = x[:, 2], x[:, 0], x[:, 1]
    return L


def regressor(pose: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """``A`` of eq. 2.3 for each tick: ``(n, 6, 10)`` with the wrench ``= A @ φ`` (forces first).

    ``pose``, ``vel``, ``acc``: ``(n, 6)`` — position / angles, their rates (ω ≈ θ̇) and
    accelerations (α ≈ θ̈), world frame.
    """
    R = rotation_zyx(pose[:, 3:6])
    a, w, al = acc[:, :3], vel[:, 3:6], acc[:, 3:6]
    n = pose.shape[0]
    A = np.zeros((n, 6, 10))
    ag = a - G_WORLD
    A[:, :3, 0] = ag                                                   # m (a − g)
    Sw = skew(w)
    A[:, :3, 1:4] = (skew(al) + Sw @ Sw) @ R                           # (S(α) + S(ω)²) R (m r)
    A[:, 3:, 1:4] = -skew(ag) @ R                                      # c × (a − g) = −S(a − g) R (m r)
    Rt = np.swapaxes(R, 1, 2)
    al_b = np.einsum("nij,nj->ni", Rt, al)
    w_b = np.einsum("nij,nj->ni", Rt, w)
    # I_w α + ω × I_w ω = R [L(α_b) + S(ω_b) L(ω_b)] φ_I
    A[:, 3:, 4:] = R @ (_L(al_b) + skew(w_b) @ _L(w_b))
    return A


def table_form(phi: np.ndarray) -> np.ndarray:
    """Table 2.1's quantities from φ: m, r (m), inertia about the centre of mass (kg m²)."""
    m = phi[0]
    r = phi[1:4] / m
    Io = np.array([[phi[4], phi[7], phi[8]], [phi[7], phi[5], phi[9]], [phi[8], phi[9], phi[6]]])
    Ic = Io - m * (r @ r * np.eye(3) - np.outer(r, r))
    return np.array([m, *r, Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]])


def phi_of(params: FlotorParams) -> np.ndarray:
    """φ (m, m r, I about the origin) of a flotor's parameters."""
    Io = params.inertia_origin
    m = params.mass_kg
    return np.array([m, *(m * np.asarray(params.com_m)), Io[0, 0], Io[1, 1], Io[2, 2], Io[0, 1], Io[0, 2], Io[1, 2]])


def table_of(params: FlotorParams) -> np.ndarray:
    """Table 2.1's quantities (:data:`TABLE_NAMES`) of a flotor's parameters."""
    return np.array([params.mass_kg, *params.com_m, *params.inertia[:3], *params.inertia[3:]])


def params_from_table(values: np.ndarray, like: FlotorParams = FlotorParams()) -> FlotorParams:
    """A :class:`FlotorParams` with Table 2.1's quantities replaced by ``values`` (z_s and limits kept)."""
    from dataclasses import replace
    v = np.asarray(values, float)
    return replace(like, mass_kg=float(v[0]), com_m=tuple(float(x) for x in v[1:4]),
                   inertia=tuple(float(x) for x in v[4:10]))


@dataclass
class InertialFit:
    """The result of :func:`identify_inertial`.

    Attributes
    ----------
    phi, phi_cov
        The ten linear parameters (:data:`PHI_NAMES`) and their covariance.
    table, table_std
        Table 2.1's quantities (:data:`TABLE_NAMES`) and standard errors (delta method).
    condition_number, observability
        Of the column-scaled regressor.
    residual_rms
        ``(6,)`` per equation (N, N·m); ``n_ticks`` equations-per-tick groups used.
    """

    phi: np.ndarray
    phi_cov: np.ndarray
    table: np.ndarray
    table_std: np.ndarray
    condition_number: float
    observability: dict[str, float]
    residual_rms: np.ndarray
    n_ticks: int
    dof: int
    settings: InertialParams = field(default_factory=InertialParams)

    def interval(self, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Two-sided ``level`` interval of Table 2.1's quantities (normal; the dof are large)."""
        from scipy.stats import norm
        half = norm.ppf(0.5 + level / 2) * self.table_std
        return self.table - half, self.table + half

    @property
    def flotor(self) -> FlotorParams:
        return params_from_table(self.table)


def filtered_equations(pose: np.ndarray, command: np.ndarray, dt_s: float, p: InertialParams
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 2.3's regressor and wrench, both low-pass filtered alike and decimated: ``(n, 6, 10), (n, 6)``.

    The regressor is built tick by tick from central differences of the raw pose and only
    then filtered, column by column, with the filter applied to the wrench: the filter is
    linear, so ``filt(w) = filt(A) φ`` holds exactly, whereas filtering the pose first would
    break it wherever the nonlinear terms (accelerations times rotated first moments) change.
    """
    pose = np.asarray(pose, float)
    command = np.asarray(command, float)
    if pose.ndim != 2 or pose.shape != command.shape or pose.shape[1] != 6:
        raise ValueError(f"pose and command must be equal (n, 6) arrays, got {pose.shape} and {command.shape}")
    trim = int(round(p.trim_s / dt_s))
    if pose.shape[0] < 2 * trim + 10 * p.decimate + 3 * (3 * p.filter_order + 1):
        raise ValueError(f"{pose.shape[0]} ticks are too few to identify from (trimming {trim} at each end)")
    if p.velocity == "backward":
        vel = np.empty_like(pose)
        vel[1:] = np.diff(pose, axis=0) / dt_s
        vel[0] = vel[1]
    else:
        vel = np.gradient(pose, dt_s, axis=0)
    acc = np.empty_like(pose)
    acc[1:-1] = (pose[2:] - 2 * pose[1:-1] + pose[:-2]) / dt_s ** 2
    acc[0], acc[-1] = acc[1], acc[-2]
    A = regressor(pose, vel, acc)
    b, a = butter(p.filter_order, p.filter_hz, fs=1.0 / dt_s)
    Af = filtfilt(b, a, A.reshape(A.shape[0], -1), axis=0).reshape(A.shape)
    cf = filtfilt(b, a, command, axis=0)
    keep = slice(trim, pose.shape[0] - trim, p.decimate)
    return Af[keep], cf[keep]


def _hac(X: np.ndarray, e: np.ndarray, groups: int, lags: int) -> np.ndarray:
    """Newey–West covariance of OLS on rows ``X`` (n·groups, k) ordered tick-major; lags in ticks."""
    k = X.shape[1]
    u = (X * e[:, None]).reshape(-1, groups, k).sum(1)                 # score per tick (n, k)
    S = u.T @ u
    for l in range(1, lags + 1):
        wgt = 1.0 - l / (lags + 1.0)
        G = u[l:].T @ u[:-l]
        S += wgt * (G + G.T)
    XtX_inv = np.linalg.inv(X.T @ X)
    return XtX_inv @ S @ XtX_inv


def identify_inertial(pose: np.ndarray, command: np.ndarray, dt_s: float = 1e-3,
                      params: InertialParams = InertialParams()) -> InertialFit:
    """Least-squares identification of the ten inertial parameters from a logged trajectory.

    Parameters
    ----------
    pose, command
        ``(n, 6)`` measured pose and the wrench command, per tick (the finger off the plate).
    dt_s
        Tick period.
    params
        Filtering, weighting and covariance choices (module docstring).

    Raises
    ------
    ValueError
        On malformed input or a trajectory that does not excite every parameter.
    """
    if params.weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {params.weighting!r}")
    if params.covariance not in COVARIANCES:
        raise ValueError(f"covariance must be one of {COVARIANCES}, got {params.covariance!r}")
    pose = np.asarray(pose, float)
    command = np.asarray(command, float)
    if not (np.isfinite(pose).all() and np.isfinite(command).all()):
        raise ValueError("pose and command must be finite")
    A, cf = filtered_equations(pose, command, dt_s, params)            # (n, 6, 10), (n, 6)
    n = A.shape[0]
    X, y = A.reshape(-1, 10), cf.reshape(-1)
    norms = np.linalg.norm(X, axis=0)
    if not np.all(norms > 0):
        raise ValueError("the trajectory does not excite every inertial parameter (zero regressor column)")
    w = np.ones(6)
    phi, *_ = np.linalg.lstsq(X, y, rcond=None)
    if params.weighting == "equation":
        res = (y - X @ phi).reshape(n, 6)
        w = 1.0 / np.maximum(res.std(0), 1e-12)
        Xw, yw = (A * w[None, :, None]).reshape(-1, 10), (cf * w).reshape(-1)
        phi, *_ = np.linalg.lstsq(Xw, yw, rcond=None)
    else:
        Xw, yw = X, y
    e = yw - Xw @ phi
    dof = Xw.shape[0] - 10
    if params.covariance == "hac":
        lags = max(1, int(round(params.hac_lag_s / (dt_s * params.decimate))))
        cov = _hac(Xw, e, 6, lags)
    else:
        cov = float(e @ e / dof) * np.linalg.inv(Xw.T @ Xw)
    # delta method for Table 2.1's form
    Jt = np.empty((10, 10))
    h = 1e-7 * np.maximum(np.abs(phi), 1e-6)
    for k in range(10):
        d = np.zeros(10)
        d[k] = h[k]
        Jt[:, k] = (table_form(phi + d) - table_form(phi - d)) / (2 * h[k])
    tcov = Jt @ cov @ Jt.T
    obs = observability(X / norms, 6)
    res = (y - X @ phi).reshape(n, 6)
    return InertialFit(phi=phi, phi_cov=cov, table=table_form(phi), table_std=np.sqrt(np.diag(tcov)),
                       condition_number=obs["condition_number"], observability=obs,
                       residual_rms=np.sqrt(np.mean(res ** 2, 0)), n_ticks=n, dof=dof, settings=params)


def predict_wrench(fit_or_params: InertialFit | FlotorParams, pose: np.ndarray, command: np.ndarray,
                   dt_s: float = 1e-3, params: InertialParams = InertialParams()) -> pd.DataFrame:
    """Validation: the wrench A.3 predicts on another trajectory beside the filtered command,
    per decimated tick (``F*``/``tau*`` measured and predicted columns)."""
    phi = fit_or_params.phi if isinstance(fit_or_params, InertialFit) else phi_of(fit_or_params)
    A, cf = filtered_equations(pose, command, dt_s, params)
    pred = A @ phi
    names = ("Fx", "Fy", "Fz", "taux", "tauy", "tauz")
    out = {f"{k}_measured": cf[:, i] for i, k in enumerate(names)}
    out.update({f"{k}_predicted": pred[:, i] for i, k in enumerate(names)})
    return pd.DataFrame(out)
