"""The study's comparisons of chapters 2–4: the tidy study table, what each comparison
tests, and its conclusion in one line.

:func:`study_table` stacks the study artefacts into one tidy table — one row per data set ×
analysis level × measure, every factor a column (subject, finger, LED, grid, number of
images, registration and its group, model, size fraction, direction). Each :class:`Comparison` names a
measure, the rows it uses and the factor it compares; :func:`run_comparison` tests it with
:func:`fingernail.study.stats.anova_tukey` and :func:`conclusion` states the result.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from fingernail import vocab
from fingernail.models import MODELS, get_model
from fingernail.study.registrations import registration_group, registration_label
from fingernail.study.stats import ALL, ALPHA, AnovaTukey, anova_tukey

STANDARD = str(vocab.STANDARD_VARIANT)
FACTOR_COLUMNS = ("subject", "finger", "led", "grid", "n_images", "registration", "registration_group", "model",
                  "size_fraction", "direction")
TABLE_COLUMNS = (*FACTOR_COLUMNS, "measure", "value")
FORCE_DIRECTIONS = ("fx", "fy", "fz")
ANGLE_DIRECTIONS = ("thx", "thy", "thz")
OBSERVABILITY = ("O1", "O2", "O3", "O4", "condition_number")

MEASURES: dict[str, tuple[str, str]] = {
    "force_rms_N": ("force prediction RMS", "N"),
    "regerror_rms": ("registration error (own kernel)", "intensity 0–255"),
    "regerror_standard_rms": ("registration error (§3.6, from the standard registration)", "intensity 0–255"),
    "landmark_rms_median_px": ("landmark error vs truth, median", "px"),
    "n_failed": ("images not registered", "images"),
    "n_set_aside": ("images set aside (finger outside the frame)", "images"),
    "tracking_force_rms_N": ("force tracking RMS", "N"),
    "tracking_angle_rms_deg": ("angle tracking RMS", "deg"),
    "predict_ms": ("prediction time per image (median)", "ms"),
    "chain_ms": ("registration + prediction time per image (median)", "ms"),
    "observability": ("observability / identifiability index", ""),
    "interval_halfwidth_N": ("95 % interval half-width (held-out images)", "N"),
    "interval_coverage": ("95 % interval coverage (held-out images)", "fraction"),
    "placement_rms_N": ("force prediction RMS on placements not fitted (trajectory folds)", "N"),
    "placement_interval_halfwidth_N": ("95 % interval half-width (placements not fitted)", "N"),
}
"""measure → (description, unit)."""
REPORTED_MEASURE = {"force_rms_N": "force_rms_N", "tracking_force_rms_N": "force_rms_N",
                    "tracking_angle_rms_deg": "angle_rms_deg", "regerror_rms": "regerror_rms",
                    "regerror_standard_rms": "regerror_rms", "predict_ms": "predict_ms"}
"""This study's measure → the name of its counterpart in :mod:`fingernail.study.reference`."""


@dataclass(frozen=True)
class Comparison:
    """One comparison of the dissertation (or beyond it).

    ``where`` filters the study table (a value or a tuple of accepted values);
    ``levels`` orders (and restricts) the factor's levels, ``by_levels`` those of ``by``;
    ``split_by`` tests each ``by`` level on its own (indices on different scales, fig. 4.13).
    """

    name: str
    chapter: int
    title: str
    measure: str
    factor: str
    by: str | None = None
    where: Mapping[str, Any] = field(default_factory=dict)
    levels: tuple[str, ...] | None = None
    by_levels: tuple[str, ...] | None = None
    split_by: bool = False
    source: str = ""
    note: str = ""


def _standard(**extra: Any) -> dict[str, Any]:
    return {"registration": STANDARD, "size_fraction": 1.0, **extra}


_DENSITY = ("75_rgb", "50_rgb", "25_rgb", "15_rgb", "6_rgb")
_CHANNEL = ("75_rgb", "75_gray", "75_red", "75_green", "75_blue")
_SHAPE = ("75_rgb", "sides_rgb", "convert_sides")
_METHOD = ("75_rgb", "rigid", "harris", "canny", "hand_to_finger", "marks_3d", "oracle")
_EN = {"model": "eigennail"}
_OVERALL = {"direction": "overall", "size_fraction": 1.0, **_EN}

