"""A simulated session: the simulated rig and camera plugged into the session runner, and the truth.

:func:`run_session` builds the person (pad, friction, behaviour; anatomy and colour from the
subject's own seed, so the same person is used for index/thumb and both LEDs), the
simulated rig with one lane per trajectory (:class:`~fingernail.acquisition.sim.rig.SimRig`)
and the synthetic camera, then runs
:func:`~fingernail.acquisition.session.record_session`. The camera renders in capture order
(:class:`SimulatedCaptures`): the subject's hemodynamics are advanced with the exact force
trace of the log between captures, the finger pose is stepped (the slow settling drift in the
restraint, and the displacement the subject gave the finger at the rig), and each image is
rendered with its true contours, which go to ``{truth_root}/{subject}/{finger}_{led}/``
(truth.parquet, contours.npz) before ``session.json`` is written.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.acquisition.adaptive import MODEL_STRATEGIES, DesignChooser, DesignParams
from fingernail.acquisition.session import (REST_EVERY, forced_fault_lanes, SessionPlan, SessionSummary, clear_session_dir, plan_session,
                                            record_session)
from fingernail.acquisition.sim.annotator import SimulatedAnnotator
from fingernail.acquisition.sim.camera import CameraParams, RenderTruth
from fingernail.acquisition.sim.devices import SimCamera, SimLedBox
from fingernail.acquisition.sim.human import fatigue_at, subject_traits
from fingernail.acquisition.sim.perfusion import Perfusion
from fingernail.acquisition.sim.press import PRESS_TRAJECTORY, FixedSensorRig, press_traits
from fingernail.acquisition.sim.pose import (FingerMotionParams, FingerPose, PoseParams, PoseProcess, compose,
                                             finger_motion_pose)
from fingernail.acquisition.sim.hardware import study_hardware
from fingernail.acquisition.sim.ink import InkParams
from fingernail.acquisition.sim.contact import FingerImpedance
from fingernail.acquisition.sim.rig import RigParams, SimRig
from fingernail.acquisition.sim.placement import Placement, PlacementParams, draw_placement
from fingernail.acquisition.sim.subject import SubjectParams, make_subject
from fingernail.acquisition.trajectory import Capture, LaneResult, TrajectoryParams, run_trajectories
from fingernail.display.feed import SessionDisplay
from fingernail.io import SessionId, write_truth
from fingernail.io.atomic import write_npz
from fingernail.io.stereo import write_stereo_pair
from fingernail.io.truth import TRUTH_COLUMNS
from fingernail.seeds import derive_rng, derive_seed
from fingernail.vocab import REGION_ORDER_LENGTH

RIG_KINDS = ("maglev", "fixed_sensor")
"""The simulated rigs: the maglev flotor under force control, or a fixed force sensor the subject presses on."""

PERFUSION_DT_S = 0.01
"""The force trace is handed to the hemodynamics in 10 ms means (their lag is ≥ 0.1 s)."""


def default_camera() -> CameraParams:
    """The default study's camera: paper-scale finger in a 512×384 AOI of the 1024×768 frame."""
    return CameraParams(frame_width=1024, frame_height=768, aoi=(256, 192, 512, 384), finger_scale=1.0, bits=8)


