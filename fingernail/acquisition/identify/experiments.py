"""The identification experiments on a rig, with their tables and figures (§2.4.3, appendix A.2).

Both run on any rig implementing :class:`~fingernail.acquisition.devices.PoseServo` (and
:class:`~fingernail.acquisition.devices.CalibrationCamera` for the static calibration); on a
simulated rig the true values are known and tabled beside the estimates.

- :func:`identify_kinematic` — 120 poses throughout the workspace, the tape's corners in each
  view, the 15-parameter scaled Gauss–Newton (Table A.1);
- :func:`identify_inertial` — the 80 s step trajectory and a second, independent one for
  validation; the ten inertial parameters (Table 2.1), the observability of both trajectories
  (Table A.2) and the wrench the identified and the nominal model predict on the validation run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.acquisition.identify.corners import CornerParams, find_corners
from fingernail.acquisition.identify.inertial import (TABLE_NAMES, InertialFit, InertialParams, excitation_setpoints,
                                                      identify_inertial as fit_inertial, predict_wrench, table_of)
from fingernail.acquisition.identify.kinematic import (ANGLE_PARAMETERS, PARAMETER_NAMES, TABLE_A1, CameraIntrinsics,
                                                       KinematicFit, calibrate, project)
from fingernail.acquisition.sim.flotor import TABLE_2_1_SIGMA, FlotorParams
from fingernail.io.atomic import write_csv, write_figure, write_json, write_parquet

REPORTED_CONDITION = {"kinematic": (53.0, 54.0), "inertial": 4.4}
"""Condition numbers the dissertation reports: 53 (§2.4.3.1) and 54 (A.2.2) for the static data, 4.4 for the dynamic."""

TABLE_A2 = pd.DataFrame([
    {"trajectory": "static calibration", "O1": 0.013, "O2": 0.019, "O3": 0.034, "O4": 0.0006, "O5": 2.12},
    {"trajectory": "calibration", "O1": 2.61, "O2": 0.255, "O3": 832.0, "O4": 212.0, "O5": 4.26e-6},
    {"trajectory": "validation", "O1": 2.56, "O2": 0.261, "O3": 835.0, "O4": 218.0, "O5": 4.41e-6},
])
"""Table A.2 as printed."""


def calibration_poses(rng: np.random.Generator, n: int = 120, radius_m: float = 10e-3,
                      angle_rad: float = float(np.deg2rad(6.0))) -> np.ndarray:
    """``n`` poses ``(n, 6)`` spread through the workspace: positions uniform in a ball of
    ``radius_m`` (inside the 12 mm sphere), angles uniform in ±``angle_rad`` (inside ±8°)."""
    out = np.empty((0, 3))
    while len(out) < n:
        p = rng.uniform(-radius_m, radius_m, (2 * n, 3))
        out = np.vstack([out, p[np.linalg.norm(p, axis=1) <= radius_m]])
    return np.column_stack([out[:n], rng.uniform(-angle_rad, angle_rad, (n, 3))])


@dataclass
class KinematicExperiment:
    """A static calibration: the fit, every corner measurement, and the first views."""

    fit: KinematicFit
    points: pd.DataFrame
    initial: np.ndarray
    truth: np.ndarray | None
    views: list[tuple[np.ndarray, np.ndarray, np.ndarray]]   # (image, found corners, predicted)


def run_kinematic(servo, camera, poses: np.ndarray, phi0: np.ndarray = TABLE_A1,
                  intrinsics: CameraIntrinsics = CameraIntrinsics(), corner_params: CornerParams = CornerParams(),
                  truth: np.ndarray | None = None, keep_views: int = 2, progress: bool = False) -> KinematicExperiment:
    """Hold each pose, photograph the tape, find its corners, calibrate."""
    from fingernail.progress import progress as tqdm

    measured = np.empty((len(poses), 6))
    uv = np.full((len(poses), 4, 2), np.nan)
    views = []
    for i, pose in enumerate(tqdm(poses, desc="calibration views", unit="view", disable=not progress)):
        measured[i], _ = servo.hold(pose)
        image = camera.capture()
        predicted = project(phi0, measured[i][None], intrinsics)[0]
        uv[i] = find_corners(image, predicted, corner_params)
        if i < keep_views:
            views.append((image, uv[i].copy(), predicted))
    fit = calibrate(uv, measured, phi0, intrinsics)
    fitted = project(fit.phi, measured, intrinsics)
    rows = []
    for i in range(len(poses)):
        for c in range(4):
            rows.append({"pose": i, "corner": c + 1, **{f"pose_{k}": measured[i, j] for j, k in
                                                         enumerate(("x_m", "y_m", "z_m", "thx_rad", "thy_rad", "thz_rad"))},
                         "u_px": uv[i, c, 0], "v_px": uv[i, c, 1], "u_fit_px": fitted[i, c, 0], "v_fit_px": fitted[i, c, 1],
                         "found": bool(np.isfinite(uv[i, c]).all())})
    return KinematicExperiment(fit=fit, points=pd.DataFrame(rows), initial=np.asarray(phi0, float), truth=truth, views=views)


def _display(name: str, value: float) -> float:
    return float(np.rad2deg(value)) if name in ANGLE_PARAMETERS else float(value * 1e3)


def kinematic_table(exp: KinematicExperiment, level: float = 0.95) -> pd.DataFrame:
    """Table A.1 beside the estimates: one row per parameter, in mm or degrees."""
    lo, hi = exp.fit.interval(level)
    rows = []
    for k, name in enumerate(PARAMETER_NAMES):
        t = None if exp.truth is None else exp.truth[k]
        rows.append({"parameter": name, "unit": "deg" if name in ANGLE_PARAMETERS else "mm",
                     "initial": _display(name, exp.initial[k]), "estimate": _display(name, exp.fit.phi[k]),
                     "std": _display(name, exp.fit.std[k]), "ci_low": _display(name, lo[k]), "ci_high": _display(name, hi[k]),
                     "table_a1": _display(name, TABLE_A1[k]),
                     "truth": np.nan if t is None else _display(name, t),
                     "covered": (bool(lo[k] <= t <= hi[k]) if t is not None else None)})
    return pd.DataFrame(rows)


def _plot_kinematic(exp: KinematicExperiment, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(exp.views)
    fig, axs = plt.subplots(1, n + 1, figsize=(5.2 * (n + 1), 4.2))
    axs = np.atleast_1d(axs)
    for a, (img, found, pred) in zip(axs, exp.views):
        a.imshow(img, cmap="gray")
        a.plot(pred[:, 0], pred[:, 1], "c+", ms=12, label="predicted (initial φ)")
        a.plot(found[:, 0], found[:, 1], "rx", ms=10, label="found")
        for c, q in enumerate(found):
            if np.isfinite(q).all():
                a.annotate(str(c + 1), q, color="r", xytext=(6, 6), textcoords="offset points")
        a.set_axis_off()
        a.legend(loc="lower right", fontsize=7)
    pts = exp.points[exp.points.found]
    a = axs[-1]
    a.scatter(pts.u_px - pts.u_fit_px, pts.v_px - pts.v_fit_px, s=5, alpha=0.6)
    a.set_xlabel("u residual [px]")
    a.set_ylabel("v residual [px]")
    f = exp.fit
    a.set_title(f"{f.n_points} points in {f.n_poses} views; RMS u {f.residual_px[0]:.3f}, v {f.residual_px[1]:.3f} px\n"
                f"condition number {f.condition_number:.0f} (dissertation 53–54)", fontsize=9)
    a.set_aspect("equal", adjustable="datalim")
    fig.subplots_adjust(wspace=0.3)
    fig.suptitle("Static kinematic calibration (§2.4.3.1): calibration views and residuals")
    write_figure(path, fig)


def identify_kinematic(out_dir: str | Path, hardware, seed: int = 0, n_poses: int = 120, progress: bool = False) -> dict:
    """Run the static calibration on the simulated rig ``hardware``; write its tables and figure.

    Writes ``parameters.parquet``/``.csv`` (Table A.1 beside the estimates), ``points.parquet``
    (every corner), ``observability.csv``, ``calibration_views.png`` and ``summary.json``;
    returns the summary.
    """
    from fingernail.acquisition.sim.fiducial import SimFiducialCamera
    from fingernail.acquisition.sim.servo import SimServoFlotor

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    r_servo, r_cam, r_poses = np.random.default_rng(np.random.SeedSequence([seed, 1])).spawn(3)
    servo = SimServoFlotor(hardware.flotor, hardware.actuator, r_servo)
    camera = SimFiducialCamera(hardware.kinematic, servo, r_cam)
    exp = run_kinematic(servo, camera, calibration_poses(r_poses, n_poses), truth=hardware.kinematic.phi, progress=progress)
    table = kinematic_table(exp)
    write_parquet(out / "parameters.parquet", table)
    write_csv(out / "parameters.csv", table)
    write_parquet(out / "points.parquet", exp.points)
    obs = pd.DataFrame([{"trajectory": "static calibration", **exp.fit.observability}])
    write_csv(out / "observability.csv", pd.concat([obs.assign(source="measured"),
                                                    TABLE_A2.iloc[[0]].assign(source="dissertation")], ignore_index=True))
    _plot_kinematic(exp, out / "calibration_views.png")
    f = exp.fit
    summary = {"n_poses": f.n_poses, "n_points": f.n_points, "iterations": f.iterations, "converged": f.converged,
               "residual_u_px": f.residual_px[0], "residual_v_px": f.residual_px[1],
               "condition_number": f.condition_number, "condition_number_dissertation": list(REPORTED_CONDITION["kinematic"]),
               "z_s_mm": float(f.phi[6] * 1e3), "z_s_ci95_mm": float((f.interval()[1][6] - f.phi[6]) * 1e3),
               "z_s_true_mm": float(hardware.kinematic.phi[6] * 1e3),
               "n_covered": int(table.covered.sum()), "n_parameters": len(table),
               "phi": [float(x) for x in f.phi]}
    write_json(out / "summary.json", summary)
    return summary


# ---------------------------------------------------------------- inertial identification
_TABLE_UNITS = {"mass_kg": ("kg", 1.0), "r_x_m": ("mm", 1e3), "r_y_m": ("mm", 1e3), "r_z_m": ("mm", 1e3)}


def table_2_1() -> tuple[np.ndarray, np.ndarray]:
    """Table 2.1's values and its ± (as :data:`~fingernail.acquisition.identify.inertial.TABLE_NAMES`)."""
    return table_of(FlotorParams()), table_of(TABLE_2_1_SIGMA)


