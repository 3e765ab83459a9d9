"""Synthetic finger camera: the phenomena, asserted quantitatively."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.sim import (CameraParams, Perfusion, FingerPose, PoseParams, PoseProcess, RenderTruth,
                                        SubjectParams, make_subject, render)
from fingernail.acquisition.sim.camera import patch_to_aoi

SCALE = 0.5
CAM = CameraParams(frame_width=512, frame_height=384, finger_scale=SCALE)
# no noise, lighting drift or specular highlights: the colour the tissue gives back
QUIET = CameraParams(frame_width=512, frame_height=384, finger_scale=SCALE, read_noise_dn=0.0,
                     shot_dn_per_e=0.0, drift_amplitude=(0.0, 0.0), glare=False)


# these tests isolate the force response: no cardiac pulse, vasomotion, slow pooling or session
# drift (tests/test_camera_physiology.py covers those). They check the drawn maps' regions (the
# dissertation's figures, simulation.blanching: drawn); the default contact mechanics' pattern
# is tested in tests/test_mechanics.py
STILL = SubjectParams(cardiac_pulse=False, vasomotion=False, slow_pooling=False, session_drift=False,
                      blanching="drawn")


# every phenomenon holds for both colour models (simulation.colour): the fixed RGB palette and
# the tissue optics per LED
@pytest.fixture(scope="module", params=["fixed", "spectral"])
def index(request):
    return make_subject(5, "index", params=replace(STILL, spectral_colour=request.param == "spectral"), camera=CAM)


@pytest.fixture(scope="module")
def thumb(index):
    return make_subject(5, "thumb", params=index.params, camera=CAM)


def shot(subj, f=(0.0, 0.0, 0.0), pose=FingerPose(), led="white", seed=0, cam=QUIET, settled=True):
    f = np.asarray(f, float)
    perf = Perfusion.settled(subj, f) if settled else Perfusion.initial(subj)
    return render(subj, f, perf, pose, led, np.random.default_rng(seed), cam)


def region_mask(subj, name, cam=QUIET, thr=0.5):
    """Pixels (AOI) where colour map ``name`` is above ``thr`` of its peak, at FingerPose()."""
    cm = next(c for c in subj.colour_maps if c.name == name)
    shp = np.zeros(subj.patch_shape, np.float32)
    shp[cm.rows, cm.cols] = np.abs(cm.rgb[..., 1])
    shp /= shp.max()
    _, _, w, h = cam.window
    m = cv2.warpAffine(shp, patch_to_aoi(subj, FingerPose(), cam), (w, h), flags=cv2.INTER_NEAREST)
    return m > thr


def poly_mask(pts, shape, erode=0):
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round(pts * 16).astype(np.int32)], 1, shift=4)
    if erode:
        m = cv2.erode(m, np.ones((2 * erode + 1, 2 * erode + 1), np.uint8))
    return m.astype(bool)


# ----------------------------------------------------------------------------- interface

def test_render_returns_aoi_image_and_truth(index):
    img, t = shot(index, cam=CAM)
    assert img.shape == (384, 512, 3) and img.dtype == np.uint8
    assert isinstance(t, RenderTruth) and t.finger.shape[1] == 2 and t.nail.shape[1] == 2
    assert not np.allclose(t.nail[0], t.nail[-1])          # closed loop, first point not repeated
    img, _ = shot(index)
    img16, _ = shot(index, cam=CameraParams(**{**QUIET.__dict__, "bits": 16}))
    assert img16.dtype == np.uint16
    np.testing.assert_allclose(img16.astype(float) / 257.0, img.astype(float), atol=0.6)


def test_bad_arguments_are_rejected(index):
    with pytest.raises(ValueError, match="led"):
        shot(index, led="blue")
    with pytest.raises(ValueError, match="finger"):
        make_subject(1, "pinky", camera=CAM)
    with pytest.raises(ValueError, match="finger_scale"):
        shot(index, cam=CameraParams())
    with pytest.raises(ValueError, match="AOI"):
        shot(index, cam=CameraParams(**{**QUIET.__dict__, "aoi": (500, 0, 100, 100)}))


def test_aoi_is_a_window_of_the_full_frame(index):
    full, tf = shot(index)
    aoi = (100, 40, 300, 280)
    part, tp = shot(index, cam=CameraParams(**{**QUIET.__dict__, "aoi": aoi}))
    x0, y0, w, h = aoi
    np.testing.assert_array_equal(part, full[y0:y0 + h, x0:x0 + w])
    np.testing.assert_allclose(tp.nail, tf.nail - [x0, y0], atol=1e-9)


# ----------------------------------------------------------------------------- coloration

def test_distal_band_green_falls_with_fz_and_nail_saturates_while_skin_responds(index):
    band = region_mask(index, "z_nail_distal")
    skin = region_mask(index, "z_skin_distal") & (np.abs(shot(index)[0][..., 1].astype(float)) > 0)
    fz = np.array([0.0, -1, -2, -3, -4, -5, -6, -8, -10])
    g_nail, g_skin = [], []
    for f in fz:
        img, _ = shot(index, (0, 0, f))
        g_nail.append(img[..., 1][band].mean())
        g_skin.append(img[..., 1][skin].mean())
    g_nail, g_skin = np.array(g_nail), np.array(g_skin)
    # green rises with pressing magnitude, i.e. falls monotonically with signed Fz
    assert np.all(np.diff(g_nail[:7]) > 0) and np.all(np.diff(g_nail) > -0.05), g_nail
    rise_6, rise_6_10 = g_nail[6] - g_nail[0], g_nail[-1] - g_nail[6]
    assert rise_6 > 8.0                      # visible whitening (DN, 8 bit)
    assert rise_6_10 < 0.1 * rise_6          # nail saturated near 6 N
    s6, s6_10 = g_skin[6] - g_skin[0], g_skin[-1] - g_skin[6]
    assert s6 > 0 and s6_10 > 0.3 * s6       # skin still responding towards 10 N


def test_green_channel_responds_most(index):
    band = region_mask(index, "z_nail_distal")
    a, _ = shot(index)
    b, _ = shot(index, (0, 0, -6))
    d = (b[band].astype(float) - a[band]).mean(axis=0)
    assert d[1] > d[2] > d[0] >= 0


def lateral_asymmetry(subj, fx):
    """(+x half − −x half) of nail green, canonical lateral axis, relative to zero force."""
    out = []
    for f in (0.0, fx):
        img, t = shot(subj, (f, 0, 0))
        m = poly_mask(t.nail, img.shape[:2], erode=3)
        yy, xx = np.nonzero(m)
        c = t.nail.mean(axis=0)
        lat = np.array([np.cos(subj.ref_angle_rad), np.sin(subj.ref_angle_rad)])  # canonical +x in the image
        side = (xx - c[0]) * lat[0] + (yy - c[1]) * lat[1]
        g = img[..., 1][yy, xx].astype(float)
        out.append(g[side > 0].mean() - g[side < 0].mean())
    return out[1] - out[0]


@pytest.mark.parametrize("finger", ["index", "thumb"])
def test_left_right_asymmetry_changes_sign_with_fx(finger, index, thumb):
    subj = index if finger == "index" else thumb
    plus, minus = lateral_asymmetry(subj, 3.0), lateral_asymmetry(subj, -3.0)
    assert plus > 2.0 and minus < -2.0, (plus, minus)


def test_fy_gives_opposing_distal_and_middle_bands(index):
    a, t = shot(index)
    band = region_mask(index, "z_nail_distal")
    cm = next(c for c in index.colour_maps if c.name == "y_bands")
    shp = np.zeros(index.patch_shape, np.float32)
    shp[cm.rows, cm.cols] = cm.rgb[..., 1]
    w = cv2.warpAffine(shp, patch_to_aoi(index, FingerPose(), QUIET), a.shape[1::-1], flags=cv2.INTER_NEAREST)
    distal, middle = w > 0.5 * w.max(), w < 0.5 * w.min()
    b, _ = shot(index, (0, 3, 0))
    d = b[..., 1].astype(float) - a[..., 1]
    assert d[distal].mean() > 1.5 and d[middle].mean() < -1.5
    c, _ = shot(index, (0, -3, 0))
    d = c[..., 1].astype(float) - a[..., 1]
    assert d[distal].mean() < -1.5 and d[middle].mean() > 1.5
    assert band.any()


def test_green_led_image_is_essentially_green(index):
    """Under the 525 nm LED red and blue see only the sensor's cross-talk with the LED's band,
    across which the tissue's reflectance barely changes: their ratio to green is a grey
    reflector's (from the spectra), and small."""
    from fingernail.acquisition.sim.optics import led_rgb
    img, t = shot(index, led="green")
    m = poly_mask(t.finger, img.shape[:2])
    r, g, b = (img[..., k][m].mean() for k in range(3))
    if not index.params.spectral_colour:      # the fixed model: a per-channel multiplier
        assert r < 0.12 * g and b < 0.25 * g and g > 60
        return
    grey = led_rgb("green")
    assert grey[0] < 0.1 and grey[2] < 0.3 and g > 40
    assert r / g == pytest.approx(grey[0], rel=0.3) and b / g == pytest.approx(grey[2], rel=0.3)


