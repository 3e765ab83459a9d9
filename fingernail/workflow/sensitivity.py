"""Rules compute_sensitivity and summarize_sensitivity (the `sensitivity` target):
file handling around :mod:`fingernail.evaluation.sensitivity`."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from fingernail.evaluation.sensitivity import draw_sensitivity, rank_effects, run_effect
from fingernail.io import SessionId
from fingernail.io.atomic import write_csv, write_parquet

log = logging.getLogger(__name__)


def compute_sensitivity(effect: str, magnitude: float, datasets: Sequence[str], study_seed: int,
                        simulation: Mapping[str, Any], out_path: str, n_splits: int = 100) -> pd.DataFrame:
    """Rule compute_sensitivity: one (effect, magnitude) point on every data set
    (``"S01/index_white"`` names), one row each, written to ``out_path``."""
    sids = [SessionId.parse(d) for d in datasets]
    table = run_effect(effect, magnitude, sids, study_seed, simulation, n_splits=n_splits)
    write_parquet(out_path, table)
    return table


def summarize_sensitivity(point_paths: Sequence[str], table_path: str, ranking_path: str,
                          figure_path: str) -> pd.DataFrame:
    """Rule summarize_sensitivity: every point in one table, the ranking of the effects by
    their contribution, and the figure."""
    points = pd.concat([pd.read_parquet(p) for p in point_paths], ignore_index=True)
    points = points.sort_values(["effect", "magnitude", "dataset"]).reset_index(drop=True)
    write_parquet(table_path, points)
    ranking = rank_effects(points)
    write_csv(ranking_path, ranking)
    draw_sensitivity(points, figure_path)
    top = ranking.iloc[0]
    log.info("dominant effect: %s (+%.4f N of EigenNail RMS at its nominal size, %.0f %% of %.4f N)",
             top["effect"], top["contribution_N"], 100 * top["share_of_nominal"], top["rms_at_1_N"])
    return ranking
