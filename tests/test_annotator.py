"""Simulated annotator: sparse, uneven, jittered clicks in the data-contract format,
curvature-aware placement, and never an annotation the smoothing (§3.4.2) rejects."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.sim import (AnnotationError, CameraParams, Perfusion, FingerPose, make_subject, render,
                                        simulate_annotation)
from fingernail.acquisition.sim.annotator import annotation_problem, click_density
from fingernail.landmarks.contours import smooth_landmarks
from fingernail.io import read_annotation, write_annotation

CAM = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)
CI_CAM = CameraParams(frame_width=320, frame_height=240, finger_scale=0.4)
PAPER_CAM = CameraParams(frame_width=512, frame_height=384, finger_scale=1.0)


def _truth(cam, seed, finger="index", force=(1.0, 0.0, -3.0)):
    s = make_subject(seed, finger, camera=cam)
    f = np.asarray(force, float)
    return render(s, f, Perfusion.settled(s, f), FingerPose(), "white", np.random.default_rng(seed), cam)[1]


@pytest.fixture(scope="module")
def truth():
    return _truth(CAM, 8)


def _seg(line, closed):
    a = line
    b = np.roll(line, -1, axis=0) if closed else line[1:]
    return (a if closed else line[:-1]), b


def dist_to_polyline(p, line, closed):
    a, b = _seg(line, closed)
    ab = b - a
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab ** 2).sum(-1)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - q, axis=-1).min(axis=1)


def arc_position(p, line, closed):
    """Arc length of the nearest point on the polyline for each point."""
    a, b = _seg(line, closed)
    ab = b - a
    seg_len = np.hypot(*ab.T)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab ** 2).sum(-1)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    k = np.linalg.norm(p[:, None, :] - q, axis=-1).argmin(axis=1)
    start = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1]
    return start[k] + t[np.arange(len(p)), k] * seg_len[k], seg_len.sum()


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


@pytest.mark.parametrize("cam,seeds,draws", [(CI_CAM, range(1, 6), 24), (PAPER_CAM, range(1, 3), 12)],
                         ids=["ci-0.4", "paper-1.0"])
def test_every_annotation_is_valid_for_the_smoothing(cam, seeds, draws):
    # the old curvature-blind isotropic-jitter annotator crossed its nail loop in ~5 % of
    # draws at finger_scale 0.4; now every draw must smooth without ContourError
    n = 0
    for seed in seeds:
        for finger in ("index", "thumb"):
            for force in ((0.0, 0.0, 0.0), (-2.0, 1.5, -8.0)):
                tr = _truth(cam, seed, finger, force)
                rng = np.random.default_rng(seed)
                for _ in range(draws):
                    a = simulate_annotation(tr, rng, "000001.png")
                    assert 10 <= len(a.finger) <= 25 and 10 <= len(a.nail) <= 25
                    assert annotation_problem(a.finger, a.nail) is None
                    lm = smooth_landmarks(a.finger, a.nail, "75")     # raises if invalid
                    assert lm.points.shape == (75, 2)
                    n += 1
    assert n >= 96


def test_clicks_keep_their_order_along_the_contour():
    tr = _truth(CI_CAM, 3, "thumb")
    rng = np.random.default_rng(2)
    for _ in range(50):
        a = simulate_annotation(tr, rng, "000002.png")
        s, L = arc_position(a.nail, tr.nail, closed=True)
        steps = np.diff(np.append(s, s[0])) % L
        assert steps.sum() == pytest.approx(L, rel=1e-6)        # one turn, never backwards
        s, _ = arc_position(a.finger, tr.finger, closed=False)
        assert np.all(np.diff(s) > 0)


def test_jitter_spacing_and_start_vary(truth):
    rng = np.random.default_rng(1)
    anns = [simulate_annotation(truth, rng, "000001.png") for _ in range(60)]
    d = np.concatenate([dist_to_polyline(a.nail, truth.nail, True) for a in anns])
    assert 0.5 < np.sqrt(np.mean(d ** 2)) < 2.5          # ≈ 1–2 px of 2-D jitter, normal to the edge
    gaps = np.concatenate([np.hypot(*np.diff(a.nail, axis=0).T) for a in anns])
    assert gaps.std() / gaps.mean() > 0.25              # unevenly spaced
    starts = np.array([a.nail[0] for a in anns])
    assert starts.std(axis=0).min() > 5.0               # random start on the loop


def test_jitter_across_the_edge_is_one_to_two_px():
    tr = _truth(PAPER_CAM, 2)
    rng = np.random.default_rng(4)
    per_image = []
    for _ in range(80):
        a = simulate_annotation(tr, rng, "000003.png")
        d = dist_to_polyline(a.nail, tr.nail, True)
        per_image.append(np.sqrt(np.mean(d ** 2)))
    per_image = np.array(per_image)
    # across-edge σ ~ U(1, 2) per image: RMS √(7/3) ≈ 1.53 overall
    assert 1.3 < np.sqrt(np.mean(per_image ** 2)) < 1.8
    assert per_image.min() < 1.3 and per_image.max() > 1.6     # the care varies per image


def test_same_seed_same_clicks_different_seed_different(truth):
    a = simulate_annotation(truth, np.random.default_rng(77), "000004.png")
    b = simulate_annotation(truth, np.random.default_rng(77), "000004.png")
    c = simulate_annotation(truth, np.random.default_rng(78), "000004.png")
    np.testing.assert_array_equal(a.finger, b.finger)
    np.testing.assert_array_equal(a.nail, b.nail)
    assert a.nail.shape != c.nail.shape or not np.allclose(a.nail, c.nail)


# ----------------------------------------------------------------------------- curvature

def _rounded_rect(cx, cy, w, h, r, step=0.5):
    """Closed rounded rectangle (dense), image coordinates."""
    pts = []
    corners = [(cx + w / 2 - r, cy - h / 2 + r, -np.pi / 2, 0.0), (cx + w / 2 - r, cy + h / 2 - r, 0.0, np.pi / 2),
               (cx - w / 2 + r, cy + h / 2 - r, np.pi / 2, np.pi), (cx - w / 2 + r, cy - h / 2 + r, np.pi, 1.5 * np.pi)]
    for x0, y0, a0, a1 in corners:
        a = np.linspace(a0, a1, max(int(r * (a1 - a0) / step), 2))
        pts.append(np.column_stack([x0 + r * np.cos(a), y0 + r * np.sin(a)]))
    loop = np.vstack(pts)
    # densify the straight sides between the arcs
    out = []
    for p, q in zip(loop, np.roll(loop, -1, axis=0)):
        k = max(int(np.hypot(*(q - p)) / step), 1)
        out.append(p + np.linspace(0, 1, k, endpoint=False)[:, None] * (q - p))
    return np.vstack(out)


def _u_finger(cx, tip_y, half_w, length, step=0.5):
    """Open U: up the right side, round the tip (top, small y), down the left side."""
    yc = tip_y + half_w
    right = np.column_stack([np.full(int(length / step), cx + half_w), np.linspace(tip_y + length, yc, int(length / step))])
    a = np.linspace(0.0, -np.pi, int(np.pi * half_w / step))
    tip = np.column_stack([cx + half_w * np.cos(a), yc + half_w * np.sin(a)])
    left = right[::-1] * [1, 1] - [2 * half_w, 0]
    return np.vstack([right, tip[1:-1], left])


SQUARE = SimpleNamespace(finger=_u_finger(200.0, 40.0, 60.0, 260.0),
                         nail=_rounded_rect(200.0, 120.0, 80.0, 90.0, 8.0))


def _clicks_per_px(ann_nails, region):
    s = np.concatenate([arc_position(n, SQUARE.nail, True)[0] for n in ann_nails])
    lo, hi = region
    return np.count_nonzero((s >= lo) & (s < hi)) / (hi - lo)


def _regions():
    """Arc ranges (from the top-right corner start) of the two distal corners and the two sides."""
    r, w, h = 8.0, 80.0, 90.0
    q, sw, sh = np.pi * r / 2, w - 2 * r, h - 2 * r
    # loop order: TR corner, right side, BR corner, bottom, BL corner, left side, TL corner, top
    tr_c = (0.0, q)
    right = (q + 0.2 * sh, q + 0.8 * sh)
    left = (3 * q + sh + sw + 0.2 * sh, 3 * q + sh + sw + 0.8 * sh)
    tl_c = (3 * q + 2 * sh + sw, 4 * q + 2 * sh + sw)
    return (tr_c, tl_c), (right, left)


@pytest.mark.parametrize("share,expect_denser", [(0.5, True), (0.0, False)])
def test_clicks_are_denser_at_the_distal_corners_than_along_the_sides(share, expect_denser):
    rng = np.random.default_rng(9)
    nails = [simulate_annotation(SQUARE, rng, "000005.png", curvature_share=share).nail for _ in range(150)]
    corners, sides = _regions()
    at_corners = np.mean([_clicks_per_px(nails, r) for r in corners])
    on_sides = np.mean([_clicks_per_px(nails, r) for r in sides])
    if expect_denser:
        assert at_corners > 3.0 * on_sides
    else:                                  # curvature-blind control: same density everywhere
        assert 0.7 < at_corners / on_sides < 1.4


def test_click_density_follows_curvature_and_integrates_to_one():
    s, rho = click_density(SQUARE.nail, closed=True)
    ds = s[1] - s[0]
    assert rho.sum() * ds == pytest.approx(1.0, rel=1e-6)
    L = s[-1] + ds
    assert rho.min() >= 0.5 / L * (1 - 1e-9)             # the length share is a floor
    (c1, c2), (side, _) = _regions()
    at = lambda r: rho[(s >= r[0]) & (s < r[1])].mean()  # noqa: E731
    assert min(at(c1), at(c2)) > 2.5 * at(side)           # curvature share peaks at the corners
    s0, rho0 = click_density(SQUARE.nail, closed=True, curvature_share=0.0)
    np.testing.assert_allclose(rho0, 1 / L, rtol=1e-6)


def test_fingertip_gets_more_clicks_than_the_straight_sides():
    rng = np.random.default_rng(10)
    s_all = np.concatenate([arc_position(simulate_annotation(SQUARE, rng, "000006.png").finger,
                                         SQUARE.finger, False)[0] for _ in range(100)])
    side, tip = 260.0 - 60.0, np.pi * 60.0
    on_tip = np.count_nonzero((s_all > side) & (s_all < side + tip)) / tip
    on_side = np.count_nonzero((s_all > 0.2 * side) & (s_all < 0.8 * side)) / (0.6 * side)
    assert on_tip > 1.5 * on_side


# ----------------------------------------------------------------------------- errors, io

def test_impossible_truth_gives_a_clear_error():
    bad = SimpleNamespace(finger=SQUARE.finger, nail=SQUARE.nail + [400.0, 0.0])   # nail off the finger
    with pytest.raises(AnnotationError, match=r"000009\.png.*nail is not inside the finger"):
        simulate_annotation(bad, np.random.default_rng(0), "000009.png")


def test_annotation_problem_names_a_crossed_loop():
    nail = SQUARE.nail[::40].copy()
    nail[[2, 3]] = nail[[3, 2]]            # two clicks swapped: a bow-tie
    assert annotation_problem(SQUARE.finger[::40], nail) == "nail contour intersects itself"
    assert "at least 4" in annotation_problem(SQUARE.finger[::40], nail[:3])


def test_annotation_round_trips_through_the_io_format(truth, tmp_path):
    a = simulate_annotation(truth, np.random.default_rng(3), "000007.png")
    write_annotation(tmp_path / "000007.json", a)
    b = read_annotation(tmp_path / "000007.json")
    assert b.annotator == "simulated"
    np.testing.assert_allclose(b.nail, a.nail, atol=1e-3)
    np.testing.assert_allclose(b.finger, a.finger, atol=1e-3)
