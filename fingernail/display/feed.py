"""The subject display's live feed: what the session runner publishes and the page shows.

A :class:`DisplayFeed` holds the newest :class:`DisplayFrame` (thread-safe; the page's server
streams it, :mod:`fingernail.display.server`). A :class:`SessionDisplay` is the runner's side:
the session runner (:func:`fingernail.acquisition.session.record_session`) and the trajectory
runner tell it where the flotor is after every block of ticks, when a trajectory starts,
every capture, fault, rest and gap, and it publishes the frames — paced to the wall clock
when asked (a simulated rig runs faster than real time; a real rig is its own clock).
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from fingernail.display.view import display_view, force_view

RIG_VIEWS = ("maglev", "fixed_sensor")
"""The rigs a display can show: the flotor in its workspace, or the force on a fixed sensor."""

STATUSES = ("starting", "running", "gap", "rest", "fault", "reset", "images", "done")
"""What the session is doing: before the first trajectory, running one, the pause between two,
the rest after every nine (§4.3.3), a fault just happened, the rig re-levitating after it,
writing the images, finished."""

COUNTDOWN_HZ = 50.0
"""Frames per second of wall time published during a rest, gap or reset."""


@dataclass(frozen=True)
class DisplayFrame:
    """One state of the subject's display.

    Attributes
    ----------
    seq
        Increases by one with every frame published.
    session
        The session id (``S03/index_white``).
    status
        One of :data:`STATUSES`.
    session_s
        Time on the session's timeline [s] (rests, gaps and resets included).
    trajectory, n_trajectories
        The trajectory running or next (1-based; 0 before the first) and how many there are.
    region
        Its calibration region (1–9; 0 before the first trajectory).
    target, n_targets
        The target being approached (1-based) and the trajectory's number of targets.
    images
        Images captured so far in the session.
    countdown_s
        Seconds left of a rest, gap or reset (0 otherwise).
    message
        A line for the subject (a fault and its recovery, a rest).
    view
        :meth:`fingernail.display.view.DisplayView.as_dict` of the flotor's position (what the
        page draws), or None while the flotor is not under control (between trajectories).
    position_mm
        The flotor's x, y, z [mm] of that tick (the page prints it for the experimenter).
    log_t_s
        The trajectory log's ``t_s`` of the tick shown (−1 when none is shown).
    """

    seq: int
    session: str
    status: str = "starting"
    session_s: float = 0.0
    trajectory: int = 0
    n_trajectories: int = 0
    region: int = 0
    target: int = 0
    n_targets: int = 0
    images: int = 0
    countdown_s: float = 0.0
    message: str = ""
    view: dict | None = None
    position_mm: list[float] | None = None
    log_t_s: float = -1.0

    def to_json(self) -> dict:
        return asdict(self)


class DisplayFeed:
    """The newest frame of a display, shared between the runner's thread and the server's."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: DisplayFrame | None = None
        self.closed = False

    def publish(self, frame: DisplayFrame) -> None:
        with self._cond:
            self._frame = frame
            self._cond.notify_all()

    def latest(self) -> DisplayFrame | None:
        with self._cond:
            return self._frame

    def wait_newer(self, seq: int, timeout_s: float) -> DisplayFrame | None:
        """The newest frame once its ``seq`` exceeds ``seq`` (None after ``timeout_s`` without one)."""
        with self._cond:
            self._cond.wait_for(lambda: self.closed or (self._frame is not None and self._frame.seq > seq),
                                timeout=timeout_s)
            f = self._frame
            return f if f is not None and f.seq > seq else None

    def close(self) -> None:
        """No more frames: wakes every waiting stream."""
        with self._cond:
            self.closed = True
            self._cond.notify_all()


