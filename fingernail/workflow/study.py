"""Rule function of ``rules/study.smk``: the study table across data sets and its figure."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import pandas as pd

from fingernail.io import read_session
from fingernail.io.paths import SessionId
from fingernail.io.atomic import read_parquet_summary, write_csv, write_parquet
from fingernail.models import get_model
from fingernail.study.figures import (figure_force_rms, figure_intervals, figure_models, figure_observability,
                                      figure_reduction, figure_registrations)
from fingernail.study.registrations import (common_images, oracle_gap, registration_row, registrations_table,
                                             validation_rms_over)
from fingernail.study.summary import dataset_row, models_table, prefixed, stack_per_dataset, summarize

log = logging.getLogger("fingernail")


@dataclass(frozen=True)
class RegistrationFiles:
    """One registration's artefacts across the data sets ``session_ids`` (same order)."""

    session_ids: Sequence[str]
    registration: Sequence[str]
    regerror: Sequence[str]
    validation: Mapping[str, Sequence[str]] = field(default_factory=dict)
    timing: Sequence[str] = ()
    """Per data set, the registration + prediction timing of an AAM variant (empty if not timed)."""


def compare_registrations(registrations: Mapping[str, RegistrationFiles], outputs: Mapping[str, str],
                          model: str = "eigennail") -> pd.DataFrame:
    """The registrations table, the AAM-vs-oracle gap and the comparison figure.

    Every registration of a data set is scored on the same images: those none of them set
    aside (``n_common``); its models' RMS figures are taken over those images from their
    per-image validation errors (the validation's own figures, over every image the
    registration kept, stay in its validation file)."""
    tables = {(name, sid): pd.read_parquet(f.registration[i], columns=["image", "converged", "set_aside"])
              for name, f in registrations.items() for i, sid in enumerate(f.session_ids)}
    common = {sid: common_images([t for (_, s), t in tables.items() if s == sid]) for _, sid in tables}
    rows, outliers = [], []
    for name, f in registrations.items():
        for i, sid in enumerate(f.session_ids):
            err = pd.read_parquet(f.regerror[i])
            if "outlier" in err:
                outliers.append(err.loc[err["outlier"], ["image", "regerror_rms", "regerror_z"]].assign(
                    dataset=sid, registration=name))
            vals = {m: validation_rms_over(pd.read_parquet(paths[i]), common[sid]) for m, paths in f.validation.items()}
            rows.append(registration_row(sid, name, tables[name, sid], read_parquet_summary(f.regerror[i]), vals,
                                         n_common=len(common[sid])))
    table = registrations_table(rows)
    if "outliers" in outputs:
        write_csv(outputs["outliers"], outlier_list(outliers))
    write_parquet(outputs["registrations"], table)
    write_csv(outputs["registrations_csv"], table)
    gap = oracle_gap(table, model)
    write_parquet(outputs["oracle_gap"], gap)
    figure_registrations(table, outputs["figure_registrations"], model)
    log.info("registrations:\n%s", table.to_string())
    if len(gap):
        log.info("%s force RMS, standard AAM vs oracle:\n%s", model, gap.to_string())
    return table


