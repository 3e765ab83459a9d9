"""Adaptive calibration sessions: each block's targets chosen from what the session has recorded.

A fixed session (§4.3.3) visits every grid point of a trajectory's region, three visits per
region. An adaptive session records a share ``fraction`` of them, chosen in closed loop: the
rig runs a block of ``block_trajectories`` trajectories, the chooser reads what the block
recorded — the *measured* force of every capture, and so which targets faulted away or were
skipped — and only then chooses the next block's targets. The first block is chosen from
nothing recorded.

What stays fixed, and why
    - The region order, the placements (the finger is lifted before every trajectory), the
      rests and the ramp-and-hold path: a chosen subset keeps its region's visiting order,
      so consecutive targets stay close.
    - Every trajectory records its share of its region's points (at least one): the
      comparison of strategies on recorded sessions found that spreading each placement's
      images (placements kept in proportion) is what lets half the images reach the full
      pool's accuracy, and that spreading in force alone, blind to placements, is worse than
      chance (``fingernail.evaluation.calibration_design``).
    - Targets are grid points (inside the friction cone, within the rig's limits).

Strategies (:data:`STRATEGIES`)
    ``full``
        Every point: the fixed grid.
    ``random``
        A random subset of the region's points: the baseline at the same image count.
    ``spread``
        Greedy maximin in force within the region: each pick farthest from the forces the
        region's earlier visits *measured* and from the picks already made for it, so each
        visit covers what the earlier ones left (a skipped target is left, and is chosen again).
    ``d_optimal``
        Greedy D-optimal for a quadratic response in force
        (:func:`~fingernail.evaluation.calibration_design.quadratic_design`) over every force
        the session measured so far: each pick the region's point of largest leverage.
    ``committee``
        The model's own uncertainty: after each block the session's model
        (:class:`~fingernail.live.session_model.SessionModel`: the AAM built on the first
        block's clicked training images, every recorded image registered, a bootstrap committee
        of EigenNails) says how much its members disagree near each candidate force; each pick
        maximises that disagreement times ``1 − exp(−d²/2h²)``, ``d`` the distance to the
        region's recorded forces and earlier picks (``h`` the committee's bandwidth), so the
        picks do not pile up where the model is unsure. The first block, with no model yet,
        is ``spread``'s. This design needs the images as they are recorded.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from fingernail.io.errors import DataError
from fingernail.vocab import REGION_ORDER_LENGTH

log = logging.getLogger("fingernail")

MODEL_FAILURES = (RuntimeError, ValueError, DataError, np.linalg.LinAlgError)
"""What a session model may fail with (too few clickable or registered images, a training image
that cannot be clicked or smoothed, a singular fit): the session then goes on by ``spread``."""

STRATEGIES = ("full", "random", "spread", "d_optimal", "committee")
"""The session modes: the fixed grid, and four ways of choosing a share of it."""
MODEL_STRATEGIES = ("committee",)
"""The designs that read the recorded images (the session runner hands them over block by block)."""
BLOCK_SIZES = (1, 3, 9, 27)
"""Trajectories per block: a divisor of the session's 27 (9: the model is refitted in the rests)."""


@dataclass(frozen=True)
class DesignParams:
    """How an adaptive session chooses its targets (see the module docstring).

    Attributes
    ----------
    strategy
        One of :data:`STRATEGIES`.
    fraction
        Share of each trajectory's region points it records (``full``: 1).
    block_trajectories
        Trajectories run before the chooser looks again (one of :data:`BLOCK_SIZES`).
    """

    strategy: str = "full"
    fraction: float = 1.0
    block_trajectories: int = 9

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"calibration design strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if not 0.0 < self.fraction <= 1.0:
            raise ValueError(f"calibration design fraction must be in (0, 1], got {self.fraction}")
        if self.strategy == "full" and self.fraction != 1.0:
            raise ValueError(f"the full design records every grid point: its fraction is 1, got {self.fraction}")
        if self.block_trajectories not in BLOCK_SIZES:
            raise ValueError(f"block_trajectories must be one of {BLOCK_SIZES}, got {self.block_trajectories}")
        if self.strategy in MODEL_STRATEGIES and self.block_trajectories == REGION_ORDER_LENGTH:
            raise ValueError(f"the {self.strategy} design refits its model between blocks: with one block of "
                             f"{REGION_ORDER_LENGTH} trajectories it never would")

    @classmethod
    def from_config(cls, spec: dict[str, Any] | None) -> DesignParams:
        """From the configuration's ``simulation.calibration_design`` (missing keys: defaults)."""
        spec = dict(spec or {})
        return cls(strategy=str(spec.get("strategy", "full")), fraction=float(spec.get("fraction", 1.0)),
                   block_trajectories=int(spec.get("block_trajectories", 9)))

    @property
    def adaptive(self) -> bool:
        """Whether the session chooses a share of the grid (a fraction of 1 is the full grid, whatever the strategy)."""
        return self.strategy != "full" and self.fraction < 1.0

    def as_dict(self) -> dict[str, Any]:
        return {"strategy": self.strategy, "fraction": self.fraction, "block_trajectories": self.block_trajectories}


