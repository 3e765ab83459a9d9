"""Which images to calibrate on: the strategies' choices and the comparison's figures."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.evaluation.calibration_design import (FULL, STRATEGIES, DesignSettings, budget_count,
                                                      coarse_grid_choice, committee_order, compare_strategies,
                                                      d_optimal_order, dataset_summary, efficiency_table,
                                                      quadratic_design, smallest_reaching_budget,
                                                      space_filling_order, split_test_pool,
                                                      spread_per_placement_order)
from fingernail.models.eigennail import EigenNail
from fingernail.workflow.calibration import calibration_settings


def grid_forces(rng: np.random.Generator, n: int) -> np.ndarray:
    """Forces like a calibration grid's: normal 0.5–6 N, shear within a 0.5 friction cone,
    with most images at low force (the grid's levels are denser there)."""
    fz = -rng.uniform(0.5, 6.0, n) ** 1.5 / 6.0 ** 0.5
    r = 0.5 * np.abs(fz) * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a), fz])


def placed_pixels(rng: np.random.Generator, f: np.ndarray, placement: np.ndarray, n_pixels: int = 400,
                  noise: float = 1.0) -> np.ndarray:
    """Pixels that respond to force (saturating, as blanching) plus an offset pattern per placement."""
    resp = rng.normal(0, 1, (3, n_pixels)) * 8.0
    offsets = rng.normal(0, 6.0, (placement.max() + 1, n_pixels))
    return (np.tanh(f / 3.0) @ resp * 10 + offsets[placement] + 120 + rng.normal(0, noise, (len(f), n_pixels)))


def min_gap(f: np.ndarray) -> float:
    d = np.linalg.norm(f[:, None] - f[None], axis=2)
    return float(d[np.triu_indices(len(f), 1)].min())


def test_space_filling_spreads_the_forces_further_than_chance():
    rng = np.random.default_rng(0)
    f = grid_forces(rng, 400)
    order = space_filling_order(f)
    assert sorted(order) == list(range(400))
    assert order[0] == np.argmin(np.linalg.norm(f - f.mean(axis=0), axis=1))
    chosen = min_gap(f[order[:20]])
    chance = [min_gap(f[rng.choice(400, 20, replace=False)]) for _ in range(200)]
    assert chosen > np.max(chance)                 # greedy maximin beats every random draw
    # each prefix is that size's greedy choice: the next pick is the farthest from the prefix
    d = np.linalg.norm(f[:, None] - f[order[:9]][None], axis=2).min(axis=1)
    d[order[:9]] = -1
    assert order[9] == np.argmax(d)


def test_d_optimal_gives_a_better_conditioned_quadratic_design_than_chance():
    rng = np.random.default_rng(1)
    f = grid_forces(rng, 300)
    order = d_optimal_order(f, 30)
    assert len(set(order)) == 30

    def logdet(rows):
        x = quadratic_design(f[rows])
        return np.linalg.slogdet(x.T @ x)[1]

    chance = [logdet(rng.choice(300, 30, replace=False)) for _ in range(200)]
    assert logdet(order) > np.max(chance)


@settings(max_examples=30, deadline=None)
@given(sizes=st.lists(st.integers(1, 25), min_size=1, max_size=6), seed=st.integers(0, 2 ** 31 - 1))
def test_spread_per_placement_keeps_every_placements_share_within_one_image(sizes, seed):
    rng = np.random.default_rng(seed)
    placement = np.repeat(np.arange(len(sizes)), sizes)
    rng.shuffle(placement)
    f = grid_forces(rng, placement.size)
    order = spread_per_placement_order(f, placement)
    assert sorted(order) == list(range(placement.size))
    size = np.array(sizes, float)
    for k in range(1, placement.size + 1):
        taken = np.bincount(placement[order[:k]], minlength=len(sizes))
        # every placement within one image of its proportional share
        assert np.all(taken <= k * size / size.sum() + 1)
    # within a placement, its first pick is the one nearest its mean force
    g = placement[order[0]]
    rows = np.flatnonzero(placement == g)
    assert order[0] == rows[np.argmin(np.linalg.norm(f[rows] - f[rows].mean(axis=0), axis=1))]


def test_the_committee_never_picks_an_image_twice_when_forces_repeat():
    rng = np.random.default_rng(8)
    n = 150
    placement = np.repeat(np.arange(5), 30)
    f = np.round(grid_forces(rng, n) * 2) / 2          # a coarse grid: many images share a force
    gram = EigenNail().prepare(placed_pixels(rng, f, placement))
    pool = np.arange(n)
    for kw in ({}, {"placement": placement}):
        got = committee_order(gram, f, pool, n, DesignSettings(committee_size=3, block_fraction=0.5),
                              np.random.default_rng(1), **kw)
        assert sorted(got) == list(range(n))


def test_coarse_grid_takes_evenly_spaced_images_of_the_recording():
    rec = np.arange(100, 200)
    got = coarse_grid_choice(rec, 11)
    assert got[0] == 100 and got[-1] == 199 and len(got) == 11
    assert set(np.diff(got)) <= {9, 10}            # 99 steps in 10 gaps: evenly, to the image
    assert coarse_grid_choice(rec, 100).tolist() == rec.tolist()
    assert coarse_grid_choice(rec, 0).size == 0


