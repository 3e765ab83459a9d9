"""Which images to calibrate on: strategies that choose a data set's calibration images, and
the error each reaches against the number of images it uses.

Chapter 4 removes images at random (§4.5.2.2) and the error grows; the grids themselves are
fixed in advance (§4.3.2). Here a data set's recorded images are a *pool* the strategies
choose from, retrospectively, and EigenNail (§4.4.2) fitted on each choice predicts the same
held-out test images, so every strategy is measured on the same images at equal image counts:

``random``
    Images drawn at random (the dissertation's reduction).
``coarse_grid``
    The grid made coarser: images evenly spaced along the session's recording order, so every
    placement and region keeps its share (a fixed design, chosen before any image).
``space_filling``
    Greedy maximin in force space: each next image the one farthest (in N, eq. 3.8's distance)
    from every image chosen so far. Uses the forces only, so a rig can run it closed loop.
``spread_per_placement``
    The same within each placement of the finger (trajectory, §4.3.3): the next image comes
    from the placement with the smallest share chosen so far, farthest in force from that
    placement's chosen images. Forces and placements only: a rig runs it by choosing each
    placement's targets spread over its region.
``d_optimal``
    Greedy D-optimal design for a quadratic response in force (1, F, and the six products
    F_a F_b): each next image the one of largest leverage under the images chosen so far. Forces
    only, as ``space_filling``.
``committee``
    Uncertainty sampling: a first block chosen space-filling, then blocks of the images on which
    a bootstrap committee of EigenNail models fitted on the current choice disagrees most (the
    trace of the committee's force covariance), each pick damping its force neighbours' scores
    (a Gaussian of the registration error's kernel width) so that a block does not repeat one
    force. It reads the candidates' images, which a closed-loop session has only after capture:
    retrospectively it is the upper bound of what model-driven choice can give.
``committee_per_placement``
    The committee's scores, each pick from the placement with the smallest share chosen so far
    (as ``spread_per_placement``): uncertainty sampling that cannot crowd into a few placements.

Budgets are fractions of the pool; ``full`` (the whole pool) is the reference every strategy
is compared with, repeat by repeat.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fingernail.models.eigennail import EigenNail
from fingernail.seeds import derive_rng

STRATEGIES = ("random", "coarse_grid", "space_filling", "spread_per_placement", "d_optimal", "committee",
              "committee_per_placement")
FULL = "full"


class ConfigSettings:
    """Settings read from a configuration mapping (lists become tuples) and given back as plain
    values (Snakemake parameters, file metadata)."""

    @classmethod
    def from_config(cls, cfg: dict | None):
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in dict(cfg or {}).items()})

    def as_params(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class DesignSettings(ConfigSettings):
    """How the strategies are compared (``analysis.calibration`` in the configuration).

    ``budgets`` are fractions of the pool; ``n_repeats`` random test/pool splits (the test set
    ``test_fraction`` of the images, as the validation's 25 %); the committee's first block is
    ``start_fraction`` of the pool, each later block ``block_fraction``, with ``committee_size``
    bootstrap members; ``diversity_N`` the width of the damping of a pick's force neighbours
    (0.25 N: the registration error's kernel, eq. 3.9).
    """

    strategies: tuple[str, ...] = STRATEGIES
    budgets: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.75)
    n_repeats: int = 10
    test_fraction: float = 0.25
    start_fraction: float = 0.05
    block_fraction: float = 0.05
    committee_size: int = 8
    diversity_N: float = 0.25
    variance_kept: float = 0.99

    def __post_init__(self) -> None:
        unknown = [s for s in self.strategies if s not in STRATEGIES]
        if unknown:
            raise ValueError(f"unknown calibration strategies {unknown}; expected some of {STRATEGIES}")
        if not self.budgets or not all(0 < b < 1 for b in self.budgets):
            raise ValueError(f"budgets must be fractions of the pool in (0, 1), got {self.budgets}")
        if not 0 < self.test_fraction < 1:
            raise ValueError(f"test_fraction must be in (0, 1), got {self.test_fraction}")
        if not (0 < self.start_fraction < 1 and 0 < self.block_fraction < 1):
            raise ValueError("start_fraction and block_fraction must be in (0, 1)")
        if self.committee_size < 2 or self.n_repeats < 1:
            raise ValueError("committee_size must be ≥ 2 and n_repeats ≥ 1")
        if self.diversity_N <= 0 or len(set(self.strategies)) != len(self.strategies):
            raise ValueError("diversity_N must be > 0 and each strategy named once")



def budget_count(n_pool: int, fraction: float) -> int:
    """Images a budget ``fraction`` of a pool of ``n_pool`` allows (at least 3: EigenNail needs a spread)."""
    return int(min(n_pool, max(3, round(fraction * n_pool))))


# --- orderings from the forces alone ----------------------------------------------------------


def space_filling_order(forces: np.ndarray, n: int | None = None, existing: np.ndarray | None = None) -> np.ndarray:
    """Greedy maximin order of forces: each next the one farthest from all chosen and from what
    exists (eq. 3.8's distance; ties: the lowest index).

    Parameters
    ----------
    forces
        The candidates ``(m, 3)`` [N].
    n
        How many to order (default all); every prefix is that size's greedy choice.
    existing
        Forces already there ``(e, 3)`` [N]; with none, the first is the candidate nearest the
        candidates' mean force.

    Returns
    -------
    ndarray
        ``n`` indices into ``forces``, in the order chosen.
    """
    f = np.asarray(forces, np.float64)
    m = len(f)
    n = m if n is None else min(int(n), m)
    if n <= 0:
        return np.zeros(0, np.int64)
    e = np.zeros((0, 3)) if existing is None else np.asarray(existing, np.float64).reshape(-1, 3)
    if len(e):
        nearest = np.min(np.linalg.norm(f[:, None, :] - e[None, :, :], axis=2), axis=1)
    else:
        nearest = np.full(m, np.inf)
    order = np.empty(n, np.int64)
    for k in range(n):
        if k == 0 and not len(e):
            j = int(np.argmin(np.linalg.norm(f - f.mean(axis=0), axis=1)))
        else:
            j = int(np.argmax(nearest))
        order[k] = j
        nearest = np.minimum(nearest, np.linalg.norm(f - f[j], axis=1))
        nearest[j] = -1.0                      # chosen: never again
    return order


def spread_per_placement_order(forces: np.ndarray, placement: np.ndarray, n: int | None = None) -> np.ndarray:
    """Greedy maximin within placements, placements kept in proportion: each next index from
    the placement with the smallest chosen share (ties: the larger placement, then the lower
    label), the one farthest in force from that placement's chosen images (its first: the
    one nearest its mean force). Returns the first ``n`` (default all) indices."""
    f = np.asarray(forces, np.float64)
    lab = np.asarray(placement)
    m = len(f)
    n = m if n is None else min(int(n), m)
    groups = [np.flatnonzero(lab == g) for g in np.unique(lab)]
    orders = [g[space_filling_order(f[g])] for g in groups]      # each placement's own greedy order
    sizes = np.array([g.size for g in groups], np.float64)
    taken = np.zeros(len(groups), np.int64)
    out = np.empty(n, np.int64)
    for k in range(n):
        share = np.where(taken < sizes, taken / sizes, np.inf)
        g = int(np.lexsort((np.arange(len(groups)), -sizes, share))[0])
        out[k] = orders[g][taken[g]]
        taken[g] += 1
    return out


def quadratic_design(forces: np.ndarray) -> np.ndarray:
    """Rows ``[1, Fx, Fy, Fz, Fx², Fy², Fz², FxFy, FxFz, FyFz]`` of a quadratic response in force."""
    f = np.asarray(forces, np.float64)
    x, y, z = f[:, 0], f[:, 1], f[:, 2]
    return np.column_stack([np.ones(len(f)), x, y, z, x * x, y * y, z * z, x * y, x * z, y * z])


def d_optimal_order(forces: np.ndarray, n: int | None = None, ridge: float = 1e-6) -> np.ndarray:
    """Greedy D-optimal order for :func:`quadratic_design`: starting from the space-filling
    first image, each next image maximises ``det(XᵀX + εI)`` (:func:`greedy_d_optimal`).
    ``ridge`` ε (relative to the design's scale) makes the first steps well posed; once ``M`` is
    full rank it no longer matters."""
    x = quadratic_design(forces)
    m, p = x.shape
    n = m if n is None else min(int(n), m)
    if n <= 0:
        return np.zeros(0, np.int64)
    eps = ridge * float(np.mean(np.sum(x * x, axis=1)))
    return greedy_d_optimal(x, np.eye(p) / eps, n, first=int(space_filling_order(forces, 1)[0]))


def greedy_d_optimal(x: np.ndarray, information_inverse: np.ndarray, n: int, first: int | None = None) -> np.ndarray:
    """Rows of a design in greedy D-optimal order.

    Each next row is the one of largest leverage ``xᵀ M⁻¹ x`` not yet chosen (ties: the lowest
    index), the one that makes ``det M`` grow most; ``M⁻¹`` is updated by Sherman–Morrison.

    Parameters
    ----------
    x
        The candidates' design rows ``(m, p)``.
    information_inverse
        ``M⁻¹`` ``(p, p)`` of what is already there (ridged so that it exists).
    n
        How many rows to choose (at most ``m``).
    first
        The first row, given instead of chosen.

    Returns
    -------
    ndarray
        ``n`` row indices, in the order chosen.
    """
    minv = np.array(information_inverse, np.float64)
    order = np.empty(n, np.int64)
    free = np.ones(len(x), bool)
    for k in range(n):
        if k == 0 and first is not None:
            j = first
        else:
            lev = np.einsum("ij,jk,ik->i", x, minv, x)
            lev[~free] = -np.inf
            j = int(np.argmax(lev))
        order[k], free[j] = j, False
        v = minv @ x[j]
        minv -= np.outer(v, v) / (1.0 + x[j] @ v)
    return order


def coarse_grid_choice(recording_order: np.ndarray, n: int) -> np.ndarray:
    """``n`` images evenly spaced along the recording order (positions into it)."""
    m = len(recording_order)
    n = min(int(n), m)
    if n <= 0:
        return np.zeros(0, np.int64)
    pos = np.unique(np.round(np.linspace(0, m - 1, n)).astype(np.int64))
    return np.asarray(recording_order)[pos]


# --- the committee ----------------------------------------------------------------------------


def committee_order(gram: np.ndarray, forces: np.ndarray, pool: np.ndarray, n: int, settings: DesignSettings,
                    rng: np.random.Generator, placement: np.ndarray | None = None) -> np.ndarray:
    """The committee strategy's choice of ``n`` images of ``pool`` (indices into the data set),
    in the order chosen.

    ``gram`` is the data set's Gram matrix (:meth:`EigenNail.prepare`), ``forces`` ``(N, 3)``.
    The first block is space-filling (within placements, given ``placement`` ``(N,)``); every
    later block is picked by the disagreement of ``settings.committee_size`` EigenNail models,
    each fitted on a bootstrap resample of the images chosen so far, on the pool's remaining
    images — with ``placement``, each pick from the placement of smallest chosen share.
    """
    pool = np.asarray(pool, np.int64)
    n = min(int(n), pool.size)
    f = np.asarray(forces, np.float64)
    start = max(3, min(n, int(round(settings.start_fraction * pool.size))))
    block = max(1, int(round(settings.block_fraction * pool.size)))
    if placement is None:
        chosen = list(pool[space_filling_order(f[pool], start)])
    else:
        placement = np.asarray(placement)
        chosen = list(pool[spread_per_placement_order(f[pool], placement[pool], start)])
        labels, sizes = np.unique(placement[pool], return_counts=True)
    model = EigenNail(variance_kept=settings.variance_kept)
    while len(chosen) < n:
        sel = np.asarray(chosen, np.int64)
        rest = pool[~np.isin(pool, sel)]
        preds = np.stack([model.fit_predict(gram, boot, rest, f[boot])
                          for boot in (sel[rng.integers(0, sel.size, sel.size)]
                                       for _ in range(settings.committee_size))])
        score = preds.var(axis=0).sum(axis=1)          # trace of the committee's covariance
        available = np.ones(rest.size, bool)           # (a pick's score is damped to 0 by its own force)
        if placement is not None:
            taken = np.array([(placement[sel] == g).sum() for g in labels], np.float64)
            where = np.searchsorted(labels, placement[rest])
        for _ in range(min(block, n - len(chosen))):
            if placement is None:
                j = int(np.argmax(np.where(available, score, -np.inf)))
            else:                                      # the least covered placement with candidates left
                share = np.where(np.bincount(where[available], minlength=labels.size) > 0, taken / sizes, np.inf)
                g = int(np.lexsort((np.arange(labels.size), -sizes, share))[0])
                j = int(np.argmax(np.where(available & (where == g), score, -np.inf)))
                taken[g] += 1
            chosen.append(int(rest[j]))
            available[j] = False
            d2 = np.sum((f[rest] - f[rest[j]]) ** 2, axis=1)
            score = score * (1.0 - np.exp(-0.5 * d2 / settings.diversity_N ** 2))
    return np.asarray(chosen[:n], np.int64)


# --- the comparison ---------------------------------------------------------------------------


def split_test_pool(n: int, test_fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Sorted ``(test, pool)`` indices: ``round(test_fraction · n)`` test images (at least 1,
    at most ``n − 3``: the pool keeps three)."""
    n_test = int(min(n - 3, max(1, round(test_fraction * n))))
    if n_test < 1:
        raise ValueError(f"need at least 4 images to hold out a test set, got {n}")
    perm = rng.permutation(n)
    return np.sort(perm[:n_test]), np.sort(perm[n_test:])


def rms_row(pred: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Per-axis and overall (pooled over the axes, as the validation's) RMS of ``pred − truth``."""
    sq = np.mean((np.asarray(pred) - np.asarray(truth)) ** 2, axis=0)
    return {"rms_fx_N": float(np.sqrt(sq[0])), "rms_fy_N": float(np.sqrt(sq[1])), "rms_fz_N": float(np.sqrt(sq[2])),
            "rms_overall_N": float(np.sqrt(sq.mean()))}


def compare_strategies(x: np.ndarray, forces: np.ndarray, images: np.ndarray, placement: np.ndarray,
                       settings: DesignSettings, study_seed: int, session_id: str,
                       progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Every strategy at every budget, over ``settings.n_repeats`` test/pool splits.

    Parameters
    ----------
    x
        ``(N, d)`` EigenNail's features of the data set (registered green pixels).
    forces
        ``(N, 3)`` measured forces [N].
    images
        ``(N,)`` the image numbers (the session's recording order).
    placement
        ``(N,)`` each image's placement (its trajectory).
    settings, study_seed, session_id
        What is compared, and the seeds (each repeat's split from the study seed, the session and
        the repeat; each strategy's draws from those and the strategy's name).
    progress
        Called with 1 after each repeat.

    Returns
    -------
    DataFrame
        One row per repeat, strategy (and ``full``: the whole pool) and budget: ``repeat,
        strategy, budget, n_images, rms_fx_N, rms_fy_N, rms_fz_N, rms_overall_N`` on the
        repeat's test images.
    """
    f = np.asarray(forces, np.float64)
    n = len(f)
    if x.shape[0] != n or len(images) != n or len(placement) != n:
        raise ValueError(f"features ({x.shape[0]}), forces ({n}), image numbers ({len(images)}) and placements "
                         f"({len(placement)}) must have a row per image")
    model = EigenNail(variance_kept=settings.variance_kept)
    gram = model.prepare(x)
    rank = np.argsort(np.argsort(np.asarray(images), kind="stable"), kind="stable")   # position in recording order
    placement = np.asarray(placement)
    rows = []
    for r in range(settings.n_repeats):
        test, pool = split_test_pool(n, settings.test_fraction, derive_rng(study_seed, session_id, "calibration_design",
                                                                          str(r)))
        counts = {b: budget_count(pool.size, b) for b in settings.budgets}
        top = max(counts.values())

        def fitted(train: np.ndarray) -> dict[str, float]:
            return rms_row(model.fit_predict(gram, np.asarray(train, np.int64), test, f[train]), f[test])

        rows.append({"repeat": r, "strategy": FULL, "budget": 1.0, "n_images": int(pool.size), **fitted(pool)})
        nested: dict[str, np.ndarray] = {}
        for s in settings.strategies:
            # each strategy's own stream: its choice does not depend on which others are compared
            rng = derive_rng(study_seed, session_id, "calibration_design", str(r), s)
            if s == "random":
                nested[s] = rng.permutation(pool)
            elif s == "space_filling":
                nested[s] = pool[space_filling_order(f[pool], top)]
            elif s == "spread_per_placement":
                nested[s] = pool[spread_per_placement_order(f[pool], placement[pool], top)]
            elif s == "d_optimal":
                nested[s] = pool[d_optimal_order(f[pool], top)]
            elif s == "committee":
                nested[s] = committee_order(gram, f, pool, top, settings, rng)
            elif s == "committee_per_placement":
                nested[s] = committee_order(gram, f, pool, top, settings, rng, placement=placement)
        by_recording = pool[np.argsort(rank[pool], kind="stable")]
        for s in settings.strategies:
            for b, k in counts.items():
                train = coarse_grid_choice(by_recording, k) if s == "coarse_grid" else nested[s][:k]
                rows.append({"repeat": r, "strategy": s, "budget": float(b), "n_images": int(len(train)),
                             **fitted(train)})
        if progress is not None:
            progress(1)
    return pd.DataFrame(rows)


def dataset_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per strategy and budget of one data set: the mean over repeats of the test RMS, and the
    mean paired difference from ``full`` (``minus_full_N``, the same repeat's whole pool)."""
    full = table[table["strategy"] == FULL].set_index("repeat")["rms_overall_N"]
    t = table.assign(minus_full_N=table["rms_overall_N"].to_numpy() - full.loc[table["repeat"]].to_numpy())
    cols = ["n_images", "rms_fx_N", "rms_fy_N", "rms_fz_N", "rms_overall_N", "minus_full_N"]
    return t.groupby(["strategy", "budget"], sort=False)[cols].mean().reset_index()


def efficiency_table(per_dataset: pd.DataFrame, confidence: float = 0.95, by: str = "subject") -> pd.DataFrame:
    """Across subjects, per strategy and budget: the mean test RMS with its t-interval, the
    mean difference from the full pool with its interval, and ``reaches_full``: the strategy's
    mean error within the full pool's interval (at most its upper end).

    ``per_dataset`` holds :func:`dataset_summary` rows with a ``by`` column (each subject's data
    sets — fingers, LEDs — averaged first, so the interval is over people, as the reduction's).
    """
    from fingernail.study.stats import mean_ci

    rows = []
    for (s, b), d in per_dataset.groupby(["strategy", "budget"], sort=False):
        per = d.groupby(by)[["rms_overall_N", "minus_full_N", "n_images", "session_min"]].mean() \
            if "session_min" in d else d.groupby(by)[["rms_overall_N", "minus_full_N", "n_images"]].mean()
        m, h, _, k = mean_ci(per["rms_overall_N"], confidence)
        dm, dh, _, _ = mean_ci(per["minus_full_N"], confidence)
        # images and minutes averaged as the errors are: over subjects, each subject's data sets first
        row = {"strategy": s, "budget": float(b), "n_images_mean": float(per["n_images"].mean()),
               f"n_{by}s": k, "n_datasets": int(len(d)), "rms_overall_N": m, "ci_low_N": m - h, "ci_high_N": m + h,
               "minus_full_N": dm, "minus_full_ci_low_N": dm - dh, "minus_full_ci_high_N": dm + dh}
        if "session_min" in d:
            row["session_min_mean"] = float(per["session_min"].mean())
        rows.append(row)
    out = pd.DataFrame(rows)
    full = out[out["strategy"] == FULL]
    upper = float(full["ci_high_N"].iloc[0]) if len(full) and np.isfinite(full["ci_high_N"].iloc[0]) \
        else float(full["rms_overall_N"].iloc[0]) if len(full) else np.nan
    out["reaches_full"] = out["rms_overall_N"] <= upper
    return out


def smallest_reaching_budget(efficiency: pd.DataFrame) -> dict[str, float]:
    """Per strategy, the smallest budget at which it reaches the full pool's error (NaN if none)."""
    out = {}
    for s, d in efficiency[efficiency["strategy"] != FULL].groupby("strategy", sort=False):
        ok = d.loc[d["reaches_full"], "budget"]
        out[str(s)] = float(ok.min()) if len(ok) else float("nan")
    return out


def strategy_order(strategies: Sequence[str]) -> list[str]:
    """The strategies in :data:`STRATEGIES` order, ``full`` last."""
    known = [s for s in STRATEGIES if s in strategies]
    return known + [FULL] if FULL in strategies else known
