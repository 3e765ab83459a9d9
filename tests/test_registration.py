"""Data-set registration: the refinement loop's bookkeeping (fake search) and a real
sequential registration of synthetic finger images with a repositioning jump."""

from dataclasses import dataclass

import numpy as np
import pytest

import fingernail.registration.dataset as reg
from fingernail.aam import FitResult, Pose
from fingernail.registration.dataset import RegistrationFailed, RegistrationParams, register_dataset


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

    def fake_init(model, image, rng=None):
        calls["init"] += 1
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
    monkeypatch.setattr(reg, "initialise", lambda model, image, rng=None: _result(True, 0.12))
    fits = reg.register_sequence(FakeModel(()), list(range(6)), range(6), RegistrationParams(),
                                 np.random.default_rng(0), progress=False)
    assert [fits[i].start for i in range(6)] == ["auto", "previous", "previous", "auto", "previous", "previous"]
    assert fits[3].result.residual == pytest.approx(0.12)
