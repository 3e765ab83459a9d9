"""Study summary: one row per data set, and confidence intervals across subjects.

Rows are plain mappings (one per subject × finger × LED data set), built by
:func:`dataset_row` from the per-data-set results; :func:`summarize` makes the study
table. :func:`force_rms_ci` gives the fig. 3.22 statistics: per force direction, the mean
RMS across subjects and its 95 % confidence interval from the t-distribution. Within a
group, a subject with several data sets (e.g. both LEDs when grouping by finger only)
contributes the mean of its data sets, so ``n`` is the number of subjects and the
interval is across subjects, as the figure captions state.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from fingernail.regerror import RegistrationError
from fingernail.validation import ValidationResult

KEY_COLUMNS = ("subject", "finger", "led")

#: Column order of the study table; rows may carry further columns, kept after these.
SUMMARY_COLUMNS = (
    "subject", "finger", "led",
    "n_images", "n_registered", "n_training", "passes",
    "regerror_rms", "regerror_mean_rms", "regerror_n_isolated",
    "landmark_rms_median_px", "landmark_rms_max_px",
    "eigennail_rms_fx_N", "eigennail_rms_fy_N", "eigennail_rms_fz_N", "eigennail_rms_overall_N",
    "eigennail_n_never_held_out",
    "baseline_rms_fx_N", "baseline_rms_fy_N", "baseline_rms_fz_N", "baseline_rms_overall_N",
    "baseline_minus_registered_N",
)

DIRECTION_LABELS = {"fx": "Fx", "fy": "Fy", "fz": "Fz", "overall": "overall"}


def _validation_fields(prefix: str, v: ValidationResult | None) -> dict[str, Any]:
    if v is None:
        return {}
    out = {f"{prefix}_rms_{d}_N": float(v.rms[i]) for i, d in enumerate(("fx", "fy", "fz"))}
    out[f"{prefix}_rms_overall_N"] = float(v.overall)
    out[f"{prefix}_n_never_held_out"] = v.n_never_held_out
    return out


def dataset_row(
    subject: str,
    finger: str,
    led: str,
    *,
    n_images: int | None = None,
    n_registered: int | None = None,
    n_training: int | None = None,
    passes: int | None = None,
    regerror: RegistrationError | None = None,
    landmark_rms_px: np.ndarray | None = None,
    eigennail: ValidationResult | None = None,
    baseline: ValidationResult | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """One study-table row from the results of one data set (missing parts stay absent).

    ``landmark_rms_px`` is the per-image output of
    :func:`fingernail.regerror.landmark_error_vs_truth` (simulated sessions only);
    ``eigennail``/``baseline`` are validation results on registered textures / fixed crops.
    ``extra`` keys are passed through.
    """
    row: dict[str, Any] = {"subject": str(subject), "finger": str(finger), "led": str(led)}
    for k, v in (("n_images", n_images), ("n_registered", n_registered),
                 ("n_training", n_training), ("passes", passes)):
        if v is not None:
            row[k] = int(v)
    if regerror is not None:
        row.update(regerror_rms=regerror.dataset_rms, regerror_mean_rms=regerror.mean_rms,
                   regerror_n_isolated=regerror.n_isolated)
    if landmark_rms_px is not None:
        lm = np.asarray(landmark_rms_px, dtype=np.float64)
        if lm.size:
            row.update(landmark_rms_median_px=float(np.nanmedian(lm)),
                       landmark_rms_max_px=float(np.nanmax(lm)))
    row.update(_validation_fields("eigennail", eigennail))
    bl = _validation_fields("baseline", baseline)
    bl.pop("baseline_n_never_held_out", None)
    row.update(bl)
    if eigennail is not None and baseline is not None:
        row["baseline_minus_registered_N"] = float(baseline.overall - eigennail.overall)
    row.update(extra)
    return row


def summarize(rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """The study table: one row per data set, sorted by subject, finger, LED.

    Columns follow :data:`SUMMARY_COLUMNS` (absent values are NaN), then any extra keys
    in first-seen order. Every row needs ``subject``, ``finger`` and ``led``; a data set
    appearing twice is an error.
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
    extra: list[str] = []
    for r in rows:
        extra += [k for k in r if k not in SUMMARY_COLUMNS and k not in extra]
    cols = list(SUMMARY_COLUMNS) + extra
    df = pd.DataFrame(rows, columns=cols)
    if df.empty:
        return df
    return df.sort_values(list(KEY_COLUMNS), kind="stable").reset_index(drop=True)


def mean_ci(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean, t-distribution confidence half-width and count of the finite values.

    The half-width is NaN with fewer than two values (no spread to estimate).
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return float("nan"), float("nan"), 0
    m = float(v.mean())
    if n < 2:
        return m, float("nan"), n
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1) * v.std(ddof=1) / np.sqrt(n))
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
        ``"eigennail"`` (registered pixels) or ``"baseline"`` (fixed crops).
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
