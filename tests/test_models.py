"""The model registry and the ForceModel protocol every registered model implements."""

import numpy as np
import pytest

from fingernail.io.errors import DataError
from fingernail.models import FEATURES, MODELS, ForceModel, ModelSpec, get_model, register_model
from fingernail.models.eigennail import EigenNail


def _data(n=60, d=40, seed=0):
    rng = np.random.default_rng(seed)
    f = rng.uniform(-3, 3, (n, 3))
    x = 100 + f @ rng.normal(size=(3, d)) + rng.normal(scale=0.1, size=(n, d))
    return x, f


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_registered_model_fits_predicts_and_round_trips(name, tmp_path):
    spec = get_model(name)
    assert spec.name == name and spec.features in FEATURES and spec.label
    model = spec.make()
    assert isinstance(model, ForceModel)
    x, f = _data()
    fitted = model.fit(x[:45], f[:45])
    pred = fitted.predict(x[45:])
    assert pred.shape == (15, 3) and np.sqrt(np.mean((pred - f[45:]) ** 2)) < 0.1
    fitted.save(tmp_path / "m.npz")
    back = type(fitted).load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.predict(x[45:]), pred)


def test_unknown_model_lists_the_registered_ones():
    with pytest.raises(ValueError, match=r"unknown model 'ridge'.*eigennail.*fixed_crop"):
        get_model("ridge")


def test_a_name_registers_once_and_features_are_checked():
    with pytest.raises(ValueError, match="already registered"):
        register_model(ModelSpec("eigennail", "again", "registered", EigenNail))
    with pytest.raises(ValueError, match="features must be one of"):
        ModelSpec("x", "x", "pixels", EigenNail)


def test_loading_another_model_or_a_missing_file_names_the_file(tmp_path):
    from fingernail.models.base import save_model

    save_model(tmp_path / "other.npz", "lsm", a=np.zeros(2))
    with pytest.raises(DataError, match=r"other\.npz: holds a 'lsm' model, not 'eigennail'"):
        EigenNail.load(tmp_path / "other.npz")
    with pytest.raises(DataError, match="model file is missing"):
        EigenNail.load(tmp_path / "none.npz")
