"""Calibration grids, friction cone, regions and region orders (§4.3.2, §4.3.3, C.1).

Forces are in the data frame (sensor convention, see :mod:`fingernail.acquisition.sim.rig`):
``(Fx, Fy, Fz)`` with pressing giving ``Fz < 0``; the *normal force* is ``-Fz`` and the
*shear* is ``(Fx, Fy)``.

Reading of the grid rule (§4.3.2), documented because the text leaves room:

- normal-force levels start at 0 N and step by ΔF = 0.25 N while below 1.5 N, by 0.5 N
  from 1.5 N while below 3.0 N, by 1.0 N from 3.0 N, up to 6 N:
  0, 0.25, …, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0 (13 levels);
- the shear spacing at a level equals that level's ΔF ("likewise distributed evenly"):
  Cartesian: the square lattice ``(i·ΔF, j·ΔF)``; cylindrical: rings ``r = k·ΔF`` with
  Δθ = 30° (12 points per ring, θ = 0°, 30°, …) plus the zero-shear point;
- only points inside the friction cone ``|shear| ≤ μ·normal`` with μ = 2/3 (§2.5.1); the
  cone is closed (boundary points kept), which gives §2.5.2's shear range of ±4 N at 6 N.

This yields 269 Cartesian and 325 cylindrical points (×3 visits: 807 / 975 images). The dissertation reports 194 and 250;
no reading tried (levels with/without 0 N, the finer or coarser ΔF at the 1.5 / 3.0 N
boundaries, open or closed cone, fixed shear spacings, μ from 0.3 to 1.2) reproduces either
exactly, so the counts differ; the structure (3 visits per point) is the dissertation's.
``coarsen`` multiplies every ΔF (a coarser grid for fast CI runs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingernail.vocab import GRID_TYPES, N_REGIONS, VISITS_PER_REGION, region_of

GRID_DENSITIES = {"full": 1.0, "coarse": 2.0}
"""Grid densities: the factor every ΔF is multiplied by (``coarse`` for quick runs)."""
MU_GRID = 2.0 / 3.0
"""Friction coefficient bounding the grid (§2.5.1)."""
_EPS = 1e-9


@dataclass(frozen=True)
class GridSpec:
    """Parameters of the grid rule (defaults: §4.3.2)."""

    kind: str = "cartesian"
    max_normal_N: float = 6.0
    mu: float = MU_GRID
    dtheta_deg: float = 30.0
    coarsen: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in GRID_TYPES:
            raise ValueError(f"grid type must be one of {GRID_TYPES}, got {self.kind!r}")
        if self.coarsen <= 0 or self.mu <= 0 or self.max_normal_N <= 0:
            raise ValueError("coarsen, mu and max_normal_N must be positive")


def normal_spacing(normal_N: float, coarsen: float = 1.0) -> float:
    """ΔF at a normal force level: 0.25 N below 1.5 N, 0.5 N below 3.0 N, else 1.0 N."""
    if normal_N < 1.5 - _EPS:
        d = 0.25
    elif normal_N < 3.0 - _EPS:
        d = 0.5
    else:
        d = 1.0
    return d * coarsen


def normal_levels(max_normal_N: float = 6.0, coarsen: float = 1.0) -> np.ndarray:
    """Normal force levels [N] from 0 to ``max_normal_N`` following :func:`normal_spacing`."""
    levels = [0.0]
    while True:
        nxt = round(levels[-1] + normal_spacing(levels[-1], coarsen), 9)
        if nxt > max_normal_N + _EPS:
            break
        levels.append(nxt)
    return np.array(levels)


def in_friction_cone(forces: np.ndarray, mu: float = MU_GRID) -> np.ndarray:
    """True where ``|(Fx, Fy)| ≤ μ·(−Fz)`` (closed cone; pressing is Fz < 0)."""
    f = np.asarray(forces, float)
    return np.hypot(f[..., 0], f[..., 1]) <= mu * (-f[..., 2]) + _EPS


def make_grid(spec: GridSpec | str = "cartesian") -> np.ndarray:
    """All grid points ``(n, 3)`` [N] (data frame, Fz ≤ 0), sorted by level then shear.

    Parameters
    ----------
    spec
        A :class:`GridSpec` or just the grid type.
    """
    if isinstance(spec, str):
        spec = GridSpec(kind=spec)
    pts = []
    for fn in normal_levels(spec.max_normal_N, spec.coarsen):
        d = normal_spacing(fn, spec.coarsen)
        limit = spec.mu * fn
        n = int(np.floor(limit / d + _EPS))
        if spec.kind == "cartesian":
            i = np.arange(-n, n + 1) * d
            sx, sy = np.meshgrid(i, i, indexing="ij")
            shear = np.column_stack([sx.ravel(), sy.ravel()])
        else:
            th = np.deg2rad(np.arange(0.0, 360.0 - _EPS, spec.dtheta_deg))
            r = np.arange(1, n + 1) * d
            rr, tt = np.meshgrid(r, th, indexing="ij")
            shear = np.vstack([[0.0, 0.0], np.column_stack([(rr * np.cos(tt)).ravel(),
                                                           (rr * np.sin(tt)).ravel()])])
        level = np.column_stack([shear, np.full(len(shear), -fn)])
        pts.append(level[in_friction_cone(level, spec.mu)])
    out = np.vstack(pts)
    out[np.abs(out) < 1e-12] = 0.0  # no −0.0 / 1e-17 from cos/sin
    return out


def region_points(points: np.ndarray, region: int) -> np.ndarray:
    """The points of ``region`` in their fixed visiting order (§4.3.3).

    Levels are visited from low to high normal force; within a level the points go ring by
    ring (by shear magnitude) and around each ring by angle, the direction alternating
    from level to level (a serpentine), so consecutive targets are close and the flotor
    never jumps far across the workspace.
    """
    p = points[region_of(points) == region]
    if len(p) == 0:
        return p
    normal = np.round(-p[:, 2], 9)
    mag = np.round(np.hypot(p[:, 0], p[:, 1]), 6)
    ang = np.round(np.mod(np.degrees(np.arctan2(p[:, 1], p[:, 0])) + 157.5, 360.0), 6)
    level_rank = np.searchsorted(np.unique(normal), normal)
    flip = np.where(level_rank % 2 == 1, -1.0, 1.0)
    order = np.lexsort((flip * ang, flip * mag, normal))
    return p[order]


def random_region_order(rng: np.random.Generator) -> str:
    """27-digit region order: each region 1–9 three times, shuffled (Table C.1)."""
    digits = np.repeat(np.arange(1, N_REGIONS + 1), VISITS_PER_REGION)
    return "".join(str(d) for d in rng.permutation(digits))


def grid_summary(points: np.ndarray) -> dict[int, int]:
    """Number of points per region."""
    reg = region_of(points)
    return {r: int(np.sum(reg == r)) for r in range(1, N_REGIONS + 1)}
