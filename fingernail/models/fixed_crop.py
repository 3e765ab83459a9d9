"""Features without registration: one fixed rectangle cropped from every image.

EigenNail on these pixels is the comparison registration is for: the difference between it
and EigenNail on AAM-registered pixels is what registration buys (the bounding-box methods
of §3.2 calibrate partly to finger motion inside the box).

Choice of the rectangle (documented, a parameter of :func:`fixed_crop_box`): the bounding
box of the *mean of the training images' landmarks in image coordinates* (no alignment),
plus an optional margin. The training landmarks come from the annotations, not from the
registration, so the baseline uses nothing the registration produced; the training set
spans the force space (§3.4.1), so its mean landmarks sit where the finger is on average.
Row 0 and column 0 are always excluded because pixel (0, 0) carries the encoded force
(the force-pixel codec) — a crop containing it would leak the answer.

The crop is optionally block-averaged by an integer factor so that its pixel count is
comparable to the registered textures (``target_pixels``); the intensities are returned
unscaled (same units as the images), as float32.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from fingernail.vocab import RGB


@dataclass(frozen=True)
class CropBox:
    """Half-open pixel rectangle ``[x0, x1) × [y0, y1)`` (x right, y down)."""

    x0: int
    y0: int
    x1: int
    y1: int

    def __post_init__(self) -> None:
        if self.x0 < 0 or self.y0 < 0 or self.x1 <= self.x0 or self.y1 <= self.y0:
            raise ValueError(f"invalid crop box x[{self.x0}, {self.x1}) y[{self.y0}, {self.y1})")

    @property
    def width(self) -> int:
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        return self.y1 - self.y0


def fixed_crop_box(landmarks: np.ndarray, image_shape: tuple[int, ...], margin_px: float = 0.0) -> CropBox:
    """Bounding box of the mean landmarks, clipped to the image and off row/column 0.

    Parameters
    ----------
    landmarks
        ``(p, 2)`` landmarks, or ``(n_train, p, 2)`` whose per-point mean is used.
    image_shape
        ``(H, W, …)`` of the images.
    margin_px
        Grown on every side before clipping.
    """
    pts = np.asarray(landmarks, dtype=np.float64)
    if pts.ndim == 3:
        pts = pts.mean(axis=0)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 1 or not np.all(np.isfinite(pts)):
        raise ValueError(f"landmarks must be finite (p, 2) or (n, p, 2) points, got shape {np.shape(landmarks)}")
    h, w = int(image_shape[0]), int(image_shape[1])
    x0 = int(np.floor(pts[:, 0].min() - margin_px))
    y0 = int(np.floor(pts[:, 1].min() - margin_px))
    x1 = int(np.ceil(pts[:, 0].max() + margin_px)) + 1
    y1 = int(np.ceil(pts[:, 1].max() + margin_px)) + 1
    # row 0 / column 0 excluded: img[0, 0] is the force pixel
    box = CropBox(max(x0, 1), max(y0, 1), min(x1, w), min(y1, h))
    if box.width < 1 or box.height < 1:
        raise ValueError(f"landmark bounding box {(x0, y0, x1, y1)} does not overlap the {w}×{h} image")
    return box


def block_factor(box: CropBox, target_pixels: int | None) -> int:
    """The integer block-averaging factor giving about ``target_pixels`` pixels (1 for None)."""
    if target_pixels is None:
        return 1
    if target_pixels < 1:
        raise ValueError(f"target_pixels must be >= 1, got {target_pixels}")
    k = int(np.floor(np.sqrt(box.width * box.height / target_pixels)))
    return max(1, min(k, box.width, box.height))  # at least one block fits


def crop_pixels(
    images: np.ndarray | Iterable[np.ndarray],
    box: CropBox,
    *,
    channel: str = "green",
    target_pixels: int | None = None,
    block: int | None = None,
) -> np.ndarray:
    """Pixel matrix ``(n_images, n_pixels)`` of one fixed crop of every image.

    Parameters
    ----------
    images
        ``(n, H, W, 3)`` RGB stack, or any iterable of ``(H, W, 3)`` arrays (e.g. a
        generator reading PNGs one by one, so the whole set need not be in memory).
    box
        The fixed rectangle, e.g. from :func:`fixed_crop_box`.
    channel
        ``"red"``, ``"green"`` (the pipeline's EigenNail channel) or ``"blue"``.
    target_pixels
        If given, block-average by the integer factor ``floor(sqrt(area / target))`` so the
        result has about ``target_pixels`` pixels (between a quarter of it and, up to
        the dropped trailing rows/columns that do not fill a block, a little over it).
    block
        The block-averaging factor itself (overrides ``target_pixels``), e.g. the
        ``crop_block`` stored with a fitted model.

    Returns
    -------
    ndarray of float32
    """
    if channel not in RGB:
        raise ValueError(f"channel must be one of {RGB}, got {channel!r}")
    if box.x0 == 0 and box.y0 == 0:
        raise ValueError("crop box contains pixel (0, 0), which carries the encoded force")
    c = RGB.index(channel)
    k = int(block) if block is not None else block_factor(box, target_pixels)
    hb, wb = box.height // k, box.width // k
    if hb < 1 or wb < 1:
        raise ValueError(f"crop {box} is smaller than one {k}×{k} block")

    def one(stack: np.ndarray) -> np.ndarray:  # (m, H, W, 3) -> (m, hb*wb)
        if stack.ndim != 4 or stack.shape[3] < 3:
            raise ValueError(f"images must be (H, W, 3) RGB, got shape {stack.shape[1:]}")
        if box.y1 > stack.shape[1] or box.x1 > stack.shape[2]:
            raise ValueError(f"crop {box} exceeds the {stack.shape[2]}×{stack.shape[1]} image")
        sub = stack[:, box.y0:box.y0 + hb * k, box.x0:box.x0 + wb * k, c].astype(np.float32)
        sub = sub.reshape(stack.shape[0], hb, k, wb, k).mean(axis=(2, 4))
        return sub.reshape(stack.shape[0], -1)

    if isinstance(images, np.ndarray):
        return one(images)
    rows = [one(np.asarray(im)[None]) for im in images]  # I/O-bound iteration, one image each
    if not rows:
        raise ValueError("no images given")
    return np.concatenate(rows, axis=0)
