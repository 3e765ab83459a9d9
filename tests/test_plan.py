"""The study's design (fingernail.workflow.plan): which data sets, registrations and models a
configuration runs, and which artefacts make up the study."""

import re

import pytest
import yaml

from fingernail import vocab
from fingernail.io import SessionId
from fingernail.models import MODELS, get_model
from fingernail.workflow.plan import StudyPlan

from test_workflow_config import REPO


def _config(**analysis):
    cfg = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    cfg["analysis"].update(analysis)
    cfg.setdefault("simulation", {})
    return cfg


def test_sessions_follow_the_configuration_order():
    plan = StudyPlan.from_config(_config())
    assert len(plan.sessions) == 4 * 2 * 2
    assert plan.sessions[0] == SessionId("S01", "index", "white")
    assert plan.sessions[1] == SessionId("S01", "index", "green")
    assert plan.sessions[-1] == SessionId("S04", "thumb", "green")


def test_standard_gets_every_model_and_methods_no_aam_parameter_models():
    aam_models = [m for m in MODELS if get_model(m).features == "aam_parameters"]
    assert aam_models, "the registry has parameter models"
    plan = StudyPlan.from_config(_config(variant_models=list(MODELS)))
    assert plan.standard == "75_rgb"
    assert plan.models_for("75_rgb") == list(plan.models)
    assert plan.models_for("50_rgb") == list(MODELS)          # a variant has AAM parameters
    for method in vocab.REGISTRATION_METHODS:
        got = plan.models_for(method)
        assert not set(got) & set(aam_models) and set(got) == set(MODELS) - set(aam_models)


def test_standard_is_the_first_variant_without_the_75_point_model():
    plan = StudyPlan.from_config(_config(variants=["50_rgb", "sides_rgb"]))
    assert plan.standard == "50_rgb"
    assert all(re.fullmatch(plan.compared_method_pattern, m) for m in vocab.REGISTRATION_METHODS)
    assert not re.fullmatch(plan.compared_method_pattern, "sides_rgb")
    assert re.fullmatch(plan.compared_variant_pattern, "75_rgb")
    assert not re.fullmatch(plan.compared_variant_pattern, "oracle")


def test_oracle_only_where_there_is_truth():
    cfg = _config()
    cfg["data_source"] = "recorded"
    with_truth = {"data/truth/S02/thumb_white"}
    plan = StudyPlan.from_config(cfg)
    plan = StudyPlan(**{**plan.__dict__, "has_truth_dir": lambda d: d in with_truth})
    assert plan.registration_sessions("oracle") == [SessionId("S02", "thumb", "white")]
    assert plan.registration_sessions("75_rgb") == list(plan.sessions)
    targets = plan.final_targets()
    assert [t for t in targets if "oracle" in t and "/study/" not in t] == [
        "results/S02/thumb_white/regerror/oracle.parquet", "results/S02/thumb_white/validation/eigennail/oracle.parquet"]
    # recorded data: no controller characterisation of a simulated rig
    assert "results/controller/characterisation.csv" not in targets


def test_final_targets_of_one_subject_leave_the_study_out():
    plan = StudyPlan.from_config(_config())
    one = plan.final_targets("S03")
    assert one and all(t.startswith("results/S03/") for t in one)
    everything = plan.final_targets()
    assert set(one) < set(everything)
    assert "results/study/summary.parquet" in everything and "results/study/findings.md" in everything
    # every registration's error and validation for every data set
    n_regs = len(plan.registrations())
    assert sum("/regerror/" in t for t in everything) == n_regs * len(plan.sessions)
    assert sum("/validation/" in t for t in everything) == len(plan.sessions) * sum(
        len(plan.models_for(r)) for r in plan.registrations())
    assert len(everything) == len(set(everything))


@pytest.mark.parametrize("rig, needed", [({}, False), ({"compensation": "identified"}, True),
                                         ({"gains": "tuned"}, True),
                                         ({"compensation": "nominal", "gains": "table_2_2"}, False),
                                         # a fixed force sensor has no controller to identify
                                         ({"kind": "fixed_sensor", "gains": "tuned"}, False)])
def test_rig_identification_only_when_the_rig_needs_it(rig, needed):
    cfg = _config()
    cfg["simulation"]["rig"] = rig
    assert StudyPlan.from_config(cfg).uses_identification is needed
    cfg["data_source"] = "recorded"
    assert StudyPlan.from_config(cfg).uses_identification is False


def test_sensitivity_data_sets_default_to_two_subjects_first_finger_and_led():
    cfg = _config()
    cfg["study"]["fingers"], cfg["study"]["leds"] = ["thumb", "index"], ["green", "white"]
    assert StudyPlan.from_config(cfg).sensitivity_datasets() == ["S01/thumb_green", "S02/thumb_green"]
    cfg["sensitivity"] = {"datasets": ["S04/index_white"]}
    assert StudyPlan.from_config(cfg).sensitivity_datasets() == ["S04/index_white"]


def test_rig_comparison_data_sets_default_to_four_subjects_first_finger_and_led():
    cfg = _config()
    cfg["study"]["subjects"] = ["S01", "S02", "S03", "S04", "S05"]
    cfg["study"]["fingers"], cfg["study"]["leds"] = ["thumb", "index"], ["white", "green"]
    assert StudyPlan.from_config(cfg).rig_comparison_datasets() == [f"S0{i}/thumb_white" for i in range(1, 5)]
    cfg["rig_comparison"] = {"datasets": ["S02/index_green", "S05/index_green"]}
    assert StudyPlan.from_config(cfg).rig_comparison_datasets() == ["S02/index_green", "S05/index_green"]


