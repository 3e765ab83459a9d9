"""Triangulation of the mean shape and the piecewise-affine warp (§3.4.4, B.4).

The warp of a reference frame is computed once: every reference pixel inside the mesh
gets its triangle's vertex indices and barycentric weights, so the source coordinates of
all pixels for any landmark set are one sparse matrix product, and sampling is one
``cv2.remap``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp

from fingernail.landmarks.contours import point_in_polygon


def _centroids_inside(points: np.ndarray, tri: np.ndarray, poly: np.ndarray) -> np.ndarray:
    return point_in_polygon(points[tri].mean(axis=1), poly)


def _region(shape: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Delaunay triangles of the points ``ring`` (indices, in polygon order) whose
    centroids lie inside that polygon, as indices into ``shape``."""
    from scipy.spatial import Delaunay   # here, not at import: every workflow job imports the AAM (≈ 0.2 s)

    pts = shape[ring]
    tri = Delaunay(pts).simplices
    return ring[tri[_centroids_inside(pts, tri, pts)]]


def triangulate(shape: np.ndarray, n_finger: int,
                finger_segments: tuple[tuple[int, int], ...] | None = None) -> np.ndarray:
    """Triangles ``(T, 3)`` (vertex indices) of a shape, with the two repairs of §3.4.4.

    1. Nail points outside the finger outline (the finger contour closed by the segment
       between its end points) are merged into the outline, between the last and the first
       finger point, in nail order.
    2. Delaunay triangles whose centroid lies outside that outline are dropped.

    For the Sides model (two finger segments, §3.6.3) three regions are triangulated
    separately: the nail loop, and each side closed by the nail arc facing it (between the
    nail points nearest to the side's two ends); only triangles inside each region kept.
    """
    shape = np.asarray(shape, dtype=np.float64)
    n = len(shape)
    nail_idx = np.arange(n_finger, n)
    from scipy.spatial import Delaunay   # here, not at import: every workflow job imports the AAM (≈ 0.2 s)

    tri = Delaunay(shape).simplices
    nail_poly = shape[nail_idx]
    if finger_segments is not None and len(finger_segments) > 1:
        # three regions triangulated separately (§3.6.3): the nail, and each side bounded
        # by the nail arc facing it (between the nail points nearest to the side's ends)
        parts = [_region(shape, nail_idx)]
        for a, b in finger_segments:
            i1, i2 = (int(np.argmin(np.hypot(*(nail_poly - shape[k]).T))) for k in (a, b - 1))
            # the arc from i1 to i2 that does not wrap through the distal point (index 0)
            arc = np.arange(i1, i2 + 1) if i1 <= i2 else np.arange(i1, i2 - 1, -1)
            ring = np.concatenate([np.arange(a, b), nail_idx[arc][::-1]])
            parts.append(_region(shape, ring))
        out = np.vstack(parts)
    else:
        finger_idx = np.arange(n_finger)
        outside = ~point_in_polygon(nail_poly, shape[finger_idx])
        outline = list(finger_idx)
        if outside.any():
            out_idx = nail_idx[outside]
            # order the outside nail points along the nail loop, starting nearest the last
            # finger point
            start = np.argmin(np.hypot(*(shape[out_idx] - shape[n_finger - 1]).T))
            out_idx = np.roll(out_idx, -start)
            outline += list(out_idx)
        out = tri[_centroids_inside(shape, tri, shape[outline])]
    # orient every triangle counter-clockwise in the reference shape
    p = shape[out]
    area = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
            - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    out = out.copy()
    out[area < 0] = out[area < 0][:, [0, 2, 1]]
    return out[np.abs(area) > 1e-12]


def signed_areas(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    p = points[tri]
    return ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
            - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))


@dataclass
class Frame:
    """A reference frame: the mean shape drawn at one pyramid level.

    Attributes
    ----------
    shape
        ``(n, 2)`` reference landmarks in frame pixels.
    size
        ``(H, W)`` of the frame.
    pixels
        ``(m, 2)`` integer ``(x, y)`` of the pixels inside the mesh, raster order.
    tri_of_pixel
        ``(m,)`` triangle index of each pixel.
    weights
        ``(m, 3)`` barycentric weights of each pixel in its triangle.
    """

    shape: np.ndarray
    size: tuple[int, int]
    pixels: np.ndarray
    tri_of_pixel: np.ndarray
    weights: np.ndarray
    triangles: np.ndarray

    def __post_init__(self) -> None:
        m = len(self.pixels)
        self._cols = 1024
        self._rows = -(-m // self._cols)
        verts = self.triangles[self.tri_of_pixel]
        rows = np.repeat(np.arange(m), 3)
        # padded to rows × cols so that the product reshapes straight into a remap map
        self.matrix = sp.csr_matrix(
            (self.weights.ravel().astype(np.float32), (rows, verts.ravel())),
            shape=(self._rows * self._cols, len(self.shape)), dtype=np.float32)

    @property
    def n_pixels(self) -> int:
        return len(self.pixels)

    def mask(self) -> np.ndarray:
        m = np.zeros(self.size, bool)
        m[self.pixels[:, 1], self.pixels[:, 0]] = True
        return m

    def sample(self, image: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
        """Pixel values ``(m, C)`` (float32) of ``image`` warped from ``landmarks``: one
        sparse product for the source coordinates, one ``cv2.remap``."""
        maps = (self.matrix @ np.asarray(landmarks, dtype=np.float32)).reshape(
            self._rows, self._cols, 2)
        # outside the image: 0 (the search does the same)
        out = cv2.remap(image, maps, None, interpolation=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        return out.reshape(self._rows * self._cols, -1)[: self.n_pixels]


def make_frame(shape: np.ndarray, triangles: np.ndarray, margin: float = 1.0) -> Frame:
    """Rasterise a reference shape: translate it to ``margin`` px from the origin and find
    the triangle and barycentric weights of every pixel centre inside the mesh."""
    shape = np.asarray(shape, dtype=np.float64)
    shape = shape - shape.min(axis=0) + margin
    w = int(np.ceil(shape[:, 0].max() + margin)) + 1
    h = int(np.ceil(shape[:, 1].max() + margin)) + 1
    yy, xx = np.mgrid[0:h, 0:w]
    px = np.column_stack([xx.ravel(), yy.ravel()]).astype(np.float64)
    tri_of = np.full(len(px), -1, np.int64)
    wts = np.zeros((len(px), 3))
    eps = 1e-9
    for t, (i, j, k) in enumerate(triangles):  # build time only, not the search loop
        a, b, c = shape[i], shape[j], shape[k]
        lo = np.floor(np.minimum(np.minimum(a, b), c)).astype(int)
        hi = np.ceil(np.maximum(np.maximum(a, b), c)).astype(int)
        sel = ((px[:, 0] >= lo[0]) & (px[:, 0] <= hi[0]) & (px[:, 1] >= lo[1])
               & (px[:, 1] <= hi[1]) & (tri_of < 0))
        idx = np.flatnonzero(sel)
        if idx.size == 0:
            continue
        m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
        uv = np.linalg.solve(m, (px[idx] - a).T).T
        l1, l2 = uv[:, 0], uv[:, 1]
        l0 = 1 - l1 - l2
        inside = (l0 >= -eps) & (l1 >= -eps) & (l2 >= -eps)
        idx = idx[inside]
        tri_of[idx] = t
        wts[idx] = np.column_stack([l0, l1, l2])[inside]
    keep = tri_of >= 0
    return Frame(shape=shape, size=(h, w), pixels=px[keep].astype(np.int64),
                 tri_of_pixel=tri_of[keep], weights=wts[keep], triangles=triangles)