@dataclass(frozen=True)
class SessionConfig:
    """What to simulate. ``grid=None`` draws the grid type from the session's seed."""

    subject: str
    finger: str
    led: str
    study_seed: int
    grid: str | None = None
    grid_density: str = "full"
    camera: CameraParams | None = None     # default: paper-scale in a 512×384 AOI
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    rig: RigParams = field(default_factory=RigParams)
    rest_s: float = 120.0                  # after every 9 trajectories (§4.3.3)
    gap_s: float = 5.0                     # between trajectories
    forced_faults: tuple[tuple[int, int], ...] = ()   # (trajectory 1–27, target index)
    finger_motion: FingerMotionParams = field(default_factory=FingerMotionParams)
    subject_params: SubjectParams = field(default_factory=SubjectParams)   # anatomy, colour, response
    placement: PlacementParams = field(default_factory=PlacementParams)   # re-placement per trajectory
    rig_kind: str = "maglev"               # or "fixed_sensor": the subject presses to targets (.press)
    press_trajectory: TrajectoryParams = PRESS_TRAJECTORY   # the fixed sensor's timing (a person's)
    visit: str = ""                        # another visit of the same person (seed_key)
    finger_impedance: FingerImpedance | None = None   # the finger behind the pad (None: a kinematic anchor, §2.4.4)
    ink: InkParams = field(default_factory=InkParams)   # fiducial marks and the stereo pair (2-D-to-3-D, §3.2.1)
    design: DesignParams = field(default_factory=DesignParams)   # the full grid, or an adaptive share of it

    def __post_init__(self) -> None:
        if self.rig_kind not in RIG_KINDS:
            raise ValueError(f"rig_kind must be one of {RIG_KINDS}, got {self.rig_kind!r}")
        if self.finger_impedance is not None and self.rig_kind != "maglev":
            raise ValueError(f"a finger impedance is simulated on the maglev rig only, not on {self.rig_kind!r}")

    @property
    def sid(self) -> SessionId:
        return SessionId(self.subject, self.finger, self.led)

    @property
    def seed_key(self) -> str:
        """What the session's own random streams are keyed by: the session id, or for another
        ``visit`` of the same person the id and the visit. A new visit draws a new plan (region
        order), placements, pose drift, rig and camera noise and hemodynamics; the person
        (anatomy, colour, pad, behaviour), the rig as built and the framing stay."""
        return f"{self.sid}/{self.visit}" if self.visit else str(self.sid)

    @property
    def timing(self) -> TrajectoryParams:
        """The trajectories' timing on this session's rig."""
        return self.trajectory if self.rig_kind == "maglev" else self.press_trajectory


def start_time(study_seed: int, sid: SessionId, key: str | None = None) -> str:
    """Deterministic ISO-8601 start time (a weekday morning in 2014, from the seed and the
    session's ``key``, by default its id)."""
    r = derive_rng(study_seed, key or str(sid), "start_time")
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


