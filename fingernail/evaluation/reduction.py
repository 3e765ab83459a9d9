"""Data-set size reduction (dissertation §4.5.2.2, figs 4.10–4.12).

Images are removed at random to leave ``round(n · (1 − fraction))`` of them; the models are
then validated again on their own repeated splits. Each reduced subset is seeded by the
study seed, the session and the fraction, so it is the same for every analysis that uses it
(validation, observability).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fingernail.seeds import derive_rng


def fraction_label(fraction: float) -> str:
    """A stable text form of a removed fraction for seeds and file keys (``0.1667``)."""
    return f"{fraction:.4f}"


def kept_count(n: int, fraction: float) -> int:
    """Images left when ``fraction`` of ``n`` are removed (at least 3, to split)."""
    if not 0 <= fraction < 1:
        raise ValueError(f"removed fraction must be in [0, 1), got {fraction}")
    return max(3, int(round(n * (1.0 - fraction))))


def reduced_subset(n: int, fraction: float, study_seed: int, session_id: str) -> np.ndarray:
    """Sorted indices of the images kept when ``fraction`` of ``n`` are removed at random.

    ``fraction = 0`` keeps every image (the full data set).
    """
    keep = kept_count(n, fraction)
    if keep >= n:
        return np.arange(n)
    rng = derive_rng(study_seed, session_id, "reduction", fraction_label(fraction))
    return np.sort(rng.choice(n, size=keep, replace=False))


def reduced_subsets(n: int, fractions: Sequence[float], study_seed: int, session_id: str) -> dict[float, np.ndarray]:
    """The full set (fraction 0) and each reduced subset, by removed fraction."""
    out = {0.0: np.arange(n)}
    for f in fractions:
        out[float(f)] = reduced_subset(n, float(f), study_seed, session_id)
    return out
