"""Data-set registration: the refinement loop's bookkeeping (fake search) and a real
sequential registration of synthetic finger images with a repositioning jump."""

import json
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

import fingernail.registration.sequential as reg
from fingernail.aam import FitResult, Pose
from fingernail.registration.sequential import RegistrationFailed, RegistrationParams, register_dataset


@dataclass
class FakeModel:
    training: tuple


def _result(converged: bool, residual: float = 0.1) -> FitResult:
    z = np.zeros(1)
    return FitResult(np.zeros((3, 2)), Pose(0, 0), z, z, z, residual, (1,), converged)


@pytest.fixture
def fake_search(monkeypatch):
    """Images >= 6 converge only once some image >= 6 is in the training set."""
    calls = {"init": 0}

    def fake_fit(model, image, init, params):
        return _result(image < 6 or any(t >= 6 for t in model.training))

    def fake_init(model, image, rng=None, params=None):
        calls["init"] += 1
        image = getattr(image, "image", image)   # the registration passes a SearchImage
        return _result(image < 6 or any(t >= 6 for t in model.training), residual=0.2)

    monkeypatch.setattr(reg, "fit", fake_fit)
    monkeypatch.setattr(reg, "initialise", fake_init)
    return calls


def test_refinement_adds_one_training_image_and_registers_everything(fake_search):
    images = list(range(10))  # the fake search reads the image as its number
    forces = np.zeros((10, 3))
    annotated = []
    out = register_dataset(images, forces, [0, 2], lambda t: FakeModel(tuple(t)), annotated.append,
                           RegistrationParams(max_passes=3), np.random.default_rng(0), progress=False)
    assert len(out.fits) == 10 and all(f.result.converged for f in out.fits)
    assert len(annotated) == 1 and annotated[0] >= 6
    assert out.added == {annotated[0]: 1}
    assert [f.registration_pass for f in out.fits] == [1] * 6 + [2] * 4
    frame = out.to_frame([101 + i for i in range(10)])
    assert frame["image"].tolist() == list(range(101, 111))
    assert frame["converged"].all() and frame["training"].sum() == 3
    # the first image and each re-registered run start from the automatic initialisation
    assert frame["start"].iloc[0] == "auto"


def test_failure_after_the_last_pass_names_the_images(fake_search, monkeypatch):
    monkeypatch.setattr(reg, "fit", lambda *a, **k: _result(False))
    monkeypatch.setattr(reg, "initialise", lambda *a, **k: _result(False))
    names = [f"{k:06d}.png" for k in range(1, 5)]
    with pytest.raises(RegistrationFailed, match=r"S01/index_white 75_rgb: 4 image\(s\) did not converge after "
                                                 r"2 registration pass\(es\): 000001.png, 000002.png"):
        register_dataset(list(range(4)), np.zeros((4, 3)), [0], lambda t: FakeModel(tuple(t)), lambda i: None,
                         RegistrationParams(max_passes=2), np.random.default_rng(0), progress=False,
                         where="S01/index_white 75_rgb", names=names)


def test_jump_triggers_automatic_initialisation(monkeypatch):
    """A search from the previous result with a residual far above the typical one is
    retried from the automatic initialisation, and the better result is kept."""
    monkeypatch.setattr(reg, "fit", lambda model, image, init, params: _result(True, 5.0 if image == 3 else 0.1))
    monkeypatch.setattr(reg, "initialise", lambda model, image, rng=None, params=None: _result(True, 0.12))
    fits = reg.register_sequence(FakeModel(()), list(range(6)), range(6), RegistrationParams(),
                                 np.random.default_rng(0), progress=False)
    assert [fits[i].start for i in range(6)] == ["auto", "previous", "previous", "auto", "previous", "previous"]
    assert fits[3].result.residual == pytest.approx(0.12)