class SimulatedCaptures:
    """The synthetic camera's images of a session, rendered in capture order, and their truth
    (implements :class:`~fingernail.acquisition.session.CaptureImages`)."""

    def __init__(self, cfg: SessionConfig, plan: SessionPlan, camera_params: CameraParams, truth_dir: Path) -> None:
        sid, seed, key = cfg.sid, cfg.study_seed, cfg.seed_key
        self.plan, self.motion, self.truth_dir = plan, cfg.finger_motion, truth_dir
        self.subject = make_subject(derive_seed(seed, sid.subject, "anatomy"), sid.finger, cfg.subject_params,
                                    camera=camera_params)
        self.perfusion = Perfusion.initial(self.subject)
        restraint = PoseParams(px_scale=camera_params.finger_scale)
        self.pose = PoseProcess(derive_rng(seed, key, "pose"), restraint)
        self.placement_params = cfg.placement
        self.placement_rng = derive_rng(seed, key, "placement")
        self.placement = Placement()
        # with ``aoi: auto`` the experimenter frames the AOI around this finger's reach
        camera_params = camera_params.framed_for(self.subject, cfg.finger_motion, restraint)
        # the stereo view's relief is the placement's roll relief: one nail height for both
        self.camera = SimCamera(self.subject, camera_params, SimLedBox(sid.led), derive_rng(seed, key, "render"),
                                ink=replace(cfg.ink, nail_height_mm=cfg.placement.nail_height_mm))
        self.t_prev = 0.0
        self.t_last_image = 0.0
        self.rows: list[dict] = []
        self.fingers: list[np.ndarray] = []
        self.nails: list[np.ndarray] = []
        self.marks: list[np.ndarray] = []

    def on_capture(self, lane: int, capture: Capture) -> None:
        """Nothing to do at the capture: the image is rendered in the pass after."""

    def begin_trajectory(self, trajectory: int, lane: LaneResult, start_s: float) -> None:
        # hemodynamics rest until the trajectory starts (the pad is unloaded between trajectories)
        self.perfusion = self.perfusion.advance(np.zeros(3), max(start_s - self.t_prev, 0.0))
        self.t_prev = start_s
        # the finger was lifted: it lands a little elsewhere (the first trajectory is the reference)
        if trajectory > 1 and self.placement_params.replaces(trajectory):
            self.placement = draw_placement(self.placement_rng, self.placement_params, self.subject.px_per_mm,
                                            self.subject.ref_angle_rad)
        self.lane, self.start, self.last_row = lane, start_s, 0

    def image(self, trajectory: int, number: int, capture: Capture) -> np.ndarray:
        lane, start, cap = self.lane, self.start, capture
        # the exact force trace since the previous capture, split where the log jumps (resets)
        tt = lane.log["t_s"]
        seg_t, seg_f = tt[self.last_row:cap.row + 1], lane.exact_force[self.last_row:cap.row + 1]
        jumps = np.flatnonzero(np.diff(seg_t) > 1.5e-3) + 1
        for part_f, part_t in zip(np.split(seg_f, jumps), np.split(seg_t, jumps)):
            gap = start + part_t[0] - self.t_prev
            if gap > 1.5e-3:  # during a reset the finger is off the plate
                self.perfusion = self.perfusion.advance(np.zeros(3), gap)
            self.perfusion = self.perfusion.advance(_downsample(part_f, 10), PERFUSION_DT_S)
            self.t_prev = start + part_t[-1] + 1e-3
        self.last_row = cap.row + 1
        t_abs = start + cap.t_s
        drift, jumped = self.pose.step(max(t_abs - self.t_last_image, 0.0))
        self.t_last_image = t_abs
        moved = finger_motion_pose(cap.finger_m, self.subject.px_per_mm, self.subject.ref_angle_rad, self.motion)
        pose = compose(compose(moved, self.placement.seat), drift)
        self.camera.set_scene(cap.exact_N, self.perfusion, pose, self.placement)
        image = self.camera.capture(t_abs)
        truth = self.camera.last_truth
        region = self.plan.regions[trajectory - 1]
        target = self.plan.targets[trajectory - 1][cap.target]
        self.rows.append({"image": number, "fx_N": cap.exact_N[0], "fy_N": cap.exact_N[1], "fz_N": cap.exact_N[2],
                          "tx_px": pose.tx_px, "ty_px": pose.ty_px, "theta_rad": pose.theta_rad,
                          "scale": pose.scale, "jump": jumped, "finger_x_mm": 1e3 * cap.finger_m[0],
                          "finger_y_mm": 1e3 * cap.finger_m[1], "finger_z_mm": 1e3 * cap.finger_m[2],
                          "settled": cap.settled, "trajectory": trajectory, "region": region,
                          "target_fx_N": target[0], "target_fy_N": target[1], "target_fz_N": target[2],
                          "t_s": t_abs, "placement_roll_deg": self.placement.roll_deg,
                          "placement_contact_x_mm": self.placement.contact_mm[0],
                          "placement_contact_y_mm": self.placement.contact_mm[1]})
        self.fingers.append(truth.finger)
        self.nails.append(truth.nail)
        if truth.marks is not None:
            self.marks.append(truth.marks)
        return image

    def truth_of(self, number: int) -> RenderTruth:
        """What image ``number`` (already rendered) showed: the simulated annotator's view of it
        while the session runs (an adaptive session's training clicks, made in its first rest)."""
        if not 1 <= number <= len(self.rows) or self.rows[number - 1]["image"] != number:
            raise ValueError(f"image {number} has not been rendered ({len(self.rows)} so far)")
        r = self.rows[number - 1]
        return RenderTruth(force_N=np.array([r["fx_N"], r["fy_N"], r["fz_N"]], np.float64),
                           pose=FingerPose(tx_px=r["tx_px"], ty_px=r["ty_px"], theta_rad=r["theta_rad"],
                                           scale=r["scale"]),
                           # as truth.parquet / contours.npz store them (float32), so the clicks are
                           # the workflow's simulated annotator's
                           finger=np.asarray(self.fingers[number - 1], np.float32).astype(np.float64),
                           nail=np.asarray(self.nails[number - 1], np.float32).astype(np.float64))

    def stereo_pair(self, raw: Path) -> None:
        """Capture the stereo pair of the resting finger before the session and write it
        (``stereo/`` of the session, :mod:`fingernail.io.stereo`), its true mark centres to
        the truth's ``stereo_marks.npz``."""
        first, second, _, marks = self.camera.stereo_pair(Perfusion.initial(self.subject))
        write_stereo_pair(raw, first, second)
        write_npz(self.truth_dir / "stereo_marks.npz", camera1=marks[0].astype(np.float32),
                  camera2=marks[1].astype(np.float32))

    def finish(self) -> None:
        """Write the truth of every image (``truth.parquet``, ``contours.npz``)."""
        table = pd.DataFrame(self.rows)
        write_truth(self.truth_dir, table[list(TRUTH_COLUMNS) + [c for c in table.columns if c not in TRUTH_COLUMNS]],
                    np.stack(self.fingers), np.stack(self.nails))
        if self.marks:   # the ink marks' true centres in every image (for checking their detection)
            write_npz(self.truth_dir / "marks.npz", image=table["image"].to_numpy(np.int64),
                      marks=np.stack(self.marks).astype(np.float32))
        else:            # a session simulated again without marks leaves no stale truth of them
            for name in ("marks.npz", "stereo_marks.npz"):
                (self.truth_dir / name).unlink(missing_ok=True)

    def settings(self) -> dict:
        return self.camera.settings()


