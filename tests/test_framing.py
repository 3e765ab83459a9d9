"""The simulated experimenter's framing of the camera AOI around the finger's reach."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.sim import CameraParams, Perfusion, make_subject, render
from fingernail.acquisition.sim.framing import Framing, frame_aoi
from fingernail.acquisition.sim.pose import FingerMotionParams, PoseParams, compose, finger_motion_pose, FingerPose

SENSOR = dict(frame_width=512, frame_height=384, finger_scale=0.5, read_noise_dn=0.0, shot_dn_per_e=0.0)


def truth_at(subject, cam: CameraParams, displacement_mm, restraint: FingerPose = FingerPose()):
    pose = compose(finger_motion_pose(1e-3 * np.asarray(displacement_mm, float), subject.px_per_mm,
                                      subject.ref_angle_rad), restraint)
    _, truth = render(subject, np.zeros(3), Perfusion.initial(subject), pose, "white", np.random.default_rng(0), cam)
    return np.vstack([truth.finger, truth.nail])


def inside(pts: np.ndarray, cam: CameraParams) -> bool:
    _, _, w, h = cam.window
    return bool(np.all((pts >= 0) & (pts <= [w - 1, h - 1])))


@pytest.mark.parametrize("finger", ["index", "thumb"])
def test_the_framed_aoi_keeps_the_finger_in_view_over_its_reach_and_no_further(finger):
    cam = CameraParams(**SENSOR, framing=Framing(reach_mm=4.0))
    subject = make_subject(11, finger, camera=cam)
    framed = cam.framed_for(subject)
    x0, y0, w, h = framed.window
    assert (x0 % 8, y0 % 8, w % 8, h % 8) == (0, 0, 0, 0)
    worst = PoseParams(px_scale=cam.finger_scale)
    t = worst.max_px * worst.px_scale
    for d in itertools.product((-4.0, 4.0), repeat=3):
        for r in (FingerPose(t, -t, worst.max_rad, np.exp(worst.max_scale)), FingerPose(-t, t, -worst.max_rad, 1.0)):
            assert inside(truth_at(subject, framed, d, r), framed), (d, r)
    # the reach is what the framing keeps: twice as far along the finger, the tip leaves the frame
    distal = (0.0, 8.0, 0.0)
    assert not inside(truth_at(subject, framed, distal), framed)


def test_a_longer_reach_frames_a_larger_window_and_a_small_sensor_is_flagged():
    cam = CameraParams(**SENSOR)
    subject = make_subject(3, "index", camera=cam)
    near = frame_aoi(subject, (512, 384), Framing(reach_mm=1.0))
    far = frame_aoi(subject, (512, 384), Framing(reach_mm=5.0))
    assert far.window[2] > near.window[2] and far.window[3] > near.window[3]
    # 4 mm more reach each way: at least the translation, plus a little magnification and turn
    grow = 2 * 4.0 * subject.px_per_mm
    assert grow <= far.swept[3] - far.swept[1] - (near.swept[3] - near.swept[1]) <= 1.3 * grow
    assert not near.clipped
    huge = frame_aoi(subject, (512, 384), Framing(reach_mm=20.0))
    assert huge.clipped and huge.window[1::2] == (0, 384)   # the whole sensor height


def test_finger_motion_off_still_frames_the_restraint_offsets():
    cam = CameraParams(**SENSOR)
    subject = make_subject(3, "thumb", camera=cam)
    still = frame_aoi(subject, (512, 384), Framing(reach_mm=6.0), motion=FingerMotionParams(enabled=False))
    moving = frame_aoi(subject, (512, 384), Framing(reach_mm=6.0))
    assert still.window[2] * still.window[3] < moving.window[2] * moving.window[3]


def test_camera_config_auto_and_its_errors():
    cam = CameraParams.from_config({"frame_width": 640, "frame_height": 480, "aoi": "auto", "framing_reach_mm": 3})
    assert cam.framing == Framing(reach_mm=3.0) and cam.aoi is None
    assert CameraParams.from_config({"aoi": [0, 0, 64, 48]}).framing is None
    with pytest.raises(ValueError, match="aoi must be"):
        CameraParams.from_config({"aoi": "centre"})
    with pytest.raises(ValueError, match="reach_mm"):
        Framing(reach_mm=-1.0)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), finger=st.sampled_from(["index", "thumb"]))
def test_every_subject_fits_the_default_sensor_at_the_default_reach(seed, finger):
    # the default study's 1024×768 sensor holds any subject's 6 mm reach within the framing's
    # 1 mm margin: measured over subjects 0–999 × both fingers, 5 of 2000 had their margin cut
    # by the sensor's edge at the extreme corner of the reach (all displacements at once), the
    # outline itself passing the edge by at most 0.09 mm (1.2 px); subject 4317's index finger
    # by 0.12 mm. Such a session records clipped = True; an image whose finger did leave the
    # frame would be set aside by the registration.
    cam = CameraParams(frame_width=1024, frame_height=768, framing=Framing())
    subject = make_subject(seed, finger, camera=cam)
    framed = frame_aoi(subject, (1024, 768), Framing())
    x0, y0, x1, y1 = framed.swept
    beyond_px = max(-x0, -y0, x1 - 1023, y1 - 767, 0.0)
    assert beyond_px / subject.px_per_mm < 0.5 * Framing().margin_mm, framed
    if not framed.clipped:
        assert beyond_px == 0.0
