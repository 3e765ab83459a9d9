"""AAM diagnostics (fingernail.study.aam_diagnostics): the mode, texture and sampling helpers
and the figures, on a small synthetic AAM (one pyramid level: built in well under a second)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from fingernail.aam import AAMParams, build_aam
from fingernail.io import DataError, Session, image_name, write_image, write_session
from fingernail.io.atomic import write_parquet
from fingernail.aam import FitParams, fit
from fingernail.study.aam_diagnostics import (FIGURE_KEYS, contour_lines, draw_aam_diagnostics,
                                              figure_appearance_modes, figure_covariance, figure_parameter_pairs,
                                              figure_refinement, figure_registered_sample, figure_shape_modes,
                                              figure_spectra, figure_texture_modes, mode_appearance, mode_shapes,
                                              mode_textures, parameter_matrix, sample_images, texture_display)
from test_aam_synthetic import training_set

H, W, R = 150, 130, 22.0
N_IMAGES = 8


@pytest.fixture(scope="module")
def data():
    imgs, lms, _ = training_set(N_IMAGES, H, W, seed=0, R=R)
    return imgs, lms


@pytest.fixture(scope="module")
def rgb_model(data):
    imgs, lms = data
    return build_aam(imgs, lms, "rgb", AAMParams(levels=2))


@pytest.fixture(scope="module")
def gray_model(data):
    imgs, lms = data
    return build_aam(imgs[:5], lms[:5], "gray", AAMParams(levels=1))


def assert_png(path: Path, min_side: int = 200, max_side: int = 5000, min_bytes: int = 10_000) -> np.ndarray:
    """A decodable PNG of a plausible figure size (not a blank stub or a runaway canvas)."""
    raw = path.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert len(raw) > min_bytes, f"{path} is suspiciously small ({len(raw)} bytes)"
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None and img.ndim == 3
    assert min_side <= img.shape[0] <= max_side and min_side <= img.shape[1] <= max_side, img.shape
    # something is drawn: not a uniform canvas
    assert img[..., :3].std() > 5
    return img


# ------------------------------------------------------------------------- shape modes

def test_mode_shapes_move_k_sqrt_lambda_along_the_mode(rgb_model):
    m = rgb_model
    assert m.shape.n_components >= 2
    for mode in (1, 2):
        s = mode_shapes(m, mode, 2.0)
        assert s.shape == (3, m.n_landmarks, 2)
        np.testing.assert_allclose(s[1], m.mean_shape, atol=1e-12)
        lam = m.shape.variances[mode - 1]
        phi = m.shape.components[mode - 1]
        # +2σ: the mean plus 2·√λ along the (unit) mode vector, in the model frame's scale
        np.testing.assert_allclose((s[2] - s[1]).ravel() / m.size, 2.0 * np.sqrt(lam) * phi, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(s[2] - s[1]) / m.size, 2.0 * np.sqrt(lam), rtol=1e-10)
        np.testing.assert_allclose(s[0] - s[1], -(s[2] - s[1]), atol=1e-12)
        # projected back, only this mode's parameter is non-zero: b = (0, …, 2√λ, …, 0)
        b = m.shape.project((s[2] / m.size).ravel())
        want = np.zeros(m.shape.n_components)
        want[mode - 1] = 2.0 * np.sqrt(lam)
        np.testing.assert_allclose(b, want, atol=1e-10)
    # sigmas scales the move linearly
    s3 = mode_shapes(m, 1, 3.0)
    np.testing.assert_allclose(s3[2] - s3[1], 1.5 * (mode_shapes(m, 1, 2.0)[2] - s3[1]), atol=1e-12)


def test_mode_shapes_reject_missing_modes_and_bad_sigmas(rgb_model):
    for mode in (0, rgb_model.shape.n_components + 1):
        with pytest.raises(ValueError, match="mode"):
            mode_shapes(rgb_model, mode)
    for sigmas in (0.0, -2.0, np.nan):
        with pytest.raises(ValueError, match="sigmas"):
            mode_shapes(rgb_model, 1, sigmas)


def test_contour_lines_finger_open_nail_closed(rgb_model):
    pts = rgb_model.mean_shape
    nf = rgb_model.n_finger
    finger, nail = contour_lines(pts, nf, rgb_model.finger_segments)
    assert len(finger) == 1 and np.array_equal(finger[0], pts[:nf])  # open: no repeat
    assert len(nail) == rgb_model.n_landmarks - nf + 1
    np.testing.assert_array_equal(nail[0], nail[-1])
    np.testing.assert_array_equal(nail[:-1], pts[nf:])
    # the sides variant: two finger polylines
    finger2, _ = contour_lines(pts, nf, ((0, 10), (10, nf)))
    assert [len(f) for f in finger2] == [10, nf - 10]


# ------------------------------------------------------------------------- texture modes

@pytest.mark.parametrize("which", ["rgb", "gray"])
def test_mode_textures_are_frame_images_along_the_mode(which, rgb_model, gray_model):
    m = rgb_model if which == "rgb" else gray_model
    levels = range(len(m.levels))
    for level in levels:
        pca = m.levels[level].texture
        t = mode_textures(m, 1, 2.0, level)
        assert t.shape == (3, *m.texture_shape(level))
        assert t.shape[-1] == (3 if which == "rgb" else 1)
        mask = m.levels[level].frame.mask()
        assert np.isfinite(t[:, mask]).all() and np.isnan(t[:, ~mask]).all()
        np.testing.assert_allclose(t[1][mask], m.texture_image(pca.mean, level)[mask])
        step = m.texture_image(2.0 * np.sqrt(pca.variances[0]) * pca.components[0], level)
        np.testing.assert_allclose((t[2] - t[1])[mask], step[mask], atol=1e-15)
        np.testing.assert_allclose((t[1] - t[0])[mask], step[mask], atol=1e-15)
    with pytest.raises(ValueError, match="texture mode"):
        mode_textures(m, m.levels[0].texture.n_components + 1)


def test_texture_display_one_shared_monotone_map(rgb_model, gray_model):
    for m in (rgb_model, gray_model):
        t = mode_textures(m, 1)
        img, (lo, hi) = texture_display(t, m.levels[0].texture.mean)
        assert img.shape == t.shape[:-1] + (4,)
        assert lo < hi and 0.0 <= img.min() and img.max() <= 1.0
        mask = m.reference_mask
        assert (img[:, mask, 3] == 1).all() and (img[:, ~mask, 3] == 0).all()
        if t.shape[-1] == 1:  # gray: the one channel repeated
            np.testing.assert_array_equal(img[..., 0], img[..., 1])
            np.testing.assert_array_equal(img[..., 0], img[..., 2])
        # the same map for every panel and channel: the order of values is kept
        v, d = t[:, mask].ravel(), img[:, mask, :t.shape[-1]].ravel()
        order = np.argsort(v, kind="stable")
        assert (np.diff(d[order]) >= -1e-12).all()
        # the mean texture standardised: most of it inside the stretch
        inside = (img[1, mask, :3] > 0) & (img[1, mask, :3] < 1)
        assert inside.mean() > 0.9


# ------------------------------------------------------------------------- sampling

def test_sample_images_reproducible_distinct_and_stratified():
    numbers = np.arange(1, 808)
    a = sample_images(numbers, 6, seed=0)
    assert a == sample_images(numbers, 6, seed=0) == sample_images(list(numbers[::-1]), 6, seed=0)
    assert len(a) == 6 and len(set(a)) == 6 and a == sorted(a)
    assert set(a) <= set(numbers.tolist())
    assert all(isinstance(k, int) for k in a)
    # one image from each sixth of the session
    edges = np.linspace(0, len(numbers), 7).round().astype(int)
    for k, lo, hi in zip(a, edges[:-1], edges[1:]):
        assert numbers[lo] <= k < numbers[hi - 1] + 1
    assert any(sample_images(numbers, 6, seed=s) != a for s in range(1, 6))


def test_sample_images_all_when_fewer_and_bad_n():
    assert sample_images([5, 3, 9, 3], 6, seed=1) == [3, 5, 9]
    assert sample_images([5, 3, 9], 3, seed=1) == [3, 5, 9]
    assert len(sample_images(range(1, 5), 3, seed=2)) == 3
    with pytest.raises(ValueError):
        sample_images([1, 2, 3], 0)


# ------------------------------------------------------------------------- figures

def test_figures_are_written_as_pngs(rgb_model, data, tmp_path):
    m = rgb_model
    assert m.shape.n_components < 3  # asking for more modes than kept draws those kept
    figure_shape_modes(m, tmp_path / "shape.png", n_modes=3)
    figure_texture_modes(m, tmp_path / "texture.png", n_modes=3)
    figure_spectra(m, tmp_path / "spectra.png", n_training=N_IMAGES)
    imgs, lms = data
    figure_registered_sample(imgs[:4], [lm.points for lm in lms[:4]], tmp_path / "registered.png", n=6,
                             titles=[f"image {i}" for i in range(4)], n_finger=m.n_finger,
                             finger_segments=m.finger_segments)
    for name in ("shape", "texture", "spectra", "registered"):
        assert_png(tmp_path / f"{name}.png")
    assert not list(tmp_path.glob(".*"))  # atomic writes leave no temporary file


def test_single_channel_texture_figures(gray_model, tmp_path):
    figure_texture_modes(gray_model, tmp_path / "texture.png", n_modes=2)
    figure_spectra(gray_model, tmp_path / "spectra.png")
    assert_png(tmp_path / "texture.png")
    assert_png(tmp_path / "spectra.png")


def test_registered_sample_checks_its_inputs(data, tmp_path):
    imgs, lms = data
    with pytest.raises(ValueError, match="landmark"):
        figure_registered_sample(imgs[:3], [lm.points for lm in lms[:2]], tmp_path / "x.png")
    with pytest.raises(ValueError, match="titles"):
        figure_registered_sample(imgs[:2], [lm.points for lm in lms[:2]], tmp_path / "x.png", titles=["a"])
    # 2-D gray and 16-bit images, landmarks as dots only
    gray16 = [(im.mean(axis=2) * 257).astype(np.uint16) for im in imgs[:2]]
    figure_registered_sample(gray16, [lm.points for lm in lms[:2]], tmp_path / "g.png")
    assert_png(tmp_path / "g.png")


# ------------------------------------------------------------------------- the data set

def write_dataset(root: Path, model, data) -> tuple[Path, Path, Path]:
    """A session directory with the images, the model file and a registration table."""
    imgs, lms = data
    session_dir = root / "raw" / "S01" / "index_white"
    for k, img in enumerate(imgs, start=1):
        write_image(session_dir / "images" / image_name(k), img)
    write_session(session_dir, Session(
        subject="S01", finger="index", led="white", grid="cartesian", region_order="123456789" * 3,
        n_images=len(imgs), bits=8, camera={"frame_width": W, "frame_height": H, "aoi": [0, 0, W, H]},
        rig={}, software_version="test", start_time="2014-01-01T00:00:00", faults=[], simulated=True))
    aam_path = root / "aam.npz"
    model.save(aam_path)
    n = len(imgs)
    # each image's AAM parameters from a search started on its true landmarks
    fits = [fit(model, img, np.asarray(lm.points, np.float64), FitParams()) for img, lm in zip(imgs, lms)]
    reg = pd.DataFrame({
        "image": np.arange(1, n + 1, dtype=np.int64), "n_finger": model.n_finger,
        "landmarks": [np.asarray(lm.points, np.float64).ravel().tolist() for lm in lms],
        "b_s": [np.asarray(r.b_s).tolist() for r in fits], "b_g": [np.asarray(r.b_g).tolist() for r in fits],
        "c": [np.asarray(r.c).tolist() for r in fits],
        "residual": np.linspace(0.01, 0.05, n), "converged": np.arange(n) != 2,
        "training": np.arange(n) < 3, "added_after_pass": 0})
    reg_path = root / "registration.parquet"
    write_parquet(reg_path, reg)
    return aam_path, reg_path, session_dir


def out_paths(d: Path) -> dict[str, Path]:
    return {k: d / f"{k}.png" for k in FIGURE_KEYS}


def test_draw_aam_diagnostics_writes_every_figure(rgb_model, data, tmp_path):
    aam_path, reg_path, session_dir = write_dataset(tmp_path, rgb_model, data)
    out = out_paths(tmp_path / "figures")
    sampled = draw_aam_diagnostics(aam_path, reg_path, session_dir, out, n_sample=4, seed=3)
    assert sampled == sample_images(range(1, N_IMAGES + 1), 4, seed=3)
    for p in out.values():
        assert_png(p)
    with pytest.raises(ValueError, match="registered"):
        draw_aam_diagnostics(aam_path, reg_path, session_dir,
                             {k: v for k, v in out.items() if k != "registered"})


def test_missing_sampled_image_names_the_file(rgb_model, data, tmp_path):
    aam_path, reg_path, session_dir = write_dataset(tmp_path, rgb_model, data)
    (session_dir / "images" / image_name(5)).unlink()
    out = out_paths(tmp_path / "figures")
    # all eight images are sampled, so the missing one is among them
    with pytest.raises(DataError, match=r"000005\.png.*missing"):
        draw_aam_diagnostics(aam_path, reg_path, session_dir, out, n_sample=N_IMAGES)
    assert not (tmp_path / "figures" / "registered.png").exists()


def test_registration_table_must_match_the_model(rgb_model, data, tmp_path):
    aam_path, reg_path, session_dir = write_dataset(tmp_path, rgb_model, data)
    reg = pd.read_parquet(reg_path)
    reg["landmarks"] = [v[:-2] for v in reg["landmarks"]]
    write_parquet(reg_path, reg)
    with pytest.raises(DataError, match="74 landmarks but the AAM has 75"):
        draw_aam_diagnostics(aam_path, reg_path, session_dir, out_paths(tmp_path))
    write_parquet(reg_path, reg.drop(columns=["converged"]))
    with pytest.raises(DataError, match="converged"):
        draw_aam_diagnostics(aam_path, reg_path, session_dir, out_paths(tmp_path))
    with pytest.raises(DataError, match="registration table is missing"):
        draw_aam_diagnostics(aam_path, tmp_path / "nope.parquet", session_dir, out_paths(tmp_path))


# ------------------------------------------------------------------------- appearance, parameters, refinement

def test_mode_appearance_moves_shape_and_texture_by_one_parameter(rgb_model):
    m = rgb_model
    lv = m.levels[0]
    shapes, textures = mode_appearance(m, 1, sigmas=2.0)
    assert shapes.shape == (3,) + m.mean_shape.shape and textures.shape == (3,) + m.texture_shape(0)
    # the mean of c is the mean shape and the mean texture
    np.testing.assert_allclose(shapes[1], m.size * m.shape.reconstruct(np.zeros(m.shape.n_components)).reshape(-1, 2),
                               atol=1e-9)
    np.testing.assert_allclose(textures[1], m.texture_image(lv.texture.mean, 0, fill=np.nan), atol=1e-9)
    # ±kσ symmetric about the mean, and the shape part is the mode's weighted shape block / r
    np.testing.assert_allclose(shapes[2] - shapes[1], shapes[1] - shapes[0], atol=1e-9)
    step = 2.0 * np.sqrt(lv.appearance.variances[0]) * lv.appearance.components[0]
    b_s = m.shape.project((shapes[2] / m.size).ravel())
    np.testing.assert_allclose(b_s, (lv.appearance.mean + step)[:m.shape.n_components] / lv.r, atol=1e-8)
    assert not np.allclose(np.nan_to_num(textures[2]), np.nan_to_num(textures[0]))
    with pytest.raises(ValueError, match="appearance mode"):
        mode_appearance(m, lv.appearance.n_components + 1)


def test_parameter_matrix_stacks_the_shortest_length():
    reg = pd.DataFrame({"c": [[1.0, 2.0, 3.0], [4.0, 5.0], [6.0, 7.0, 8.0]]})
    np.testing.assert_array_equal(parameter_matrix(reg, "c"), [[1, 2], [4, 5], [6, 7]])
    with pytest.raises(ValueError, match="b_s"):
        parameter_matrix(reg, "b_s")


def test_appearance_parameter_covariance_and_refinement_figures(rgb_model, data, tmp_path):
    imgs, lms = data
    _, reg_path, _ = write_dataset(tmp_path, rgb_model, data)
    reg = pd.read_parquet(reg_path)
    figure_appearance_modes(rgb_model, tmp_path / "appearance.png")
    figure_parameter_pairs(reg, tmp_path / "pairs.png", n_params=3)
    figure_covariance(rgb_model, reg, tmp_path / "covariance.png")
    refined = build_aam(imgs[:6], lms[:6], "rgb", AAMParams(levels=2))
    figure_refinement(rgb_model, refined, tmp_path / "refined.png", n_initial=3, n_added=3)
    figure_refinement(rgb_model, None, tmp_path / "unrefined.png", n_initial=3)
    for name in ("appearance", "pairs", "covariance", "refined", "unrefined"):
        assert_png(tmp_path / f"{name}.png")
    # two spectra (two colours) with a rebuilt model, one without
    blue, red = np.array([180, 119, 31]), np.array([40, 39, 214])      # tab:blue, tab:red in BGR
    def has(img, colour):
        return bool((np.abs(img[..., :3].astype(int) - colour).max(axis=2) < 30).sum() > 50)
    both, one = (assert_png(tmp_path / f"{n}.png") for n in ("refined", "unrefined"))
    assert has(both, blue) and has(both, red) and has(one, blue) and not has(one, red)
    with pytest.raises(ValueError, match="no AAM parameters"):
        figure_parameter_pairs(reg.drop(columns=["b_s", "b_g", "c"]), tmp_path / "x.png")


def test_refined_aam_is_rebuilt_only_when_the_refinement_added_images(rgb_model, data, tmp_path):
    from fingernail.workflow.register import refined_aam

    imgs, lms = data
    _, _, session_dir = write_dataset(tmp_path, rgb_model, data)
    rows = [{"image": k, "points": np.asarray(lm.points, np.float64).ravel().tolist(), "n_finger": lm.n_finger,
             "finger_segments": [list(s) for s in lm.finger_segments]} for k, lm in enumerate(lms, start=1)]
    write_parquet(tmp_path / "initial.parquet", pd.DataFrame(rows[:4]))
    write_parquet(tmp_path / "same.parquet", pd.DataFrame(rows[:4]))
    write_parquet(tmp_path / "more.parquet", pd.DataFrame(rows[:6]))
    # the initial model's build settings (its clicks' refinement among them) are the rebuilt one's
    settings = AAMParams(levels=2, refine_rounds=1)
    build_aam(imgs[:4], lms[:4], "rgb", settings).save(tmp_path / "initial.npz")
    assert refined_aam(str(session_dir), str(tmp_path / "initial.parquet"), str(tmp_path / "same.parquet"),
                       "75_rgb", str(tmp_path / "initial.npz")) is None
    rebuilt = refined_aam(str(session_dir), str(tmp_path / "initial.parquet"), str(tmp_path / "more.parquet"), "75_rgb",
                          str(tmp_path / "initial.npz"))
    direct = build_aam(imgs[:6], lms[:6], "rgb", settings)
    assert rebuilt.params == settings
    np.testing.assert_allclose(rebuilt.shape.variances, direct.shape.variances, rtol=1e-6)
    assert not np.allclose(direct.mean_shape, build_aam(imgs[:6], lms[:6], "rgb", AAMParams(levels=2)).mean_shape)