COMPARISONS: tuple[Comparison, ...] = (
    # chapter 2: the rig (§2.5.2) and the first force predictions
    Comparison("tracking_force_led", 2, "Force tracking by LED", "tracking_force_rms_N", "led", "direction",
               by_levels=FORCE_DIRECTIONS, source="fig. 2.16"),
    Comparison("tracking_force_grid", 2, "Force tracking by grid", "tracking_force_rms_N", "grid", "direction",
               by_levels=FORCE_DIRECTIONS, source="fig. 2.17"),
    Comparison("tracking_force_finger", 2, "Force tracking by finger", "tracking_force_rms_N", "finger",
               "direction", by_levels=FORCE_DIRECTIONS, source="fig. 2.18"),
    Comparison("tracking_angle_led", 2, "Angle tracking by LED", "tracking_angle_rms_deg", "led", "direction",
               by_levels=ANGLE_DIRECTIONS, source="fig. 2.19"),
    Comparison("tracking_angle_grid", 2, "Angle tracking by grid", "tracking_angle_rms_deg", "grid", "direction",
               by_levels=ANGLE_DIRECTIONS, source="fig. 2.20"),
    Comparison("tracking_angle_finger", 2, "Angle tracking by finger", "tracking_angle_rms_deg", "finger",
               "direction", by_levels=ANGLE_DIRECTIONS, source="fig. 2.21"),
    Comparison("prediction_direction", 2, "EigenNail force RMS by force direction", "force_rms_N", "direction",
               where=_standard(**_EN), levels=FORCE_DIRECTIONS, source="figs 2.22, 3.22"),
    Comparison("prediction_size", 2, "EigenNail force RMS by data-set size", "force_rms_N", "size_fraction",
               "direction", where={"registration": STANDARD, **_EN}, by_levels=FORCE_DIRECTIONS,
               source="figs 2.25, 4.10–4.11",
               note="size as the fraction of the data set's images kept (the dissertation's grids differ in size)"),
    # chapter 3: registration
    Comparison("regerror_finger", 3, "Registration error by finger", "regerror_rms", "finger",
               where={"registration": STANDARD}, source="§3.5, fig. B.12"),
    Comparison("regerror_density", 3, "Registration error by point density", "regerror_standard_rms",
               "registration", levels=_DENSITY[1:], source="fig. 3.18",
               note="reduced-point models only: the standard's error is computed another way (§3.6.1)"),
    Comparison("regerror_channel", 3, "Registration error by colour channel", "regerror_standard_rms",
               "registration", levels=_CHANNEL[1:], source="fig. 3.19",
               note="alternate channels only: the RGB standard's error is computed another way (§3.6.2)"),
    Comparison("prediction_density", 3, "EigenNail force RMS by point density", "force_rms_N", "registration",
               where=_OVERALL, levels=_DENSITY, source="fig. 3.23"),
    Comparison("prediction_channel", 3, "EigenNail force RMS by colour channel", "force_rms_N", "registration",
               where=_OVERALL, levels=_CHANNEL, source="fig. 3.24"),
    Comparison("prediction_shape", 3, "EigenNail force RMS by shape model", "force_rms_N", "registration",
               where=_OVERALL, levels=_SHAPE, source="fig. 3.25"),
    Comparison("prediction_method", 3, "EigenNail force RMS by registration method", "force_rms_N",
               "registration", where=_OVERALL, levels=_METHOD, source="§3.2.1 (beyond)",
               note="prior methods and the ground-truth oracle against the standard AAM"),
    Comparison("timing_variant", 3, "EigenNail prediction time by registration variant", "predict_ms",
               "registration", where={"model": "eigennail"}, levels=(*_DENSITY, *_CHANNEL[1:], "sides_rgb"),
               source="§3.7", note="the prediction alone, from the registered pixels (100 images per data set)"),
    Comparison("chain_variant", 3, "Registration + EigenNail prediction time by registration variant", "chain_ms",
               "registration", where={"model": "eigennail"}, levels=(*_DENSITY, *_CHANNEL[1:], "sides_rgb"),
               source="§3.7 (beyond: the whole chain)",
               note="each image's AAM search from the previous image's landmarks, then the prediction"),
    Comparison("landmark_method", 3, "Landmark error by registration method", "landmark_rms_median_px",
               "registration", levels=_METHOD, source="beyond (simulated truth)"),
    # chapter 4: lighting, grids, models
    Comparison("regerror_led", 4, "Registration error by LED", "regerror_rms", "led", "finger",
               where={"registration": STANDARD}, source="fig. 4.6"),
    Comparison("prediction_led", 4, "EigenNail force RMS by LED", "force_rms_N", "led", "direction",
               where=_standard(**_EN), by_levels=FORCE_DIRECTIONS, source="fig. 4.7"),
    Comparison("regerror_grid", 4, "Registration error by grid", "regerror_rms", "grid", "finger",
               where={"registration": STANDARD}, source="fig. 4.8"),
    Comparison("prediction_grid", 4, "EigenNail force RMS by grid", "force_rms_N", "grid", "direction",
               where=_standard(**_EN), by_levels=FORCE_DIRECTIONS, source="fig. 4.9"),
    Comparison("prediction_finger", 4, "EigenNail force RMS by finger", "force_rms_N", "finger", "direction",
               where=_standard(**_EN), by_levels=FORCE_DIRECTIONS, source="§4.5 (beyond)"),
    Comparison("observability_grid", 4, "Observability by grid", "observability", "grid", "direction",
               where={"registration": STANDARD, "size_fraction": 1.0}, by_levels=OBSERVABILITY, split_by=True,
               source="fig. 4.13", note="each index on its own scale: tested per index"),
    Comparison("observability_led", 4, "Identifiability index by LED", "observability", "led",
               where={"registration": STANDARD, "size_fraction": 1.0, "direction": "condition_number"},
               source="§4.5.2.3", note="the condition number I of the calibration matrix "
               "(analysis.observability.matrix); the force-design reading cannot depend on the LED"),
    Comparison("prediction_model", 4, "Force RMS by force model", "force_rms_N", "model", "direction",
               where=_standard(), by_levels=FORCE_DIRECTIONS, source="fig. 4.14"),
    Comparison("timing_model", 4, "Prediction time by force model", "predict_ms", "model",
               where={"registration": STANDARD}, source="§3.7 timing (beyond: per model)"),
    Comparison("prediction_components", 4, "EigenNail count: the 99 % rule against inner cross-validation",
               "force_rms_N", "model", "direction", where=_standard(), levels=("eigennail", "eigennail_cv"),
               by_levels=FORCE_DIRECTIONS, source="eq. 4.3 (beyond: k by inner CV)"),
    # beyond the dissertation: how sure each force is
    Comparison("interval_model", 4, "95 % interval half-width by force model", "interval_halfwidth_N", "model",
               "direction", where=_standard(), by_levels=FORCE_DIRECTIONS, source="beyond: conformal intervals"),
    Comparison("interval_led", 4, "EigenNail 95 % interval half-width by LED", "interval_halfwidth_N", "led",
               "direction", where=_standard(**_EN), by_levels=FORCE_DIRECTIONS, source="beyond: conformal intervals"),
    Comparison("placement_model", 4, "Force RMS on unfitted placements by force model", "placement_rms_N", "model",
               "direction", where=_standard(), by_levels=FORCE_DIRECTIONS,
               source="beyond: folds of whole trajectories"),
)

