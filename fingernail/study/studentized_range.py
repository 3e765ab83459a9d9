"""The studentized range distribution, vectorised (Tukey's HSD p-values and critical values).

``scipy.stats.studentized_range`` integrates its two-dimensional integral adaptively for every
point (≈ 14 ms each), which made the Tukey tests most of the study statistics' time (26 of
34 s on the mini study, paid again by each comparison's figure). Here both integrals are fixed
Gauss–Legendre rules evaluated for every point at once:

``F(q; k, ν) = ∫₀^∞ f_S(s) R_k(q s) ds``, ``R_k(w) = k ∫ φ(z) [Φ(z) − Φ(z − w)]^{k−1} dz``

(the range of ``k`` standard normals, ``R_k``, divided by an independent ``S = √(χ²_ν / ν)``).
The inner rule covers ``z`` ∈ [−9, 9]; the outer one covers ``S`` between its 1e−15 and
1 − 1e−15 quantiles (split at the median, where the density of ``S`` peaks). Agreement with
SciPy is tested to 1e−8 over k = 2–30, ν = 1–10⁴ and the whole range of ``q``.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize, special, stats

INNER_NODES = 96
OUTER_NODES = 64
TAIL = 1e-15
LARGE_DF = 1e6
"""Beyond this many degrees of freedom ``S`` is taken as 1 (the range of normals itself)."""

_z, _wz = np.polynomial.legendre.leggauss(INNER_NODES)
_Z, _WZ = 9.0 * _z, 9.0 * _wz
_PHI_Z, _CDF_Z = stats.norm.pdf(_Z), special.ndtr(_Z)
_u, _wu = np.polynomial.legendre.leggauss(OUTER_NODES)


def range_cdf(w: np.ndarray, k: int) -> np.ndarray:
    """``R_k(w)``: P(range of ``k`` iid standard normals ≤ ``w``), elementwise (0 for ``w`` ≤ 0)."""
    w = np.asarray(w, np.float64)
    inner = np.clip(_CDF_Z - special.ndtr(_Z - w[..., None]), 0.0, 1.0) ** (k - 1)
    out = k * (inner * _PHI_Z) @ _WZ
    return np.where(w > 0, np.clip(out, 0.0, 1.0), 0.0)


def _s_nodes(df: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes of ``S = √(χ²_df / df)`` and their weights times its density (two rules, split at
    the median)."""
    lo, mid, hi = np.sqrt(stats.chi2.ppf([TAIL, 0.5, 1 - TAIL], df) / df)
    nodes, weights = [], []
    for a, b in ((lo, mid), (mid, hi)):
        nodes.append(0.5 * (b - a) * _u + 0.5 * (a + b))
        weights.append(0.5 * (b - a) * _wu)
    s, ws = np.concatenate(nodes), np.concatenate(weights)
    log_pdf = (np.log(2.0) + 0.5 * df * np.log(0.5 * df) - special.gammaln(0.5 * df)
               + (df - 1) * np.log(s) - 0.5 * df * s * s)
    return s, ws * np.exp(log_pdf)


def cdf(q: np.ndarray | float, k: int, df: float) -> np.ndarray:
    """P(Q ≤ ``q``) of the studentized range of ``k`` groups with ``df`` degrees of freedom."""
    if k < 2 or not df > 0:
        raise ValueError(f"the studentized range needs k ≥ 2 groups and df > 0, got k={k}, df={df}")
    q = np.asarray(q, np.float64)
    if df >= LARGE_DF:
        return range_cdf(q, k)
    s, ws = _s_nodes(float(df))
    return np.clip(range_cdf(q[..., None] * s, k) @ ws, 0.0, 1.0)


def sf(q: np.ndarray | float, k: int, df: float) -> np.ndarray:
    """P(Q > ``q``): the Tukey p-value of a studentized difference ``q``."""
    return 1.0 - cdf(q, k, df)


def ppf(p: float, k: int, df: float) -> float:
    """The ``p`` quantile of the studentized range (the Tukey critical value at ``p = 1 − α``)."""
    if not 0 < p < 1:
        raise ValueError(f"p must lie in (0, 1), got {p}")
    hi = 1.0
    while float(cdf(hi, k, df)) < p:
        hi *= 2.0
    return float(optimize.brentq(lambda x: float(cdf(x, k, df)) - p, 0.0, hi, xtol=1e-12, rtol=1e-12))