def test_colour_lags_force_and_settles(index):
    band = region_mask(index, "z_nail_distal")
    f = np.array([0.0, 0.0, -6.0])
    rest = shot(index)[0][..., 1][band].mean()
    settled = shot(index, f)[0][..., 1][band].mean()
    early = Perfusion.initial(index).advance(np.tile(f, (50, 1)), 0.001)     # 50 ms at 1 kHz
    img, _ = render(index, f, early, FingerPose(), "white", np.random.default_rng(0), QUIET)
    g_early = img[..., 1][band].mean()
    assert rest + 1 < g_early < settled - 1


# ----------------------------------------------------------------------------- geometry

def nail_offsets(t: RenderTruth, subj) -> np.ndarray:
    """Nail centroid relative to the finger edges, in canonical (lateral, distal) px."""
    a = subj.ref_angle_rad
    lat, dist = np.array([np.cos(a), np.sin(a)]), np.array([np.sin(a), -np.cos(a)])
    nail = t.nail.mean(axis=0)
    fu, fv = t.finger @ lat, t.finger @ dist
    v0 = nail @ dist
    m = len(t.finger) // 2
    left = np.interp(v0, fv[:m][np.argsort(fv[:m])], fu[:m][np.argsort(fv[:m])])
    right = np.interp(v0, fv[m:][np.argsort(fv[m:])], fu[m:][np.argsort(fv[m:])])
    return np.array([nail @ lat - 0.5 * (left + right), fv.max() - v0])   # (lateral, tip − nail)


