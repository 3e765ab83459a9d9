"""A pyramid level searched on a regular lattice of its reference pixels (beyond the
dissertation, which searches every pixel).

The search at full resolution is bound by memory traffic: every iteration streams the
model texture and the regression matrix over all ~50 k pixels × 3 channels. On a lattice of
every k-th pixel the same search moves k times fewer bytes. The regression is the least-
squares one *on the lattice*: the residual's Jacobian J is recovered from the stored
regression R = pinv(J) as J = Rᵀ(RRᵀ)⁻¹ (exact for a full-rank J), its lattice rows kept,
and R_S = pinv(J_S) — the regression that learning on those pixels alone would give, with
no rebuild and no change to the model file.

The photometric normalisation (B.31–B.33) needs the frame's β (mean) and α (g·gbar). On the
lattice they are estimated through the current model texture t(c): a and b of
g_S = a·t_S(c) + b are solved from the lattice's Σg and g·gbar, and then α = a·(t(c)·gbar),
β = a·mean(t(c)) + b over the whole frame — exact whenever the image is a photometric
transform of the model texture (the plain lattice mean is biased by the texture's own
structure). The texture modes restricted to the lattice are no longer orthonormal, so a
texture's parameters are their least-squares projection (``projection``).
"""

from __future__ import annotations

import numpy as np

from fingernail.aam.model import Level
from fingernail.aam.warp import Frame
from fingernail.pca import PCAModel


def lattice(pixels: np.ndarray, k: int) -> np.ndarray:
    """Indices of the reference pixels ``(m, 2)`` (integer x, y) on the lattice
    ``(x + s·y) mod k = 0``, s = ⌊√k⌋: about one pixel in k, spread evenly in both
    directions (k = 2 is a checkerboard, k = 4 a centred lattice of spacing 2–2.2 px)."""
    if k < 1:
        raise ValueError(f"lattice step must be >= 1, got {k}")
    s = int(np.sqrt(k))
    x, y = pixels[:, 0], pixels[:, 1]
    return np.flatnonzero((x + s * y) % k == 0)


def lattice_step(n_pixels: int, max_pixels: int | None) -> int:
    """Step k of the lattice that leaves about ``max_pixels`` of ``n_pixels`` (1 = all)."""
    if max_pixels is None or n_pixels <= max_pixels:
        return 1
    return max(1, int(round(n_pixels / max_pixels)))


class LatticeLevel(Level):
    """A :class:`Level` restricted to lattice pixels (see the module docstring); ``gbar``,
    the texture model and the frame are the parent's at those pixels, ``regression`` the
    lattice's own.

    Attributes
    ----------
    parent
        The level of every pixel.
    projection
        Maps the raw product of the lattice texture modes with a normalised texture to
        least-squares texture parameters.
    """

    parent: Level
    projection: np.ndarray


def lattice_level(lv: Level, k: int) -> Level:
    """``lv`` searched on every k-th pixel (:func:`lattice`); ``lv`` itself for k = 1.
    Computed once per level and step and kept on the level."""
    if k <= 1:
        return lv
    cache = lv.cache.setdefault("subsets", {})
    if k not in cache:
        cache[k] = _make_subset(lv, k)
    return cache[k]


def _make_subset(lv: Level, k: int) -> Level:
    f = lv.frame
    m = f.n_pixels
    keep = lattice(f.pixels, k)
    nch = len(lv.gbar) // m
    cols = (np.arange(nch)[:, None] * m + keep[None, :]).ravel()   # channel-major entries kept
    frame = Frame(shape=f.shape, size=f.size, pixels=f.pixels[keep], tri_of_pixel=f.tri_of_pixel[keep],
                  weights=f.weights[keep], triangles=f.triangles)
    comp = lv.texture.components[:, cols]
    texture = PCAModel(mean=lv.texture.mean[cols], components=comp, variances=lv.texture.variances,
                       total_variance=lv.texture.total_variance)
    reg = np.asarray(lv.regression, np.float64)
    jac = reg.T @ np.linalg.inv(reg @ reg.T)            # J = Rᵀ(RRᵀ)⁻¹, (C·m, k_c + 4)
    out = LatticeLevel(frame=frame, gbar=lv.gbar[cols], texture=texture, r=lv.r, appearance=lv.appearance,
                      regression=np.linalg.pinv(jac[cols]), residual_ref=lv.residual_ref)
    out.parent = lv
    out.projection = np.linalg.inv(comp @ comp.T)
    return out
