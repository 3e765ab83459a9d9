"""Texture: colour channels and the photometric normalisation (§3.4.4, B.4, B.29–B.33)."""

from __future__ import annotations

import numpy as np

from fingernail.vocab import CHANNELS, RGB


def to_channels(image: np.ndarray, channel: str) -> np.ndarray:
    """The image as float32 ``(H, W, C)`` for a channel choice (§3.6.2).

    ``rgb`` keeps the three channels, ``gray`` is their mean, ``red``/``green``/``blue``
    one channel. A 2-D (gray) image is accepted for every choice but ``rgb``.
    """
    if channel not in CHANNELS:
        raise ValueError(f"unknown channel {channel!r}; expected one of {CHANNELS}")
    img = np.asarray(image)
    if img.ndim == 2:
        if channel == "rgb":
            raise ValueError("channel 'rgb' needs an (H, W, 3) image, got a 2-D image")
        return img.astype(np.float32)[:, :, None]
    if img.ndim != 3 or img.shape[2] < 3:
        raise ValueError(f"image must be (H, W) or (H, W, 3), got shape {img.shape}")
    if channel == "gray":
        return channel_mean(img[:, :, 0], img[:, :, 1], img[:, :, 2])[:, :, None]
    if channel == "rgb":
        return img[:, :, :3].astype(np.float32)
    k = RGB.index(channel)
    return img[:, :, k:k + 1].astype(np.float32)


def channel_mean(red: np.ndarray, green: np.ndarray, blue: np.ndarray) -> np.ndarray:
    """The mean of three channel planes in float32, ``((r + g) + b) / 3``.

    Bit for bit what ``mean`` over a channel axis of float32 gives (it adds the three in this
    order and divides once), ten times faster than that reduction over an axis of three:
    the gray variant's every image and texture goes through it.
    """
    out = red.astype(np.float32)
    np.add(out, green, out=out, dtype=np.float32)   # each plane in float32 first, as astype then mean
    np.add(out, blue, out=out, dtype=np.float32)
    out /= np.float32(3)
    return out


def n_channels(channel: str) -> int:
    return 3 if channel == "rgb" else 1


def standardise(g: np.ndarray) -> np.ndarray:
    """``(g − β)/α`` with β, α the mean and standard deviation of ``g`` (B.30)."""
    sd = g.std()
    return (g - g.mean()) / (sd if sd > 0 else 1.0)


def normalise(g: np.ndarray, gbar: np.ndarray) -> np.ndarray:
    """Photometric normalisation of texture(s) ``g`` (``(m,)`` or ``(k, m)``) against the
    standardised mean ``gbar`` (B.31–B.33): ``(g − β)/α`` with β the mean of ``g`` and
    α = ``g^T gbar``. (With ``gbar`` of zero mean and unit variance the result is of order
    1/m; only ratios matter.)"""
    g = np.asarray(g)
    if g.ndim == 1:  # the search's hot path
        gc = g - g.mean()
        alpha = gc @ gbar
        return gc * (1.0 / alpha) if alpha != 0 else gc
    beta = g.mean(axis=-1, keepdims=True)
    alpha = (g - beta) @ gbar
    alpha = np.where(np.abs(alpha) > 0, alpha, 1.0)
    return (g - beta) / (alpha[..., None] if g.ndim > 1 else alpha)


def normalise_set(textures: np.ndarray, tol: float = 1e-10,
                  max_iter: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Iterative normalisation of the training textures (B.29–B.33).

    Returns the normalised textures ``(k, m)`` and the standardised mean ``gbar``.
    """
    g = np.asarray(textures, dtype=np.float64)
    gbar = standardise(g.mean(axis=0))  # B.29–B.30
    for _ in range(max_iter):
        gn = normalise(g, gbar)  # B.31–B.33
        new = standardise(gn.mean(axis=0))
        done = np.max(np.abs(new - gbar)) < tol
        gbar = new
        if done:
            break
    return normalise(g, gbar), gbar
