"""Session runner: one subject × finger × LED on a rig, written in the data contract.

A session (§2.3.3, §4.3.3) visits each of the 9 regions of its grid 3 times in a random
order: 27 trajectories. Two-minute rest breaks follow trajectories 9 and 18. The runner

1. plans the session (:func:`plan_session`): every seed derives from the study seed and
   the session id (:func:`fingernail.seeds.derive_rng`); the grid type (unless fixed) and the region order
   are drawn, and each trajectory gets the points of its region;
2. runs the 27 trajectories on a :class:`~fingernail.acquisition.devices.ForceRig`
   (:func:`~fingernail.acquisition.trajectory.run_trajectories`): each starts with the
   flotor freshly levitated against the resting finger, so they are independent, and a rig
   with 27 lanes (the simulator) runs them side by side, a real rig (1 lane) one by one;
3. lays them out on the session timeline and, in capture order, takes each capture's image
   from a :class:`CaptureImages`, encodes the *measured* force in pixel (1,1) and writes it;
4. writes the 27 logs, then ``session.json`` last (its presence marks a complete session).

Output: ``{raw_dir}`` = ``data/raw/{subject}/{finger}_{led}/`` (session.json, images/, logs/).
The simulated session (:mod:`fingernail.acquisition.sim.session`) plugs the simulated rig
and camera in, and writes the ground truth beside.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

import fingernail
from fingernail.acquisition.adaptive import TargetChooser
from fingernail.acquisition.devices import Camera, ForceRig, LedBox
from fingernail.acquisition.grids import GRID_DENSITIES, GridSpec, make_grid, random_region_order, region_points
from fingernail.acquisition.trajectory import Capture, LaneResult, TrajectoryParams, run_trajectories
from fingernail.io import (EVENT_CODES, LOG_COLUMNS, Session, SessionId, encode_force, image_name,
                           trajectory_log_name, write_image, write_session, write_trajectory_log)
from fingernail.seeds import derive_rng
from fingernail.vocab import GRID_TYPES, REGION_ORDER_LENGTH

if TYPE_CHECKING:
    from fingernail.display.feed import SessionDisplay

REST_EVERY = 9
"""A rest break follows every 9 trajectories (§4.3.3)."""


@dataclass(frozen=True)
class SessionPlan:
    """What a session will visit: its grid, region order and each trajectory's targets."""

    sid: SessionId
    grid: str
    grid_density: str
    region_order: str
    points: np.ndarray            # (n, 3) all grid points [N]
    targets: list[np.ndarray]     # per trajectory, its region's points in visiting order (an adaptive
                                  # session replaces each block's by the chosen share before it runs)

    @property
    def regions(self) -> list[int]:
        return [int(c) for c in self.region_order]


def plan_session(study_seed: int, sid: SessionId, grid: str | None = None, grid_density: str = "full",
                 key: str | None = None) -> SessionPlan:
    """Draw the grid type (unless ``grid`` fixes it) and the region order from the session's seeds
    (keyed by ``key``, by default the session id)."""
    key = key or str(sid)
    if grid_density not in GRID_DENSITIES:
        raise ValueError(f"grid_density must be one of {sorted(GRID_DENSITIES)}, got {grid_density!r}")
    if grid is None:
        grid = str(derive_rng(study_seed, key, "grid").choice(GRID_TYPES))
    if grid not in GRID_TYPES:
        raise ValueError(f"grid must be one of {GRID_TYPES} or None, got {grid!r}")
    order = random_region_order(derive_rng(study_seed, key, "region_order"))
    points = make_grid(GridSpec(kind=grid, coarsen=GRID_DENSITIES[grid_density]))
    return SessionPlan(sid, grid, grid_density, order, points, [region_points(points, int(r)) for r in order])


def forced_fault_lanes(plan: SessionPlan, faults: tuple[tuple[int, int], ...]) -> dict[int, set[int]]:
    """``(trajectory 1–27, target index)`` pairs → ``{lane: {target, …}}``, checked against the plan."""
    forced: dict[int, set[int]] = {}
    for traj, target in faults:
        if not 1 <= traj <= REGION_ORDER_LENGTH:
            raise ValueError(f"forced fault trajectory must be 1–27, got {traj}")
        if not 0 <= target < len(plan.targets[traj - 1]):
            raise ValueError(f"forced fault: trajectory {traj} (region {plan.regions[traj - 1]}) has "
                             f"{len(plan.targets[traj - 1])} targets, no target {target}")
        forced.setdefault(traj - 1, set()).add(int(target))
    return forced


