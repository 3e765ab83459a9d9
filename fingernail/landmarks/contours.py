"""Hand-clicked finger and nail contours -> smoothed landmarks (dissertation §3.4.2, B.2,
B.7.1, §3.6.3).

The finger contour is an open polyline around the outside edge of the finger, the nail
contour a closed loop along the nail edge. Smoothing (§3.4.2):

1. arc-length linear interpolation of both to 51 points (B.1–B.5; the nail loop closed by
   repeating its first point, the repeat dropped afterwards);
2. finger angle θ_f = mean of the total-least-squares angles of the first ("right") and
   last ("left") thirds of the finger contour, with the 1.5π wrap correction (B.2.3–B.2.4);
3. most distal nail point = zero crossing of the perpendicular coordinate through the nail
   centroid on the distal side (eq. 3.1, B.6); the nail re-interpolated starting there;
4. L_n = distance between the two nail crossings;
5. finger contour cut by the line perpendicular to the finger axis 1.5·L_n proximal of its
   most distal point (eq. 3.2), the proximal part dropped;
6. final resampling (30 finger + 45 nail points for the standard 75).

Interpolation (``interpolation=``): ``"linear"`` is the dissertation's (B.1–B.5) and the
default. ``"spline"`` is our option: a cubic spline parametrised by arc length (periodic for
the nail loop), used at step 1 (a smoothing spline through the clicks, s = m·σ²) and at
step 6 (an interpolating spline through the already smooth points); everything else is
identical. Why: straight segments between 10–25 sparse clicks cut the corners of the curved
nail and fingertip, a systematic inward bias of the landmarks that jitter does not average out.
``"smoothing_spline"`` differs from ``"spline"`` only at step 1: a curvature-penalised cubic
smoothing spline per coordinate against arc length (Reinsch; λ by generalised
cross-validation, scipy ``make_smoothing_spline``; the nail loop wrapped over three periods).
Why: FITPACK's residual budget ``s`` can be spent between sparse clicks on the straight finger
sides (bulges of several px, measured with scripts/bench_aam.py); a curvature penalty keeps
those spans straight and needs no click-scatter parameter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingernail.vocab import POINT_VARIANTS

N_INITIAL = 51  # §3.4.2: both contours first interpolated to 51 points
SIDE_POINTS = 5  # §3.6.3: 5 points along each side of the finger
INTERPOLATIONS = ("linear", "spline", "smoothing_spline")
# spline option: expected click scatter across the edge (the simulated annotator's 1–2 px,
# fingernail/acquisition/sim/annotator.py); along-edge scatter only slides along the curve
CLICK_SIGMA_PX = 1.5
SPLINE_OVERSAMPLE = 16  # dense evaluation per output point, for even arc-length spacing


class ContourError(ValueError):
    """Clicked contours that cannot be smoothed; the message says what is wrong."""


@dataclass(frozen=True)
class Landmarks:
    """Smoothed landmarks of one image.

    Attributes
    ----------
    points
        ``(n, 2)`` ``(x, y)``: the finger landmarks first, then the nail landmarks.
    n_finger, n_nail
        How many of each.
    variant
        One of :data:`POINT_VARIANTS`.
    finger_segments
        ``(start, stop)`` index ranges of the finger polylines in ``points``: one
        ``((0, n_finger),)`` for the point-density variants, two (right side, left side)
        for ``"sides"``.
    """

    points: np.ndarray
    n_finger: int
    n_nail: int
    variant: str
    finger_segments: tuple[tuple[int, int], ...]

    @property
    def finger(self) -> np.ndarray:
        return self.points[: self.n_finger]

    @property
    def nail(self) -> np.ndarray:
        return self.points[self.n_finger:]


def variant_counts(points: str) -> tuple[int, int]:
    """``(n_finger, n_nail)`` of a point variant.

    B.7.1: finger:nail about 2:3 with at least 3 each (75 -> 30+45, 50 -> 20+30,
    25 -> 10+15, 15 -> 6+9, 6 -> 3+3); ``"sides"`` -> 2·5 side points + 45 nail points.
    """
    if points == "sides":
        return 2 * SIDE_POINTS, 45
    if points not in POINT_VARIANTS:
        raise ContourError(f"unknown point variant {points!r}; expected one of {POINT_VARIANTS}")
    n = int(points)
    nf = max(3, int(round(0.4 * n)))
    return nf, n - nf


# ----------------------------------------------------------------------------- interpolation

def interp_open(pts: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced in arc length along an open polyline (B.1–B.5)."""
    pts = np.asarray(pts, dtype=np.float64)
    d = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], d > 0])  # repeated clicks carry no arc length
    pts, t = pts[keep], np.concatenate([[0.0], np.cumsum(d[d > 0])])
    if len(pts) < 2:
        raise ContourError("contour has no length (all points coincide)")
    tj = np.linspace(0.0, t[-1], n)
    return np.column_stack([np.interp(tj, t, pts[:, 0]), np.interp(tj, t, pts[:, 1])])


