"""Simulated annotator: the sparse, imprecise points a person clicks (issue 3, §3.4).

From the dense true contours of a render it picks 10–25 points per contour at uneven
arc-length spacing, adds 1–2 px isotropic jitter (one jitter level per image, like one
person's care that day), starts the nail loop at a random point, and ends the finger
polyline roughly (±6 % of its length) at the lower part of the finger in the image, where
the true open contour ends.
"""

from __future__ import annotations

import numpy as np

from fingernail.io.annotations import Annotation

N_POINTS_RANGE = (10, 25)
JITTER_PX_RANGE = (1.0, 2.0)


def _arc(pts: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    p = np.vstack([pts, pts[:1]]) if closed else pts
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    return p, s


def _at(p: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])


def _uneven(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` increasing fractions of [0, 1) with uneven gaps (Dirichlet-distributed)."""
    gaps = rng.gamma(4.0, 1.0, n)
    return np.cumsum(gaps) / gaps.sum() - gaps[-1] / gaps.sum()


def simulate_annotation(truth, rng: np.random.Generator, image: str) -> Annotation:
    """Clicked contours of one image.

    Parameters
    ----------
    truth :
        :class:`RenderTruth` of the image (dense contours in image coordinates).
    rng :
        Source of all choices.
    image :
        Image file name, e.g. ``"000123.png"``.

    Returns
    -------
    Annotation
        ``annotator="simulated"``; finger open polyline, nail closed loop.
    """
    jitter = rng.uniform(*JITTER_PX_RANGE)
    # finger: open, both ends somewhat short of / at the true ends
    p, s = _arc(np.asarray(truth.finger, float), closed=False)
    L = s[-1]
    n_f = int(rng.integers(N_POINTS_RANGE[0], N_POINTS_RANGE[1] + 1))
    t0, t1 = rng.uniform(0.0, 0.06) * L, L - rng.uniform(0.0, 0.06) * L
    inner = np.sort(rng.uniform(0.0, 1.0, n_f - 2))
    inner = 0.5 * inner + 0.5 * (np.arange(1, n_f - 1) / (n_f - 1))   # uneven but covering
    t = t0 + (t1 - t0) * np.concatenate([[0.0], inner, [1.0]])
    finger = _at(p, s, t) + rng.normal(0.0, jitter, (n_f, 2))
    # nail: closed loop, random start
    p, s = _arc(np.asarray(truth.nail, float), closed=True)
    n_n = int(rng.integers(N_POINTS_RANGE[0], N_POINTS_RANGE[1] + 1))
    t = (rng.uniform() + _uneven(rng, n_n)) % 1.0 * s[-1]
    t = np.sort(t)
    k = int(rng.integers(n_n))
    t = np.roll(t, -k)
    nail = _at(p, s, t) + rng.normal(0.0, jitter, (n_n, 2))
    return Annotation(image=image, finger=finger, nail=nail, annotator="simulated")