class CaptureImages(Protocol):
    """Where the image of each capture comes from.

    A live camera takes the image at the capture (:meth:`on_capture`, while the
    trajectories run) and hands it over in the pass after; the simulated camera renders
    it in that pass, in capture order, from the simulated finger's state.
    """

    def on_capture(self, lane: int, capture: Capture) -> None:
        """Called at the tick of the capture (trajectory ``lane + 1``)."""

    def begin_trajectory(self, trajectory: int, lane: LaneResult, start_s: float) -> None:
        """The image pass reaches trajectory ``trajectory`` (1–27), starting at ``start_s`` on the session timeline."""

    def image(self, trajectory: int, number: int, capture: Capture) -> np.ndarray:
        """The RGB image of ``capture`` (to be stored as image ``number``)."""

    def finish(self) -> None:
        """After the last image, before ``session.json`` is written."""

    def settings(self) -> dict:
        """Camera settings for ``session.json``: at least ``frame_width``, ``frame_height``, ``aoi``, ``bits``."""


class LiveCaptures:
    """Images from a camera taken at the moment of each capture (a real rig's camera).

    Implements :class:`CaptureImages`: :meth:`on_capture` grabs the frame under the LED
    box while the trajectory runs, and the image pass hands the frames over in order.
    """

    def __init__(self, camera: Camera, led: LedBox) -> None:
        self.camera, self.led = camera, led
        self._frames: dict[tuple[int, int], np.ndarray] = {}

    def on_capture(self, lane: int, capture: Capture) -> None:
        self.led.set_on(True)
        self._frames[(lane + 1, capture.row)] = self.camera.capture(capture.t_s)

    def begin_trajectory(self, trajectory: int, lane: LaneResult, start_s: float) -> None:
        pass

    def image(self, trajectory: int, number: int, capture: Capture) -> np.ndarray:
        return self._frames.pop((trajectory, capture.row))

    def finish(self) -> None:
        if self._frames:
            raise RuntimeError(f"{len(self._frames)} captured frame(s) were never written")

    def settings(self) -> dict:
        return self.camera.settings()


@dataclass
class SessionSummary:
    """What a run produced (for the CLI, the benchmark and tests)."""

    session: Session
    raw_dir: Path
    truth_dir: Path | None        # ground truth (simulated sessions)
    simulated_s: float            # session timeline incl. rests and resets
    active_s: float               # time the rig was running trajectories
    wall_s: float
    wall_physics_s: float         # running the trajectories
    wall_render_s: float          # the image pass: images, PNG writing, logs
    wall_write_s: float = 0.0     # of which encoding + writing the images


def clear_session_dir(raw: Path, overwrite: bool) -> None:
    """Make ``raw`` ready for a new session: an existing ``session.json`` needs ``overwrite``."""
    if (raw / "session.json").exists() and not overwrite:
        raise FileExistsError(f"{raw / 'session.json'} exists; pass overwrite=True (--overwrite) to replace it")
    for d in (raw / "images", raw / "logs", raw / "annotations", raw / "stereo"):
        if d.exists():
            shutil.rmtree(d)
    (raw / "session.json").unlink(missing_ok=True)


def timeline(lanes: list[LaneResult], gap_s: float, rest_s: float) -> tuple[list[float], float]:
    """Start of each trajectory on the session timeline and the total: trajectory ``k`` starts
    after ``k − 1``, a gap, and a rest after every :data:`REST_EVERY` trajectories."""
    starts, t = [], 0.0
    for k, lane in enumerate(lanes, start=1):
        if k > 1:
            t += gap_s + (rest_s if (k - 1) % REST_EVERY == 0 else 0.0)
        starts.append(t)
        t += lane.duration_s
    return starts, t


