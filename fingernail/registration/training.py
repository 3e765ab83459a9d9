"""Training image selection by force-space groups (dissertation §3.4.1, appendix C.1).

§3.4.1: "The images are grouped by location in the force space, first by their proximity
to the z-axis and then by their angular coordinate … A representative image from each
group is randomly selected". The group boundaries are those of the rig's calibration
regions (appendix C.1, fig. C.1; :func:`fingernail.vocab.region_of`): group 1 is the core of near-zero shear,
``|F_s| = hypot(Fx, Fy) <= 0.5 N``; groups 2–9 are 45°-wide wedges of the shear angle
``θ = atan2(Fy, Fx)``, group 2 spanning ``-157.5° <= θ < -112.5°`` and each next group the
next 45° counter-clockwise in the (Fx, Fy) plane, group 9 wrapping across ±180°.

Reading of §3.4.1 on the normal force: the grouping is by shear only — fig. 3.4 draws the
group divisions in the Fx–Fy plane and the text names only "proximity to the z-axis" and
"angular coordinate" — so the default gives at most 9 groups (9 training images). The
optional ``core_normal_edges_N`` splits the near-zero-shear group by Fz (e.g. one edge in
the middle of the normal range gives 10 groups), for data sets whose normal range is wide
enough that one near-zero-shear image cannot represent it; it is off by default.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.io.errors import DataError

from fingernail.vocab import CORE_SHEAR_N, N_REGIONS, region_of

log = logging.getLogger("fingernail")

#: Groups produced by :func:`group_images` for the "force" method (the 9 calibration
#: regions: 1 core + 8 wedges), before any normal-force split of the core.
FORCE_GROUPS = tuple(range(1, N_REGIONS + 1))


def _check_forces(forces: np.ndarray) -> np.ndarray:
    f = np.asarray(forces, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"forces must be an (n, 3) array of Fx, Fy, Fz in N, got shape {f.shape}")
    if not np.all(np.isfinite(f)):
        bad = np.flatnonzero(~np.all(np.isfinite(f), axis=1))
        raise ValueError(f"forces contain non-finite values at image index(es) {bad[:10].tolist()}")
    return f


def group_images(
    forces: np.ndarray,
    indices: Sequence[int] | np.ndarray | None = None,
    *,
    method: str = "force",
    core_shear_N: float = CORE_SHEAR_N,
    core_normal_edges_N: Sequence[float] = (),
    max_gap: int = 1,
) -> np.ndarray:
    """Group images, for training selection (§3.4.1) and for the refinement loop (§3.4.6).

    Parameters
    ----------
    forces
        ``(n, 3)`` forces of all images of the data set, in capture order.
    indices
        Images to group (e.g. the ones whose search did not converge); all by default.
    method
        ``"force"`` (default): the force-space groups of §3.4.1 (see the module docstring).
        For refinement this is the default because an image the Search Model cannot
        register indicates "a mode of variation … not present in the Training Images"
        (§3.4.6), and that mode is a property of where the image sits in force space.
        ``"runs"``: connected runs in capture order (indices at most ``max_gap`` apart),
        which separates failures of distinct episodes (e.g. two repositionings).
        ``"all"``: one group, the literal reading of §3.4.6 ("these images … are grouped").
    core_shear_N
        Radius of the near-zero-shear group.
    core_normal_edges_N
        Optional Fz edges splitting the near-zero-shear group; with ``e`` edges, the core
        becomes groups ``1, 10, 11, …`` (the wedge numbers 2–9 stay those of the rig).
    max_gap
        For ``"runs"``: largest index step that still continues a run.

    Returns
    -------
    ndarray of int
        ``(len(indices),)`` group label of each selected image, in the order of ``indices``.
    """
    f = _check_forces(forces)
    n = f.shape[0]
    idx = np.arange(n) if indices is None else np.asarray(indices, dtype=np.int64).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise ValueError(f"indices must lie in [0, {n}), got range [{idx.min()}, {idx.max()}]")
    if method == "force":
        g = region_of(f[idx], core_shear_N)
        edges = np.sort(np.asarray(core_normal_edges_N, dtype=np.float64))
        if edges.size:
            level = np.searchsorted(edges, f[idx, 2], side="right")  # 0 … len(edges)
            g = np.where((g == 1) & (level > 0), N_REGIONS + level, g)
        return g
    if method == "runs":
        if max_gap < 1:
            raise ValueError(f"max_gap must be >= 1, got {max_gap}")
        if idx.size == 0:
            return np.zeros(0, dtype=np.int64)
        order = np.argsort(idx, kind="stable")
        s = idx[order]
        run = np.concatenate([[1], 1 + np.cumsum(np.diff(s) > max_gap)])
        out = np.empty_like(run)
        out[order] = run
        return out
    if method == "all":
        return np.ones(idx.size, dtype=np.int64)
    raise ValueError(f"method must be 'force', 'runs' or 'all', got {method!r}")


def pick_representatives(groups: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One uniformly random member (position into ``groups``) of each distinct group.

    Returned in increasing group label order; deterministic for a given generator state.
    """
    g = np.asarray(groups).reshape(-1)
    labels = np.unique(g)
    # one uniform draw per element, the smallest per group wins: a uniform random member,
    # vectorised and independent of how many groups there are
    u = rng.random(g.size)
    order = np.lexsort((u, g))
    first = np.concatenate([[True], g[order][1:] != g[order][:-1]]) if g.size else np.zeros(0, bool)
    chosen = order[first]
    assert len(chosen) == len(labels)
    return chosen


