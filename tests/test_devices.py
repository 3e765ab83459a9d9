"""The trajectory and session runners depend on the device interfaces only, not on the simulator.

Two minimal :class:`ForceRig` implementations drive them: one replays the readings a
simulated rig recorded (the runner must then make exactly the same log and captures), one
is an ideal rig without physics (measured force = desired force) recording a whole session
through a live camera, one trajectory at a time as a real single-lane rig would.
"""

from __future__ import annotations

import numpy as np
import pytest

from fingernail.acquisition.devices import Camera, ForceRig, LedBox, TickBlock
from fingernail.acquisition.grids import GridSpec, make_grid, region_points
from fingernail.acquisition.session import LiveCaptures, clear_session_dir, plan_session, record_session
from fingernail.acquisition.sim.contact import ContactParams
from fingernail.acquisition.sim.human import subject_traits
from fingernail.acquisition.sim.rig import SimRig
from fingernail.acquisition.trajectory import TrajectoryParams, run_trajectories
from fingernail.io import EVENT_CODES, SessionId, read_session
from fingernail.io.forces import decode_session_forces
from fingernail.io.logs import ingest_logs


class RecordingRig:
    """Passes every call to a rig and keeps what it reported, tick by tick."""

    def __init__(self, rig: ForceRig) -> None:
        self.rig, self.n_lanes, self.dt_s, self.finger = rig, rig.n_lanes, rig.dt_s, rig.finger
        self.desired, self.blocks = [], []

    def place_finger(self, lanes, preload_N):
        self.rig.place_finger(lanes, preload_N)

    def run(self, desired_N, driven, desired_angles_rad=None):
        block = self.rig.run(desired_N, driven, desired_angles_rad)
        self.desired.append(desired_N[:block.n_ticks].copy())
        self.blocks.append(block)
        return block

    def settings(self):
        return self.rig.settings()


class ReplayRig:
    """A ForceRig that replays recorded readings tick by tick (no physics at all).

    It checks that it is commanded exactly as when the readings were recorded, and stops a
    run after a tick on which a driven lane faulted, as the protocol says.
    """

    def __init__(self, recording: RecordingRig) -> None:
        self.n_lanes, self.dt_s, self.finger = recording.n_lanes, recording.dt_s, recording.finger
        cat = lambda name: np.concatenate([getattr(b, name) for b in recording.blocks])  # noqa: E731
        self.ticks = {k: cat(k) for k in ("pose", "command", "wrench", "out_of_workspace", "saturated",
                                          "contact_force", "slipping")}
        self.desired = np.concatenate(recording.desired)
        self.pos = 0
        self.placed = []

    def place_finger(self, lanes, preload_N):
        self.placed.append((self.pos, np.flatnonzero(lanes).tolist()))

    def run(self, desired_N, driven, desired_angles_rad=None):
        n = len(desired_N)
        ahead = slice(self.pos, self.pos + n)
        fault = (self.ticks["out_of_workspace"][ahead] | self.ticks["saturated"][ahead]) & driven
        m = int(np.argmax(fault.any(axis=1))) + 1 if fault.any() else n
        np.testing.assert_array_equal(desired_N[:m], self.desired[self.pos:self.pos + m])
        take = {k: v[self.pos:self.pos + m] for k, v in self.ticks.items()}
        self.pos += m
        return TickBlock(**take)

    def settings(self):
        return {"replay": True}


def _lanes():
    points = make_grid(GridSpec(kind="cartesian", coarsen=2.0))
    contact, human = subject_traits(np.random.default_rng(3), "index")
    slippery = ContactParams(mu_s=0.3, mu_k=0.2)  # lane 3 slips and faults (§2.5.1)
    contacts = [contact, contact, contact, slippery]
    targets = [region_points(points, r) for r in (1, 4, 7, 6)]
    rig = SimRig("index", contacts, [human] * 4, np.linspace(0, 0.5, 4), np.random.default_rng(11))
    return rig, targets


def test_the_replayed_rig_gives_the_same_trajectories_as_the_simulator():
    rig, targets = _lanes()
    params = TrajectoryParams()
    recording = RecordingRig(rig)
    assert isinstance(recording, ForceRig) and isinstance(rig, ForceRig)
    sim = run_trajectories(recording, targets, params, np.random.default_rng(5))
    replay = ReplayRig(recording)
    again = run_trajectories(replay, targets, params, np.random.default_rng(5))
    assert replay.pos == len(replay.desired)  # every recorded tick was asked for, in order
    assert any(f["kind"] in ("slip", "workspace") for f in sim[3].faults)  # the fault path ran
    for a, b in zip(sim, again):
        assert a.log.keys() == b.log.keys()
        for col in a.log:
            np.testing.assert_array_equal(a.log[col], b.log[col], err_msg=col)
        np.testing.assert_array_equal(a.exact_force, b.exact_force)
        assert [(c.row, c.target, c.t_s, c.settled) for c in a.captures] == \
               [(c.row, c.target, c.t_s, c.settled) for c in b.captures]
        for ca, cb in zip(a.captures, b.captures):
            np.testing.assert_array_equal(ca.measured_N, cb.measured_N)
            assert np.any(ca.finger_m != 0) and np.all(cb.finger_m == 0)  # displacement: simulator truth only
        assert a.faults == b.faults and a.skipped == b.skipped


