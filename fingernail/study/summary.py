"""Study summary: one row per data set, and confidence intervals across subjects.

:func:`dataset_row` builds one row from a data set's registration table and the summaries
its artefacts carry (registration error, one validation per model); :func:`summarize` makes
the study table. :func:`force_rms_ci` gives the fig. 3.22 statistics: per force direction,
the mean RMS across subjects and its 95 % confidence interval from the t-distribution.
Within a group, a subject with several data sets (e.g. both LEDs when grouping by finger
only) contributes the mean of its data sets, so ``n`` is the number of subjects and the
interval is across subjects, as the figure captions state.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from fingernail.io.paths import SessionId
from fingernail.study.stats import mean_ci as stats_mean_ci
from fingernail.vocab import DIRECTIONS

KEY_COLUMNS = ("subject", "finger", "led")
DATASET_COLUMNS = ("n_images", "n_registered", "n_set_aside", "n_training", "passes")
REGERROR_COLUMNS = ("regerror_rms", "regerror_mean_rms", "regerror_n_isolated",
                    "landmark_rms_median_px", "landmark_rms_max_px")
REGISTRATION_GAIN = ("fixed_crop", "eigennail")
"""Models whose difference is what registration buys: fixed unregistered crops minus
EigenNail on registered pixels (overall RMS), the column ``fixed_crop_minus_eigennail_N``."""

DIRECTION_LABELS = {"fx": "Fx", "fy": "Fy", "fz": "Fz", "overall": "overall"}


def model_columns(model: str) -> tuple[str, ...]:
    """Summary columns of one validated model (the prefix is its registry name)."""
    return (*(f"{model}_rms_{d}_N" for d in (*DIRECTIONS, "overall")), f"{model}_rms_mag_N",
            f"{model}_n_never_held_out")


def gain_column(baseline: str = REGISTRATION_GAIN[0], model: str = REGISTRATION_GAIN[1]) -> str:
    return f"{baseline}_minus_{model}_N"


def summary_columns(models: Sequence[str]) -> tuple[str, ...]:
    """Column order of the study table for the validated ``models``; rows' further keys follow."""
    cols = [*KEY_COLUMNS, *DATASET_COLUMNS, *REGERROR_COLUMNS]
    for m in models:
        cols += model_columns(m)
    if all(m in models for m in REGISTRATION_GAIN):
        cols.append(gain_column())
    return tuple(cols)


def dataset_row(session_id: str, registration: pd.DataFrame, *summaries: Mapping[str, Any]) -> dict[str, Any]:
    """One study-table row: the data set, its registration counts and its artefacts' summaries.

    Parameters
    ----------
    session_id
        ``S03/index_white``.
    registration
        The registration table (columns ``converged``, ``registration_pass``, ``training``).
    summaries
        The summaries stored with the registration-error and validation artefacts
        (:func:`fingernail.io.atomic.read_parquet_summary`); later keys win.
    """
    s = SessionId.parse(session_id)
    aside = registration["set_aside"].to_numpy(bool) if "set_aside" in registration else np.zeros(len(registration), bool)
    row: dict[str, Any] = {"subject": s.subject, "finger": s.finger, "led": s.led,
                           "n_images": len(registration),
                           "n_registered": int((registration["converged"].to_numpy(bool) & ~aside).sum()),
                           "n_set_aside": int(aside.sum()),
                           "n_training": int(registration["training"].sum()),
                           "passes": int(registration["registration_pass"].max())}
    for summary in summaries:
        row.update(summary)
    base, model = (f"{m}_rms_overall_N" for m in REGISTRATION_GAIN)
    if base in row and model in row:
        row[gain_column()] = row[base] - row[model]
    return row


def summarize(rows: Iterable[Mapping[str, Any]], models: Sequence[str] = ("eigennail", "fixed_crop")) -> pd.DataFrame:
    """The study table: one row per data set, sorted by subject, finger, LED.

    Columns follow :func:`summary_columns` of ``models`` (absent values are NaN), then any
    extra keys in first-seen order. Every row needs ``subject``, ``finger`` and ``led``; a
    data set appearing twice is an error.
    """
    rows = [dict(r) for r in rows]
    for i, r in enumerate(rows):
        missing = [k for k in KEY_COLUMNS if k not in r]
        if missing:
            raise ValueError(f"summary row {i} lacks {missing}: {r}")
    keys = [tuple(str(r[k]) for k in KEY_COLUMNS) for r in rows]
    dup = sorted(k for k, c in Counter(keys).items() if c > 1)
    if dup:
        raise ValueError(f"data set(s) listed more than once: {['/'.join(d) for d in dup]}")
    known = summary_columns(models)
    extra: list[str] = []
    for r in rows:
        extra += [k for k in r if k not in known and k not in extra]
    cols = list(known) + extra
    df = pd.DataFrame(rows, columns=cols)
    if df.empty:
        return df
    return df.sort_values(list(KEY_COLUMNS), kind="stable").reset_index(drop=True)


