"""Simulated annotator (issue 3): sparse, uneven, jittered clicks in the data-contract format."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.sim import CameraParams, Perfusion, Pose, make_subject, render, simulate_annotation
from fingernail.io import read_annotation, write_annotation

CAM = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)


@pytest.fixture(scope="module")
def truth():
    s = make_subject(8, "index", camera=CAM)
    return render(s, np.array([1.0, 0.0, -3.0]), Perfusion.initial(s), Pose(), "white",
                  np.random.default_rng(0), CAM)[1]


def dist_to_polyline(p, line, closed):
    a = line
    b = np.roll(line, -1, axis=0) if closed else line[1:]
    a = a if closed else line[:-1]
    ab = b - a
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab ** 2).sum(-1)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - q, axis=-1).min(axis=1)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_clicks_are_sparse_near_the_truth_and_in_the_contract_format(truth, seed):
    a = simulate_annotation(truth, np.random.default_rng(seed), "000123.png")
    assert a.annotator == "simulated" and a.image == "000123.png"
    for pts, dense, closed in ((a.finger, truth.finger, False), (a.nail, truth.nail, True)):
        assert 10 <= len(pts) <= 25
        d = dist_to_polyline(pts, dense, closed)
        assert d.max() < 8.0                      # 1–2 px jitter, never wild
    # the finger polyline ends roughly where the true open contour ends
    L = np.hypot(*np.diff(truth.finger, axis=0).T).sum()
    for end, true_end in ((a.finger[0], truth.finger[0]), (a.finger[-1], truth.finger[-1])):
        assert np.linalg.norm(end - true_end) < 0.07 * L + 8


def test_jitter_spacing_and_start_vary(truth):
    rng = np.random.default_rng(1)
    anns = [simulate_annotation(truth, rng, "000001.png") for _ in range(60)]
    d = np.concatenate([dist_to_polyline(a.nail, truth.nail, True) for a in anns])
    assert 0.5 < np.sqrt(np.mean(d ** 2)) < 2.5          # ≈ 1–2 px of 2-D jitter, normal to the edge
    gaps = np.concatenate([np.hypot(*np.diff(a.nail, axis=0).T) for a in anns])
    assert gaps.std() / gaps.mean() > 0.25              # unevenly spaced
    starts = np.array([a.nail[0] for a in anns])
    assert starts.std(axis=0).min() > 5.0               # random start on the loop


def test_annotation_round_trips_through_the_io_format(truth, tmp_path):
    a = simulate_annotation(truth, np.random.default_rng(3), "000007.png")
    write_annotation(tmp_path / "000007.json", a)
    b = read_annotation(tmp_path / "000007.json")
    assert b.annotator == "simulated"
    np.testing.assert_allclose(b.nail, a.nail, atol=1e-3)
    np.testing.assert_allclose(b.finger, a.finger, atol=1e-3)
