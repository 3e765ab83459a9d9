"""Force-pixel codec: the measured force lives in pixel (1,1) of each image.

The dissertation encodes the force into the (1, 1) pixel of the image it belongs to
("an effective resolution of 0.047 N", §3.3). Here that pixel is ``img[0, 0]``; its R, G
and B values hold Fx, Fy and Fz mapped linearly onto −6 … +6 N:

    value = round((F + 6 N) / step),   step = 12 N / (2**bits − 1)

so 8-bit images have a step of 12/255 = 0.047 N and 16-bit ones 12/65535 N. A force
outside the span is an error, never clipped.
"""

from __future__ import annotations

import numpy as np

from fingernail.io.errors import CodecError

FORCE_SPAN_N = 6.0
"""Half-span of the encodable force, per axis [N]."""

_DTYPES = {8: np.uint8, 16: np.uint16}


def codec_step(bits: int = 8) -> float:
    """Force per code value [N] for ``bits``-bit images (0.047 N at 8 bits)."""
    _check_bits(bits)
    return 2.0 * FORCE_SPAN_N / (2**bits - 1)


def _check_bits(bits: int) -> None:
    if bits not in _DTYPES:
        raise CodecError(None, f"bit depth must be 8 or 16, got {bits!r}")


def _check_image(image: np.ndarray, bits: int, where: str | None) -> None:
    _check_bits(bits)
    if image.ndim != 3 or image.shape[2] != 3:
        raise CodecError(where, f"expected an RGB image of shape (h, w, 3), got shape {image.shape}")
    if image.dtype != _DTYPES[bits]:
        raise CodecError(
            where,
            f"{bits}-bit codec needs a {np.dtype(_DTYPES[bits]).name} image, got {image.dtype}"
            " (was it written in the other encoding?)",
        )


def force_to_code(force: np.ndarray, bits: int = 8, where: str | None = None) -> np.ndarray:
    """Map forces ``(..., 3)`` [N] to integer code values; raise if any is out of span."""
    f = np.asarray(force, dtype=np.float64)
    if f.shape[-1:] != (3,):
        raise CodecError(where, f"force must have 3 components (Fx, Fy, Fz), got shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise CodecError(where, f"force is not finite: {f.tolist()}")
    # a hair of tolerance so that exactly ±6 N computed in floating point still encodes
    if np.any(np.abs(f) > FORCE_SPAN_N * (1 + 1e-12)):
        raise CodecError(
            where, f"force {np.round(f, 4).tolist()} N is outside the encodable span ±{FORCE_SPAN_N} N"
        )
    code = np.rint((f + FORCE_SPAN_N) / codec_step(bits))
    return np.clip(code, 0, 2**bits - 1).astype(_DTYPES[bits])


def code_to_force(code: np.ndarray, bits: int = 8) -> np.ndarray:
    """Map integer code values ``(..., 3)`` back to forces [N]."""
    return np.asarray(code, dtype=np.float64) * codec_step(bits) - FORCE_SPAN_N


def encode_force(image: np.ndarray, force: np.ndarray, bits: int = 8) -> np.ndarray:
    """Return a copy of ``image`` with ``force`` (Fx, Fy, Fz in N) written into ``img[0, 0]``.

    Parameters
    ----------
    image
        RGB image, ``uint8`` for ``bits=8`` or ``uint16`` for ``bits=16``.
    force
        The measured force, 3 components in N, each within ±6 N.
    bits
        8 or 16.

    Raises
    ------
    CodecError
        If the force is outside ±6 N or the image does not match ``bits``.
    """
    _check_image(image, bits, None)
    out = image.copy()
    out[0, 0, :] = force_to_code(force, bits)
    return out


def decode_force(image: np.ndarray, bits: int = 8, where: str | None = None) -> np.ndarray:
    """Read the force (Fx, Fy, Fz) in N from ``img[0, 0]`` of an RGB image.

    ``where`` names the image in error messages. Decoding a 16-bit image as 8-bit (or the
    reverse) raises :class:`CodecError`.
    """
    _check_image(image, bits, where)
    return code_to_force(image[0, 0, :], bits)
