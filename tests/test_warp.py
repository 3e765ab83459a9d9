"""Triangulation and the piecewise-affine warp (§3.4.4)."""

from __future__ import annotations

import numpy as np
import pytest

from fingernail.aam.warp import make_frame, signed_areas, triangulate
from fingernail.landmarks.contours import point_in_polygon, smooth_landmarks
from test_contours import finger_clicks, nail_clicks


@pytest.fixture(scope="module")
def standard():
    return smooth_landmarks(finger_clicks(), nail_clicks())


def ramp_image(h, w):
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.dstack([0.5 * xx + 0.25 * yy, 100 + 0.1 * xx - 0.3 * yy, 50 + 0.2 * yy])


def test_triangulation_drops_triangles_outside_the_finger():
    # a finger with a waist (concave sides), so its convex hull is not the finger
    f = finger_clicks()
    side = (f[:, 1] > 150) & (f[:, 1] < 400)
    f[side, 0] -= np.sign(f[side, 0] - 200) * 12 * np.sin(np.pi * (f[side, 1] - 150) / 250)
    standard = smooth_landmarks(f, nail_clicks())
    pts = standard.points
    tri = triangulate(pts, standard.n_finger)
    cent = pts[tri].mean(axis=1)
    assert point_in_polygon(cent, pts[: standard.n_finger]).all()
    # the U shape is not convex: plain Delaunay has triangles the repair removed
    from scipy.spatial import Delaunay
    assert len(Delaunay(pts).simplices) > len(tri)
    assert (signed_areas(pts, tri) > 0).all()
    assert set(np.unique(tri)) == set(range(len(pts)))


def test_nail_points_outside_the_finger_join_the_outline(standard):
    pts = standard.points.copy()
    nail = pts[standard.n_finger:]
    # push the proximal part of the nail beyond the finger's cut end
    low = nail[:, 1] > nail[:, 1].max() - 15
    nail[low, 1] += 60
    tri = triangulate(pts, standard.n_finger)
    used = set(np.unique(tri))
    assert set(range(standard.n_finger, len(pts))) <= used


def test_sides_triangulation_keeps_nail_and_side_regions():
    lm = smooth_landmarks(finger_clicks(), nail_clicks(), "sides")
    tri = triangulate(lm.points, lm.n_finger, lm.finger_segments)
    side = np.zeros(len(lm.points), int)
    side[0:5], side[5:10] = 1, 2
    for t in tri:
        sides = set(side[t]) - {0}
        assert len(sides) <= 1  # never bridges the two sides across the nail


def test_barycentric_weights(standard):
    tri = triangulate(standard.points, standard.n_finger)
    f = make_frame(standard.points * 0.5, tri)
    assert np.allclose(f.weights.sum(axis=1), 1.0)
    assert (f.weights >= -1e-9).all()
    mask = f.mask()
    assert mask.sum() == f.n_pixels
    # raster order
    order = f.pixels[:, 1] * f.size[1] + f.pixels[:, 0]
    assert (np.diff(order) > 0).all()


def test_warp_to_own_shape_is_identity(standard):
    tri = triangulate(standard.points, standard.n_finger)
    f = make_frame(standard.points * 0.4, tri)
    rng = np.random.default_rng(0)
    h, w = f.size
    img = rng.uniform(0, 255, (h + 5, w + 5, 3)).astype(np.float32)
    out = f.sample(img, f.shape)
    assert np.allclose(out, img[f.pixels[:, 1], f.pixels[:, 0]], atol=1e-2)


def test_warp_of_a_similarity_moved_shape_follows_the_motion(standard):
    tri = triangulate(standard.points, standard.n_finger)
    f = make_frame(standard.points * 0.4, tri)
    img = ramp_image(300, 300)
    ang, s, t = 0.3, 1.2, np.array([40.3, 25.7])
    c, sn = np.cos(ang), np.sin(ang)
    a = s * np.array([[c, -sn], [sn, c]])
    moved = f.shape @ a.T + t
    out = f.sample(img, moved)
    src = f.pixels @ a.T + t
    # a linear ramp is reproduced exactly by bilinear interpolation
    expected = ramp_image(300, 300)  # evaluate the ramp at the source points
    ex = np.column_stack([0.5 * src[:, 0] + 0.25 * src[:, 1],
                          100 + 0.1 * src[:, 0] - 0.3 * src[:, 1], 50 + 0.2 * src[:, 1]])
    assert np.allclose(out, ex, atol=2e-2)
    _ = expected