def _finger_frames(shifts):
    """Synthetic frames: a bright ellipse on a textured background, translated by ``shifts`` (px)."""
    import cv2
    rng = np.random.default_rng(4)
    base = (rng.random((200, 160)) * 40).astype(np.uint8)
    base = cv2.GaussianBlur(base, (0, 0), 2)
    cv2.ellipse(base, (80, 100), (35, 55), 0, 0, 360, 200, -1)
    out = []
    for dx, dy in shifts:
        M = np.float32([[1, 0, dx], [0, 1, dy]])
        g = cv2.warpAffine(base, M, (160, 200), borderMode=cv2.BORDER_REFLECT)
        out.append(np.repeat(g[:, :, None], 3, axis=2))
    return out


@pytest.mark.parametrize("shift", [(0.0, 0.0), (3.0, -2.0), (-12.0, 7.0)])
def test_image_shift_is_the_translation_between_frames(shift):
    a, b = _finger_frames([(0.0, 0.0), shift])
    got = reg.image_motion(reg.shift_view(a), reg.shift_view(b))
    assert got.shift_px == pytest.approx(np.hypot(*shift), abs=1.0)
    assert got.response > reg.STILL_RESPONSE and got.moved(5.0) == (np.hypot(*shift) >= 5.0)


@pytest.mark.parametrize("turn_deg, scale", [(10.0, 1.0), (0.0, 1.1)])
def test_a_turned_or_scaled_image_counts_as_moved_though_its_shift_is_small(turn_deg, scale):
    import cv2
    a = _finger_frames([(0.0, 0.0)])[0]
    M = cv2.getRotationMatrix2D((80.0, 100.0), turn_deg, scale)
    b = cv2.warpAffine(a, M, (160, 200), borderMode=cv2.BORDER_REFLECT)
    got = reg.image_motion(reg.shift_view(a), reg.shift_view(b))
    assert got.shift_px < 5.0 and got.moved(5.0)


def test_a_residual_rise_without_image_motion_is_not_a_jump(monkeypatch):
    """With jump_shift_px, a converged search whose residual rose is kept when the image did not
    move (a force change recolours the finger, it does not move it), and still restarts from the
    automatic initialisation when the image moved; without it, both restart."""
    inits = []
    frames = _finger_frames([(0, 0), (0, 0), (0, 0), (0, 0), (20, 0), (20, 0)])
    residual = {0: 0.1, 1: 0.1, 2: 0.1, 3: 5.0, 4: 5.0, 5: 0.1}
    by_id = {id(f): k for k, f in enumerate(frames)}
    monkeypatch.setattr(reg, "fit", lambda model, image, init, params: _result(True, residual[by_id[id(image)]]))

    def fake_init(model, image, rng=None, params=None):
        inits.append(by_id[id(getattr(image, "image", image))])
        return _result(True, 0.12)

    monkeypatch.setattr(reg, "initialise", fake_init)
    for shift_px, expected in ((None, [0, 3, 4]), (5.0, [0, 4])):
        inits.clear()
        fits = reg.register_sequence(FakeModel(()), frames, range(6), RegistrationParams(jump_shift_px=shift_px),
                                     np.random.default_rng(0), progress=False)
        assert inits == expected, shift_px
        assert fits[3].result.residual == pytest.approx(0.12 if shift_px is None else 5.0)
        assert fits[4].start == "auto"


