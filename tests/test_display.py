"""The subject's display (§2.3.2, fig. 2.4): what it draws, what the simulated subject reads off
it, the frames a session publishes against its logs, the server's stream, the CLI, and the page
in a real browser (Debian's chromium driven by selenium, as the annotation page's test)."""

from __future__ import annotations

import json
import threading
from dataclasses import replace
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.acquisition.cli import main as rig_main
from fingernail.acquisition.sim import CameraParams
from fingernail.acquisition.sim.contact import ContactParams
from fingernail.acquisition.sim.human import HumanParams, SimSubjects
from fingernail.acquisition.sim.session import SessionConfig, _session_rig, run_session
from fingernail.acquisition.trajectory import TrajectoryParams, run_trajectories
from fingernail.display import DisplayFeed, DisplayFrame, SessionDisplay, display_view, serving, subject_reading
from fingernail.display.view import LEVEL_BAND_M, WORKSPACE_RADIUS_M
from fingernail.io import EVENT_CODES, read_session, trajectory_log_name
from fingernail.io.logs import read_log_header, read_trajectory_log
from fingernail.seeds import derive_rng

SMALL_CAMERA = CameraParams(frame_width=320, frame_height=240, aoi=(64, 48, 192, 144), finger_scale=0.375, bits=8)
FAULT_TRAJECTORY = 2


def small_session(seed: int = 7) -> SessionConfig:
    """A quick session: coarse grid, small camera, short rests and resets, one forced fault."""
    return SessionConfig("S01", "index", "white", seed, grid_density="coarse", camera=SMALL_CAMERA,
                         rest_s=2.0, gap_s=0.2, forced_faults=((FAULT_TRAJECTORY, 0),),
                         trajectory=TrajectoryParams(reset_s=(2.0, 3.0)))


class RecordingDisplay(SessionDisplay):
    """A display that also keeps every frame it publishes."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self.frames: list[DisplayFrame] = []

    def _publish(self, **changes) -> None:
        super()._publish(**changes)
        self.frames.append(self.frame)


def logged_row(raw: Path, trajectory: int, t_s: float) -> dict:
    """The row of trajectory ``trajectory``'s log at lane time ``t_s``."""
    table = read_trajectory_log(raw / "logs" / trajectory_log_name(trajectory)).to_pandas()
    i = int(np.argmin(np.abs(table.t_s.to_numpy() - t_s)))
    assert abs(table.t_s.iloc[i] - t_s) < 5e-4, f"no logged tick at t = {t_s} s in trajectory {trajectory}"
    return table.iloc[i].to_dict()


def assert_shows_logged_pose(frame: dict, row: dict) -> None:
    """The frame draws the logged tick: cross-hairs at (x, y), circle √(R² − z²), colour by z."""
    x, y, z = row["x_mm"], row["y_mm"], row["z_mm"]
    view = frame["view"]
    assert view["x_mm"] == pytest.approx(x, abs=1e-3) and view["y_mm"] == pytest.approx(y, abs=1e-3)
    r = np.sqrt(max(144.0 - z * z, 0.0))
    assert view["radius_mm"] == pytest.approx(r, abs=2e-3)
    assert view["colour"] == ("red" if z > 1 else "magenta" if z < -1 else "green")
    assert frame["position_mm"] == pytest.approx([x, y, z], abs=1e-3)


# ----------------------------------------------------------------------------- what is drawn and read

def test_fig_2_4_the_circle_shrinks_with_height_and_its_colour_says_which_way():
    p = np.array([[-3e-3, 0.0, 0.0, 2e-3, 0.0], [-4e-3, 0.0, 0.0, 0.0, 0.0], [4e-3, 0.5e-3, -1.5e-3, 0.0, 13e-3]])
    v = display_view(p)
    # the dissertation's example, near (−3, −4, +4) mm: red cross-hairs there, circle √(144 − 16) mm
    assert v.as_dict(0) == {"kind": "workspace", "x_mm": -3.0, "y_mm": -4.0, "radius_mm": pytest.approx(np.sqrt(128), abs=1e-4),
                            "colour": "red"}
    assert v.as_dict(1)["colour"] == "green" and v.as_dict(2)["colour"] == "magenta"
    assert v.as_dict(3)["radius_mm"] == 12.0          # level: the coloured circle on the white one
    assert v.as_dict(4)["radius_mm"] == 0.0           # above the workspace: no circle
    with pytest.raises(ValueError, match=r"\(3, \.\.\.\)"):
        display_view(np.zeros((2, 4)))


