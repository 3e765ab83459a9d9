"""Rule functions of the statistics stage: rig tracking per data set, and the study's
comparisons (tidy table, ANOVA + Tukey tables, figures, ``findings.md``)."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from fingernail.evaluation.tracking import TrackingParams, tracking_rms
from fingernail.io import DataError
from fingernail.io.atomic import atomic_path, write_csv, write_parquet
from fingernail.io.paths import SessionId
from fingernail.study.comparisons import (BY_NAME, REPORTED_MEASURE, ComparisonResult, conclusion, result_tables, run_comparison,
                                          study_table)
from fingernail.study.figures import figure_comparison
from fingernail.study.reference import reported

log = logging.getLogger("fingernail")

CHAPTERS = {2: "Chapter 2 — the calibration rig and first predictions",
            3: "Chapter 3 — registration", 4: "Chapter 4 — lighting, grids and force models"}


def compute_tracking(log_path: str, output: str, params: TrackingParams = TrackingParams()) -> dict:
    """Rule compute_tracking: the data set's force and angle tracking RMS (one-row Parquet)."""
    table = pd.read_parquet(log_path)
    try:
        row = tracking_rms(table, params)
    except ValueError as exc:
        raise DataError(log_path, str(exc)) from None
    write_parquet(output, pd.DataFrame([row]), summary=row)
    log.info("tracking of %s: %s", log_path, row)
    return row


def _stack(session_ids: Sequence[str], paths: Sequence[str]) -> pd.DataFrame:
    rows = []
    for sid, p in zip(session_ids, paths):
        s = SessionId.parse(sid)
        df = pd.read_parquet(p)
        df.insert(0, "led", s.led)
        df.insert(0, "finger", s.finger)
        df.insert(0, "subject", s.subject)
        rows.append(df)
    return pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()


def reference_table(results: Sequence[ComparisonResult]) -> pd.DataFrame:
    """This study's group means beside the dissertation's reported values (for reference only).

    Matched on comparison, measure and group: a marginal level (``white``) or a cell
    (``white/fx``).
    """
    rep = reported()
    ours = []
    for res in results:
        for stratum, r in res.strata.items():
            for g in r.groups.itertuples():
                level = str(g.factor)
                group = level if g.by == "all" else f"{level}/{g.by}"
                if stratum is not None:
                    group = f"{level}/{stratum}"
                measure = REPORTED_MEASURE.get(res.comparison.measure, str(stratum))
                ours.append({"comparison": res.comparison.name, "group": group, "measure": measure,
                             "study_mean": g.mean,
                             "study_ci": g.ci, "study_n": g.n})
    ours_df = pd.DataFrame(ours, columns=["comparison", "group", "measure", "study_mean", "study_ci", "study_n"])
    merged = rep.merge(ours_df, on=["comparison", "group", "measure"], how="inner")
    merged = merged.rename(columns={"value": "dissertation", "ci": "dissertation_ci"})
    return merged[["comparison", "group", "measure", "unit", "study_mean", "study_ci", "study_n", "dissertation",
                   "dissertation_ci", "source", "note"]]


def controller_markdown(controller: pd.DataFrame) -> list[str]:
    """The controller characterisation's headline rows beside the dissertation's, as Markdown."""
    keep = controller[controller["measure"].isin(("settling_s", "overshoot_pct", "bandwidth_hz", "phase_margin_deg",
                                                  "gain_margin", "force_error_N"))
                      & controller["simulated"].notna() & controller["dissertation"].notna()]
    lines = ["## The controller (simulated rig, Table 2.2's gains) beside the dissertation", "",
             "Step tests, rotating shear (RMS here; the dissertation's bounds may be maxima) and the "
             "closed-loop sweeps (`results/controller/characterisation.csv` has every row and note).", "",
             "| test / direction | measure | simulated | dissertation | source |", "|---|---|---|---|---|"]
    for r in keep.itertuples():
        lines.append(f"| {r.group} | {r.measure} ({r.unit}) | {r.simulated:.3g} | {r.dissertation:.3g} | {r.source} |")
    return lines + [""]


