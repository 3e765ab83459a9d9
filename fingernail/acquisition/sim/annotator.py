"""Simulated annotator: the sparse, imprecise points a person clicks (§3.4).

Behavioural model (how people click an outline, not tuned to any pipeline figure):

- **Budget.** 10–25 clicks per contour, drawn per contour.
- **Where.** People spend clicks on bends — roughly a fixed turning angle per click where
  the edge curves — and keep a steady, modest pace along straight parts. So click density
  along arc length is ``ρ(s) ∝ (1 − c)/L + c·|κ(s)|/Θ``: a share ``c`` (default ½, a
  judgement, a parameter) of the budget goes by turning (``κ`` the edge curvature at the
  scale a person perceives, ``Θ = ∫|κ| ds`` the total turning), the rest by length ``L``. Clicks sit at uneven
  (Dirichlet, shape 4) quantiles of the cumulative density: denser at the nail's distal
  corners and the fingertip, sparser along straight sides.
- **Precision.** 1–2 px jitter per image (one person's care that day), mostly across the
  edge; along the edge it is capped so a click never passes its neighbour (people click
  in order).
- **Start / ends.** The nail loop starts at a random point; the finger polyline starts and
  ends within 6 % of its length of the true open contour's ends (the lower part of the
  finger in the image).
- **In view.** A person sees when part of the finger (its outline or nail) lies outside the
  image and says so instead of clicking (the annotation's ``in_view: false``).
- **Checking.** A person sees crossing lines and redoes them: an annotation with a
  self-intersecting contour, fewer than 4 points, a nail not inside the finger or a finger
  too short for the landmark cut (§3.4.2) is redrawn (at most ``MAX_ATTEMPTS`` times, then
  :class:`AnnotationError`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from fingernail.landmarks.contours import ContourError, point_in_polygon, smooth_landmarks
from fingernail.io.annotations import Annotation

N_POINTS_RANGE = (10, 25)
JITTER_PX_RANGE = (1.0, 2.0)
CURVATURE_SHARE = 0.5        # share of the click budget placed by turning rather than by length
PERCEIVED_SCALE = 1 / 40     # curvature smoothing σ as a fraction of contour length (scale-free)
GAP_SHAPE = 4.0              # Dirichlet shape of the gaps in cumulative density (CV = 0.5)
END_SLACK = 0.06             # finger ends within this fraction of its length of the true ends
TANGENTIAL_CAP = 0.35        # along-edge jitter at most this fraction of the gap to a neighbour
MAX_ATTEMPTS = 25


class AnnotationError(ValueError):
    """The simulated annotator could not produce a valid annotation."""


# ----------------------------------------------------------------------------- geometry

def _arc(pts: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    p = np.vstack([pts, pts[:1]]) if closed else pts
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    return p, s


def _at(p: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])


def _resample(pts: np.ndarray, closed: bool, step: float = 1.0) -> tuple[np.ndarray, float]:
    """Contour resampled at ~``step`` px of arc length (uniform grid for the curvature)."""
    p, s = _arc(pts, closed)
    n = max(int(np.ceil(s[-1] / step)), 8)
    t = np.linspace(0.0, s[-1], n, endpoint=not closed)
    return _at(p, s, t), float(s[-1])


def _smooth(x: np.ndarray, sigma: float, closed: bool) -> np.ndarray:
    """Gaussian smoothing of samples along a uniform grid (wrapping if closed)."""
    half = int(np.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    k /= k.sum()
    half = min(half, len(x) - 1)
    k = k[len(k) // 2 - half: len(k) // 2 + half + 1]
    k /= k.sum()
    width = ((half, half),) + ((0, 0),) * (x.ndim - 1)
    # open: odd reflection continues the edge straight past its ends (no spurious corner)
    xp = np.pad(x, width, mode="wrap") if closed else np.pad(x, width, mode="reflect", reflect_type="odd")
    return np.apply_along_axis(lambda c: np.convolve(c, k, mode="valid"), 0, xp)


class _Edge:
    """A dense true contour as a person perceives it: uniform ~1 px samples, normals from the
    edge smoothed at the perceived scale, |curvature| and the click density ``ρ(s)``."""

    def __init__(self, pts: np.ndarray, closed: bool, curvature_share: float):
        self.pts, self.closed = np.asarray(pts, float), closed
        self.p, self.sp = _arc(self.pts, closed)
        q, L = _resample(self.pts, closed)
        n = len(q)
        ds = L / n if closed else L / (n - 1)
        qs = _smooth(q, max(PERCEIVED_SCALE * L / ds, 1.0), closed)
        if closed:
            d1 = (np.roll(qs, -1, 0) - np.roll(qs, 1, 0)) / (2 * ds)
            d2 = (np.roll(qs, -1, 0) - 2 * qs + np.roll(qs, 1, 0)) / ds ** 2
        else:
            d1 = np.gradient(qs, ds, axis=0)
            d2 = np.gradient(d1, ds, axis=0)
        speed = np.maximum(np.hypot(*d1.T), 1e-9)
        self.kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3
        t = d1 / speed[:, None]
        self.normal = np.column_stack([-t[:, 1], t[:, 0]])
        self.s, self.length, self.ds = np.arange(n) * ds, float(L), ds
        turning = max(float(self.kappa.sum() * ds), 1e-9)
        rho = (1.0 - curvature_share) / L + curvature_share * self.kappa / turning
        if closed:  # cumulative density at the nodes s_0..s_{n-1}, L (rectangles, wrapping)
            self.grid = np.append(self.s, L)
            cum = np.concatenate([[0.0], np.cumsum(rho) * ds])
        else:       # nodes s_0..s_{n-1} = L (trapezoids)
            self.grid = self.s
            cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[:-1] + rho[1:])) * ds])
        self.rho = rho / cum[-1]
        self.cum = cum / cum[-1]

    def arc_at(self, u: np.ndarray) -> np.ndarray:
        """Arc lengths where the cumulative click density reaches the fractions ``u``."""
        return np.interp(u, self.cum, self.grid)

    def fraction_at(self, t: np.ndarray | float) -> np.ndarray:
        """Cumulative click density at arc lengths ``t``."""
        return np.interp(t, self.grid, self.cum)

    def clicks(self, u: np.ndarray, rng: np.random.Generator, sigma: float) -> np.ndarray:
        """Clicks at density fractions ``u``: capped along-edge and free across-edge jitter."""
        t = self.arc_at(u)
        period = self.length if self.closed else None
        along, across = _jitter(rng, t, period, sigma)
        t = (t + along) % self.length if self.closed else np.clip(t + along, 0.0, self.length)
        nrm = np.column_stack([np.interp(t, self.s, self.normal[:, 0], period=period),
                               np.interp(t, self.s, self.normal[:, 1], period=period)])
        nrm /= np.maximum(np.hypot(*nrm.T), 1e-9)[:, None]
        return _at(self.p, self.sp, t) + across[:, None] * nrm


def click_density(pts: np.ndarray, closed: bool,
                  curvature_share: float = CURVATURE_SHARE) -> tuple[np.ndarray, np.ndarray]:
    """Relative click density along a dense contour (the model's ``ρ(s)``).

    Parameters
    ----------
    pts :
        ``(n, 2)`` dense contour.
    closed :
        Whether it is a closed loop (first point not repeated).
    curvature_share :
        Share of clicks placed by turning rather than by length (0 = curvature-blind).

    Returns
    -------
    s, rho :
        Arc length of uniform samples (~1 px apart) and the density there (``∫ρ ds = 1``).
    """
    e = _Edge(pts, closed, curvature_share)
    return e.s, e.rho


def _uneven(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` increasing fractions of [0, 1) starting at 0, with uneven (Dirichlet) gaps."""
    gaps = rng.gamma(GAP_SHAPE, 1.0, n)
    return np.concatenate([[0.0], np.cumsum(gaps[:-1])]) / gaps.sum()


def _jitter(rng: np.random.Generator, t: np.ndarray, period: float | None,
            sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Along-edge shifts of arc positions ``t`` (capped: order kept) and across-edge offsets."""
    if period is None:  # open
        gap_prev = np.diff(t, prepend=-np.inf)
        gap_next = np.diff(t, append=np.inf)
    else:
        gap_prev = (t - np.roll(t, 1)) % period
        gap_next = (np.roll(t, -1) - t) % period
    cap = TANGENTIAL_CAP * np.minimum(gap_prev, gap_next)
    along = np.clip(rng.normal(0.0, sigma, len(t)), -cap, cap)
    across = rng.normal(0.0, sigma, len(t))
    return along, across


# ----------------------------------------------------------------------------- validity

def _crossings(poly: np.ndarray, closed: bool) -> bool:
    """Whether non-adjacent segments of a polyline (closed: polygon) properly cross."""
    p = poly
    q = np.roll(poly, -1, axis=0)
    if not closed:
        p, q = p[:-1], q[:-1]
    n = len(p)
    i, j = np.triu_indices(n, k=2)
    if closed:
        keep = ~((i == 0) & (j == n - 1))
        i, j = i[keep], j[keep]

    def orient(a, b, c):
        return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    o1, o2 = orient(p[i], q[i], p[j]), orient(p[i], q[i], q[j])
    o3, o4 = orient(p[j], q[j], p[i]), orient(p[j], q[j], q[i])
    return bool(np.any((o1 * o2 <= 0) & (o3 * o4 <= 0)))


def annotation_problem(finger: np.ndarray, nail: np.ndarray) -> str | None:
    """What a person checking the clicks would object to, or ``None`` if they look right.

    Checks: at least 4 points per contour, neither contour crosses itself (touching counts),
    every nail click inside the finger outline (closed by the segment between its ends), and
    the clicks give §3.4.2 landmarks (the finger reaches 1.5·L_n below the tip, B.2).
    """
    if len(finger) < 4 or len(nail) < 4:
        return f"too few points (finger {len(finger)}, nail {len(nail)}; at least 4 needed)"
    if _crossings(nail, closed=True):
        return "nail contour intersects itself"
    if _crossings(finger, closed=False):
        return "finger contour intersects itself"
    if not np.all(point_in_polygon(nail, finger)):
        return "nail is not inside the finger outline"
    try:
        smooth_landmarks(finger, nail, "75")
    except ContourError as e:
        return str(e)
    return None


# ----------------------------------------------------------------------------- annotator

def simulate_annotation(truth, rng: np.random.Generator, image: str,
                        curvature_share: float = CURVATURE_SHARE) -> Annotation:
    """Clicked contours of one image (model in the module docstring).

    Parameters
    ----------
    truth :
        :class:`RenderTruth` of the image (dense contours in image coordinates).
    rng :
        Source of all choices (same state -> identical annotation).
    image :
        Image file name, e.g. ``"000123.png"``.
    curvature_share :
        Share of the click budget placed by edge turning (0 = curvature-blind, uneven
        spacing by length only).

    Returns
    -------
    Annotation
        ``annotator="simulated"``; finger open polyline, nail closed loop.

    Raises
    ------
    AnnotationError
        No valid annotation (see :func:`annotation_problem`) in ``MAX_ATTEMPTS`` draws,
        which means the truth contours themselves are degenerate.
    """
    edge_f = _Edge(truth.finger, False, curvature_share)
    edge_n = _Edge(truth.nail, True, curvature_share)
    L = edge_f.length
    problem = None
    for _ in range(MAX_ATTEMPTS):
        jitter = rng.uniform(*JITTER_PX_RANGE)
        # finger: open; its ends within END_SLACK·L of the true ends (the image's lower part)
        a0 = edge_f.fraction_at(rng.uniform(0.0, END_SLACK) * L)
        a1 = edge_f.fraction_at(L - rng.uniform(0.0, END_SLACK) * L)
        n_f = int(rng.integers(N_POINTS_RANGE[0], N_POINTS_RANGE[1] + 1))
        u = np.append(_uneven(rng, n_f - 1), 1.0)          # 0 … 1, n_f fractions
        finger = edge_f.clicks(a0 + (a1 - a0) * u, rng, jitter)
        # nail: closed loop, random start
        n_n = int(rng.integers(N_POINTS_RANGE[0], N_POINTS_RANGE[1] + 1))
        u = (rng.uniform() + _uneven(rng, n_n)) % 1.0
        u = np.roll(np.sort(u), -int(rng.integers(n_n)))
        nail = edge_n.clicks(u, rng, jitter)
        problem = annotation_problem(finger, nail)
        if problem is None:
            return Annotation(image=image, finger=finger, nail=nail, annotator="simulated")
    raise AnnotationError(f"{image}: no valid simulated annotation in {MAX_ATTEMPTS} draws "
                          f"(last: {problem}); check the truth contours of this image")


# ----------------------------------------------------------------------------- a session's annotator

class SimulatedAnnotator:
    """The simulated person who annotates the images of one simulated session, from its truth.

    The only reader of a session's ground truth on the annotation path: the workflow's
    annotation source asks it for the clicks of an image it has no hand-made annotation of,
    and gets either clicked contours or the outcome "the finger is not wholly in view"
    (:meth:`fingernail.io.Annotation.not_in_view`), as a person would give them.

    Parameters
    ----------
    truth_dir
        ``data/truth/{subject}/{finger}_{led}`` of the session.
    session_id
        ``S01/index_white``: seeds each image's clicks with ``study_seed``.
    study_seed
        The study seed (each image's clicks are drawn from their own stream, whatever the
        order in which images are asked for).
    image_size
        ``(width, height)`` of the session's images (its camera AOI); None = no frame check.
    """

    def __init__(self, truth_dir: str | os.PathLike[str], session_id: str, study_seed: int,
                 image_size: tuple[int, int] | None) -> None:
        self.truth_dir, self.session_id = Path(truth_dir), str(session_id)
        self.study_seed, self.image_size = int(study_seed), image_size
        self._truth = None

    def truth_of(self, number: int):
        """:class:`~fingernail.acquisition.sim.camera.RenderTruth` of image ``number``."""
        from fingernail.acquisition.sim.camera import RenderTruth
        from fingernail.acquisition.sim.pose import FingerPose
        from fingernail.io.errors import DataError
        from fingernail.io.truth import read_truth

        if self._truth is None:
            self._truth = read_truth(self.truth_dir)
        table, contours = self._truth
        rows = np.flatnonzero(table["image"].to_numpy() == int(number))
        if rows.size != 1:
            raise DataError(self.truth_dir / "truth.parquet", f"no truth row for image {number}")
        r = table.iloc[rows[0]]
        return RenderTruth(
            force_N=np.array([r["fx_N"], r["fy_N"], r["fz_N"]], dtype=np.float64),
            pose=FingerPose(tx_px=float(r["tx_px"]), ty_px=float(r["ty_px"]), theta_rad=float(r["theta_rad"]),
                            scale=float(r["scale"])),
            finger=np.asarray(contours["finger"][rows[0]], np.float64),
            nail=np.asarray(contours["nail"][rows[0]], np.float64),
        )

    def in_view(self, number: int) -> bool:
        """Whether the whole finger outline and nail of image ``number`` lie inside the image."""
        if self.image_size is None:
            return True
        truth = self.truth_of(number)
        pts = np.vstack([truth.finger, truth.nail])
        w, h = self.image_size
        return bool(np.all((pts >= 0) & (pts <= [w - 1, h - 1])))

    def annotate(self, number: int) -> Annotation:
        """The annotation of image ``number``: its clicks, or "not in view"."""
        from fingernail.io.images import image_name
        from fingernail.seeds import derive_rng

        name = image_name(int(number))
        if not self.in_view(number):
            return Annotation.not_in_view(name, "simulated")
        rng = derive_rng(self.study_seed, self.session_id, "simulated_annotator", str(int(number)))
        return simulate_annotation(self.truth_of(number), rng, name)
