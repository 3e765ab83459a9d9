"""The sensitivity study (which physics of the simulated camera limits force prediction): each nuisance effect's magnitude knob, the ranking, and
the workflow target on a tiny configuration."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from fingernail.acquisition.sim.effects import EFFECTS, apply_effect, check_effects
from fingernail.evaluation.sensitivity import rank_effects
from fingernail.workflow.simulate import session_config

REPO = Path(__file__).resolve().parents[1]
CAMERA = {"frame_width": 352, "frame_height": 288, "aoi": "auto", "finger_scale": 0.4, "bits": 8}


def nominal():
    return session_config("S01", "index", "white", 7, {"camera": CAMERA})


def test_magnitude_zero_switches_each_effect_off_and_two_doubles_it():
    cfg = nominal()
    p, cam = cfg.subject_params, cfg.camera
    assert p.blanching == "contact"            # the default: response_variability has no meaning there
    usable = [name for name in EFFECTS if EFFECTS[name].applies(cfg)]
    assert usable == [name for name in EFFECTS if name != "response_variability"]
    off = {name: apply_effect(cfg, name, 0.0) for name in usable}
    twice = {name: apply_effect(cfg, name, 2.0) for name in usable}
    assert not off["cardiac_pulse"].subject_params.cardiac_pulse
    assert twice["cardiac_pulse"].subject_params.pulse_ptp_range == tuple(2 * v for v in p.pulse_ptp_range)
    assert not off["vasomotion"].subject_params.vasomotion
    assert twice["vasomotion"].subject_params.vasomotion_rms_range == tuple(2 * v for v in p.vasomotion_rms_range)
    assert not off["slow_pooling"].subject_params.slow_pooling
    assert not off["finger_motion"].finger_motion.enabled and twice["finger_motion"].finger_motion.scale == 2.0
    assert off["lighting_drift"].camera.drift_amplitude == (0.0, 0.0)
    # noise σ doubles: read noise × 2, shot-noise variance K × 4
    assert twice["sensor_noise"].camera.read_noise_dn == pytest.approx(2 * cam.read_noise_dn)
    assert twice["sensor_noise"].camera.shot_dn_per_e == pytest.approx(4 * cam.shot_dn_per_e)
    assert cam.glare and not off["glare"].camera.glare and twice["glare"].camera.glare_gain == 2.0
    assert cfg.placement.enabled and not off["placement"].placement.enabled
    assert twice["placement"].placement.scale == 2.0
    assert p.session_drift and not off["session_drift"].subject_params.session_drift
    drawn = replace(cfg, subject_params=replace(p, blanching="drawn"))
    assert apply_effect(drawn, "response_variability", 0.0).subject_params.cross_weight_sd_per_N == 0.0
    # only the one effect changes: the rest of the configuration is the nominal one
    assert replace(off["sensor_noise"], camera=cam) == cfg
    assert replace(twice["cardiac_pulse"], subject_params=p) == cfg


def test_unknown_effects_and_negative_magnitudes_are_refused():
    with pytest.raises(ValueError, match="unknown effect 'shadows'"):
        apply_effect(nominal(), "shadows", 1.0)
    with pytest.raises(ValueError, match="≥ 0"):
        apply_effect(nominal(), "glare", -1.0)
    with pytest.raises(ValueError, match="'response_variability' has no meaning with simulation.blanching: contact"):
        apply_effect(nominal(), "response_variability", 1.0)
    with pytest.raises(ValueError, match=r"\['response_variability'\] have no meaning"):
        check_effects(["glare", "response_variability"], "contact")
    check_effects(["glare", "response_variability"], "drawn")


def test_ranking_orders_the_effects_by_the_error_they_add_at_nominal_size():
    rows = [(e, m, d, r) for e, base, slope in (("a", 0.10, 0.02), ("b", 0.10, 0.05), ("c", 0.12, -0.01))
            for m in (0.0, 0.5, 1.0, 2.0) for d, r in (("S01/index_white", base + slope * m),
                                                        ("S02/index_white", base + slope * m + 0.01))]
    points = pd.DataFrame(rows, columns=["effect", "magnitude", "dataset", "rms_overall_N"])
    ranking = rank_effects(points)
    assert ranking["effect"].tolist() == ["b", "a", "c"] and ranking["rank"].tolist() == [1, 2, 3]
    assert ranking["contribution_N"].to_numpy() == pytest.approx([0.05, 0.02, -0.01])
    assert ranking.loc[0, "rms_at_1_N"] == pytest.approx(0.155)
    with pytest.raises(ValueError, match="magnitudes 0 and 1"):
        rank_effects(points[points["magnitude"] != 0.0])


@pytest.mark.slow
def test_the_sensitivity_target_measures_every_point_and_names_the_dominant_effect(tmp_path):
    cfg = {"study": {"name": "tiny", "seed": 7, "subjects": ["S01"], "fingers": ["index"], "leds": ["white"]},
           "data_source": "simulate",
           "simulation": {"grid": "random", "grid_density": "coarse", "camera": CAMERA},
           "sensitivity": {"effects": ["sensor_noise", "glare"], "magnitudes": [0, 1], "n_splits": 20}}
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path),
                        "--configfile", str(config), "-j2", "sensitivity"], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = tmp_path / "results" / "sensitivity"
    points = pd.read_parquet(out / "sensitivity.parquet")
    assert len(points) == 4 and points["dataset"].eq("S01/index_white").all()
    assert np.all(np.isfinite(points["rms_overall_N"])) and (points["rms_overall_N"] > 0).all()
    assert (points["n_images"] > 50).all()
    at = points.set_index(["effect", "magnitude"])["rms_overall_N"]
    # both nominal points are the default camera's session: the same number, to the bit
    assert at[("glare", 1.0)] == at[("sensor_noise", 1.0)]
    ranking = pd.read_csv(out / "ranking.csv")
    assert sorted(ranking["effect"]) == ["glare", "sensor_noise"] and ranking["rank"].tolist() == [1, 2]
    for _, row in ranking.iterrows():
        assert row["contribution_N"] == pytest.approx(at[(row["effect"], 1.0)] - at[(row["effect"], 0.0)], rel=1e-4)
    assert (out / "figures" / "sensitivity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    log = (tmp_path / "logs" / "summarize_sensitivity" / "sensitivity.log").read_text()
    assert f"dominant effect: {ranking.loc[0, 'effect']}" in log


def test_the_target_refuses_an_effect_the_simulation_does_not_have(tmp_path):
    cfg = {"study": {"name": "tiny", "seed": 7, "subjects": ["S01"], "fingers": ["index"], "leds": ["white"]},
           "data_source": "simulate", "simulation": {"camera": CAMERA},
           "sensitivity": {"effects": ["response_variability"], "magnitudes": [0, 1]}}
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path),
                        "--configfile", str(config), "-n", "sensitivity"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode != 0
    assert "['response_variability'] have no meaning with simulation.blanching: contact" in r.stdout + r.stderr
