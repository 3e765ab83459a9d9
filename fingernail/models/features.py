"""The feature rows a model is fitted on, per image of a data set (see :data:`~fingernail.models.FEATURES`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from fingernail.models.fixed_crop import crop_pixels, fixed_crop_box
from fingernail.registration.textures import select_channel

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
