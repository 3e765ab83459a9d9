"""What a force prediction model is: the :class:`ForceModel` protocol and shared helpers.

A model maps one feature row per image (registered pixels, or a registration's
parameters) to the three forces ``(Fx, Fy, Fz)`` in N. It is constructed unfitted with
its settings, ``fit`` returns the fitted model, ``predict`` applies it, ``save``/``load``
keep a fitted model in one NPZ file so that live prediction can reuse it.

A model may also offer the validation shortcut ``prepare(X, F)`` / ``fit_predict(state,
train, test, F_train)`` (one precomputation shared by every split, see
:func:`fingernail.evaluation.validation.validate`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from fingernail.io.atomic import write_npz
from fingernail.io.errors import DataError

MODEL_FORMAT_VERSION = 1


@runtime_checkable
class ForceModel(Protocol):
    """A force prediction model (dissertation chapter 4)."""

    name: str

    def fit(self, x: np.ndarray, f: np.ndarray, **aux: Any) -> "ForceModel":
        """Fit to features ``x`` ``(n, d)`` and measured forces ``f`` ``(n, 3)``; return the fitted model."""

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Forces ``(m, 3)`` [N] for feature rows ``x`` ``(m, d)``."""

    def save(self, path: str | os.PathLike[str], meta: Mapping[str, Any] | None = None) -> None:
        """Write the fitted model and its ``meta`` to an NPZ file (atomically)."""


def check_xf(x: np.ndarray, f: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Validate a feature matrix ``(n, d)`` and, if given, its forces ``(n, 3)``."""
    x = np.asarray(x)
    if x.ndim != 2:
        raise ValueError(f"X must be (n_images, n_features), got shape {x.shape}")
    if f is None:
        return x, None
    f = np.asarray(f, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] != x.shape[0]:
        raise ValueError(f"F must be ({x.shape[0]}, 3) Fx, Fy, Fz to match X, got shape {f.shape}")
    if x.shape[0] < 2:
        raise ValueError(f"need at least 2 images to fit, got {x.shape[0]}")
    return x, f


def lstsq_with_offset(w: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares ``F ≈ w K^T + F_0`` (eqs 4.4, 4.5); returns ``(K^T (k, 3), F_0 (3,))``."""
    a = np.hstack([w, np.ones((w.shape[0], 1))])
    sol, *_ = np.linalg.lstsq(a, f, rcond=None)
    return sol[:-1], sol[-1]


META_PREFIX = "meta_"


def save_model(path: str | os.PathLike[str], name: str, meta: Mapping[str, Any] | None = None,
               **arrays: np.ndarray) -> None:
    """One fitted model as an NPZ: its registry ``name``, the format version and its arrays.

    ``meta`` is what a user needs to apply the model to new frames (variant, channel,
    features, pixel count, intensity scale, …); it is stored as ``meta_<key>`` arrays and
    read back by :func:`read_model_meta`.
    """
    extra = {f"{META_PREFIX}{k}": np.asarray(v) for k, v in (meta or {}).items()}
    write_npz(path, model=np.array(name), format_version=np.array(MODEL_FORMAT_VERSION), **arrays, **extra)


def read_model_meta(path: str | os.PathLike[str]) -> tuple[str, dict[str, Any]]:
    """The registry name of the model in ``path`` and its ``meta`` (scalars as Python values)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            name = str(z["model"]) if "model" in z.files else ""
            meta = {k[len(META_PREFIX):]: (z[k].item() if z[k].ndim == 0 else z[k])
                    for k in z.files if k.startswith(META_PREFIX)}
    except FileNotFoundError:
        raise DataError(path, "model file is missing") from None
    except (OSError, ValueError) as exc:
        raise DataError(path, f"not a model file ({exc})") from None
    if not name:
        raise DataError(path, "not a model file (no 'model' entry)")
    return name, meta


def load_model_arrays(path: str | os.PathLike[str], name: str) -> dict[str, np.ndarray]:
    """The arrays of a model file written by :func:`save_model` for model ``name``.

    Raises :class:`DataError` naming the file if it is missing, of another format version
    or holds another model.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise DataError(path, "model file is missing") from None
    except (OSError, ValueError) as exc:
        raise DataError(path, f"not a model file ({exc})") from None
    if int(arrays.pop("format_version", -1)) != MODEL_FORMAT_VERSION:
        raise DataError(path, f"model file format is not version {MODEL_FORMAT_VERSION}")
    arrays = {k: v for k, v in arrays.items() if not k.startswith(META_PREFIX)}
    stored = str(arrays.pop("model", ""))
    if stored != name:
        raise DataError(path, f"holds a {stored!r} model, not {name!r}")
    return arrays


class LinearMap:
    """``F = x W + b`` precomputed for fast per-frame prediction (eqs 4.2, 4.4 and PLS are linear).

    ``weights`` ``(d, 3)`` and ``bias`` ``(3,)``, in float64: one product per frame instead
    of centring, projecting and mapping (float32 accumulation would save ~20 µs a frame but
    costs ~1e-5 N, the pixels' common offset cancelling in the sum).
    """

    def __init__(self, weights: np.ndarray, bias: np.ndarray) -> None:
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)
        self.bias = np.asarray(bias, dtype=np.float64)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if x.shape[1] != self.weights.shape[0]:
            raise ValueError(f"X has {x.shape[1]} features, the model was fitted on {self.weights.shape[0]}")
        return np.asarray(x, np.float64) @ self.weights + self.bias


def cached(model: object, key: str, make: Any) -> Any:
    """``make()`` computed once per frozen fitted model and kept on it as ``key``."""
    value = model.__dict__.get(key)
    if value is None:
        value = make()
        object.__setattr__(model, key, value)
    return value


def cached_map(model: object, make: Any) -> LinearMap:
    """The :class:`LinearMap` of a frozen fitted model, built once by ``make()``."""
    return cached(model, "_linear_map", lambda: LinearMap(*make()))
