"""Observability and identifiability of a calibration data set (dissertation §4.5.2.3, eqs 4.6–4.9).

The text applies the indices of Sun & Hollerbach [80] to "the corresponding calibration
matrices" without naming them. Our reading (``matrix="force_design"``): the design matrix of
the linear model each pixel is calibrated by, ``p = a fx + b fy + c fz + d`` — rows
``[Fx Fy Fz 1]`` (N) over the data set's force points — because its conditioning decides how
well any linear force model's parameters are determined by the grid, independent of the
images. ``"force_design_scaled"`` divides each column by its RMS first (unit-free; the
condition number then no longer depends on the force unit). With ``N = 4`` parameters,
``M = 1`` equation per pose and ``P`` poses (images), for singular values ``μ_1 ≥ … ≥ μ_N``:

- ``O1 = (μ_1 ⋯ μ_N)^(1/N) / sqrt(M P)`` (4.6), ``O2 = μ_N / μ_1`` (4.7), ``O3 = μ_N`` (4.8),
  ``O4 = μ_N² / μ_1`` (4.9), and the identifiability index ``I = μ_1 / μ_N`` (condition
  number; < 100 "identifiable", Schröer [70]).

The indices are reported as computed; note that appendix A (and [80]) call larger O1–O4
better, §4.5.2.3 says lower.
"""

from __future__ import annotations

import numpy as np

MATRICES = ("force_design", "force_design_scaled")


def calibration_matrix(forces: np.ndarray, matrix: str = "force_design") -> np.ndarray:
    """The ``(P, 4)`` matrix whose singular values the indices use (see the module text)."""
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] < 4:
        raise ValueError(f"forces must be (P >= 4, 3), got shape {f.shape}")
    if matrix not in MATRICES:
        raise ValueError(f"matrix must be one of {MATRICES}, got {matrix!r}")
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