BY_NAME = {c.name: c for c in COMPARISONS}
FACTOR_PLURALS = {"led": "LEDs", "grid": "grids", "finger": "fingers", "registration": "registrations",
                  "model": "models", "direction": "directions", "size_fraction": "data-set sizes"}


def available(registrations: Sequence[str], models: Sequence[str], variant_models: Sequence[str] | None = None,
              comparisons: Sequence[Comparison] = COMPARISONS) -> list[Comparison]:
    """The comparisons a study configured with these registrations and models can make.

    ``models`` run on the standard registration, ``variant_models`` (default: ``models``) on
    the others. A comparison of registrations needs two of its levels and its model on the
    compared registrations; one of models two models; one of EigenNail needs EigenNail.
    """
    variant_models = models if variant_models is None else variant_models
    out = []
    for c in comparisons:
        model = c.where.get("model")
        if model is not None and model not in models:
            continue
        if c.factor == "registration":
            if sum(r in registrations for r in c.levels or ()) < 2:
                continue
            if model is not None and model not in variant_models:
                continue
        if c.factor == "model" and (len(models) < 2 or sum(m in models for m in c.levels or models) < 2):
            continue
        out.append(c)
    return out


# ------------------------------------------------------------------------------------------
# the tidy study table

def _long(df: pd.DataFrame, ids: Mapping[str, Any], values: Mapping[str, tuple[str, str | None]]) -> pd.DataFrame:
    """Rows of ``df`` as (ids…, measure, direction, value) for each ``column → (measure, direction)``."""
    parts = []
    for col, (measure, direction) in values.items():
        if col not in df:
            continue
        part = pd.DataFrame({k: (df[v] if isinstance(v, str) and v in df else v) for k, v in ids.items()},
                            index=df.index)
        part["direction"] = direction
        part["measure"] = measure
        part["value"] = pd.to_numeric(df[col], errors="coerce").astype(np.float64)
        # a wide table's empty cell is a measure not taken at that level (e.g. a model run on
        # the standard registration only): it has no row
        parts.append(part[part["value"].notna()])
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=TABLE_COLUMNS)


