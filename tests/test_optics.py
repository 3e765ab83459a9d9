"""Tissue optics of the simulated finger (fingernail.acquisition.sim.optics): reflectance
bounds, monotonic response to each absorber, the spectra's stated integrals, and the subject's
palette per LED."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.acquisition.sim import optics
from fingernail.acquisition.sim.camera import CameraParams
from fingernail.acquisition.sim.subject import SubjectParams, make_subject

SP = optics.load_spectra()
T = optics.TissueOptics()
LAM = SP.wavelength_nm


def at(nm: float, spectrum: np.ndarray) -> float:
    return float(np.interp(nm, LAM, spectrum))


def test_blood_absorption_has_prahls_values_and_isosbestic_points():
    # 2.303 · 53 236 cm⁻¹/M · 150 g/L / 64 500 g/mol at the 540 nm HbO2 peak
    assert at(540, SP.blood_oxy_per_cm) == pytest.approx(2.303 * 53236 * 150 / 64500, rel=1e-9)
    for nm in (500, 530, 570):     # near-isosbestic: oxygenation barely matters there
        assert at(nm, SP.blood_oxy_per_cm) == pytest.approx(at(nm, SP.blood_deoxy_per_cm), rel=0.05)
    # in the red deoxygenated blood absorbs ~10× more (what pulse oximetry uses)
    assert at(660, SP.blood_deoxy_per_cm) > 8 * at(660, SP.blood_oxy_per_cm)


def test_kubelka_munk_known_values_and_limits():
    # K/S = 2 μa / (¾ μs') = 0.5  ->  R = 1.5 − sqrt(1.25)
    assert optics.kubelka_munk(1.0, 16.0 / 3.0) == pytest.approx(1.5 - np.sqrt(1.25))
    assert optics.kubelka_munk(0.0, 10.0) == pytest.approx(1.0)
    assert optics.kubelka_munk(1e6, 1.0) < 1e-3
    below = np.linspace(0, 1, 5)
    assert np.allclose(optics.layer_over(0.0, 1.0, below), below)      # a clear layer changes nothing
    assert np.allclose(optics.layer_over(0.3, 0.0, below), 0.3)        # an opaque one hides the bed


def test_spectra_integrate_as_stated():
    # the camera is white-balanced for the white LED; under the green LED a perfect white keeps
    # its green and red and blue see only the sensor's cross-talk with the LED's band
    assert np.allclose(optics.led_rgb("white"), 1.0)
    g = optics.led_rgb("green")
    assert g[1] == pytest.approx(1.0) and g[0] < 0.1 and g[2] < 0.3
    assert np.allclose(optics.camera_rgb(np.full(LAM.size, 0.4), "white"), 0.4)
    # a reflectance that is zero outside 500–560 nm gives the green LED's image almost all of its green
    band = ((LAM >= 500) & (LAM <= 560)).astype(float)
    assert optics.camera_rgb(band, "green")[1] > 0.8
    assert np.all(SP.sensor >= 0) and np.all(SP.led["white"] >= 0) and np.all(SP.led["green"] >= 0)
    assert LAM[np.argmax(SP.led["green"])] == 525 and LAM[np.argmax(SP.led["white"])] == 450


compositions = st.fixed_dictionaries({
    "tone": st.floats(0.0, 1.0), "skin_blood": st.floats(0.0, 0.3), "bed_blood": st.floats(0.0, 0.4),
    "saturation": st.floats(0.0, 1.0), "change": st.floats(-2.0, 1.0)})


@settings(max_examples=60, deadline=None, derandomize=True)
@given(c=compositions)
def test_every_tissue_reflects_between_zero_and_one(c):
    t = replace(T, skin_blood_fraction=c["skin_blood"], bed_blood_fraction=c["bed_blood"], saturation=c["saturation"])
    for r in (optics.skin_reflectance(SP, t, c["tone"], c["change"]), optics.nail_reflectance(SP, t, 1.0, c["change"]),
              optics.lunula_reflectance(SP, t), optics.margin_reflectance(SP, t)):
        assert np.all(r >= 0) and np.all(r <= 1)
        for led in ("white", "green"):
            rgb = optics.camera_rgb(r, led)
            assert np.all(rgb >= 0) and np.all(rgb <= optics.led_rgb(led) + 1e-12)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(c=compositions, more=st.floats(0.01, 0.2))
def test_reflectance_falls_monotonically_with_each_absorber(c, more):
    t = replace(T, skin_blood_fraction=c["skin_blood"], saturation=c["saturation"])
    skin = optics.skin_reflectance(SP, t, c["tone"])
    # more blood, more melanin: less light back at every wavelength
    assert np.all(optics.skin_reflectance(SP, replace(t, skin_blood_fraction=c["skin_blood"] + more), c["tone"])
                  <= skin + 1e-12)
    if c["tone"] < 0.99:
        assert np.all(optics.skin_reflectance(SP, t, min(c["tone"] + more, 1.0)) <= skin + 1e-12)
    bed = optics.dermis_reflectance(SP, c["bed_blood"], c["saturation"])
    assert np.all(optics.dermis_reflectance(SP, c["bed_blood"] + more, c["saturation"]) <= bed + 1e-12)
    # deoxygenating the blood darkens the red (660 nm) where Hb absorbs far more than HbO2
    if c["bed_blood"] > 0.01 and c["saturation"] > 0.1:
        less_o2 = optics.dermis_reflectance(SP, c["bed_blood"], c["saturation"] - 0.1)
        assert at(660, less_o2) < at(660, bed)


@pytest.mark.parametrize("led", ["white", "green"])
def test_more_blood_lowers_the_green_the_camera_sees(led):
    for tissue in (lambda c: optics.nail_reflectance(SP, T, 1.0, c), lambda c: optics.skin_reflectance(SP, T, 0.3, c)):
        greens = [optics.camera_rgb(tissue(c), led)[1] for c in (0.9, 0.5, 0.0, -0.5, -1.0)]   # blood rising
        assert np.all(np.diff(greens) < 0), greens
    # blanching the nail bed whitens it most in green (the absorption peaks of HbO2 at 542/576 nm)
    rest = optics.camera_rgb(optics.nail_reflectance(SP, T), "white")
    pale = optics.camera_rgb(optics.nail_reflectance(SP, T, 1.0, 0.8), "white")
    rel = pale / rest - 1
    assert rel[1] > rel[0] and rel[1] > 0.3


def test_pooled_blood_is_mixed_at_its_own_saturation():
    assert optics.mixed_blood(0.1, 0.75, 1.0, 0.6) == (0.0, 0.75)
    b, s = optics.mixed_blood(0.1, 0.8, -1.0, 0.6)
    assert b == pytest.approx(0.2) and s == pytest.approx(0.7)


CAM = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)


def test_the_subject_has_a_palette_per_led_and_the_fixed_palette_keeps_the_anatomy():
    spectral = make_subject(3, "index", SubjectParams(spectral_colour=True), camera=CAM)
    fixed = make_subject(3, "index", SubjectParams(spectral_colour=False), camera=CAM)
    assert np.array_equal(spectral.alpha, fixed.alpha) and spectral.info == fixed.info
    assert fixed.base_led is None and set(spectral.base_led) == {"white", "green"}
    assert spectral.base is spectral.base_led["white"]
    nail = spectral.alpha > 0.99
    white, green = (spectral.base_led[led][nail].mean(axis=0) for led in ("white", "green"))
    assert white[0] > white[1] > 0.1                      # skin and nail bed are red above green
    grey = optics.led_rgb("green")
    assert green[0] / green[1] == pytest.approx(grey[0], rel=0.35)
    for cm in spectral.colour_maps:       # each region's blood change gives both LEDs' colour change
        assert set(cm.rgb_led) == {"white", "green"} and cm.blood.shape == cm.rgb.shape[:2]
        peak = np.unravel_index(np.argmax(np.abs(cm.blood)), cm.blood.shape)
        for led in ("white", "green"):     # blood removed (> 0) brightens green; pooled darkens it
            assert np.sign(cm.rgb_led[led][peak][1]) == np.sign(cm.blood[peak])


def test_the_configuration_chooses_the_colour_model():
    from fingernail.workflow.simulate import session_config
    fixed = session_config("S01", "index", "white", 1, {"colour": "fixed"})
    spectral = session_config("S01", "index", "white", 1, {})          # the default
    assert not fixed.subject_params.spectral_colour and spectral.subject_params.spectral_colour