def _session_rig(cfg: SessionConfig, lanes: int = REGION_ORDER_LENGTH):
    """The session's plan and simulated rig.

    The maglev rig: 27 lanes run the trajectories side by side (lane ``k`` tired as trajectory
    ``k + 1``); one lane runs them one by one, as a display shows them, and an adaptive session's
    block of 1, 3 or 9 lanes runs one block at a time, each lane tired as its trajectory by
    :meth:`SimRig.set_fatigue` before each group (the noise is drawn in another order, so the
    numbers differ from the 27-lane session's of the same seed, not their statistics). The fixed sensor
    always has one lane: its subject's fatigue carries from one trajectory to the next.
    """
    sid, seed, key = cfg.sid, cfg.study_seed, cfg.seed_key
    plan = plan_session(seed, sid, cfg.grid, cfg.grid_density, key=key)
    contact, human = subject_traits(derive_rng(seed, sid.subject, f"traits/{sid.finger}"), sid.finger)
    if cfg.rig_kind == "fixed_sensor":
        person = press_traits(derive_rng(seed, sid.subject, f"press/{sid.finger}"), sid.finger, contact.mu_s)
        return plan, FixedSensorRig(sid.finger, [person], derive_rng(seed, key, "rig"), cfg.rig.sensor)
    fatigue = np.array([fatigue_at(k) for k in range(1, lanes + 1)])
    contact = replace(contact, hand=cfg.finger_impedance)
    rig = SimRig(sid.finger, [contact] * lanes, [human] * lanes, fatigue,
                 derive_rng(seed, key, "rig"), cfg.rig, hardware=study_hardware(seed, cfg.rig))
    return plan, rig


def _between_trajectories(cfg: SessionConfig, rig) -> Callable[[int], None] | None:
    """What the simulated subject does before trajectory ``k`` of a rig that runs them one by one:
    tires as the session goes on (maglev), or recovers during the pause and rest (fixed sensor)."""
    if isinstance(rig, FixedSensorRig):
        def recover(k: int) -> None:
            if k > 1:
                rig.rest(cfg.gap_s + (cfg.rest_s if (k - 1) % REST_EVERY == 0 else 0.0))
        return recover
    if rig.n_lanes < REGION_ORDER_LENGTH:   # lane i runs trajectory k + i of each group
        return lambda k: rig.set_fatigue(np.array([fatigue_at(k + i) for i in range(rig.n_lanes)]))
    return None


class _SessionAnnotator(SimulatedAnnotator):
    """The simulated annotator clicking images while their session runs (from the camera's
    truth so far; the same clicks as the workflow's annotator would give the same image)."""

    def __init__(self, camera: SimulatedCaptures, cfg: SessionConfig) -> None:
        w, h = (int(v) for v in camera.settings()["aoi"][2:])
        super().__init__(camera.truth_dir, str(cfg.sid), cfg.study_seed, (w, h))
        self.camera = camera

    def truth_of(self, number: int) -> RenderTruth:
        return self.camera.truth_of(number)