def inertial_table(fit: InertialFit, truth: FlotorParams | None, level: float = 0.95) -> pd.DataFrame:
    """Table 2.1 beside the estimates (kg, mm, g·m²)."""
    lo, hi = fit.interval(level)
    nominal, sigma = table_2_1()
    tv = None if truth is None else table_of(truth)
    rows = []
    for k, name in enumerate(TABLE_NAMES):
        unit, s = _TABLE_UNITS.get(name, ("g m^2", 1e3))
        t = None if tv is None else tv[k]
        rows.append({"parameter": name, "unit": unit, "estimate": fit.table[k] * s, "std": fit.table_std[k] * s,
                     "ci_low": lo[k] * s, "ci_high": hi[k] * s, "table_2_1": nominal[k] * s,
                     "table_2_1_pm": sigma[k] * s, "truth": np.nan if t is None else t * s,
                     "covered": (bool(lo[k] <= t <= hi[k]) if t is not None else None)})
    return pd.DataFrame(rows)


def _plot_trajectory(log, path: Path, seconds: float = 6.0) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = int(round(seconds / 1e-3))
    t = log.t_s[:n] - log.t_s[0]
    fig, axs = plt.subplots(3, 4, figsize=(14, 7), sharex=True)
    labels = [("x", "y", "z"), ("θx", "θy", "θz"), ("F_xm", "F_ym", "F_zm"), ("τ_xm", "τ_ym", "τ_zm")]
    data = [log.pose[:n, :3] * 1e3, np.rad2deg(log.pose[:n, 3:]), log.command[:n, :3], log.command[:n, 3:]]
    units = ["mm", "deg", "N", "N·m"]
    for j in range(4):
        for i in range(3):
            axs[i, j].plot(t, data[j][:, i], lw=0.7)
            axs[i, j].set_ylabel(f"{labels[j][i]} [{units[j]}]")
        axs[-1, j].set_xlabel("time [s]")
    fig.subplots_adjust(wspace=0.45)
    fig.suptitle("Identification trajectory (cf. Fig. 2.6): pose and the wrench commanded, first seconds")
    write_figure(path, fig)


