"""Rules compare_rigs_on and summarize_rig_comparison (the `compare_rigs` target): file
handling around :mod:`fingernail.evaluation.rig_comparison`."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from fingernail.evaluation.rig_comparison import compare_dataset, draw_rig_comparison, paired_tests
from fingernail.io import SessionId
from fingernail.io.atomic import write_csv, write_parquet

log = logging.getLogger(__name__)


def compare_rigs_on(dataset: str, study_seed: int, simulation: Mapping[str, Any], out_path: str,
                    n_splits: int = 100) -> pd.DataFrame:
    """Rule compare_rigs_on: data set ``dataset`` (``"S01/index_white"``) recorded on both rigs,
    one row per rig, written to ``out_path``."""
    table = compare_dataset(SessionId.parse(dataset), study_seed, simulation, n_splits=n_splits)
    write_parquet(out_path, table)
    return table


def summarize_rig_comparison(row_paths: Sequence[str], table_path: str, tests_path: str,
                             figure_path: str) -> pd.DataFrame:
    """Rule summarize_rig_comparison: every data set's rows in one table, the paired tests of the
    rigs across data sets, and the figure."""
    table = pd.concat([pd.read_parquet(p) for p in row_paths], ignore_index=True)
    table = table.sort_values(["dataset", "rig"]).reset_index(drop=True)
    write_csv(table_path, table)
    tests = paired_tests(table)
    write_csv(tests_path, tests)
    draw_rig_comparison(table, figure_path)
    for _, t in tests.iterrows():
        log.info("%s: maglev %.3f, fixed sensor %.3f (difference %+.3f, 95 %% CI %+.3f … %+.3f, p = %.3g, "
                 "%d data sets)", t["label"], t["maglev_mean"], t["fixed_sensor_mean"], t["difference"],
                 t["ci95_low"], t["ci95_high"], t["p_value"], t["n_datasets"])
    return tests
