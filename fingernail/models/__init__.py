"""Force prediction models (dissertation chapter 4) and the registry the workflow runs them from.

Each entry of :data:`MODELS` names a model (the workflow's ``{model}`` wildcard and the
``analysis.models`` list of the configuration), the features it is fitted on, and how to
make it. Adding a model is one module implementing :class:`~fingernail.models.base.ForceModel`
and one :func:`register_model` call below.

Features (:mod:`fingernail.models.features`):

- ``registered``: the variant's registered pixels (``textures/{variant}.npz``), one channel;
- ``fixed_crop``: one fixed, unregistered rectangle of the raw images (the comparison
  registration is for, :mod:`fingernail.models.fixed_crop`);
- ``aam_parameters``: the registration's AAM parameters of each image (``b_s``, ``b_g`` or
  ``c`` of ``registration/{variant}.parquet``, :mod:`fingernail.models.parameters`).

The models (chapter 4 and beyond):

==================  =====================================================  ==============
name                model                                                  features
==================  =====================================================  ==============
eigennail           EigenNail Magnitude Model (§4.4.2)                     registered
eigennail_cv        EigenNail, k by inner cross-validation (beyond)        registered
lsm                 Linearized Sigmoid Model (§4.4.1)                      registered
shape_params        Shape Parameters Model (§4.4.3)                        aam_parameters
texture_params      Texture Parameters Model (§4.4.3)                      aam_parameters
appearance_params   Appearance Parameters Model (§4.4.3)                   aam_parameters
pls                 PLS regression, inner-CV components (beyond)           registered
fixed_crop          EigenNail on a fixed unregistered crop (baseline)      fixed_crop
==================  =====================================================  ==============
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fingernail.io.errors import DataError
from fingernail.models.base import ForceModel, read_model_meta
from fingernail.models.eigennail import EigenNail
from fingernail.models.lsm import SETTINGS as LSM_SETTINGS
from fingernail.models.lsm import LinearizedSigmoid
from fingernail.models.parameters import PARAMETERS, ParameterModel
from fingernail.models.pls import PLS

FEATURES = ("registered", "fixed_crop", "aam_parameters")


@dataclass(frozen=True)
class ModelSpec:
    """A registered model.

    Attributes
    ----------
    name
        Registry key: the ``{model}`` wildcard, the prefix of its summary columns.
    label
        How figures name it.
    features
        One of :data:`FEATURES`.
    make
        ``make(**settings) -> ForceModel`` (unfitted).
    channel
        Colour channel of pixel features (§4.4.2: EigenNail uses green).
    parameter
        For ``aam_parameters`` features: ``b_s``, ``b_g`` or ``c``.
    model_class
        The class with ``load(path)`` reading a saved fitted model.
    """

    name: str
    label: str
    features: str
    make: Callable[..., ForceModel]
    channel: str = "green"
    parameter: str | None = None

    def __post_init__(self) -> None:
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {self.features!r}")
        if (self.features == "aam_parameters") != (self.parameter is not None):
            raise ValueError("a parameter (b_s, b_g, c) is given exactly for aam_parameters features")


MODELS: dict[str, ModelSpec] = {}


def register_model(spec: ModelSpec) -> ModelSpec:
    """Add ``spec`` to :data:`MODELS` (a name may be registered once)."""
    if spec.name in MODELS:
        raise ValueError(f"model {spec.name!r} is already registered")
    MODELS[spec.name] = spec
    return spec


def get_model(name: str) -> ModelSpec:
    """The registered model ``name``; ValueError listing the registered names otherwise."""
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; registered models: {sorted(MODELS)}") from None


def _settings(cls: type, names: tuple[str, ...]) -> Callable[..., ForceModel]:
    """``make(**settings)`` keeping the settings ``cls`` takes (the config passes one set for all)."""
    def make(**settings: Any) -> ForceModel:
        return cls(**{k: v for k, v in settings.items() if k in names})
    return make


register_model(ModelSpec("eigennail", "EigenNail (registered)", "registered",
                         _settings(EigenNail, ("variance_kept",))))
def _eigennail_cv(**settings: Any) -> ForceModel:
    """EigenNail with ``k`` by inner cross-validation (settings ``max_components``, ``inner_folds``)."""
    return EigenNail(components="inner_cv", **{k: v for k, v in settings.items() if k in ("max_components", "inner_folds")})


register_model(ModelSpec("eigennail_cv", "EigenNail (k by inner CV)", "registered", _eigennail_cv))
register_model(ModelSpec("lsm", "Linearized Sigmoid", "registered",
                         _settings(LinearizedSigmoid, LSM_SETTINGS)))
for _parameter, _kind in PARAMETERS.items():
    register_model(ModelSpec(f"{_kind}_params", f"{_kind.capitalize()} Parameters", "aam_parameters",
                             lambda _p=_parameter, **_: ParameterModel(parameter=_p), parameter=_parameter))
register_model(ModelSpec("pls", "PLS (registered)", "registered",
                         _settings(PLS, ("max_components", "inner_folds"))))
register_model(ModelSpec("fixed_crop", "EigenNail (fixed crop)", "fixed_crop",
                         _settings(EigenNail, ("variance_kept",))))


def load_fitted_model(path: str | os.PathLike[str]) -> tuple[ForceModel, dict[str, Any]]:
    """A fitted model saved by the workflow (``models/{model}/{variant}.npz``) and its meta.

    The file names its registry entry; the meta says what the model predicts from
    (variant, channel, features, pixel count, intensity scale).
    """
    name, meta = read_model_meta(path)
    spec = MODELS.get(name)
    if spec is None:
        raise DataError(path, f"holds a model {name!r} that is not registered ({sorted(MODELS)})")
    return type(spec.make()).load(path), meta

__all__ = ["FEATURES", "MODELS", "PLS", "EigenNail", "ForceModel", "LinearizedSigmoid", "ModelSpec",
           "ParameterModel", "get_model", "load_fitted_model", "register_model"]
