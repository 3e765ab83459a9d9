"""Force prediction models (dissertation chapter 4)."""

from fingernail.models.eigennail import EigenNailFactory, EigenNailModel, fit_eigennail

__all__ = ["EigenNailFactory", "EigenNailModel", "fit_eigennail"]