_KEYS = {"subject": "subject", "finger": "finger", "led": "led"}
_RMS = {f"rms_{d}_N": ("force_rms_N", d) for d in (*FORCE_DIRECTIONS, "overall")}
_INTERVALS = {**{f"images_halfwidth_{d}_N": ("interval_halfwidth_N", d) for d in FORCE_DIRECTIONS},
              **{f"images_coverage_{d}": ("interval_coverage", d) for d in FORCE_DIRECTIONS},
              **{f"placements_rms_{d}_N": ("placement_rms_N", d) for d in (*FORCE_DIRECTIONS, "overall")},
              **{f"placements_halfwidth_{d}_N": ("placement_interval_halfwidth_N", d) for d in FORCE_DIRECTIONS}}
"""The models table's interval columns (:mod:`fingernail.evaluation.intervals`) as measures."""


def study_table(registrations: pd.DataFrame, models: pd.DataFrame, reduction: pd.DataFrame | None = None,
                observability: pd.DataFrame | None = None, timing: pd.DataFrame | None = None,
                tracking: pd.DataFrame | None = None, datasets: pd.DataFrame | None = None) -> pd.DataFrame:
    """The tidy study table: one row per data set × analysis level × measure.

    Parameters
    ----------
    registrations
        ``results/study/registrations.parquet`` (data set × registration).
    models
        ``results/study/models.parquet`` (data set × model on the standard registration).
    reduction, observability, timing
        The study's reduction, observability and timing tables.
    tracking
        Rig tracking per data set (:func:`fingernail.evaluation.tracking.tracking_rms` rows,
        ``subject, finger, led`` in front).
    datasets
        One row per data set: ``subject, finger, led, grid, n_images``.

    Returns
    -------
    DataFrame
        :data:`TABLE_COLUMNS`. ``registration``, ``model``, ``size_fraction`` and
        ``direction`` are missing (None / NaN) where a measure has no such level.
    """
    parts = []
    std = registrations["registration"] == STANDARD
    reg_models = sorted({c[: -len("_rms_overall_N")] for c in registrations if c.endswith("_rms_overall_N")})
    for m in reg_models:
        # the standard registration's models come from the models table (every model)
        sub = registrations[~std]
        cols = {f"{m}_rms_{d}_N": ("force_rms_N", d) for d in (*FORCE_DIRECTIONS, "overall")}
        parts.append(_long(sub, _KEYS | {"registration": "registration", "model": m, "size_fraction": 1.0}, cols))
    per_reg = {c: (c, None) for c in ("regerror_rms", "regerror_standard_rms", "landmark_rms_median_px", "n_failed",
                                        "n_set_aside")}
    parts.append(_long(registrations, _KEYS | {"registration": "registration"}, per_reg))
    mids = _KEYS | {"registration": STANDARD, "model": "model", "size_fraction": 1.0}
    if "variant" in models:
        mids["registration"] = "variant"
    parts.append(_long(models, mids, _RMS | _INTERVALS))
    if reduction is not None and len(reduction):
        red = reduction[reduction["removed_fraction"] > 0].copy()
        red["size_fraction"] = 1.0 - red["removed_fraction"]
        parts.append(_long(red, _KEYS | {"registration": STANDARD, "model": "eigennail",
                                         "size_fraction": "size_fraction"}, _RMS))
    if observability is not None and len(observability):
        obs = observability.copy()
        obs["size_fraction"] = 1.0 - obs["removed_fraction"]
        parts.append(_long(obs, _KEYS | {"registration": STANDARD, "size_fraction": "size_fraction"},
                           {o: ("observability", o) for o in OBSERVABILITY}))
    if timing is not None and len(timing):
        tim = timing[timing["model"] != "registration"]
        parts.append(_long(tim, _KEYS | {"registration": "variant", "model": "model"},
                           {"predict_ms_median": ("predict_ms", None),
                            "with_registration_ms_median": ("chain_ms", None)}))
    if tracking is not None and len(tracking):
        parts.append(_long(tracking, _KEYS, {**{f"force_rms_{d}_N": ("tracking_force_rms_N", d) for d in FORCE_DIRECTIONS},
                                             **{f"angle_rms_{d}_deg": ("tracking_angle_rms_deg", d)
                                                for d in ANGLE_DIRECTIONS}}))
    table = pd.concat([p for p in parts if len(p)], ignore_index=True)
    if datasets is not None and len(datasets):
        table = table.merge(datasets[["subject", "finger", "led", "grid", "n_images"]], on=["subject", "finger", "led"],
                            how="left")
    table["registration_group"] = [registration_group(r) if isinstance(r, str) else None
                                   for r in table["registration"]]
    for c in TABLE_COLUMNS:
        if c not in table:
            table[c] = None
    table = table[list(TABLE_COLUMNS)]
    table["size_fraction"] = table["size_fraction"].astype(np.float64)
    dup = table.duplicated(["subject", "finger", "led", "registration", "model", "size_fraction", "direction",
                            "measure"], keep=False)
    if dup.any():
        raise ValueError(f"study table: {int(dup.sum())} rows measured twice, e.g.\n{table[dup].head().to_string()}")
    return table.sort_values(["measure", "subject", "finger", "led"], kind="stable").reset_index(drop=True)


