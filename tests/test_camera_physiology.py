"""Physiological nuisance of nail colour: cardiac pulse, vasomotion, slow pooling (hysteresis)."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.sim import CameraParams, Perfusion, FingerPose, SubjectParams, make_subject, render
from fingernail.acquisition.sim.camera import patch_to_aoi
from fingernail.acquisition.sim.perfusion import pulse_waveform

SCALE = 0.5
CAM = CameraParams(frame_width=512, frame_height=384, finger_scale=SCALE)
QUIET16 = CameraParams(frame_width=512, frame_height=384, finger_scale=SCALE, read_noise_dn=0.0,
                       shot_dn_per_e=0.0, drift_amplitude=(0.0, 0.0), bits=16)
# the physiology on the drawn maps' named regions, one effect at a time (session drift has its
# own test below; the contact mechanics' pattern is tested in tests/test_mechanics.py)
ALL = SubjectParams(blanching="drawn", session_drift=False)
PULSE_ONLY = replace(ALL, vasomotion=False, slow_pooling=False)
VASO_ONLY = replace(ALL, cardiac_pulse=False, slow_pooling=False)
SLOW_ONLY = replace(ALL, cardiac_pulse=False, vasomotion=False)
STILL = replace(ALL, cardiac_pulse=False, vasomotion=False, slow_pooling=False)


def nail_mask(subj, cam, erode=3):
    img, t = render(subj, np.zeros(3), Perfusion.initial(subj), FingerPose(), "white", np.random.default_rng(0), cam)
    m = np.zeros(img.shape[:2], np.uint8)
    cv2.fillPoly(m, [np.round(t.nail * 16).astype(np.int32)], 1, shift=4)
    return cv2.erode(m, np.ones((2 * erode + 1, 2 * erode + 1), np.uint8)).astype(bool)


def region_mask(subj, name, cam, thr=0.5):
    cm = next(c for c in subj.colour_maps if c.name == name)
    shp = np.zeros(subj.patch_shape, np.float32)
    shp[cm.rows, cm.cols] = np.abs(cm.rgb[..., 1])
    shp /= shp.max()
    _, _, w, h = cam.window
    return cv2.warpAffine(shp, patch_to_aoi(subj, FingerPose(), cam), (w, h), flags=cv2.INTER_NEAREST) > thr


def channel_means(subj, mask, times, f=(0.0, 0.0, 0.0), cam=CAM, seed=1):
    f = np.asarray(f, float)
    perf = Perfusion.settled(subj, f)
    rng = np.random.default_rng(seed)
    out = np.empty((len(times), 3))
    for i, t in enumerate(times):
        img, _ = render(subj, f, perf, FingerPose(), "white", rng, cam, t_s=float(t))
        out[i] = img[mask].reshape(-1, 3).mean(axis=0)
    return out


def amplitude_at(x, fs, f0):
    """Amplitude of the sinusoid at ``f0`` in ``x`` (Hann-windowed DFT, coherent gain removed)."""
    n = len(x)
    w = np.hanning(n)
    t = np.arange(n) / fs
    return 2 * np.abs(np.sum(w * (x - x.mean()) * np.exp(-2j * np.pi * f0 * t))) / w.sum()


# ----------------------------------------------------------------------------- cardiac pulse

@pytest.fixture(scope="module")
def pulsing():
    return make_subject(11, "index", params=PULSE_ONLY, camera=CAM)


def test_nail_green_has_its_spectral_peak_at_the_subjects_heart_rate(pulsing):
    ph = pulsing.physio
    fs, dur = 15.0, 40.0
    times = np.arange(int(fs * dur)) / fs
    m = nail_mask(pulsing, CAM)
    rgb = channel_means(pulsing, m, times)
    g = rgb[:, 1] - rgb[:, 1].mean()
    spec = np.abs(np.fft.rfft(g * np.hanning(len(g))))
    freq = np.fft.rfftfreq(len(g), 1 / fs)
    band = (freq > 0.6) & (freq < 3.0)
    f_peak = freq[band][np.argmax(spec[band])]
    assert 55 / 60 <= ph.heart_rate_hz <= 85 / 60
    assert abs(f_peak - ph.heart_rate_hz) <= 0.05, (f_peak, ph.heart_rate_hz)
    # modulation depth: relative nail green = −β v(t) with v the drawn PPG signal (≈1 % peak to
    # peak) and β the mean perfused fraction under the mask (lunula, folds dilute it a little)
    v = ph.pulse(times)
    beta = -np.dot(g / rgb[:, 1].mean(), v) / np.dot(v, v)
    assert 0.6 < beta < 1.05, beta
    assert 0.005 <= ph.pulse_ptp <= 0.015
    # weaker in red and blue (relative to each channel's level), as configured
    rel = [amplitude_at(rgb[:, c], fs, ph.heart_rate_hz) / rgb[:, c].mean() for c in range(3)]
    assert rel[0] / rel[1] == pytest.approx(ph.pulse_rgb[0], abs=0.12)
    assert rel[2] / rel[1] == pytest.approx(ph.pulse_rgb[2], abs=0.12)
    assert rel[0] < rel[2] < rel[1]


def test_more_blood_in_systole_darkens_the_nail(pulsing):
    ph = pulsing.physio
    m = nail_mask(pulsing, QUIET16)
    t = np.linspace(0, 3, 181)
    g = channel_means(pulsing, m, t, cam=QUIET16)[:, 1]
    v = ph.pulse(t)
    assert np.corrcoef(g, v)[0, 1] < -0.99


def test_heart_rate_varies_slightly_and_subjects_differ():
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)
    hr = []
    for s in range(16):
        ph = make_subject(s, "index", camera=cam).physio
        hr.append(ph.heart_rate_hz * 60)
        t = np.linspace(0, 300, 30001)
        inst = np.gradient(ph.cardiac_phase(t), t) / (2 * np.pi) * 60       # bpm
        spread = inst.max() / inst.min() - 1
        assert 0.02 < spread < 2.2 * (ph.hrv_amp.sum()) + 1e-9            # slight variability only
        assert abs(inst.mean() - hr[-1]) < 0.5
    hr = np.array(hr)
    assert hr.min() >= 55 and hr.max() <= 85 and np.ptp(hr) > 10
    th = make_subject(3, "thumb", camera=cam).physio
    assert th.heart_rate_hz == make_subject(3, "index", camera=cam).physio.heart_rate_hz   # one person, one heart


def test_pulse_waveform_is_a_zero_mean_unit_ppg_beat():
    u = np.arange(1000) / 1000
    p = pulse_waveform(u)
    assert abs(p.mean()) < 1e-9 and np.ptp(p) == pytest.approx(1.0, abs=1e-3)
    assert 0.1 < u[np.argmax(p)] < 0.2          # fast systolic upstroke, slower diastolic decay
    np.testing.assert_allclose(pulse_waveform(u + 3.0), p, atol=1e-9)


def test_pulse_is_weaker_where_pressing_has_blanched_the_nail(pulsing):
    band = region_mask(pulsing, "z_nail_distal", QUIET16)
    times = np.linspace(0, 2.0 / pulsing.physio.heart_rate_hz, 60)
    rest = channel_means(pulsing, band, times, cam=QUIET16)[:, 1]
    pressed = channel_means(pulsing, band, times, f=(0, 0, -6), cam=QUIET16)[:, 1]
    a_rest, a_pressed = np.ptp(rest) / rest.mean(), np.ptp(pressed) / pressed.mean()
    assert a_pressed < 0.6 * a_rest, (a_rest, a_pressed)
    assert a_pressed > 0                        # reduced, not removed


# ----------------------------------------------------------------------------- vasomotion

def test_vasomotion_lies_in_its_band_with_the_drawn_amplitude():
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)
    for seed in range(6):
        s = make_subject(seed, "index", params=VASO_ONLY, camera=cam)
        ph = s.physio
        assert np.all((ph.vaso_freq_hz >= 0.01) & (ph.vaso_freq_hz <= 0.1))
        t = np.arange(0, 4000.0, 0.5)
        v = ph.vasomotion(t)                                   # (2, n)
        assert np.allclose(ph.pulse(t), 0.0)
        for g in range(2):
            rms = np.sqrt(np.sum(ph.vaso_amp[g] ** 2) / 2)
            lo, hi = ALL.vasomotion_rms_range
            assert lo - 1e-12 <= rms <= hi * ALL.vasomotion_skin_ratio + 1e-12
            assert v[g].std() == pytest.approx(rms, rel=0.1)
            spec = np.abs(np.fft.rfft(v[g] * np.hanning(len(t)))) ** 2
            f = np.fft.rfftfreq(len(t), 0.5)
            inband = spec[(f >= 0.008) & (f <= 0.12)].sum() / spec.sum()
            assert inband > 0.99
        np.testing.assert_allclose(ph.blood_signal(123.0), v[:, 246])


def test_vasomotion_changes_the_rendered_nail_by_a_few_percent_over_minutes():
    s = make_subject(2, "index", params=VASO_ONLY, camera=CAM)
    m = nail_mask(s, QUIET16)
    times = np.arange(0, 1200.0, 4.0)
    g = channel_means(s, m, times, cam=QUIET16)[:, 1]
    rel = g / g.mean() - 1
    expect = np.sqrt(np.sum(s.physio.vaso_amp[0] ** 2) / 2)
    # the rendered relative change follows the nail-bed signal (diluted by the lunula / folds)
    assert 0.4 * expect < rel.std() < 1.1 * expect, (rel.std(), expect)
    assert np.abs(np.diff(rel)).max() < 0.6 * np.ptp(rel)      # slow: no jumps between 4-s frames


def test_switches_remove_the_effects_and_keep_the_anatomy():
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25, read_noise_dn=0.0,
                       shot_dn_per_e=0.0, drift_amplitude=(0.0, 0.0))
    still = make_subject(4, "index", params=STILL, camera=cam)
    full = make_subject(4, "index", params=ALL, camera=cam)
    assert still.info == full.info and np.array_equal(still.base, full.base)
    assert still.physio.heart_rate_hz == full.physio.heart_rate_hz       # same draws, amplitudes zeroed
    assert np.all(still.slow_weight == 0) and np.all(full.slow_weight > 0)
    shots = lambda s, t: render(s, np.zeros(3), Perfusion.initial(s), FingerPose(), "white", np.random.default_rng(0),
                                cam, t_s=t)[0]
    assert np.array_equal(shots(still, 0.0), shots(still, 37.3))
    assert not np.array_equal(shots(full, 0.0), shots(full, 37.3))


def test_same_seed_and_time_give_identical_images_with_physiology():
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)
    digests = []
    for _ in range(2):
        s = make_subject(np.random.SeedSequence(42, spawn_key=(3,)), "index", camera=cam)
        p = Perfusion.initial(s).advance(np.tile([0.5, 0.0, -3.0], (300, 1)), 0.01)
        img, t = render(s, np.array([0.5, 0.0, -3.0]), p, FingerPose(), "white", np.random.default_rng(9), cam, t_s=12.34)
        digests.append(hashlib.sha256(img.tobytes()).hexdigest())
    assert digests[0] == digests[1]
    assert t.flags["blood_nail"] == pytest.approx(float(s.physio.blood_signal(12.34)[0]))


# ----------------------------------------------------------------------------- slow pooling

@pytest.fixture(scope="module")
def pooling():
    return make_subject(8, "index", params=SLOW_ONLY, camera=CAM)


def test_perfusion_step_response_has_fast_and_slow_parts(pooling):
    p0 = Perfusion.initial(pooling)
    k, tf, ts = p0.slow_weight[0], p0.tau_s[0], p0.slow_tau_s[0]
    assert ALL.slow_weight_range[0] <= k <= ALL.slow_weight_range[1]
    assert 4.0 <= ts <= 40.0 and np.all(p0.slow_tau_s > 10 * p0.tau_s)
    f = np.array([1.0, -2.0, -6.0])
    for t in (0.1, 1.0, 5.0, 20.0):
        got = p0.advance(np.tile(f, (int(round(t * 1000)), 1)), 0.001).colour_force_N[0]
        want = f * ((1 - k) * (1 - np.exp(-t / tf)) + k * (1 - np.exp(-t / ts)))
        np.testing.assert_allclose(got, want, rtol=1e-9)
    # batch == piecewise, and a long hold reaches Perfusion.settled
    trace = np.random.default_rng(3).normal(0, 2, (2000, 3))
    seq = p0
    for i in range(0, 2000, 500):
        seq = seq.advance(trace[i:i + 500], 0.001)
    np.testing.assert_allclose(p0.advance(trace, 0.001).colour_force_N, seq.colour_force_N, rtol=1e-9, atol=1e-12)
    held = p0.advance(f, 30 * float(p0.slow_tau_s.max()))
    np.testing.assert_allclose(held.colour_force_N, Perfusion.settled(pooling, f).colour_force_N, atol=1e-9)


def test_same_force_from_two_histories_differs_and_decays_with_the_slow_time_constant(pooling):
    band = region_mask(pooling, "z_nail_distal", QUIET16)
    f = np.array([0.0, 0.0, -4.0])
    ts = float(pooling.slow_tau_s[0])
    rest = Perfusion.initial(pooling)                                       # A: unloaded before
    hard = Perfusion.initial(pooling).advance(np.array([0.0, 0.0, -8.0]), 120.0)  # B: pressed 8 N for 2 min

    def green(p, hold):
        p = p.advance(f, hold)
        img, _ = render(pooling, f, p, FingerPose(), "white", np.random.default_rng(0), QUIET16)
        return img[..., 1][band].astype(float).mean() / 257.0

    d1 = green(hard, 2.0) - green(rest, 2.0)          # fast lag long settled (≥ 5 τ_fast)
    d2 = green(hard, 2.0 + ts) - green(rest, 2.0 + ts)
    d3 = green(hard, 2.0 + 8 * ts) - green(rest, 2.0 + 8 * ts)
    assert 0.5 < d1 < 10.0, d1                             # the harder history is still whiter
    assert d2 / d1 == pytest.approx(np.exp(-1.0), abs=0.08), (d1, d2)
    assert abs(d3) < 0.02 * d1
    # without slow pooling both histories give the same colour once the fast lag settles
    still = replace(rest, slow_weight=np.zeros(2)), replace(hard, slow_weight=np.zeros(2))
    assert abs(green(still[1], 2.0) - green(still[0], 2.0)) < 0.02 * d1   # the fast lag's e^(-2 s/τ) remains


@settings(max_examples=25, deadline=None, derandomize=True)
@given(n=st.integers(1, 400), cut=st.floats(0.0, 1.0), dt=st.floats(1e-4, 0.05), seed=st.integers(0, 10 ** 6))
def test_perfusion_is_split_invariant_and_bounded_by_its_inputs(pooling, n, cut, dt, seed):
    rng = np.random.default_rng(seed)
    trace = rng.uniform(-8, 3, (n, 3))
    p0 = Perfusion.settled(pooling, trace[0])
    k = int(cut * n)
    whole = p0.advance(trace, dt)
    parts = p0.advance(trace[:k], dt).advance(trace[k:], dt)
    np.testing.assert_allclose(whole.colour_force_N, parts.colour_force_N, rtol=1e-9, atol=1e-12)
    # every filter output is a convex combination of its start state and the inputs
    cf = whole.colour_force_N
    assert np.all(cf >= trace.min(axis=0) - 1e-9) and np.all(cf <= trace.max(axis=0) + 1e-9)


def test_session_drift_whitens_the_nail_slowly_and_changes_nothing_else():
    """Cold-induced vasoconstriction over the session: the nail's green rises by the drawn
    amplitude, 63 % of the way after one time constant; the anatomy, pulse and vasomotion draws
    are those of the subject without it."""
    drifting = make_subject(8, "index", replace(STILL, session_drift=True), camera=QUIET16)
    still = make_subject(8, "index", STILL, camera=QUIET16)
    ph = drifting.physio
    assert 0.01 <= ph.drift_amp <= 0.04 and 900 <= ph.drift_tau_s <= 2700
    assert still.physio.drift_amp == 0.0
    for name in ("heart_rate_hz", "pulse_phase_rad", "hrv_amp", "vaso_amp", "vaso_freq_hz", "vaso_phase_rad"):
        assert np.array_equal(getattr(ph, name), getattr(still.physio, name)), name
    assert np.array_equal(drifting.base, still.base)
    assert ph.drift(0.0) == 0.0 and ph.drift(ph.drift_tau_s) == pytest.approx(-ph.drift_amp * (1 - np.exp(-1)))
    m = nail_mask(drifting, QUIET16)

    def green(t_s):
        img, _ = render(drifting, np.zeros(3), Perfusion.initial(drifting), FingerPose(), "white",
                        np.random.default_rng(0), QUIET16, t_s=t_s)
        return img[..., 1][m].astype(float).mean()

    g0, g_tau, g_end = green(0.0), green(ph.drift_tau_s), green(20 * ph.drift_tau_s)
    # v = −a: green × (1 + a · perfused fraction) where blood remains (the perfused nail bed ≈ 1)
    assert g_end / g0 - 1 == pytest.approx(ph.drift_amp, rel=0.25)
    assert (g_tau - g0) / (g_end - g0) == pytest.approx(1 - np.exp(-1), abs=0.03)