def test_the_committee_chooses_distinct_pool_images_reproducibly_and_keeps_placements_balanced():
    rng = np.random.default_rng(3)
    n = 240
    placement = np.repeat(np.arange(6), 40)
    f = grid_forces(rng, n)
    x = placed_pixels(rng, f, placement)
    gram = EigenNail().prepare(x)
    pool = np.sort(rng.choice(n, 180, replace=False))
    cfg = DesignSettings(committee_size=4)
    a = committee_order(gram, f, pool, 60, cfg, np.random.default_rng(5))
    b = committee_order(gram, f, pool, 60, cfg, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    assert len(set(a)) == 60 and np.isin(a, pool).all()
    c = committee_order(gram, f, pool, 60, cfg, np.random.default_rng(5), placement=placement)
    share = np.bincount(placement[c], minlength=6) / np.bincount(placement[pool], minlength=6)
    assert share.max() - share.min() <= 2 / 25     # within one image of the smallest placement's pool


def test_the_comparison_scores_every_strategy_on_the_same_test_images_as_eigennail_does():
    rng = np.random.default_rng(4)
    n = 200
    placement = np.repeat(np.arange(5), 40)
    f = grid_forces(rng, n)
    x = placed_pixels(rng, f, placement)
    cfg = DesignSettings(n_repeats=2, budgets=(0.1, 0.5), committee_size=3)
    table = compare_strategies(x, f, np.arange(1, n + 1), placement, cfg, 7, "S01/index_white")
    assert len(table) == cfg.n_repeats * (1 + len(STRATEGIES) * len(cfg.budgets))
    # the whole pool's row is EigenNail fitted on the pool, predicting the repeat's test images
    from fingernail.seeds import derive_rng
    test, pool = split_test_pool(n, 0.25, derive_rng(7, "S01/index_white", "calibration_design", "0"))
    pred = EigenNail().fit(x[pool], f[pool]).predict(x[test])
    full = table[(table["strategy"] == FULL) & (table["repeat"] == 0)].iloc[0]
    assert full["n_images"] == pool.size
    assert full["rms_overall_N"] == pytest.approx(np.sqrt(np.mean((pred - f[test]) ** 2)), rel=1e-8)
    small = table[table["budget"] == 0.1]
    assert (small["n_images"] == budget_count(pool.size, 0.1)).all()
    # fewer images cost accuracy: at 10 % of the pool every strategy is worse than all of it
    s = dataset_summary(table).set_index(["strategy", "budget"])
    assert (s.xs(0.1, level="budget")["minus_full_N"] > 0).all()
    # a strategy's choice does not depend on which others are compared; the same seed, the same table
    alone = compare_strategies(x, f, np.arange(1, n + 1), placement,
                               DesignSettings(n_repeats=2, budgets=(0.1, 0.5), strategies=("random",)), 7,
                               "S01/index_white")
    pd.testing.assert_frame_equal(alone.reset_index(drop=True),
                                  table[table["strategy"].isin([FULL, "random"])].reset_index(drop=True))


def test_the_efficiency_table_averages_each_subject_first_and_finds_the_reaching_budget():
    rows = []
    for subject, base in (("S01", 0.20), ("S02", 0.24), ("S03", 0.22)):
        for finger in ("index", "thumb"):
            rows.append({"strategy": FULL, "budget": 1.0, "n_images": 600, "rms_overall_N": base,
                         "minus_full_N": 0.0, "subject": subject, "dataset": f"{subject}/{finger}_white"})
            for b, extra in ((0.2, 0.1), (0.5, 0.0)):
                rows.append({"strategy": "random", "budget": b, "n_images": int(600 * b),
                             "rms_overall_N": base + extra, "minus_full_N": extra, "subject": subject,
                             "dataset": f"{subject}/{finger}_white"})
    eff = efficiency_table(pd.DataFrame(rows))
    full = eff[eff["strategy"] == FULL].iloc[0]
    assert full["n_subjects"] == 3 and full["n_datasets"] == 6
    assert full["rms_overall_N"] == pytest.approx(0.22)
    assert full["ci_low_N"] < 0.22 < full["ci_high_N"]
    assert smallest_reaching_budget(eff) == {"random": 0.5}
    assert not eff.set_index(["strategy", "budget"]).loc[("random", 0.2), "reaches_full"]
    # images and minutes are weighted as the errors: a subject with more data sets counts once
    uneven = pd.DataFrame([{"strategy": FULL, "budget": 1.0, "n_images": n, "session_min": n / 100,
                            "rms_overall_N": 0.2, "minus_full_N": 0.0, "subject": subject}
                           for subject, n in (("S01", 100), ("S01", 100), ("S02", 400))])
    row = efficiency_table(uneven).iloc[0]
    assert row["n_images_mean"] == pytest.approx(250) and row["session_min_mean"] == pytest.approx(2.5)


def test_settings_come_from_the_configuration_and_are_checked():
    cfg = calibration_settings({"calibration": {"budgets": [0.2, 0.4], "n_repeats": 3},
                                "validation": {"variance_kept": 0.95}})
    assert cfg["budgets"] == [0.2, 0.4] and cfg["n_repeats"] == 3 and cfg["variance_kept"] == 0.95
    assert cfg["strategies"] == list(STRATEGIES)
    with pytest.raises(ValueError, match="unknown calibration strategies.*'optimal'"):
        calibration_settings({"calibration": {"strategies": ["random", "optimal"]}})
    with pytest.raises(ValueError, match="budgets must be fractions"):
        DesignSettings(budgets=(0.5, 1.0))