def select(table: pd.DataFrame, comparison: Comparison) -> pd.DataFrame:
    """The study-table rows a comparison uses."""
    d = table[table["measure"] == comparison.measure]
    for col, val in comparison.where.items():
        if isinstance(val, float):
            d = d[np.isclose(d[col].astype(np.float64), val)]
        elif isinstance(val, tuple):
            d = d[d[col].isin(val)]
        else:
            d = d[d[col] == val]
    if comparison.factor == "size_fraction":
        d = d.assign(size_fraction=d["size_fraction"].map(lambda f: f"{f:.2f}"))
    return d


@dataclass(frozen=True)
class ComparisonResult:
    """A comparison's statistics: one :class:`AnovaTukey` per stratum (``None`` = not split)."""

    comparison: Comparison
    strata: Mapping[str | None, AnovaTukey]


def run_comparison(table: pd.DataFrame, comparison: Comparison, alpha: float = ALPHA) -> ComparisonResult:
    """ANOVA + Tukey of one comparison on the study table."""
    d = select(table, comparison)
    levels = comparison.levels
    if comparison.factor == "size_fraction":
        levels = tuple(sorted(d["size_fraction"].unique(), reverse=True))
    c = comparison
    if c.split_by and c.by is not None:
        strata = {}
        for b in (c.by_levels or list(dict.fromkeys(d[c.by]))):
            sel = d[d[c.by] == b]
            if len(sel):
                strata[b] = anova_tukey(sel, "value", c.factor, None, True, levels, None, alpha)
        if strata:
            return ComparisonResult(c, strata)
    return ComparisonResult(c, {None: anova_tukey(d, "value", c.factor, c.by, True, levels, c.by_levels, alpha)})


def level_label(factor: str, level: object) -> str:
    if factor == "registration":
        return registration_label(str(level))
    if factor == "model" and str(level) in MODELS:
        return get_model(str(level)).label
    if factor == "direction":
        return {"fx": "Fx", "fy": "Fy", "fz": "Fz", "overall": "overall", "thx": "θx", "thy": "θy",
                "thz": "θz", "condition_number": "cond."}.get(str(level), str(level))
    return str(level)


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "n/a"
    a = abs(v)
    return f"{v:.3g}" if a < 1000 else f"{v:.0f}"


