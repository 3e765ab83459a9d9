"""Registered textures of a data set: every image's pixels warped to the mean shape.

The ``textures/{variant}.npz`` artefact: ``textures`` (images × pixels, float16 — ample for
0–255 intensities; raw intensities, not photometrically normalised), ``image`` (numbers),
``forces`` ``(n, 3)`` [N], ``channel`` (the stored channel layout: ``rgb`` for every
registration, whatever channel its AAM registers on, so that every variant's force models
read the green pixels of the original image through the variant's landmarks and
triangulation, §3.7), ``n_pixels`` (per channel)
and ``texture_shape`` ``(H, W, C)`` of the reference frame. Pixels are raster-scanned over
the reference mask per channel, channels concatenated (:func:`fingernail.aam.sample_texture`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from fingernail.aam import AAM
from fingernail.aam.texture import channel_mean, n_channels, to_channels
from fingernail.aam.warp import Frame
from fingernail.io.atomic import write_npz
from fingernail.io.errors import DataError
from fingernail.vocab import RGB

TEXTURE_KEYS = ("textures", "image", "forces", "channel", "n_pixels", "texture_shape")
CHUNK_IMAGES = 64
"""Images decoded at a time while sampling (bounds memory to a few frames per worker)."""


def sample_textures(model: AAM, read_images: Callable[[Sequence[int]], list[np.ndarray]],
                    numbers: Sequence[int], landmarks: np.ndarray, channel: str = "rgb") -> np.ndarray:
    """Registered pixels of every image in the AAM's reference frame, ``(n, C · model.n_pixels)``
    float16 (:func:`sample_frame_textures` with ``model``'s full-resolution frame).

    Parameters
    ----------
    model
        The AAM whose mean shape and triangulation are the reference frame.
    read_images
        ``read_images(numbers) -> images``, called on chunks of :data:`CHUNK_IMAGES`.
    numbers
        Image numbers in the order of ``landmarks``.
    landmarks
        ``(n, p, 2)`` registered landmarks of each image.
    channel
        The channels sampled (:func:`fingernail.aam.texture.to_channels`), independent of
        the channel the model registers on; channel-major within each row.
    """
    return sample_frame_textures(model.levels[0].frame, read_images, numbers, landmarks, channel)


def sample_frame_textures(frame: Frame, read_images: Callable[[Sequence[int]], list[np.ndarray]],
                          numbers: Sequence[int], landmarks: np.ndarray, channel: str = "rgb") -> np.ndarray:
    """Registered pixels of every image in ``frame`` (an AAM's, or the generic frame the pooled
    models share), ``(n, C · frame.n_pixels)`` float16; the other arguments as :func:`sample_textures`."""
    numbers = list(numbers)
    c = n_channels(channel)
    x = np.empty((len(numbers), frame.n_pixels * c), np.float16)
    for chunk in range(0, len(numbers), CHUNK_IMAGES):
        for j, img in enumerate(read_images(numbers[chunk:chunk + CHUNK_IMAGES])):
            # the (pixels, C) samples written channel-major straight into the row: 4× faster
            # than a transposed copy cast on assignment
            x[chunk + j].reshape(c, frame.n_pixels)[...] = frame.sample(to_channels(img, channel),
                                                                        landmarks[chunk + j]).T
    return x


def textures_artefact(textures: np.ndarray, numbers: Sequence[int], forces: np.ndarray, model: AAM,
                      channel: str = "rgb") -> dict[str, np.ndarray]:
    """The textures artefact's arrays (:data:`TEXTURE_KEYS`), as :func:`load_textures` reads them."""
    shape = model.texture_shape(0)
    return {"textures": textures, "image": np.asarray(numbers, np.int64), "forces": np.asarray(forces, np.float64),
            "channel": np.array(channel), "n_pixels": np.array(model.n_pixels),
            "texture_shape": np.array((*shape[:2], n_channels(channel)))}


def write_textures(path: str | os.PathLike[str], textures: np.ndarray, numbers: Sequence[int],
                   forces: np.ndarray, model: AAM, channel: str = "rgb") -> dict[str, np.ndarray]:
    """Write the textures artefact (uncompressed NPZ: pixel noise does not compress); returns
    its arrays (:func:`textures_artefact`)."""
    arrays = textures_artefact(textures, numbers, forces, model, channel)
    write_npz(path, compressed=False, **arrays)
    return arrays


def load_textures(path: str | os.PathLike[str], channel: str | None = None) -> dict[str, np.ndarray]:
    """Read a textures artefact; ``channel="green"`` keeps only the green block of RGB textures.

    Raises :class:`DataError` naming the file if it is missing or lacks an array.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise DataError(path, "textures file is missing") from None
    missing = [k for k in TEXTURE_KEYS if k not in d]
    if missing:
        raise DataError(path, f"textures file lacks {missing}")
    if channel is not None:
        d["textures"] = select_channel(d["textures"], str(d["channel"]), int(d["n_pixels"]), channel)
    return d


def select_channel(x: np.ndarray, stored: str, n_pixels: int, wanted: str) -> np.ndarray:
    """The ``wanted`` channel block of textures stored with channel layout ``stored``."""
    if stored == wanted:
        return x
    if stored == "rgb" and wanted in RGB:
        k = RGB.index(wanted)
        return x[:, k * n_pixels:(k + 1) * n_pixels]
    if stored == "rgb" and wanted == "gray":
        return channel_mean(x[:, :n_pixels], x[:, n_pixels:2 * n_pixels], x[:, 2 * n_pixels:3 * n_pixels])
    raise ValueError(f"cannot take the {wanted} channel from {stored} textures")