def record_session(plan: SessionPlan, rig: ForceRig, camera: CaptureImages, raw: Path, *,
                   trajectory: TrajectoryParams, resets_rng: np.random.Generator, start_time: str,
                   rest_s: float = 120.0, gap_s: float = 5.0, forced_faults: tuple[tuple[int, int], ...] = (),
                   rig_info: dict | None = None, simulated: bool = False, progress: bool = False,
                   truth_dir: Path | None = None, display: SessionDisplay | None = None,
                   before_trajectories: Callable[[int], None] | None = None,
                   chooser: TargetChooser | None = None) -> SessionSummary:
    """Run and write one session (see the module docstring); ``raw`` must be cleared first.

    Parameters
    ----------
    plan
        From :func:`plan_session`.
    rig
        A rig with 1, 3, 9 or 27 lanes (trajectories run in groups of that many).
    camera
        Supplies the images.
    raw
        The session directory ``data/raw/{subject}/{finger}_{led}``.
    trajectory, resets_rng
        Timing of the trajectories; the generator of the reset durations.
    start_time
        ISO-8601 start of the session (recorded).
    rest_s, gap_s
        Rest after every 9 trajectories and the gap between trajectories [s].
    forced_faults
        ``(trajectory, target)`` pairs whose capture is replaced by an injected fault.
    rig_info
        More entries for ``session.json``'s ``rig`` (beside :meth:`ForceRig.settings`).
    simulated, truth_dir
        Whether the session is simulated, and where its truth went (recorded in the summary).
    progress
        tqdm bars for the trajectories and the image pass.
    display
        The subject's display (§2.3.2): shows the flotor, the trajectory, each rest, gap and
        fault as the session runs; it needs a one-lane rig (one trajectory at a time, as the
        subject sees them), and the runner waits out the rests, gaps and resets on it.
    before_trajectories
        Called with the number (1–27) of the first trajectory of each group before it runs
        (a simulated subject tires through the session, :meth:`SimRig.set_fatigue`).
    chooser
        An adaptive session (:mod:`fingernail.acquisition.adaptive`): before each of its blocks
        (a multiple of the rig's lanes) it chooses the block's targets from the trajectories
        recorded so far, and they replace the plan's (which the camera's truth then reads).
    """
    t_wall0 = time.perf_counter()
    sid = plan.sid
    width = rig.n_lanes
    if REGION_ORDER_LENGTH % width:
        raise ValueError(f"a rig with {width} lanes cannot run the {REGION_ORDER_LENGTH} trajectories in equal groups")
    if chooser is not None and forced_faults:
        raise ValueError("forced faults name targets of the fixed grid, which an adaptive session does not "
                         "visit: force faults in a fixed session")
    if chooser is not None and chooser.block_trajectories % width:
        raise ValueError(f"an adaptive block of {chooser.block_trajectories} trajectories cannot run on a rig "
                         f"with {width} lanes (it must be a multiple of the lanes)")
    region_points = list(plan.targets)        # each trajectory's full share, what a chooser picks from
    forced = forced_fault_lanes(plan, forced_faults)
    if display is not None:
        if width != 1:
            raise ValueError(f"the subject's display follows one trajectory at a time: it needs a one-lane rig, "
                             f"got {width} lanes")
        display.start(str(sid), REGION_ORDER_LENGTH, rig.settings().get("kind", "maglev"))
    pbar = None
    if progress:
        from tqdm import tqdm
        total = chooser.planned_images(region_points) if chooser is not None else sum(len(t) for t in plan.targets)
        pbar = tqdm(total=total, desc=f"{sid} rig, 27 trajectories at 1 kHz", unit="img")
    lanes: list[LaneResult] = []
    t_end = 0.0  # end of the previous trajectory on the session timeline (the display's clock)
    images = _ImagePass(plan, camera, raw, int(camera.settings()["bits"]), rest_s, gap_s, progress, display)
    wall_choose = 0.0            # an adaptive session's choices (and its model)
    # the trajectories are independent: a rig with 27 lanes runs them side by side, a real rig one by one
    for first in range(0, REGION_ORDER_LENGTH, width):
        if chooser is not None and first % chooser.block_trajectories == 0:
            # closed loop: the block's targets from what was recorded so far (a design that reads
            # the images gets the last block's, written before it chooses)
            new_images = images.write(lanes, planned=chooser.planned_images(region_points)) if (
                chooser.needs_images and first > 0) else []
            t_choose = time.perf_counter()
            chosen = chooser.choose(plan.regions, region_points, first, lanes, new_images)
            wall_choose += time.perf_counter() - t_choose
            plan.targets[first:first + len(chosen)] = chosen
        if before_trajectories is not None:
            before_trajectories(first + 1)
        if display is not None:
            t_end = _show_pause(display, first + 1, t_end, gap_s, rest_s)
            display.begin_trajectory(first + 1, plan.regions[first], len(plan.targets[first]), t_end)
        done = pbar.n if pbar is not None else 0
        lanes += run_trajectories(
            rig, plan.targets[first:first + width], trajectory, resets_rng,
            {lane - first: t for lane, t in forced.items() if first <= lane < first + width},
            progress=None if pbar is None else (lambda n, done=done: pbar.update(done + n - pbar.n)),
            on_capture=lambda lane, cap, first=first: camera.on_capture(first + lane, cap),
            observer=display, max_block_ticks=None if display is None else display.block_ticks)
        t_end += lanes[-1].duration_s
    if pbar is not None:
        pbar.close()
    t_phys = time.perf_counter()
    wall_physics = t_phys - t_wall0 - images.wall_s - wall_choose
    images.write(lanes)
    _, simulated_s = timeline(lanes, gap_s, rest_s)
    active_s = sum(len(lane.log["t_s"]) for lane in lanes) * rig.dt_s
    bits, number, faults = images.bits, images.number, images.faults
    if number == 0:
        raise RuntimeError(f"{sid}: the session captured no image")
    t_finish = time.perf_counter()
    camera.finish()
    wall_render = images.wall_s + time.perf_counter() - t_finish     # every image pass and the camera's finish

    unsettled = sum(not c.settled for lane in lanes for c in lane.captures)
    session = Session(
        subject=sid.subject, finger=sid.finger, led=sid.led, grid=plan.grid, region_order=plan.region_order,
        n_images=number, bits=bits, camera=camera.settings(),
        rig={**rig.settings(), "trajectory": trajectory.as_dict(), "grid_density": plan.grid_density,
             "grid_points": int(len(plan.points)), "rest_s": rest_s, "gap_s": gap_s,
             "simulated_s": round(simulated_s, 3), "unsettled_captures": int(unsettled),
             **({"calibration_design": {**chooser.settings(), "planned_images": chooser.planned_images(region_points)}}
                if chooser is not None else {}),
             **(rig_info or {})},
        software_version=fingernail.__version__, start_time=start_time, faults=faults, simulated=simulated)
    write_session(raw, session)
    if display is not None:
        display.done(number, sum(f["kind"] != "target_skipped" for f in faults))
    return SessionSummary(session, raw, truth_dir, simulated_s, active_s, time.perf_counter() - t_wall0,
                          wall_physics, wall_render, images.wall_write_s)


