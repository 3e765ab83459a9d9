"""Force prediction models (dissertation chapter 4) and the registry the workflow runs them from.

Each entry of :data:`MODELS` names a model (the workflow's ``{model}`` wildcard and the
``analysis.models`` list of the configuration), the features it is fitted on, and how to
make it. Adding a model is one module implementing :class:`~fingernail.models.base.ForceModel`
and one :func:`register_model` call below.

Features (:mod:`fingernail.models.features`):

- ``registered``: the variant's registered pixels (``textures/{variant}.npz``), one channel;
- ``fixed_crop``: one fixed, unregistered rectangle of the raw images (the comparison
  registration is for, :mod:`fingernail.models.fixed_crop`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from fingernail.models.base import ForceModel
from fingernail.models.eigennail import EigenNail

FEATURES = ("registered", "fixed_crop")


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
        Colour channel of the features (§4.4.2: EigenNail uses green).
    """

    name: str
    label: str
    features: str
    make: Callable[..., ForceModel]
    channel: str = "green"

    def __post_init__(self) -> None:
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {self.features!r}")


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


register_model(ModelSpec("eigennail", "EigenNail, AAM-registered pixels", "registered", EigenNail))
register_model(ModelSpec("fixed_crop", "EigenNail, fixed unregistered crop", "fixed_crop", EigenNail))

__all__ = ["FEATURES", "MODELS", "EigenNail", "ForceModel", "ModelSpec", "get_model", "register_model"]