def test_forced_faults_need_a_rig_that_can_inject_them():
    rig, targets = _lanes()
    with pytest.raises(ValueError, match="RecordingRig cannot"):
        run_trajectories(RecordingRig(rig), targets, TrajectoryParams(), np.random.default_rng(0), {0: {1}})


class IdealRig:
    """One lane, no physics: the sensor reads exactly the desired force of the tick."""

    n_lanes, dt_s, finger = 1, 1e-3, "index"

    def __init__(self) -> None:
        self.placements = 0

    def place_finger(self, lanes, preload_N):
        self.placements += 1

    def run(self, desired_N, driven, desired_angles_rad=None):
        n = len(desired_N)
        wrench = np.concatenate([desired_N, np.zeros((n, 3, 1))], axis=1)
        zeros = np.zeros((n, 6, 1))
        return TickBlock(zeros, zeros, wrench, np.zeros((n, 1), bool), np.zeros((n, 1), bool))

    def settings(self):
        return {"model": "ideal"}


class PoisonRig(IdealRig):
    """The ideal rig, except that the flotor leaves the workspace on any tick whose desired
    Fx exceeds ``limit_N`` (the run then stops after that tick, as the protocol says)."""

    limit_N = 2.0

    def run(self, desired_N, driven, desired_angles_rad=None):
        block = super().run(desired_N, driven, desired_angles_rad)
        out = (desired_N[:, 0, :] > self.limit_N) & driven
        if not out.any():
            return block
        m = int(np.argmax(out.any(axis=1))) + 1
        return TickBlock(block.pose[:m], block.command[:m], block.wrench[:m], out[:m], block.saturated[:m])


def test_a_target_that_keeps_faulting_is_skipped_and_the_lane_goes_on():
    params = TrajectoryParams(max_retries=3)
    targets = [np.array([[0.0, 0.5, -1.0], [3.0, 0.0, -2.0], [0.5, 1.0, -1.5]])]
    rng = np.random.default_rng(4)
    resets = np.random.default_rng(4).uniform(*params.reset_s, params.max_retries + 1)
    rig = PoisonRig()
    (lane,) = run_trajectories(rig, targets, params, rng)
    kinds = [f["kind"] for f in lane.faults]
    assert kinds == ["workspace"] * (params.max_retries + 1) + ["target_skipped"]
    assert {f["target"] for f in lane.faults} == {1} and not any(f["simulated"] for f in lane.faults)
    assert lane.skipped == [1]
    assert [c.target for c in lane.captures] == [0, 2]          # the lane went on after the skip
    assert rig.placements == 1 + params.max_retries + 1          # the start, then once per fault
    # each fault drew one reset time, in order, and the lane's clock jumped by it
    np.testing.assert_array_equal(rng.uniform(*params.reset_s, 3),
                                  np.random.default_rng(4).uniform(*params.reset_s, params.max_retries + 4)[-3:])
    t = lane.log["t_s"]
    jumps = np.diff(t)[np.diff(t) > 1.0] - rig.dt_s
    np.testing.assert_allclose(jumps, resets, atol=1e-9)
    # the skip is recorded when the lane resumes, after the last fault's reset
    assert lane.faults[-1]["t_s"] == pytest.approx(lane.faults[-2]["t_s"] + resets[-1], abs=1e-3)
    events = lane.log["event"]
    for name in ("reset", "resume"):
        assert np.count_nonzero(events == EVENT_CODES[name]) == params.max_retries + 1
    assert np.count_nonzero(events == EVENT_CODES["fault_workspace"]) == params.max_retries + 1


class GreyCamera:
    def __init__(self) -> None:
        self.times = []

    def capture(self, t_s):
        self.times.append(t_s)
        return np.full((24, 32, 3), 128, np.uint8)

    def settings(self):
        return {"frame_width": 32, "frame_height": 24, "aoi": [0, 0, 32, 24], "bits": 8}


class Led:
    colour = "white"

    def set_on(self, on):
        self.on = on


def test_a_single_lane_rig_records_a_whole_session_through_a_live_camera(tmp_path):
    sid = SessionId("S07", "index", "white")
    plan = plan_session(3, sid, "cartesian", "coarse")
    raw = tmp_path / "raw" / "S07" / "index_white"
    clear_session_dir(raw, overwrite=False)
    rig, camera = IdealRig(), GreyCamera()
    assert isinstance(camera, Camera) and isinstance(Led(), LedBox)
    s = record_session(plan, rig, LiveCaptures(camera, Led()), raw, trajectory=TrajectoryParams(),
                       resets_rng=np.random.default_rng(0), start_time="2026-12-15T09:00:00+00:00")
    n_targets = sum(len(t) for t in plan.targets)
    assert rig.placements == 27                       # one trajectory after the other
    assert s.session.n_images == n_targets == len(camera.times)
    assert s.session.faults == [] and not s.session.simulated and s.session.rig["model"] == "ideal"
    session = read_session(raw)                       # a valid session in the data contract
    decoded = decode_session_forces(session, ingest_logs(session.log_paths()))
    assert not decoded.table["mismatch"].any()
    # an ideal rig settles on every target: the images carry the (capped) targets themselves
    targets = np.concatenate(plan.targets)
    targets[:, 2] = np.minimum(targets[:, 2], -TrajectoryParams().contact_preload_N)
    np.testing.assert_allclose(decoded.table[["fx_N", "fy_N", "fz_N"]].to_numpy(), targets, atol=0.03)
    assert (s.session.rig["unsettled_captures"]) == 0
