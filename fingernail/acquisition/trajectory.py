"""Ramp-and-hold trajectories through the targets of a region, with captures and faults.

One *trajectory* visits the points of one region in their fixed order (§4.3.3). Between
targets the desired force ramps linearly (ramp-and-hold, §2.4.4 — the subjects never see
steps) and then holds. The rig captures one image per target once

1. the measured force, smoothed over ``settle_filter_s`` (a first-order average that
   ignores tremor ripple, as the camera's exposure does), has been within tolerance of the
   target (all axes within ``max(settle_abs_N, settle_rel · |step|)``; 0.05 N is §2.4.1's
   steady-state goal) for ``force_window_s``, and
2. the coloration has had ``coloration_wait_s`` more at that force (the hemodynamics lag
   the force by 0.1–0.4 s, §2.4.1; the rig waits about one slow time constant), and
3. the measured force is encodable in the image (±6 N, :mod:`fingernail.io.codec`).

Targets are capped at ``6 N − target_margin_N`` per component (the 6 N level is commanded
as 5.90 N by default) so that a settled measured force always encodes, and the normal force
never goes below ``contact_preload_N`` (0.1 N: the 0 N level, the lead-in before the first
target and the end of a trajectory keep the plate lightly touching — with no contact the
PIVF loop has no force feedback and the flotor drifts away). Both are recorded in
``session.json`` and the commanded/measured values are logged — nothing is clipped
silently. A target that does not settle within ``target_timeout_s`` is captured anyway
(if encodable) and flagged ``settled = False`` in the truth table.

Faults (§2.4.1, §2.5.1): the flotor leaving the workspace (a slip if the pad slipped just
before) or sensor saturation. The rig then re-levitates the flotor and restarts the
controller (``reset_s`` of simulated time, §A.1.1: 30 s – 2 min), and resumes the trajectory
by ramping from zero to the target where it failed; captures already made are kept, the
failed target is captured once when it succeeds. After ``max_retries`` faults on one
target it is skipped and that is recorded.

All lanes of a :class:`~fingernail.acquisition.rig.SimRig` run at once; the per-tick work
(rig tick, log row, capture logic) runs compiled (:func:`.kernels.run_ticks`) and Python only
draws the random numbers (subjects, sensor noise, resets) and handles the rare per-lane events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fingernail.acquisition import kernels
from fingernail.acquisition.rig import DT_S, SimRig
from fingernail.io import EVENT_CODES
from fingernail.io.codec import FORCE_SPAN_N


@dataclass(frozen=True)
class TrajectoryParams:
    """Timing of ramp-and-hold trajectories and fault recovery (seconds, newtons)."""

    ramp_s: float = 0.1
    max_ramp_N_per_s: float = 10.0
    lead_in_s: float = 0.2
    settle_abs_N: float = 0.05
    settle_rel: float = 0.02
    force_window_s: float = 0.05
    settle_filter_s: float = 0.025
    coloration_wait_s: float = 0.3
    target_timeout_s: float = 3.0
    end_hold_s: float = 0.2
    target_margin_N: float = 0.1
    contact_preload_N: float = 0.1
    reset_s: tuple[float, float] = (30.0, 120.0)
    max_retries: int = 3
    slip_memory_s: float = 0.3

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def cap_targets(targets: np.ndarray, margin_N: float, preload_N: float = 0.0) -> np.ndarray:
    """Commanded targets: each component within ±(6 N − margin) so a settled measurement
    stays encodable, and at least ``preload_N`` of normal force (Fz ≤ −preload) so the plate
    stays in contact (at 0 N the force loop has no feedback and the flotor drifts off)."""
    lim = FORCE_SPAN_N - margin_N
    out = np.clip(targets, -lim, lim)
    out[:, 2] = np.minimum(out[:, 2], -preload_N)
    return out


@dataclass
class Capture:
    """One image taken during a trajectory (lane-local numbering)."""

    row: int                  # row of the lane's log
    target: int               # index into the lane's targets
    t_s: float                # lane-local log time
    measured_N: np.ndarray    # sensor force at capture, data frame (encoded in the image)
    exact_N: np.ndarray       # true contact force at capture, data frame
    settled: bool
    finger_m: np.ndarray = field(default_factory=lambda: np.zeros(3))  # finger displacement, data frame


@dataclass
class LaneResult:
    """Everything one trajectory produced."""

    log: dict[str, np.ndarray]          # LOG_COLUMNS except "capture" (filled by the session)
    exact_force: np.ndarray             # (n_rows, 3) true contact force per log row
    captures: list[Capture] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return float(self.log["t_s"][-1]) + DT_S if len(self.log["t_s"]) else 0.0


_NCOL = 28  # t, pose 6, cmd 6, meas 6, fd 3, event, active, exact 3, pad


def run_trajectories(rig: SimRig, targets: list[np.ndarray], params: TrajectoryParams,
                     rng: np.random.Generator, forced_faults: dict[int, set[int]] | None = None,
                     max_ticks: int = 10_000_000, progress=None) -> list[LaneResult]:
    """Run one trajectory per lane of ``rig`` through ``targets[b]`` (data frame, N).

    Parameters
    ----------
    rig
        A rig with ``len(targets)`` lanes.
    targets
        Per lane, the ``(n_b, 3)`` target forces in visiting order (capped here).
    params
        Timing and recovery parameters.
    rng
        Draws the reset durations.
    forced_faults
        ``{lane: {target index, …}}``: knock the flotor out of the workspace (an injected
        1.5 m/s kick along the plate) when that target is about to be captured, once each.
    max_ticks
        Safety limit.
    progress
        Optional callable ``progress(n_captured_total)`` called when images are taken.

    Returns
    -------
    list of LaneResult
    """
    B = rig.B
    if len(targets) != B:
        raise ValueError(f"{len(targets)} target lists for {B} lanes")
    tg = [cap_targets(np.asarray(t, float).reshape(-1, 3), params.target_margin_N, params.contact_preload_N)
          for t in targets]
    rest = np.array([0.0, 0.0, -params.contact_preload_N])
    rig.reset(preload_N=params.contact_preload_N)     # the finger rests on the levitated plate
    n_t = np.array([len(t) for t in tg])
    forced = {b: set(s) for b, s in (forced_faults or {}).items()}
    p = params
    idx = np.zeros(B, int)
    f_from = np.repeat(rest[:, None], B, 1)
    f_to = np.array([t[0] if len(t) else rest for t in tg]).T.copy()
    # per-lane timing state, advanced in place by the compiled loop: the clocks (time in the
    # ramp, on the current target, lane time), then ramp time, tolerance, settled time, last slip
    traj = np.zeros((7, B))
    phase, since_start, t_local, ramp_T, tol, settled_for, last_slip = traj
    phase[:] = -p.lead_in_s
    ramp_T[:] = np.maximum(p.ramp_s, np.abs(f_to).max(0) / p.max_ramp_N_per_s)
    tol[:] = np.maximum(p.settle_abs_N, p.settle_rel * np.abs(f_to).max(0))
    last_slip[:] = -np.inf
    ending = n_t == 0                  # ramping down after the last target
    active = np.ones(B, bool)
    pending = np.zeros(B, np.int64)    # 2: next row is "reset", 1: next row is "resume"
    retries = np.zeros(B, int)
    results = [LaneResult({}, np.zeros((0, 3))) for _ in range(B)]
    rows: list[list[np.ndarray]] = [[] for _ in range(B)]
    CH = 1000
    buf = np.zeros((CH, _NCOL, B))
    k = 0
    need = p.force_window_s + p.coloration_wait_s
    alpha = DT_S / max(p.settle_filter_s, DT_S)
    smooth = np.repeat(rest[:, None], B, 1)
    total_captures = 0
    ev_reset, ev_resume = EVENT_CODES["reset"], EVENT_CODES["resume"]
    lim = FORCE_SPAN_N

    def flush(nk: int) -> None:
        for b in range(B):
            a = buf[:nk, 22, b] > 0
            if a.any():
                rows[b].append(buf[:nk, :, b][a].copy())

    # the per-tick work runs compiled (kernels.run_ticks); Python draws the random numbers
    # (subjects, sensor noise, resets) and handles the events
    flags = np.zeros((3, B), bool)
    meas = np.zeros((3, B))
    meas6, fd_rig = np.zeros((6, B)), np.zeros((3, B))
    tp = np.array([alpha, need, p.target_timeout_s, lim, p.end_hold_s, DT_S, ev_reset, ev_resume], float)
    R = np.ascontiguousarray(rig.R_ff, float)
    cnt = rig._cnt
    cnt[2] = 0
    every = rig.subjects.every
    resume = False
    ticks = 0
    while True:
        if rig._noise_pos >= 1000:
            rig._refill_noise()
        status, n = kernels.run_ticks(*rig._kernel_args(), rig._noise, meas6, rig._out, rig._sat, fd_rig,
                                      rig._zero3, R, cnt, rig._clock, every, resume, buf, traj, tp,
                                      f_from, f_to, smooth, active, ending, pending, flags, meas,
                                      max_ticks - ticks)
        ticks += n
        resume = status == kernels.SUBJECT
        if resume:
            rig._subject_update()
            continue
        if status == kernels.DONE:
            break
        k = int(cnt[2])
        if status == kernels.EVENT:
            ready, done_end, fault = flags
            row = buf[k]
            for b in np.flatnonzero(ready & ~fault):
                j = int(idx[b])
                if j in forced.get(b, ()):  # injected knock: the capture does not happen
                    forced[b].discard(j)
                    rig.Z[6:9, b] = 1.5 * rig.t0[0]
                    settled_for[b] = 0.0
                    continue
                results[b].captures.append(Capture(_row_index(rows[b], k, b, buf),
                                                   j, float(t_local[b]), meas[:, b].copy(),
                                                   row[24:27, b].copy(), bool(settled_for[b] >= need),
                                                   rig.finger_displacement(b)))
                total_captures += 1
                retries[b] = 0
                _advance(b, tg, idx, f_from, f_to, ramp_T, phase, tol, settled_for, since_start, ending, p)
            for b in np.flatnonzero(fault):
                kind = ("sensor_saturation" if rig._sat[b] else
                        "slip" if t_local[b] - last_slip[b] <= p.slip_memory_s else "workspace")
                row[23, b] = EVENT_CODES["fault_" + kind]
                results[b].faults.append({"kind": kind, "t_s": round(float(t_local[b]), 3),
                                          "target": int(idx[b]), "simulated": True})
                rig.reset(np.arange(B) == b, preload_N=p.contact_preload_N)
                reset_s = float(rng.uniform(*p.reset_s))
                t_local[b] += reset_s
                pending[b] = 2
                retries[b] += 1
                last_slip[b] = -np.inf
                if not ending[b] and retries[b] > p.max_retries:
                    results[b].skipped.append(int(idx[b]))
                    results[b].faults.append({"kind": "target_skipped", "t_s": round(float(t_local[b]), 3),
                                              "target": int(idx[b]), "simulated": True})
                    retries[b] = 0
                    _advance(b, tg, idx, f_from, f_to, ramp_T, phase, tol, settled_for, since_start, ending, p)
                # resume: ramp from the preload (the flotor was just re-levitated) to the target
                f_from[:, b] = rest
                ramp_T[b] = max(p.ramp_s, np.abs(f_to[:, b]).max() / p.max_ramp_N_per_s)
                phase[b] = -p.lead_in_s
                settled_for[b] = 0.0
                since_start[b] = 0.0
            for b in np.flatnonzero(done_end & ~fault):
                active[b] = False
            if progress is not None and ready.any():
                progress(total_captures)
            traj[0:3] += DT_S
            k += 1
            cnt[2] = k
        if k == CH:
            flush(k)
            k = 0
            cnt[2] = 0
        if ticks >= max_ticks:
            raise RuntimeError(f"trajectories did not finish within {max_ticks} ticks")
    rig.sensor.last = meas6.copy()
    flush(k)
    for b in range(B):
        data = np.concatenate(rows[b]) if rows[b] else np.zeros((0, _NCOL))
        results[b].log = _log_columns(data)
        results[b].exact_force = data[:, 24:27]
    return results


def _row_index(chunks: list[np.ndarray], k: int, b: int, buf: np.ndarray) -> int:
    """Row index (in the lane's final log) of tick ``k`` of the current chunk."""
    done = sum(len(c) for c in chunks)
    return done + int(np.count_nonzero(buf[:k, 22, b] > 0))


def _advance(b, tg, idx, f_from, f_to, ramp_T, phase, tol, settled_for, since_start, ending, p) -> None:
    """Move lane ``b`` on to its next target (or to the final ramp down to zero)."""
    idx[b] += 1
    f_from[:, b] = f_to[:, b]
    if idx[b] < len(tg[b]):
        f_to[:, b] = tg[b][idx[b]]
    else:
        f_to[:, b] = (0.0, 0.0, -p.contact_preload_N)
        ending[b] = True
    step = np.abs(f_to[:, b] - f_from[:, b]).max()
    ramp_T[b] = max(p.ramp_s, step / p.max_ramp_N_per_s)
    tol[b] = max(p.settle_abs_N, p.settle_rel * step)
    phase[b] = 0.0
    settled_for[b] = 0.0
    since_start[b] = 0.0


def _log_columns(data: np.ndarray) -> dict[str, np.ndarray]:
    """Rows of the recording buffer → the data contract's log columns (units of the names)."""
    out = {"t_s": data[:, 0]}
    for i, c in enumerate(("x_mm", "y_mm", "z_mm")):
        out[c] = data[:, 1 + i] * 1e3
    for i, c in enumerate(("thx_deg", "thy_deg", "thz_deg")):
        out[c] = np.rad2deg(data[:, 4 + i])
    for i, c in enumerate(("fm_x_N", "fm_y_N", "fm_z_N", "tm_x_Nm", "tm_y_Nm", "tm_z_Nm")):
        out[c] = data[:, 7 + i]
    for i, c in enumerate(("fs_x_N", "fs_y_N", "fs_z_N", "ts_x_Nmm", "ts_y_Nmm", "ts_z_Nmm")):
        out[c] = data[:, 13 + i]
    for i, c in enumerate(("fd_x_N", "fd_y_N", "fd_z_N")):
        out[c] = data[:, 19 + i]
    out["event"] = data[:, 23].astype(np.int64)
    return out
