"""Contribution maps of the force models (dissertation §4.5.3.2, eq. 4.10, figs 4.15–4.20).

Each map gives every registered pixel's contribution to one force direction, drawn in the
AAM's mean shape (the reference frame the pixels were sampled in) with the nail outline:

- EigenNail: ``p_j = Σ_i a_ji φ_i √λ_i`` (eq. 4.10) over the EigenNails;
- Linearized Sigmoid Model: the hyperplane coefficients ``a, b, c`` of the kept pixels
  (and the offset ``d``), zero where a pixel was rejected;
- Texture Parameters Model: ``g_j = Σ_i t_ji φ_g,i √λ_g,i`` over the AAM's texture modes
  (in the normalised texture units of the AAM; the green block of RGB models).

As in the dissertation, yellow is a pixel that brightens as the force grows, green one that
darkens, and each map is scaled to (−1, 1) by its largest magnitude. The first column shows
what the model adds the contributions to (its mean pixel image, or ``d``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402

from fingernail.aam import AAM  # noqa: E402
from fingernail.io.atomic import write_figure  # noqa: E402
from fingernail.vocab import RGB  # noqa: E402

NAIL_CMAP = LinearSegmentedColormap.from_list("nail_contribution", ["#1f9e3a", "#000000", "#ffd21f"])
"""Green (negative) – black (none) – yellow (positive), the dissertation's colours."""

DIRECTION_TITLES = {"fx": "Fx", "fy": "Fy", "fz": "Fz"}


def texture_model_maps(aam: AAM, coef: np.ndarray, channel: str = "green") -> dict[str, np.ndarray]:
    """Texture Parameters Model maps ``g_j = Σ_i t_ji φ_g,i √λ_g,i``, one channel block.

    ``coef`` is the fitted ``(k_g, 3)`` coefficient matrix on ``b_g``; the AAM's level-0
    texture modes must have ``k_g`` components. Also returns ``mean`` (the mean texture).
    """
    tex = aam.levels[0].texture
    if coef.shape[0] != tex.n_components:
        raise ValueError(f"the texture model has {coef.shape[0]} coefficients, the AAM {tex.n_components} modes")
    g = (tex.components.T * np.sqrt(tex.variances)) @ coef          # (C·m, 3)
    block = _channel_block(aam, channel)
    out = {d: g[block, j] for j, d in enumerate(DIRECTION_TITLES)}
    out["mean"] = tex.mean[block]
    return out


def _channel_block(aam: AAM, channel: str) -> slice:
    m = aam.n_pixels
    c = RGB.index(channel) if aam.channel == "rgb" else 0
    return slice(c * m, (c + 1) * m)


def frame_image(aam: AAM, values: np.ndarray) -> np.ndarray:
    """One channel's pixel vector as an ``(H, W)`` image of the reference frame (NaN outside)."""
    f = aam.levels[0].frame
    v = np.asarray(values, dtype=np.float64)
    if v.size != f.n_pixels:
        raise ValueError(f"{v.size} values for a frame of {f.n_pixels} pixels")
    img = np.full(f.size, np.nan)
    img[f.pixels[:, 1], f.pixels[:, 0]] = v
    return img


def _outline(ax: plt.Axes, aam: AAM) -> None:
    shape = aam.levels[0].frame.shape
    nail = np.vstack([shape[aam.n_finger:], shape[aam.n_finger:aam.n_finger + 1]])
    ax.plot(nail[:, 0], nail[:, 1], color="white", lw=0.8)
    for a, b in aam.finger_segments:
        ax.plot(shape[a:b, 0], shape[a:b, 1], color="0.6", lw=0.6)


def figure_contributions(aam: AAM, rows: Sequence[tuple[str, Mapping[str, np.ndarray], str]],
                         path: str | os.PathLike[str], title: str = "") -> None:
    """Draw contribution maps: one row per model, columns offset/mean, Fx, Fy, Fz.

    Parameters
    ----------
    aam
        The AAM whose reference frame the pixel vectors are in.
    rows
        ``(label, maps, first_column_title)``; ``maps`` has ``fx, fy, fz`` and optionally
        ``mean`` (or ``d``) for the first column (one value per frame pixel each).
    path
        PNG to write.
    """
    if not rows:
        raise ValueError("no model maps to draw")
    fig, axes = plt.subplots(len(rows), 4, figsize=(11, 2.9 * len(rows)), squeeze=False)
    for r, (label, maps, first) in enumerate(rows):
        base = maps.get("d", maps.get("mean"))
        ax = axes[r, 0]
        if base is not None:
            im = ax.imshow(frame_image(aam, base), cmap="gray")
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
            _outline(ax, aam)
        ax.set_title(first, fontsize=9)
        ax.set_ylabel(label, fontsize=10)
        for c, (d, dt) in enumerate(DIRECTION_TITLES.items(), start=1):
            ax = axes[r, c]
            v = np.asarray(maps[d], dtype=np.float64)
            peak = float(np.nanmax(np.abs(v))) if np.any(np.isfinite(v)) else 0.0
            im = ax.imshow(frame_image(aam, v / peak if peak > 0 else v), cmap=NAIL_CMAP, vmin=-1, vmax=1)
            _outline(ax, aam)
            ax.set_title(f"{dt} (max |·| = {peak:.3g})", fontsize=9)
            if c == 3:
                fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label="contribution (scaled)")
        for ax in axes[r]:
            ax.set_xticks([])
            ax.set_yticks([])
    if title:
        fig.suptitle(title + "   (yellow: brighter with force, green: darker)", fontsize=11)
    fig.tight_layout()
    write_figure(path, fig, dpi=110, tight=False)
