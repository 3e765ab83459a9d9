"""Contour smoothing (§3.4.2, B.2, B.7.1, §3.6.3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.landmarks.contours import (POINT_VARIANTS, ContourError, finger_angle, interp_closed,
                                 interp_open, penalised_resample, resample, smooth_landmarks,
                                 spline_resample,
                                 tls_angle, variant_counts)


def finger_clicks(cx=200.0, cy=150.0, r=60.0, ls=250.0):
    """U-shaped finger pointing up (−y): straight sides (so the TLS side angles are
    exact) and a semicircular tip; starts at the proximal end of the right side."""
    side = np.linspace(0, 1, 12)
    right = np.column_stack([np.full(12, cx + r), cy + ls - side * ls])
    a = np.linspace(0, np.pi, 20)[1:-1]
    tip = np.column_stack([cx + r * np.cos(a), cy - r * np.sin(a)])
    left = np.column_stack([np.full(12, cx - r), cy + side * ls])
    return np.vstack([right, tip, left])


def nail_clicks(cx=200.0, cy=150.0, r=60.0, n=17, phase=0.3):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    return np.column_stack([cx + 0.6 * r * np.cos(a), cy + 0.2 * r + 0.9 * r * np.sin(a)])


def rotate(p, ang, t=(0.0, 0.0), centre=(200.0, 150.0)):
    c, s = np.cos(ang), np.sin(ang)
    d = np.asarray(p) - centre
    return np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]]) + centre + t


def test_interpolation_is_even_in_arc_length_and_keeps_ends():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]])
    out = interp_open(pts, 7)
    assert np.allclose(out[0], pts[0]) and np.allclose(out[-1], pts[-1])
    assert np.allclose(np.hypot(*np.diff(out, axis=0).T), 2.5)
    sq = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    loop = interp_closed(sq, 8)  # the repeated first point is dropped
    assert loop.shape == (8, 2) and np.allclose(loop[0], sq[0])
    assert np.allclose(np.hypot(*np.diff(np.vstack([loop, loop[:1]]), axis=0).T), 2.0)


def test_tls_angle_known_lines():
    x = np.linspace(0, 10, 11)
    assert tls_angle(np.column_stack([x, 2 * x + 1])) == pytest.approx(np.arctan2(2, 1))
    assert tls_angle(np.column_stack([x[::-1], 2 * x[::-1] + 1])) == pytest.approx(
        np.arctan2(-2, -1))
    up = np.column_stack([np.full(11, 3.0), -x])  # straight up in image coordinates
    assert tls_angle(up) == pytest.approx(-np.pi / 2)


def test_finger_angle_up_and_left_with_wrap():
    f = interp_open(finger_clicks(), 51)
    assert finger_angle(f) == pytest.approx(-np.pi / 2)
    # thumb pointing left: the two side angles straddle ±π; the 1.5π correction keeps
    # the mean pointing left instead of right
    left = rotate(f, -np.pi / 2 + 0.01)
    th = finger_angle(left)
    assert np.cos(th) == pytest.approx(np.cos(np.pi + 0.01), abs=1e-9)
    assert np.sin(th) == pytest.approx(np.sin(np.pi + 0.01), abs=1e-9)


@pytest.mark.parametrize("variant", POINT_VARIANTS)
def test_point_counts(variant):
    lm = smooth_landmarks(finger_clicks(), nail_clicks(), variant)
    nf, nn = variant_counts(variant)
    assert lm.points.shape == (nf + nn, 2)
    assert (lm.n_finger, lm.n_nail) == (nf, nn)
    expected = {"75": (30, 45), "50": (20, 30), "25": (10, 15), "15": (6, 9), "6": (3, 3),
                "sides": (10, 45)}[variant]
    assert (nf, nn) == expected


def test_standard_landmarks_geometry():
    f, n = finger_clicks(), nail_clicks()
    lm = smooth_landmarks(f, n)
    nail = lm.nail
    # first nail landmark = most distal nail point on the axis through the centroid
    assert nail[0, 0] == pytest.approx(interp_closed(n, 51).mean(0)[0], abs=0.5)
    assert nail[0, 1] == pytest.approx(nail[:, 1].min(), abs=0.3)
    # finger cut 1.5·L_n proximal of its most distal point (eq. 3.2), both ends at it
    ln = nail[:, 1].max() - nail[:, 1].min()
    tip_y = lm.finger[:, 1].min()
    assert lm.finger[0, 1] == pytest.approx(tip_y + 1.5 * ln, abs=1.5)
    assert lm.finger[-1, 1] == pytest.approx(lm.finger[0, 1], abs=1e-6)
    assert lm.finger[0, 0] > lm.finger[-1, 0]  # starts on the first clicked (right) side


def test_reduced_sets_keep_end_points_and_distal_nail_point():
    f, n = finger_clicks(), nail_clicks()
    std = smooth_landmarks(f, n, "75")
    for v in ("50", "25", "15", "6"):
        lm = smooth_landmarks(f, n, v)
        assert np.allclose(lm.finger[[0, -1]], std.finger[[0, -1]])
        assert np.allclose(lm.nail[0], std.nail[0])


def test_sides_layout():
    f, n = finger_clicks(), nail_clicks()
    lm = smooth_landmarks(f, n, "sides")
    assert lm.finger_segments == ((0, 5), (5, 10))
    right, left = lm.points[0:5], lm.points[5:10]
    assert np.allclose(right[:, 0], 260.0) and np.allclose(left[:, 0], 140.0)
    nail = lm.nail
    y_prox, y_cent = nail[:, 1].max(), interp_closed(n, 51).mean(0)[1]
    # right side runs proximal -> centroid line, left side centroid -> proximal
    assert right[0, 1] == pytest.approx(y_prox, abs=0.5)
    assert right[-1, 1] == pytest.approx(y_cent, abs=1e-6)
    assert left[0, 1] == pytest.approx(y_cent, abs=1e-6)
    assert left[-1, 1] == pytest.approx(y_prox, abs=0.5)
    assert np.allclose(nail, smooth_landmarks(f, n, "75").nail)


@settings(max_examples=40, deadline=None)
@given(ang=st.floats(-np.pi, np.pi), tx=st.floats(-100, 100), ty=st.floats(-100, 100),
       variant=st.sampled_from(POINT_VARIANTS))
def test_equivariant_under_rotation_and_translation(ang, tx, ty, variant):
    f, n = finger_clicks(), nail_clicks()
    base = smooth_landmarks(f, n, variant).points
    moved = smooth_landmarks(rotate(f, ang, (tx, ty)), rotate(n, ang, (tx, ty)), variant).points
    assert np.allclose(moved, rotate(base, ang, (tx, ty)), atol=1e-6)


def test_thumb_pointing_left_equivariance():
    f, n = finger_clicks(), nail_clicks()
    base = smooth_landmarks(f, n).points
    for ang in (-np.pi / 2, -np.pi / 2 + 1e-3, -np.pi / 2 - 1e-3):
        moved = smooth_landmarks(rotate(f, ang), rotate(n, ang)).points
        assert np.allclose(moved, rotate(base, ang), atol=1e-6)


def test_nail_click_direction_and_start_do_not_matter():
    f = finger_clicks()
    a = smooth_landmarks(f, nail_clicks(n=40, phase=0.0)).points
    rev = nail_clicks(n=40, phase=0.0)[::-1]
    b = smooth_landmarks(f, np.roll(rev, 7, axis=0)).points
    # same landmarks up to the resampling of the 51-point intermediate contour
    assert np.abs(a - b).max() < 0.5


def test_bad_clicks_raise_clear_errors():
    f, n = finger_clicks(), nail_clicks()
    with pytest.raises(ContourError, match="at least 4"):
        smooth_landmarks(f[:3], n)
    with pytest.raises(ContourError, match="at least 4"):
        smooth_landmarks(f, n[:3])
    bow = np.array([[180, 120], [220, 180], [220, 120], [180, 180.0]])
    with pytest.raises(ContourError, match="intersects itself"):
        smooth_landmarks(f, bow)
    with pytest.raises(ContourError, match="outside the finger"):
        smooth_landmarks(f, n + [400.0, 0.0])
    short = f[(f[:, 1] < 200)]
    with pytest.raises(ContourError, match="1.5"):
        smooth_landmarks(short, n)
    with pytest.raises(ContourError, match="unknown point variant"):
        smooth_landmarks(f, n, "80")


# ----------------------------------------------------------------------------- spline option

def _dist_to_poly(p, poly, closed):
    a = poly if closed else poly[:-1]
    b = np.roll(poly, -1, axis=0) if closed else poly[1:]
    ab, ap = b - a, p[:, None] - a[None]
    t = np.clip((ap * ab).sum(-1) / (ab ** 2).sum(-1), 0, 1)
    return np.hypot(*(ap - t[..., None] * ab).transpose(2, 0, 1)).min(axis=1)


def _ellipse(n, cx=200.0, cy=162.0, ax=36.0, ay=54.0, phase=0.3):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    return np.column_stack([cx + ax * np.cos(a), cy + ay * np.sin(a)])


def test_linear_is_the_default_and_unchanged():
    f, n = finger_clicks(), nail_clicks()
    for v in POINT_VARIANTS:
        a = smooth_landmarks(f, n, v).points
        assert np.array_equal(a, smooth_landmarks(f, n, v, interpolation="linear").points)
    assert np.array_equal(resample(n, 51, True), interp_closed(n, 51))
    assert np.array_equal(resample(f, 51, False), interp_open(f, 51))


def test_spline_follows_a_jittered_ellipse_much_closer_than_linear():
    rng = np.random.default_rng(7)
    truth = _ellipse(2000)
    errs = {"linear": [], "spline": []}
    for _ in range(10):
        clicks = _ellipse(12, phase=rng.uniform(0, 1)) + rng.normal(0, 0.3, (12, 2))
        for m in errs:
            lm = smooth_landmarks(finger_clicks(), clicks, interpolation=m, click_sigma_px=0.3)
            errs[m].append(np.sqrt(np.mean(_dist_to_poly(lm.nail, truth, True) ** 2)))
    lin, spl = np.median(errs["linear"]), np.median(errs["spline"])
    assert lin > 1.0  # 12 chords cut the ends of the ellipse by up to ~3 px
    assert spl < 0.35 * lin


def test_spline_follows_a_sparsely_clicked_fingertip():
    # a finger whose curvature varies smoothly (half of a long ellipse), clicked at 11
    # points evenly spaced in the ellipse parameter: sparse on the sides, dense at the tip
    def u_curve(t):
        return np.column_stack([200 + 60 * np.cos(t), 400 - 310 * np.sin(t)])
    truth = u_curve(np.linspace(0, np.pi, 4000))
    clicks = u_curve(np.linspace(0, np.pi, 11))
    err = {m: np.sqrt(np.mean(_dist_to_poly(smooth_landmarks(
        clicks, nail_clicks(), interpolation=m, click_sigma_px=0.0).finger, truth, False) ** 2))
        for m in ("linear", "spline")}
    assert err["linear"] > 1.0
    assert err["spline"] < 0.4 * err["linear"]


def test_closed_spline_has_no_seam():
    rng = np.random.default_rng(3)
    clicks = _ellipse(12) + rng.normal(0, 1.0, (12, 2))
    loop = spline_resample(clicks, 60, closed=True)
    ring = np.vstack([loop, loop[:2]])
    step = np.hypot(*np.diff(ring, axis=0).T)
    assert np.allclose(step, step.mean(), rtol=0.01)  # even, across the seam too
    turn = np.diff(np.unwrap(np.arctan2(*np.diff(ring, axis=0).T[::-1])))
    seam = turn[-1]  # the turn at the first point, between the last and first segments
    assert turn[:-1].min() - 1e-3 < seam < turn[:-1].max() + 1e-3
    # the same loop clicked from another point is the same curve (periodic, no start bias)
    other = spline_resample(np.roll(clicks, 5, axis=0), 600, closed=True)
    assert _dist_to_poly(loop, other, True).max() < 1e-3


@settings(max_examples=25, deadline=None)
@given(ang=st.floats(-np.pi, np.pi), tx=st.floats(-100, 100), ty=st.floats(-100, 100),
       closed=st.booleans(), sigma=st.sampled_from([0.0, 1.0, 2.0]))
def test_spline_resampling_equivariant(ang, tx, ty, closed, sigma):
    rng = np.random.default_rng(11)
    pts = _ellipse(12) + rng.normal(0, 1.0, (12, 2))
    if not closed:
        pts = pts[:9]
    base = spline_resample(pts, 51, closed, len(pts) * sigma ** 2)
    moved = spline_resample(rotate(pts, ang, (tx, ty)), 51, closed, len(pts) * sigma ** 2)
    assert np.allclose(moved, rotate(base, ang, (tx, ty)), atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(ang=st.floats(-np.pi, np.pi), tx=st.floats(-100, 100), ty=st.floats(-100, 100),
       variant=st.sampled_from(POINT_VARIANTS))
def test_spline_landmarks_equivariant_under_rotation_and_translation(ang, tx, ty, variant):
    # straight finger sides (the σ-scaled TLS of B.2.3 is itself rotation-equivariant only
    # for straight sides; smoothing bends them slightly, so the finger is interpolated)
    rng = np.random.default_rng(11)
    f = finger_clicks()
    n = nail_clicks(n=12) + rng.normal(0, 1.0, (12, 2))
    kw = {"interpolation": "spline", "click_sigma_px": 0.0}
    base = smooth_landmarks(f, n, variant, **kw).points
    moved = smooth_landmarks(rotate(f, ang, (tx, ty)), rotate(n, ang, (tx, ty)), variant,
                             **kw).points
    assert np.allclose(moved, rotate(base, ang, (tx, ty)), atol=1e-5)


@pytest.mark.parametrize("variant", POINT_VARIANTS)
def test_spline_point_counts_and_anchors(variant):
    lm = smooth_landmarks(finger_clicks(), nail_clicks(), variant, interpolation="spline",
                          click_sigma_px=0.0)
    lin = smooth_landmarks(finger_clicks(), nail_clicks(), variant)
    assert lm.points.shape == lin.points.shape
    assert (lm.n_finger, lm.n_nail, lm.finger_segments) == (
        lin.n_finger, lin.n_nail, lin.finger_segments)
    # the same anchors: finger ends on the straight sides, level with each other (cut
    # perpendicular to the axis), the nail loop starting at its most distal point
    if variant != "sides":
        assert lm.finger[0, 0] == pytest.approx(260.0, abs=0.05)
        assert lm.finger[-1, 0] == pytest.approx(140.0, abs=0.05)
        assert lm.finger[0, 1] == pytest.approx(lm.finger[-1, 1], abs=1e-3)
    assert lm.nail[0, 1] == pytest.approx(lm.nail[:, 1].min(), abs=0.3)


def test_spline_bad_clicks_raise_clear_errors():
    f, n = finger_clicks(), nail_clicks()
    kw = {"interpolation": "spline"}
    with pytest.raises(ContourError, match="at least 4"):
        smooth_landmarks(f[:3], n, **kw)
    with pytest.raises(ContourError, match="at least 4"):
        smooth_landmarks(f, n[:3], **kw)
    bow = np.array([[180, 120], [220, 180], [220, 120], [180, 180.0]])
    with pytest.raises(ContourError, match="intersects itself"):
        smooth_landmarks(f, bow, **kw)
    with pytest.raises(ContourError, match="outside the finger"):
        smooth_landmarks(f, n + [400.0, 0.0], **kw)
    with pytest.raises(ContourError, match="1.5"):
        smooth_landmarks(f[(f[:, 1] < 200)], n, **kw)
    with pytest.raises(ContourError, match="no length"):
        smooth_landmarks(f, np.repeat(n[:1], 5, axis=0), **kw)
    with pytest.raises(ContourError, match="unknown interpolation 'cubic'"):
        smooth_landmarks(f, n, interpolation="cubic")


# ----------------------------------------------------------------------------- smoothing_spline

def test_smoothing_spline_follows_jittered_ellipse_and_fingertip():
    rng = np.random.default_rng(7)
    truth = _ellipse(2000)
    errs = {"linear": [], "smoothing_spline": []}
    for _ in range(10):
        clicks = _ellipse(12, phase=rng.uniform(0, 1)) + rng.normal(0, 0.3, (12, 2))
        for m in errs:
            lm = smooth_landmarks(finger_clicks(), clicks, interpolation=m)
            errs[m].append(np.sqrt(np.mean(_dist_to_poly(lm.nail, truth, True) ** 2)))
    assert np.median(errs["smoothing_spline"]) < 0.4 * np.median(errs["linear"])

    def u_curve(t):
        return np.column_stack([200 + 60 * np.cos(t), 400 - 310 * np.sin(t)])
    truth = u_curve(np.linspace(0, np.pi, 4000))
    clicks = u_curve(np.linspace(0, np.pi, 11))
    err = {m: np.sqrt(np.mean(_dist_to_poly(smooth_landmarks(
        clicks, nail_clicks(), interpolation=m).finger, truth, False) ** 2))
        for m in ("linear", "smoothing_spline")}
    assert err["smoothing_spline"] < 0.5 * err["linear"]


def test_smoothing_spline_keeps_sparse_straight_spans_straight():
    # 2 clicks on a long straight side next to a tight corner: the curvature penalty keeps
    # the span straight (FITPACK's residual budget may bend it, the "spline" option's weakness)
    side = np.column_stack([np.full(3, 260.0), [400.0, 250.0, 160.0]])
    a = np.linspace(0, np.pi, 9)[1:-1]
    tip = np.column_stack([200 + 60 * np.cos(a), 150 - 60 * np.sin(a)])
    f = np.vstack([side, [[260.0, 150.0]], tip, [[140.0, 150.0]], side[::-1] * [0, 1] + [140, 0]])
    lm = smooth_landmarks(f, nail_clicks(), interpolation="smoothing_spline")
    on_side = lm.finger[lm.finger[:, 1] > 200]
    assert len(on_side) >= 4
    assert np.abs(np.abs(on_side[:, 0] - 200) - 60).max() < 0.5


def test_smoothing_spline_closed_loop_has_no_seam():
    rng = np.random.default_rng(3)
    clicks = _ellipse(12) + rng.normal(0, 1.0, (12, 2))
    loop = penalised_resample(clicks, 60, closed=True)
    ring = np.vstack([loop, loop[:2]])
    step = np.hypot(*np.diff(ring, axis=0).T)
    assert np.allclose(step, step.mean(), rtol=0.01)
    turn = np.diff(np.unwrap(np.arctan2(*np.diff(ring, axis=0).T[::-1])))
    assert turn[:-1].min() - 1e-3 < turn[-1] < turn[:-1].max() + 1e-3


@settings(max_examples=25, deadline=None)
@given(ang=st.floats(-np.pi, np.pi), tx=st.floats(-100, 100), ty=st.floats(-100, 100),
       variant=st.sampled_from(POINT_VARIANTS))
def test_smoothing_spline_equivariant(ang, tx, ty, variant):
    rng = np.random.default_rng(11)
    f = finger_clicks()
    n = nail_clicks(n=12) + rng.normal(0, 1.0, (12, 2))
    kw = {"interpolation": "smoothing_spline"}
    base = smooth_landmarks(f, n, variant, **kw).points
    moved = smooth_landmarks(rotate(f, ang, (tx, ty)), rotate(n, ang, (tx, ty)), variant,
                             **kw).points
    assert np.allclose(moved, rotate(base, ang, (tx, ty)), atol=1e-4)


@pytest.mark.parametrize("variant", POINT_VARIANTS)
def test_smoothing_spline_counts_and_errors(variant):
    f, n = finger_clicks(), nail_clicks()
    kw = {"interpolation": "smoothing_spline"}
    lm = smooth_landmarks(f, n, variant, **kw)
    lin = smooth_landmarks(f, n, variant)
    assert lm.points.shape == lin.points.shape and lm.finger_segments == lin.finger_segments
    with pytest.raises(ContourError, match="at least 4"):
        smooth_landmarks(f, n[:3], variant, **kw)
    with pytest.raises(ContourError, match="intersects itself"):
        smooth_landmarks(f, np.array([[180, 120], [220, 180], [220, 120], [180, 180.0]]),
                         variant, **kw)
    with pytest.raises(ContourError, match="outside the finger"):
        smooth_landmarks(f, n + [400.0, 0.0], variant, **kw)
