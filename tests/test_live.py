"""Live prediction's checks that need no finished run (the end-to-end test on a video is in
tests/test_workflow_e2e.py)."""

from types import SimpleNamespace

import pytest

from fingernail.io import DataError
from fingernail.live import ForceFeatures
from fingernail.live.sources import frames


def test_a_model_live_prediction_cannot_feed_is_named_with_the_reason():
    aam = SimpleNamespace(n_pixels=100)
    with pytest.raises(DataError, match=r"m\.npz: predicts from fixed_crop features; live prediction needs"):
        ForceFeatures(aam, {"features": "fixed_crop"}, "m.npz")
    with pytest.raises(DataError, match=r"was fitted on 80 pixels per channel, but the AAM has 100: use the AAM "
                                        r"of the model's variant \(aam/50_rgb.npz\)"):
        ForceFeatures(aam, {"features": "registered", "channel": "green", "n_pixels": 80, "aam": "aam/50_rgb.npz"},
                      "m.npz")


def test_a_missing_or_empty_source_is_named(tmp_path):
    with pytest.raises(DataError, match="no such video file, image directory or camera index"):
        next(frames(str(tmp_path / "nothing.avi")))
    with pytest.raises(DataError, match="no images"):
        next(frames(str(tmp_path)))
    (tmp_path / "junk.avi").write_bytes(b"not a video")
    with pytest.raises(DataError, match="OpenCV cannot open it as a video|no frames OpenCV can decode"):
        next(frames(str(tmp_path / "junk.avi")))


def test_the_search_lattice_option_takes_a_positive_count_or_all(capsys):
    from fingernail.live.cli import LIVE_SEARCH_PIXELS, parser

    base = ["--model", "m", "--source", "s"]
    assert parser().parse_args(base).search_pixels == LIVE_SEARCH_PIXELS
    assert parser().parse_args(base + ["--search-pixels", "800"]).search_pixels == 800
    assert parser().parse_args(base + ["--search-pixels", "all"]).search_pixels is None
    for bad in ("0", "-3", "abc"):
        with pytest.raises(SystemExit):
            parser().parse_args(base + ["--search-pixels", bad])
        assert f"expected a positive number of pixels or 'all', got '{bad}'" in capsys.readouterr().err
