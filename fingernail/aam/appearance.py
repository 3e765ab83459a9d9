"""Appearance model (§3.4.5): PCA of ``c = [W_s b_s; b_g]`` with ``W_s = r I``."""

from __future__ import annotations

import numpy as np

from fingernail.pca import PCAModel, fit_pca

WEIGHTS = ("dissertation", "cootes")


def shape_weight(shape_var: np.ndarray, texture_var: np.ndarray, rule: str = "dissertation"
                 ) -> float:
    """``r`` of ``W_s = r I`` from the total shape and texture variances λ_s, λ_g.

    ``"dissertation"`` (default, §3.4.5): the variance ratio r = λ_g/λ_s.
    ``"cootes"`` (Cootes et al. 2001): r² = λ_g/λ_s, which gives the weighted shape
    parameters the same total variance as the texture parameters.
    """
    if rule not in WEIGHTS:
        raise ValueError(f"unknown appearance weight {rule!r}; expected one of {WEIGHTS}")
    ls, lg = float(np.sum(shape_var)), float(np.sum(texture_var))
    if ls <= 0 or lg <= 0:
        return 1.0
    ratio = lg / ls
    return ratio if rule == "dissertation" else float(np.sqrt(ratio))


def fit_appearance(b_s: np.ndarray, b_g: np.ndarray, r: float,
                   variance_kept: float = 0.99) -> tuple[PCAModel, np.ndarray]:
    """PCA of the combined parameters; returns the model and the training ``c``."""
    x = np.hstack([r * np.asarray(b_s), np.asarray(b_g)])
    pca = fit_pca(x, variance_kept=variance_kept)
    return pca, pca.project(x)