class _ImagePass:
    """The image pass of :func:`record_session`: each recorded trajectory's images, in capture
    order, taken from the camera, encoded with the measured force and written, then its log.
    Run once after the last trajectory, or after every block of a design that reads the images."""

    def __init__(self, plan: SessionPlan, camera: CaptureImages, raw: Path, bits: int, rest_s: float, gap_s: float,
                 progress: bool, display: SessionDisplay | None) -> None:
        self.plan, self.camera, self.raw, self.bits = plan, camera, raw, bits
        self.rest_s, self.gap_s, self.progress, self.display = rest_s, gap_s, progress, display
        self.written = 0              # trajectories done
        self.number = 0               # images written
        self.faults: list[dict] = []
        self.wall_s = self.wall_write_s = 0.0

    def write(self, lanes: list[LaneResult], planned: int | None = None) -> list[np.ndarray]:
        """Write the trajectories of ``lanes`` not written yet; returns their images as written.
        ``planned``: the images the session will take (the display's count while it runs)."""
        t0 = time.perf_counter()
        starts, _ = timeline(lanes, self.gap_s, self.rest_s)
        regions = self.plan.regions
        n_total = planned if planned is not None else sum(len(lane.captures) for lane in lanes)
        out = []
        for k in range(self.written + 1, len(lanes) + 1):
            lane, region, start = lanes[k - 1], regions[k - 1], starts[k - 1]
            bar = None
            if self.progress:
                from tqdm import tqdm
                bar = tqdm(total=len(self.plan.targets[k - 1]), desc=f"{self.plan.sid} traj {k:02d}/27 region {region}",
                           unit="img", leave=False)
            self.camera.begin_trajectory(k, lane, start)
            capture_col = np.zeros(len(lane.log["t_s"]), np.int64)
            for cap in lane.captures:
                self.number += 1
                rendered = self.camera.image(k, self.number, cap)
                t_w = time.perf_counter()
                image = encode_force(rendered, cap.measured_N, self.bits)
                write_image(self.raw / "images" / image_name(self.number), image)
                self.wall_write_s += time.perf_counter() - t_w
                out.append(image)
                capture_col[cap.row] = self.number
                if bar is not None:
                    bar.update(1)
                if self.display is not None:
                    self.display.images(self.number, n_total)
            if bar is not None:
                bar.close()
            rest_before = self.rest_s if (k - 1) % REST_EVERY == 0 and k > 1 else 0.0
            _write_log(self.raw, self.plan.sid, k, region, regions[:k].count(region), self.plan.grid, start, lane,
                       capture_col, rest_before)
            self.faults += [dict(f, trajectory=k) for f in lane.faults]
        self.written = len(lanes)
        self.wall_s += time.perf_counter() - t0
        return out


def _show_pause(display: SessionDisplay, k: int, t_end: float, gap_s: float, rest_s: float) -> float:
    """Before trajectory ``k``: the gap after the previous one and, after every
    :data:`REST_EVERY`, the rest, counted down on the display; returns the start of ``k``
    (as :func:`timeline` lays it out)."""
    if k == 1:
        return 0.0
    display.wait("gap", gap_s, "Relax your finger: the next trajectory starts in a moment.")
    if (k - 1) % REST_EVERY == 0:
        display.wait("rest", rest_s, f"Rest: {REST_EVERY} trajectories done. Take your finger out of the "
                                     f"restraint and relax it.")
    return t_end + gap_s + (rest_s if (k - 1) % REST_EVERY == 0 else 0.0)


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