@dataclass
class SessionDisplay:
    """The session runner's side of the display (see the module docstring).

    Parameters
    ----------
    feed
        Where the frames go.
    speed
        Session seconds per wall-clock second: 1 paces a simulated session to real time,
        larger values run it faster, None does not pace at all (a real rig is its own clock).
    block_ticks
        Longest block of 1 kHz ticks the runner may hand the rig while the display is on
        (20 ticks: the flotor's cross-hairs move at 50 frames per session second).
    """

    feed: DisplayFeed
    speed: float | None = 1.0
    block_ticks: int = 20
    _frame: DisplayFrame = field(init=False)
    rig: str = field(init=False, default="maglev")
    _start_s: float = field(init=False, default=0.0)
    _wall0: float | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        if self.speed is not None and not self.speed > 0:
            raise ValueError(f"speed must be positive or None, got {self.speed}")
        if self.block_ticks < 1:
            raise ValueError(f"block_ticks must be >= 1, got {self.block_ticks}")
        self._frame = DisplayFrame(seq=0, session="")

    @property
    def frame(self) -> DisplayFrame:
        """The last frame published."""
        return self._frame

    def _publish(self, **changes) -> None:
        self._frame = replace(self._frame, seq=self._frame.seq + 1, **changes)
        self.feed.publish(self._frame)

    def _pace(self, session_s: float) -> None:
        """Wait until the wall clock reaches ``session_s`` of the session at ``speed``."""
        if self.speed is None:
            return
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - session_s / self.speed
        ahead = self._wall0 + session_s / self.speed - now
        if ahead > 0:
            time.sleep(ahead)

    # ------------------------------------------------------------------ the session runner

    def start(self, session: str, n_trajectories: int, rig: str = "maglev") -> None:
        """The session ``session`` starts on a rig of kind ``rig`` (:data:`RIG_VIEWS`)."""
        if rig not in RIG_VIEWS:
            raise ValueError(f"the display shows a rig of kind {RIG_VIEWS}, got {rig!r}")
        self.rig = rig
        self._publish(session=session, status="starting", n_trajectories=n_trajectories,
                      message="Rest your finger in the restraint; the session is about to start." if rig == "maglev"
                      else "Rest your finger on the sensor; press to each target shown and hold it there.")
        self._pace(0.0)

    def wait(self, status: str, seconds: float, message: str = "") -> None:
        """A pause of ``seconds`` on the session timeline (rest, gap, reset), counted down."""
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        t0 = self._frame.session_s
        # unpaced, one frame says what is happening; paced, the countdown ticks at COUNTDOWN_HZ
        n = 1 if self.speed is None else max(1, int(np.ceil(seconds * COUNTDOWN_HZ / self.speed)))
        for i in range(n):
            t = t0 + seconds * i / n
            self._publish(status=status, session_s=t, countdown_s=seconds - (t - t0), message=message,
                          view=None if status in ("gap", "rest") else self._frame.view)
            self._pace(t)
        self._publish(session_s=t0 + seconds, countdown_s=0.0)
        self._pace(t0 + seconds)

    def begin_trajectory(self, trajectory: int, region: int, n_targets: int, start_s: float) -> None:
        self._start_s = start_s
        self._publish(status="running", trajectory=trajectory, region=region, target=1, n_targets=n_targets,
                      session_s=start_s, countdown_s=0.0, message="", view=None, position_mm=None, log_t_s=-1.0)

    def images(self, done: int, total: int) -> None:
        self._publish(status="images", countdown_s=0.0, view=None,
                      message=f"Writing the images: {done} of {total}. You may take your finger out.")

    def done(self, n_images: int, n_faults: int) -> None:
        self._publish(status="done", countdown_s=0.0, view=None, images=n_images,
                      message=f"Session complete: {n_images} images, {n_faults} fault(s).")
        self.feed.close()

    # ------------------------------------------------------------------ the trajectory runner

    def ticks(self, t_s: np.ndarray, pose: np.ndarray, force: np.ndarray, desired: np.ndarray,
              target: np.ndarray, captured: np.ndarray) -> None:
        """The last tick of a block: lane-local log time ``(B,)``, pose ``(6, B)`` [m, rad],
        measured and desired force ``(3, B)`` [N], each lane's target index and captures so far
        (the display shows lane 0)."""
        t = float(t_s[0])
        session_s = self._start_s + t
        view = (display_view(pose[0:3, 0]).as_dict() if self.rig == "maglev"
                else force_view(force[:, 0], desired[:, 0]))
        self._publish(status="running", session_s=session_s, log_t_s=t, countdown_s=0.0,
                      target=int(min(target[0] + 1, self._frame.n_targets)), view=view,
                      position_mm=[round(float(v) * 1e3, 4) for v in pose[0:3, 0]],
                      message="" if self._frame.status == "running" else self._frame.message)
        self._pace(session_s)

    def capture(self, lane: int) -> None:
        self._publish(images=self._frame.images + 1)

    def fault(self, lane: int, kind: str, reset_s: float) -> None:
        """A fault on ``lane``: shown, then the rig's reset counted down."""
        what = {"workspace": "the flotor left its workspace", "slip": "the finger slipped on the plate",
                "sensor_saturation": "the force sensor saturated"}.get(kind, kind.replace("_", " "))
        if self.rig == "maglev":
            first, then = ("Lift your finger slightly; the flotor is re-levitating.",
                           "the controller restarts, then the trajectory resumes.")
        else:
            first, then = ("Lift your finger off the sensor.", "the sensor is re-zeroed, then the trajectory resumes.")
        self._publish(status="fault", message=f"Fault: {what}. {first}")
        self.wait("reset", reset_s, message=f"Recovering from the fault ({what}): {then}")
