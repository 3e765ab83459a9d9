"""The workflow's configuration schema and a dry run over a fixture data directory."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from fingernail.models import MODELS
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from fingernail.io import SessionId

REPO = Path(__file__).resolve().parents[1]
SCHEMA = str(REPO / "config" / "schema" / "config.schema.yaml")


def _load(name):
    return yaml.safe_load((REPO / "config" / name).read_text())


@pytest.mark.parametrize("name", ["config.yaml", "mini.yaml", "paper.yaml", "fixed_sensor.yaml", "fiducial_marks.yaml",
                                  "calibration.yaml"])
def test_shipped_configs_validate(name):
    cfg = _load(name)
    validate(cfg, SCHEMA)
    assert cfg["data_source"] == "simulate"


def test_the_fixed_sensor_study_has_four_subjects_on_the_fixed_sensor_in_its_own_directories():
    from fingernail.acquisition.sim.session import RIG_KINDS

    cfg = _load("fixed_sensor.yaml")
    assert len(cfg["study"]["subjects"]) >= 4 and cfg["simulation"]["rig"]["kind"] == "fixed_sensor"
    default = _load("config.yaml")
    assert cfg["data_dir"] != default["data_dir"] and cfg["results_dir"] != default["results_dir"]
    schema = yaml.safe_load(Path(SCHEMA).read_text())["properties"]
    assert schema["simulation"]["properties"]["rig"]["properties"]["kind"]["enum"] == list(RIG_KINDS)


def test_the_fiducial_marks_study_compares_the_2d_to_3d_registration_in_its_own_directories():
    from fingernail import vocab
    from fingernail.workflow.plan import StudyPlan

    cfg = _load("fiducial_marks.yaml")
    default = _load("config.yaml")
    assert cfg["simulation"]["fiducial_marks"] and vocab.MARKS_METHOD in cfg["analysis"]["registration_methods"]
    assert cfg["data_dir"] != default["data_dir"] and cfg["results_dir"] != default["results_dir"]
    assert cfg["simulation"]["camera"] == default["simulation"]["camera"]   # the default camera
    validate(cfg, SCHEMA)    # fills the schema's defaults the plan reads
    assert vocab.MARKS_METHOD in StudyPlan.from_config(cfg).registrations()


def test_the_calibration_study_has_eight_subjects_and_both_fingers_on_the_default_camera(tmp_path):
    """Pooled and adaptive calibration are judged over people: at least eight subjects × both
    fingers, on the default camera, in directories of their own. Each adaptive design records
    every data set's session again in a directory of its own, and its calibration predicts the
    study's own later visits (recorded once, by the study)."""
    from fingernail import vocab

    cfg = _load("calibration.yaml")
    default = _load("config.yaml")
    assert len(cfg["study"]["subjects"]) >= 8 and set(cfg["study"]["fingers"]) == set(vocab.FINGERS)
    assert cfg["simulation"]["camera"] == default["simulation"]["camera"]
    assert cfg["data_dir"] != default["data_dir"] and cfg["results_dir"] != default["results_dir"]
    designs, n_visits = cfg["adaptive_sessions"]["designs"], len(cfg["monitoring"]["visits"])
    assert {"spread", "committee"} <= set(designs) and n_visits == 2
    r = _snakemake(tmp_path, "-n", "calibration_efficiency", "--configfile", str(REPO / "config" / "calibration.yaml"))
    assert r.returncode == 0, r.stdout + r.stderr
    jobs = r.stdout + r.stderr
    assert re.search(r"compare_calibration_strategies\s+16\b", jobs)
    assert re.search(rf"\ssimulate_visit\s+{16 * n_visits}\b", jobs) and re.search(r"compare_adaptive_sessions\s+1\b", jobs)
    share = f"{100 * cfg['adaptive_sessions']['fraction']:g}"
    for design in designs:
        assert re.search(rf"{design}_simulate_session\s+16\b", jobs), design
        assert re.search(rf"{design}_predict_visit\s+{16 * n_visits}\b", jobs), design
        assert f"{design}_simulate_visit" not in jobs and f"{design}_compare_calibration_strategies" not in jobs
        assert f"{cfg['data_dir']}/designs/{design}_{share}/raw/S01/index_white/session.json" in jobs
        assert f"logs/simulate_session/designs/{design}_{share}/S01/index_white.log" in jobs


def test_mini_has_groups_for_statistics():
    # two subjects block the comparisons by subject (each has every finger and LED)
    study = _load("mini.yaml")["study"]
    assert len(study["subjects"]) >= 2
    assert set(study["fingers"]) == {"index", "thumb"} and set(study["leds"]) == {"white", "green"}


