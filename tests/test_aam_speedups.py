"""The search's speed-ups beyond the dissertation: a lattice of reference pixels
(FitParams.max_pixels, fingernail.aam.lattice), the pyramid of a crop around the initial shape
(FitParams.crop_margin), ranking the initialisation's candidates at a coarse level
(InitParams.rank_level) and its coarse correlation of every template by one product
(TemplateBank). Each must give what the plain search gives."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dataclasses import replace

from fingernail.aam import FitParams, InitParams, SearchImage, fit, initialise
from fingernail.aam.search import _Evaluator, crop_box, params_from_landmarks, search_pyramid
from fingernail.aam.lattice import lattice, lattice_step, lattice_level
from fingernail.aam.initialisation import TemplateBank
from fingernail.aam import build_aam
from test_aam import displaced_pose, held_out
from test_aam_synthetic import clicks_from, landmark_rms, render_finger, smooth_landmarks, training_set


@pytest.fixture(scope="module")
def data():
    return training_set(8, 150, 130, seed=0, R=22.0)


@pytest.fixture(scope="module")
def model(data):
    imgs, lms, _ = data
    return build_aam(imgs, lms, "rgb")


@settings(max_examples=40, deadline=None)
@given(w=st.integers(20, 120), h=st.integers(20, 120), k=st.integers(1, 20))
def test_lattice_keeps_one_pixel_in_k_spread_over_the_frame(w, h, k):
    yy, xx = np.mgrid[0:h, 0:w]
    px = np.column_stack([xx.ravel(), yy.ravel()])
    keep = lattice(px, k)
    assert len(np.unique(keep)) == len(keep)
    assert abs(len(keep) - w * h / k) <= (w + h)           # one in k, up to the frame's edges
    # every pixel of the frame has a lattice pixel within the lattice's spacing (city-block
    # distance to the nearest kept pixel, from a k-d tree: exact, and fast for every frame)
    d, _ = cKDTree(px[keep]).query(px, p=1)
    assert d.max() <= k
    # spread evenly in both directions, no stripes: away from the frame's edges the nearest kept
    # pixel is within ⌈√k⌉ (columns k apart leave pixels ⌊k/2⌋ away: farther for k ≥ 8)
    inner = (px[:, 0] >= k) & (px[:, 0] < w - k) & (px[:, 1] >= k) & (px[:, 1] < h - k)
    assert d[inner].max(initial=0) <= np.ceil(np.sqrt(k))


def test_lattice_step():
    assert lattice_step(48_000, None) == 1
    assert lattice_step(48_000, 60_000) == 1
    assert lattice_step(48_000, 12_000) == 4
    with pytest.raises(ValueError, match="max_pixels"):
        FitParams(max_pixels=0)


def test_the_stored_regression_gives_back_its_jacobian(model):
    """J = Rᵀ(RRᵀ)⁻¹ recovers the Jacobian R was the pseudo-inverse of: pinv(J) = R."""
    reg = model.levels[0].regression
    jac = reg.T @ np.linalg.inv(reg @ reg.T)
    np.testing.assert_allclose(np.linalg.pinv(jac), reg, atol=1e-8 * np.abs(reg).max())


@pytest.mark.parametrize("k", [2, 4, 9])
def test_the_lattice_residual_is_the_full_residual_on_the_lattice(model, data, k):
    """At a training image's own parameters, the lattice's normalisation estimates the frame's:
    the lattice residual is close to the full-frame residual at the lattice pixels, its
    relative size is the same, and the texture parameters of a sample are recovered."""
    imgs, lms, _ = data
    lv = model.levels[0]
    slv = lattice_level(lv, k)
    assert slv is lattice_level(lv, k)                       # built once per level and step
    pyr = search_pyramid(model, imgs[2], 1)
    q, b_s = params_from_landmarks(model, lms[2].points)
    full, sub = _Evaluator(model, 0, pyr[0]), _Evaluator(model, 0, pyr[0], slv)
    c_full, _, _ = full.start(b_s, q)
    c_sub, _, _ = sub.start(b_s, q)
    np.testing.assert_allclose(c_sub, c_full, atol=0.05 * np.sqrt(lv.appearance.variances).max())
    r_full, gm_full = full.residual(c_full, q)
    r_sub, gm_sub = sub.residual(c_full, q)
    at_lattice = r_full.reshape(-1, lv.n_channels_internal)[lattice(lv.frame.pixels, k)].ravel()
    # a residual of noise alone (the image is a training image): the lattice's normalisation
    # moves it by a few per cent of its own size
    assert np.sqrt(np.mean((r_sub - at_lattice) ** 2)) <= 0.1 * np.sqrt(np.mean(at_lattice ** 2))
    assert np.sqrt(r_sub @ r_sub / gm_sub) == pytest.approx(np.sqrt(r_full @ r_full / gm_full), rel=0.15)


def test_the_lattice_search_is_as_accurate_and_its_residual_estimates_every_pixels(model):
    """Searched on about a quarter of its pixels, the model returns from the displacement as
    well as on every pixel; the residual it reports (the lattice's) estimates every pixel's at
    the same parameters (within 20 % on these clean images, where the residual is almost all
    the model's own error; ±3 % on the simulated camera's at paper scale) and decides
    convergence alike."""
    rng = np.random.default_rng(11)
    full, lat = FitParams(max_pixels=None), FitParams(max_pixels=model.n_pixels // 4)
    e_full, e_lat = [], []
    for img, f, nc in held_out(6, seed=12):
        true_lm = smooth_landmarks(*clicks_from(f, nc)).points
        p0 = displaced_pose(model, true_lm, rng, px=4.0)
        a, b = fit(model, img, p0, full), fit(model, img, p0, lat)
        e_full.append(landmark_rms(a.landmarks, 30, f, nc))
        e_lat.append(landmark_rms(b.landmarks, 30, f, nc))
        assert b.converged
        ev = _Evaluator(model, 0, search_pyramid(model, img, 1)[0])
        r, gm2 = ev.residual(b.c, b.pose.as_q())
        every = np.sqrt(r @ r / gm2)
        assert b.residual == pytest.approx(every, rel=0.2)
        assert b.converged == (every <= FitParams().converged_factor * model.levels[0].residual_ref)
    assert np.median(e_lat) <= max(0.5, 1.2 * np.median(e_full))



@settings(max_examples=60, deadline=None)
@given(x=st.floats(-50, 400), y=st.floats(-50, 300), size=st.floats(5, 150), margin=st.floats(0, 1),
       levels=st.integers(1, 5))
def test_crop_box_holds_the_grown_shape_on_the_coarsest_grid(x, y, size, margin, levels):
    h, w = 300, 400
    lm = np.array([[x, y], [x + size, y + 0.6 * size], [x + 0.3 * size, y + size]])
    box = crop_box(lm, (h, w), levels, margin)
    if box is None:
        return
    x0, y0, x1, y1 = box
    g = 2 ** (levels - 1)
    assert x0 % g == 0 and y0 % g == 0 and 0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h
    grow = max(margin * size, 4 * g)
    assert x0 <= max(0, x - grow) and y0 <= max(0, y - grow)
    assert x1 >= min(w, x + size + grow) and y1 >= min(h, y + size + grow)
    assert (x1 - x0) * (y1 - y0) <= 0.8 * w * h


def test_a_search_in_the_crop_is_the_search_in_the_whole_image(model):
    """A small finger in a large image: the crop's search gives the whole image's result."""
    rng = np.random.default_rng(5)
    whole, cropped = FitParams(crop_margin=None), FitParams(crop_margin=0.5)
    for _ in range(3):
        h, w = 400, 520
        pose = (rng.uniform(80, 440), rng.uniform(60, 300), rng.uniform(-0.08, 0.08), rng.uniform(0.95, 1.05))
        img, f, nc = render_finger(h, w, pose, 22.0, (1.0, -1.0), 0.3, rng)
        true_lm = smooth_landmarks(*clicks_from(f, nc)).points
        assert crop_box(true_lm, (h, w), len(model.levels), 0.5) is not None
        p0 = displaced_pose(model, true_lm, rng, px=4.0)
        a, b = fit(model, img, p0, whole), fit(model, img, p0, cropped)
        np.testing.assert_allclose(b.landmarks, a.landmarks, atol=1e-3)
        assert b.residual == pytest.approx(a.residual, rel=1e-4)
        assert b.iterations == a.iterations and b.converged == a.converged


@pytest.mark.parametrize("rank_level", [0, 1])
def test_initialise_ranks_candidates_at_a_coarse_level(model, rank_level):
    """Whether the candidates are compared at level 1 or each searched to full resolution,
    the finger is found, and the result reports every level's iterations."""
    rng = np.random.default_rng(3)
    params = replace(InitParams(), rank_level=rank_level)
    for _ in range(3):
        h, w = 220, 300
        pose = (rng.uniform(40, 260), rng.uniform(30, 120), rng.uniform(-0.08, 0.08), rng.uniform(0.95, 1.05))
        img, f, nc = render_finger(h, w, pose, 22.0, (1.0, -1.0), 0.3, rng)
        res = initialise(model, img, params=params)
        assert landmark_rms(res.landmarks, 30, f, nc) < 0.5
        assert res.converged and len(res.iterations) == len(model.levels) - 1


def test_a_search_image_builds_its_pyramid_once_for_every_search(model):
    """Searches on a SearchImage give the whole image's results, and share one pyramid."""
    rng = np.random.default_rng(8)
    img, f, nc = render_finger(220, 300, (150, 80, 0.05, 1.0), 22.0, (1.0, -1.0), 0.3, rng)
    true_lm = smooth_landmarks(*clicks_from(f, nc)).points
    si = SearchImage(img)
    p0 = displaced_pose(model, true_lm, rng, px=4.0)
    a = fit(model, img, p0, FitParams(crop_margin=None))
    b = fit(model, si, p0)
    pyr = si.pyramid(model, len(model.levels))
    np.testing.assert_array_equal(b.landmarks, a.landmarks)
    assert b.residual == a.residual
    c = initialise(model, si)
    assert si.pyramid(model, len(model.levels))[0] is pyr[0]
    assert landmark_rms(c.landmarks, 30, f, nc) < 0.5


@settings(max_examples=40, deadline=None)
@given(h=st.integers(6, 40), w=st.integers(6, 40), channels=st.sampled_from([1, 3]),
       sizes=st.lists(st.tuples(st.integers(3, 14), st.integers(3, 14)), min_size=1, max_size=5),
       seed=st.integers(0, 2**31 - 1))
def test_the_template_bank_is_opencvs_masked_normalised_correlation(h, w, channels, sizes, seed):
    """Every template at once, padded to one window: OpenCV's ``TM_CCOEFF_NORMED`` with the
    mask, template by template, where the template fits; none where it does not."""
    rng = np.random.default_rng(seed)
    img = rng.uniform(0, 255, (h, w, channels)).astype(np.float32)
    img[: h // 3, : w // 3] = 17.0                               # a flat patch: −1, as OpenCV's NaN
    templates = []
    for th, tw in sizes:
        t = rng.uniform(0, 255, (th, tw, channels)).astype(np.float32)
        m = np.zeros((th, tw, channels), np.float32)
        m[rng.uniform(size=(th, tw)) < 0.7] = 1.0
        m[th // 2, tw // 2] = m[0, 0] = 1.0                      # at least two mask pixels
        templates.append((0.0, 1.0, t, m, np.zeros(2)))
    score, valid = TemplateBank.of(templates).scores(img)
    centred = img.astype(np.float64) - img.reshape(-1, channels).mean(axis=0)
    for k, (_, _, t, m, _) in enumerate(templates):
        if t.shape[0] > h or t.shape[1] > w:
            assert not valid[k].any()
            continue
        ref = cv2.matchTemplate(img, t, cv2.TM_CCOEFF_NORMED, mask=m)
        ours = score[k][valid[k]].reshape(ref.shape)
        # the bank sums in float32: a window whose variance is a tiny part of its energy about
        # the image's mean (nearly flat, never a candidate) loses digits; compare the others, to
        # 1e-4: float32's 6e-8 relative error, × up to 100 (energy over variance) and over a
        # window's sums, reached 1.3e-5 in a CI draw; a wrong correlation is off by ≥ 1e-2
        win = np.lib.stride_tricks.sliding_window_view(centred, t.shape[:2], axis=(0, 1))
        inside = win[..., m[:, :, 0] > 0]                         # (ny, nx, C, mask pixels)
        energy = (inside ** 2).sum(axis=(2, 3))
        variance = ((inside - inside.mean(axis=3, keepdims=True)) ** 2).sum(axis=(2, 3))
        textured = variance >= 1e-2 * energy
        assert textured.any()
        np.testing.assert_allclose(ours[textured], ref[textured], atol=1e-4)


@pytest.mark.parametrize("k, variance_kept, spread", [(3, 0.99, 1.0), (5, 0.5, 1.0), (9, 0.99, 1.0), (20, 1.0, 1.0),
                                                       (9, 0.99, 1e-3)])
def test_leave_one_out_texture_residual_from_the_gram_matrix_is_the_direct_one(k, variance_kept, spread):
    """The model's reference residual (its convergence threshold) computed from one Gram matrix
    equals fitting each leave-one-out PCA to the textures themselves, also where the textures
    differ little from their mean (``spread``: a well-registered training set)."""
    from fingernail.aam.build import _loo_residual
    from fingernail.pca import fit_pca

    rng = np.random.default_rng(k)
    g = 3 * rng.normal(size=2000) + spread * (rng.normal(size=(k, 2000))
                                              + 2 * np.outer(rng.normal(size=k), rng.normal(size=2000)))
    direct = []
    for i in range(k):
        p = fit_pca(np.delete(g, i, axis=0), variance_kept=variance_kept)
        rec = p.reconstruct(p.project(g[i]))
        direct.append(np.linalg.norm(g[i] - rec) / np.linalg.norm(rec))
    assert _loo_residual(g, variance_kept) == pytest.approx(float(np.median(direct)), rel=1e-9)
