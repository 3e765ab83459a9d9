"""AAM build, search, initialisation, texture sampling and model I/O (§3.4.3–3.4.6)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.aam import (AAM, CHANNELS, FORMAT_VERSION, AAMParams, Pose,
                            build_aam, fit, initialise, sample_texture)
from fingernail.aam.appearance import shape_weight
from fingernail.aam.shape import similarity_fit
from fingernail.aam.texture import to_channels
from fingernail.io.errors import DataError
from fingernail.registration.textures import sample_textures, select_channel
from test_aam_synthetic import (clicks_from, landmark_rms, render_finger, smooth_landmarks,
                                training_set)

H, W, R = 150, 130, 22.0


@pytest.fixture(scope="module")
def data():
    return training_set(8, H, W, seed=0, R=R)


@pytest.fixture(scope="module")
def model(data):
    imgs, lms, _ = data
    return build_aam(imgs, lms, "rgb")


def held_out(n, seed, h=H, w=W):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        pose = (w / 2 + rng.uniform(-4, 4), 0.32 * h + rng.uniform(-4, 4),
                rng.uniform(-0.08, 0.08), rng.uniform(0.95, 1.05))
        img, f, nc = render_finger(h, w, pose, R, (rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5)),
                                   rng.uniform(-1, 1), rng)
        out.append((img, f, nc))
    return out


def displaced_pose(model, true_lm, rng, px=10.0, deg=5.0, pct=5.0):
    q = similarity_fit(model.mean_shape, true_lm)
    phi = rng.uniform(0, 2 * np.pi)
    return Pose(q[2] + px * np.cos(phi), q[3] + px * np.sin(phi),
                float(np.arctan2(q[1], q[0])) + rng.choice([-1, 1]) * np.deg2rad(deg),
                float(np.hypot(q[0], q[1])) * (1 + rng.choice([-1, 1]) * pct / 100))


def test_model_structure(model):
    assert model.n_landmarks == 75 and model.n_finger == 30
    assert len(model.levels) == 4
    px = [lv.frame.n_pixels for lv in model.levels]
    assert px == sorted(px, reverse=True) and px[3] > 0
    assert model.shape.explained_fraction >= 0.99
    for lv in model.levels:
        assert lv.texture.explained_fraction >= 0.99
        assert lv.appearance.explained_fraction >= 0.99
        assert lv.regression.shape == (lv.appearance.n_components + 4, 3 * lv.frame.n_pixels)


def test_search_returns_from_displacement(model):
    # the 10 px at paper scale, scaled to this small finger (half-width 22 px
    # against ≈ 110 px at paper scale): 4 px, 5°, 5 %
    rng = np.random.default_rng(11)
    errs, conv = [], []
    for img, f, nc in held_out(8, seed=5):
        true = smooth_landmarks(*clicks_from(f, nc)).points
        res = fit(model, img, displaced_pose(model, true, rng, px=4.0))
        errs.append(landmark_rms(res.landmarks, 30, f, nc))
        conv.append(res.converged)
        assert len(res.iterations) == 3 and all(0 <= i <= 7 for i in res.iterations)
    assert np.median(errs) < 0.5
    assert all(conv)


def test_fit_from_landmarks_and_result_consistency(model):
    img, f, nc = held_out(1, seed=6)[0]
    true = smooth_landmarks(*clicks_from(f, nc)).points
    res = fit(model, img, true + 2.0)
    assert landmark_rms(res.landmarks, 30, f, nc) < 0.5
    # landmarks = pose applied to the shape of b_s
    from fingernail.aam.search import shape_from_bs
    q = res.pose.as_q()
    lm = shape_from_bs(model, res.b_s) @ np.array([[q[0], q[1]], [-q[1], q[0]]]) + q[2:]
    assert np.allclose(lm, res.landmarks, atol=1e-6)
    with pytest.raises(ValueError, match="landmarks"):
        fit(model, img, true[:10])


def test_misplaced_fit_is_not_converged(model):
    img, f, nc = held_out(1, seed=7)[0]
    blank = np.full_like(img, 30)
    true = smooth_landmarks(*clicks_from(f, nc)).points
    res = fit(model, blank, true)
    assert not res.converged


def test_save_load_round_trip(model, tmp_path, data):
    p = tmp_path / "m.npz"
    model.save(p)
    m2 = AAM.load(p)
    assert m2.channel == model.channel and m2.params == model.params
    assert m2.finger_segments == model.finger_segments and m2.size == model.size
    assert np.array_equal(m2.triangles, model.triangles)
    assert np.array_equal(m2.shape.components, model.shape.components)
    for a, b in zip(model.levels, m2.levels):
        # kept in float32 (what the search uses), float64 again once loaded
        assert b.regression.dtype == np.float64
        assert np.array_equal(b.regression, a.regression.astype(np.float32))
        assert np.array_equal(b.texture.components, a.texture.components.astype(np.float32))
        assert np.array_equal(b.reg32, a.reg32) and np.array_equal(b.tex_comp32, a.tex_comp32)
        assert np.array_equal(a.frame.pixels, b.frame.pixels)
        assert a.r == b.r and a.residual_ref == b.residual_ref
    img = data[0][1]
    init = data[1][1].points
    # the search reads only the float32 copies: a loaded model fits exactly as the built one
    r1, r2 = fit(model, data[0][0], init), fit(m2, data[0][0], init)
    assert np.array_equal(r1.landmarks, r2.landmarks) and r1.residual == r2.residual
    _ = img


def test_load_errors(model, tmp_path):
    with pytest.raises(DataError, match="missing"):
        AAM.load(tmp_path / "nope.npz")
    p = tmp_path / "m.npz"
    model.save(p)
    z = dict(np.load(p))
    z["format_version"] = np.array(FORMAT_VERSION + 1)
    bad = tmp_path / "v.npz"
    np.savez(bad, **z)
    with pytest.raises(DataError, match="version"):
        AAM.load(bad)
    z["format_version"] = np.array(FORMAT_VERSION)
    del z["level2/regression"]
    bad2 = tmp_path / "k.npz"
    np.savez(bad2, **z)
    with pytest.raises(DataError, match="level2/regression|regression"):
        AAM.load(bad2)
    junk = tmp_path / "j.npz"
    junk.write_text("not a model")
    with pytest.raises(DataError):
        AAM.load(junk)


def test_sample_texture_layout_and_normalisation(model, data):
    imgs, lms, _ = data
    g = sample_texture(model, imgs[0], lms[0].points)
    assert g.shape == (3 * model.n_pixels,)
    tex = model.texture_image(g)
    f = model.levels[0].frame
    # channel-major: the first block is red, raster order over the reference mask
    assert np.array_equal(tex[f.pixels[:, 1], f.pixels[:, 0], 0], g[: model.n_pixels])
    assert np.array_equal(tex[f.pixels[:, 1], f.pixels[:, 0], 2], g[2 * model.n_pixels:])
    gn = sample_texture(model, imgs[0], lms[0].points, normalise=True)
    assert abs(gn.mean()) < 1e-12
    assert gn @ model.levels[0].gbar == pytest.approx(1.0)
    # the photometric normalisation removes a global gain and offset
    bright = np.clip(imgs[0].astype(float) * 1.1 + 5, 0, 255).astype(np.uint8)
    gn2 = sample_texture(model, bright, lms[0].points, normalise=True)
    assert np.corrcoef(gn, gn2)[0, 1] > 0.999


@pytest.mark.parametrize("channel", [c for c in CHANNELS if c != "rgb"])
def test_single_channel_models(channel, data):
    imgs, lms, _ = data
    m = build_aam(imgs[:5], lms[:5], channel, AAMParams(levels=3))
    assert m.n_channels == 1 and len(m.levels) == 3
    g = sample_texture(m, imgs[0], lms[0].points)
    assert g.shape == (m.n_pixels,)
    k = {"red": 0, "green": 1, "blue": 2}.get(channel)
    full = imgs[0].astype(np.float32)
    want = full.mean(axis=2) if k is None else full[:, :, k]
    f = m.levels[0].frame
    # at the training shape the warp samples the image itself near the landmarks
    img_ref = sample_texture(m, np.dstack([want] * 3).astype(np.float32), lms[0].points) \
        if k is None else None
    if img_ref is not None:
        assert np.allclose(g, img_ref, atol=1e-3)
    _ = f


def test_appearance_weight_rules():
    vs, vg = np.array([2.0, 1.0]), np.array([30.0, 6.0, 4.0])
    assert shape_weight(vs, vg, "dissertation") == pytest.approx(40.0 / 3.0)
    assert shape_weight(vs, vg, "cootes") == pytest.approx(np.sqrt(40.0 / 3.0))
    with pytest.raises(ValueError, match="appearance weight"):
        shape_weight(vs, vg, "other")


def test_build_input_errors(data):
    imgs, lms, _ = data
    with pytest.raises(ValueError, match="channel"):
        build_aam(imgs, lms, "purple")
    with pytest.raises(ValueError, match="n_finger"):
        build_aam(imgs, [l.points for l in lms])
    with pytest.raises(ValueError, match="2 images"):
        build_aam(imgs[:1], lms[:1])


def test_initialise_finds_the_finger_in_a_larger_image(model):
    rng = np.random.default_rng(3)
    for _ in range(3):
        h, w = 220, 300
        pose = (rng.uniform(40, 260), rng.uniform(30, 120), rng.uniform(-0.08, 0.08),
                rng.uniform(0.95, 1.05))
        img, f, nc = render_finger(h, w, pose, R, (1.0, -1.0), 0.3, rng)
        res = initialise(model, img)
        assert landmark_rms(res.landmarks, 30, f, nc) < 0.5
        assert res.converged


@pytest.mark.parametrize("level", [0, 1])
def test_fused_search_residual_equals_the_plain_formula(model, data, level):
    """The search's fused residual (one pass, reused buffers) is normalise(sample) minus
    the model texture of c (eq. 3.7, B.31–B.33), and |g_model|² is right; a residual the
    caller keeps is not overwritten by the next evaluations."""
    from fingernail.aam.search import (_Evaluator, params_from_landmarks, search_pyramid,
                                       shape_from_bs, split_c)
    from fingernail.aam.shape import apply_similarity
    imgs, lms, _ = data
    lv = model.levels[level]
    rng = np.random.default_rng(4)
    ev = _Evaluator(model, level, search_pyramid(model, imgs[1], level + 1)[level])
    q, b_s = params_from_landmarks(model, lms[1].points)
    c0, r_start, _ = ev.start(b_s, q)
    kept = r_start.copy()
    for _ in range(3):
        c = c0 + rng.normal(0, 0.3, len(c0)) * np.sqrt(lv.appearance.variances)
        r, gm2 = ev.residual(c, q, keep=r_start)
        bs, bg = split_c(model, lv, c)
        lm = apply_similarity(q, shape_from_bs(model, bs))
        g = sample_texture(model, imgs[1], lm, normalise=True, level=level)
        gm = lv.texture.mean + bg @ lv.texture.components
        want = (g - gm)[np.argsort(lv.int_index)]  # channel-major -> pixel-major
        np.testing.assert_allclose(r, want, atol=2e-4 * np.abs(want).max())
        assert gm2 == pytest.approx(gm @ gm, rel=1e-4)
        assert np.array_equal(r_start, kept)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), dtype=st.sampled_from([np.uint8, np.uint16, np.float32, np.float64]),
       channel=st.sampled_from(list(CHANNELS)), alpha=st.booleans())
def test_channels_are_bit_for_bit_the_float32_image_and_its_channel_mean(seed, dtype, channel, alpha):
    """Every image the registration and the textures see goes through :func:`to_channels`;
    its fast channel mean must equal float32 ``mean`` over the channel axis exactly."""
    rng = np.random.default_rng(seed)
    img = (rng.random((17, 11, 4 if alpha else 3)) * 250).astype(dtype)
    full = img[:, :, :3].astype(np.float32)
    want = {"rgb": full, "gray": full.mean(axis=2, keepdims=True)}.get(channel)
    if want is None:
        k = {"red": 0, "green": 1, "blue": 2}[channel]
        want = full[:, :, k:k + 1]
    got = to_channels(img, channel)
    assert got.dtype == np.float32 and got.flags.c_contiguous
    np.testing.assert_array_equal(got, want)


def test_sampled_textures_are_each_image_sampled_channel_major(model, data):
    imgs, lms, _ = data
    numbers = [3, 1, 4]
    x = sample_textures(model, lambda ks: [imgs[k] for k in ks], numbers, np.stack([lms[k].points for k in numbers]))
    assert x.dtype == np.float16 and x.shape == (3, 3 * model.n_pixels)
    for row, k in zip(x, numbers):
        np.testing.assert_array_equal(row, sample_texture(model, imgs[k], lms[k].points).astype(np.float16))
    gray = select_channel(x, "rgb", model.n_pixels, "gray")
    np.testing.assert_array_equal(gray, x.reshape(3, 3, -1).astype(np.float32).mean(axis=1))
