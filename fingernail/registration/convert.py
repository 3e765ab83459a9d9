"""Registrations made by converting contours rather than searching images.

- :func:`convert_landmarks`: registered landmarks of one point set re-smoothed to another,
  "interpolated as if it were one of the Training Images" (§3.6.1). It gives the Convert
  Sides registration (§3.7, fig. 3.25: the standard registration converted to the Sides
  model) and the dissertation's registration error of a variant (§3.6.1–3.6.3: the standard
  model's registered contours converted into the variant's frame).
- :func:`oracle_landmarks`: the true contours of a simulated session resampled exactly like
  the standard landmarks — the best registration there can be. Choice: the dense true
  contours are resampled with the linear arc-length interpolation of B.1–B.5 (the smoothing
  interpolations exist for noisy clicks; on exact, dense contours linear is exact).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fingernail.io.errors import DataError
from fingernail.landmarks.contours import ContourError, smooth_landmarks, variant_counts


def _smooth_all(fingers: Sequence[np.ndarray], nails: Sequence[np.ndarray], points: str, interpolation: str,
                names: Sequence[str], hold_failures: bool = False
                ) -> tuple[np.ndarray, int, tuple[tuple[int, int], ...], np.ndarray]:
    out = np.empty((len(fingers), sum(variant_counts(points)), 2))
    ok = np.ones(len(fingers), bool)
    segments: tuple[tuple[int, int], ...] = ()
    n_finger = variant_counts(points)[0]
    problems: list[str] = []
    for i, (finger, nail) in enumerate(zip(fingers, nails)):  # one contour algorithm per image
        try:
            lm = smooth_landmarks(finger, nail, points, interpolation=interpolation)
        except ContourError as exc:
            if not hold_failures:
                raise DataError(names[i], f"contours cannot be converted to the {points}-point model: {exc}") from None
            ok[i] = False
            problems.append(f"{names[i]}: {exc}")
            continue
        out[i], segments = lm.points, lm.finger_segments
    if not ok.any():
        raise DataError(names[0] if names else "landmarks", f"no image's contours could be converted to the "
                        f"{points}-point model: {'; '.join(problems[:3])}")
    if not ok.all():  # hold: the nearest converted image in capture order (the earlier one on a tie)
        good = np.flatnonzero(ok)
        for i in np.flatnonzero(~ok):
            out[i] = out[good[np.argmin(np.abs(good - i))]]
    return out, n_finger, segments, ok


EXTEND_FRACTION = 0.1
"""Registered finger contours are extended at both ends by this fraction of their length."""


def extend_ends(polyline: np.ndarray, fraction: float = EXTEND_FRACTION) -> np.ndarray:
    """An open polyline ``(m, 2)`` extended straight on at both ends by ``fraction`` of its length.

    A registered finger contour ends, by construction, on the cut line 1.5·L_n proximal of
    the tip (eq. 3.2); smoothing it again must find that cut inside the contour, not on its
    last vertex, where rounding decides whether it is found.
    """
    p = np.asarray(polyline, np.float64)
    ext = fraction * float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    ends = []
    for a, b in ((p[0], p[1]), (p[-1], p[-2])):
        d = a - b
        norm = np.linalg.norm(d)
        ends.append(a + d / norm * ext if norm > 0 else a)
    return np.vstack([ends[0], p, ends[1]])


def convert_landmarks(landmarks: np.ndarray, n_finger: int, points: str, interpolation: str = "linear",
                      names: Sequence[str] | None = None, hold_failures: bool = False
                      ) -> tuple[np.ndarray, int, tuple[tuple[int, int], ...], np.ndarray]:
    """Registered landmarks ``(n, p, 2)`` converted to the point set ``points``.

    Each image's finger landmarks (the first ``n_finger``, extended at both ends by
    :func:`extend_ends`) and nail loop are treated as the clicked contours of
    :func:`fingernail.landmarks.contours.smooth_landmarks`.

    Parameters
    ----------
    hold_failures
        An image whose contours cannot be converted (e.g. a finger contour that does not
        reach past the nail's proximal end, which the Sides model cuts at) raises, or with
        ``hold_failures`` takes the nearest converted image's landmarks and is marked
        ``False`` in ``converted``.

    Returns
    -------
    landmarks, n_finger, finger_segments, converted
        ``(n, p', 2)`` converted landmarks, their finger count, finger polylines and which
        images were converted (all, unless held).

    Raises
    ------
    DataError
        Naming the image (``names[i]``, else its index) whose contours cannot be converted,
        or, when holding, if none can.
    """
    lm = np.asarray(landmarks, np.float64)
    if lm.ndim != 3 or lm.shape[2] != 2 or not 4 <= n_finger <= lm.shape[1] - 4:
        raise ValueError(f"landmarks must be (n, p, 2) with 4 <= n_finger <= p - 4, got {lm.shape}, {n_finger}")
    names = [str(i) for i in range(len(lm))] if names is None else list(names)
    fingers = [extend_ends(f) for f in lm[:, :n_finger]]
    return _smooth_all(fingers, lm[:, n_finger:], points, interpolation, names, hold_failures)


def oracle_landmarks(true_finger: Sequence[np.ndarray], true_nail: Sequence[np.ndarray], points: str = "75",
                     names: Sequence[str] | None = None) -> tuple[np.ndarray, int, tuple[tuple[int, int], ...]]:
    """The true contours (finger polyline, nail loop per image) resampled to ``points`` landmarks.

    Returns as :func:`convert_landmarks`.
    """
    if len(true_finger) != len(true_nail):
        raise ValueError(f"{len(true_finger)} finger contours but {len(true_nail)} nail contours")
    names = [str(i) for i in range(len(true_finger))] if names is None else list(names)
    return _smooth_all(true_finger, true_nail, points, "linear", names)[:3]


def oracle_from_truth(truth_dir: str, numbers: Sequence[int], points: str = "75"
                      ) -> tuple[np.ndarray, int, tuple[tuple[int, int], ...]]:
    """The oracle registration of images ``numbers``: their true contours, read from a simulated
    session's truth directory, resampled like the standard landmarks (:func:`oracle_landmarks`).

    Raises
    ------
    DataError
        The truth lacks some of the images (naming the contours file).
    """
    import pandas as pd

    from fingernail.io.truth import read_truth

    _, contours = read_truth(truth_dir)
    pos = pd.Index(contours["image"]).get_indexer(list(numbers))
    if (pos < 0).any():
        raise DataError(f"{truth_dir}/contours.npz", f"truth lacks {int((pos < 0).sum())} image(s) of the data set")
    return oracle_landmarks(contours["finger"][pos], contours["nail"][pos], points,
                            names=[f"{truth_dir}: image {k}" for k in numbers])