def _plot_validation(pred_id: pd.DataFrame, pred_nom: pd.DataFrame, rms: pd.DataFrame, path: Path, seconds: float = 4.0) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = ("Fx", "Fy", "Fz", "taux", "tauy", "tauz")
    n = min(len(pred_id), int(round(seconds / 5e-3)))
    t = np.arange(n) * 5e-3
    fig, axs = plt.subplots(2, 3, figsize=(13, 6), sharex=True)
    for k, (a, name) in enumerate(zip(axs.ravel(), names)):
        a.plot(t, pred_id[f"{name}_measured"][:n], "k", lw=0.9, label="commanded (filtered)")
        a.plot(t, pred_id[f"{name}_predicted"][:n], "C0", lw=0.8, label="identified model")
        a.plot(t, pred_nom[f"{name}_predicted"][:n], "C3--", lw=0.8, label="Table 2.1 model")
        r = rms[rms.axis == name].iloc[0]
        a.set_title(f"{name}: RMS identified {r.rms_identified:.3g}, nominal {r.rms_nominal:.3g} {r.unit}", fontsize=9)
    axs[0, 0].legend(fontsize=7)
    for a in axs[-1]:
        a.set_xlabel("time [s]")
    fig.suptitle("Validation trajectory: the wrench each model predicts from the measured motion")
    write_figure(path, fig)


