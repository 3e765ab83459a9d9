"""Leave-one-out groupwise refinement of the training landmarks (fingernail.aam.refinement)."""

from __future__ import annotations

import numpy as np
import pytest

from fingernail.aam import AAMParams, build_aam
from fingernail.aam.model import read_params
from fingernail.aam.refinement import can_refine, refine_training_landmarks
from fingernail.io.errors import DataError
from fingernail.landmarks.contours import smooth_landmarks
from fingernail.registration.sequential import RegistrationParams
from test_aam_synthetic import clicks_from, landmark_rms, render_finger

H, W, R = 150, 130, 22.0
N_FINGER = 30


def scene(rng):
    pose = (W / 2 + rng.uniform(-4, 4), 0.32 * H + rng.uniform(-4, 4), rng.uniform(-0.08, 0.08),
            rng.uniform(0.95, 1.05))
    return render_finger(H, W, pose, R, (rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5)), rng.uniform(-1, 1), rng)


@pytest.fixture(scope="module")
def clicked():
    """Eight training images whose clicks scatter 1.5 px about the true edges, as a person's do."""
    rng = np.random.default_rng(4)
    imgs, lms, truths = [], [], []
    for _ in range(8):
        img, f, nc = scene(rng)
        imgs.append(img)
        lms.append(smooth_landmarks(*clicks_from(f, nc, rng, sd=1.5), points="75").points)
        truths.append((f, nc))
    return imgs, np.stack(lms), truths


def build(imgs, lms):
    return build_aam(imgs, lms, "rgb", n_finger=N_FINGER)


def error(lms, truths):
    return np.array([landmark_rms(lm, N_FINGER, f, nc) for lm, (f, nc) in zip(lms, truths)])


def test_refinement_moves_the_clicks_towards_the_true_edges(clicked):
    imgs, lms, truths = clicked
    refined = refine_training_landmarks(imgs, lms, build, rounds=2, weight=0.5)
    before, after = error(lms, truths), error(refined.landmarks, truths)
    # the other images' scatter averages out in each leave-one-out model: a clear gain,
    # on most images, not only on average
    assert after.mean() < 0.85 * before.mean()
    assert (after < before).sum() >= 6
    assert refined.moved_px.shape == (2, 8) and np.all(refined.moved_px[0] > 0)


@pytest.mark.parametrize("folds, n_models", [(None, 6), (3, 3)])
def test_no_image_is_fitted_by_a_model_of_its_own_clicks(clicked, folds, n_models, monkeypatch):
    imgs, lms, _ = clicked
    seen: list[set[int]] = []

    def recording_build(images, landmarks):
        seen.append({id(im) for im in images})
        return build(images, landmarks)

    fitted: list[tuple[int, int]] = []
    import fingernail.aam.refinement as refinement
    real_fit = refinement.fit

    def recording_fit(model, image, init, params):
        fitted.append((len(seen) - 1, id(image)))
        return real_fit(model, image, init, params)

    monkeypatch.setattr(refinement, "fit", recording_fit)
    refine_training_landmarks(imgs[:6], lms[:6], recording_build, rounds=1, folds=folds)
    assert len(seen) == n_models
    assert sorted(i for _, i in fitted) == sorted(id(im) for im in imgs[:6])   # every image fitted once
    ids = [id(im) for im in imgs[:6]]
    fold_of = {i: (k if folds is None else k % folds) for k, i in enumerate(ids)}
    for m, image in fitted:   # by the model of every image outside its fold, and only those
        assert seen[m] == {i for i in ids if fold_of[i] != fold_of[image]}


def test_no_rounds_and_weight_zero_leave_the_landmarks_as_they_are(clicked):
    imgs, lms, _ = clicked
    for rounds, weight in ((0, 0.5), (1, 0.0)):
        out = refine_training_landmarks(imgs[:4], lms[:4], build, rounds=rounds, weight=weight)
        np.testing.assert_array_equal(out.landmarks, lms[:4])