def findings_markdown(results: Sequence[ComparisonResult], reference: pd.DataFrame, n_datasets: int,
                      n_subjects: int, study_name: str, controller: pd.DataFrame | None = None) -> str:
    """``findings.md``: each comparison's conclusion in one line, by chapter, and the table of
    headline figures beside the dissertation's."""
    lines = [f"# Findings — study `{study_name}`", "",
             f"{n_datasets} data sets of {n_subjects} subjects. Each line is an ANOVA followed by Tukey's HSD "
             "(α = 0.05) over data sets, means ± 95 % CI; repeated measures are fitted as blocked designs "
             "(the block named in each line; see `fingernail/study/stats.py`). Generated by the "
             "`compute_statistics` rule — do not edit.", ""]
    for chapter in sorted({r.comparison.chapter for r in results}):
        lines += [f"## {CHAPTERS.get(chapter, f'Chapter {chapter}')}", ""]
        for r in results:
            if r.comparison.chapter == chapter:
                note = f" *({r.comparison.source}; {r.comparison.note})*" if r.comparison.note else \
                    f" *({r.comparison.source})*"
                lines.append(f"- {conclusion(r)}{note}")
        lines.append("")
    if controller is not None and len(controller):
        lines += controller_markdown(controller)
    lines += ["## This study beside the dissertation (for reference only)", "",
              "Simulated subjects: the numbers are whatever honest measurement on the simulator gives; the "
              "dissertation's are its real subjects'. Nothing is tuned to match.", ""]
    if len(reference):
        lines.append("| comparison | group | measure | this study | dissertation | source |")
        lines.append("|---|---|---|---|---|---|")
        for r in reference.itertuples():
            ours = f"{r.study_mean:.3g} ± {r.study_ci:.2g}" if pd.notna(r.study_ci) else f"{r.study_mean:.3g}"
            theirs = f"{r.dissertation:.3g}" + (f" ± {r.dissertation_ci:.2g}" if pd.notna(r.dissertation_ci) else "")
            lines.append(f"| {r.comparison} | {r.group} | {r.measure} ({r.unit}) | {ours} | {theirs} | {r.source} |")
    else:
        lines.append("No comparison of this study has a reported counterpart.")
    return "\n".join(lines) + "\n"


def compute_statistics(study_files: Mapping[str, str], session_ids: Sequence[str], tracking: Sequence[str],
                       comparisons: Sequence[str], outputs: Mapping[str, str], study_name: str = "study",
                       controller: str | None = None) -> list[ComparisonResult]:
    """Rule compute_statistics.

    ``study_files`` names the study tables of ``summarize_study`` (``summary``,
    ``registrations``, ``models``, ``reduction``, ``observability``, ``timing``); ``tracking``
    lists each data set's tracking table in the order of ``session_ids``; ``comparisons`` the
    comparisons to make (:data:`fingernail.study.comparisons.COMPARISONS` names).
    ``outputs``: ``table`` (+ ``table_csv``), ``groups``, ``anova``, ``tukey`` (+ ``_csv``
    each), ``findings`` and ``reference``. ``controller`` (the characterisation table, when the
    rig is simulated) adds its headline rows to ``findings.md``.
    """
    summary = pd.read_parquet(study_files["summary"])
    table = study_table(pd.read_parquet(study_files["registrations"]), pd.read_parquet(study_files["models"]),
                        *(pd.read_parquet(study_files[k]) if k in study_files else None
                          for k in ("reduction", "observability", "timing")),
                        tracking=_stack(session_ids, tracking), datasets=summary)
    write_parquet(outputs["table"], table)
    write_csv(outputs["table_csv"], table)
    unknown = [c for c in comparisons if c not in BY_NAME]
    if unknown:
        raise ValueError(f"unknown comparison(s) {unknown}; known: {sorted(BY_NAME)}")
    results = [run_comparison(table, BY_NAME[c]) for c in comparisons]
    for key, df in result_tables(results).items():
        write_parquet(outputs[key], df)
        write_csv(outputs[f"{key}_csv"], df)
    ref = reference_table(results)
    write_csv(outputs["reference"], ref)
    ctrl = pd.read_csv(controller) if controller else None
    text = findings_markdown(results, ref, len(summary), summary["subject"].nunique(), study_name, ctrl)
    with atomic_path(outputs["findings"], suffix=".md") as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    log.info("findings:\n%s", text)
    return results


def draw_comparison(table_path: str, name: str, output: str) -> ComparisonResult:
    """Rule draw_comparison: one comparison's figure (recomputed from the study table: the
    test is deterministic and cheap, and the figure rule then needs nothing else)."""
    result = run_comparison(pd.read_parquet(table_path), BY_NAME[name])
    figure_comparison(result, output)
    return result


CONTROLLER_FILES = ("step_responses.parquet", "step_metrics.parquet", "rotating_shear.parquet",
                    "rotating_shear_summary.parquet", "frequency_response.parquet", "margins.parquet",
                    "steps.png", "rotating_shear.png", "bode_force.png", "bode_angle.png")
"""What :func:`fingernail.acquisition.characterize.characterize` writes into its directory."""


def characterize_controller(table: str, seed: int = 0, simulation: dict | None = None,
                            identification: str | None = None) -> pd.DataFrame:
    """Rule characterize_controller: the step, rotating-shear and frequency-sweep tests of
    ``fingernail-rig characterize`` on the study's rig (its hardware, and the compensator and
    gains ``simulation.rig`` chooses) into ``table``'s directory, and ``table`` (CSV): their
    figures beside the dissertation's (:func:`fingernail.study.controller.controller_comparison`)."""
    from fingernail.acquisition.characterize import RigSetup, characterize
    from fingernail.acquisition.sim.hardware import study_hardware
    from fingernail.study.controller import controller_comparison
    from fingernail.workflow.simulate import rig_params

    out = Path(table).parent
    setup = RigSetup(params=rig_params(simulation or {}, identification), hardware=study_hardware(seed))
    res = characterize(out, seed=seed, setup=setup)
    comp = controller_comparison(res["steps"], res["rotating"], res["margins"])
    write_csv(table, comp)
    log.info("controller beside the dissertation:\n%s", comp.drop(columns="note").to_string())
    return comp