def interp_closed(pts: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced around a closed loop starting at its first point
    (B.2.1: the first point repeated at the end, ``n + 1`` points, the repeat dropped)."""
    pts = np.asarray(pts, dtype=np.float64)
    return interp_open(np.vstack([pts, pts[:1]]), n + 1)[:-1]


def _distinct(pts: np.ndarray, closed: bool) -> np.ndarray:
    """Drop points repeating their predecessor (and, when closed, a last point repeating
    the first): they carry no arc length and the spline parameter must increase."""
    d = np.hypot(*np.diff(pts, axis=0).T)
    pts = pts[np.concatenate([[True], d > 0])]
    if closed and len(pts) > 1 and np.array_equal(pts[-1], pts[0]):
        pts = pts[:-1]
    return pts


def spline_resample(pts: np.ndarray, n: int, closed: bool, smoothing: float = 0.0) -> np.ndarray:
    """``n`` points evenly spaced in arc length along a cubic spline through ``pts``.

    The spline (scipy ``splprep``) is parametrised by cumulative chord length, periodic
    (``per=1``) when ``closed``; ``smoothing`` is FITPACK's ``s`` (sum of squared residuals
    allowed; 0 interpolates). Even spacing is along the spline itself: it is evaluated at
    ``SPLINE_OVERSAMPLE·n`` parameters and that dense polyline resampled linearly. The
    first output point is the spline at the first input point; an open spline ends at the
    spline at the last. Cubic where the points allow it (at least 4 distinct), lower
    degree otherwise.
    """
    pts = _distinct(np.asarray(pts, dtype=np.float64), closed)
    if len(pts) < 2:
        raise ContourError("contour has no length (all points coincide)")
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ring, axis=0).T))])
    k = min(3, len(pts) - 1)
    from scipy.interpolate import splev, splprep   # here, not at import (≈ 0.15 s per workflow job)

    tck, _ = splprep(ring.T, u=u, k=k, s=smoothing, per=int(closed), quiet=1)
    dense = np.column_stack(splev(np.linspace(0.0, u[-1], SPLINE_OVERSAMPLE * n + 1), tck))
    if closed:
        dense[-1] = dense[0]  # the periodic spline returns to its start: no seam
        return interp_closed(dense[:-1], n)
    return interp_open(dense, n)


def penalised_resample(pts: np.ndarray, n: int, closed: bool) -> np.ndarray:
    """``n`` points evenly spaced in arc length along a curvature-penalised cubic smoothing
    spline through ``pts`` (x and y each against cumulative chord length; λ chosen by GCV).

    A closed loop is wrapped over three periods and the middle one kept (the smoothing
    spline has no periodic form in scipy; the wrap makes the seam a regular interior point).
    The coordinates are those along the principal axes of the points (rotation equivariance
    of the per-coordinate λ; ambiguous only for isotropic point sets).
    Fewer than 5 distinct points: the interpolating spline of :func:`spline_resample`.
    """
    pts = _distinct(np.asarray(pts, dtype=np.float64), closed)
    if len(pts) < 5:  # make_smoothing_spline needs 5
        return spline_resample(pts, n, closed, 0.0)
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ring, axis=0).T))])
    length = u[-1]
    if closed:
        u = np.concatenate([u[:-1] - length, u[:-1], u[:-1] + length])
        pts = np.vstack([pts, pts, pts])
    # smoothed in the principal-axis frame of the points, so that the per-coordinate GCV
    # choice of λ (and hence the result) does not depend on the image orientation
    centre = pts.mean(axis=0)
    axes = np.linalg.eigh(np.cov((pts - centre).T))[1]
    local = (pts - centre) @ axes
    t = np.linspace(0.0, length, SPLINE_OVERSAMPLE * n + 1)
    from scipy.interpolate import make_smoothing_spline   # here, not at import (≈ 0.15 s per job)

    dense = np.column_stack([make_smoothing_spline(u, local[:, d])(t) for d in (0, 1)])
    dense = dense @ axes.T + centre
    if closed:
        return interp_closed(dense[:-1], n)
    return interp_open(dense, n)


def _drop_near_ends(pts: np.ndarray, closed: bool, frac: float = 0.5) -> np.ndarray:
    """Drop a vertex lying closer than ``frac`` of the median spacing to an end point.

    The crossing points prepended/appended at steps 3 and 5 sit on a chord next to a
    vertex of the 51-point contour; an interpolating spline through such a near pair
    would kink. Only for the spline option (the linear one keeps every vertex).
    """
    if len(pts) < 6:
        return pts
    d = np.hypot(*np.diff(pts, axis=0).T)
    gap = frac * np.median(d)
    keep = np.ones(len(pts), dtype=bool)
    keep[1] = d[0] >= gap
    if closed:
        keep[-1] = np.hypot(*(pts[-1] - pts[0])) >= gap
    else:
        keep[-2] = d[-1] >= gap
    return pts[keep]


def resample(pts: np.ndarray, n: int, closed: bool, interpolation: str = "linear",
             smoothing: float = 0.0) -> np.ndarray:
    """``n`` points evenly spaced in arc length: :func:`interp_open`/:func:`interp_closed`
    for ``"linear"``, :func:`spline_resample` for ``"spline"`` (``smoothing`` = FITPACK's
    ``s``), :func:`penalised_resample` for ``"smoothing_spline"`` (``smoothing`` unused)."""
    if interpolation == "linear":
        return interp_closed(pts, n) if closed else interp_open(pts, n)
    if interpolation == "spline":
        return spline_resample(pts, n, closed, smoothing)
    if interpolation == "smoothing_spline":
        return penalised_resample(pts, n, closed)
    raise ContourError(f"unknown interpolation {interpolation!r}; expected one of "
                       f"{INTERPOLATIONS}")


# ----------------------------------------------------------------------------- angles

def tls_angle(pts: np.ndarray) -> float:
    """Angle of a series of points with the positive x-axis (B.2.3–B.2.4).

    The independent variable is the coordinate with the larger range (B.7–B.8); the line
    is a total-least-squares fit of the σ-scaled coordinates (B.9–B.15). Choice: the
    differences of B.2.3 are taken last minus first (signed), so that ``atan2`` gives the
    direction in which the points run (``max − min`` would lose it).
    """
    pts = np.asarray(pts, dtype=np.float64)
    x, y = pts[:, 0], pts[:, 1]
    swap = np.ptp(x) <= np.ptp(y)
    u, v = (y, x) if swap else (x, y)  # u independent, v dependent
    su, sv = u.std(), v.std()
    if su == 0:
        raise ContourError("cannot estimate the finger angle: a side has no extent")
    if sv <= 1e-9 * su:  # straight along the independent axis (σ-scaling would amplify round-off)
        slope, icpt = 0.0, float(v[0])
    else:
        c = np.column_stack([u / su, np.ones_like(u), v / sv])
        vt = np.linalg.svd(c, full_matrices=False)[2]
        vmat = vt.T
        if abs(vmat[2, 2]) < 1e-15:
            raise ContourError("cannot estimate the finger angle: degenerate side")
        a1, a0 = -vmat[:2, 2] / vmat[2, 2]  # B.13
        slope, icpt = a1 * sv / su, a0 * sv  # B.14–B.15
    du = u[-1] - u[0]
    dv = (slope * u[-1] + icpt) - (slope * u[0] + icpt)
    dx, dy = (dv, du) if swap else (du, dv)
    return float(np.arctan2(dy, dx))


def finger_angle(finger: np.ndarray) -> float:
    """θ_f from a (51-point) finger contour (§3.4.2.1).

    The first third ("right" side) is taken in click order and the last third ("left"
    side) reversed, so that both run towards the fingertip; if their angles differ by more
    than 1.5π the positive one is reduced by 2π before averaging.
    """
    n3 = len(finger) // 3
    th_r = tls_angle(finger[:n3])
    th_l = tls_angle(finger[-n3:][::-1])
    if abs(th_r - th_l) > 1.5 * np.pi:
        if th_r > th_l:
            th_r -= 2 * np.pi
        else:
            th_l -= 2 * np.pi
    return 0.5 * (th_r + th_l)


# ----------------------------------------------------------------------------- crossings

def _frame(pts: np.ndarray, origin: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Parallel and perpendicular coordinates in the frame rotated by ``theta`` about
    ``origin`` (eq. 3.1)."""
    d = pts - origin
    c, s = np.cos(theta), np.sin(theta)
    return d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c


