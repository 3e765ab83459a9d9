"""Session runner: one subject × finger × LED on the simulated rig, written in the data contract.

A session (§2.3.3, §4.3.3) visits each of the 9 regions of its grid 3 times in a random
order: 27 trajectories. Two-minute rest breaks follow trajectories 9 and 18 (simulated time
only). The runner

1. derives every seed from the study seed and the session id (:func:`session_seed`);
2. draws the grid type (unless fixed) and the region order;
3. simulates all 27 trajectories of the rig at 1 kHz side by side (they are independent:
   each starts with the flotor freshly levitated against the resting finger);
4. lays them out on the session timeline and, in capture order, advances the subject's
   hemodynamics with the exact force trace, steps the finger pose, renders each image with
   the synthetic camera, encodes the *measured* force in pixel (1,1) and writes it;
5. writes the 27 logs, the truth and finally ``session.json`` (its presence marks a
   complete session).

Outputs: ``{raw_root}/{subject}/{finger}_{led}/`` (session.json, images/, logs/) and
``{truth_root}/{subject}/{finger}_{led}/`` (truth.parquet, contours.npz).
"""

from __future__ import annotations

import datetime as _dt
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

import fingernail
from fingernail.acquisition.grids import GRID_TYPES, GridSpec, make_grid, random_region_order, region_points
from fingernail.acquisition.rig import RigParams, SimRig
from fingernail.acquisition.sim.human import fatigue_at, subject_traits
from fingernail.acquisition.sim.pose import FingerMotionParams, compose, finger_motion_pose
from fingernail.acquisition.trajectory import LaneResult, TrajectoryParams, run_trajectories
from fingernail.io import (EVENT_CODES, LOG_COLUMNS, TRUTH_COLUMNS, Session, SessionId, encode_force,
                           image_name, trajectory_log_name, write_image, write_session,
                           write_trajectory_log, write_truth)
from fingernail.io.session import REGION_ORDER_LENGTH
from fingernail.seeds import derive_seed

GRID_DENSITIES = {"full": 1.0, "coarse": 2.0}
"""``coarse`` doubles every ΔF of the grid rule (for quick runs)."""
PERFUSION_DT_S = 0.01
"""The force trace is handed to the hemodynamics in 10 ms means (their lag is ≥ 0.1 s)."""


def session_seed(study_seed: int, sid: SessionId | str, stream: str = "") -> np.random.SeedSequence:
    """Seed of one session's random stream (:func:`fingernail.seeds.derive_seed`).

    Entropy = study seed, spawn key = SHA-256 of ``"S03/index_white"`` and ``stream``
    (``"grid"``, ``"rig"``, …) — stable across runs and machines, unlike ``hash()``.
    """
    return derive_seed(study_seed, str(sid), stream)


def subject_seed(study_seed: int, subject: str, stream: str = "anatomy") -> np.random.SeedSequence:
    """Seed that depends on the subject only (the same person for index/thumb, white/green)."""
    return derive_seed(study_seed, subject, stream)


def _rng(ss: np.random.SeedSequence) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(ss))


@dataclass(frozen=True)
class SessionConfig:
    """What to simulate. ``grid=None`` draws the grid type from the session's seed."""

    subject: str
    finger: str
    led: str
    study_seed: int
    grid: str | None = None
    grid_density: str = "full"
    camera: object = None                  # sim.CameraParams (default: paper-scale in 512×384 AOI)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    rig: RigParams = field(default_factory=RigParams)
    rest_s: float = 120.0                  # after every 9 trajectories (§4.3.3)
    gap_s: float = 5.0                     # between trajectories
    forced_faults: tuple[tuple[int, int], ...] = ()   # (trajectory 1–27, target index)
    finger_motion: FingerMotionParams = field(default_factory=FingerMotionParams)

    @property
    def sid(self) -> SessionId:
        return SessionId(self.subject, self.finger, self.led)


def default_camera():
    """The default study's camera: paper-scale finger in a 512×384 AOI of the 1024×768 frame."""
    from fingernail.acquisition.sim import CameraParams
    return CameraParams(frame_width=1024, frame_height=768, aoi=(256, 192, 512, 384), finger_scale=1.0, bits=8)


class SimLedBox:
    """The simulated LED box (implements :class:`~fingernail.acquisition.devices.LedBox`)."""

    def __init__(self, colour: str) -> None:
        self._colour = colour
        self.on = True

    @property
    def colour(self) -> str:
        return self._colour

    def set_on(self, on: bool) -> None:
        self.on = bool(on)