@settings(max_examples=200, deadline=None)
@given(st.floats(-20e-3, 20e-3), st.floats(-20e-3, 20e-3), st.floats(-11.9e-3, 11.9e-3))
def test_a_subject_reads_the_position_back_off_the_display_except_inside_the_green_band(x, y, z):
    seen = subject_reading(display_view(np.array([x, y, z])))
    assert seen[0] == x and seen[1] == y
    if abs(z) <= LEVEL_BAND_M:
        assert seen[2] == 0.0          # the green circle is indistinguishable from the white one
    else:
        assert seen[2] == pytest.approx(z, abs=1e-9)


def test_the_simulated_subject_steers_by_what_the_display_shows():
    """Without noise the subject moves the finger against the offset it reads, less the dead band:
    nothing in z while the circle is green, −g·(|z| − 1 mm) once it is red."""
    quiet = HumanParams(drift_m_s=0.0, tremor_m=0.0, twitch_per_min=0.0, reaction_delay_s=1e-3,
                        follow_gain_per_s=2.0)
    subjects = SimSubjects([quiet] * 3, np.zeros(3), np.random.default_rng(0), update_every=1)
    p = np.array([[3e-3, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.8e-3, 4e-3]])
    for tick in range(3):   # one tick of reaction delay, then the subject acts on the reading
        v = subjects.velocity(tick, p, np.zeros(3))
    expected = -2.0 * np.sign(p) * np.maximum(np.abs(subject_reading(display_view(p))) - 1e-3, 0.0)
    np.testing.assert_allclose(v, expected, atol=1e-12)
    assert v[2, 1] == 0.0 and v[2, 2] == pytest.approx(-2.0 * 3e-3)


# ----------------------------------------------------------------------------- a session on the display

@pytest.fixture(scope="module")
def shown_session(tmp_path_factory):
    root = tmp_path_factory.mktemp("shown")
    display = RecordingDisplay(DisplayFeed(), speed=None)
    summary = run_session(small_session(), root / "raw", root / "truth", display=display)
    return summary, display


def test_every_frame_of_a_session_draws_a_logged_tick(shown_session):
    summary, display = shown_session
    raw = summary.raw_dir
    shown = [f for f in display.frames if f.status == "running" and f.view is not None]
    assert len(shown) > 1000
    rng = np.random.default_rng(0)
    for f in rng.choice(np.array(shown, dtype=object), 40, replace=False):
        assert_shows_logged_pose(f.to_json(), logged_row(raw, f.trajectory, f.log_t_s))
    # cross-hairs at ≥ 30 frames per session second while a trajectory runs (blocks of ≤ 20 ticks)
    for k in (1, 14, 27):
        t = np.array([f.log_t_s for f in shown if f.trajectory == k])
        assert np.diff(t).max() <= 0.0205


def test_the_display_counts_down_gaps_rests_and_the_fault_and_ends_with_the_session(shown_session):
    summary, display = shown_session
    frames = display.frames
    statuses = [f.status for f in frames]
    assert statuses[0] == "starting" and statuses[-1] == "done"
    assert {"gap", "rest", "fault", "reset", "images"} <= set(statuses)
    # rests come after trajectories 9 and 18 only, each counted down from 2 s
    rests = [f for f in frames if f.status == "rest"]
    assert {f.trajectory for f in rests} == {9, 18}
    assert max(f.countdown_s for f in rests) == pytest.approx(2.0)
    # the fault: shown on trajectory 2, at the tick the log marks as the fault
    fault = next(f for f in frames if f.status == "fault")
    assert fault.trajectory == FAULT_TRAJECTORY and fault.message.startswith("Fault:")
    row = logged_row(summary.raw_dir, FAULT_TRAJECTORY, fault.log_t_s)
    assert int(row["event"]) in {EVENT_CODES[k] for k in ("fault_workspace", "fault_slip")}
    assert_shows_logged_pose(fault.to_json(), row)
    final = frames[-1]
    assert final.images == summary.session.n_images
    assert f"{summary.session.n_images} images, 1 fault(s)" in final.message
    # the session clock runs as the session's timeline: the last trajectory starts where the logs say
    starts = {f.trajectory: f.session_s for f in frames if f.status == "running" and f.view is None}
    assert starts[27] == pytest.approx(_log_start_s(summary.raw_dir, 27), abs=1e-3)


