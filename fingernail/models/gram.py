"""Gram matrices of pixel rows: the n × n algebra behind the validation shortcuts.

With n images ≪ d pixels, a model whose fit and prediction depend on the pixels only
through inner products (PCA regression, kernel PLS) can be validated over many splits
from one Gram matrix of all images: each split's centred blocks are cheap to form.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fingernail.models.base import check_xf


def centred_gram(x: np.ndarray, block_rows: int = 128) -> np.ndarray:
    """Gram matrix ``(X − x̄)(X − x̄)ᵀ`` ``(n, n)`` of all rows, in float64.

    Centring on the overall mean first keeps the products precise (pixel values share a
    large common offset); any centring is fine for :func:`centre_gram_blocks`, which
    re-centres on the training rows. Rows are converted to float64 in blocks to bound memory.
    """
    x, _ = check_xf(x)
    n = x.shape[0]
    mu = x.mean(axis=0, dtype=np.float64)
    gram = np.empty((n, n))
    for s in range(0, n, block_rows):
        a = x[s:s + block_rows].astype(np.float64) - mu
        for t in range(s, n, block_rows):
            b = a if t == s else x[t:t + block_rows].astype(np.float64) - mu
            blk = a @ b.T
            gram[s:s + a.shape[0], t:t + b.shape[0]] = blk
            gram[t:t + b.shape[0], s:s + a.shape[0]] = blk.T
    return gram


def centre_gram_blocks(gram: np.ndarray, train: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Blocks of the Gram matrix re-centred on the mean of the ``train`` rows.

    Returns ``K_TT = (X_T − x̄_T)(X_T − x̄_T)ᵀ`` ``(m, m)`` and
    ``K_Tv = (X_T − x̄_T)(X_v − x̄_T)ᵀ`` ``(m, len(test))``, from any Gram matrix of rows
    centred on a common vector.
    """
    gtt = gram[np.ix_(train, train)]
    rmean = gtt.mean(axis=1)
    grand = rmean.mean()
    ktt = gtt - rmean[:, None] - rmean[None, :] + grand
    gtv = gram[np.ix_(train, test)]
    ktv = gtv - gtv.mean(axis=0)[None, :] - rmean[:, None] + grand
    return ktt, ktv


def inner_cv_rms(gram: np.ndarray, y: np.ndarray, folds: np.ndarray, n_counts: int,
                 squared_errors: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
                 ) -> np.ndarray:
    """Pooled RMS of an inner cross-validation over component counts ``0 … n_counts − 1``.

    For each fold of ``folds`` ``(m,)`` (folds with fewer than 3 training rows are skipped),
    ``squared_errors(K_TT, K_Tv, y_T, y_v)`` — the centred Gram blocks
    (:func:`centre_gram_blocks`) and the rows' targets — returns the summed squared error of
    the held-out rows for every count, ``(n_counts,)``; the RMS pools them over folds and the
    columns of ``y``.
    """
    y = np.asarray(y, dtype=np.float64)
    sq = np.zeros(n_counts)
    count = 0
    for fold in np.unique(folds):
        val = np.flatnonzero(folds == fold)
        tr = np.flatnonzero(folds != fold)
        if tr.size < 3 or val.size == 0:
            continue
        ktt, ktv = centre_gram_blocks(gram, tr, val)
        sq += squared_errors(ktt, ktv, y[tr], y[val])
        count += val.size * y.shape[1]
    return np.sqrt(sq / max(count, 1))