@pytest.mark.parametrize("finger", ["index", "thumb"])
def test_nail_moves_relative_to_finger_edges(finger, index, thumb):
    subj = index if finger == "index" else thumb
    o0 = nail_offsets(shot(subj)[1], subj)
    ox = nail_offsets(shot(subj, (3, 0, 0))[1], subj) - o0
    oy = nail_offsets(shot(subj, (0, 3, 0))[1], subj) - o0
    # +Fx: nail towards +lateral; +Fy: nail distally (closer to the tip). A few px at paper scale.
    assert 1.0 * SCALE < ox[0] < 6.0 * SCALE and abs(ox[1]) < 0.3 * ox[0]
    assert 1.0 * SCALE < -oy[1] < 6.0 * SCALE and abs(oy[0]) < 0.3 * abs(oy[1])
    assert nail_offsets(shot(subj, (-3, 0, 0))[1], subj)[0] - o0[0] < -1.0 * SCALE


def test_distal_finger_widens_under_normal_force(index):
    def width_near_tip(t):
        y = t.nail[:, 1].min() + 3           # just proximal of the distal nail end
        m = len(t.finger) // 2
        xl = np.interp(y, *zip(*sorted(zip(t.finger[:m, 1], t.finger[:m, 0]))))
        xr = np.interp(y, *zip(*sorted(zip(t.finger[m:, 1], t.finger[m:, 0]))))
        return xr - xl
    w0, w6 = width_near_tip(shot(index)[1]), width_near_tip(shot(index, (0, 0, -6))[1])
    assert 1.0 * SCALE < w6 - w0 < 10 * SCALE


