"""Controller characterisation on the simulated rig (§2.5.1, figs 2.9–2.14; appendix A.3).

Three experiments with Table 2.2's gains, the index rig, a nominal finger (§2.4.4's pad,
friction μ_s = 1.3) held still by the subject:

- **steps** from a 3 N press (F = (0, 0, −3) N, §A.3's operating point) by 1 N in Fx, Fy,
  Fz (to −4 N), in shear (Fx and Fy) and in all three at once: 2 % settling time,
  overshoot and the largest deviation of the other axes (figs 2.9–2.13);
- **rotating shear**: |shear| = 1 N turning at 1 rad/s at Fz = −3 N: RMS force error per
  axis and RMS error of the shear angle (fig. 2.14);
- **frequency sweeps** 0.1–100 Hz, one direction at a time, 1 N or 1° amplitude about the
  operating point, others held (§A.3): closed-loop gain and phase T(jω) of measured over
  desired, the −3 dB closed-loop bandwidth, and gain / phase margins of the equivalent
  unity-feedback open loop L = T / (1 − T) (the dissertation read its margins off the
  measured closed-loop Bode plots; this makes the reading explicit).

:func:`characterize` writes Parquet tables and PNG figures into one directory.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.acquisition.devices import TickBlock
from fingernail.acquisition.sim.rig import DT_S, RigParams, SimRig
from fingernail.acquisition.sim.contact import ContactParams
from fingernail.acquisition.sim.human import still_subject
from fingernail.io.atomic import write_figure, write_parquet

if TYPE_CHECKING:
    from fingernail.acquisition.sim.hardware import RigHardware

BASE_N = np.array([0.0, 0.0, -3.0])
STEPS = {
    "Fx": np.array([1.0, 0.0, 0.0]),
    "Fy": np.array([0.0, 1.0, 0.0]),
    "Fz": np.array([0.0, 0.0, -1.0]),
    "shear": np.array([1.0, 1.0, 0.0]),
    "all": np.array([1.0, 1.0, -1.0]),
}
AXES = ("x", "y", "z")
DIRECTIONS = ("Fx", "Fy", "Fz", "thx", "thy", "thz")


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of one axis."""

    settling_s: float      # 2 % settling time after the step
    overshoot_pct: float   # peak beyond the final value, % of the step
    rise_s: float          # 10–90 % rise time


def step_metrics(t: np.ndarray, y: np.ndarray, y0: float, y1: float, t_step: float = 0.0,
                 band: float = 0.02) -> StepMetrics:
    """Settling time (within ``band``·|Δ| of ``y1`` for good), overshoot and rise time.

    Parameters
    ----------
    t, y
        The response; ``t`` increasing.
    y0, y1
        Value before and commanded value after the step (at ``t_step``).
    band
        Settling band as a fraction of the step (2 %).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    d = y1 - y0
    if d == 0:
        raise ValueError("step size is zero")
    after = t >= t_step
    ta, ya = t[after], y[after]
    outside = np.abs(ya - y1) > band * abs(d)
    if not outside.any():
        settling = 0.0
    elif outside[-1]:
        settling = float("inf")
    else:
        settling = float(ta[np.flatnonzero(outside)[-1] + 1] - t_step)
    s = (ya - y0) / d
    overshoot = float(max(0.0, (s.max() - 1.0) * 100.0))
    i10 = np.flatnonzero(s >= 0.1)
    i90 = np.flatnonzero(s >= 0.9)
    rise = float(ta[i90[0]] - ta[i10[0]]) if len(i10) and len(i90) else float("nan")
    return StepMetrics(settling, overshoot, rise)


CHUNK_TICKS = 2000
"""Ticks per call of the rig (bounds the memory of a long sweep)."""


NOMINAL_FINGER = ContactParams(mu_s=1.3, mu_k=1.0)
"""§2.4.4's pad (k_f = 2000 N/m, b_f = 5 N·s/m) with friction high enough never to slip."""


@dataclass(frozen=True)
class RigSetup:
    """What a characterisation runs on: the rig's settings (gains, compensator, sensor), the
    finger's pad, the hardware (None: drawn from the experiment's seed) and the finger's mount."""

    params: RigParams = field(default_factory=RigParams)
    contact: ContactParams = NOMINAL_FINGER
    hardware: "RigHardware | None" = None
    finger: str = "index"       # the thumb's rig stands at 90°: its normal force is the flotor's x


def _rig(n: int, seed: int, setup: RigSetup | None = None) -> SimRig:
    s = setup or RigSetup()
    return SimRig(s.finger, [s.contact] * n, [still_subject()] * n, np.zeros(n), np.random.default_rng(seed), s.params,
                  hardware=s.hardware)