def select_training(
    forces: np.ndarray,
    rng: np.random.Generator,
    *,
    core_shear_N: float = CORE_SHEAR_N,
    core_normal_edges_N: Sequence[float] = (),
) -> pd.DataFrame:
    """Choose the training images: one random image per non-empty force-space group (§3.4.1).

    Parameters
    ----------
    forces
        ``(n, 3)`` measured Fx, Fy, Fz in N of every image, in capture order.
    rng
        The only source of randomness; same state → same choice.
    core_shear_N, core_normal_edges_N
        See :func:`group_images`.

    Returns
    -------
    DataFrame
        One row per image: ``image_index`` (0-based position in ``forces``), ``group``
        (1 = near-zero shear, 2–9 = wedges, 10+ = optional normal-force split of the core),
        ``shear_N``, ``angle_deg`` (atan2(Fy, Fx)) and ``chosen`` (True for the one
        representative of its group). Typically 9 (or 10 with a core split) chosen rows.
    """
    f = _check_forces(forces)
    if f.shape[0] == 0:
        raise ValueError("forces is empty: there are no images to choose training images from")
    groups = group_images(f, method="force", core_shear_N=core_shear_N,
                          core_normal_edges_N=core_normal_edges_N)
    chosen = np.zeros(f.shape[0], dtype=bool)
    chosen[pick_representatives(groups, rng)] = True
    return pd.DataFrame({
        "image_index": np.arange(f.shape[0], dtype=np.int64),
        "group": groups.astype(np.int64),
        "shear_N": np.hypot(f[:, 0], f[:, 1]),
        "angle_deg": np.rad2deg(np.arctan2(f[:, 1], f[:, 0])),
        "chosen": chosen,
    })


def in_view_member(training: pd.DataFrame, chosen: int, in_view: Callable[[int], bool],
                   image_path: Callable[[int], Path], why: str = "the finger is partly outside the frame",
                   remedy: str = "frame the camera wider") -> int:
    """The training image to click for ``chosen``'s group.

    ``chosen`` itself, or, if its finger is not wholly in the image (nobody can click it), the
    member of its training group nearest to it in capture order whose finger is.

    Parameters
    ----------
    training
        The training table: ``image`` (number) and ``group`` per image (§3.4.1).
    chosen
        The group's randomly chosen image.
    in_view
        Whether an image can be clicked.
    image_path
        An image's file, for the error.
    why, remedy
        What ``in_view`` refusing means and what to do, for the warning and the error.

    Raises
    ------
    DataError
        Naming ``chosen``'s image, when no image of the group can be clicked.
    """
    if in_view(chosen):
        return chosen
    t = training.set_index("image")
    members = t.index[t["group"] == t.at[chosen, "group"]].to_numpy(np.int64)
    for k in members[np.argsort(np.abs(members - chosen), kind="stable")]:
        if in_view(int(k)):
            log.warning("training image %06d.png: %s; its group's image %06d.png is annotated instead",
                        chosen, why, int(k))
            return int(k)
    raise DataError(image_path(chosen), f"{why} in this and every other image of its training group "
                    f"({int(t.at[chosen, 'group'])}): {remedy}")