def test_orientation_index_up_thumb_left(index, thumb):
    for subj, axis in ((index, 1), (thumb, 0)):
        img, t = shot(subj)
        ends = t.finger[[0, -1]].mean(axis=0)
        tip_coord = t.finger[:, axis].min()
        assert ends[axis] - tip_coord > 80 * SCALE           # distal = −y (index) / −x (thumb)
        g = img[..., 1].astype(float)
        prof = g.mean(axis=axis)                              # finger reaches the proximal frame edge
        assert prof[-5:].mean() > 3 * prof[:5].mean()


def sample_bilinear(img, x, y):
    return cv2.remap(img, x.astype(np.float32), y.astype(np.float32), cv2.INTER_LINEAR)


def edge_offsets(img, pts, closed):
    # colour edge strength: root of the summed squared gradients of R, G and B
    g = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.7)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8
    mag = np.sqrt((gx ** 2 + gy ** 2).sum(axis=2))
    nxt = np.roll(pts, -1, axis=0) if closed else np.vstack([pts[1:], 2 * pts[-1] - pts[-2]])
    prv = np.roll(pts, 1, axis=0) if closed else np.vstack([2 * pts[0] - pts[1], pts[:-1]])
    tan = nxt - prv
    nrm = np.column_stack([-tan[:, 1], tan[:, 0]]) / np.linalg.norm(tan, axis=1)[:, None]
    s = np.linspace(-3, 3, 49)
    X = pts[:, 0:1] + s[None, :] * nrm[:, 0:1]
    Y = pts[:, 1:2] + s[None, :] * nrm[:, 1:2]
    prof = sample_bilinear(mag, X, Y)
    # gradient peaks: local maxima of at least a third of the strongest edge within ±3 px
    # (the white free margin can put a second, stronger edge 2–3 px beyond the nail contour)
    peak = np.zeros_like(prof, bool)
    peak[:, 1:-1] = (prof[:, 1:-1] >= prof[:, :-2]) & (prof[:, 1:-1] > prof[:, 2:])
    peak &= prof >= prof.max(axis=1, keepdims=True) / 3
    dist = np.where(peak, np.abs(s)[None, :], np.inf)
    return s[np.argmin(dist, axis=1)]


@pytest.mark.parametrize("finger,force,pose", [
    ("index", (0, 0, 0), FingerPose()),
    ("index", (2.5, -2, -6), FingerPose(3.3, -2.1, 0.02, 1.015)),
    ("thumb", (-2, 2.5, -4), FingerPose(-1.7, 2.6, -0.025, 0.985)),
])
def test_truth_contours_lie_on_rendered_edges(finger, force, pose, index, thumb):
    subj = index if finger == "index" else thumb
    img, t = shot(subj, force, pose)
    for pts, closed in ((t.nail, True), (t.finger, False)):
        off = np.abs(edge_offsets(img, pts, closed))
        assert np.median(off) <= 0.5 and np.percentile(off, 90) <= 1.0, (closed, np.percentile(off, [50, 90, 99]))


# ----------------------------------------------------------------------------- noise, determinism, subjects

