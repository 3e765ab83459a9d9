"""Snapping landmarks onto image edges (fingernail/edge_snap.py)."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.landmarks.snap import SnapParams, contour_normals, snap_contour, snap_landmarks

CENTRE = np.array([100.0, 90.0])
R = 50.0


def disk_image(radius=R, inner=200, outer=60, ring=None, blur=1.2):
    """A soft-edged bright disk on a dark background (optionally a brighter outer ring)."""
    h = w = 200
    yy, xx = np.mgrid[0:h, 0:w]
    r = np.hypot(xx - CENTRE[0], yy - CENTRE[1])
    cover = lambda rad: np.clip(rad - r + 0.5, 0.0, 1.0)  # noqa: E731 (antialiased: 50 % at r = rad)
    base = outer if ring is None else outer + (ring[1] - outer) * cover(ring[0])
    img = (base + (inner - base) * cover(radius)).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), blur)
    return np.repeat(img[..., None], 3, axis=2).astype(np.uint8)


def circle(n, radius):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return CENTRE + radius * np.column_stack([np.cos(t), np.sin(t)])


def radial_error(pts):
    return np.abs(np.hypot(*(pts - CENTRE).T) - R)


def test_normals_are_unit_and_perpendicular():
    pts = circle(40, 30.0)
    n = contour_normals(pts, closed=True)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    radial = (pts - CENTRE) / 30.0
    np.testing.assert_allclose(np.abs((n * radial).sum(1)), 1.0, atol=0.01)   # along the radius


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-4.0, 4.0), min_size=32, max_size=32))
def test_points_scattered_across_an_edge_snap_back_onto_it(radial_offsets):
    img = disk_image()
    t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    u = np.column_stack([np.cos(t), np.sin(t)])
    pts = CENTRE + (R + np.asarray(radial_offsets))[:, None] * u
    snapped, moved = snap_contour(img.astype(np.float32), pts, True, SnapParams(radius_px=6.0, blur_px=0.0))
    assert radial_error(snapped).max() < 0.35
    assert np.all(np.abs(moved) <= 6.0)


def test_the_nearest_edge_wins_over_a_stronger_one_further_out():
    # the clicked edge (disk, step 160→100) and, 5 px outside, a stronger one (100→0)
    img = disk_image(inner=160, outer=0, ring=(R + 5, 100))
    pts = circle(36, R + 1.5)
    snapped, _ = snap_landmarks(img, pts, 0, SnapParams(radius_px=6.0))
    assert np.median(radial_error(snapped)) < 0.3


def test_no_edge_in_reach_leaves_points_alone_and_radius_zero_is_identity():
    img = disk_image()
    far = circle(24, R - 15)                       # 15 px inside: nothing within 6 px
    out, moved = snap_landmarks(img, far, 0, SnapParams(radius_px=6.0))
    np.testing.assert_array_equal(out, far)
    assert not moved.any()
    pts = circle(24, R + 2)
    out, moved = snap_landmarks(img, pts, 0, SnapParams())
    np.testing.assert_array_equal(out, pts)


def test_finger_segments_and_nail_are_snapped_separately():
    img = disk_image()
    arc_a = circle(40, R + 2)[:8]                  # two separate open "finger" sides …
    arc_b = circle(40, R - 2)[20:28]
    nail = circle(20, R + 1)                       # … and a closed loop
    pts = np.vstack([arc_a, arc_b, nail])
    out, _ = snap_landmarks(img, pts, 16, SnapParams(radius_px=5.0), finger_segments=((0, 8), (8, 16)))
    assert radial_error(out).max() < 0.35
    # treated as one polyline, the jump between the sides would give wrong normals at the seam
    with pytest.raises(ValueError, match="n_finger"):
        snap_landmarks(img, pts, 99, SnapParams(radius_px=5.0))


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError):
        SnapParams(radius_px=-1)
    with pytest.raises(ValueError, match="two steps"):
        SnapParams(radius_px=0.3, step_px=0.25)


def test_landmark_table_snaps_and_records_the_move(tmp_path):
    from fingernail.io.annotations import Annotation
    from fingernail.landmarks.table import smooth_landmarks_table

    img = disk_image()
    # a "finger" open arc over the top of the disk and a "nail" loop inside it — clicked 2 px off
    t = np.linspace(np.pi * 1.1, np.pi * 1.9, 15)
    finger = CENTRE + (R + 2) * np.column_stack([np.cos(t), np.sin(t)])
    finger = np.vstack([finger[0] + [0, 80], finger, finger[-1] + [0, 80]])
    nail = circle(14, R - 25)
    a = Annotation(image="000001.png", finger=finger, nail=nail, annotator="test")
    with pytest.raises(ValueError, match="needs the annotated images"):
        smooth_landmarks_table({1: a}, "75", snap_radius_px=6.0)
    plain = smooth_landmarks_table({1: a}, "75")
    snapped = smooth_landmarks_table({1: a}, "75", images={1: img}, snap_radius_px=6.0)
    assert plain["snap_rms_px"].iloc[0] == 0.0 and snapped["snap_rms_px"].iloc[0] > 0.5
    p0 = np.reshape(plain["points"].iloc[0], (-1, 2))
    p1 = np.reshape(snapped["points"].iloc[0], (-1, 2))
    top = (p0[:, 1] < CENTRE[1] - 20) & (np.hypot(*(p0 - CENTRE).T) > R - 5)   # on the disk's arc
    assert radial_error(p1[top]).mean() < 0.5 * radial_error(p0[top]).mean()