def test_an_image_whose_finger_leaves_the_frame_is_set_aside_with_its_reason(monkeypatch):
    """Unconverged or not, a fit reaching beyond the image sets its image aside instead of
    failing the data set; it is never picked for annotation, and it is named in the table."""
    images = [np.full((24, 32, 3), k, np.uint8) for k in range(8)]   # 32×24 px; the value is the number

    def landmarks(k: int) -> np.ndarray:
        lm = np.array([[5.0, 5.0], [20.0, 5.0], [12.0, 18.0]])
        if k in (5, 6):
            lm[0, 1] = -8.0          # the fingertip above the top edge
        return lm

    def fake_fit(model, image, init, params):
        k = int(image[0, 0, 0])
        return FitResult(landmarks(k), Pose(0, 0), np.zeros(1), np.zeros(1), np.zeros(1), 0.1, (1,), k != 5)

    monkeypatch.setattr(reg, "fit", fake_fit)
    monkeypatch.setattr(reg, "initialise", lambda model, image, rng=None, params=None: fake_fit(model, getattr(image, "image", image), None, None))
    annotated = []
    out = register_dataset(images, np.zeros((8, 3)), [0], lambda t: FakeModel(tuple(t)), annotated.append,
                           RegistrationParams(max_passes=3), np.random.default_rng(0), progress=False)
    assert sorted(out.set_aside) == [5, 6] and annotated == []
    assert out.set_aside[5] == "finger outside the frame: 1 of 3 landmarks beyond the top edge (up to 8.0 px)"
    frame = out.to_frame(range(1, 9))
    assert frame["set_aside"].tolist() == [False] * 5 + [True, True, False]
    assert frame.loc[frame["set_aside"], "set_aside_reason"].str.contains("top edge").all()


def test_frame_reason_names_each_edge_and_respects_the_tolerance():
    size = (32, 24)
    inside = np.array([[0.0, 0.0], [31.0, 23.0], [-0.9, 23.9]])
    assert reg.frame_reason(inside, size, tolerance_px=1.0) == ""
    out = np.array([[-3.0, 5.0], [40.0, 30.0], [10.0, 10.0]])
    why = reg.frame_reason(out, size)
    assert "1 of 3 landmarks beyond the left edge (up to 3.0 px)" in why
    assert "beyond the right edge (up to 9.0 px)" in why and "beyond the bottom edge (up to 7.0 px)" in why
    assert "top" not in why


def test_a_derived_registration_sets_aside_its_own_and_its_source_s_off_frame_images():
    import pandas as pd

    from fingernail.workflow.register import frame_check, method_table

    inside = np.array([[5.0, 5.0], [20.0, 9.0], [12.0, 18.0]])
    below = inside + [0.0, 10.0]                          # reaches y = 28 in a 24 px high image
    table = method_table([1, 2, 3], np.stack([inside, below, inside]), 2, "oracle")
    assert not table["set_aside"].any() and (table["set_aside_reason"] == "").all()
    source = pd.DataFrame({"image": [1, 2, 3], "set_aside": [False, False, True],
                           "set_aside_reason": ["", "", "finger outside the frame: from the source"]})
    out = frame_check(table, (32, 24), 1.0, inherited=source)
    assert out["set_aside"].tolist() == [False, True, True]
    assert out["set_aside_reason"].iloc[1].startswith("finger outside the frame: 1 of 3 landmarks beyond the bottom")
    assert out["set_aside_reason"].iloc[2] == "finger outside the frame: from the source"


@dataclass
class FakeFramedModel(FakeModel):
    channel: str = "rgb"

    @property
    def levels(self):
        return [type("Level", (), {"frame": None})()]


