"""AAM accuracy on the synthetic finger camera (small frames; paper-scale figures come
from scripts/bench_aam.py). Landmark error = distance from each fitted landmark to the
dense true contour."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from fingernail.aam import FitParams, Pose, build_aam, fit, initialise
from fingernail.landmarks.contours import smooth_landmarks
from fingernail.aam.shape import similarity_fit
from fingernail.acquisition.sim import (CameraParams, Perfusion, make_subject, render,
                                        simulate_annotation)
from fingernail.acquisition.sim import FingerPose as CamPose
from test_aam_synthetic import landmark_rms

SCALE = 0.4
CAMERA = CameraParams(frame_width=256, frame_height=192, finger_scale=SCALE)


def session(finger, n, seed, params=None, camera=CAMERA):
    subj = make_subject(seed, finger, params, camera=camera)
    rng = np.random.default_rng(seed + 100)
    out = []
    for _ in range(n):
        fz = rng.uniform(-8.0, -0.5)
        force = np.array([*(rng.uniform(-0.5, 0.5, 2) * abs(fz)), fz])
        pose = CamPose(rng.normal(0, 1), rng.normal(0, 1), rng.normal(0, 0.01), 1 + rng.normal(0, 0.005))
        out.append(render(subj, force, Perfusion.initial(subj).advance(force, 2.0), pose,
                          "white", rng, camera))
    return out, rng


def err(res, truth, nf=30):
    return landmark_rms(res.landmarks, nf, truth.finger, truth.nail)


def displaced(model, truth, rng):
    """Mean shape at the true pose displaced by 10 px (scaled to the frame), 5°, 5 %."""
    q = similarity_fit(model.mean_shape, smooth_landmarks(truth.finger, truth.nail).points)
    phi = rng.uniform(0, 2 * np.pi)
    d = 10.0 * SCALE
    return Pose(q[2] + d * np.cos(phi), q[3] + d * np.sin(phi),
                float(np.arctan2(q[1], q[0])) + rng.choice([-1, 1]) * np.deg2rad(5),
                float(np.hypot(q[0], q[1])) * (1 + rng.choice([-1, 1]) * 0.05))


@pytest.fixture(scope="module")
def index_data():
    return session("index", 22, seed=4)


def test_search_accuracy_truth_trained(index_data):
    """The search itself: trained on landmarks smoothed from the true contours, it
    returns from the displacement to within 1 px at paper scale (0.4 px here)."""
    data, rng = index_data
    train, test = data[:8], data[12:]
    model = build_aam([im for im, _ in train],
                      [smooth_landmarks(t.finger, t.nail) for _, t in train])
    e, conv = [], []
    for img, truth in test:
        res = fit(model, img, displaced(model, truth, rng))
        e.append(err(res, truth))
        conv.append(res.converged)
    assert np.median(e) <= 1.0 * SCALE
    assert np.mean(conv) >= 0.98


def test_search_accuracy_click_trained(index_data):
    """Trained on simulated clicks, smoothed and snapped as the default configuration does
    (the snap radius scaled with the frame), the fitted landmarks are no farther from the truth
    than the training annotations themselves are, and all converge — on the default camera, where
    a pressed nail's whitened distal bed meets the free margin with little contrast, with 12
    training images (8 are too few to hold the distal edge: some annotation draws then give a
    median of 1.5 px against 0.8 px of annotation error)."""
    from fingernail.landmarks.snap import SnapParams, snap_landmarks

    data, _ = index_data
    rng = np.random.default_rng(4)
    train, test = data[:12], data[12:]
    default = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    snap = SnapParams(radius_px=float(default["analysis"]["smoothing"]["snap_radius_px"]) * SCALE)
    lms = []
    for img, t in train:
        a = simulate_annotation(t, rng, "000001.png")
        lm = smooth_landmarks(a.finger, a.nail, interpolation=default["analysis"]["smoothing"]["interpolation"])
        lms.append(replace(lm, points=snap_landmarks(img, lm.points, lm.n_finger, snap, lm.finger_segments)[0]))
    annot = np.median([landmark_rms(l.points, 30, t.finger, t.nail) for l, (_, t) in zip(lms, train)])
    model = build_aam([im for im, _ in train], lms)
    e, conv = [], []
    for img, truth in test:
        res = fit(model, img, displaced(model, truth, rng))
        e.append(err(res, truth))
        conv.append(res.converged)
    assert np.median(e) <= annot
    assert np.mean(conv) >= 0.98


def test_initialise_on_whole_frames_index_and_thumb():
    for finger in ("index", "thumb"):
        data, _ = session(finger, 10, seed=9)
        train, test = data[:7], data[7:]
        model = build_aam([im for im, _ in train],
                          [smooth_landmarks(t.finger, t.nail) for _, t in train])
        for img, truth in test:
            res = initialise(model, img)
            assert err(res, truth) <= 1.0 * SCALE, finger
            assert res.converged
            # and the sequential search from that result stays put
            again = fit(model, img, res.landmarks, FitParams())
            assert err(again, truth) <= 1.0 * SCALE
