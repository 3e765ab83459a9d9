"""The Linearized Sigmoid Model's per-pixel passes compiled with numba.

Why compiled: after the one matrix product per pixel chunk that no code can shorten (the
held-out images' part of the LWLR gradients, at one core's peak), the rest of a validation
split was a dozen NumPy passes over ``(training images × pixels)`` arrays — the small batched
product with the shared kernel sums, the gradient magnitudes, the response-range masks, the
masked extremes and sums — each reading and writing a temporary as large as the product's
output. Here each is one pass, and the results equal the NumPy forms to float rounding
(summation order): the same float32 products, the same float32 threshold, float64 sums.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def gradient_norms_from_sums(dmat: np.ndarray, sums: np.ndarray, train: np.ndarray,
                             correction: np.ndarray) -> np.ndarray:
    """``‖D_j S_j − c_j‖`` per training image ``j`` and pixel: the LWLR gradient magnitudes.

    Parameters
    ----------
    dmat
        ``(m, 3, 4)`` float32: each training image's slope rows, shifted to act on the sums.
    sums
        ``(n, 4, c)`` float32: the kernel sums ``[S_0, S_x, S_y, S_z]`` over all images.
    train
        ``(m,)`` row of ``sums`` of each training image.
    correction
        ``(3m, c)`` float32: the held-out images' part of each gradient.

    Returns
    -------
    ndarray
        ``(m, c)`` float32.
    """
    m = train.size
    c = sums.shape[2]
    out = np.empty((m, c), np.float32)
    for j in range(m):
        t = train[j]
        d = dmat[j]
        for i in range(c):
            s0 = sums[t, 0, i]
            s1 = sums[t, 1, i]
            s2 = sums[t, 2, i]
            s3 = sums[t, 3, i]
            gx = d[0, 0] * s0 + d[0, 1] * s1 + d[0, 2] * s2 + d[0, 3] * s3 - correction[3 * j, i]
            gy = d[1, 0] * s0 + d[1, 1] * s1 + d[1, 2] * s2 + d[1, 3] * s3 - correction[3 * j + 1, i]
            gz = d[2, 0] * s0 + d[2, 1] * s1 + d[2, 2] * s2 + d[2, 3] * s3 - correction[3 * j + 2, i]
            out[j, i] = np.sqrt(gx * gx + gy * gy + gz * gz)
    return out


@njit(cache=True)
def response_range_sums(pc: np.ndarray, gnorm: np.ndarray, fraction: np.float32):
    """The response range of every pixel and the sums its tests need, in two passes.

    Parameters
    ----------
    pc
        ``(m, c)`` float32 centred intensities of the training images.
    gnorm
        ``(m, c)`` float32 gradient magnitudes.
    fraction
        The response range is where ``gnorm > fraction · max_j gnorm`` (float32, as NumPy's).

    Returns
    -------
    tuple
        ``gmax`` ``(c,)``; the mask ``rm`` and masked intensities ``pm`` ``(m, c)`` float32;
        the response range's ``top`` and ``bottom`` (±inf where empty), ``count``, sum and
        sum of squares ``(c,)`` float64; and the sum and sum of squares over every training
        image ``(c,)`` float64.
    """
    m, c = pc.shape
    gmax = np.zeros(c, np.float32)
    for i in range(c):
        gmax[i] = gnorm[0, i]
    for j in range(1, m):
        for i in range(c):
            if gnorm[j, i] > gmax[i]:
                gmax[i] = gnorm[j, i]
    thr = np.empty(c, np.float32)
    for i in range(c):
        thr[i] = fraction * gmax[i]
    rm = np.zeros((m, c), np.float32)
    pm = np.zeros((m, c), np.float32)
    top = np.full(c, -np.inf, np.float32)
    bottom = np.full(c, np.inf, np.float32)
    count = np.zeros(c)
    s1 = np.zeros(c)
    s2 = np.zeros(c)
    t1 = np.zeros(c)
    t2 = np.zeros(c)
    for j in range(m):
        for i in range(c):
            p = pc[j, i]
            p64 = np.float64(p)
            t1[i] += p64
            t2[i] += p64 * p64
            if gnorm[j, i] > thr[i]:
                rm[j, i] = 1.0
                pm[j, i] = p
                if p > top[i]:
                    top[i] = p
                if p < bottom[i]:
                    bottom[i] = p
                count[i] += 1.0
                s1[i] += p64
                s2[i] += p64 * p64
    return gmax, rm, pm, top, bottom, count, s1, s2, t1, t2


@njit(cache=True)
def solve_hyperplanes(normal: np.ndarray, rhs: np.ndarray, skip: np.ndarray, rcond: float):
    """Solve each pixel's 4 × 4 normal equations where they are certainly well posed.

    A pixel's system is well posed when its smallest eigenvalue exceeds ``rcond`` times its
    largest. Its Cholesky factor ``L`` proves that cheaply: ``λ_min ≥ 1 / tr(A⁻¹)`` with
    ``tr(A⁻¹) = ‖L⁻¹‖²_F``, and ``λ_max ≤ tr(A)``. Pixels that pass are solved here; the rest
    (a failed factorisation, or a bound too loose to decide) are returned ``unsure`` for the
    eigenvalue test itself, so every decision is the eigenvalue test's.

    Parameters
    ----------
    normal
        ``(c, 4, 4)`` float64 symmetric normal matrices.
    rhs
        ``(c, 4)`` float64 right-hand sides.
    skip
        ``(c,)`` bool: pixels already rejected (not solved, not unsure).
    rcond
        The eigenvalue ratio below which a system counts as singular.

    Returns
    -------
    tuple
        ``beta`` ``(c, 4)`` (zero where not solved here) and ``unsure`` ``(c,)`` bool.
    """
    c = normal.shape[0]
    beta = np.zeros((c, 4))
    unsure = np.zeros(c, np.bool_)
    lo = np.zeros((4, 4))
    inv = np.zeros((4, 4))
    y = np.zeros(4)
    for p in range(c):
        if skip[p]:
            continue
        a = normal[p]
        ok = True
        for i in range(4):                                       # Cholesky a = L Lᵀ
            for j in range(i + 1):
                s = a[i, j]
                for k in range(j):
                    s -= lo[i, k] * lo[j, k]
                if i == j:
                    if s <= 0.0:
                        ok = False
                        break
                    lo[i, i] = np.sqrt(s)
                else:
                    lo[i, j] = s / lo[j, j]
            if not ok:
                break
        if not ok:
            unsure[p] = True
            continue
        tr_inv = 0.0                                             # ‖L⁻¹‖²_F, column by column
        for j in range(4):
            for i in range(4):
                inv[i, j] = 0.0
            inv[j, j] = 1.0 / lo[j, j]
            for i in range(j + 1, 4):
                s = 0.0
                for k in range(j, i):
                    s -= lo[i, k] * inv[k, j]
                inv[i, j] = s / lo[i, i]
            for i in range(j, 4):
                tr_inv += inv[i, j] * inv[i, j]
        trace = a[0, 0] + a[1, 1] + a[2, 2] + a[3, 3]
        if not 1.0 / tr_inv > rcond * trace:
            unsure[p] = True
            continue
        for i in range(4):                                       # L y = rhs, Lᵀ β = y
            s = rhs[p, i]
            for k in range(i):
                s -= lo[i, k] * y[k]
            y[i] = s / lo[i, i]
        for i in range(3, -1, -1):
            s = y[i]
            for k in range(i + 1, 4):
                s -= lo[k, i] * beta[p, k]
            beta[p, i] = s / lo[i, i]
    return beta, unsure