def test_kernel_rounds_add_the_worst_images_and_keep_a_round_only_if_the_kernel_error_falls(monkeypatch):
    # images 15-19 register badly (high kernel error) until one of them is a training image
    def fake_fit(model, image, init, params):
        return _result(True, residual=0.1 if any(t >= 15 for t in model.training) else 0.5)

    def fake_kernel_errors(fits, images, forces, frame, channel, off_frame):
        per = np.array([f.result.residual * 10 if i >= 15 else 1.0 for i, f in sorted(fits.items())])
        per[list(off_frame)] = np.nan
        return float(np.nanmean(per)), per

    monkeypatch.setattr(reg, "fit", fake_fit)
    monkeypatch.setattr(reg, "initialise", lambda model, image, rng=None, params=None: fake_fit(model, image, None, None))
    monkeypatch.setattr(reg, "kernel_errors", fake_kernel_errors)
    images = list(range(20))
    # two force-space groups: the core (0-9) and a shear wedge (10-19)
    forces = np.array([[0.0, 0.0, -1.0]] * 10 + [[2.0, 0.0, -1.0]] * 10)
    annotated = []
    params = RegistrationParams(kernel_rounds=3, kernel_images=2)
    out = register_dataset(images, forces, [0, 2], lambda t: FakeFramedModel(tuple(t)), annotated.append, params,
                           np.random.default_rng(0), progress=False, annotatable=lambda i: i != 19)
    # round 1: the worst image of each group, worst first: one of 15-18 (19 cannot be clicked), then the core's
    assert len(annotated) == 4 and 15 <= annotated[0] <= 18 and annotated[1] < 10
    # round 1 lowered the kernel error and is kept; round 2 did not and is dropped, so the rounds end
    assert sorted(out.training) == sorted([0, 2] + annotated[:2])
    assert out.added == {annotated[0]: 1, annotated[1]: 1}
    assert {f.registration_pass for f in out.fits} == {2}
    assert all(f.result.residual == 0.1 for f in out.fits)
    # without kernel rounds: §3.4.6 as written, nothing added
    annotated.clear()
    out = register_dataset(images, forces, [0, 2], lambda t: FakeFramedModel(tuple(t)), annotated.append,
                           RegistrationParams(), np.random.default_rng(0), progress=False)
    assert annotated == [] and out.training == [0, 2]


def test_registration_settings_come_from_the_configuration():
    p = RegistrationParams.from_config({"max_search_pixels": None, "kernel_rounds": 2, "jump_factor": 2.0})
    assert p.fit.max_pixels is None and p.kernel_rounds == 2 and p.jump_factor == 2.0 and p.max_passes == 3
    assert RegistrationParams.from_config(None) == RegistrationParams()
    with pytest.raises(ValueError, match="unknown registration settings"):
        RegistrationParams.from_config({"kernel_round": 1})
    with pytest.raises(ValueError, match="kernel_rounds must be"):
        RegistrationParams(kernel_rounds=-1)


@given(max_pixels=st.one_of(st.none(), st.integers(1, 20000)), jump_shift=st.one_of(st.none(), st.floats(0, 50)),
       jump_factor=st.floats(1.0, 4.0), passes=st.integers(1, 5), tolerance=st.floats(0, 5),
       kernel=st.tuples(st.integers(0, 3), st.integers(1, 12)), rounds=st.integers(0, 3),
       weight=st.floats(0, 1), folds=st.one_of(st.none(), st.integers(2, 8)), group=st.sampled_from(["all", "force"]))
def test_registration_settings_round_trip_through_their_configuration(max_pixels, jump_shift, jump_factor, passes,
                                                                        tolerance, kernel, rounds, weight, folds,
                                                                        group):
    """What a registration table records (to_config, stored as JSON) gives back the settings it
    was registered with, under every key of the workflow's analysis.registration."""
    from fingernail.aam import FitParams

    p = RegistrationParams(fit=FitParams(max_pixels=max_pixels), jump_shift_px=jump_shift, jump_factor=jump_factor,
                           max_passes=passes, frame_tolerance_px=tolerance, kernel_rounds=kernel[0],
                           kernel_images=kernel[1], annotation_refinement_rounds=rounds,
                           annotation_refinement_weight=weight, annotation_refinement_folds=folds, group_method=group)
    cfg = p.to_config()
    assert set(cfg) == set(RegistrationParams.CONFIG_KEYS)
    assert RegistrationParams.from_config(json.loads(json.dumps(cfg))) == p


def test_settings_a_configuration_cannot_hold_are_not_recorded():
    from dataclasses import replace

    from fingernail.aam import FitParams

    p = RegistrationParams(fit=replace(FitParams(), max_iter=FitParams().max_iter + 5))
    with pytest.raises(ValueError, match="only the search's max_search_pixels"):
        p.to_config()