def zero_crossings(pts: np.ndarray, origin: np.ndarray, theta: float,
                   closed: bool) -> list[tuple[int, float, np.ndarray]]:
    """Where a polyline crosses the line through ``origin`` at angle ``theta``.

    Returns ``(i, x_par, point)`` for each consecutive pair ``(i, i+1)`` (``(n−1, 0)``
    included when ``closed``) whose perpendicular coordinates change sign; ``x_par`` is the
    parallel coordinate at the crossing (B.6) and ``point`` its image position.
    """
    par, perp = _frame(pts, origin, theta)
    n = len(pts)
    i = np.arange(n if closed else n - 1)
    j = (i + 1) % n
    # a vertex exactly on the line counts as the positive side: one crossing, not two
    hit = (perp[i] >= 0) != (perp[j] >= 0)
    out = []
    for k in np.flatnonzero(hit):
        a, b = i[k], j[k]
        w = 0.0 if perp[b] == perp[a] else -perp[a] / (perp[b] - perp[a])  # B.6
        x_par = par[a] + w * (par[b] - par[a])
        out.append((int(a), float(x_par), pts[a] + w * (pts[b] - pts[a])))
    return out


def _segments_intersect(poly: np.ndarray) -> bool:
    """Whether a closed polygon intersects itself (non-adjacent edges cross)."""
    p = poly
    q = np.roll(poly, -1, axis=0)
    n = len(p)
    i, j = np.triu_indices(n, k=2)
    adj = (i == 0) & (j == n - 1)
    i, j = i[~adj], j[~adj]

    def orient(a, b, c):
        return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                       - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    o1 = orient(p[i], q[i], p[j])
    o2 = orient(p[i], q[i], q[j])
    o3 = orient(p[j], q[j], p[i])
    o4 = orient(p[j], q[j], q[i])
    return bool(np.any((o1 * o2 < 0) & (o3 * o4 < 0)))


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def point_in_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule test of points ``(k, 2)`` against a closed polygon ``(n, 2)``."""
    pts = np.atleast_2d(pts)
    x, y = pts[:, 0:1], pts[:, 1:2]
    x0, y0 = poly[:, 0][None], poly[:, 1][None]
    x1, y1 = np.roll(poly[:, 0], -1)[None], np.roll(poly[:, 1], -1)[None]
    cond = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(cond & (x < xc), axis=1) % 2 == 1


# ----------------------------------------------------------------------------- smoothing

def _check_clicks(pts: np.ndarray, name: str) -> np.ndarray:
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ContourError(f"{name} clicks must be (n, 2), got shape {pts.shape}")
    if len(pts) < 4:
        raise ContourError(f"{name} contour has {len(pts)} points; at least 4 are needed")
    if not np.all(np.isfinite(pts)):
        raise ContourError(f"{name} contour contains non-finite coordinates")
    return pts


def check_clicks(finger_clicks: np.ndarray, nail_clicks: np.ndarray, size: tuple[int, int] | None = None) -> None:
    """The checks clicked contours must pass before smoothing (and in an annotation tool).

    At least 4 finite points per contour, every point inside the ``size`` = (width, height)
    image when given, a nail loop that does not cross itself, and the nail's clicks inside
    the finger contour (closed by the segment between its ends).

    Raises
    ------
    ContourError
        Saying which check failed.
    """
    finger = _check_clicks(finger_clicks, "finger")
    nail = _check_clicks(nail_clicks, "nail")
    if size is not None:
        w, h = size
        for name, pts in (("finger", finger), ("nail", nail)):
            out = (pts[:, 0] < -0.5) | (pts[:, 0] > w - 0.5) | (pts[:, 1] < -0.5) | (pts[:, 1] > h - 0.5)
            if out.any():
                x, y = pts[int(np.argmax(out))]
                raise ContourError(f"{name} point ({x:g}, {y:g}) lies outside the {w}×{h} image")
    if _segments_intersect(nail):
        raise ContourError("nail contour intersects itself")
    if not point_in_polygon(nail.mean(axis=0), finger)[0]:
        raise ContourError("nail lies outside the finger contour")


@dataclass(frozen=True)
class _Initial:
    """Step 1: both contours at :data:`N_INITIAL` points, and the nail's centroid."""

    finger: np.ndarray    # (51, 2) open, in click order
    nail: np.ndarray      # (51, 2) closed, first point not repeated
    centroid: np.ndarray  # (2,)