def test_noise_matches_configured_level(index):
    clean, _ = shot(index, cam=CameraParams(**{**CAM.__dict__, "read_noise_dn": 0.0, "shot_dn_per_e": 0.0}))
    a, _ = shot(index, cam=CAM, seed=1)
    b, _ = shot(index, cam=CAM, seed=2)
    d = a.astype(float) - b
    I = clean.astype(float)
    for lo, hi in ((0, 20), (40, 90), (90, 150), (150, 256)):
        m = (I >= lo) & (I < hi) & (I > 3) & (I < 250)
        if m.sum() < 3000:
            continue
        expected = CAM.read_noise_dn ** 2 + CAM.shot_dn_per_e * I[m].mean() + 1 / 12   # + quantisation
        measured = d[m].var() / 2
        assert measured == pytest.approx(expected, rel=0.12), (lo, hi)
    bright = I >= np.percentile(I[I > 3], 99)                # the finger's brightest 1 %
    assert 1.0 < np.sqrt(d[bright].var() / 2) < 4.0     # "a few grey levels"


def digest(img):
    return hashlib.sha256(img.tobytes()).hexdigest()


def test_same_seed_gives_byte_identical_image():
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)
    imgs = []
    for _ in range(2):
        s = make_subject(np.random.SeedSequence(42, spawn_key=(3,)), "thumb", camera=cam)
        imgs.append(render(s, np.array([1.0, -0.5, -3.0]), Perfusion.settled(s, [1, -0.5, -3]),
                           FingerPose(1, 2, 0.01, 1.0), "white", np.random.default_rng(9), cam, t_s=12.0)[0])
    assert digest(imgs[0]) == digest(imgs[1])
    other = render(s, np.array([1.0, -0.5, -3.0]), Perfusion.settled(s, [1, -0.5, -3]),
                   FingerPose(1, 2, 0.01, 1.0), "white", np.random.default_rng(10), cam, t_s=12.0)[0]
    assert digest(other) != digest(imgs[0])


def test_sixteen_distinct_subjects_and_index_thumb_same_person():
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.25)
    subs = [make_subject(s, "index", camera=cam) for s in range(16)]
    keys = {(round(s.info["finger_width_mm"], 3), round(s.info["nail_length_px"], 3), round(s.info["melanin"], 4))
            for s in subs}
    assert len(keys) == 16
    imgs = [render(s, np.zeros(3), Perfusion.initial(s), FingerPose(), "white", np.random.default_rng(0), cam)[0]
            for s in subs]
    assert len({digest(i) for i in imgs}) == 16
    a, b = (make_subject(np.random.SeedSequence(42, spawn_key=(k,)), "index", camera=cam) for k in (0, 1))
    assert a.info != b.info and a.restraint["texture_seed"] != b.restraint["texture_seed"]
    th = make_subject(3, "thumb", camera=cam)
    assert th.info["melanin"] == subs[3].info["melanin"]                     # same skin
    assert th.info["finger_width_mm"] > subs[3].info["finger_width_mm"]       # thumbs are wider


def test_lighting_drifts_slowly():
    cam = CAM
    g = np.array([cam.lighting_gain(t) for t in np.linspace(0, 3600, 721)])
    assert 0.003 < g.max() - g.min() < 0.05
    assert np.abs(np.diff(g)).max() < 0.001          # per 5 s


# ----------------------------------------------------------------------------- perfusion and pose

def test_perfusion_first_order_lag(index):
    p0 = Perfusion.initial(index)
    assert np.all((0.1 <= p0.tau_s) & (p0.tau_s <= 0.4))
    f = np.array([1.0, -2.0, -6.0])
    tau = p0.tau_s
    p = p0.advance(f, float(tau[0]))
    np.testing.assert_allclose(p.force_eff_N[0], f * (1 - np.exp(-1)), rtol=1e-9)
    trace = np.random.default_rng(3).normal(0, 2, (1000, 3))
    batch = p0.advance(trace, 0.001)
    seq = p0
    for k in range(0, 1000, 250):
        seq = seq.advance(trace[k:k + 250], 0.001)
    np.testing.assert_allclose(batch.force_eff_N, seq.force_eff_N, rtol=1e-9, atol=1e-12)
    held = p0.advance(np.tile(f, (400, 1)), 0.001)
    np.testing.assert_allclose(held.force_eff_N, p0.advance(f, 0.4).force_eff_N, rtol=1e-9)
    with pytest.raises(ValueError):
        p0.advance(np.zeros((4, 2)), 0.001)