def test_a_registration_table_records_its_settings_and_refuses_unknown_ones(tmp_path):
    from fingernail.io.atomic import write_parquet
    from fingernail.io.errors import DataError
    from fingernail.registration.sequential import REGISTRATION_SETTINGS, read_registration_settings

    table = pd.DataFrame({"image": [1, 2]})
    p = RegistrationParams.from_config({"max_search_pixels": None, "jump_shift_px": 5})
    write_parquet(tmp_path / "r.parquet", table, summary={REGISTRATION_SETTINGS: p.to_config()})
    assert read_registration_settings(tmp_path / "r.parquet") == p
    write_parquet(tmp_path / "old.parquet", table)
    assert read_registration_settings(tmp_path / "old.parquet") is None
    write_parquet(tmp_path / "bad.parquet", table, summary={REGISTRATION_SETTINGS: {"jump_shft_px": 5}})
    with pytest.raises(DataError, match=r"bad\.parquet: records registration settings this version cannot use: "
                                        r"unknown registration settings \['jump_shft_px'\]"):
        read_registration_settings(tmp_path / "bad.parquet")
    (tmp_path / "cut.parquet").write_bytes((tmp_path / "r.parquet").read_bytes()[:-40])   # cut off mid-write
    with pytest.raises(DataError, match=r"cut\.parquet: the registration table cannot be read"):
        read_registration_settings(tmp_path / "cut.parquet")


def test_only_the_model_building_settings_rebuild_the_models():
    """Rule build_aam's params (RegistrationParams.aam_settings): the refinement's settings, and
    none of the search's, so that a change of the search never rebuilds the models."""
    cfg = {"max_search_pixels": None, "jump_factor": 1.5, "jump_shift_px": 5, "kernel_rounds": 0, "max_passes": 3,
           "annotation_refinement_rounds": 1, "annotation_refinement_weight": 0.5, "annotation_refinement_folds": None}
    got = RegistrationParams.aam_settings(cfg)
    assert got == {"annotation_refinement_rounds": 1, "annotation_refinement_weight": 0.5,
                   "annotation_refinement_folds": None}
    searched = dict(cfg, max_search_pixels=6000, jump_factor=2.0, jump_shift_px=None, kernel_rounds=2, max_passes=1)
    assert RegistrationParams.aam_settings(searched) == got
    assert set(RegistrationParams.AAM_KEYS) <= set(RegistrationParams.CONFIG_KEYS)
    # they are exactly what the models are built with
    assert RegistrationParams.from_config(cfg).aam == RegistrationParams.from_config(got).aam
    with pytest.raises(ValueError, match="jump_shift_px"):
        RegistrationParams(jump_shift_px=-1.0)


def test_after_a_failed_search_the_motion_is_measured_from_the_last_good_image(monkeypatch):
    """The jump rule compares an image with the one the previous good result was fitted on: an
    image after a failure that is back where the last good one was is not a jump, though it
    moved against the failed image between them."""
    inits = []
    frames = _finger_frames([(0, 0), (0, 0), (20, 0), (0, 0)])
    by_id = {id(f): k for k, f in enumerate(frames)}
    residual = {0: 0.1, 1: 0.1, 2: 0.1, 3: 5.0}
    monkeypatch.setattr(reg, "fit", lambda model, image, init, params:
                        _result(by_id[id(image)] != 2, residual[by_id[id(image)]]))

    def fake_init(model, image, rng=None, params=None):
        k = by_id[id(getattr(image, "image", image))]
        inits.append(k)
        return _result(k != 2, 0.12)

    monkeypatch.setattr(reg, "initialise", fake_init)
    fits = reg.register_sequence(FakeModel(()), frames, range(4), RegistrationParams(jump_shift_px=5.0),
                                 np.random.default_rng(0), progress=False)
    assert inits == [0, 2]                       # the first image, and the failed one's retry
    assert not fits[2].result.converged and fits[3].start == "previous"