@dataclass(frozen=True)
class _NailAxis:
    """Steps 3–4: where the finger axis through the nail centroid crosses the nail."""

    loop: np.ndarray      # the nail loop starting at its most distal point
    distal: np.ndarray    # (2,) most distal crossing
    proximal: np.ndarray  # (2,) most proximal crossing
    length: float         # L_n, distance between the two


def _initial_contours(finger_clicks: np.ndarray, nail_clicks: np.ndarray, interpolation: str,
                      click_sigma_px: float) -> _Initial:
    """Step 1: resample both click sets to :data:`N_INITIAL` points and check the nail lies
    inside the finger.

    Parameters
    ----------
    finger_clicks, nail_clicks
        Checked clicks (:func:`_check_clicks`).
    interpolation
        One of :data:`INTERPOLATIONS`.
    click_sigma_px
        Expected click scatter; ``"spline"`` spends ``m·click_sigma_px²`` of residuals on
        ``m`` clicks.

    Returns
    -------
    _Initial

    Raises
    ------
    ContourError
        A contour without length, or the nail centroid outside the finger.
    """
    finger = resample(finger_clicks, N_INITIAL, False, interpolation,
                      len(finger_clicks) * click_sigma_px ** 2)
    nail = resample(nail_clicks, N_INITIAL, True, interpolation,
                    len(nail_clicks) * click_sigma_px ** 2)
    centroid = nail.mean(axis=0)
    # the finger contour is closed by the segment between its end points
    if not point_in_polygon(centroid, finger)[0]:
        raise ContourError("nail lies outside the finger contour")
    return _Initial(finger, nail, centroid)


