"""Observability and identifiability of a calibration data set (dissertation §4.5.2.3, eqs 4.6–4.9).

The text applies the indices of Sun & Hollerbach [80] to "the corresponding calibration
matrices" without naming them. Two readings (``matrix``):

- ``"eigennail_design"`` (default): the design of the prediction model's own calibration,
  eq. 4.4 ``F = K w + F_0`` — rows ``[w_1 … w_k 1]``, the images' Nail-Space coordinates
  under the EigenNails of those images (99 % of the variance, eq. 4.3) with the constant
  column. Its conditioning decides how well ``K`` and ``F_0`` are determined, and it depends
  on the images (so on the LED). The coordinates are taken on the 0–1 intensity scale the
  text's pixels are on (fig. 4.5). The constant column's singular value is ``sqrt(P)`` and
  the coordinates' are ``sqrt((P−1)λ_i)``; on that scale, for the study's textures,
  ``sqrt(P)`` lies between them, so ``I = sqrt(λ_1/λ_k)`` and the index does not depend on
  the unit (on 0–255 it would: ``sqrt(P)`` becomes the smallest).
- ``"force_design"``: the design matrix of the linear model each pixel is calibrated by,
  ``p = a fx + b fy + c fz + d`` — rows ``[Fx Fy Fz 1]`` (N) over the data set's force
  points — which depends on the grid alone, never on the images or the LED.
  ``"force_design_scaled"`` divides each column by its RMS first (unit-free). Scaling the
  EigenNail design the same way would make every index trivial (its columns are
  orthogonal), so it is not offered.

With ``N`` parameters, ``M = 1`` equation per pose and ``P`` poses (images), for singular
values ``μ_1 ≥ … ≥ μ_N``:

- ``O1 = (μ_1 ⋯ μ_N)^(1/N) / sqrt(M P)`` (4.6), ``O2 = μ_N / μ_1`` (4.7), ``O3 = μ_N`` (4.8),
  ``O4 = μ_N² / μ_1`` (4.9), and the identifiability index ``I = μ_1 / μ_N`` (condition
  number; < 100 "identifiable", Schröer [70]).

The indices are reported as computed; note that appendix A (and [80]) call larger O1–O4
better, §4.5.2.3 says lower.
"""

from __future__ import annotations

import numpy as np

MATRICES = ("eigennail_design", "force_design", "force_design_scaled")
FORCE_MATRICES = ("force_design", "force_design_scaled")


def eigennail_design_matrix(coordinates: np.ndarray) -> np.ndarray:
    """``[w 1]`` ``(P, k + 1)``: Nail-Space coordinates with eq. 4.4's constant column."""
    w = np.asarray(coordinates, dtype=np.float64)
    if w.ndim != 2 or w.shape[0] < w.shape[1] + 1:
        raise ValueError(f"coordinates must be (P, k) with P > k, got shape {w.shape}")
    return np.hstack([w, np.ones((w.shape[0], 1))])


def calibration_matrix(forces: np.ndarray, matrix: str = "force_design") -> np.ndarray:
    """The ``(P, 4)`` force-design matrix whose singular values the indices use (see the module text)."""
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] < 4:
        raise ValueError(f"forces must be (P >= 4, 3), got shape {f.shape}")
    if matrix not in FORCE_MATRICES:
        raise ValueError(f"matrix must be one of {FORCE_MATRICES}, got {matrix!r}")
    c = np.hstack([f, np.ones((f.shape[0], 1))])
    if matrix == "force_design_scaled":
        rms = np.sqrt(np.mean(c ** 2, axis=0))
        c = c / np.where(rms > 0, rms, 1.0)
    return c


def observability_indices(c: np.ndarray, equations_per_pose: int = 1, o5: bool = False) -> dict[str, float]:
    """O1–O4 (eqs 4.6–4.9) and the condition number of a calibration matrix ``c`` ``(M·P, N)``;
    with ``o5`` also appendix A's O5 = Σ 1/μ_j² (A.57)."""
    c = np.asarray(c, dtype=np.float64)
    mu = np.linalg.svd(c, compute_uv=False)
    n = mu.size
    poses = c.shape[0] / equations_per_pose
    mu_1, mu_n = float(mu[0]), float(mu[-1])
    with np.errstate(divide="ignore"):
        o1 = float(np.exp(np.mean(np.log(mu)))) / np.sqrt(equations_per_pose * poses)
    out = {"O1": o1, "O2": mu_n / mu_1, "O3": mu_n, "O4": mu_n ** 2 / mu_1,
           "condition_number": mu_1 / mu_n if mu_n > 0 else float("inf"), "n_parameters": n,
           "n_poses": int(poses)}
    if o5:
        with np.errstate(divide="ignore"):
            out["O5"] = float(np.sum(1.0 / mu ** 2))
    return out


def grid_observability(forces: np.ndarray, matrix: str = "force_design") -> dict[str, float]:
    """The indices of a data set's force points (one pose per image)."""
    return observability_indices(calibration_matrix(forces, matrix))
