"""The re-placement monitor's bootstrap streams, compiled with numba.

Why compiled: a null stream of 1000 frames is rows of the calibration drawn in trajectories;
in NumPy each stream gathered its 1000 × 1000 force kernel from the calibration's (two
``take`` passes), masked it to the earlier frames (``tril`` on a copy) and multiplied it by the
signatures, ≈ 5 ms a stream and ≈ 1 s for a model's 200 streams, the largest part of a mini
data set's validation job. Here each frame's weights are read straight from the calibration's
kernel row, summed with its earlier frames' signatures in one pass: the same sums in another
order (equal to rounding, tested).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath={"reassoc", "contract"})
def stream_matched_differences(kernel: np.ndarray, rows: np.ndarray, z: np.ndarray, gap: int,
                               min_matches: float) -> np.ndarray:
    """:func:`fingernail.evaluation.monitor.matched_differences` of the stream ``z[rows]``.

    Parameters
    ----------
    kernel
        ``(N, N)`` the force kernel between every pair of the calibration's frames.
    rows
        ``(n,)`` the stream's frames, as calibration rows (repeats allowed).
    z
        ``(N, p)`` the calibration frames' signatures (finite).
    gap
        A frame is matched with the stream's frames at least ``gap`` before it.
    min_matches
        Frames whose weights sum to less are unmatched (NaN).

    Returns
    -------
    ndarray
        ``(n, p)`` each frame's signature minus the kernel-weighted mean of its matches.
    """
    n = rows.size
    p = z.shape[1]
    d = np.full((n, p), np.nan)
    zs = np.empty((p, n))                       # the stream's signatures, one row per component
    for s in range(n):
        for c in range(p):
            zs[c, s] = z[rows[s], c]
    w = np.empty(n)
    for t in range(gap, n):
        krow = kernel[rows[t]]
        m = t - gap + 1
        sw = 0.0
        for s in range(m):
            w[s] = krow[rows[s]]
            sw += w[s]
        if sw < min_matches:
            continue
        for c in range(p):                      # reassociated sums: SIMD dot products
            acc = 0.0
            for s in range(m):
                acc += w[s] * zs[c, s]
            d[t, c] = zs[c, t] - acc / sw
    return d