def test_a_model_with_refinement_is_built_on_the_refined_landmarks(clicked):
    imgs, lms, _ = clicked
    refined = refine_training_landmarks(imgs[:4], lms[:4], build, rounds=1)
    assert refined.converged.all() and np.all(refined.moved_px > 0.05)   # it did move them
    direct = build(imgs[:4], refined.landmarks)
    via_params = build_aam(imgs[:4], lms[:4], "rgb", AAMParams(refine_rounds=1), n_finger=N_FINGER)
    np.testing.assert_allclose(via_params.mean_shape, direct.mean_shape)
    np.testing.assert_allclose(via_params.levels[0].gbar, direct.levels[0].gbar)
    assert not np.allclose(via_params.mean_shape, build(imgs[:4], lms[:4]).mean_shape)


def test_models_of_two_images_are_refused_and_a_small_training_set_is_built_unrefined(clicked, caplog):
    """A model of two images has no leave-one-out reference residual, so none of its fits would
    converge: the refinement needs models of three or more."""
    imgs, lms, _ = clicked
    assert not can_refine(3) and can_refine(4) and not can_refine(4, folds=2) and can_refine(6, folds=2)
    with pytest.raises(ValueError, match=">= 3 images"):
        refine_training_landmarks(imgs[:3], lms[:3], build, rounds=1)
    with pytest.raises(ValueError, match=">= 3 images"):
        refine_training_landmarks(imgs[:3], lms[:3], build, rounds=1, folds=4)   # more folds than images
    with caplog.at_level("WARNING", logger="fingernail"):
        small = build_aam(imgs[:3], lms[:3], "rgb", AAMParams(levels=2, refine_rounds=1), n_finger=N_FINGER)
    assert "refinement of the clicks skipped" in caplog.text
    np.testing.assert_allclose(small.mean_shape, build_aam(imgs[:3], lms[:3], "rgb", AAMParams(levels=2),
                                                           n_finger=N_FINGER).mean_shape)
    with caplog.at_level("WARNING", logger="fingernail"):   # more folds than images: leave one out
        many = build_aam(imgs[:4], lms[:4], "rgb", AAMParams(levels=2, refine_rounds=1, refine_folds=9),
                         n_finger=N_FINGER)
    assert "so leave one out" in caplog.text
    loo = build_aam(imgs[:4], lms[:4], "rgb", AAMParams(levels=2, refine_rounds=1), n_finger=N_FINGER)
    np.testing.assert_allclose(many.mean_shape, loo.mean_shape)


def test_bad_refinement_settings_are_refused(clicked):
    imgs, lms, _ = clicked
    with pytest.raises(ValueError, match="weight in"):
        refine_training_landmarks(imgs[:3], lms[:3], build, rounds=1, weight=1.5)
    with pytest.raises(ValueError, match=r"\(k, p, 2\)"):
        refine_training_landmarks(imgs[:3], lms[:2], build, rounds=1)
    with pytest.raises(ValueError, match="refine_weight"):
        AAMParams(refine_weight=-0.1)
    with pytest.raises(ValueError, match="refine_folds"):
        AAMParams(refine_folds=1)
    with pytest.raises(ValueError, match="refine_rounds"):
        RegistrationParams.from_config({"annotation_refinement_rounds": -1})


def test_the_registration_settings_say_how_its_models_are_built():
    p = RegistrationParams.from_config({"annotation_refinement_rounds": 3, "annotation_refinement_weight": 0.25,
                                        "annotation_refinement_folds": 4})
    assert p.aam == AAMParams(refine_rounds=3, refine_weight=0.25, refine_folds=4)
    assert RegistrationParams().aam == AAMParams()   # the dissertation's: the clicks as they are


def test_the_build_settings_are_read_back_from_a_model_file(clicked, tmp_path):
    imgs, lms, _ = clicked
    m = build_aam(imgs[:4], lms[:4], "rgb", AAMParams(levels=2, refine_rounds=1, refine_weight=0.75), n_finger=N_FINGER)
    m.save(tmp_path / "m.npz")
    assert read_params(tmp_path / "m.npz") == m.params
    with pytest.raises(DataError, match="missing"):
        read_params(tmp_path / "none.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(DataError, match="lacks the array 'params'"):
        read_params(tmp_path / "other.npz")
