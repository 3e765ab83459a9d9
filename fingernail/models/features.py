"""The feature rows a model is fitted on, per image of a data set (see :data:`~fingernail.models.FEATURES`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from fingernail.io import read_session
from fingernail.io.decoded import image_reader
from fingernail.io.forces import read_forces
from fingernail.landmarks.table import landmark_points
from fingernail.models.fixed_crop import block_factor, crop_pixels, fixed_crop_box
from fingernail.aam import AAM
from fingernail.models.parameters import aam_parameter_features, project_parameters
from fingernail.registration.textures import load_textures, select_channel
from fingernail.vocab import FORCE_COLUMNS

if TYPE_CHECKING:
    from fingernail.models import ModelSpec

CROP_CHUNK = 64
"""Images decoded at a time while cropping."""


def registered_pixels(textures: dict[str, np.ndarray], channel: str) -> np.ndarray:
    """One channel of a textures artefact (:func:`fingernail.registration.textures.load_textures`), float32."""
    x = select_channel(textures["textures"], str(textures["channel"]), int(textures["n_pixels"]), channel)
    return x.astype(np.float32)


def fixed_crop_features(read_images: Callable[[Sequence[int]], list[np.ndarray]], numbers: Sequence[int],
                        image_size: tuple[int, int], training_landmarks: np.ndarray, n_pixels: int,
                        channel: str) -> np.ndarray:
    """Fixed, unregistered crops of every image, float32 ``(n, ≈ n_pixels)``.

    The crop is the bounding box of the training images' landmarks (the finger region as
    annotated, :func:`~fingernail.models.fixed_crop.fixed_crop_box`), identical for every
    image, block-averaged to about ``n_pixels`` pixels — as many as the registered textures.

    Parameters
    ----------
    read_images
        ``read_images(numbers) -> images`` (called on chunks of :data:`CROP_CHUNK`).
    numbers
        Image numbers, in the order of the rows.
    image_size
        ``(width, height)`` of the images.
    training_landmarks
        ``(k, 2)`` landmarks of all training images, stacked.
    n_pixels
        Target pixel count.
    channel
        ``red``, ``green`` or ``blue``.
    """
    w, h = image_size
    box = fixed_crop_box(training_landmarks, (h, w, 3))
    numbers = np.asarray(numbers)
    x = np.concatenate([crop_pixels(read_images(numbers[i:i + CROP_CHUNK]), box, channel=channel,
                                    target_pixels=n_pixels) for i in range(0, len(numbers), CROP_CHUNK)])
    return x.astype(np.float32)


@dataclass(frozen=True)
class Features:
    """What a model of one data set is fitted on.

    Attributes
    ----------
    x
        ``(n, d)`` feature rows (pixels or AAM parameters).
    forces
        ``(n, 3)`` measured Fx, Fy, Fz [N].
    numbers
        ``(n,)`` image numbers of the rows.
    meta
        What the fitted model needs to be applied to a new frame: ``features``, ``variant``,
        ``channel``, ``n_features``, ``intensity_full_scale``, and per kind ``aam`` (the AAM
        artefact whose reference frame the pixels are in), ``parameter`` or the ``crop_*`` box.
    """

    x: np.ndarray
    forces: np.ndarray
    numbers: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)


def load_features(spec: "ModelSpec", variant: str, textures_path: str, *, registration_path: str | None = None,
                  session_dir: str | None = None, forces_path: str | None = None,
                  landmarks_path: str | None = None, aam_path: str | None = None,
                  textures: dict[str, np.ndarray] | None = None, decoded_dir: str | None = None) -> Features:
    """The features of ``spec`` for one data set and variant, from the workflow's artefacts.

    ``registered`` and ``aam_parameters`` rows follow the textures' image order;
    ``fixed_crop`` rows the forces table's. Missing inputs raise ValueError naming them.
    ``textures`` is the already loaded textures artefact, if the caller has it; ``decoded_dir``
    the session's decoded copy (:mod:`fingernail.io.decoded`, made if missing), for fixed crops.
    """
    needs = {"aam_parameters": {"registration_path": registration_path},
             "fixed_crop": {"session_dir": session_dir, "forces_path": forces_path,
                            "landmarks_path": landmarks_path}}.get(spec.features, {})
    missing = [k for k, v in needs.items() if v is None]
    if missing:
        raise ValueError(f"model {spec.name!r} ({spec.features} features) needs {missing}")
    tex = textures if textures is not None else load_textures(textures_path)
    session = read_session(session_dir) if session_dir else None
    numbers = np.asarray(tex["image"], np.int64)
    meta: dict[str, Any] = {"features": spec.features, "variant": variant, "textures": "textures/{variant}.npz"}
    if spec.features == "registered":
        x = registered_pixels(tex, spec.channel)
        meta.update(channel=spec.channel, aam=f"aam/{variant}.npz", n_pixels=int(tex["n_pixels"]),
                    texture_shape=np.asarray(tex["texture_shape"]),
                    normalisation="none: raw intensities of the channel, pixels in the AAM reference frame")
        forces = np.asarray(tex["forces"], np.float64)
    elif spec.features == "aam_parameters":
        reg = pd.read_parquet(registration_path)
        later = reg["registration_pass"].to_numpy() > 1
        if later.any():
            # registered by a rebuilt AAM: project onto the data set's AAM, one space for all rows
            if aam_path is None:
                raise ValueError(f"{registration_path}: {int(later.sum())} image(s) were registered by a rebuilt "
                                 "AAM; the AAM (aam_path) is needed to project them")
            tex_row = {int(k): i for i, k in enumerate(numbers)}
            rows = [tex_row[int(k)] for k in reg.loc[later, "image"]]  # same order as reg[later]
            aam = AAM.load(aam_path)
            # the textures are stored RGB; the AAM's texture model is in its own channel
            g = select_channel(np.asarray(tex["textures"][rows]), str(tex["channel"]), int(tex["n_pixels"]),
                               aam.channel)
            proj = project_parameters(aam, np.stack(landmark_points(reg[later], "landmarks")),
                                      np.asarray(g, np.float64))
            reg = reg.copy()
            reg.loc[later, spec.parameter] = pd.Series(list(proj[spec.parameter]), index=reg.index[later])
        x = aam_parameter_features(reg[["image", spec.parameter]], spec.parameter, numbers,
                                   source=str(registration_path))
        meta.update(parameter=spec.parameter, aam=f"aam/{variant}.npz", n_projected=int(later.sum()))
        forces = np.asarray(tex["forces"], np.float64)
    else:
        table = read_forces(forces_path)
        numbers = table["image"].astype(np.int64).to_numpy()
        lms = np.concatenate(landmark_points(pd.read_parquet(landmarks_path)))
        w, h = session.image_size
        box = fixed_crop_box(lms, (h, w, 3))
        x = fixed_crop_features(image_reader(session, decoded_dir), numbers, session.image_size, lms,
                                int(tex["n_pixels"]), spec.channel)
        meta.update(channel=spec.channel, crop_box=np.array([box.x0, box.y0, box.x1, box.y1]),
                    crop_block=block_factor(box, int(tex["n_pixels"])),
                    normalisation="none: raw intensities, crop block-averaged by crop_block")
        forces = table[list(FORCE_COLUMNS)].to_numpy(np.float64)
    if spec.features != "aam_parameters":
        meta["intensity_full_scale"] = float(2 ** session.bits - 1) if session else 255.0
    meta["n_features"] = int(x.shape[1])
    return Features(x=x, forces=forces, numbers=numbers, meta=meta)