def share_count(n_points: int, fraction: float) -> int:
    """Targets a trajectory of ``n_points`` region points records: ``fraction · n`` rounded half
    up, at least 1."""
    return int(min(n_points, max(1, np.floor(fraction * n_points + 0.5))))


def measured_forces(lanes: Sequence[Any]) -> list[np.ndarray]:
    """Each recorded trajectory's measured capture forces ``(n_k, 3)`` [N] (what the chooser sees)."""
    return [np.array([c.measured_N for c in lane.captures], np.float64).reshape(-1, 3) for lane in lanes]


# --- the choices: pure functions of the candidates and what is already there ------------------


def maximin_choice(candidates: np.ndarray, existing: np.ndarray, n: int) -> np.ndarray:
    """Greedy maximin: ``n`` indices into ``candidates`` ``(m, 3)``, each the candidate farthest
    from ``existing`` ``(e, 3)`` and the earlier picks (ties: the lowest index). With nothing
    existing, the first pick is the candidate nearest the candidates' mean. Sorted ascending
    (:func:`fingernail.evaluation.calibration_design.space_filling_order`)."""
    from fingernail.evaluation.calibration_design import space_filling_order

    return np.sort(space_filling_order(candidates, n, existing=existing))


def d_optimal_choice(candidates: np.ndarray, existing: np.ndarray, n: int, ridge: float = 1e-6) -> np.ndarray:
    """Greedy D-optimal: ``n`` indices into ``candidates``, each maximising
    ``det(XᵀX + εI)`` of the quadratic design of ``existing`` and the picks so far — the
    candidate of largest leverage (:func:`fingernail.evaluation.calibration_design.greedy_d_optimal`).
    ``ε`` is ``ridge`` times the candidates' mean squared design row (it only settles the first
    picks while the design is rank-deficient). Sorted ascending."""
    from fingernail.evaluation.calibration_design import greedy_d_optimal, quadratic_design

    xc = quadratic_design(np.asarray(candidates, np.float64))
    n = min(int(n), len(xc))
    if n <= 0:
        return np.zeros(0, np.int64)
    xe = quadratic_design(np.asarray(existing, np.float64).reshape(-1, 3))
    eps = ridge * float(np.mean(np.sum(xc * xc, axis=1)))
    return np.sort(greedy_d_optimal(xc, np.linalg.inv(xe.T @ xe + eps * np.eye(xc.shape[1])), n))


def uncertainty_choice(candidates: np.ndarray, uncertainty: np.ndarray, existing: np.ndarray, n: int,
                       bandwidth_N: float) -> np.ndarray:
    """Greedy: ``n`` indices into ``candidates``, each maximising ``uncertainty · (1 −
    exp(−d²/2h²))`` with ``d`` its distance to ``existing`` and the earlier picks and ``h``
    = ``bandwidth_N`` (ties: the lowest index). Sorted ascending."""
    c = np.asarray(candidates, np.float64)
    u = np.asarray(uncertainty, np.float64)
    n = min(int(n), len(c))
    e = np.asarray(existing, np.float64).reshape(-1, 3)
    d2 = (np.min(np.sum((c[:, None, :] - e[None, :, :]) ** 2, axis=2), axis=1) if len(e)
          else np.full(len(c), np.inf))
    free = np.ones(len(c), bool)
    picks = np.empty(max(n, 0), np.int64)
    for k in range(n):
        score = np.where(free, u * (1.0 - np.exp(-d2 / (2 * bandwidth_N ** 2))), -np.inf)
        j = int(np.argmax(score))
        picks[k], free[j] = j, False
        d2 = np.minimum(d2, np.sum((c - c[j]) ** 2, axis=1))
    return np.sort(picks)


# --- the chooser the session runner calls -----------------------------------------------------


