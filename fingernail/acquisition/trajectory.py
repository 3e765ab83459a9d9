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

The runner drives any :class:`~fingernail.acquisition.devices.ForceRig`, all its lanes at once
(the simulated rig runs a session's 27 trajectories side by side; a real rig has one lane).
It hands the rig blocks of the reference and does the logging and capture logic on what the
rig reports, compiled (:func:`_record`); Python handles the rare per-lane events.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numba import njit

from fingernail.acquisition.devices import FaultInjection, ForceRig, TickBlock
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
    exact_force: np.ndarray | None      # (n_rows, 3) true contact force per log row (simulated rigs)
    captures: list[Capture] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    dt_s: float = 1e-3                  # the rig's tick

    @property
    def duration_s(self) -> float:
        return float(self.log["t_s"][-1]) + self.dt_s if len(self.log["t_s"]) else 0.0


class TrajectoryObserver(Protocol):
    """Follows the trajectories as they run (the subject's display,
    :class:`fingernail.display.feed.SessionDisplay`)."""

    def ticks(self, t_s: np.ndarray, pose: np.ndarray, force: np.ndarray, desired: np.ndarray,
              target: np.ndarray, captured: np.ndarray) -> None:
        """After every block: each lane's log time ``(B,)``, pose ``(6, B)``, measured and desired
        force ``(3, B)`` on its last tick, its current target index ``(B,)`` and the images it
        has taken ``(B,)``."""

    def capture(self, lane: int) -> None:
        """``lane`` took an image."""

    def fault(self, lane: int, kind: str, reset_s: float) -> None:
        """``lane`` faulted (``kind`` as logged) and its rig resets for ``reset_s`` (it may wait that long)."""


_NCOL = 28  # t, pose 6, cmd 6, meas 6, fd 3, active, event, exact 3, pad
CHUNK_ROWS = 1000  # log rows buffered per lane before they are moved to the lanes' lists


@dataclass(frozen=True)
class _Lanes:
    """Every lane's state during a run. Frozen: the fields stay the same arrays, which the
    runner and the compiled bookkeeping (:func:`_horizon`, :func:`_record`) change in place."""

    targets: list[np.ndarray]     # per lane, the capped (n_b, 3) targets
    forced: dict[int, set[int]]   # per lane, the target indices still to be knocked
    rest: np.ndarray              # (3,) the preload the plate rests at between targets and after a reset
    idx: np.ndarray               # (B,) current target
    f_from: np.ndarray            # (3, B) start of the current ramp
    f_to: np.ndarray              # (3, B) the current target (end of the ramp)
    # (7, B): the clocks (time in the ramp, on the current target, lane time), then ramp
    # time, tolerance, settled time, last slip; rows 0–2 advance together
    traj: np.ndarray
    ending: np.ndarray            # (B,) ramping down after the last target
    active: np.ndarray            # (B,)
    pending: np.ndarray           # (B,) int64, 2: next row is "reset", 1: next row is "resume"
    retries: np.ndarray           # (B,) faults on the current target
    smooth: np.ndarray            # (3, B) settle filter of the measured force
    flags: np.ndarray             # (3, B) bool: ready, done_end, fault of the last tick
    meas: np.ndarray              # (3, B) measured force of the last tick
    results: list[LaneResult]

    phase = property(lambda self: self.traj[0])
    since_start = property(lambda self: self.traj[1])
    t_local = property(lambda self: self.traj[2])
    ramp_T = property(lambda self: self.traj[3])
    tol = property(lambda self: self.traj[4])
    settled_for = property(lambda self: self.traj[5])
    last_slip = property(lambda self: self.traj[6])


@dataclass(frozen=True)
class _Log:
    """The recording buffer of the current chunk and every lane's finished chunks."""

    buf: np.ndarray                  # (CHUNK_ROWS, _NCOL, B)
    chunks: list[list[np.ndarray]]   # per lane, the rows moved out of ``buf`` so far

    def flush(self, nk: int) -> None:
        """Move the active lanes' rows among the first ``nk`` of ``buf`` to their chunks."""
        for b in range(self.buf.shape[2]):
            a = self.buf[:nk, 22, b] > 0
            if a.any():
                self.chunks[b].append(self.buf[:nk, :, b][a].copy())


def _settle_need_s(p: TrajectoryParams) -> float:
    """Seconds a lane must have been settled before it captures: the force window plus the
    wait for the coloration."""
    return p.force_window_s + p.coloration_wait_s


def _start_lanes(rig: ForceRig, targets: list[np.ndarray], p: TrajectoryParams,
                 forced_faults: dict[int, set[int]] | None) -> _Lanes:
    """Check the arguments, cap the targets, rest the finger on the plate and set every
    lane to ramp from the preload to its first target after the lead-in.

    Parameters
    ----------
    rig, targets, forced_faults
        As :func:`run_trajectories`.
    p
        Timing and recovery parameters.

    Returns
    -------
    _Lanes

    Raises
    ------
    ValueError
        Not one target list per lane, or forced faults for a rig that cannot inject them.
    """
    B = rig.n_lanes
    if len(targets) != B:
        raise ValueError(f"{len(targets)} target lists for {B} lanes")
    if forced_faults and not isinstance(rig, FaultInjection):
        raise ValueError(f"forced faults need a rig that can inject them; {type(rig).__name__} cannot")
    tg = [cap_targets(np.asarray(t, float).reshape(-1, 3), p.target_margin_N, p.contact_preload_N)
          for t in targets]
    rest = np.array([0.0, 0.0, -p.contact_preload_N])
    rig.place_finger(np.ones(B, bool), p.contact_preload_N)  # the finger rests on the levitated plate
    n_t = np.array([len(t) for t in tg])
    f_to = np.array([t[0] if len(t) else rest for t in tg]).T.copy()
    lanes = _Lanes(targets=tg, forced={b: set(s) for b, s in (forced_faults or {}).items()}, rest=rest,
                   idx=np.zeros(B, int), f_from=np.repeat(rest[:, None], B, 1), f_to=f_to,
                   traj=np.zeros((7, B)), ending=n_t == 0, active=np.ones(B, bool),
                   pending=np.zeros(B, np.int64), retries=np.zeros(B, int),
                   smooth=np.repeat(rest[:, None], B, 1), flags=np.zeros((3, B), bool), meas=np.zeros((3, B)),
                   results=[LaneResult({}, None, dt_s=rig.dt_s) for _ in range(B)])
    lanes.phase[:] = -p.lead_in_s
    lanes.ramp_T[:] = np.maximum(p.ramp_s, np.abs(f_to).max(0) / p.max_ramp_N_per_s)
    lanes.tol[:] = np.maximum(p.settle_abs_N, p.settle_rel * np.abs(f_to).max(0))
    lanes.last_slip[:] = -np.inf
    return lanes


def _timing(p: TrajectoryParams, dt: float) -> np.ndarray:
    """The constants the compiled bookkeeping takes, as one float array: settle filter
    weight, settle need, timeout, encodable span, end hold, tick, event codes reset/resume."""
    alpha = dt / max(p.settle_filter_s, dt)
    return np.array([alpha, _settle_need_s(p), p.target_timeout_s, FORCE_SPAN_N, p.end_hold_s, dt,
                     EVENT_CODES["reset"], EVENT_CODES["resume"]], float)


def _run_block(rig: ForceRig, lanes: _Lanes, tp: np.ndarray, buf: np.ndarray, k: int,
               limit: int) -> tuple[TickBlock, bool]:
    """Hand the rig the reference up to the next possible event and record what it reports.

    Parameters
    ----------
    rig
        The rig.
    lanes
        The lanes' state, advanced in place.
    tp
        :func:`_timing`.
    buf
        The recording buffer; the block's rows go to ``k …``.
    k
        First free row of ``buf``.
    limit
        Most ticks the block may have (room in ``buf``, the tick limit).

    Returns
    -------
    block, event
        What the rig reported, and whether its last tick has an event (capture, end, fault)
        for the caller to handle.
    """
    B = rig.n_lanes
    n = _horizon(lanes.traj, tp, lanes.active, lanes.ending, limit)
    desired = np.empty((n, 3, B))
    _reference(desired, lanes.phase, lanes.ramp_T, lanes.f_from, lanes.f_to, rig.dt_s)
    block = rig.run(desired, lanes.active)
    m = block.n_ticks
    # a real rig knows neither the exact force nor slips: zeros keep the compiled recorder's types
    event = _record(block.pose, block.command, block.wrench,
                    block.contact_force if block.contact_force is not None else np.zeros((m, 3, B)),
                    block.slipping if block.slipping is not None else np.zeros((m, B), bool),
                    desired, m, buf, k, lanes.traj, tp, lanes.smooth, lanes.f_to, lanes.active, lanes.ending,
                    lanes.pending, lanes.flags, lanes.meas, block.out_of_workspace, block.saturated)
    return block, event


def _take_captures(rig: ForceRig, lanes: _Lanes, block: TickBlock, log: _Log, k: int, p: TrajectoryParams,
                   on_capture: Callable[[int, Capture], None] | None,
                   observer: TrajectoryObserver | None = None) -> int:
    """Capture on every lane that is ready on the block's last tick and did not fault; an
    injected knock takes the place of its capture.

    Parameters
    ----------
    rig
        The rig (knocked for injected faults).
    lanes
        The lanes' state, advanced in place (captured lanes move on to their next target).
    block
        The block just recorded.
    log
        The recording buffer; the block's last tick is row ``k − 1``.
    k
        Rows of the current chunk used.
    p
        Timing parameters (a capture settled for less than :func:`_settle_need_s` is
        flagged unsettled, a timed-out target).
    on_capture, observer
        As :func:`run_trajectories`.

    Returns
    -------
    int
        Images taken.
    """
    ready, _, fault = lanes.flags
    row = log.buf[k - 1]
    need = _settle_need_s(p)
    taken = 0
    for b in np.flatnonzero(ready & ~fault):
        j = int(lanes.idx[b])
        if j in lanes.forced.get(b, ()):  # injected knock: the capture does not happen
            lanes.forced[b].discard(j)
            rig.knock(int(b))
            lanes.settled_for[b] = 0.0
            continue
        moved = block.finger_displacement[:, b].copy() if block.finger_displacement is not None else np.zeros(3)
        cap = Capture(_row_index(log.chunks[b], k - 1, b, log.buf), j, float(lanes.t_local[b]), lanes.meas[:, b].copy(),
                      row[24:27, b].copy(), bool(lanes.settled_for[b] >= need), moved)
        lanes.results[b].captures.append(cap)
        if on_capture is not None:
            on_capture(int(b), cap)
        if observer is not None:
            observer.capture(int(b))
        taken += 1
        lanes.retries[b] = 0
        _advance(lanes, b, p)
    return taken


def _recover_faults(rig: ForceRig, lanes: _Lanes, saturated: np.ndarray, row: np.ndarray, p: TrajectoryParams,
                    rng: np.random.Generator, simulated: bool, observer: TrajectoryObserver | None = None) -> None:
    """Log and recover every lane that faulted on the block's last tick: re-levitate and
    restart (a drawn reset time), skip the target after too many faults, then ramp from the
    preload to the target again.

    Parameters
    ----------
    rig
        The rig (the faulted lanes' fingers are placed again).
    lanes
        The lanes' state, advanced in place.
    saturated
        ``(B,)`` the sensor saturated on the last tick (that fault's kind).
    row
        ``(_NCOL, B)`` the last tick's log row (its event code is set here).
    p
        Timing and recovery parameters.
    rng
        Draws one reset duration per faulted lane, in lane order.
    simulated
        Whether the rig reported exact forces (recorded with each fault).
    observer
        Told of each fault and its reset (as :func:`run_trajectories`).
    """
    fault = lanes.flags[2]
    for b in np.flatnonzero(fault):
        kind = ("sensor_saturation" if saturated[b] else
                "slip" if lanes.t_local[b] - lanes.last_slip[b] <= p.slip_memory_s else "workspace")
        row[23, b] = EVENT_CODES["fault_" + kind]
        lanes.results[b].faults.append({"kind": kind, "t_s": round(float(lanes.t_local[b]), 3),
                                        "target": int(lanes.idx[b]), "simulated": simulated})
        rig.place_finger(np.arange(rig.n_lanes) == b, p.contact_preload_N)
        reset_s = float(rng.uniform(*p.reset_s))
        if observer is not None:
            observer.fault(int(b), kind, reset_s)
        lanes.t_local[b] += reset_s
        lanes.pending[b] = 2
        lanes.retries[b] += 1
        lanes.last_slip[b] = -np.inf
        if not lanes.ending[b] and lanes.retries[b] > p.max_retries:
            lanes.results[b].skipped.append(int(lanes.idx[b]))
            lanes.results[b].faults.append({"kind": "target_skipped", "t_s": round(float(lanes.t_local[b]), 3),
                                            "target": int(lanes.idx[b]), "simulated": simulated})
            lanes.retries[b] = 0
            _advance(lanes, b, p)
        # resume: ramp from the preload (the flotor was just re-levitated) to the target
        lanes.f_from[:, b] = lanes.rest
        lanes.ramp_T[b] = max(p.ramp_s, np.abs(lanes.f_to[:, b]).max() / p.max_ramp_N_per_s)
        lanes.phase[b] = -p.lead_in_s
        lanes.settled_for[b] = 0.0
        lanes.since_start[b] = 0.0


def _lane_results(lanes: _Lanes, log: _Log, exact_known: bool) -> list[LaneResult]:
    """Every lane's result with its log columns (and exact forces, when the rig knew them).

    Parameters
    ----------
    lanes
        The finished lanes.
    log
        The recording buffer, flushed.
    exact_known
        Whether every block reported the exact contact force.

    Returns
    -------
    list of LaneResult
    """
    for b, result in enumerate(lanes.results):
        data = np.concatenate(log.chunks[b]) if log.chunks[b] else np.zeros((0, _NCOL))
        result.log = _log_columns(data)
        result.exact_force = data[:, 24:27] if exact_known else None
    return lanes.results


def run_trajectories(rig: ForceRig, targets: list[np.ndarray], params: TrajectoryParams,
                     rng: np.random.Generator, forced_faults: dict[int, set[int]] | None = None,
                     max_ticks: int = 10_000_000, progress: Callable[[int], None] | None = None,
                     on_capture: Callable[[int, Capture], None] | None = None,
                     observer: TrajectoryObserver | None = None,
                     max_block_ticks: int | None = None) -> list[LaneResult]:
    """Run one trajectory per lane of ``rig`` through ``targets[b]`` (data frame, N).

    The rig is driven only through :class:`~fingernail.acquisition.devices.ForceRig`: the
    runner hands it blocks of the ramp-and-hold reference, each as long as no lane can
    capture, time out or finish before its last tick (a fault ends a block early), and
    does the logging and capture logic on what the rig reports.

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
        ``{lane: {target index, …}}``: knock the flotor out of the workspace when that
        target is about to be captured, once each (the rig must implement
        :class:`~fingernail.acquisition.devices.FaultInjection`).
    max_ticks
        Safety limit.
    progress
        Optional callable ``progress(n_captured_total)`` called when images are taken.
    on_capture
        Optional callable ``on_capture(lane, capture)`` called at the tick of each capture
        (a live camera takes the image then).
    observer
        Told of every block's last tick, every capture and fault (the subject's display).
    max_block_ticks
        Longest block handed to the rig (a display needs the pose often); blocks only end
        earlier, so the trajectories are the same whatever this is.

    Returns
    -------
    list of LaneResult
    """
    lanes = _start_lanes(rig, targets, params, forced_faults)
    tp = _timing(params, rig.dt_s)
    log = _Log(np.zeros((CHUNK_ROWS, _NCOL, rig.n_lanes)), [[] for _ in range(rig.n_lanes)])
    k = ticks = total_captures = 0   # rows of the current chunk, ticks run, images taken
    exact_known = True
    while lanes.active.any():
        if ticks >= max_ticks:
            raise RuntimeError(f"trajectories did not finish within {max_ticks} ticks")
        limit = min(CHUNK_ROWS - k, max_ticks - ticks, max_block_ticks or CHUNK_ROWS)
        block, event = _run_block(rig, lanes, tp, log.buf, k, limit)
        exact_known = exact_known and block.contact_force is not None
        ticks += block.n_ticks
        k += block.n_ticks
        if observer is not None:
            row = log.buf[k - 1]
            observer.ticks(row[0], row[1:7], row[13:16], row[19:22], lanes.idx,
                           np.array([len(r.captures) for r in lanes.results]))
        if event:
            ready, done_end, fault = lanes.flags
            total_captures += _take_captures(rig, lanes, block, log, k, params, on_capture, observer)
            _recover_faults(rig, lanes, block.saturated[-1], log.buf[k - 1], params, rng, exact_known, observer)
            lanes.active[done_end & ~fault] = False
            if progress is not None and ready.any():
                progress(total_captures)
            # the compiled recorder stops before advancing the clocks of an event's tick
            lanes.traj[0:3] += rig.dt_s
        if k == CHUNK_ROWS:
            log.flush(k)
            k = 0
    log.flush(k)
    return _lane_results(lanes, log, exact_known)


@njit(cache=True)
def _horizon(traj, tp, active, ending, limit):
    """Ticks the next block may run: up to and including the first tick on which some active
    lane could capture (settled for long enough, or timed out) or finish its ramp-down; at
    least 1, at most ``limit``. Lanes only ever reach these later, never earlier, so events
    fall on a block's last tick (or a fault ends the block there)."""
    phase, since, ramp_T, settled = traj[0], traj[1], traj[3], traj[5]
    need, timeout, end_hold, dt = tp[1], tp[2], tp[4], tp[5]
    h = limit
    for b in range(phase.shape[0]):
        if not active[b]:
            continue
        if ending[b]:
            first = (ramp_T[b] + end_hold - phase[b]) / dt
        else:
            # settled time after tick i is at most settled + (i + 1) dt; the timeout counts from tick 0
            first = min((need - settled[b]) / dt - 1.0, (timeout - since[b]) / dt)
        # 1e-6 tick of slack for the rounding of the clocks' running sums
        h = min(h, max(int(np.ceil(first - 1e-6)), 0) + 1)
    return max(h, 1)


@njit(cache=True)
def _reference(desired, phase, ramp_T, f_from, f_to, dt):
    """The ramp-and-hold reference of each tick of a block (§2.4.4): from ``f_from`` to ``f_to``
    over ``ramp_T``, then held; ``phase`` (time into the ramp) advances by ``dt`` per tick."""
    for b in range(phase.shape[0]):
        ph = phase[b]
        for i in range(desired.shape[0]):
            frac = min(max(ph / ramp_T[b], 0.0), 1.0)
            for j in range(3):
                desired[i, j, b] = f_from[j, b] + (f_to[j, b] - f_from[j, b]) * frac
            ph += dt


@njit(cache=True)
def _record(pose, cmd, wrench, force, slip, desired, n, buf, k, traj, tp, smooth, f_to, active, ending, pending,
            flags, meas, out_ws, sat):
    """Log rows ``k … k+n−1`` of ``buf`` and the capture logic for the ``n`` ticks a rig ran.

    Per tick and lane: the row (lane time, pose, command, measured wrench, desired force,
    active flag, event code, exact force), the slip memory, the settle filter (a first-order
    average of the measured force over ``settle_filter_s``), and the flags ``ready`` /
    ``done_end`` / ``fault`` (rows of ``flags``); ``meas`` keeps the measured force. The
    clocks advance after every tick without an event. Returns whether the last tick has an
    event (the caller handles it, then advances the clocks); an event earlier in the block
    is a bug of :func:`_horizon` and raises.
    """
    alpha, need, timeout, enc_lim, end_hold, dt, ev_reset, ev_resume = (tp[0], tp[1], tp[2], tp[3], tp[4], tp[5],
                                                                        tp[6], tp[7])
    phase, since, tloc, ramp_T, tol, settled, last_slip = (traj[0], traj[1], traj[2], traj[3], traj[4], traj[5],
                                                           traj[6])
    B = phase.shape[0]
    for i in range(n):
        row = buf[k + i]
        event = False
        for b in range(B):
            row[0, b] = tloc[b]
            for j in range(6):
                row[1 + j, b] = pose[i, j, b]
                row[7 + j, b] = cmd[i, j, b]
                row[13 + j, b] = wrench[i, j, b]
            for j in range(3):
                meas[j, b] = wrench[i, j, b]
                row[19 + j, b] = desired[i, j, b]
                row[24 + j, b] = force[i, j, b]
            row[22, b] = 1.0 if active[b] else 0.0
            code = 0.0
            if pending[b] == 2:
                code = ev_reset
            elif pending[b] == 1:
                code = ev_resume
            row[23, b] = code
            if pending[b] > 0:
                pending[b] -= 1
            if slip[i, b]:
                last_slip[b] = tloc[b]
            err = 0.0
            amax = 0.0
            for j in range(3):
                smooth[j, b] += alpha * (meas[j, b] - smooth[j, b])
                err = max(err, abs(smooth[j, b] - f_to[j, b]))
                amax = max(amax, abs(meas[j, b]))
            within = phase[b] >= ramp_T[b] and err <= tol[b]
            settled[b] = (settled[b] + dt) if within else 0.0
            live = active[b] and not ending[b]
            ready = live and (settled[b] >= need or since[b] >= timeout) and amax <= enc_lim
            done_end = active[b] and ending[b] and phase[b] >= ramp_T[b] + end_hold
            fault = active[b] and (out_ws[i, b] or sat[i, b])
            flags[0, b] = ready
            flags[1, b] = done_end
            flags[2, b] = fault
            event = event or ready or done_end or fault
        if event:
            if i != n - 1:
                raise RuntimeError("a trajectory event fell inside a block (the horizon is wrong)")
            return True
        for b in range(B):
            phase[b] += dt
            since[b] += dt
            tloc[b] += dt
    return False


def _row_index(chunks: list[np.ndarray], k: int, b: int, buf: np.ndarray) -> int:
    """Row index (in the lane's final log) of tick ``k`` of the current chunk."""
    done = sum(len(c) for c in chunks)
    return done + int(np.count_nonzero(buf[:k, 22, b] > 0))


def _advance(lanes: _Lanes, b: int, p: TrajectoryParams) -> None:
    """Move lane ``b`` on to its next target (or to the final ramp down to the preload).

    Parameters
    ----------
    lanes
        The lanes' state, changed in place.
    b
        The lane.
    p
        Ramp rate and settle tolerance.
    """
    lanes.idx[b] += 1
    lanes.f_from[:, b] = lanes.f_to[:, b]
    if lanes.idx[b] < len(lanes.targets[b]):
        lanes.f_to[:, b] = lanes.targets[b][lanes.idx[b]]
    else:
        lanes.f_to[:, b] = (0.0, 0.0, -p.contact_preload_N)
        lanes.ending[b] = True
    step = np.abs(lanes.f_to[:, b] - lanes.f_from[:, b]).max()
    lanes.ramp_T[b] = max(p.ramp_s, step / p.max_ramp_N_per_s)
    lanes.tol[b] = max(p.settle_abs_N, p.settle_rel * step)
    lanes.phase[b] = 0.0
    lanes.settled_for[b] = 0.0
    lanes.since_start[b] = 0.0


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
