"""Rule function of ``rules/study.smk``: the study table across data sets and its figure."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence

import pandas as pd

from fingernail.io.atomic import read_parquet_summary, write_csv, write_parquet
from fingernail.models import get_model
from fingernail.study.figures import figure_force_rms
from fingernail.study.summary import dataset_row, summarize

log = logging.getLogger("fingernail")


def summarize_study(session_ids: Sequence[str], registration: Sequence[str], regerror: Sequence[str],
                    validation: Mapping[str, Sequence[str]], out_parquet: str, out_csv: str,
                    out_figure: str) -> pd.DataFrame:
    """Rule summarize: the study table (one row per data set) and the fig. 3.22-style figure.

    ``registration``, ``regerror`` and each model's ``validation[model]`` list one artefact
    per data set, in the order of ``session_ids``.
    """
    models = list(validation)
    rows = []
    for i, sid in enumerate(session_ids):
        reg = pd.read_parquet(registration[i], columns=["image", "converged", "registration_pass", "training"])
        summaries = [read_parquet_summary(p) for p in (regerror[i], *(validation[m][i] for m in models))]
        rows.append(dataset_row(sid, reg, *summaries))
    table = summarize(rows, models)
    write_parquet(out_parquet, table)
    write_csv(out_csv, table)
    figure_force_rms(table, out_figure, models=[(m, get_model(m).label) for m in models])
    log.info("study summary of %d data sets:\n%s", len(table), table.to_string())
    return table