def _same_sense(nail: np.ndarray, finger: np.ndarray) -> np.ndarray:
    """The nail loop turned, if need be, to run in the finger contour's rotational sense.

    Parameters
    ----------
    nail
        ``(n, 2)`` closed loop.
    finger
        ``(m, 2)`` open contour, closed by the segment between its ends.

    Returns
    -------
    numpy.ndarray
        ``nail``, or its reverse keeping the first point: annotators clicking the nail either
        way round then give corresponding landmarks.
    """
    if np.sign(_signed_area(nail)) != np.sign(_signed_area(finger)):
        return np.vstack([nail[:1], nail[1:][::-1]])
    return nail


def _nail_axis(nail: np.ndarray, centroid: np.ndarray, theta: float) -> _NailAxis:
    """Steps 3–4: the nail's distal and proximal crossings of the finger axis (eq. 3.1),
    the loop restarted at the distal one, and L_n.

    Parameters
    ----------
    nail
        ``(n, 2)`` closed loop in the finger's rotational sense.
    centroid
        The nail centroid the axis runs through.
    theta
        Finger angle θ_f.

    Returns
    -------
    _NailAxis

    Raises
    ------
    ContourError
        The axis does not cross the nail on both sides of the centroid.
    """
    cross = zero_crossings(nail, centroid, theta, closed=True)
    distal = [c for c in cross if c[1] > 0]
    proximal = [c for c in cross if c[1] < 0]
    if not distal or not proximal:
        raise ContourError("the finger axis through the nail centroid does not cross the "
                           "nail contour on both sides (no zero crossing)")
    d_i, _, p_dist = max(distal, key=lambda c: c[1])
    _, _, p_prox = min(proximal, key=lambda c: c[1])
    loop = np.vstack([p_dist, nail[d_i + 1:], nail[: d_i + 1]])
    return _NailAxis(loop, p_dist, p_prox, float(np.hypot(*(p_dist - p_prox))))