def _design_chooser(cfg: SessionConfig, camera: SimulatedCaptures) -> DesignChooser:
    """The adaptive session's chooser; the ``committee`` design's model clicks its training
    images through the simulated annotator."""
    rng = derive_rng(cfg.study_seed, cfg.seed_key, "design")
    model = None
    if cfg.design.strategy in MODEL_STRATEGIES:
        from fingernail.live.session_model import CommitteeParams, SessionModel

        model = SessionModel(_SessionAnnotator(camera, cfg).annotate, CommitteeParams(),
                             derive_rng(cfg.study_seed, cfg.seed_key, "session_model"))
    return DesignChooser(cfg.design, rng, model)


def run_rig_only(cfg: SessionConfig) -> pd.DataFrame:
    """The session's 27 trajectories on the simulated rig without the camera: its 1 kHz log
    (the ingested log's columns, ``trajectory`` 1–27) — for comparing controllers quickly.

    Same plan, subject and rig as :func:`run_session`, so the forces are those of the
    recorded session (of a fixed session: an adaptive design chooses its targets on the way
    and is not run here).
    """
    plan, rig = _session_rig(cfg)
    if cfg.rig_kind != "maglev":
        raise ValueError("run_rig_only runs the maglev rig's 27 trajectories side by side")
    lanes = run_trajectories(rig, plan.targets, cfg.trajectory, derive_rng(cfg.study_seed, cfg.seed_key, "resets"),
                             forced_fault_lanes(plan, cfg.forced_faults))
    return pd.concat([pd.DataFrame(lane.log).assign(trajectory=k + 1, n_faults=len(lane.faults))
                      for k, lane in enumerate(lanes)], ignore_index=True)


def run_session(cfg: SessionConfig, raw_root: str | Path, truth_root: str | Path,
                overwrite: bool = False, progress: bool = False,
                display: SessionDisplay | None = None) -> SessionSummary:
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
        Show tqdm bars (the rig's captures, then each trajectory's images).
    display
        Show the session on the subject's display (:mod:`fingernail.display`): the
        trajectories then run one by one on a one-lane rig, paced as the display asks.

    An adaptive design (``cfg.design``, :mod:`fingernail.acquisition.adaptive`) runs the maglev
    rig with one lane per trajectory of a block (one with the display), so each block is
    recorded before the next one's targets are chosen.
    """
    sid, seed = cfg.sid, cfg.study_seed
    raw = Path(raw_root) / sid.subject / sid.dataset
    tru = Path(truth_root) / sid.subject / sid.dataset
    clear_session_dir(raw, overwrite)
    lanes = 1 if display is not None else (cfg.design.block_trajectories if cfg.design.adaptive else REGION_ORDER_LENGTH)
    plan, rig = _session_rig(cfg, lanes)
    if cfg.forced_faults and cfg.rig_kind != "maglev":
        raise ValueError("forced faults knock the maglev's flotor out of its workspace; a fixed sensor has none")
    camera = SimulatedCaptures(cfg, plan, cfg.camera if cfg.camera is not None else default_camera(), tru)
    if cfg.ink.enabled:
        camera.stereo_pair(raw)
    chooser = _design_chooser(cfg, camera) if cfg.design.adaptive else None
    finger_frame = ("data frame = sensor frame" if sid.finger == "index" or cfg.rig_kind == "fixed_sensor" else
                    "rig at 90°: data = R_y(+90°)ᵀ · sensor (data z = flotor +x)")
    return record_session(plan, rig, camera, raw, trajectory=cfg.timing,
                          resets_rng=derive_rng(seed, cfg.seed_key, "resets"),
                          start_time=start_time(seed, sid, cfg.seed_key),
                          rest_s=cfg.rest_s, gap_s=cfg.gap_s, forced_faults=cfg.forced_faults,
                          rig_info={"finger_frame": finger_frame, "study_seed": int(seed)}, simulated=True,
                          progress=progress, truth_dir=tru, display=display,
                          before_trajectories=_between_trajectories(cfg, rig), chooser=chooser)