def outlier_list(parts: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Every image whose kernel registration error is an outlier of its data set, per
    registration: ``subject, finger, led, registration, image, regerror_rms, regerror_z``,
    worst first within each data set."""
    cols = ["subject", "finger", "led", "registration", "image", "regerror_rms", "regerror_z"]
    parts = [p for p in parts if len(p)]
    if not parts:
        return pd.DataFrame(columns=cols)
    out = pd.concat(parts, ignore_index=True)
    ids = out.pop("dataset").map(SessionId.parse)
    out["subject"], out["finger"], out["led"] = ids.map(lambda s: s.subject), ids.map(lambda s: s.finger), \
        ids.map(lambda s: s.led)
    return out[cols].sort_values(["subject", "finger", "led", "registration", "regerror_z"],
                                 ascending=[True, True, True, True, False], kind="stable").reset_index(drop=True)


def summarize_study(session_ids: Sequence[str], registration: Sequence[str], regerror: Sequence[str],
                    validation: Mapping[str, Sequence[str]], outputs: Mapping[str, str],
                    reduction: Sequence[str] = (), observability: Sequence[str] = (),
                    timing: Sequence[str] = (), session_files: Sequence[str] = (),
                    registrations: Mapping[str, "RegistrationFiles"] | None = None) -> pd.DataFrame:
    """Rule summarize_study: the study tables and figures.

    ``registration``, ``regerror``, each model's ``validation[model]`` and the per-data-set
    ``reduction``, ``observability`` and ``timing`` tables list one artefact per data set, in
    the order of ``session_ids``. ``outputs`` names the files: ``summary`` (+ ``csv``, one row
    per data set, a column group per model), ``models`` (one row per data set × model),
    ``reduction`` (data set × size), ``observability`` (data set × size), ``timing`` (data set ×
    model on the standard, then data set × model of each timed variant), and the figures ``figure`` (fig. 3.22 per model), ``figure_models`` (fig. 4.14),
    ``figure_reduction`` (figs 4.10–4.12), ``figure_observability`` (fig. 4.13), ``figure_intervals``
    (coverage and width of the 95 % intervals per model, beyond the dissertation).
    ``session_files`` (each data set's ``session.json``) add the calibration ``grid`` column.
    ``registrations`` (name → :class:`RegistrationFiles`) give the comparison of registrations:
    ``registrations`` (+ ``registrations_csv``, data set × registration), ``oracle_gap``,
    ``outliers`` (the images whose kernel error is an outlier of their data set) and the figure
    ``figure_registrations``.
    """
    models = list(validation)
    rows = []
    val_summaries: dict[str, list[dict]] = {m: [] for m in models}
    for i, sid in enumerate(session_ids):
        reg = pd.read_parquet(registration[i], columns=["image", "converged", "set_aside", "registration_pass", "training"])
        summaries = [read_parquet_summary(regerror[i])]
        for m in models:
            v = read_parquet_summary(validation[m][i])
            val_summaries[m].append(v)
            summaries.append(prefixed(m, v))
        if session_files:
            summaries.append({"grid": read_session(session_files[i]).grid})
        rows.append(dataset_row(sid, reg, *summaries))
    table = summarize(rows, models)
    write_parquet(outputs["summary"], table)
    write_csv(outputs["csv"], table)
    long = models_table(table, val_summaries, session_ids)
    write_parquet(outputs["models"], long)
    figure_force_rms(table, outputs["figure"], models=[(m, get_model(m).label) for m in models])
    figure_models(long, outputs["figure_models"], labels={m: get_model(m).label for m in models})
    if "figure_intervals" in outputs:
        figure_intervals(long, outputs["figure_intervals"], labels={m: get_model(m).label for m in models})
    for key, paths in (("reduction", reduction), ("observability", observability)):
        if key in outputs:
            write_parquet(outputs[key], stack_per_dataset(session_ids, [pd.read_parquet(p) for p in paths]))
    if "timing" in outputs:
        # the standard's models, then every timed variant's chain (§3.7), a row per data set × model
        parts = [stack_per_dataset(session_ids, [pd.read_parquet(p) for p in timing])]
        parts += [stack_per_dataset(f.session_ids, [pd.read_parquet(p) for p in f.timing])
                  for f in (registrations or {}).values() if f.timing]
        write_parquet(outputs["timing"], pd.concat([p for p in parts if len(p)], ignore_index=True)
                      if any(len(p) for p in parts) else parts[0])
    if "figure_reduction" in outputs:
        figure_reduction(pd.read_parquet(outputs["reduction"]), outputs["figure_reduction"])
    if "figure_observability" in outputs:
        figure_observability(pd.read_parquet(outputs["observability"]), outputs["figure_observability"])
    if registrations:
        compare_registrations(registrations, outputs)
    log.info("study summary of %d data sets:\n%s", len(table), table.to_string())
    log.info("models:\n%s", long.to_string())
    return table
