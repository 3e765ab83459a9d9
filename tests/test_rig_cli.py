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
    for flag in ("--subject", "--finger", "--led", "--grid", "--seed", "--out", "--aoi", "--force-fault"):
        assert flag in text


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
