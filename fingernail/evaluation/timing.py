"""Per-image timing of force prediction and registration (dissertation §3.7: 0.63 ms per image).

Each image is timed on its own (one row at a time, as live prediction sees frames), with
``time.perf_counter_ns``; the figure reported is the median with a distribution-free
confidence interval from the binomial order statistics (no assumption on the shape of the
timing distribution, which has a long right tail).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from fractions import Fraction

import numpy as np


@dataclass(frozen=True)
class Timing:
    """Times of one operation over a sample of images.

    Attributes
    ----------
    seconds
        ``(n,)`` time of each image [s].
    median_ms, ci_low_ms, ci_high_ms
        Median and its confidence interval [ms].
    """

    seconds: np.ndarray
    median_ms: float
    ci_low_ms: float
    ci_high_ms: float

    def row(self, prefix: str) -> dict[str, float]:
        return {f"{prefix}_ms_median": self.median_ms, f"{prefix}_ms_ci_low": self.ci_low_ms,
                f"{prefix}_ms_ci_high": self.ci_high_ms, f"{prefix}_ms_mean": float(self.seconds.mean() * 1e3),
                "n_timed": int(self.seconds.size)}


def half_binomial_quantile(q: float, n: int) -> int:
    """The ``q`` quantile of ``Bin(n, 1/2)``: the smallest ``k`` with ``P(X ≤ k) ≥ q``.

    Exact, in integers (``scipy.stats.binom.ppf(q, n, 0.5)`` gives the same; importing
    SciPy's statistics cost each timing job ≈ 1 s).
    """
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"q must be in [0, 1], got {q}")
    target = Fraction(q) * (1 << n)      # P(X ≤ k) ≥ q  ⇔  Σ_{i ≤ k} C(n, i) ≥ q 2ⁿ
    total, term = 0, 1
    for k in range(n + 1):
        total += term
        if total >= target:
            return k
        term = term * (n - k) // (k + 1)
    return n


def median_ci(values: np.ndarray, confidence: float = 0.95) -> tuple[float, float, float]:
    """Median and its order-statistic confidence interval ``(median, low, high)``.

    The interval ``[x_(j), x_(k)]`` of the sorted sample has ``j``, ``k`` the binomial
    ``Bin(n, 1/2)`` quantiles, so it covers the population median with at least
    ``confidence`` (exact, distribution-free).
    """
    v = np.sort(np.asarray(values, dtype=np.float64))
    n = v.size
    if n == 0:
        raise ValueError("no values")
    med = float(np.median(v))
    alpha = 1.0 - confidence
    j = half_binomial_quantile(alpha / 2, n)
    k = int(n - j)
    lo = v[max(j - 1, 0)]
    hi = v[min(k, n - 1)]
    return med, float(lo), float(hi)


def time_each(operation: Callable[[int], object], items: Sequence[int], warmup: int = 3,
              confidence: float = 0.95) -> Timing:
    """Time ``operation(item)`` once per item, after ``warmup`` untimed calls on the first item."""
    items = list(items)
    if not items:
        raise ValueError("nothing to time")
    for _ in range(warmup):
        operation(items[0])
    t = np.empty(len(items))
    for i, item in enumerate(items):  # one timed call per image is the measurement itself
        t0 = time.perf_counter_ns()
        operation(item)
        t[i] = (time.perf_counter_ns() - t0) * 1e-9
    med, lo, hi = median_ci(t * 1e3, confidence)
    return Timing(seconds=t, median_ms=med, ci_low_ms=lo, ci_high_ms=hi)


def time_predictions(predict: Callable[[np.ndarray], np.ndarray], x: np.ndarray, rows: Sequence[int],
                     confidence: float = 0.95) -> Timing:
    """Time ``predict`` on one feature row at a time (a ``(1, d)`` matrix, as a live frame)."""
    x = np.asarray(x)
    return time_each(lambda i: predict(x[i:i + 1]), rows, confidence=confidence)