def _log_start_s(raw: Path, trajectory: int) -> float:
    meta, _, _ = read_log_header(raw / "logs" / trajectory_log_name(trajectory))
    return float(meta["start_s"])


def test_short_blocks_for_the_display_do_not_change_the_trajectories():
    cfg = small_session()
    logs = []
    for block in (None, 20):
        plan, rig = _session_rig(cfg, lanes=1)
        lanes = run_trajectories(rig, plan.targets[:1], cfg.trajectory, derive_rng(1, "resets"),
                                 max_block_ticks=block)
        logs.append(lanes[0].log)
    for c in logs[0]:
        np.testing.assert_array_equal(logs[0][c], logs[1][c])


def test_the_display_needs_a_one_lane_rig(tmp_path):
    from fingernail.acquisition.session import clear_session_dir, record_session

    cfg = small_session()
    plan, rig = _session_rig(cfg)       # 27 lanes
    raw = tmp_path / "raw"
    clear_session_dir(raw, False)
    with pytest.raises(ValueError, match="one-lane rig, got 27 lanes"):
        record_session(plan, rig, None, raw, trajectory=cfg.trajectory, resets_rng=np.random.default_rng(0),
                       start_time="2014-01-01T00:00:00", display=SessionDisplay(DisplayFeed(), speed=None))
    with pytest.raises(ValueError, match="speed must be positive"):
        SessionDisplay(DisplayFeed(), speed=0)


def test_pacing_holds_the_session_to_the_wall_clock():
    display = SessionDisplay(DisplayFeed(), speed=10.0)
    display.start("S01/index_white", 27)
    t0 = time.perf_counter()
    display.wait("rest", 3.0, "rest")          # 3 session seconds at ×10
    assert time.perf_counter() - t0 == pytest.approx(0.3, abs=0.15)


# ----------------------------------------------------------------------------- the server

def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def test_the_server_streams_the_newest_frames_and_ends_with_the_session():
    feed = DisplayFeed()
    with serving(feed) as server:
        assert _get(server.url + "api/frame") == (200, b"null")
        status, page = _get(server.url)
        assert status == 200 and b"/static/display.js" in page
        assert _get(server.url + "static/display.js")[0] == 200
        assert _get(server.url + "nowhere")[0] == 404
        display = SessionDisplay(feed, speed=None)
        received: list[dict] = []

        def listen():
            with urllib.request.urlopen(server.url + "events", timeout=30) as r:
                for line in r:
                    if line.startswith(b"data: "):
                        received.append(json.loads(line[6:]))

        listener = threading.Thread(target=listen)
        listener.start()
        time.sleep(0.2)
        display.start("S01/index_white", 27)
        display.begin_trajectory(1, 5, 3, 0.0)
        for i in range(200):                       # a rig publishing far faster than a screen refreshes
            display.ticks(np.array([i * 1e-3]), np.array([[1e-3], [2e-3], [3e-3], [0], [0], [0]]),
                          np.zeros((3, 1)), np.zeros((3, 1)), np.array([0]), np.array([0]))
            time.sleep(1e-4)
        display.done(0, 0)
        listener.join(timeout=30)
        assert not listener.is_alive(), "the stream did not end with the session"
        assert received[-1]["status"] == "done" and received[-1]["seq"] == display.frame.seq
        seqs = [f["seq"] for f in received]
        assert seqs == sorted(set(seqs))           # newest frames, in order, never repeated
        assert json.loads(_get(server.url + "api/frame")[1])["status"] == "done"


