"""Adaptive designs in the workflow: each design's copy of the study, and their comparison."""

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from snakemake.utils import validate

from fingernail.io import SessionId
from fingernail.workflow.adaptive import (ADAPTIVE_DESIGNS, BASELINE, adaptive_designs, compare_adaptive_sessions,
                                          comparison_files, design_config)
from fingernail.workflow.plan import StudyPlan

REPO = Path(__file__).resolve().parents[1]
SCHEMA = str(REPO / "config" / "schema" / "config.schema.yaml")


def _calibration_config():
    cfg = yaml.safe_load((REPO / "config" / "calibration.yaml").read_text())
    validate(cfg, SCHEMA)    # fills the defaults, as the Snakefile does
    return cfg


def test_every_design_of_the_rig_is_a_design_the_workflow_can_compare():
    from fingernail.acquisition.adaptive import STRATEGIES

    schema = yaml.safe_load(Path(SCHEMA).read_text())["properties"]
    assert schema["adaptive_sessions"]["properties"]["designs"]["items"]["enum"] == list(ADAPTIVE_DESIGNS)
    assert set(ADAPTIVE_DESIGNS) | {BASELINE} == set(STRATEGIES)


def test_a_designs_copy_records_its_own_sessions_and_predicts_the_studys_visits():
    cfg = _calibration_config()
    for design in cfg["adaptive_sessions"]["designs"]:
        d = design_config(cfg, design)
        validate(copy.deepcopy(d), SCHEMA)
        # named with the share of the grid, so that another share stands beside it
        name = f"{design}_{100 * cfg['adaptive_sessions']['fraction']:g}"
        assert d["data_dir"] == f"{cfg['data_dir']}/designs/{name}"
        assert d["results_dir"] == f"{cfg['results_dir']}/designs/{name}"
        assert d["log_tag"] == f"designs/{name}/"
        assert d["simulation"]["calibration_design"] == {
            "strategy": design, "fraction": cfg["adaptive_sessions"]["fraction"],
            "block_trajectories": cfg["adaptive_sessions"]["block_trajectories"]}
        assert d["adaptive_sessions"]["designs"] == [] and adaptive_designs(d) == []   # no copies of copies
        # the same people, seeds, camera and analysis; the study's visits, recorded once by the study
        assert d["study"]["seed"] == cfg["study"]["seed"] and d["study"]["subjects"] == cfg["study"]["subjects"]
        assert d["analysis"] == cfg["analysis"]
        assert {k: v for k, v in d["simulation"].items() if k != "calibration_design"} == \
            {k: v for k, v in cfg["simulation"].items() if k != "calibration_design"}
        plan, own = StudyPlan.from_config(d), StudyPlan.from_config(cfg)
        assert plan.visit_raw("session.json") == own.visit_raw("session.json")
        assert own.records_visits and not plan.records_visits
        assert plan.raw("session.json") != own.raw("session.json")
    assert cfg["simulation"].get("calibration_design", {}).get("strategy", BASELINE) == BASELINE  # untouched
    # a share that is not a whole percentage still names valid directories and log tags
    eighth = {**cfg, "adaptive_sessions": {**cfg["adaptive_sessions"], "fraction": 0.125}}
    d = design_config(eighth, "spread")
    assert d["log_tag"] == "designs/spread_12.5/"
    validate(copy.deepcopy(d), SCHEMA)


def test_designs_that_cannot_be_compared_are_refused_with_the_reason():
    cfg = _calibration_config()
    with pytest.raises(ValueError, match="not adaptive designs"):
        adaptive_designs({**cfg, "adaptive_sessions": {"designs": ["full"]}})
    with pytest.raises(ValueError, match="data_source: simulate"):
        adaptive_designs({**cfg, "data_source": "recorded"})
    own = copy.deepcopy(cfg)
    own["simulation"]["calibration_design"] = {"strategy": "spread", "fraction": 0.5}
    with pytest.raises(ValueError, match="strategy is 'spread'"):
        adaptive_designs(own)
    with pytest.raises(ValueError, match="set monitoring.visits"):
        adaptive_designs({**cfg, "monitoring": {**cfg["monitoring"], "visits": {}}})
    with pytest.raises(ValueError, match="adaptive_sessions: the committee design refits its model between blocks"):
        adaptive_designs({**cfg, "adaptive_sessions": {**cfg["adaptive_sessions"], "block_trajectories": 27}})
    with pytest.raises(ValueError, match="'committee' is not one of"):
        design_config({**cfg, "adaptive_sessions": {**cfg["adaptive_sessions"], "designs": ["spread"]}}, "committee")


def test_the_comparison_scores_every_design_on_the_same_visits_against_the_full_grid(tmp_path):
    from conftest import write_fixture_session

    subjects = ["S01", "S02", "S03", "S04"]
    errors = {"full": [0.20, 0.30, 0.25, 0.22], "spread": [0.21, 0.33, 0.26, 0.24], "random": [0.30, 0.40, 0.31, 0.29]}
    visit_tables, session_dirs = {}, {}
    for design, err in errors.items():
        root = tmp_path / design
        session_dirs[design] = []
        for k, s in enumerate(subjects):
            write_fixture_session(root, SessionId(s, "index", "white"), seed=k,
                                  images_per_trajectory=2 if design == "full" else 1)
            session_dirs[design].append(str(root / "raw" / s / "index_white"))
        table = pd.DataFrame({"subject": subjects * 2, "finger": "index", "led": "white",
                              "visit": ["steady"] * 4 + ["replaced"] * 4, "rms_overall_N_all": err + [e + 0.1 for e in err],
                              "n_good": 50, "n_frames": 54, "coverage_3d_all": 0.9})
        visit_tables[design] = str(tmp_path / f"{design}_visits.parquet")
        table.to_parquet(visit_tables[design])
    files = comparison_files({"adaptive_sessions": {"fraction": 0.5}})
    assert files["summary"] == "calibration/adaptive_50/summary.csv"
    out = {n: str(tmp_path / "study" / f) for n, f in files.items()}
    summary = compare_adaptive_sessions(visit_tables, session_dirs, out, visit_order=["steady", "replaced"])
    assert all(Path(p).is_file() for p in out.values())
    assert list(dict.fromkeys(summary["visit"])) == ["steady", "replaced"]     # the configuration's order
    steady = summary[summary["visit"] == "steady"].set_index("strategy")
    assert list(steady.index) == ["full", "random", "spread"]
    assert steady.loc["spread", "diff_N"] == pytest.approx(np.mean(np.subtract(errors["spread"], errors["full"])))
    # the calibration's images are read from each design's sessions (27 trajectories × images per trajectory)
    assert steady.loc["full", "n_images"] == 54 and steady.loc["spread", "image_share"] == pytest.approx(0.5)
    rows = pd.read_csv(out["rows"])
    assert len(rows) == 3 * 4 * 2 and set(rows["strategy"]) == set(errors)
    # the adaptive designs against each other at equal image counts, each visit on its own, by data set
    anova = pd.read_csv(out["anova"])
    assert set(anova["visit"]) == {"steady", "replaced"}
    assert (anova["design"] == "blocked by data set (repeated measures)").all()
    factor = anova[(anova["term"] == "factor") & (anova["visit"] == "steady")]
    assert float(factor["p"].iloc[0]) < 0.05     # random is worse than spread on every subject
    tukey = pd.read_csv(out["tukey"])
    assert set(tukey["group1"]) | set(tukey["group2"]) == {"spread", "random"} and "full" not in set(tukey["group1"])