def _p(p: float) -> str:
    return "n/a" if not np.isfinite(p) else ("p < 0.001" if p < 0.001 else f"p = {p:.3f}")


def conclusion(result: ComparisonResult, alpha: float = ALPHA) -> str:
    """The comparison's conclusion in one line (for ``findings.md``)."""
    c = result.comparison
    desc, unit = MEASURES.get(c.measure, (c.measure, ""))
    parts = []
    for stratum, r in result.strata.items():
        prefix = f"{level_label(c.by, stratum)}: " if stratum is not None else ""
        g = r.groups[r.groups["scope"] == ("factor" if c.by and stratum is None else "cell")]
        g = g[g["by"] == ALL] if len(g) else g
        means = ", ".join(f"{level_label(c.factor, row.factor)} {_fmt(row.mean)} ± {_fmt(row.ci)}"
                          for row in g.itertuples())
        if not r.tested:
            parts.append(f"{prefix}{means} — not tested ({r.design})")
            continue
        p = r.p("factor")
        if not np.isfinite(p):
            # e.g. angle tracking on a rig without a flotor: every value 0, nothing to test
            constant = bool((g["ci"].fillna(0) == 0).all() and g["mean"].nunique() <= 1) if len(g) else False
            why = "the measure is the same in every data set" if constant else "F is undefined for these data"
            parts.append(f"{prefix}{means} — not testable ({why})")
            continue
        verdict = "significant difference" if p < alpha else "no significant difference"
        text = (f"{prefix}{verdict} between the {FACTOR_PLURALS.get(c.factor, c.factor)} "
                f"(F({r.df('factor'):.0f}, {r.df_resid:.0f}) = {r.F('factor'):.2f}, {_p(p)}); {means}")
        scope = "factor" if (c.by and stratum is None) else "cell"
        tk = r.tukey[r.tukey["scope"] == scope]
        if p < alpha and len(g) > 2 and len(tk):
            groups = _homogeneous(g, c.factor)
            text += f"; Tukey groups {groups}"
        if c.by and stratum is None and "factor:by" in set(r.anova["term"]):
            text += (f"; {c.by} {_p(r.p('by'))}, interaction {_p(r.p('factor:by'))}")
        parts.append(text)
    unit_txt = f", {unit}" if unit else ""
    return f"**{c.title}** ({desc}{unit_txt}; {_designs(result)}): " + " | ".join(parts)


def _homogeneous(groups: pd.DataFrame, factor: str) -> str:
    by_letter: dict[str, list[str]] = {}
    for row in groups.itertuples():
        for ch in row.letters:
            by_letter.setdefault(ch, []).append(level_label(factor, row.factor))
    return " ".join(f"{k}: {{{', '.join(v)}}}" for k, v in sorted(by_letter.items()))


def _designs(result: ComparisonResult) -> str:
    ds = list(dict.fromkeys(r.design for r in result.strata.values()))
    cells = [r.groups[r.groups["scope"] == "cell"] for r in result.strata.values()]
    n = max((int(c["n"].max()) if len(c) else 0) for c in cells) if cells else 0
    return f"{'; '.join(ds)}, up to {n} data sets per cell"


def result_tables(results: Sequence[ComparisonResult]) -> dict[str, pd.DataFrame]:
    """The statistics of every comparison as three tables: ``groups``, ``anova``, ``tukey``,
    each with ``comparison``, ``stratum`` and ``design`` columns in front."""
    out: dict[str, list[pd.DataFrame]] = {"groups": [], "anova": [], "tukey": []}
    for res in results:
        for stratum, r in res.strata.items():
            for key, df in (("groups", r.groups), ("anova", r.anova), ("tukey", r.tukey)):
                df = df.copy()
                df.insert(0, "design", r.design)
                df.insert(0, "stratum", "" if stratum is None else str(stratum))
                df.insert(0, "measure", res.comparison.measure)
                df.insert(0, "comparison", res.comparison.name)
                out[key].append(df.astype({c: "string" for c in ("factor", "by") if c in df}))
    return {k: (pd.concat(v, ignore_index=True) if v else pd.DataFrame()) for k, v in out.items()}