def _run(rig: SimRig, desired: np.ndarray, angles: np.ndarray | None = None) -> Iterator[TickBlock]:
    """The rig's readings for ``desired`` ``(n, 3, B)`` (and desired angles), chunk by chunk;
    no lane's fault stops it."""
    for s in range(0, len(desired), CHUNK_TICKS):
        yield rig.run(desired[s:s + CHUNK_TICKS], np.zeros(rig.n_lanes, bool),
                      None if angles is None else angles[s:s + CHUNK_TICKS])


def run_steps(seed: int = 0, t_step: float = 1.0, duration: float = 2.5, setup: RigSetup | None = None
              ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Step experiments: time series (long format) and metrics per step and axis."""
    names = list(STEPS)
    B = len(names)
    rig = _rig(B, seed, setup)
    n = int(round(duration / DT_S))
    final = np.stack([BASE_N + STEPS[k] for k in names], 1)
    ramp_in = int(0.3 / DT_S)
    desired = np.empty((n, 3, B))
    for i in range(n):
        t = i * DT_S
        if t < 0.3:  # ease into the 3 N operating point
            desired[i] = np.repeat((BASE_N * (i / ramp_in))[:, None], B, 1)
        elif t >= t_step:
            desired[i] = final
        else:
            desired[i] = np.repeat(BASE_N[:, None], B, 1)
    out = np.concatenate([b.wrench[:, :3] for b in _run(rig, desired)])
    tt = np.arange(n) * DT_S
    series, metrics = [], []
    for b, name in enumerate(names):
        for a, ax in enumerate(AXES):
            series.append(pd.DataFrame({"step": name, "axis": ax, "t_s": tt - t_step,
                                        "desired_N": np.where(tt >= t_step, final[a, b], BASE_N[a]),
                                        "measured_N": out[:, a, b]}))
        stepped = np.flatnonzero(STEPS[name])
        win = (tt >= t_step - 0.2)
        for a, ax in enumerate(AXES):
            y = out[win, a, b]
            if a in stepped:
                m = step_metrics(tt[win], y, BASE_N[a], final[a, b], t_step)
                metrics.append({"step": name, "axis": ax, "stepped": True, "settling_s": m.settling_s,
                                "overshoot_pct": m.overshoot_pct, "rise_s": m.rise_s,
                                "max_deviation_N": float(np.abs(y[tt[win] >= t_step] - final[a, b]).max())})
            else:
                dev = np.abs(y[tt[win] >= t_step] - BASE_N[a])
                inside = np.flatnonzero(dev > 0.02)
                metrics.append({"step": name, "axis": ax, "stepped": False,
                                "settling_s": float(tt[win][tt[win] >= t_step][inside[-1]] - t_step) if len(inside) else 0.0,
                                "overshoot_pct": float("nan"), "rise_s": float("nan"),
                                "max_deviation_N": float(dev.max())})
    return pd.concat(series, ignore_index=True), pd.DataFrame(metrics)


def run_rotating_shear(seed: int = 1, magnitude_N: float = 1.0, omega_rad_s: float = 1.0,
                       turns: float = 2.0, setup: RigSetup | None = None) -> tuple[pd.DataFrame, dict]:
    """Constant normal force, shear of constant magnitude rotating at ``omega`` (fig. 2.14)."""
    rig = _rig(1, seed, setup)
    t_in = 1.5
    T = t_in + turns * 2 * np.pi / omega_rad_s
    n = int(round(T / DT_S))
    tt = np.arange(n) * DT_S
    phi = omega_rad_s * np.maximum(tt - t_in, 0.0)
    mag = magnitude_N * np.clip((tt - 0.5) / 0.5, 0.0, 1.0)   # build the shear up in 0.5 s
    fz = BASE_N[2] * np.clip(tt / 0.3, 0.0, 1.0)
    fd = np.stack([mag * np.cos(phi), mag * np.sin(phi), fz])
    meas = np.concatenate([b.wrench[:, :3, 0] for b in _run(rig, fd.T[:, :, None])])
    df = pd.DataFrame({"t_s": tt, "fd_x_N": fd[0], "fd_y_N": fd[1], "fd_z_N": fd[2],
                       "fs_x_N": meas[:, 0], "fs_y_N": meas[:, 1], "fs_z_N": meas[:, 2]})
    w = tt >= t_in
    err = meas[w] - fd[:, w].T
    ang_err = np.angle(np.exp(1j * (np.arctan2(meas[w, 1], meas[w, 0]) - np.arctan2(fd[1, w], fd[0, w]))))
    summary = {"rms_x_N": float(np.sqrt(np.mean(err[:, 0] ** 2))), "rms_y_N": float(np.sqrt(np.mean(err[:, 1] ** 2))),
               "rms_z_N": float(np.sqrt(np.mean(err[:, 2] ** 2))), "rms_angle_rad": float(np.sqrt(np.mean(ang_err ** 2))),
               "max_angle_rad": float(np.abs(ang_err).max())}
    return df, summary


def run_sweeps(freqs_hz: np.ndarray | None = None, seed: int = 2, setup: RigSetup | None = None) -> pd.DataFrame:
    """Closed-loop frequency response of each direction (§A.3): one lane per (direction, f)."""
    f = np.geomspace(0.1, 100.0, 16) if freqs_hz is None else np.asarray(freqs_hz, float)
    lanes = [(d, fi) for d in DIRECTIONS for fi in f]
    B = len(lanes)
    rig = _rig(B, seed, setup)
    t_settle = 1.5
    periods = np.array([max(2.0, min(20.0, 2.0 * fi)) for _, fi in lanes])   # ≥ 2 periods
    span = periods / np.array([fi for _, fi in lanes])
    n = int(round((t_settle + span.max()) / DT_S))
    fvec = np.array([fi for _, fi in lanes])
    dir_idx = np.array([DIRECTIONS.index(d) for d, _ in lanes])
    amp = np.where(dir_idx < 3, 1.0, np.deg2rad(1.0))
    cmd = np.empty((n, B), np.float64)
    base = np.repeat(BASE_N[:, None], B, 1)
    lane = np.arange(B)
    force_lane, angle_lane = dir_idx < 3, dir_idx >= 3
    fd, th_d = np.empty((n, 3, B)), np.zeros((n, 3, B))
    for i in range(n):
        t = i * DT_S
        ramp = min(1.0, t / 0.3)
        u = amp * np.sin(2 * np.pi * fvec * max(t - 0.5, 0.0)) * (t >= 0.5)
        fd[i] = base * ramp
        fd[i, dir_idx[force_lane], lane[force_lane]] += u[force_lane]
        th_d[i, dir_idx[angle_lane] - 3, lane[angle_lane]] = u[angle_lane]
        cmd[i] = u
    # the measured force of a force direction, the flotor angle of an angle direction
    resp = np.concatenate([np.where(force_lane, r.wrench[:, np.minimum(dir_idx, 2), lane],
                                    r.pose[:, 3 + np.maximum(dir_idx - 3, 0), lane]) for r in _run(rig, fd, th_d)])
    tt = np.arange(n) * DT_S
    rows = []
    for b, (d, fi) in enumerate(lanes):
        t0 = t_settle
        t1 = t0 + span[b]
        w = (tt >= t0) & (tt < t1)
        e = np.exp(-2j * np.pi * fi * (tt[w] - 0.5))
        U = np.mean(cmd[w, b] * e)
        Y = np.mean((resp[w, b] - resp[w, b].mean()) * e)
        T = Y / U
        rows.append({"direction": d, "freq_hz": fi, "gain": float(np.abs(T)),
                     "gain_db": float(20 * np.log10(max(np.abs(T), 1e-12))),
                     "phase_deg": float(np.degrees(np.angle(T))), "re": float(T.real), "im": float(T.imag)})
    df = pd.DataFrame(rows)
    # unwrap phase per direction along frequency
    df["phase_deg"] = df.groupby("direction", sort=False)["phase_deg"].transform(lambda p: np.degrees(np.unwrap(np.radians(p))))
    return df


def _crossing(x: np.ndarray, y: np.ndarray, level: float) -> float:
    """First x (log-interpolated) where y crosses ``level`` going down; NaN if never."""
    below = np.flatnonzero(y < level)
    if len(below) == 0 or below[0] == 0:
        return float("nan")
    i = below[0]
    lx0, lx1 = np.log10(x[i - 1]), np.log10(x[i])
    a = (level - y[i - 1]) / (y[i] - y[i - 1])
    return float(10 ** (lx0 + a * (lx1 - lx0)))


def margins(sweep: pd.DataFrame) -> pd.DataFrame:
    """Bandwidth (−3 dB of T) and margins of L = T/(1 − T) per direction."""
    rows = []
    for d, g in sweep.groupby("direction", sort=False):
        g = g.sort_values("freq_hz")
        f = g["freq_hz"].to_numpy()
        T = g["re"].to_numpy() + 1j * g["im"].to_numpy()
        bw = _crossing(f, 20 * np.log10(np.abs(T)), -3.0)
        L = T / (1.0 - T)
        magL = 20 * np.log10(np.abs(L))
        phL = np.degrees(np.unwrap(np.angle(L)))
        fc = _crossing(f, magL, 0.0)                       # gain crossover
        pm = float(180.0 + np.interp(np.log10(fc), np.log10(f), phL)) if np.isfinite(fc) else float("nan")
        f180 = _crossing(f, phL, -180.0)                   # phase crossover
        gm = float(10 ** (-np.interp(np.log10(f180), np.log10(f), magL) / 20)) if np.isfinite(f180) else float("inf")
        rows.append({"direction": d, "bandwidth_hz": bw, "gain_crossover_hz": fc, "phase_margin_deg": pm,
                     "phase_crossover_hz": f180, "gain_margin": gm})
    return pd.DataFrame(rows)


def plot_steps(series: pd.DataFrame, path: Path, gains_name: str = "Table 2.2") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(STEPS)
    fig, axs = plt.subplots(len(names), 3, figsize=(11, 2.0 * len(names)), sharex=True)
    for i, name in enumerate(names):
        for j, ax in enumerate(AXES):
            s = series[(series.step == name) & (series.axis == ax)]
            a = axs[i, j]
            a.plot(s.t_s, s.desired_N, "k--", lw=0.8)
            a.plot(s.t_s, s.measured_N, lw=0.9)
            a.set_xlim(-0.2, 1.0)
            if i == 0:
                a.set_title(f"F{ax}")
            if j == 0:
                a.set_ylabel(f"{name} step\nforce [N]")
    for a in axs[-1]:
        a.set_xlabel("time after step [s]")
    fig.suptitle(f"Step responses, {gains_name} gains (simulated rig, index finger)")
    write_figure(path, fig)


def plot_rotating(df: pd.DataFrame, summary: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    for a, ax in zip(axs, AXES):
        a.plot(df.t_s, df[f"fd_{ax}_N"], "k--", lw=0.8, label="desired")
        a.plot(df.t_s, df[f"fs_{ax}_N"], lw=0.8, label="measured")
        a.set_ylabel(f"F{ax} [N]")
    axs[0].legend(loc="upper right")
    axs[-1].set_xlabel("time [s]")
    fig.suptitle(f"Rotating shear (1 N, 1 rad/s) at Fz = −3 N: RMS error x {summary['rms_x_N']:.3f}, "
                 f"y {summary['rms_y_N']:.3f}, z {summary['rms_z_N']:.3f} N; angle {summary['rms_angle_rad']:.3f} rad")
    write_figure(path, fig)


def plot_bode(sweep: pd.DataFrame, marg: pd.DataFrame, directions: tuple[str, ...], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(2, len(directions), figsize=(4 * len(directions), 6), sharex=True)
    for j, d in enumerate(directions):
        g = sweep[sweep.direction == d].sort_values("freq_hz")
        m = marg[marg.direction == d].iloc[0]
        axs[0, j].semilogx(g.freq_hz, g.gain_db, "o-", ms=3)
        axs[0, j].axhline(0, ls="--", c="k", lw=0.7)
        axs[0, j].axhline(-3, ls=":", c="grey", lw=0.7)
        axs[0, j].set_title(f"{d}: BW {m.bandwidth_hz:.1f} Hz, GM {m.gain_margin:.1f}, PM {m.phase_margin_deg:.0f}°")
        axs[1, j].semilogx(g.freq_hz, g.phase_deg, "o-", ms=3)
        axs[1, j].axhline(-180, ls="--", c="k", lw=0.7)
        axs[1, j].set_xlabel("frequency [Hz]")
    axs[0, 0].set_ylabel("closed-loop gain [dB]")
    axs[1, 0].set_ylabel("phase [deg]")
    write_figure(path, fig)


def characterize(out_dir: str | Path, seed: int = 0, freqs_hz: np.ndarray | None = None,
                 setup: RigSetup | None = None) -> dict:
    """Run all three experiments; write Parquet + PNG into ``out_dir``; return a summary dict."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    series, steps = run_steps(seed, setup=setup)
    rot_df, rot = run_rotating_shear(seed + 1, setup=setup)
    sweep = run_sweeps(freqs_hz, seed + 2, setup=setup)
    marg = margins(sweep)
    write_parquet(out / "step_responses.parquet", series)
    write_parquet(out / "step_metrics.parquet", steps)
    write_parquet(out / "rotating_shear.parquet", rot_df)
    write_parquet(out / "rotating_shear_summary.parquet", pd.DataFrame([rot]))
    write_parquet(out / "frequency_response.parquet", sweep)
    write_parquet(out / "margins.parquet", marg)
    gains = (setup or RigSetup()).params.gains_name
    plot_steps(series, out / "steps.png", "Table 2.2" if gains == "table_2_2" else gains)
    plot_rotating(rot_df, rot, out / "rotating_shear.png")
    plot_bode(sweep, marg, DIRECTIONS[:3], out / "bode_force.png")
    plot_bode(sweep, marg, DIRECTIONS[3:], out / "bode_angle.png")
    stepped = steps[steps.stepped]
    return {"max_settling_s": float(stepped.settling_s.max()), "max_overshoot_pct": float(stepped.overshoot_pct.max()),
            "settling_goal_s": 0.1, "steps": steps, "rotating": rot, "margins": marg}
