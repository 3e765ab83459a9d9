"""The one principal component analysis used everywhere (shape, texture, appearance,
EigenNail).

Components are kept until they explain a given fraction of the total variance (99 % in
the dissertation, §3.4.3–3.4.5 and eq. 4.3). When there are fewer samples than
dimensions — texture vectors have tens of thousands of pixels but a training set has ten
images — the eigenvectors come from the small ``n × n`` Gram matrix and are mapped back
(the Turk–Pentland "small-sample" trick, Cootes et al. 2001, appendix A).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PCAModel:
    """A fitted PCA.

    Attributes
    ----------
    mean
        ``(d,)`` sample mean.
    components
        ``(k, d)`` orthonormal principal directions, largest variance first.
    variances
        ``(k,)`` variance along each kept direction (eigenvalues, sample covariance with
        ``n − 1`` in the denominator).
    total_variance
        Sum of all eigenvalues, kept or not.
    """

    mean: np.ndarray
    components: np.ndarray
    variances: np.ndarray
    total_variance: float

    @property
    def n_components(self) -> int:
        return int(self.components.shape[0])

    @property
    def explained_fraction(self) -> float:
        """Fraction of the total variance that the kept components explain."""
        if self.total_variance <= 0:
            return 1.0
        return float(self.variances.sum() / self.total_variance)

    def project(self, x: np.ndarray) -> np.ndarray:
        """Parameters ``b = P^T (x − mean)`` of samples ``(n, d)`` or one sample ``(d,)``."""
        return (np.asarray(x, dtype=np.float64) - self.mean) @ self.components.T

    def reconstruct(self, b: np.ndarray) -> np.ndarray:
        """Samples ``mean + P b`` from parameters ``(n, k)`` or ``(k,)``."""
        return self.mean + np.asarray(b, dtype=np.float64) @ self.components


def n_components_for(eigenvalues: np.ndarray, variance_kept: float) -> int:
    """Smallest ``k`` whose leading eigenvalues explain at least ``variance_kept``.

    ``eigenvalues`` must be sorted in decreasing order. At least one component is kept
    when there is any variance.
    """
    if not 0 < variance_kept <= 1:
        raise ValueError(f"variance_kept must be in (0, 1], got {variance_kept}")
    ev = np.clip(np.asarray(eigenvalues, dtype=np.float64), 0, None)
    total = ev.sum()
    if total <= 0:
        return 0
    cum = np.cumsum(ev) / total
    # tolerance: a fraction computed as 0.98999999999 should count as 0.99
    return int(min(len(ev), np.searchsorted(cum, variance_kept - 1e-12) + 1))


def fit_pca(
    x: np.ndarray,
    variance_kept: float = 0.99,
    max_components: int | None = None,
) -> PCAModel:
    """Fit a PCA to samples ``x`` of shape ``(n, d)``.

    Parameters
    ----------
    x
        One sample per row.
    variance_kept
        Keep the fewest components explaining at least this fraction of the variance.
    max_components
        Optional upper bound on the number of components. Weighting (e.g. the appearance
        model's W_s) belongs to the caller: scale the data before calling.

    Returns
    -------
    PCAModel
        With components oriented so that each one's largest-magnitude entry is positive
        (a deterministic sign; eigen-solvers may return either).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 1:
        raise ValueError(f"x must be (n, d) with n >= 1, got shape {x.shape}")
    n, d = x.shape
    mean = x.mean(axis=0)
    xc = x - mean
    denom = max(n - 1, 1)
    if n < d:
        # small-sample trick: eigenvectors u of (X X^T)/(n-1) give P = X^T u / ||X^T u||
        gram = xc @ xc.T / denom
        ev, u = np.linalg.eigh(gram)
        order = np.argsort(ev)[::-1]
        ev, u = ev[order], u[:, order]
        total = float(np.clip(ev, 0, None).sum())
        k = n_components_for(ev, variance_kept) if total > 0 else 0
        # the centred data have rank <= n-1, so at most n-1 meaningful directions
        k = min(k, max(n - 1, 0))
        comps = (xc.T @ u[:, :k]).T
        norms = np.linalg.norm(comps, axis=1, keepdims=True)
        comps = comps / np.where(norms > 0, norms, 1.0)
    else:
        cov = xc.T @ xc / denom
        ev, vec = np.linalg.eigh(cov)
        order = np.argsort(ev)[::-1]
        ev, vec = ev[order], vec[:, order]
        total = float(np.clip(ev, 0, None).sum())
        k = n_components_for(ev, variance_kept) if total > 0 else 0
        comps = vec[:, :k].T
    if max_components is not None:
        k = min(k, int(max_components))
        comps = comps[:k]
    variances = np.clip(ev[:k], 0, None)
    # deterministic orientation
    if k:
        idx = np.argmax(np.abs(comps), axis=1)
        signs = np.sign(comps[np.arange(k), idx])
        comps = comps * np.where(signs == 0, 1.0, signs)[:, None]
    return PCAModel(mean=mean, components=np.ascontiguousarray(comps), variances=variances,
                    total_variance=total)
