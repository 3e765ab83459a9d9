"""Rig tracking error of a session from its 1 kHz logs (§2.5.2, figs 2.15–2.21).

Force tracking: measured (``fs_*``) minus desired (``fd_*``) force per axis; angle tracking:
the flotor's angles, commanded to be identically zero (§2.5.2). Both are RMS over the ticks
in which the controller tracks a trajectory:

- ticks with an event (fault, reset, resume, rest; :data:`fingernail.io.logs.EVENTS`) are left out;
- so are the ``pre_fault_s`` before a fault (the slip or instability that led to it) and the
  ``settle_s`` after a reset, resume or rest (the re-levitated flotor's transient).

The two windows are this project's reading of "outside rests and faults": the dissertation
does not say how much around a fault it left out. Both are parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from fingernail.io.logs import EVENT_CODES

FAULT_CODES = tuple(EVENT_CODES[k] for k in ("fault_slip", "fault_workspace", "fault_sensor_saturation"))
RESTART_CODES = tuple(EVENT_CODES[k] for k in ("reset", "resume", "rest"))
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class TrackingParams:
    """Windows left out around events, in seconds of trajectory time."""

    pre_fault_s: float = 0.5
    settle_s: float = 0.5


def _near(t: np.ndarray, traj: np.ndarray, event_t: np.ndarray, event_traj: np.ndarray,
          before_s: float, after_s: float) -> np.ndarray:
    """Ticks within [t_e − before, t_e + after] of an event of the same trajectory."""
    out = np.zeros(t.size, dtype=bool)
    if event_t.size == 0:
        return out
    # sort ticks by (trajectory, time) once; each event marks one contiguous run
    key = traj.astype(np.float64) * 1e7 + t
    order = np.argsort(key, kind="stable")
    sk = key[order]
    lo = np.searchsorted(sk, event_traj * 1e7 + event_t - before_s, side="left")
    hi = np.searchsorted(sk, event_traj * 1e7 + event_t + after_s, side="right")
    diff = np.zeros(t.size + 1, dtype=np.int64)
    np.add.at(diff, lo, 1)
    np.add.at(diff, hi, -1)
    out[order] = np.cumsum(diff[:-1]) > 0
    return out


def tracking_mask(log: pd.DataFrame, params: TrackingParams = TrackingParams()) -> np.ndarray:
    """Whether each log row counts as tracking (see the module docstring)."""
    t = log["t_s"].to_numpy(np.float64)
    traj = log["trajectory"].to_numpy(np.int64) if "trajectory" in log else np.zeros(t.size, np.int64)
    ev = log["event"].to_numpy()
    fault = np.isin(ev, FAULT_CODES)
    restart = np.isin(ev, RESTART_CODES)
    mask = ev == 0
    mask &= ~_near(t, traj, t[fault], traj[fault], params.pre_fault_s, 0.0)
    mask &= ~_near(t, traj, t[restart], traj[restart], 0.0, params.settle_s)
    return mask


def tracking_rms(log: pd.DataFrame, params: TrackingParams = TrackingParams()) -> dict[str, float]:
    """Force and angle tracking RMS of one session's log.

    Parameters
    ----------
    log
        The ingested log (``results/…/log.parquet``): ``t_s``, ``trajectory``, ``event``, the
        measured ``fs_*_N``, desired ``fd_*_N`` and the pose angles ``th*_deg``.
    params
        Windows left out around faults and restarts.

    Returns
    -------
    dict
        ``force_rms_{fx,fy,fz}_N``, ``force_rms_overall_N`` (RMS over the three axes),
        ``angle_rms_{thx,thy,thz}_deg``, ``n_ticks`` (tracking ticks) and ``n_excluded``.
    """
    missing = [c for c in ("t_s", "event", *(f"fs_{a}_N" for a in AXES), *(f"fd_{a}_N" for a in AXES),
                           *(f"th{a}_deg" for a in AXES)) if c not in log]
    if missing:
        raise ValueError(f"log lacks column(s) {missing}")
    mask = tracking_mask(log, params)
    n = int(mask.sum())
    if n == 0:
        raise ValueError("no tracking ticks in the log (every tick is an event or near one)")
    out: dict[str, float] = {}
    sq = []
    for a in AXES:
        err = log[f"fs_{a}_N"].to_numpy(np.float64)[mask] - log[f"fd_{a}_N"].to_numpy(np.float64)[mask]
        ms = float(np.mean(err * err))
        sq.append(ms)
        out[f"force_rms_f{a}_N"] = float(np.sqrt(ms))
    out["force_rms_overall_N"] = float(np.sqrt(np.mean(sq)))
    for a in AXES:
        th = log[f"th{a}_deg"].to_numpy(np.float64)[mask]
        out[f"angle_rms_th{a}_deg"] = float(np.sqrt(np.mean(th * th)))
    out["n_ticks"] = n
    out["n_excluded"] = int(mask.size - n)
    return out