def test_schema_and_wildcards_speak_the_one_vocabulary():
    from fingernail import vocab
    from fingernail.acquisition.grids import GRID_DENSITIES
    from fingernail.models import MODELS

    schema = yaml.safe_load(Path(SCHEMA).read_text())["properties"]
    study, sim, analysis = (schema[k]["properties"] for k in ("study", "simulation", "analysis"))
    assert study["fingers"]["items"]["enum"] == list(vocab.FINGERS)
    assert study["leds"]["items"]["enum"] == list(vocab.LEDS)
    assert study["subjects"]["items"]["pattern"].strip("^$").replace("[0-9]", r"\d") == vocab.SUBJECT_PATTERN
    assert sim["grid"]["enum"] == ["random", *vocab.GRID_TYPES]
    assert sim["grid_density"]["enum"] == list(GRID_DENSITIES)
    assert analysis["models"]["items"]["enum"] == list(MODELS)
    variant = analysis["variants"]["items"]["pattern"]
    assert variant == f"^{vocab.variant_pattern()}$"
    names = [f"{p}_{c}" for p in vocab.POINT_VARIANTS for c in vocab.CHANNELS]
    assert all(re.fullmatch(variant, n) for n in names) and not re.fullmatch(variant, "75_infrared")
    assert analysis["registration_methods"]["items"]["enum"] == list(vocab.REGISTRATION_METHODS)
    assert analysis["variant_models"]["items"]["enum"] == list(MODELS)
    from dataclasses import fields

    from fingernail.registration.prior import PriorParams
    prior = analysis["prior_methods"]["properties"]
    assert {k: v["default"] for k, v in prior.items()} == {f.name: f.default for f in fields(PriorParams)}
    # the registration's defaults live in its dataclasses; the schema repeats them
    from fingernail.registration.sequential import RegistrationParams
    reg = analysis["registration"]["properties"]
    assert set(reg) == set(RegistrationParams.CONFIG_KEYS)
    assert RegistrationParams.from_config({k: v["default"] for k, v in reg.items()}) == RegistrationParams()
    # the workflow's wildcard constraints are built from the same module
    common = (REPO / "rules" / "common.smk").read_text()
    for line in ("subject=vocab.SUBJECT_PATTERN", 'finger="|".join(vocab.FINGERS)', 'led="|".join(vocab.LEDS)',
                 "variant=vocab.variant_pattern()", "registration=vocab.registration_pattern()",
                 'model="|".join(MODELS)'):
        assert line in common


def test_unknown_key_is_rejected_readably():
    cfg = _load("config.yaml")
    cfg["study"]["subjetcs"] = ["S01"]
    with pytest.raises(WorkflowError, match=r"Additional properties are not allowed \('subjetcs' was unexpected\)"):
        validate(cfg, SCHEMA)


def test_wrong_type_is_rejected_readably():
    cfg = _load("config.yaml")
    cfg["study"]["seed"] = "forty-two"
    with pytest.raises(WorkflowError, match=r"'forty-two' is not of type 'integer'"):
        validate(cfg, SCHEMA)
    cfg = _load("config.yaml")
    cfg["data_source"] = "hardware"
    with pytest.raises(WorkflowError, match="'hardware' is not one of"):
        validate(cfg, SCHEMA)


def _snakemake(workdir: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(workdir), *args],
        capture_output=True, text=True, timeout=300,
    )


def _recorded_study(tmp_path: Path) -> Path:
    from conftest import write_fixture_session

    for subject in ("S01", "S02"):
        write_fixture_session(tmp_path / "data", SessionId(subject, "index", "white"), images_per_trajectory=1)
    cfg = tmp_path / "study.yaml"
    cfg.write_text(yaml.safe_dump({
        "study": {"seed": 1, "subjects": ["S01", "S02"], "fingers": ["index"], "leds": ["white"]},
        "data_source": "recorded",
    }))
    return cfg


def test_dry_run_on_fixture_data(tmp_path):
    cfg = _recorded_study(tmp_path)
    r = _snakemake(tmp_path, "-n", "--configfile", str(cfg))
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout + r.stderr
    assert "ingest_session" in out
    for subject in ("S01", "S02"):
        assert f"results/{subject}/index_white/forces.parquet" in out
        for model in MODELS:  # every model validated and fitted on the standard registration
            assert f"results/{subject}/index_white/validation/{model}/75_rgb.parquet" in out
            assert f"results/{subject}/index_white/models/{model}/75_rgb.npz" in out
        assert f"results/{subject}/index_white/validation/eigennail/canny.parquet" in out
    # by default all ten variants and the methods, EigenNail on each; no oracle without truth.
    # one job per registration and data set for its textures, registration error and validation
    from fingernail import vocab
    # (the 2-D-to-3-D registration needs sessions drawn with fiducial marks: not the default's)
    methods = len([m for m in vocab.REGISTRATION_METHODS if m != vocab.MARKS_METHOD]) - 1
    assert re.search(r"^evaluate_registration\s+2$", out, re.M)
    assert re.search(r"^evaluate_compared_variant\s+18$", out, re.M)
    assert re.search(rf"^evaluate_compared_method\s+{2 * methods}$", out, re.M)
    assert "registration/oracle.parquet" not in out and "registration/canny.parquet" in out
    assert re.search(r"^register_images\s+20$", out, re.M)
    for rule in ("validate_reduced", "compute_observability", "time_models", "draw_contributions"):
        assert re.search(rf"^{rule}\s+2$", out, re.M), rule


