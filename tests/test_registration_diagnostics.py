"""Where a registration loses accuracy (fingernail.study.registration_diagnostics): regions,
force bins and the measures by them."""

import numpy as np
import pytest


def test_diagnostics_regions_bins_and_measures():
    from fingernail.study.registration_diagnostics import diagnose, force_bins, landmark_regions, pixel_regions

    regions = landmark_regions(30, 45)
    assert regions[15] == "fingertip" and regions[0] == "finger side" and regions[29] == "finger side"
    assert regions[30] == "nail distal" and regions[30 + 22] == "nail proximal" and regions[30 + 11] == "nail side"
    assert {r: int((regions == r).sum()) for r in set(regions)} == {
        "finger side": 20, "fingertip": 10, "nail distal": 11, "nail side": 22, "nail proximal": 12}
    # a square nail loop starting at its distal (top) point; pixels inside are the nail bed
    t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    nail = np.column_stack([10 + 4 * np.sin(t), 10 - 4 * np.cos(t)])
    shape = np.vstack([np.zeros((3, 2)), nail])
    px = np.array([[10.0, 7.0], [10.0, 13.0], [10.0, 2.0], [20.0, 10.0]])
    assert pixel_regions(shape, px, 3).tolist() == ["nail: distal", "nail: proximal", "skin: distal", "skin: side"]
    fz, direction = force_bins(np.array([[0.0, 0.0, -0.5], [2.0, 0.1, -3.0], [0.0, -1.0, -5.0], [0.1, 0.2, -1.5]]))
    assert fz.tolist() == ["0–1 N", "2–4 N", "≥ 4 N", "1–2 N"] and direction.tolist() == ["", "+x", "-y", ""]
    n = 4
    signed = np.zeros((n, 75))
    signed[:, 30] = 2.0           # the distal point 2 px outside in every image
    table = diagnose(np.array([[0, 0, -0.5], [2, 0, -3], [0, -1, -5], [0, 0, -1.5]], float), np.array([1, 2, 3, 4.0]),
                     np.array([5.0, 1.0]), np.array(["nail: distal", "skin: side"], object), 30, 45, signed)
    get = lambda by, g, m: table[(table["by"] == by) & (table["group"] == g) & (table["measure"] == m)]["value"].item()
    assert get("contour region", "nail distal", "signed_mean_px") == pytest.approx(2.0 / 11)
    assert get("contour region", "nail side", "signed_rms_px") == 0.0
    assert get("texture region", "nail: distal", "kernel_error") == 5.0
    assert get("|Fz|", "≥ 4 N", "kernel_error") == 3.0 and get("shear direction", "+x", "landmark_rms_px") > 0
