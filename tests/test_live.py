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