def test_contribution_maps_for_the_configured_mapped_models():
    assert StudyPlan.from_config(_config()).contribution_models == ["eigennail", "lsm", "texture_params"]
    plan = StudyPlan.from_config(_config(models=["eigennail", "pls"]))
    assert plan.contribution_models == ["eigennail"]
    assert not any("contributions" in t for t in StudyPlan.from_config(_config(models=["pls"])).final_targets())


def test_visits_are_played_for_the_configured_subjects_and_summarised_once():
    cfg = _config()
    cfg["monitoring"] = {"visits": {"steady": [], "replaced": [14]}, "subjects": ["S02"]}
    plan = StudyPlan.from_config(cfg)
    assert plan.visit_names() == ["steady", "replaced"] and plan.visit_replace_at("replaced") == [14]
    targets = plan.visit_targets()
    per_set = [t for t in targets if "/visits/" in t]
    assert len(per_set) == 4 * 2 and all("/S02/" in t for t in per_set)        # 2 fingers × 2 LEDs × 2 visits
    assert "results/S02/index_white/visits/replaced.parquet" in per_set
    assert targets[-3:] == ["results/study/visits.parquet", "results/study/visits.csv",
                            "results/study/figures/visits.png"]
    assert set(targets) <= set(plan.final_targets())
    assert plan.visit_targets("S01") == []                                        # not a visited subject
    assert plan.visit_raw("session.json") == "data/visits/{visit}/raw/{subject}/{finger}_{led}/session.json"
    # recorded: only the visits a lab has recorded are played
    cfg["data_source"] = "recorded"
    recorded = StudyPlan(**{**StudyPlan.from_config(cfg).__dict__,
                            "has_visit_dir": lambda d: d == "data/visits/steady/raw/S02/thumb_green"})
    assert [t for t in recorded.visit_targets() if "/visits/" in t] == ["results/S02/thumb_green/visits/steady.parquet"]
    cfg["data_source"] = "simulate"
    cfg["monitoring"] = {"visits": {"After Lunch": []}}
    with pytest.raises(ValueError, match="monitoring.visits names must match"):
        StudyPlan.from_config(cfg).visit_names()
    cfg["monitoring"] = {}
    assert StudyPlan.from_config(cfg).visit_targets() == []
    # only the data sets named, of the subjects named
    cfg["monitoring"] = {"visits": {"steady": []}, "subjects": ["S02"], "datasets": ["S02/thumb_green", "S01/index_white"]}
    assert [t for t in StudyPlan.from_config(cfg).visit_targets() if "/visits/" in t] == [
        "results/S02/thumb_green/visits/steady.parquet"]


def test_per_data_set_figures_only_for_the_data_sets_named():
    from fingernail.workflow.plan import AAM_DIAGNOSTICS

    everything = StudyPlan.from_config(_config()).final_targets()
    assert sum("/figures/aam_75_rgb_" in t for t in everything) == 16 * len(AAM_DIAGNOSTICS)
    plan = StudyPlan.from_config(_config(figures_for=["S02/thumb_green", "S01/index_white"]))
    assert [str(s) for s in plan.figure_sessions] == ["S01/index_white", "S02/thumb_green"]
    targets = plan.final_targets()
    figures = [t for t in targets if re.search(r"/figures/(aam|registration_diagnostics|contributions)_", t)]
    assert figures and {t.split("/")[1] + "/" + t.split("/")[2] for t in figures} == {"S01/index_white",
                                                                                     "S02/thumb_green"}
    # everything else is still made for every data set
    assert sum("/validation/" in t for t in targets) == sum("/validation/" in t for t in everything)
    # a configuration narrowed to fewer subjects keeps its list: names outside the study select nothing
    assert StudyPlan.from_config(_config(figures_for=["S09/index_white"])).figure_sessions == ()


def test_the_2d_to_3d_registration_needs_sessions_drawn_with_fiducial_marks():
    methods = ["rigid", vocab.MARKS_METHOD]
    with pytest.raises(ValueError, match="marks_3d.*simulation.fiducial_marks is false"):
        StudyPlan.from_config(_config(registration_methods=methods))
    cfg = _config(registration_methods=methods)
    cfg["simulation"]["fiducial_marks"] = True
    plan = StudyPlan.from_config(cfg)
    assert vocab.MARKS_METHOD in plan.registrations()
    assert plan.models_for(vocab.MARKS_METHOD) == plan.compared_models(False)
    recorded = _config(registration_methods=methods)
    recorded["data_source"] = "recorded"     # a lab's sessions say for themselves whether they have a stereo pair
    plan = StudyPlan.from_config(recorded)
    with_pair = {f"data/raw/{s}/stereo" for s in plan.sessions[:3]}
    plan = StudyPlan(**{**plan.__dict__, "has_stereo_dir": lambda d: d in with_pair})
    assert plan.registration_sessions(vocab.MARKS_METHOD) == list(plan.sessions[:3])
    assert plan.registration_sessions("rigid") == list(plan.sessions)


def test_pooled_models_pool_people_within_one_finger_and_led():
    plan = StudyPlan.from_config(_config())
    thumbs = plan.sessions_with("thumb")
    assert len(thumbs) == 8 and {s.finger for s in thumbs} == {"thumb"}
    assert plan.sessions_with("index", "green") == tuple(SessionId(s, "index", "green")
                                                       for s in ("S01", "S02", "S03", "S04"))
    assert plan.pooled_groups() == ["index_white", "index_green", "thumb_white", "thumb_green"]
    cfg = _config()
    cfg["study"]["subjects"] = ["S01"]            # nobody else to pool
    assert StudyPlan.from_config(cfg).pooled_groups() == []