def test_invalid_config_stops_the_workflow(tmp_path):
    cfg = _recorded_study(tmp_path)
    bad = yaml.safe_load(cfg.read_text())
    bad["study"]["led"] = "white"
    cfg.write_text(yaml.safe_dump(bad))
    r = _snakemake(tmp_path, "-n", "--configfile", str(cfg))
    assert r.returncode != 0
    assert "'led' was unexpected" in r.stdout + r.stderr


def test_architecture_names_the_function_of_every_rule_and_scripts_stay_thin():
    import importlib

    doc = (REPO / "docs" / "architecture.md").read_text()
    table = re.findall(r"^\| `(\w+)` \| `(scripts/\w+\.py)` \| `(fingernail\.[\w.]+)` \|", doc, re.M)
    smk = {p.name: p.read_text() for p in (REPO / "rules").glob("*.smk")}
    rules = {name: text for text in smk.values() for name in re.findall(r"^\s*rule (\w+):", text, re.M)}
    assert {r for r, _, _ in table} == set(rules)
    for rule, script, func in table:
        body = re.search(rf"rule {rule}:\n(.*?)(?=\n\S|\n\s*rule |\Z)", rules[rule], re.S).group(1)
        assert f'"../{script}"' in body, rule
        # every job's messages and its time and memory are kept (bench_study.py prices from them)
        assert "    log:" in body and "    benchmark:" in body, rule
        module, name = func.rsplit(".", 1)
        code = (REPO / script).read_text()
        assert f"from {module} import {name}" in code and re.search(rf"^    (\w+ = )?{name}\(", code, re.M), script
        assert len(code.splitlines()) <= 25, script
        assert callable(getattr(importlib.import_module(module), name))
    assert sorted(p.name for p in (REPO / "scripts").glob("*.py")) == sorted(s.split("/")[1] for _, s, _ in table)


def test_identify_rig_feeds_the_sessions_its_compensator_and_tuned_gains(tmp_path):
    # the workflow target of the rig identification, then one session on the tuned rig
    cfg = _load("mini.yaml")
    cfg["study"]["subjects"] = ["S01"]
    cfg["simulation"]["rig"] = {"compensation": "identified", "gains": "tuned",
                                "identification": {"kinematic_poses": 16, "inertial_duration_s": 8,
                                                   "tuning_evaluations": 4, "tracking_subjects": ["S01"]}}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = _snakemake(tmp_path, "data/raw/S01/index_white/session.json", "-j1", "--configfile", str(path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "identify_rig" in r.stdout + r.stderr
    rig = json.loads((tmp_path / "results/rig/rig.json").read_text())
    session = json.loads((tmp_path / "data/raw/S01/index_white/session.json").read_text())
    assert session["rig"]["compensation"] == "identified" and session["rig"]["gains_name"] == "tuned"
    assert session["rig"]["gains"] == rig["tuned_gains"]
    assert session["rig"]["compensator_model"]["mass_kg"] == pytest.approx(rig["identified"]["mass_kg"])
    for name in ("kinematic/parameters.csv", "inertial/parameters.csv", "tuning/tracking.csv", "tuning/gap.csv",
                 "tuning/finger_sweep.csv", "tuning/finger_sweep.png"):
        assert (tmp_path / "results/rig" / name).stat().st_size > 0
    assert "kinematic calibration:" in (tmp_path / "logs/identify_rig/rig.log").read_text()


def test_the_paper_configuration_runs_the_dissertations_method_as_written():
    """config/paper.yaml: every setting that goes beyond the dissertation at its faithful value
    (the schema's defaults are the faithful ones; the default study departs from them)."""
    from snakemake.utils import validate as fill_defaults

    from fingernail.registration.sequential import RegistrationParams

    # as Snakemake reads it: the Snakefile's config.yaml first, paper.yaml over it
    from snakemake.utils import update_config

    paper = _load("config.yaml")
    update_config(paper, _load("paper.yaml"))
    fill_defaults(paper, SCHEMA)
    an = paper["analysis"]
    assert an["smoothing"] == {"interpolation": "linear", "snap_radius_px": 0}
    reg = RegistrationParams.from_config(an["registration"])
    assert reg.fit.max_pixels is None and reg.kernel_rounds == 0 and reg.group_method == "all"
    assert reg.annotation_refinement_rounds == 0   # the model built on the clicks as they are
    default = _load("config.yaml")["analysis"]
    assert default["smoothing"] != an["smoothing"]   # the default study goes beyond it
