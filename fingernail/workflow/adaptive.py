"""Adaptive calibration sessions in the workflow: one copy of the study per design, compared.

``adaptive_sessions.designs`` (``config/calibration.yaml``) makes the ``calibration_efficiency``
target record every data set's calibration session again with each adaptive design of
:mod:`fingernail.acquisition.adaptive` (the same person, rig, region order and placements), calibrate
it with the study's own rules (the standard AAM and EigenNail), and predict the study's later
visits with it (``monitoring.visits``: the same full-grid visits for every design). The study's
own sessions (the full grid) are the baseline.

Each design is the whole workflow loaded again as a Snakemake module (``rules/adaptive.smk``) on
the configuration :func:`design_config` writes: its own data and results directories under the
study's (``{data}/designs/{design}_{share}/``, ``{results}/designs/{design}_{share}/``, the
share of the grid in per cent), its own logs and
benchmarks, and the study's visits. :func:`compare_adaptive_sessions` (rule
``compare_adaptive_sessions``) then compares the designs on those visits
(:mod:`fingernail.evaluation.adaptive_sessions`).
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from fingernail.acquisition.adaptive import STRATEGIES, DesignParams
from fingernail.io.atomic import write_csv

log = logging.getLogger(__name__)

BASELINE = "full"
"""The study's own sessions: every grid point (the fixed design, §4.3.3)."""
ADAPTIVE_DESIGNS = tuple(s for s in STRATEGIES if s != BASELINE)
"""The designs a study can record its sessions again with."""
COMPARISON_FILES = {"rows": "calibration/adaptive_{share}/sessions.csv",
                    "summary": "calibration/adaptive_{share}/summary.csv",
                    "groups": "calibration/adaptive_{share}/groups.csv",
                    "anova": "calibration/adaptive_{share}/anova.csv",
                    "tukey": "calibration/adaptive_{share}/tukey.csv",
                    "figure": "figures/adaptive_sessions_{share}.png"}
"""What rule ``compare_adaptive_sessions`` writes into ``results/study/``, ``{share}`` the
percentage of the grid the designs record (:func:`share_label`)."""


def adaptive_designs(config: Mapping[str, Any]) -> list[str]:
    """The designs of ``adaptive_sessions`` a configuration compares, checked to be comparable.

    Parameters
    ----------
    config
        The study's validated configuration.

    Returns
    -------
    list of str
        ``adaptive_sessions.designs`` (empty: the target compares no adaptive sessions).

    Raises
    ------
    ValueError
        When the designs cannot be compared: the study does not simulate its sessions, its own
        sessions are not the full grid (the baseline), it plays no visits (the test sessions
        every design is scored on), or the rig cannot run a design's sessions.
    """
    designs = list((config.get("adaptive_sessions") or {}).get("designs") or [])
    if not designs:
        return []
    bad = [d for d in designs if d not in ADAPTIVE_DESIGNS]
    if bad:
        raise ValueError(f"adaptive_sessions.designs: {bad} are not adaptive designs (choose from {ADAPTIVE_DESIGNS})")
    if config["data_source"] != "simulate":
        raise ValueError("adaptive_sessions.designs records sessions again on the simulated rig: it needs "
                         "data_source: simulate (a lab records its adaptive sessions with fingernail-rig session --design)")
    own = (config.get("simulation", {}).get("calibration_design") or {}).get("strategy", BASELINE)
    if own != BASELINE:
        raise ValueError(f"adaptive_sessions.designs compares the designs with the study's own full-grid sessions, "
                         f"but simulation.calibration_design.strategy is {own!r} (leave it full)")
    if not (config.get("monitoring") or {}).get("visits"):
        raise ValueError("adaptive_sessions.designs scores every design on the study's later visits: "
                         "set monitoring.visits (for example steady: [] and replaced: [14])")
    settings = config["adaptive_sessions"]
    for d in designs:      # a session the rig cannot run is refused now, not after the study's sessions
        try:
            DesignParams(d, float(settings.get("fraction", 0.5)), int(settings.get("block_trajectories", 9)))
        except ValueError as exc:
            raise ValueError(f"adaptive_sessions: {exc}") from None
    return designs