class SimCamera:
    """The synthetic camera behind :class:`~fingernail.acquisition.devices.Camera`.

    The scene (the finger's exact force, hemodynamic state and pose) is set by the
    simulation with :meth:`set_scene`; :meth:`capture` renders it under the LED box.
    """

    def __init__(self, subject, params, led: SimLedBox, rng: np.random.Generator) -> None:
        self.subject, self.params, self.led, self.rng = subject, params, led, rng
        self._scene = None
        self.last_truth = None

    def set_scene(self, force_N: np.ndarray, perfusion, pose) -> None:
        self._scene = (np.asarray(force_N, float), perfusion, pose)

    def capture(self, t_s: float) -> np.ndarray:
        from fingernail.acquisition.sim import render
        if self._scene is None:
            raise RuntimeError("SimCamera.capture before set_scene")
        if not self.led.on:
            raise RuntimeError("the LED box is off")
        force, perfusion, pose = self._scene
        image, self.last_truth = render(self.subject, force, perfusion, pose, self.led.colour, self.rng,
                                        self.params, t_s=t_s)
        return image

    def settings(self) -> dict:
        x0, y0, w, h = self.params.window
        return {"frame_width": int(self.params.frame_width), "frame_height": int(self.params.frame_height),
                "aoi": [int(x0), int(y0), int(w), int(h)], "finger_scale": float(self.params.finger_scale),
                "bits": int(self.params.bits), "model": "simulated FLEA (fingernail.acquisition.sim)"}


@dataclass
class SessionSummary:
    """What a run produced (for the CLI, the benchmark and tests)."""

    session: Session
    raw_dir: Path
    truth_dir: Path
    simulated_s: float            # session timeline incl. rests and resets
    active_s: float               # time the rig was running trajectories
    wall_s: float
    wall_physics_s: float
    wall_render_s: float          # the render pass: rendering, PNG writing, logs
    wall_write_s: float = 0.0     # of which encoding + writing the images


def start_time(study_seed: int, sid: SessionId) -> str:
    """Deterministic ISO-8601 start time (a weekday morning in 2014, from the seed)."""
    r = _rng(session_seed(study_seed, sid, "start_time"))
    day = _dt.date(2014, 1, 6) + _dt.timedelta(days=int(r.integers(0, 52)) * 7 + int(r.integers(0, 5)))
    t = _dt.datetime.combine(day, _dt.time(8, 0), tzinfo=_dt.timezone.utc) + _dt.timedelta(
        seconds=int(r.integers(0, 8 * 3600)))
    return t.isoformat()


def _downsample(forces: np.ndarray, n: int) -> np.ndarray:
    """Means of consecutive blocks of ``n`` rows (the last block may be short)."""
    m = len(forces) // n
    head = forces[: m * n].reshape(m, n, 3).mean(1) if m else np.zeros((0, 3))
    tail = forces[m * n:]
    return np.vstack([head, tail.mean(0, keepdims=True)]) if len(tail) else head