def test_pose_process_drifts_within_limits_and_jumps():
    pp = PoseProcess(np.random.default_rng(1), PoseParams(jump_rate_per_s=1 / 60))
    poses, jumps = zip(*(pp.step(0.5) for _ in range(4000)))
    tx = np.array([p.tx_px for p in poses]); th = np.array([p.theta_rad for p in poses])
    sc = np.array([p.scale for p in poses])
    assert np.abs(tx).max() <= 10 and np.abs(th).max() < np.deg2rad(2) and np.abs(sc - 1).max() < 0.02
    assert 15 < sum(jumps) < 55                       # ≈ 2000 s / 60 s
    steps = np.abs(np.diff(tx))
    j = np.array(jumps[1:])
    assert np.median(steps[~j]) < 0.2 < np.median(steps[j])
    a = PoseProcess(np.random.default_rng(7)); b = PoseProcess(np.random.default_rng(7))
    assert [a.step(1.0) for _ in range(5)] == [b.step(1.0) for _ in range(5)]


def test_compose_equals_applying_both_poses(index):
    from fingernail.acquisition.sim.pose import compose, pose_matrix
    a, b = FingerPose(3.0, -2.0, 0.03, 1.01), FingerPose(-1.5, 4.0, -0.01, 0.99)
    c = tuple(index.ref_centre_xy)
    pts = np.array([[10.0, 20.0], [300.0, -40.0], [c[0], c[1]]])
    apply = lambda m, p: p @ m[:, :2].T + m[:, 2]  # noqa: E731
    np.testing.assert_allclose(apply(pose_matrix(compose(a, b), c), pts),
                               apply(pose_matrix(a, c), apply(pose_matrix(b, c), pts)), atol=1e-9)


def test_finger_motion_moves_the_nail_with_the_finger(index, thumb):
    assert abs(thumb.ref_angle_rad + np.pi / 2) < 0.1 and abs(index.ref_angle_rad) < 0.1
    from fingernail.acquisition.sim.pose import FingerMotionParams, finger_motion_pose
    ppm = index.px_per_mm
    # index points up: lateral → image +x, distal → image −y, towards the camera → larger
    p = finger_motion_pose(np.array([1e-3, 0, 0]), ppm, 0.0)
    assert p.tx_px == pytest.approx(ppm * 72 / 80, rel=1e-6) and abs(p.ty_px) < 1e-6  # nail 8 mm from the tip
    assert p.theta_rad == pytest.approx(np.arcsin(1 / 80))        # about the MCP, 8 cm proximal
    p = finger_motion_pose(np.array([0, 2e-3, 1.5e-3]), ppm, 0.0)
    assert p.ty_px == pytest.approx(-2 * ppm, rel=1e-6) and p.theta_rad == 0
    assert p.scale == pytest.approx(150 / 148.5)
    # the thumb points left in the image: distal → image −x
    q = finger_motion_pose(np.array([0, 1e-3, 0]), thumb.px_per_mm, -np.pi / 2)
    assert q.tx_px == pytest.approx(-thumb.px_per_mm, rel=1e-6) and abs(q.ty_px) < 1e-6
    assert finger_motion_pose(np.array([1e-3, 1e-3, 1e-3]), ppm, 0.0, FingerMotionParams(enabled=False)) == FingerPose()


# ----------------------------------------------------------------------------- optics options

def test_glare_is_on_by_default_and_adds_highlights(index):
    assert CameraParams().glare
    img, t = shot(index)
    g, _ = shot(index, cam=CameraParams(**{**QUIET.__dict__, "glare": True}))
    m = poly_mask(t.nail, img.shape[:2])
    d = g[m].astype(float).sum(axis=1) - img[m].astype(float).sum(axis=1)
    assert np.percentile(d, 99) > 60 and np.median(d) >= 0