def mean_ci(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean, t-distribution confidence half-width and count of the finite values.

    The half-width is NaN with fewer than two values (no spread to estimate).
    """
    m, half, _, n = stats_mean_ci(values, confidence)
    return m, half, n


def force_rms_ci(
    summary: pd.DataFrame,
    prefix: str = "eigennail",
    by: Sequence[str] = ("finger", "led"),
    confidence: float = 0.95,
) -> pd.DataFrame:
    """Fig. 3.22 statistics: mean force-prediction RMS per direction with its CI.

    Parameters
    ----------
    summary
        Output of :func:`summarize`.
    prefix
        The model whose RMS columns to use (``"eigennail"``, ``"fixed_crop"``, …).
    by
        Grouping columns (``()`` for one group over all data sets).
    confidence
        Two-sided confidence level.

    Returns
    -------
    DataFrame
        Long format: the ``by`` columns, ``direction`` (fx, fy, fz, overall), ``mean_N``,
        ``ci_N`` (half-width), ``n_subjects``.
    """
    by = list(by)
    cols = {d: f"{prefix}_rms_{d}_N" for d in DIRECTION_LABELS}
    missing = [c for c in list(cols.values()) + ["subject"] + by if c not in summary.columns]
    if missing:
        raise ValueError(f"summary lacks column(s) {missing}")
    long = summary.melt(id_vars=["subject"] + by, value_vars=list(cols.values()),
                        var_name="column", value_name="rms")
    long["direction"] = long["column"].map({v: k for k, v in cols.items()})
    # one value per subject per group: the mean of that subject's data sets
    per_subject = long.groupby(by + ["direction", "subject"], sort=False)["rms"].mean().reset_index()
    out = []
    for key, grp in per_subject.groupby(by + ["direction"], sort=False):
        key = key if isinstance(key, tuple) else (key,)
        m, h, n = mean_ci(grp["rms"].to_numpy(), confidence)
        out.append(dict(zip(by + ["direction"], key)) | {"mean_N": m, "ci_N": h, "n_subjects": n})
    res = pd.DataFrame(out, columns=by + ["direction", "mean_N", "ci_N", "n_subjects"])
    order = {d: i for i, d in enumerate(DIRECTION_LABELS)}
    res["_o"] = res["direction"].map(order)
    return res.sort_values(by + ["_o"]).drop(columns="_o").reset_index(drop=True)


VALIDATION_KEYS = ("rms_fx_N", "rms_fy_N", "rms_fz_N", "rms_overall_N", "rms_mag_N", "n_never_held_out")
"""The figures of one validation artefact's summary (unprefixed)."""


def prefixed(model: str, validation_summary: Mapping[str, Any]) -> dict[str, Any]:
    """A validation summary's figures as the wide table's ``<model>_…`` columns."""
    return {f"{model}_{k}": validation_summary[k] for k in VALIDATION_KEYS if k in validation_summary}


def stack_per_dataset(session_ids: Sequence[str], frames: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Per-data-set tables stacked, with ``subject, finger, led`` in front (sorted by them)."""
    if len(session_ids) != len(frames):
        raise ValueError(f"{len(session_ids)} data sets but {len(frames)} tables")
    parts = []
    for sid, df in zip(session_ids, frames):
        s = SessionId.parse(sid)
        df = df.copy()
        for i, (k, v) in enumerate(zip(KEY_COLUMNS, (s.subject, s.finger, s.led))):
            df.insert(i, k, v)
        parts.append(df)
    if not parts:
        return pd.DataFrame(columns=list(KEY_COLUMNS))
    out = pd.concat(parts, ignore_index=True)
    return out.sort_values(list(KEY_COLUMNS), kind="stable").reset_index(drop=True)


def models_table(wide: pd.DataFrame, validation: Mapping[str, Sequence[Mapping[str, Any]]],
                 session_ids: Sequence[str]) -> pd.DataFrame:
    """The long study table: one row per data set × model.

    Columns: ``subject, finger, led, model``, the data set's registration figures (from the
    wide table ``wide``), then the model's validation summary (``rms_*``, ``n_features`` and
    what its full fit kept, e.g. ``n_components``, ``n_kept_pixels``).
    """
    per_set = wide.set_index(list(KEY_COLUMNS))
    shared = [c for c in ("grid", *DATASET_COLUMNS, *REGERROR_COLUMNS) if c in per_set.columns]
    rows = []
    for i, sid in enumerate(session_ids):
        s = SessionId.parse(sid)
        key = (s.subject, s.finger, s.led)
        base = {"subject": s.subject, "finger": s.finger, "led": s.led}
        reg = per_set.loc[key, shared].to_dict() if key in per_set.index else {}
        for model, summaries in validation.items():
            v = {k: val for k, val in summaries[i].items() if k not in ("model",)}
            rows.append(base | {"model": model} | reg | v)
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    order = {m: j for j, m in enumerate(validation)}
    df["_m"] = df["model"].map(order)
    return df.sort_values([*KEY_COLUMNS, "_m"], kind="stable").drop(columns="_m").reset_index(drop=True)


def model_rms_ci(models: pd.DataFrame, by: Sequence[str] = (), confidence: float = 0.95) -> pd.DataFrame:
    """Fig. 4.14 statistics from the long table: per model (and ``by``) and direction, the mean
    RMS across subjects (a subject's data sets averaged first) and its CI half-width."""
    parts = []
    for model, grp in models.groupby("model", sort=False):
        wide = grp.rename(columns={f"rms_{d}_N": f"m_rms_{d}_N" for d in DIRECTION_LABELS})
        stats_ = force_rms_ci(wide, "m", by, confidence)
        stats_.insert(0, "model", model)
        parts.append(stats_)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