def run_session(cfg: SessionConfig, raw_root: str | Path, truth_root: str | Path,
                overwrite: bool = False, progress: bool = False) -> SessionSummary:
    """Simulate one session and write it (see the module docstring).

    Parameters
    ----------
    cfg
        Session configuration.
    raw_root, truth_root
        The ``data/raw`` and ``data/truth`` directories.
    overwrite
        Replace an existing session directory; otherwise an existing ``session.json`` is an error.
    progress
        Show a tqdm bar per trajectory (captures of the current trajectory).
    """
    from fingernail.acquisition.sim import Perfusion, PoseParams, PoseProcess, make_subject

    t_wall0 = time.perf_counter()
    sid = cfg.sid
    raw = Path(raw_root) / sid.subject / sid.dataset
    tru = Path(truth_root) / sid.subject / sid.dataset
    if (raw / "session.json").exists() and not overwrite:
        raise FileExistsError(f"{raw / 'session.json'} exists; pass overwrite=True (--overwrite) to replace it")
    for d in (raw / "images", raw / "logs", raw / "annotations"):
        if d.exists():
            shutil.rmtree(d)
    (raw / "session.json").unlink(missing_ok=True)
    if cfg.grid_density not in GRID_DENSITIES:
        raise ValueError(f"grid_density must be one of {sorted(GRID_DENSITIES)}, got {cfg.grid_density!r}")
    cam = cfg.camera if cfg.camera is not None else default_camera()

    # --- seeds, grid, region order
    seed = cfg.study_seed
    grid = cfg.grid
    if grid is None:
        grid = str(_rng(session_seed(seed, sid, "grid")).choice(GRID_TYPES))
    if grid not in GRID_TYPES:
        raise ValueError(f"grid must be one of {GRID_TYPES} or None, got {grid!r}")
    order = random_region_order(_rng(session_seed(seed, sid, "region_order")))
    points = make_grid(GridSpec(kind=grid, coarsen=GRID_DENSITIES[cfg.grid_density]))
    regions = [int(c) for c in order]
    targets = [region_points(points, r) for r in regions]

    # --- the person: pad, friction, behaviour (subject + finger only)
    contact, human = subject_traits(_rng(subject_seed(seed, sid.subject, f"traits/{sid.finger}")), sid.finger)
    fatigue = np.array([fatigue_at(k) for k in range(1, REGION_ORDER_LENGTH + 1)])
    rig = SimRig(sid.finger, [contact] * REGION_ORDER_LENGTH, [human] * REGION_ORDER_LENGTH, fatigue,
                 _rng(session_seed(seed, sid, "rig")), cfg.rig)
    forced: dict[int, set[int]] = {}
    for traj, target in cfg.forced_faults:
        if not 1 <= traj <= REGION_ORDER_LENGTH:
            raise ValueError(f"forced fault trajectory must be 1–27, got {traj}")
        if not 0 <= target < len(targets[traj - 1]):
            raise ValueError(f"forced fault: trajectory {traj} (region {regions[traj - 1]}) has "
                             f"{len(targets[traj - 1])} targets, no target {target}")
        forced.setdefault(traj - 1, set()).add(int(target))
    cb, pbar = None, None
    if progress:
        from tqdm import tqdm
        pbar = tqdm(total=sum(len(t) for t in targets), desc=f"{sid} rig, 27 trajectories at 1 kHz", unit="img")
        cb = lambda n: pbar.update(n - pbar.n)  # noqa: E731
    lanes = run_trajectories(rig, targets, cfg.trajectory, _rng(session_seed(seed, sid, "resets")), forced,
                             progress=cb)
    if pbar is not None:
        pbar.close()
    t_phys = time.perf_counter()

    # --- session timeline: trajectory k starts after k−1, a gap, and the rests
    starts, t = [], 0.0
    for k, lane in enumerate(lanes, start=1):
        if k > 1:
            t += cfg.gap_s + (cfg.rest_s if (k - 1) % 9 == 0 else 0.0)
        starts.append(t)
        t += lane.duration_s
    simulated_s = t
    active_s = sum(len(lane.log["t_s"]) for lane in lanes) * 1e-3

    # --- render pass in capture order
    subject = make_subject(subject_seed(seed, sid.subject), sid.finger, camera=cam)
    perfusion = Perfusion.initial(subject)
    pose_proc = PoseProcess(_rng(session_seed(seed, sid, "pose")), PoseParams(px_scale=cam.finger_scale))
    camera = SimCamera(subject, cam, SimLedBox(sid.led), _rng(session_seed(seed, sid, "render")))
    bits = int(cam.bits)
    truth_rows, fingers, nails = [], [], []
    number = 0
    wall_write = 0.0
    t_prev = 0.0
    faults = []
    bar = None
    for k, (lane, region, start) in enumerate(zip(lanes, regions, starts), start=1):
        visit = regions[:k].count(region)
        if progress:
            bar = tqdm(total=len(targets[k - 1]), desc=f"{sid} traj {k:02d}/27 region {region}",
                       unit="img", leave=False)
        capture_col = np.zeros(len(lane.log["t_s"]), np.int64)
        # hemodynamics rest until the trajectory starts (the pad is unloaded between trajectories)
        perfusion = perfusion.advance(np.zeros(3), max(start - t_prev, 0.0))
        t_prev = start
        last_row = 0
        tt = lane.log["t_s"]
        for cap in lane.captures:
            # force trace since the previous capture, split where the log jumps (resets)
            seg_t, seg_f = tt[last_row:cap.row + 1], lane.exact_force[last_row:cap.row + 1]
            jumps = np.flatnonzero(np.diff(seg_t) > 1.5e-3) + 1
            for part_f, part_t in zip(np.split(seg_f, jumps), np.split(seg_t, jumps)):
                gap = start + part_t[0] - t_prev
                if gap > 1.5e-3:  # during a reset the finger is off the plate
                    perfusion = perfusion.advance(np.zeros(3), gap)
                perfusion = perfusion.advance(_downsample(part_f, 10), PERFUSION_DT_S)
                t_prev = start + part_t[-1] + 1e-3
            last_row = cap.row + 1
            t_abs = start + cap.t_s
            drift, jumped = pose_proc.step(max(t_abs - (truth_rows[-1]["t_abs"] if truth_rows else 0.0), 0.0))
            moved = finger_motion_pose(cap.finger_m, subject.px_per_mm, subject.ref_angle_rad, cfg.finger_motion)
            pose = compose(moved, drift)
            camera.set_scene(cap.exact_N, perfusion, pose)
            image = camera.capture(t_abs)
            truth = camera.last_truth
            number += 1
            t_w = time.perf_counter()
            write_image(raw / "images" / image_name(number), encode_force(image, cap.measured_N, bits))
            wall_write += time.perf_counter() - t_w
            capture_col[cap.row] = number
            truth_rows.append({"image": number, "fx_N": cap.exact_N[0], "fy_N": cap.exact_N[1],
                               "fz_N": cap.exact_N[2], "tx_px": pose.tx_px, "ty_px": pose.ty_px,
                               "theta_rad": pose.theta_rad, "scale": pose.scale, "jump": jumped,
                               "finger_x_mm": 1e3 * cap.finger_m[0], "finger_y_mm": 1e3 * cap.finger_m[1],
                               "finger_z_mm": 1e3 * cap.finger_m[2],
                               "settled": cap.settled, "trajectory": k, "region": region,
                               "target_fx_N": targets[k - 1][cap.target][0],
                               "target_fy_N": targets[k - 1][cap.target][1],
                               "target_fz_N": targets[k - 1][cap.target][2], "t_abs": t_abs})
            fingers.append(truth.finger)
            nails.append(truth.nail)
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        _write_log(raw, sid, k, region, visit, grid, start, lane, capture_col, cfg.rest_s if (k - 1) % 9 == 0 and k > 1 else 0.0)
        faults += [dict(f, trajectory=k) for f in lane.faults]
    t_render = time.perf_counter()

    # --- truth, then session.json last
    table = pd.DataFrame(truth_rows)
    if len(table) == 0:
        raise RuntimeError(f"{sid}: the session captured no image")
    table = table.drop(columns="t_abs").assign(t_s=table["t_abs"])
    write_truth(tru, table[list(TRUTH_COLUMNS) + [c for c in table.columns if c not in TRUTH_COLUMNS]],
                np.stack(fingers), np.stack(nails))
    session = Session(
        subject=sid.subject, finger=sid.finger, led=sid.led, grid=grid, region_order=order,
        n_images=number, bits=bits,
        camera=camera.settings(),
        rig={**cfg.rig.as_dict(), "trajectory": cfg.trajectory.as_dict(), "grid_density": cfg.grid_density,
             "grid_points": int(len(points)), "rest_s": cfg.rest_s, "gap_s": cfg.gap_s,
             "finger_frame": ("data frame = sensor frame" if sid.finger == "index" else
                              "rig at 90°: data = R_y(+90°)ᵀ · sensor (data z = flotor +x)"),
             "study_seed": int(seed), "simulated_s": round(simulated_s, 3),
             "unsettled_captures": int((~table["settled"]).sum())},
        software_version=fingernail.__version__, start_time=start_time(seed, sid),
        faults=faults, simulated=True)
    write_session(raw, session)
    return SessionSummary(session, raw, tru, simulated_s, active_s, time.perf_counter() - t_wall0,
                          t_phys - t_wall0, t_render - t_phys, wall_write)


def _write_log(raw: Path, sid: SessionId, k: int, region: int, visit: int, grid: str, start: float,
               lane: LaneResult, capture_col: np.ndarray, rest_before: float) -> None:
    cols = dict(lane.log)
    cols["capture"] = capture_col
    if rest_before > 0 and len(cols["event"]):
        cols["event"] = cols["event"].copy()
        if cols["event"][0] == 0:
            cols["event"][0] = EVENT_CODES["rest"]
    meta = {"trajectory": k, "region": region, "visit": visit, "session": str(sid), "grid": grid,
            "start_s": round(start, 3), "rest_before_s": rest_before,
            "frames": "pose, fm, tm: flotor frame; fs, ts, fd: data frame"}
    write_trajectory_log(raw / "logs" / trajectory_log_name(k), meta, {c: cols[c] for c in LOG_COLUMNS})
