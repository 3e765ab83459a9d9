"""The fingernail-rig command line."""

import pytest

from fingernail.acquisition.cli import build_parser, main


def test_grid_prints_points_and_count(capsys):
    assert main(["grid", "--type", "cylindrical"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith("# cylindrical grid (full): 325 points")
    assert len([l for l in out if not l.startswith("#")]) == 325


def test_help_reads_well(capsys):
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(["session", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--subject", "--finger", "--led", "--grid", "--seed", "--out", "--aoi", "--force-fault",
                 "--design", "--fraction", "--block"):
        assert flag in text


def test_an_adaptive_session_from_the_command_line(tmp_path, capsys):
    from fingernail.io import read_session

    rc = main(["session", "--subject", "S03", "--finger", "index", "--led", "white", "--seed", "4", "--grid",
               "cartesian", "--density", "coarse", "--frame-width", "320", "--frame-height", "240", "--aoi", "0", "0",
               "320", "240", "--finger-scale", "0.4", "--design", "spread", "--fraction", "0.5", "--block", "3",
               "--out", str(tmp_path / "raw"), "--quiet"])
    assert rc == 0
    ses = read_session(tmp_path / "raw" / "S03" / "index_white")
    design = ses.rig["calibration_design"]
    assert design["strategy"] == "spread" and design["block_trajectories"] == 3
    assert ses.n_images < 0.6 * 3 * 35 and f"{ses.n_images} images" in capsys.readouterr().out   # 35 coarse points


def test_bad_arguments_are_rejected(capsys):
    with pytest.raises(SystemExit):
        main(["session", "--subject", "S01", "--finger", "middle", "--led", "white", "--seed", "1", "--out", "x"])
    assert "invalid choice" in capsys.readouterr().err


def test_session_refuses_to_overwrite(tmp_path, capsys):
    d = tmp_path / "raw" / "S01" / "index_white"
    d.mkdir(parents=True)
    (d / "session.json").write_text("{}")
    rc = main(["session", "--subject", "S01", "--finger", "index", "--led", "white", "--seed", "1",
               "--out", str(tmp_path / "raw"), "--quiet"])
    assert rc == 2 and "--overwrite" in capsys.readouterr().err


def test_sim_camera_and_led_box_implement_the_protocols():
    import numpy as np
    from fingernail.acquisition.devices import Camera, LedBox
    from fingernail.acquisition.sim.devices import SimCamera, SimLedBox
    from fingernail.acquisition.sim import CameraParams, Perfusion, FingerPose, make_subject

    cam = CameraParams(frame_width=160, frame_height=120, aoi=(0, 0, 160, 120), finger_scale=0.2)
    subject = make_subject(1, "index", camera=cam)
    led = SimLedBox("green")
    c = SimCamera(subject, cam, led, np.random.default_rng(0))
    assert isinstance(c, Camera) and isinstance(led, LedBox)
    with pytest.raises(RuntimeError, match="set_scene"):
        c.capture(0.0)
    c.set_scene(np.array([0.0, 0.0, -1.0]), Perfusion.initial(subject), FingerPose(0.0, 0.0, 0.0, 1.0))
    img = c.capture(0.0)
    assert img.shape == (120, 160, 3) and c.settings()["aoi"] == [0, 0, 160, 120]
    led.set_on(False)
    with pytest.raises(RuntimeError, match="off"):
        c.capture(0.0)


def test_identify_kinematic_prints_its_headline_and_writes_tables(tmp_path, capsys):
    assert main(["identify", "kinematic", "--poses", "12", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "condition number" in out and "dissertation 53-54" in out and "z_s =" in out
    for name in ("parameters.csv", "parameters.parquet", "points.parquet", "observability.csv",
                 "calibration_views.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0



def test_tune_help_names_its_choices(capsys):
    # tune itself runs in the identify_rig workflow test (tests/test_workflow_config.py)
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(["tune", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--out", "--study-seed", "--evaluations", "--poses", "--duration", "--tracking-subjects"):
        assert flag in text