def _fingertip(finger: np.ndarray, theta: float) -> np.ndarray:
    """The most distal crossing of the finger contour by the finger axis through its mean.

    Parameters
    ----------
    finger
        ``(m, 2)`` open contour.
    theta
        Finger angle θ_f.

    Returns
    -------
    numpy.ndarray
        ``(2,)`` the fingertip point step 5 measures 1.5·L_n from.

    Raises
    ------
    ContourError
        The axis does not cross the contour distally.
    """
    fcross = zero_crossings(finger, finger.mean(axis=0), theta, closed=False)
    tips = [c for c in fcross if c[1] > 0]
    if not tips:
        raise ContourError("the finger axis does not cross the finger contour distally")
    return max(tips, key=lambda c: c[1])[2]


def _across(finger: np.ndarray, origin: np.ndarray, theta: float,
            message: str) -> tuple[tuple[int, float, np.ndarray], tuple[int, float, np.ndarray]]:
    """The two outermost crossings of the finger contour by the line across the finger
    (perpendicular to θ_f) through ``origin``.

    Parameters
    ----------
    finger
        ``(m, 2)`` open contour.
    origin
        A point of the line.
    theta
        Finger angle θ_f.
    message
        The error's message when the line does not cross both sides.

    Returns
    -------
    right, left
        The crossings ``(i, x_par, point)`` of :func:`zero_crossings` with the smallest and
        the largest segment index ``i``: the first and the last clicked side.

    Raises
    ------
    ContourError
        Fewer than two crossings.
    """
    cr = zero_crossings(finger, origin, theta + np.pi / 2, closed=False)
    if len(cr) < 2:
        raise ContourError(message)
    return min(cr, key=lambda c: c[0]), max(cr, key=lambda c: c[0])


def _finger_sides(finger: np.ndarray, proximal: np.ndarray, centroid: np.ndarray,
                  theta: float) -> tuple[np.ndarray, np.ndarray]:
    """``"sides"`` (§3.6.3): the two finger sides between the lines across the finger
    through the nail's proximal crossing and through its centroid.

    Parameters
    ----------
    finger
        ``(51, 2)`` open contour.
    proximal, centroid
        The nail's proximal axis crossing and its centroid.
    theta
        Finger angle θ_f.

    Returns
    -------
    right, left
        Polylines from the proximal line to the centroid line on the first clicked side,
        and from the centroid line to the proximal line on the other.

    Raises
    ------
    ContourError
        A line across does not cross both sides.
    """
    message = "a line across the finger through the nail does not cross both finger sides"
    (rp_i, _, rp), (lp_i, _, lp) = _across(finger, proximal, theta, message)
    (rc_i, _, rc), (lc_i, _, lc) = _across(finger, centroid, theta, message)
    right = np.vstack([rp, finger[rp_i + 1: rc_i + 1], rc])
    left = np.vstack([lc, finger[lc_i + 1: lp_i + 1], lp])
    return right, left


def _cut_finger(finger: np.ndarray, tip: np.ndarray, length_n: float, theta: float) -> np.ndarray:
    """Step 5 (eq. 3.2): the finger contour distal of the line across the finger 1.5·L_n
    proximal of the fingertip.

    Parameters
    ----------
    finger
        ``(51, 2)`` open contour.
    tip
        The fingertip (:func:`_fingertip`).
    length_n
        L_n.
    theta
        Finger angle θ_f.

    Returns
    -------
    numpy.ndarray
        The kept part, from the crossing on the first clicked side to the one on the other.

    Raises
    ------
    ContourError
        The contour does not reach that line on both sides.
    """
    p_e = tip - 1.5 * length_n * np.array([np.cos(theta), np.sin(theta)])
    (a_i, _, pa), (b_i, _, pb) = _across(
        finger, p_e, theta, f"finger contour does not reach 1.5·L_n = {1.5 * length_n:.1f} px "
        "proximal of the fingertip on both sides")
    return np.vstack([pa, finger[a_i + 1: b_i + 1], pb])