def design_config(config: Mapping[str, Any], design: str) -> dict[str, Any]:
    """The configuration of one design's copy of the study.

    Parameters
    ----------
    config
        The study's validated configuration.
    design
        One of its ``adaptive_sessions.designs``.

    Returns
    -------
    dict
        A deep copy of ``config`` with: its sessions recorded by ``design`` at
        ``adaptive_sessions.fraction`` of the grid in blocks of
        ``adaptive_sessions.block_trajectories``; data, results, logs and benchmarks of its own
        under the study's (:func:`design_name`); the study's visits (the same sessions for every
        design, recorded once by the study); and no designs of its own.
    """
    if design not in adaptive_designs(config):
        raise ValueError(f"{design!r} is not one of adaptive_sessions.designs {adaptive_designs(config)}")
    settings = config["adaptive_sessions"]
    name = design_name(config, design)
    cfg = copy.deepcopy(dict(config))
    cfg["study"]["name"] = f"{config['study']['name']}_{name}"
    cfg["data_dir"] = design_dir(config["data_dir"], name)
    cfg["results_dir"] = design_dir(config["results_dir"], name)
    cfg["log_tag"] = f"{config.get('log_tag', '')}designs/{name}/"
    cfg.setdefault("simulation", {})["calibration_design"] = {
        "strategy": design, "fraction": float(settings.get("fraction", 0.5)),
        "block_trajectories": int(settings.get("block_trajectories", 9))}
    cfg["monitoring"]["visits_data_dir"] = config["monitoring"].get("visits_data_dir") or config["data_dir"]
    cfg["adaptive_sessions"] = {**settings, "designs": []}
    return cfg


def share_label(config: Mapping[str, Any]) -> str:
    """The percentage of the grid the adaptive sessions record, as file names carry it: ``50``."""
    return f"{100 * float((config.get('adaptive_sessions') or {}).get('fraction', 0.5)):g}"


def design_name(config: Mapping[str, Any], design: str) -> str:
    """A design's copy of the study, named with its share of the grid (``spread_50``), so that
    the designs at another share stand beside it on the same study and visits."""
    return f"{design}_{share_label(config)}"


def design_dir(root: str, name: str) -> str:
    """A design's data or results directory under the study's ``root`` (``name``: :func:`design_name`)."""
    return f"{root}/designs/{name}"


def comparison_files(config: Mapping[str, Any]) -> dict[str, str]:
    """What rule ``compare_adaptive_sessions`` writes, relative to ``results/study/``."""
    return {k: v.format(share=share_label(config)) for k, v in COMPARISON_FILES.items()}


def compare_adaptive_sessions(visit_tables: Mapping[str, str], session_dirs: Mapping[str, Sequence[str]],
                              out: Mapping[str, str], visit_order: Sequence[str] = (),
                              confidence: float = 0.95) -> pd.DataFrame:
    """Rule compare_adaptive_sessions: every design's calibration scored on the same later visits.

    Parameters
    ----------
    visit_tables
        Design → its study's ``visits.parquet`` (``full``: the study's own).
    session_dirs
        Design → its calibration sessions' raw directories, one per data set.
    out
        Paths: ``rows`` (a data set × design × visit), ``summary`` (per visit and design, with the
        paired difference to the full grid), ``groups``, ``anova``, ``tukey`` (the designs at equal
        image counts, each visit on its own, blocked by data set) and ``figure``.
    visit_order
        The visits in the order the tables and the figure show them (the configuration's);
        visits not named follow in name order.

    Returns
    -------
    DataFrame
        The summary.
    """
    from fingernail.evaluation.adaptive_sessions import (figure_adaptive, session_facts, strategy_rows,
                                                         strategy_summary)
    from fingernail.io import read_session
    from fingernail.study.stats import anova_tukey

    visits = {d: pd.read_parquet(p) for d, p in visit_tables.items()}
    sessions = {}
    for d, dirs in session_dirs.items():
        facts = []
        for path in dirs:
            s = read_session(path)
            facts.append({"subject": s.subject, "finger": s.finger, "led": s.led, **session_facts(path)})
        sessions[d] = pd.DataFrame(facts)
    rows = strategy_rows(visits, sessions)
    summary = strategy_summary(rows, baseline=BASELINE, confidence=confidence)
    rank = {v: i for i, v in enumerate(visit_order)}
    summary = summary.sort_values("visit", key=lambda v: v.map(lambda x: (rank.get(x, len(rank)), x)),
                                  kind="stable", ignore_index=True)
    # the adaptive designs at equal image counts (the same share of the grid), each visit on its own
    designs = [d for d in visit_tables if d != BASELINE]
    groups, anovas, tukeys = [], [], []
    for visit, d in rows[rows["strategy"].isin(designs)].groupby("visit", sort=True):
        res = anova_tukey(d, "rms_N", "strategy", levels=designs, confidence=confidence)
        groups.append(res.groups.assign(visit=visit))
        anovas.append(res.anova.assign(visit=visit, design=res.design))
        tukeys.append(res.tukey.assign(visit=visit))
    write_csv(out["rows"], rows)
    write_csv(out["summary"], summary)
    write_csv(out["groups"], pd.concat(groups, ignore_index=True) if groups else pd.DataFrame())
    write_csv(out["anova"], pd.concat(anovas, ignore_index=True) if anovas else pd.DataFrame())
    write_csv(out["tukey"], pd.concat(tukeys, ignore_index=True) if tukeys else pd.DataFrame())
    figure_adaptive(rows, summary, out["figure"])
    log.info("adaptive sessions against the full grid on the later visits:\n%s", summary.round(4).to_string())
    return summary