class TargetChooser(Protocol):
    """Chooses each block's targets from what the session has recorded (the runner's hook)."""

    block_trajectories: int
    needs_images: bool            # the runner writes each block's images before the next choice

    def choose(self, regions: Sequence[int], region_points: Sequence[np.ndarray], first: int,
               recorded: Sequence[Any], images: Sequence[np.ndarray] = ()) -> list[np.ndarray]:
        """Targets of trajectories ``first + 1 … first + block`` (each a subset of its region's
        points in their visiting order), given the :class:`~fingernail.acquisition.trajectory.LaneResult`
        of every trajectory before ``first + 1`` and (``needs_images``) the images written
        since the last choice, in capture order."""

    def planned_images(self, region_points: Sequence[np.ndarray]) -> int:
        """Images the session will ask for (before faults and skips)."""

    def settings(self) -> dict[str, Any]:
        """What ``session.json`` records about the design."""


class DesignChooser:
    """A :class:`TargetChooser` for :class:`DesignParams` (``rng`` draws the ``random`` subsets;
    ``model`` is the ``committee``'s :class:`~fingernail.live.session_model.SessionModel`)."""

    def __init__(self, params: DesignParams, rng: np.random.Generator, model: Any = None) -> None:
        if (params.strategy in MODEL_STRATEGIES) != (model is not None):
            raise ValueError(f"the {params.strategy} design " + ("needs a session model" if model is None
                                                                else "does not use a session model"))
        self.params, self.rng, self.model = params, rng, model
        self.block_trajectories = params.block_trajectories
        self.needs_images = model is not None
        self._seen: list[np.ndarray] = []       # the trajectories the model has been given
        self._model_ready = False
        self.fallbacks: list[str] = []           # blocks chosen by spread because the model failed

    def planned_images(self, region_points: Sequence[np.ndarray]) -> int:
        return sum(share_count(len(p), self.params.fraction) for p in region_points)

    def settings(self) -> dict[str, Any]:
        out = self.params.as_dict()
        if self.model is not None:
            out["model_fallbacks"] = list(self.fallbacks)
        return out

    def choose(self, regions: Sequence[int], region_points: Sequence[np.ndarray], first: int,
               recorded: Sequence[Any], images: Sequence[np.ndarray] = ()) -> list[np.ndarray]:
        if len(recorded) != first:
            raise ValueError(f"the chooser needs the {first} trajectories before the block, got {len(recorded)}")
        measured = measured_forces(recorded)
        self._model_ready = False
        if self.model is not None and first > 0:
            # refit on what the last block recorded (its images, in capture order); a session
            # whose model cannot be fitted goes on by spread, and says so in session.json
            new = np.vstack(measured[len(self._seen):]) if len(measured) > len(self._seen) else np.zeros((0, 3))
            self._seen = list(measured)
            try:
                self.model.update(list(images), new)
                self.model.disagreement()
                self._model_ready = True
            except MODEL_FAILURES as exc:
                log.warning("trajectories %d–%d: no session model (%s); chosen by spread", first + 1,
                            first + self.block_trajectories, exc)
                self.fallbacks.append(f"trajectories {first + 1}-{first + self.block_trajectories}: {exc}")
        planned: list[np.ndarray] = []     # this block's choices so far (not measured yet: their targets)
        out = []
        for k in range(first, min(first + self.block_trajectories, REGION_ORDER_LENGTH)):
            points = np.asarray(region_points[k], np.float64)
            n = share_count(len(points), self.params.fraction)
            out.append(points[self._pick(regions, k, points, n, measured, planned)])
            planned.append(out[-1])
        return out

    def _pick(self, regions: Sequence[int], k: int, points: np.ndarray, n: int, measured: list[np.ndarray],
              planned: list[np.ndarray]) -> np.ndarray:
        s = self.params.strategy
        if s == "full" or n >= len(points):
            return np.arange(len(points))
        if s == "random":
            return np.sort(self.rng.choice(len(points), size=n, replace=False))
        if s == "d_optimal":
            everything = measured + planned
            return d_optimal_choice(points, np.vstack(everything) if everything else np.zeros((0, 3)), n)
        # spread and committee: what the region's earlier visits measured and this block's picks for it
        first = k - len(planned)
        same = ([f for j, f in enumerate(measured) if regions[j] == regions[k]]
                + [f for j, f in enumerate(planned) if regions[first + j] == regions[k]])
        existing = np.vstack(same) if same else np.zeros((0, 3))
        if s == "spread" or not self._model_ready:     # committee: the first block (no model yet), or no model
            return maximin_choice(points, existing, n)
        return uncertainty_choice(points, self.model.uncertainty(points), existing, n, self.model.params.bandwidth_N)