def _final_points(finger_parts: list[np.ndarray], counts: list[int], nail_loop: np.ndarray, n_nail: int,
                  spline: bool) -> np.ndarray:
    """Step 6: each finger polyline and the nail loop resampled to their landmark counts.

    Parameters
    ----------
    finger_parts
        Open finger polylines (the cut contour, or the two sides).
    counts
        Landmarks per polyline.
    nail_loop
        Closed nail loop starting at its most distal point.
    n_nail
        Nail landmarks.
    spline
        Whether the spline options are in use: then an interpolating spline (the 51-point
        contours are already smooth), and the vertex next to each prepended/appended crossing
        dropped where it would make the spline kink (:func:`_drop_near_ends`).

    Returns
    -------
    numpy.ndarray
        ``(sum(counts) + n_nail, 2)``: the finger polylines in order, then the nail.
    """
    final = "spline" if spline else "linear"
    if spline:
        finger_parts = [_drop_near_ends(p, False) for p in finger_parts]
        nail_loop = _drop_near_ends(nail_loop, True)
    return np.vstack([resample(p, n, False, final) for p, n in zip(finger_parts, counts, strict=True)]
                     + [resample(nail_loop, n_nail, True, final)])


def smooth_landmarks(finger_clicks: np.ndarray, nail_clicks: np.ndarray,
                     points: str = "75", interpolation: str = "linear",
                     click_sigma_px: float = CLICK_SIGMA_PX) -> Landmarks:
    """Smoothed landmarks from the clicked contours of one image (§3.4.2).

    Parameters
    ----------
    finger_clicks
        ``(m, 2)`` open polyline around the outside edge of the finger, starting at the
        proximal end of one side.
    nail_clicks
        ``(k, 2)`` closed loop along the nail edge (first point not repeated).
    points
        Variant: ``"75"`` (30 finger + 45 nail, the standard), ``"50"``, ``"25"``,
        ``"15"``, ``"6"`` (B.7.1) or ``"sides"`` (§3.6.3).
    interpolation
        ``"linear"`` (the dissertation's, B.1–B.5), ``"spline"`` (cubic spline in arc
        length at steps 1 and 6) or ``"smoothing_spline"`` (curvature-penalised at step 1,
        as ``"spline"`` at step 6); see the module docstring.
    click_sigma_px
        ``"spline"`` only: expected scatter of the clicks across the edge; the smoothing
        spline through ``m`` clicks may leave residuals summing to ``s = m·click_sigma_px²``.

    Returns
    -------
    Landmarks
        Finger landmarks from the first clicked side to the last, then the nail loop
        starting at its most distal point. Choice: the nail loop is put in the same
        rotational sense as the finger contour (so that annotators clicking either way
        give corresponding landmarks).

    Raises
    ------
    ContourError
        Fewer than 4 points on a contour, a self-intersecting nail loop, a nail outside
        the finger, no zero crossing, a finger contour too short to cut at 1.5·L_n, or an
        unknown variant or interpolation.
    """
    if interpolation not in INTERPOLATIONS:
        raise ContourError(f"unknown interpolation {interpolation!r}; expected one of "
                           f"{INTERPOLATIONS}")
    finger_clicks = _check_clicks(finger_clicks, "finger")
    nail_clicks = _check_clicks(nail_clicks, "nail")
    if _segments_intersect(nail_clicks):
        raise ContourError("nail contour intersects itself")
    nf, nn = variant_counts(points)
    spline = interpolation != "linear"

    initial = _initial_contours(finger_clicks, nail_clicks, interpolation, click_sigma_px)  # step 1
    finger = initial.finger
    theta = finger_angle(finger)  # step 2
    nail = _nail_axis(_same_sense(initial.nail, finger), initial.centroid, theta)  # steps 3–4
    # "sides" does not use the tip, but a contour the axis never crosses distally is an
    # error for every variant
    tip = _fingertip(finger, theta)
    if points == "sides":
        right, left = _finger_sides(finger, nail.proximal, initial.centroid, theta)
        pts = _final_points([right, left], [SIDE_POINTS, SIDE_POINTS], nail.loop, nn, spline)
        return Landmarks(pts, nf, nn, points, ((0, SIDE_POINTS), (SIDE_POINTS, 2 * SIDE_POINTS)))
    cut = _cut_finger(finger, tip, nail.length, theta)  # step 5
    pts = _final_points([cut], [nf], nail.loop, nn, spline)  # step 6
    return Landmarks(pts, nf, nn, points, ((0, nf),))
