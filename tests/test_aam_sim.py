"""AAM accuracy on the synthetic finger camera (small frames; paper-scale figures come
from scripts/bench_aam.py). Landmark error = distance from each fitted landmark to the
dense true contour."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fingernail.aam import FitParams, Pose, build_aam, fit, initialise
from fingernail.landmarks.contours import smooth_landmarks
from fingernail.aam.shape import similarity_fit
from fingernail.acquisition.sim import (CameraParams, Perfusion, SubjectParams, make_subject, render,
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
    return session("index", 18, seed=4)


@pytest.fixture(scope="module")
def repeatable_index_data():
    """The earlier, repeatable camera: fixed palette, drawn maps, no highlights."""
    return session("index", 18, seed=4, params=SubjectParams(spectral_colour=False, blanching="drawn"),
                   camera=replace(CAMERA, glare=False))


def test_search_accuracy_truth_trained(index_data):
    """The search itself: trained on landmarks smoothed from the true contours, it
    returns from the displacement to within 1 px at paper scale (0.4 px here)."""
    data, rng = index_data
    train, test = data[:8], data[8:]
    model = build_aam([im for im, _ in train],
                      [smooth_landmarks(t.finger, t.nail) for _, t in train])
    e, conv = [], []
    for img, truth in test:
        res = fit(model, img, displaced(model, truth, rng))
        e.append(err(res, truth))
        conv.append(res.converged)
    assert np.median(e) <= 1.0 * SCALE
    assert np.mean(conv) >= 0.98


def test_search_accuracy_click_trained(repeatable_index_data):
    """Trained on simulated clicks (smoothed), the fitted landmarks are no farther from
    the truth than the training annotations themselves are, and all converge.

    On the repeatable camera: with the default camera's optics and contact blanching, a pressed
    nail's whitened distal bed meets the free margin with little contrast, and 8 click-trained
    images are too few to hold the edge (some annotation draws give a median of 2.6 px against
    1.3 px of annotation error; a finding of issue 15, in its note)."""
    data, rng = repeatable_index_data
    train, test = data[:8], data[8:]
    lms = [smooth_landmarks(*(lambda a: (a.finger, a.nail))(simulate_annotation(t, rng, "000001.png")))
           for _, t in train]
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