def test_cli_runs_a_session_with_its_display(tmp_path, capsys):
    with pytest.raises(SystemExit):
        rig_main(["session", "--help"])
    assert "--display" in capsys.readouterr().out
    out = tmp_path / "raw"
    code = rig_main(["session", "--subject", "S02", "--finger", "index", "--led", "green", "--seed", "3",
                     "--out", str(out), "--density", "coarse", "--frame-width", "320", "--frame-height", "240",
                     "--aoi", "64", "48", "192", "144", "--finger-scale", "0.375", "--rest-s", "1",
                     "--gap-s", "0.1", "--display", "--no-browser", "--speed", "1000", "--rig", "fixed_sensor"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "subject display: http://127.0.0.1:" in text
    assert read_session(out / "S02" / "index_green").rig["kind"] == "fixed_sensor"


# ----------------------------------------------------------------------------- in a real browser

SAMPLE_PAGE = """
const d = window.fingernailDisplay, f = d.frame, hair = d.canvas && d.canvas.crosshair;
let pixel = null;
if (f && f.view && hair) {   // a point on the horizontal arm of the flotor's L, 6 px from its corner
  const c = document.getElementById('workspace').getContext('2d');
  pixel = Array.from(c.getImageData(Math.floor(hair[0] + 6), Math.floor(hair[1]), 1, 1).data.slice(0, 3));
}
return {frame: f, pixel: pixel, status: document.getElementById('status').textContent,
        message: document.getElementById('message').textContent};
"""
"""What the page shows at one moment, read in one script (the page cannot redraw in between)."""


def show_session_sampled(browser, config: SessionConfig, display: SessionDisplay, tmp_path: Path,
                         script: str) -> tuple[object, list[dict]]:
    """Run the session ``config`` on ``display`` in a thread while the page (already loaded in
    ``browser``) is sampled with ``script`` every 30 ms; the session's summary and every sample
    whose frame differs from the one before."""
    result: dict = {}

    def run():
        try:
            result["summary"] = run_session(config, tmp_path / "raw", tmp_path / "truth", display=display)
        except BaseException as exc:  # noqa: BLE001 (re-raised in the test's thread)
            result["error"] = exc

    runner = threading.Thread(target=run)
    runner.start()
    samples: list[dict] = []
    deadline = time.perf_counter() + 300
    while runner.is_alive() and time.perf_counter() < deadline:
        sample = browser.execute_script(script)
        if sample["frame"] is not None and (not samples or sample["frame"]["seq"] != samples[-1]["frame"]["seq"]):
            samples.append(sample)
        time.sleep(0.03)
    runner.join(timeout=60)
    if "error" in result:
        raise result["error"]
    return result["summary"], samples


def test_the_page_shows_a_live_session_as_the_logs_record_it(browser, tmp_path):
    """A simulated session runs paced ×20 while Chromium shows its page; samples of what the page
    drew (numbers and canvas pixels) are checked against the logged flotor pose, and the fault,
    rest and end against the session."""
    feed = DisplayFeed()
    display = SessionDisplay(feed, speed=20.0)
    with serving(feed) as server:
        browser.get(server.url)
        assert browser.title == "fingernail — subject display"
        # rests and the reset long enough (1.5 and 1 s of wall time at ×20) for the sampling to see them
        # even on a loaded machine (headless Chromium then redraws less often)
        config = replace(small_session(), rest_s=30.0, trajectory=TrajectoryParams(reset_s=(20.0, 24.0)))
        summary, samples = show_session_sampled(browser, config, display, tmp_path, SAMPLE_PAGE)
        final = None
        for _ in range(100):
            final = browser.execute_script("return window.fingernailDisplay.frame;")
            if final["status"] == "done":
                break
            time.sleep(0.05)
        shown = browser.execute_script("return window.fingernailDisplay.shown;")
    assert final["status"] == "done" and final["images"] == summary.session.n_images
    assert browser.find_element("id", "images").text == str(summary.session.n_images)
    running = [s for s in samples if s["frame"]["status"] == "running" and s["frame"]["view"] is not None]
    assert len(running) >= 20, f"only {len(running)} live samples of the running session"
    colours = {"green": (0, 255, 0), "red": (255, 0, 0), "magenta": (255, 0, 255)}
    for s in running:
        f = s["frame"]
        assert_shows_logged_pose(f, logged_row(summary.raw_dir, f["trajectory"], f["log_t_s"]))
        if abs(f["view"]["x_mm"]) < 14 and abs(f["view"]["y_mm"]) < 14:
            assert tuple(s["pixel"]) == colours[f["view"]["colour"]], s
        assert s["status"] == "running"
    # every change of status the page drew (it keeps them: sampling can miss a short state when
    # the machine is loaded), in the order of the session
    assert {"running", "rest", "images", "done"} <= {s["status"] for s in shown}, shown
    assert [s["seq"] for s in shown] == sorted(s["seq"] for s in shown) and shown[-1]["status"] == "done"
    recovery = [s for s in shown if s["status"] in ("fault", "reset")]
    assert recovery, "the page never showed the fault's recovery"
    assert all(s["trajectory"] == FAULT_TRAJECTORY for s in recovery), recovery
    assert any(s["message"].startswith(("Fault:", "Recovering from the fault")) for s in recovery), recovery


# ----------------------------------------------------------------------------- the fixed force sensor's display

def sensor_session() -> SessionConfig:
    return SessionConfig("S02", "thumb", "white", 5, grid_density="coarse", camera=SMALL_CAMERA, rest_s=2.0,
                         gap_s=0.2, rig_kind="fixed_sensor")


def test_the_force_display_draws_the_logged_force_and_target(tmp_path):
    display = RecordingDisplay(DisplayFeed(), speed=None)
    summary = run_session(sensor_session(), tmp_path / "raw", tmp_path / "truth", display=display)
    shown = [f for f in display.frames if f.status == "running" and f.view is not None]
    assert shown and all(f.view["kind"] == "force" for f in shown)
    assert display.frames[0].message.startswith("Rest your finger on the sensor")
    for f in np.random.default_rng(1).choice(np.array(shown, dtype=object), 30, replace=False):
        assert_shows_logged_force(f.to_json()["view"], logged_row(summary.raw_dir, f.trajectory, f.log_t_s))


def assert_shows_logged_force(view: dict, row: dict) -> None:
    """The force display at a tick: normal −F_z as the bar, shear as the point, the target's
    too, the friction cone's section at the target's normal force (μ = 2/3)."""
    assert view["normal_N"] == pytest.approx(-row["fs_z_N"], abs=1e-4)
    assert view["shear_N"] == pytest.approx([row["fs_x_N"], row["fs_y_N"]], abs=1e-4)
    assert view["target_normal_N"] == pytest.approx(-row["fd_z_N"], abs=1e-4)
    assert view["target_shear_N"] == pytest.approx([row["fd_x_N"], row["fd_y_N"]], abs=1e-4)
    assert view["cone_radius_N"] == pytest.approx(2 / 3 * max(-row["fd_z_N"], 0), abs=1e-3)


SAMPLE_FORCE_PAGE = """
const d = window.fingernailDisplay, f = d.frame, c = d.canvas;
let dot = null, bar = null;
if (f && f.view && f.view.kind === 'force' && c && c.shear) {
  const g = document.getElementById('workspace').getContext('2d');
  dot = Array.from(g.getImageData(Math.floor(c.shear[0]), Math.floor(c.shear[1]), 1, 1).data.slice(0, 3));
  // the bar's fill just above its bottom edge: cyan once any normal force is shown
  bar = Array.from(g.getImageData(Math.floor(c.bar[0] + c.bar[2] / 2), Math.floor(c.bar[1] + c.bar[3] - 3), 1, 1)
                   .data.slice(0, 3));
}
return {frame: f, dot: dot, bar: bar, status: document.getElementById('status').textContent};
"""


def test_the_page_shows_a_live_fixed_sensor_session(browser, tmp_path):
    """A fixed-sensor session paced ×80 in Chromium: the page's force numbers against the logs,
    the current shear's cyan dot where the frame puts it, the bar filled."""
    feed = DisplayFeed()
    display = SessionDisplay(feed, speed=80.0)
    with serving(feed) as server:
        browser.get(server.url)
        summary, samples = show_session_sampled(browser, sensor_session(), display, tmp_path, SAMPLE_FORCE_PAGE)
    running = [s for s in samples if s["frame"]["status"] == "running" and s["dot"] is not None]
    assert len(running) >= 20, f"only {len(running)} live samples of the running session"
    for s in running:
        f = s["frame"]
        assert_shows_logged_force(f["view"], logged_row(summary.raw_dir, f["trajectory"], f["log_t_s"]))
        assert tuple(s["dot"]) == (0, 255, 255), s
        if f["view"]["normal_N"] > 0.2:
            assert tuple(s["bar"]) == (0, 255, 255), s
