"""Shape, Texture and Appearance Parameter Models (dissertation §4.4.3, eq. 4.5).

Each relates one set of AAM parameters of an image to the three forces by linear least
squares with an offset: ``F = S b_s + F_0`` (shape), ``F = T b_g + F_0`` (texture),
``F = A c + F_0`` (appearance). The parameters are those the registration found for every
image (the ``b_s``, ``b_g``, ``c`` columns of ``registration/{variant}.parquet``, see
:func:`aam_parameter_features`). Images registered after the refinement rebuilt the AAM
(``registration_pass > 1``) have coordinates in the rebuilt model's spaces; so that all rows
live in one space, theirs are replaced by the projection of their registered landmarks and
texture onto the data set's AAM (:func:`project_parameters`), and the count is reported.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from fingernail.aam import AAM
from fingernail.aam.search import c_from, params_from_landmarks
from fingernail.aam.texture import normalise as normalise_texture
from fingernail.io.errors import DataError
from fingernail.models.base import check_xf, load_model_arrays, lstsq_with_offset, read_model_meta, save_model

PARAMETERS = {"b_s": "shape", "b_g": "texture", "c": "appearance"}
"""Registration columns and the AAM model they are coordinates of."""


@dataclass(frozen=True, eq=False)
class ParameterModel:
    """``F = K b + F_0`` on one set of AAM parameters ``b`` (eq. 4.5).

    Attributes
    ----------
    parameter
        ``"b_s"``, ``"b_g"`` or ``"c"``.
    coef
        ``(k, 3)`` = ``Kᵀ``; None before fitting.
    offset
        ``(3,)`` = ``F_0``.
    """

    parameter: str = "b_s"
    coef: np.ndarray | None = None
    offset: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.parameter not in PARAMETERS:
            raise ValueError(f"parameter must be one of {sorted(PARAMETERS)}, got {self.parameter!r}")

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"{PARAMETERS[self.parameter]}_params"

    def fit(self, x: np.ndarray, f: np.ndarray, **aux: Any) -> "ParameterModel":
        """Fit to parameter rows ``x`` ``(n, k)`` and forces ``f`` ``(n, 3)``."""
        x, f = check_xf(x, f)
        coef, offset = lstsq_with_offset(np.asarray(x, np.float64), f)
        return replace(self, coef=coef, offset=offset)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Forces ``(n, 3)`` for parameter rows ``x`` ``(n, k)``."""
        if self.coef is None:
            raise ValueError(f"the {self.name} model is not fitted: call fit() first")
        x, _ = check_xf(x)
        if x.shape[1] != self.coef.shape[0]:
            raise ValueError(f"X has {x.shape[1]} parameters, the model was fitted on {self.coef.shape[0]}")
        return np.asarray(x, np.float64) @ self.coef + self.offset

    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None) -> None:
        """Write the fitted model to ``path`` (NPZ)."""
        if self.coef is None:
            raise ValueError(f"the {self.name} model is not fitted: call fit() first")
        save_model(path, self.name, meta, parameter=np.array(self.parameter), coef=self.coef, offset=self.offset)

    @classmethod
    def load(cls, path: str | os.PathLike[str], parameter: str | None = None) -> "ParameterModel":
        """Read a model written by :meth:`save`; ``parameter`` (if given) must match the file's."""
        if parameter is None:
            stored, _ = read_model_meta(path)
            by_name = {f"{kind}_params": p for p, kind in PARAMETERS.items()}
            if stored not in by_name:
                raise DataError(path, f"holds a {stored!r} model, not a parameter model ({sorted(by_name)})")
            parameter = by_name[stored]
        a = load_model_arrays(path, cls(parameter=parameter).name)
        return cls(parameter=str(a["parameter"]), coef=a["coef"], offset=a["offset"])


def aam_parameter_features(registration: pd.DataFrame, parameter: str, numbers: np.ndarray,
                           source: str = "registration") -> np.ndarray:
    """The ``parameter`` vectors of the images ``numbers`` (in that order), ``(n, k)`` float64.

    Parameters
    ----------
    registration
        The registration table (columns ``image``, ``b_s``, ``b_g``, ``c``, ``registration_pass``).
    parameter
        ``"b_s"``, ``"b_g"`` or ``"c"``.
    numbers
        Image numbers of the rows wanted (e.g. the textures' ``image``).
    source
        Label for error messages (the file the table came from).

    Raises
    ------
    ValueError
        An image is missing from the table, or the vectors differ in length (images registered
        by different models: the refinement rebuilt the AAM, so their coordinates are not in
        one space).
    """
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter must be one of {sorted(PARAMETERS)}, got {parameter!r}")
    by_image = registration.set_index("image")[parameter]
    missing = np.setdiff1d(numbers, by_image.index.to_numpy())
    if missing.size:
        raise ValueError(f"{source}: no {parameter} for image(s) {missing[:10].tolist()}")
    rows = [np.asarray(v, np.float64) for v in by_image.loc[numbers]]
    sizes = {r.size for r in rows}
    if len(sizes) != 1:
        raise ValueError(f"{source}: {parameter} vectors have lengths {sorted(sizes)}; the images were "
                         "registered by different AAMs and their parameters are not comparable")
    return np.stack(rows)


def project_parameters(aam: AAM, landmarks: np.ndarray, textures: np.ndarray) -> dict[str, np.ndarray]:
    """``b_s``, ``b_g`` and ``c`` of images projected onto ``aam`` (§4.4.3: "projecting a given
    image onto the corresponding eigenvectors").

    Parameters
    ----------
    aam
        The model whose parameter spaces are wanted.
    landmarks
        ``(n, p, 2)`` registered landmarks (image coordinates).
    textures
        ``(n, C · m)`` the images' registered pixels in the AAM's reference frame and channel
        layout (the textures artefact), unnormalised.
    """
    lv = aam.levels[0]
    b_s = np.stack([params_from_landmarks(aam, lm)[1] for lm in np.asarray(landmarks, np.float64)])
    b_g = lv.texture.project(normalise_texture(np.asarray(textures, np.float64), lv.gbar))
    c = np.stack([c_from(lv, s, g) for s, g in zip(b_s, b_g)])
    return {"b_s": b_s, "b_g": b_g, "c": c}
