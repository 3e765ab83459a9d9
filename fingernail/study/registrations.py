"""The comparison of registrations across the study (§3.6–3.7, figs 3.18, 3.19, 3.23–3.25).

One row per data set × registration (the AAM variants, the prior methods, Convert Sides and
the oracle): its failures, its kernel registration error both ways (its own, and as the
dissertation computes it for a variant: the standard model's contours converted into the
variant's frame), its landmark error against truth, and each validated model's RMS per
direction. :func:`oracle_gap` sets the standard AAM's force error beside the oracle's.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from fingernail.io.paths import SessionId
from fingernail.study.summary import DIRECTION_LABELS, KEY_COLUMNS, mean_ci
from fingernail.vocab import STANDARD_VARIANT, Variant, is_variant

GROUPS = ("standard", "point density", "colour channel", "shape", "other variants", "methods", "oracle")
"""Registration groups in the order they are drawn."""
METHOD_LABELS = {"rigid": "scaled rigid body", "harris": "Harris + RANSAC", "canny": "Canny + RANSAC",
                 "hand_to_finger": "Hand-to-Finger", "marks_3d": "2D-to-3D (marks)", "convert_sides": "Convert Sides",
                 "oracle": "oracle (truth)"}
_METHOD_ORDER = ("convert_sides", "rigid", "harris", "canny", "hand_to_finger", "marks_3d", "oracle")
_POINT_ORDER = ("75", "50", "25", "15", "6", "sides")
_CHANNEL_ORDER = ("rgb", "gray", "red", "green", "blue")


def registration_group(name: str) -> str:
    """The group a registration is compared within (fig. 3.18: point density, 3.19: colour
    channel, 3.25: shape; the prior methods and the oracle beside them)."""
    if name == str(STANDARD_VARIANT):
        return "standard"
    if name == "convert_sides":
        return "shape"
    if name == "oracle":
        return "oracle"
    if not is_variant(name):
        return "methods"
    v = Variant.parse(name)
    if v.points == "sides" and v.channel == "rgb":
        return "shape"
    if v.channel == "rgb":
        return "point density"
    if v.points == STANDARD_VARIANT.points:
        return "colour channel"
    return "other variants"


def registration_label(name: str) -> str:
    """A short readable label: ``75 pt RGB`` (standard), ``25 pt``, ``gray``, ``Register Sides``, …"""
    if name in METHOD_LABELS:
        return METHOD_LABELS[name]
    group = registration_group(name)
    v = Variant.parse(name)
    return {"standard": "75 pt RGB (standard)", "point density": f"{v.points} pt", "colour channel": v.channel,
            "shape": "Register Sides"}.get(group, name)


def registration_order(names: Iterable[str]) -> list[str]:
    """Registrations sorted by group, then points, channel or method."""
    def key(name: str) -> tuple:
        g = GROUPS.index(registration_group(name))
        if is_variant(name):
            v = Variant.parse(name)
            return g, 0, _POINT_ORDER.index(v.points), _CHANNEL_ORDER.index(v.channel), name
        return g, 1, _METHOD_ORDER.index(name) if name in _METHOD_ORDER else len(_METHOD_ORDER), 0, name
    return sorted(set(names), key=key)


def common_images(registration_tables: Iterable[pd.DataFrame]) -> np.ndarray:
    """The images of a data set that none of its registrations set aside (sorted numbers):
    the registrations are compared on these."""
    tables = list(registration_tables)
    if not tables:
        return np.zeros(0, np.int64)
    every = set(tables[0]["image"].astype(int))
    for t in tables:
        aside = t["set_aside"].to_numpy(bool) if "set_aside" in t else np.zeros(len(t), bool)
        every &= set(t.loc[~aside, "image"].astype(int))
    return np.array(sorted(every), np.int64)


def validation_rms_over(validation_table: pd.DataFrame, images: np.ndarray) -> dict[str, float]:
    """A model's RMS validation error per direction and pooled (``rms_{fx,fy,fz,overall}_N``)
    over the given images, from its per-image table (images no split held out left out, as
    :mod:`fingernail.evaluation.validation` does)."""
    sel = validation_table[validation_table["image"].isin(images) & (validation_table["held_out_count"] > 0)]
    e = sel[["err_fx_N", "err_fy_N", "err_fz_N"]].to_numpy(np.float64)
    if not len(e):
        return {f"rms_{d}_N": float("nan") for d in DIRECTION_LABELS}
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    return {"rms_fx_N": float(rms[0]), "rms_fy_N": float(rms[1]), "rms_fz_N": float(rms[2]),
            "rms_overall_N": float(np.sqrt(np.mean(e ** 2)))}


REGISTRATION_COLUMNS = ("n_images", "n_failed", "n_set_aside", "regerror_rms", "regerror_standard_rms",
                        "landmark_rms_median_px", "landmark_rms_p90_px", "n_outliers")


def registration_row(session_id: str, registration: str, registration_table: pd.DataFrame,
                     regerror_summary: Mapping[str, Any],
                     validation_summaries: Mapping[str, Mapping[str, Any]],
                     n_common: int | None = None) -> dict[str, Any]:
    """One row: the data set, the registration, its error figures and each model's RMS
    (``validation_summaries``: over the ``n_common`` images every registration of the data set
    kept, :func:`common_images`, when given).

    The standard model's ``regerror_standard_rms`` is its own error (it is the reference of
    the dissertation's computation); a method's is NaN (the dissertation defines none).
    """
    s = SessionId.parse(session_id)
    row: dict[str, Any] = {"subject": s.subject, "finger": s.finger, "led": s.led, "registration": registration,
                           "group": registration_group(registration), "label": registration_label(registration),
                           "n_images": len(registration_table), **registration_counts(registration_table)}
    if n_common is not None:
        row["n_common"] = int(n_common)
    for k in REGISTRATION_COLUMNS[3:]:
        row[k] = float(regerror_summary.get(k, np.nan))
    if registration == str(STANDARD_VARIANT):
        row["regerror_standard_rms"] = row["regerror_rms"]
    for model, v in validation_summaries.items():
        for d in DIRECTION_LABELS:
            row[f"{model}_rms_{d}_N"] = float(v.get(f"rms_{d}_N", np.nan))
    return row


def registration_counts(registration_table: pd.DataFrame) -> dict[str, int]:
    """``n_failed`` (not converged) and ``n_set_aside`` (finger outside the frame, whether the
    search converged or not) of a registration table; a table without ``set_aside`` has none."""
    aside = (registration_table["set_aside"].to_numpy(bool) if "set_aside" in registration_table
             else np.zeros(len(registration_table), bool))
    return {"n_failed": int((~registration_table["converged"].to_numpy(bool) & ~aside).sum()),
            "n_set_aside": int(aside.sum())}


def registrations_table(rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """The rows as a table sorted by data set and registration order; a repeated row is an error."""
    df = pd.DataFrame(list(rows))
    if df.empty:
        return df
    dup = df.duplicated([*KEY_COLUMNS, "registration"])
    if dup.any():
        raise ValueError(f"registration rows repeated: {df.loc[dup, [*KEY_COLUMNS, 'registration']].values.tolist()}")
    order = {n: i for i, n in enumerate(registration_order(df["registration"]))}
    df["_o"] = df["registration"].map(order)
    return df.sort_values([*KEY_COLUMNS, "_o"], kind="stable").drop(columns="_o").reset_index(drop=True)


def registration_stats(table: pd.DataFrame, columns: Sequence[str], confidence: float = 0.95) -> pd.DataFrame:
    """Per registration (in registration order) and column: mean, CI half-width and count
    across data sets."""
    out = []
    for name in registration_order(table["registration"]):
        sel = table[table["registration"] == name]
        for c in columns:
            m, h, n = mean_ci(sel[c].to_numpy(float) if c in sel else [], confidence)
            out.append({"registration": name, "group": registration_group(name), "label": registration_label(name),
                        "column": c, "mean": m, "ci": h, "n": n})
    return pd.DataFrame(out, columns=["registration", "group", "label", "column", "mean", "ci", "n"])


def oracle_gap(table: pd.DataFrame, model: str = "eigennail", standard: str = str(STANDARD_VARIANT)) -> pd.DataFrame:
    """Per data set with both: the standard AAM's and the oracle's force RMS (overall and per
    direction), the gap (AAM − oracle, N) and the gap as a fraction of the AAM's error — the
    force accuracy registration still leaves on the table."""
    cols = [f"{model}_rms_{d}_N" for d in DIRECTION_LABELS]
    if not set(cols) <= set(table.columns):
        return pd.DataFrame(columns=[*KEY_COLUMNS])
    a = table[table["registration"] == standard].set_index(list(KEY_COLUMNS))[cols]
    o = table[table["registration"] == "oracle"].set_index(list(KEY_COLUMNS))[cols]
    both = a.add_suffix("_aam").join(o.add_suffix("_oracle"), how="inner")
    for d in DIRECTION_LABELS:
        c = f"{model}_rms_{d}_N"
        both[f"gap_{d}_N"] = both[f"{c}_aam"] - both[f"{c}_oracle"]
    both["gap_fraction"] = both["gap_overall_N"] / both[f"{model}_rms_overall_N_aam"]
    return both.reset_index()