def test_blur_softens_edges(index):
    sharp, _ = shot(index)
    soft, _ = shot(index, cam=CameraParams(**{**QUIET.__dict__, "blur_sigma_px": 1.2}))
    lap = lambda im: cv2.Laplacian(im[..., 1].astype(np.float32), cv2.CV_32F).var()
    assert lap(soft) < 0.6 * lap(sharp)
    assert abs(soft[..., 1].mean() - sharp[..., 1].mean()) < 1.0


def test_vignetting_is_mild_and_lighting_scales_the_image(index):
    from fingernail.acquisition.sim.camera import _illumination
    ill = _illumination(index, QUIET)
    h, w = ill.shape
    corners = ill[[0, 0, -1, -1], [0, -1, 0, -1]]
    assert 0.7 < corners.min() / ill[h // 2, w // 2] < 0.97
    cam = CameraParams(**{**QUIET.__dict__, "drift_amplitude": (0.02, 0.0), "drift_period_s": (400.0, 1.0)})
    a, _ = shot(index, cam=cam)
    b, _ = render(index, np.zeros(3), Perfusion.initial(index), FingerPose(), "white", np.random.default_rng(0), cam, t_s=100.0)
    m = a[..., 1] > 60
    assert b[..., 1][m].mean() / a[..., 1][m].mean() == pytest.approx(1.02, abs=0.004)


@settings(max_examples=8, deadline=None, derandomize=True)
@given(fx=st.floats(-3, 3), fy=st.floats(-3, 3), fz=st.floats(-10, 0), tx=st.floats(-8, 8), ty=st.floats(-8, 8),
       th=st.floats(-0.03, 0.03), sc=st.floats(0.98, 1.02))
def test_truth_follows_the_image_for_any_force_and_pose(index, fx, fy, fz, tx, ty, th, sc):
    # geometry, the same in both colour models, asserted on the fixed palette: with the optics'
    # stronger blanching one drawn force and pose put the nail's 90th-percentile edge offset
    # (where the image's gradient peaks, a colour matter) at 1.1 px
    if index.params.spectral_colour:
        index = make_subject(5, "index", params=replace(STILL, spectral_colour=False), camera=CAM)
    img, t = shot(index, (fx, fy, fz), FingerPose(tx, ty, th, sc))
    for pts, closed in ((t.nail, True), (t.finger, False)):
        off = np.abs(edge_offsets(img, pts, closed))
        assert np.median(off) <= 0.5 and np.percentile(off, 90) <= 1.0


def test_bilinear_sampling_equals_the_per_corner_definition():
    """Truth contours use _bilinear: each corner inside the field adds weight × value, outside
    corners add nothing (bit-for-bit the per-corner form)."""
    from fingernail.acquisition.sim.camera import _bilinear
    rng = np.random.default_rng(0)
    field2 = rng.standard_normal((30, 20, 2)).astype(np.float32)
    pts = np.vstack([rng.uniform(-2.5, 32.5, (3000, 2)), [[0.0, 0.0], [19.0, 29.0], [19.5, 3.0], [-1.0, -1.0]]])
    x0, y0 = np.floor(pts[:, 0]).astype(int), np.floor(pts[:, 1]).astype(int)
    fx, fy = (pts[:, 0] - x0)[:, None], (pts[:, 1] - y0)[:, None]
    expected = np.zeros((len(pts), 2))
    for dy, dx, w in ((0, 0, (1 - fx) * (1 - fy)), (0, 1, fx * (1 - fy)), (1, 0, (1 - fx) * fy), (1, 1, fx * fy)):
        xi, yi = x0 + dx, y0 + dy
        ok = (xi >= 0) & (xi < 20) & (yi >= 0) & (yi < 30)
        expected[ok] += w[ok] * field2[yi[ok], xi[ok]]
    got = _bilinear(field2, pts)
    np.testing.assert_array_equal(got, expected)
    assert np.all(got[-1] == 0.0) and np.any(expected[:-1] != 0.0)
    np.testing.assert_allclose(_bilinear(field2, np.array([[3.0, 4.0]]))[0], field2[4, 3])