def identify_inertial(out_dir: str | Path, hardware, seed: int = 0, duration_s: float = 80.0,
                      params: InertialParams = InertialParams()) -> tuple[dict, InertialFit]:
    """Run the inertial identification on the simulated rig ``hardware``; write tables and figures.

    Writes ``parameters.parquet``/``.csv`` (Table 2.1 beside the estimates), ``observability.csv``
    (Table A.2 beside ours), ``validation.csv`` (RMS wrench error per axis, identified and
    nominal model), ``agreement.csv`` (the parameters identified from the validation run beside
    the calibration run's, in units of their combined standard error), ``trajectory.png``,
    ``validation.png`` and ``summary.json``.
    """
    from fingernail.acquisition.sim.servo import SimServoFlotor

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    r_servo, r_cal, r_val = np.random.default_rng(np.random.SeedSequence([seed, 2])).spawn(3)
    servo = SimServoFlotor(hardware.flotor, hardware.actuator, r_servo)
    cal = servo.run_setpoints(excitation_setpoints(r_cal, duration_s))
    val = servo.run_setpoints(excitation_setpoints(r_val, duration_s))
    fit = fit_inertial(cal.pose, cal.command, servo.dt_s, params)
    fit_val = fit_inertial(val.pose, val.command, servo.dt_s, params)
    table = inertial_table(fit, hardware.flotor)
    write_parquet(out / "parameters.parquet", table)
    write_csv(out / "parameters.csv", table)
    obs = pd.DataFrame([{"trajectory": "calibration", **fit.observability}, {"trajectory": "validation", **fit_val.observability}])
    write_csv(out / "observability.csv", pd.concat([obs.assign(source="measured"), TABLE_A2.iloc[1:].assign(source="dissertation")],
                                                   ignore_index=True))
    # the check a user has without truth: do two independent runs agree within their intervals?
    z = (fit.table - fit_val.table) / np.sqrt(fit.table_std ** 2 + fit_val.table_std ** 2)
    agreement = pd.DataFrame({"parameter": TABLE_NAMES, "calibration": fit.table, "validation": fit_val.table,
                              "z": z, "within_95": np.abs(z) <= 1.96})
    write_csv(out / "agreement.csv", agreement)
    pred_id = predict_wrench(fit, val.pose, val.command, servo.dt_s, params)
    pred_nom = predict_wrench(FlotorParams(), val.pose, val.command, servo.dt_s, params)
    rows = []
    for name, unit in zip(("Fx", "Fy", "Fz", "taux", "tauy", "tauz"), ("N",) * 3 + ("N·m",) * 3):
        m = pred_id[f"{name}_measured"]
        rows.append({"axis": name, "unit": unit,
                     "rms_identified": float(np.sqrt(np.mean((pred_id[f"{name}_predicted"] - m) ** 2))),
                     "rms_nominal": float(np.sqrt(np.mean((pred_nom[f"{name}_predicted"] - m) ** 2)))})
    rms = pd.DataFrame(rows)
    write_csv(out / "validation.csv", rms)
    _plot_trajectory(cal, out / "trajectory.png")
    _plot_validation(pred_id, pred_nom, rms, out / "validation.png")
    summary = {"duration_s": duration_s, "condition_number": fit.condition_number,
               "condition_number_dissertation": REPORTED_CONDITION["inertial"],
               "n_covered": int(table.covered.sum()), "n_parameters": len(table),
               "n_agreeing": int(agreement.within_95.sum()),
               "validation_rms_identified": dict(zip(rms.axis, rms.rms_identified)),
               "validation_rms_nominal": dict(zip(rms.axis, rms.rms_nominal)),
               "table": [float(x) for x in fit.table]}
    write_json(out / "summary.json", summary)
    return summary, fit
