"""AAM diagnostics of one data set (dissertation §3.4.3–3.4.6, figs 3.11–3.16, B.7–B.11).

Eight figures, each written atomically as a PNG (matplotlib, Agg backend):

* :func:`figure_shape_modes` — the mean shape with each of the first shape modes at −2σ, 0
  and +2σ (one panel per mode, fig. 3.11);
* :func:`figure_texture_modes` — the mean texture and mean ± 2σ of each of the first texture
  modes in the mean-shape frame, with the difference between the two extremes (fig. 3.13);
* :func:`figure_spectra` — the eigenvalue spectra of the shape, texture and appearance PCAs
  (variance fraction per mode on a log scale, cumulative variance, the number of modes
  kept; figs B.8, B.9, B.11);
* :func:`figure_registered_sample` — registered landmarks over a sample of images;
* :func:`figure_appearance_modes` — the shape and the texture along each of the first
  appearance modes, which move both at once (fig. 3.15);
* :func:`figure_parameter_pairs` — the first three shape, texture and appearance
  parameters of every registered image against each other, the training images in black
  (figs 3.12, 3.14, 3.16);
* :func:`figure_covariance` — covariance and correlation of the shape coordinates and of the
  appearance vector ``[r b_s; b_g]`` over the registered images (figs B.7, B.10);
* :func:`figure_refinement` — the spectra of the initial AAM beside those of the AAM the
  refinement loop rebuilt (§3.4.6), or the statement that no image joined.

:func:`draw_aam_diagnostics` reads a data set's AAM, registration table and images and
writes all of them. The pure helpers :func:`mode_shapes`, :func:`mode_textures`,
:func:`mode_appearance`, :func:`parameter_matrix`, :func:`texture_display` and
:func:`sample_images` compute what the figures draw.

Modes are numbered from 1 (the first mode is the largest), as in the dissertation. Shapes
are in the AAM's model frame (``(n, 2)`` of ``(x, y)``, x right, y down, image-pixel scale)
and are drawn with y down, like the images.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter  # noqa: E402

from fingernail.aam.model import AAM  # noqa: E402
from fingernail.io import DataError, read_images, read_session  # noqa: E402
from fingernail.io.atomic import write_figure  # noqa: E402
from fingernail.landmarks.table import landmark_points  # noqa: E402
from fingernail.pca import PCAModel  # noqa: E402

log = logging.getLogger("fingernail")

FIGURE_KEYS = ("shape_modes", "texture_modes", "spectra", "registered", "appearance_modes", "parameter_pairs",
               "covariance", "refinement")
"""Keys of ``out_paths`` in :func:`draw_aam_diagnostics`, one per figure."""

REGISTRATION_COLUMNS = ("image", "n_finger", "landmarks", "converged")
"""Columns of a registration table the diagnostics read (the others are optional)."""

# colours of −kσ, mean, +kσ (a diverging pair around black: the mean is the reference)
_MODE_COLOURS = ("tab:blue", "black", "tab:red")
# finger (open polyline) and nail (closed loop) over camera images: visible on skin and on
# the dark background
_FINGER_COLOUR = "cyan"
_NAIL_COLOUR = "yellow"
# covariance and correlation as the dissertation draws them (figs B.7, B.10): green negative,
# black near zero, yellow positive
_COVARIANCE_CMAP = LinearSegmentedColormap.from_list(
    "green_black_yellow", [(0.0, "#00c000"), (0.5, "black"), (1.0, "#ffe000")])
_PARAMETERS = {"b_s": "shape", "b_g": "texture", "c": "appearance"}
# percentiles of the texture values mapped to black and white: a robust stretch that a few
# extreme pixels at the mesh border cannot squash
_DISPLAY_PERCENTILES = (0.5, 99.5)


# ----------------------------------------------------------------------------- helpers

def _check_mode(mode: int, pca: PCAModel, what: str) -> int:
    mode = int(mode)
    if not 1 <= mode <= pca.n_components:
        raise ValueError(f"{what} mode {mode} does not exist: the model keeps "
                         f"{pca.n_components} mode(s), numbered from 1")
    return mode


def _sigma_steps(sigmas: float) -> np.ndarray:
    s = float(sigmas)
    if not np.isfinite(s) or s <= 0:
        raise ValueError(f"sigmas must be a positive number of standard deviations, got {sigmas!r}")
    return np.array([-s, 0.0, s])


def _sigma_labels(sigmas: float) -> tuple[str, str, str]:
    s = f"{float(sigmas):g}"
    return f"mean − {s}σ", "mean", f"mean + {s}σ"


def contour_lines(points: np.ndarray, n_finger: int,
                  finger_segments: Sequence[Sequence[int]]) -> tuple[list[np.ndarray], np.ndarray]:
    """The contour lines of one landmark set, as drawn.

    Parameters
    ----------
    points
        ``(n, 2)`` landmarks, the finger points first (``points[:n_finger]``).
    n_finger
        Number of finger landmarks.
    finger_segments
        ``(start, stop)`` index ranges of the finger polylines (one for the point-density
        variants, two for ``sides``; :attr:`AAM.finger_segments`).

    Returns
    -------
    finger, nail
        The finger polylines, open (``points[start:stop]`` each), and the nail loop,
        closed: ``(n − n_finger + 1, 2)`` with the first nail point repeated at the end.
    """
    pts = np.asarray(points, np.float64)
    finger = [pts[int(a):int(b)] for a, b in finger_segments]
    nail = pts[int(n_finger):]
    return finger, np.vstack([nail, nail[:1]]) if len(nail) else nail


def _draw_landmarks(ax: plt.Axes, points: np.ndarray, n_finger: int,
                    finger_segments: Sequence[Sequence[int]], finger_colour: str, nail_colour: str,
                    lw: float = 1.2, ms: float = 2.5, label: str | None = None, alpha: float = 1.0) -> None:
    finger, nail = contour_lines(points, n_finger, finger_segments)
    for i, seg in enumerate(finger):
        ax.plot(seg[:, 0], seg[:, 1], "-", color=finger_colour, lw=lw, alpha=alpha,
                label=label if i == 0 else None)
    if len(nail):
        ax.plot(nail[:, 0], nail[:, 1], "-", color=nail_colour, lw=lw, alpha=alpha,
                label=label if not finger else None)
    pts = np.asarray(points)
    ax.plot(pts[:, 0], pts[:, 1], "o", color=finger_colour, ms=ms, mec="none", alpha=alpha)
    if len(nail):
        ax.plot(pts[n_finger:, 0], pts[n_finger:, 1], "o", color=nail_colour, ms=ms, mec="none", alpha=alpha)


def _as_display_image(image: np.ndarray) -> np.ndarray:
    """An image as floats in [0, 1] for ``imshow`` (8- or 16-bit by its dtype's full scale)."""
    img = np.asarray(image)
    if img.dtype.kind in "ui":
        return img.astype(np.float32) / float(np.iinfo(img.dtype).max)
    img = img.astype(np.float32)
    # float images: [0, 1] already, or 0–255 values as the AAM's own float textures are
    return np.clip(img if np.nanmax(img) <= 1.0 else img / 255.0, 0.0, 1.0)


def _grid(n: int, max_cols: int) -> tuple[int, int]:
    cols = max(1, min(n, max_cols))
    return -(-n // cols), cols


# ----------------------------------------------------------------------------- pure helpers

def mode_shapes(aam: AAM, mode: int, sigmas: float = 2.0) -> np.ndarray:
    """Shapes along one shape mode at ``−sigmas``, 0 and ``+sigmas`` standard deviations.

    ``x(b) = size · (x̄ + b φ_mode)`` with ``b = k √λ_mode`` (eq. 3.4 with one parameter
    non-zero), in the model frame of :attr:`AAM.mean_shape`.

    Parameters
    ----------
    aam
        The model.
    mode
        Shape mode, from 1 (largest variance) to ``aam.shape.n_components``.
    sigmas
        How many standard deviations ``k`` (positive).

    Returns
    -------
    np.ndarray
        ``(3, n, 2)``: the shapes at ``−k``, 0 (the mean shape) and ``+k``.
    """
    m = _check_mode(mode, aam.shape, "shape")
    steps = _sigma_steps(sigmas) * np.sqrt(aam.shape.variances[m - 1])
    b = np.zeros((3, aam.shape.n_components))
    b[:, m - 1] = steps
    return aam.size * aam.shape.reconstruct(b).reshape(3, -1, 2)


def mode_textures(aam: AAM, mode: int, sigmas: float = 2.0, level: int = 0) -> np.ndarray:
    """Textures along one texture mode at ``−sigmas``, 0 and ``+sigmas`` as frame images.

    ``g(b) = ḡ + b φ_mode`` with ``b = k √λ_mode`` (eq. 3.6), unravelled into the mean-shape
    frame of ``level`` by :meth:`AAM.texture_image`. Values are in the model's normalised
    units (B.31–B.33; use :func:`texture_display` to show them).

    Parameters
    ----------
    aam
        The model.
    mode
        Texture mode of ``level``, from 1 to ``aam.levels[level].texture.n_components``.
    sigmas
        How many standard deviations ``k`` (positive).
    level
        Pyramid level (0 = full resolution).

    Returns
    -------
    np.ndarray
        ``(3, H, W, C)`` float64 with ``(H, W, C) = aam.texture_shape(level)``: the textures
        at ``−k``, 0 (the mean texture) and ``+k``; NaN outside the reference mask.
    """
    pca = aam.levels[level].texture
    m = _check_mode(mode, pca, "texture")
    steps = _sigma_steps(sigmas) * np.sqrt(pca.variances[m - 1])
    b = np.zeros((3, pca.n_components))
    b[:, m - 1] = steps
    vectors = pca.reconstruct(b)
    return np.stack([aam.texture_image(v, level, fill=np.nan) for v in vectors])


def mode_appearance(aam: AAM, mode: int, sigmas: float = 2.0, level: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Shapes and textures along one appearance mode at ``−sigmas``, 0 and ``+sigmas``.

    ``c = k √λ_mode`` on one mode gives ``[r b_s; b_g] = c φ_mode`` (§3.4.5, eq. 3.7), so the
    shape ``size · (x̄ + b_s P_s)`` and the texture ``ḡ + b_g P_g`` change together.

    Returns
    -------
    shapes, textures
        ``(3, n, 2)`` in the model frame and ``(3, H, W, C)`` frame images of ``level`` (NaN
        outside the reference mask), at ``−k``, 0 and ``+k``.
    """
    lv = aam.levels[level]
    m = _check_mode(mode, lv.appearance, "appearance")
    c = np.zeros((3, lv.appearance.n_components))
    c[:, m - 1] = _sigma_steps(sigmas) * np.sqrt(lv.appearance.variances[m - 1])
    combined = lv.appearance.reconstruct(c)
    k_s = aam.shape.n_components
    b_s, b_g = combined[:, :k_s] / (lv.r if lv.r else 1.0), combined[:, k_s:]
    shapes = aam.size * aam.shape.reconstruct(b_s).reshape(3, -1, 2)
    textures = np.stack([aam.texture_image(v, level, fill=np.nan) for v in lv.texture.reconstruct(b_g)])
    return shapes, textures


def parameter_matrix(reg: pd.DataFrame, column: str) -> np.ndarray:
    """``(n_images, k)`` of one parameter column of a registration table (``b_s``, ``b_g``, ``c``),
    the shortest length where images differ (a model rebuilt mid-refinement may keep other counts)."""
    if column not in reg.columns:
        raise ValueError(f"the registration table has no {column!r} parameters")
    rows = [np.asarray(v, np.float64) for v in reg[column]]
    k = min(len(r) for r in rows) if rows else 0
    return np.stack([r[:k] for r in rows]) if k else np.zeros((len(rows), 0))


def texture_display(textures: np.ndarray, mean_texture: np.ndarray,
                    limits: tuple[float, float] | None = None) -> tuple[np.ndarray, tuple[float, float]]:
    """Map normalised textures to displayable ``[0, 1]`` images, one map for all.

    The photometric normalisation (B.31–B.33) removed each image's offset β and gain α,
    so the original intensities cannot be recovered. The values are first standardised
    by the mean texture's mean and standard deviation (the mean then becomes the
    standardised mean ḡ of B.30, zero mean and unit variance) and then stretched
    linearly: the ``limits`` (default: the 0.5 and 99.5 percentiles of all the given
    textures) go to 0 and 1, values beyond are clipped. The one affine map is shared by
    every texture and, for RGB, every channel — the normalisation used one β and α for
    the three channels together — so brightness differences between panels and the hues
    within a panel are kept.

    Parameters
    ----------
    textures
        ``(..., H, W, C)`` texture images in normalised units (NaN outside the mask).
    mean_texture
        The model's mean texture (the normalised vector ``texture.mean`` or its image).
    limits
        Standardised values mapped to 0 and 1; computed from ``textures`` when omitted.

    Returns
    -------
    images, limits
        ``(..., H, W, 4)`` RGBA in ``[0, 1]`` (single-channel textures repeated to gray;
        alpha 0 outside the mask) and the limits used.
    """
    t = np.asarray(textures, np.float64)
    ref = np.asarray(mean_texture, np.float64)
    ref = ref[np.isfinite(ref)]
    sd = float(ref.std())
    z = (t - float(ref.mean())) / (sd if sd > 0 else 1.0)
    if limits is None:
        finite = z[np.isfinite(z)]
        if finite.size == 0:
            raise ValueError("no texture pixels to display")
        lo, hi = (float(v) for v in np.percentile(finite, _DISPLAY_PERCENTILES))
        limits = (lo, hi if hi > lo else lo + 1.0)
    lo, hi = limits
    inside = np.all(np.isfinite(z), axis=-1)
    v = np.clip((np.nan_to_num(z, nan=lo) - lo) / (hi - lo), 0.0, 1.0)
    rgb = np.repeat(v, 3, axis=-1) if v.shape[-1] == 1 else v[..., :3]
    return np.concatenate([rgb, inside[..., None].astype(np.float64)], axis=-1), (float(lo), float(hi))


def sample_images(image_numbers: Sequence[int] | np.ndarray, n: int, seed: int = 0) -> list[int]:
    """A reproducible, stratified random sample of ``n`` image numbers.

    The distinct numbers, in capture order (ascending), are split into ``n`` consecutive
    blocks of (nearly) equal length and one image is drawn at random from each block with
    ``numpy.random.default_rng(seed)``. The sample therefore spreads over the whole
    session (every part of the trajectory sequence is represented, unlike a plain random
    draw) without always hitting the same phase of it (unlike an even spacing).

    Parameters
    ----------
    image_numbers
        Candidate image numbers (duplicates are ignored).
    n
        Sample size (at least 1).
    seed
        Seed of the generator: the same numbers, ``n`` and seed give the same sample.

    Returns
    -------
    list[int]
        ``n`` distinct image numbers in ascending order, or all of them when there are
        at most ``n``.
    """
    if int(n) < 1:
        raise ValueError(f"the sample needs at least one image, got n={n}")
    n = int(n)
    numbers = np.unique(np.asarray(image_numbers, dtype=np.int64).ravel())
    if len(numbers) <= n:
        return numbers.tolist()
    edges = np.linspace(0, len(numbers), n + 1).round().astype(np.int64)
    width = np.diff(edges)  # >= 1 because there are more numbers than blocks
    rng = np.random.default_rng(seed)
    pick = edges[:-1] + np.minimum((rng.random(n) * width).astype(np.int64), width - 1)
    return numbers[pick].tolist()


# ----------------------------------------------------------------------------- figures

def figure_shape_modes(aam: AAM, path: str | os.PathLike[str], n_modes: int = 3, sigmas: float = 2.0) -> None:
    """The mean shape with each of the first shape modes at ±``sigmas`` (fig. 3.11 style).

    One panel per mode (the first ``n_modes``, fewer when the model keeps fewer): the
    shapes at −kσ, 0 and +kσ overlaid at true scale in the model frame, y down like the
    images; the finger contour is drawn open, the nail contour closed, landmarks as dots.
    A mode moves the landmarks by a few pixels only, so each panel also draws the
    displacement −kσ → +kσ of every landmark as an arrow, magnified by a stated factor.

    Parameters
    ----------
    aam
        The model.
    path
        PNG to write (atomically).
    n_modes
        How many modes, from the first.
    sigmas
        Standard deviations ``k`` of the extreme shapes.
    """
    k = min(int(n_modes), aam.shape.n_components)
    if k < 1:
        raise ValueError("the shape model has no mode to draw")
    shapes = np.stack([mode_shapes(aam, m, sigmas) for m in range(1, k + 1)])  # (k, 3, n, 2)
    # one arrow magnification for all panels, so their arrows compare: the largest
    # −kσ → +kσ move becomes about a sixth of the shape's extent
    extent = float(np.ptp(aam.mean_shape, axis=0).max())
    move = np.hypot(*(shapes[:, 2] - shapes[:, 0]).transpose(2, 0, 1))
    gain = max(1.0, float(np.round(extent / 6.0 / max(move.max(), 1e-12))))
    total = aam.shape.total_variance
    fig, axes = plt.subplots(1, k, figsize=(3.6 * k, 4.4), squeeze=False)
    labels = _sigma_labels(sigmas)
    for i, ax in enumerate(axes[0]):
        for s, colour, label in zip(shapes[i], _MODE_COLOURS, labels):
            _draw_landmarks(ax, s, aam.n_finger, aam.finger_segments, colour, colour,
                            lw=0.9 if colour == "black" else 1.3, ms=2.0, label=label,
                            alpha=0.8 if colour == "black" else 1.0)
        d = shapes[i, 2] - shapes[i, 0]
        ax.quiver(shapes[i, 1, :, 0], shapes[i, 1, :, 1], gain * d[:, 0], gain * d[:, 1],
                  angles="xy", scale_units="xy", scale=1.0, color="tab:green", width=0.005, alpha=0.8,
                  label=f"move −{sigmas:g}σ → +{sigmas:g}σ (×{gain:g})")
        frac = aam.shape.variances[i] / total if total > 0 else np.nan
        ax.set_title(f"shape mode {i + 1} ({frac:.1%} of variance)\n"
                     f"largest move ±{sigmas:g}σ: {move[i].max() / 2:.1f} px", fontsize=9)
        ax.set_aspect("equal")
        ax.invert_yaxis()  # image coordinates: y down, the fingertip at the top
        ax.set_xlabel("x (px)")
        ax.grid(alpha=0.2)
    axes[0, 0].set_ylabel("y (px, down)")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(f"Shape modes ({aam.n_landmarks} landmarks, {aam.shape.n_components} modes kept; "
                 f"finger open, nail closed; model frame, true scale)", fontsize=10)
    fig.tight_layout(rect=(0, 0.1, 1, 0.97))
    # one legend under the panels, below the axis labels (never over a contour)
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    write_figure(path, fig, dpi=120, tight=False)


def figure_texture_modes(aam: AAM, path: str | os.PathLike[str], n_modes: int = 3, sigmas: float = 2.0,
                         level: int = 0) -> None:
    """The mean texture and mean ± ``sigmas`` of each of the first texture modes (fig. 3.13).

    One row per mode: mean − kσ, mean, mean + kσ in the mean-shape frame of ``level``
    (displayed by :func:`texture_display`, one intensity map for the whole figure), and the
    difference (+kσ) − (−kσ), averaged over the channels, on a diverging scale with the
    mean shape's contours, because a mode changes the colours by a few per cent only.

    Parameters
    ----------
    aam
        The model (RGB or single-channel).
    path
        PNG to write (atomically).
    n_modes
        How many modes, from the first (fewer when the model keeps fewer).
    sigmas
        Standard deviations ``k`` of the extremes.
    level
        Pyramid level (0 = full resolution).
    """
    lv = aam.levels[level]
    k = min(int(n_modes), lv.texture.n_components)
    if k < 1:
        raise ValueError("the texture model has no mode to draw")
    tex = np.stack([mode_textures(aam, m, sigmas, level) for m in range(1, k + 1)])  # (k, 3, H, W, C)
    rgba, limits = texture_display(tex, lv.texture.mean)
    sd = float(lv.texture.mean.std()) or 1.0
    # difference in the same standardised units as the display (standard deviations of
    # the mean texture), channel mean: where the mode brightens (+) or darkens (−)
    diff = (tex[:, 2] - tex[:, 0]).mean(axis=-1) / sd
    lim = float(np.nanpercentile(np.abs(diff), 99.5)) or 1.0
    h, w, c = aam.texture_shape(level)
    # panel size from the frame's aspect, so that the images, not white space, fill the rows
    pw = 2.4
    ph = pw * h / w + 0.3
    fig_h = k * ph + 0.6
    fig, axes = plt.subplots(k, 4, figsize=(4 * pw + 1.2, fig_h), squeeze=False, layout="constrained")
    labels = _sigma_labels(sigmas)
    total = lv.texture.total_variance
    for i in range(k):
        for j in range(3):
            ax = axes[i, j]
            ax.imshow(rgba[i, j], interpolation="nearest")
            ax.set_title(labels[j], fontsize=9)
        im = axes[i, 3].imshow(diff[i], cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
        _draw_landmarks(axes[i, 3], lv.frame.shape, aam.n_finger, aam.finger_segments, "0.3", "0.3",
                        lw=0.6, ms=0.0)
        axes[i, 3].set_title(f"(+{sigmas:g}σ) − (−{sigmas:g}σ)", fontsize=9)
        frac = lv.texture.variances[i] / total if total > 0 else np.nan
        axes[i, 0].set_ylabel(f"texture mode {i + 1}\n({frac:.1%} of variance)", fontsize=9)
        fig.colorbar(im, ax=axes[i, 3], fraction=0.046, pad=0.03).ax.tick_params(labelsize=7)
        for ax in axes[i]:
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)  # row-major images: row 0 at the top
    chan = "RGB" if c == 3 else f"{aam.channel} channel"
    fig.suptitle(f"Texture modes ({chan}, level {level}, {lv.frame.n_pixels} pixels, "
                 f"{lv.texture.n_components} modes kept)\nnormalised textures shown standardised "
                 f"(mean texture: mean 0, SD 1), {limits[0]:.2f}…{limits[1]:.2f} → black…white; "
                 "difference in the same units", fontsize=9)

    write_figure(path, fig, dpi=120, tight=False)


def _spectrum_panel(ax: plt.Axes, pca: PCAModel, title: str, variance_kept: float,
                    max_modes: int | None, note: str = "") -> plt.Axes:
    """Draw one spectrum; returns the twin axis of the cumulative fraction."""
    k = pca.n_components
    total = pca.total_variance
    x = np.arange(1, k + 1)
    frac = pca.variances / total if total > 0 else np.zeros(k)
    ax.semilogy(x, np.where(frac > 0, frac, np.nan), "o-", color="tab:blue", label="fraction per mode")
    # percent labels at 1-2-5 steps: "20 %" reads faster than "2 × 10⁻¹"
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{100 * v:.3g} %"))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_ylabel("fraction of total variance (log)", color="tab:blue", fontsize=9)
    ax.set_xlabel("mode")
    ax.set_xlim(0.5, max(k, 1) + 0.5)
    ax.set_xticks(x if k <= 20 else np.unique(np.linspace(1, k, 10).round().astype(int)))
    ax.grid(alpha=0.3, which="both")
    ax2 = ax.twinx()
    ax2.plot(x, np.cumsum(frac), "s--", color="tab:orange", ms=4, label="cumulative")
    ax2.axhline(variance_kept, color="0.4", lw=0.8, ls=":", label=f"{variance_kept:.0%} threshold")
    ax2.set_ylim(0, 1.05)
    ax2.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{100 * v:.0f} %"))
    ax2.set_ylabel("cumulative fraction", color="tab:orange", fontsize=9)
    ax.axvline(k, color="tab:red", lw=1.0, ls="-.", label="modes kept")
    ax.set_ylim(top=min(1.0, 1.6 * float(frac.max())) if k else 1.0)
    # only the kept eigenvalues are stored with the model: say what the rest add up to
    rest = max(0.0, 1.0 - float(frac.sum()))
    text = f"kept {k} modes: {pca.explained_fraction:.2%} of the variance; discarded {rest:.2%}"
    if max_modes is not None:
        text += f"\nat most {max_modes} non-zero modes exist" + (" (all kept)" if k >= max_modes else "")
    if note:
        text += "\n" + note
    # under the axes, where it cannot hide a point of the spectrum
    ax.text(0.5, -0.2, text, transform=ax.transAxes, ha="center", va="top", fontsize=8)
    ax.set_title(title, fontsize=10)
    return ax2


def figure_spectra(aam: AAM, path: str | os.PathLike[str], level: int = 0, n_training: int | None = None) -> None:
    """Eigenvalue spectra of the shape, texture and appearance PCAs (figs B.8, B.9, B.11).

    Per model: the variance fraction of every kept mode (log scale), the cumulative
    fraction with the threshold of :attr:`AAMParams.variance_kept` (99 %, B.27), and the
    number of modes kept. The model file stores only the kept eigenvalues and the total,
    so discarded modes appear as their summed fraction. The appearance panel states the
    share of its variance that the weighted shape parameters ``r b_s`` carry (§3.4.5).

    Parameters
    ----------
    aam
        The model.
    path
        PNG to write (atomically).
    level
        Pyramid level of the texture and appearance models (0 = full resolution).
    n_training
        Training images of the model, when known: a PCA of them has at most
        ``n_training − 1`` non-zero modes, which the panels state.
    """
    lv = aam.levels[level]
    max_modes = None if n_training is None else max(int(n_training) - 1, 0)
    shape_var = lv.r ** 2 * aam.shape.variances.sum()
    share = shape_var / (shape_var + lv.texture.variances.sum()) if shape_var > 0 else 0.0
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.8))
    vk = aam.params.variance_kept
    twin = _spectrum_panel(axes[0], aam.shape, f"shape ({aam.n_landmarks} landmarks)", vk,
                           None if max_modes is None else min(max_modes, 2 * aam.n_landmarks))
    _spectrum_panel(axes[1], lv.texture, f"texture (level {level}, {lv.frame.n_pixels} px × {aam.n_channels})",
                    vk, max_modes)
    _spectrum_panel(axes[2], lv.appearance, f"appearance (level {level})", vk,
                    None if max_modes is None else min(max_modes, aam.shape.n_components + lv.texture.n_components),
                    note=f"shape weight r = {lv.r:.3g} ({aam.params.appearance_weight}): "
                         f"r·b_s carries {share:.2%} of the variance")
    fig.suptitle("Eigenvalue spectra of the AAM" + (f" ({n_training} training images)" if n_training else ""),
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    # one legend for the three panels, under them: inside a panel it would hide a curve
    handles, names = [], []
    for a in (axes[0], twin):
        h, l = a.get_legend_handles_labels()
        handles += h
        names += l
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=8, frameon=False)
    write_figure(path, fig, dpi=120, tight=False)


def figure_registered_sample(images: Sequence[np.ndarray], landmarks: Sequence[np.ndarray],
                             path: str | os.PathLike[str], n: int = 6, titles: Sequence[str] | None = None,
                             n_finger: int | None = None,
                             finger_segments: Sequence[Sequence[int]] | None = None,
                             title_colours: Sequence[str] | None = None) -> None:
    """Registered landmarks over images, one panel each (the first ``n``).

    Which images is the caller's choice (see :func:`sample_images`). Each panel shows the
    image (y down) zoomed to the landmarks with a margin; the finger contour is drawn as
    open polylines, the nail as a closed loop, landmarks as dots. Without ``n_finger`` the
    landmarks are drawn as dots only.

    Parameters
    ----------
    images
        ``(H, W, 3)`` RGB or ``(H, W)`` gray images (8- or 16-bit, or floats in [0, 1]).
    landmarks
        ``(p, 2)`` registered ``(x, y)`` landmarks of each image.
    path
        PNG to write (atomically).
    n
        At most this many panels (three per row).
    titles
        One title per image (default: its position in the sample).
    n_finger, finger_segments
        The landmark layout (finger points first); ``finger_segments`` defaults to one
        polyline ``((0, n_finger),)``.
    title_colours
        One title colour per image (e.g. red for an unconverged registration).
    """
    if len(images) != len(landmarks):
        raise ValueError(f"{len(images)} images but {len(landmarks)} landmark sets")
    if titles is not None and len(titles) != len(images):
        raise ValueError(f"{len(images)} images but {len(titles)} titles")
    count = min(int(n), len(images))
    if count < 1:
        raise ValueError("no image to draw")
    rows, cols = _grid(count, 3)
    segs = finger_segments if finger_segments is not None else (((0, n_finger),) if n_finger else ())
    shown = [_as_display_image(images[i]) for i in range(count)]
    pts = [np.asarray(landmarks[i], np.float64).reshape(-1, 2) for i in range(count)]
    # view of each panel: the landmarks with a fifth of their extent as margin, inside the image
    views = []
    for img, lm in zip(shown, pts):
        lo, hi = lm.min(axis=0), lm.max(axis=0)
        pad = 0.2 * (hi - lo).max()
        hgt, wid = img.shape[:2]
        views.append((max(lo[0] - pad, -0.5), min(hi[0] + pad, wid - 0.5),
                      max(lo[1] - pad, -0.5), min(hi[1] + pad, hgt - 0.5)))
    v = np.array(views)
    aspect = float(np.median((v[:, 3] - v[:, 2]) / np.maximum(v[:, 1] - v[:, 0], 1.0)))
    pw = 3.4
    fig, axes = plt.subplots(rows, cols, figsize=(pw * cols, rows * (pw * min(max(aspect, 0.4), 2.0) + 0.6) + 0.4),
                             squeeze=False)
    for i, ax in enumerate(axes.ravel()):
        if i >= count:
            ax.set_visible(False)
            continue
        img, lm, (x0, x1, y0, y1) = shown[i], pts[i], views[i]
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None, vmin=0, vmax=1, interpolation="nearest")
        if n_finger is not None:
            _draw_landmarks(ax, lm, n_finger, segs, _FINGER_COLOUR, _NAIL_COLOUR, lw=1.0, ms=2.5)
        else:
            ax.plot(lm[:, 0], lm[:, 1], "o", color=_FINGER_COLOUR, ms=2.5, mec="none")
        ax.set_xlim(x0, x1)
        ax.set_ylim(y1, y0)  # y down, row 0 at the top
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(titles[i] if titles is not None else f"sample {i + 1}", fontsize=9,
                     color=title_colours[i] if title_colours is not None else "black")
    fig.suptitle(f"Registered landmarks ({count} image(s); finger {_FINGER_COLOUR}, nail {_NAIL_COLOUR})",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1.0 - 0.35 / fig.get_figheight()))
    write_figure(path, fig, dpi=120, tight=False)


def figure_appearance_modes(aam: AAM, path: str | os.PathLike[str], n_modes: int = 2, sigmas: float = 2.0,
                            level: int = 0) -> None:
    """The first appearance modes (fig. 3.15): per mode, the shapes at −kσ, 0, +kσ with the
    landmarks' move (magnified, as :func:`figure_shape_modes`), the textures at ±kσ and their
    difference (as :func:`figure_texture_modes`), all from the one parameter ``c``."""
    lv = aam.levels[level]
    k = min(int(n_modes), lv.appearance.n_components)
    if k < 1:
        raise ValueError("the appearance model has no mode to draw")
    modes = [mode_appearance(aam, m, sigmas, level) for m in range(1, k + 1)]
    shapes = np.stack([m[0] for m in modes])                       # (k, 3, n, 2)
    tex = np.stack([m[1] for m in modes])                          # (k, 3, H, W, C)
    rgba, limits = texture_display(tex, lv.texture.mean)
    sd = float(lv.texture.mean.std()) or 1.0
    diff = (tex[:, 2] - tex[:, 0]).mean(axis=-1) / sd
    lim = float(np.nanpercentile(np.abs(diff), 99.5)) or 1.0
    extent = float(np.ptp(aam.mean_shape, axis=0).max())
    move = np.hypot(*(shapes[:, 2] - shapes[:, 0]).transpose(2, 0, 1))
    gain = max(1.0, float(np.round(extent / 6.0 / max(move.max(), 1e-12))))
    h, w, _ = aam.texture_shape(level)
    pw = 2.6
    fig, axes = plt.subplots(k, 4, figsize=(4 * pw + 1.2, k * (pw * max(h / w, 0.8) + 0.5) + 0.8), squeeze=False,
                             layout="constrained")
    labels = _sigma_labels(sigmas)
    total = lv.appearance.total_variance
    for i in range(k):
        ax = axes[i, 0]
        for shp, colour, label in zip(shapes[i], _MODE_COLOURS, labels):
            _draw_landmarks(ax, shp, aam.n_finger, aam.finger_segments, colour, colour,
                            lw=0.9 if colour == "black" else 1.2, ms=1.5, label=label)
        d = shapes[i, 2] - shapes[i, 0]
        ax.quiver(shapes[i, 1, :, 0], shapes[i, 1, :, 1], gain * d[:, 0], gain * d[:, 1], angles="xy",
                  scale_units="xy", scale=1.0, color="tab:green", width=0.006, alpha=0.8)
        ax.set_aspect("equal")
        ax.invert_yaxis()
        ax.set_xticks([])
        ax.set_yticks([])
        frac = lv.appearance.variances[i] / total if total > 0 else np.nan
        ax.set_title(f"shape, move ×{gain:g} (largest ±{sigmas:g}σ: {move[i].max() / 2:.1f} px)", fontsize=8)
        ax.set_ylabel(f"appearance mode {i + 1}\n({frac:.1%} of variance)", fontsize=9)
        for j, col in ((0, 1), (2, 2)):
            axes[i, col].imshow(rgba[i, j], interpolation="nearest")
            axes[i, col].set_title(f"texture, {labels[j]}", fontsize=8)
        im = axes[i, 3].imshow(diff[i], cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
        _draw_landmarks(axes[i, 3], lv.frame.shape, aam.n_finger, aam.finger_segments, "0.3", "0.3", lw=0.6, ms=0.0)
        axes[i, 3].set_title(f"texture (+{sigmas:g}σ) − (−{sigmas:g}σ)", fontsize=8)
        fig.colorbar(im, ax=axes[i, 3], fraction=0.046, pad=0.03).ax.tick_params(labelsize=7)
        for ax in axes[i, 1:]:
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=len(names), fontsize=8, frameon=False)
    fig.suptitle(f"Appearance modes (level {level}, {lv.appearance.n_components} modes kept, shape weight "
                 f"r = {lv.r:.3g}): one parameter moves the shape and the colours together\ntextures standardised "
                 f"as in the texture modes, {limits[0]:.2f}…{limits[1]:.2f} → black…white", fontsize=9)
    write_figure(path, fig, dpi=120, tight=False)


def figure_parameter_pairs(reg: pd.DataFrame, path: str | os.PathLike[str], n_params: int = 3) -> None:
    """The first ``n_params`` shape, texture and appearance parameters of every registered image
    against each other (figs 3.12, 3.14, 3.16): all images grey, the training images black.
    Structure (curves, clusters) would say that the linear model of the PCA misses a relationship."""
    training = reg["training"].astype(bool).to_numpy() if "training" in reg.columns else np.zeros(len(reg), bool)
    mats = {c: parameter_matrix(reg, c) for c in _PARAMETERS if c in reg.columns}
    if not mats:
        raise ValueError("the registration table has no AAM parameters (b_s, b_g, c)")
    k = min(int(n_params), min(m.shape[1] for m in mats.values()))
    if k < 2:
        raise ValueError("parameter pairs need at least two parameters of each kind")
    pairs = [(a, b) for a in range(k) for b in range(a + 1, k)]
    fig, axes = plt.subplots(len(mats), len(pairs), figsize=(3.2 * len(pairs), 3.0 * len(mats)), squeeze=False)
    for row, (col, m) in enumerate(mats.items()):
        for j, (a, b) in enumerate(pairs):
            ax = axes[row, j]
            ax.plot(m[~training, a], m[~training, b], ".", color="0.65", ms=2.5, mec="none", label="all images")
            ax.plot(m[training, a], m[training, b], "o", color="black", ms=3.5, mec="none", label="training images")
            ax.set_xlabel(f"{col}[{a + 1}]", fontsize=8)
            ax.set_ylabel(f"{col}[{b + 1}]", fontsize=8)
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.ticklabel_format(style="sci", scilimits=(-2, 3))   # texture parameters are ~1e-4
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_title(f"{_PARAMETERS[col]} parameters", fontsize=9, loc="left")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(f"AAM parameter pairs of {len(reg)} registered images ({int(training.sum())} training)", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    fig.legend(handles, names, loc="lower center", ncol=2, fontsize=8, frameon=False)
    write_figure(path, fig, dpi=120, tight=False)


def figure_covariance(aam: AAM, reg: pd.DataFrame, path: str | os.PathLike[str], level: int = 0) -> None:
    """Covariance and correlation (figs B.7, B.10) of the shape coordinates ``(x_1, y_1, …)`` in
    the model frame and of the appearance vector ``[r b_s; b_g]``, over the registered images
    (the dissertation's colours: green negative, black zero, yellow positive)."""
    b_s = parameter_matrix(reg, "b_s")[:, :aam.shape.n_components]
    b_g = parameter_matrix(reg, "b_g")[:, :aam.levels[level].texture.n_components]
    if len(reg) < 3 or b_s.shape[1] < 1 or b_g.shape[1] < 1:
        raise ValueError("covariance needs at least three registered images with shape and texture parameters")
    coords = aam.size * aam.shape.reconstruct(b_s)                   # (n, 2p): x1, y1, x2, y2, …
    order = np.r_[0:coords.shape[1]:2, 1:coords.shape[1]:2]           # all x, then all y
    combined = np.hstack([aam.levels[level].r * b_s, b_g])
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 9.0))
    for row, (x, name, ticks) in enumerate(((coords[:, order], "shape coordinates (x then y)", None),
                                            (combined, f"appearance vector [r b_s ({b_s.shape[1]}); "
                                                       f"b_g ({b_g.shape[1]})]", b_s.shape[1]))):
        cov = np.cov(x, rowvar=False)
        sd = np.sqrt(np.clip(np.diag(cov), 0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = np.where(np.outer(sd, sd) > 0, cov / np.outer(sd, sd), 0.0)
        lim = float(np.abs(cov).max()) or 1.0
        for col, (m, what, vlim) in enumerate(((cov, "covariance", lim), (corr, "correlation", 1.0))):
            ax = axes[row, col]
            im = ax.imshow(m, cmap=_COVARIANCE_CMAP, vmin=-vlim, vmax=vlim, interpolation="nearest")
            ax.set_title(f"{what} of the {name}", fontsize=9)
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03).ax.tick_params(labelsize=7)
            half = coords.shape[1] // 2
            for edge in ((half,) if ticks is None else (ticks,)):
                ax.axhline(edge - 0.5, color="white", lw=0.6)
                ax.axvline(edge - 0.5, color="white", lw=0.6)
            ax.tick_params(labelsize=7)
    fig.suptitle(f"Covariance of the shape and appearance variation over {len(reg)} registered images", fontsize=10)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


def figure_refinement(initial: AAM, refined: AAM | None, path: str | os.PathLike[str], n_initial: int | None = None,
                      n_added: int = 0, level: int = 0) -> None:
    """The shape, texture and appearance spectra of the initial AAM beside those of the AAM the
    refinement loop rebuilt with the images it added (§3.4.6); ``refined=None``: no image joined,
    the registration searched with the initial model throughout (said on the figure)."""
    models = [("initial", initial, "tab:blue")] + ([("refined", refined, "tab:red")] if refined is not None else [])
    fig, axes = plt.subplots(1, 3, figsize=(14.0, 4.2))
    for ax, (kind, get) in zip(axes, (("shape", lambda a: a.shape), ("texture", lambda a: a.levels[level].texture),
                                      ("appearance", lambda a: a.levels[level].appearance))):
        for label, model, colour in models:
            pca = get(model)
            frac = pca.variances / pca.total_variance if pca.total_variance > 0 else np.zeros(pca.n_components)
            ax.semilogy(np.arange(1, frac.size + 1), np.where(frac > 0, frac, np.nan), "o-", ms=3, color=colour,
                        label=f"{label}: {pca.n_components} modes, {pca.explained_fraction:.1%}")
        ax.set_title(f"{kind} spectrum", fontsize=10)
        ax.set_xlabel("mode")
        ax.set_ylabel("fraction of total variance (log)", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    n0 = "" if n_initial is None else f"{n_initial} training images"
    if refined is None:
        note = f"no image joined the training set during refinement: the initial AAM ({n0}) is the only one"
    else:
        note = f"initial AAM ({n0}) and the AAM rebuilt with the {n_added} image(s) the refinement added"
    fig.suptitle(f"Refinement loop (§3.4.6): {note}", fontsize=10)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


# ----------------------------------------------------------------------------- data set

def read_registration(registration_path: str | os.PathLike[str], aam: AAM | None = None) -> pd.DataFrame:
    """A registration table with the columns the diagnostics need, checked.

    Raises
    ------
    DataError
        Missing or unreadable file, a missing column, or landmarks that do not match
        ``aam`` (count per image or number of finger landmarks).
    """
    p = Path(registration_path)
    if not p.is_file():
        raise DataError(p, "registration table is missing")
    try:
        reg = pd.read_parquet(p)
    except (OSError, ValueError) as exc:
        raise DataError(p, f"not a readable Parquet file ({exc})") from None
    missing = [c for c in REGISTRATION_COLUMNS if c not in reg.columns]
    if missing:
        raise DataError(p, f"registration table lacks the column(s) {', '.join(missing)}")
    if reg.empty:
        raise DataError(p, "registration table has no images")
    dup = reg["image"].duplicated()
    if dup.any():
        raise DataError(p, "image listed more than once", image=int(reg.loc[dup, "image"].iloc[0]))
    if aam is not None:
        sizes = np.array([len(v) for v in reg["landmarks"]])
        bad = np.flatnonzero(sizes != 2 * aam.n_landmarks)
        if bad.size:
            raise DataError(p, f"{sizes[bad[0]] // 2} landmarks but the AAM has {aam.n_landmarks}",
                            image=int(reg["image"].iloc[bad[0]]))
        nf = set(reg["n_finger"].astype(int))
        if nf != {aam.n_finger}:
            raise DataError(p, f"n_finger {sorted(nf)} but the AAM has {aam.n_finger} finger landmarks")
    return reg


def draw_aam_diagnostics(aam_path: str | os.PathLike[str], registration_path: str | os.PathLike[str],
                         session_dir: str | os.PathLike[str], out_paths: Mapping[str, str | os.PathLike[str]],
                         n_sample: int = 6, seed: int = 0, refined: AAM | None = None) -> list[int]:
    """The AAM diagnostics of one data set (:data:`FIGURE_KEYS`).

    Reads the AAM (:meth:`AAM.load`), the registration table (``image``, ``n_finger``,
    ``landmarks``, ``converged``; ``training``, ``added_after_pass`` and ``residual`` when
    present) and the sampled images of the session (``session_dir/images/NNNNNN.png``),
    and writes a PNG per key of :data:`FIGURE_KEYS` (``out_paths["shape_modes"]``, …).

    Parameters
    ----------
    aam_path, registration_path, session_dir
        The model file, the registration table (Parquet) and the raw session directory.
    out_paths
        PNG path of each figure, by the keys of :data:`FIGURE_KEYS`.
    n_sample
        Images in the registered sample (all when the table has fewer).
    seed
        Seed of :func:`sample_images` (stratified random over capture order).
    refined
        The AAM the refinement loop rebuilt with the images it added (None: none joined).

    Returns
    -------
    list[int]
        The sampled image numbers.

    Raises
    ------
    ValueError
        ``out_paths`` lacks a figure or names an unknown one.
    DataError
        A missing or malformed input file, naming it (a missing sampled image names the
        image file).
    """
    missing = [k for k in FIGURE_KEYS if k not in out_paths]
    unknown = sorted(set(out_paths) - set(FIGURE_KEYS))
    if missing or unknown:
        raise ValueError(f"out_paths needs exactly the keys {FIGURE_KEYS}; "
                         f"missing {missing}, unknown {unknown}")
    aam = AAM.load(aam_path)
    reg = read_registration(registration_path, aam)
    session = read_session(session_dir)
    # the model file is the initial AAM; the one the refinement loop (§3.4.6) rebuilt is
    # ``refined``, drawn beside it in the refinement figure
    n_training, n_added = None, 0
    if "training" in reg.columns:
        initial = reg["training"].astype(bool)
        if "added_after_pass" in reg.columns:
            added = reg["added_after_pass"].to_numpy() > 0
            n_added = int(added.sum())
            initial &= ~added
        n_training = int(initial.sum()) or None
    numbers = sample_images(reg["image"].to_numpy(), n_sample, seed)
    rows = reg.set_index(reg["image"].astype(int)).loc[numbers]
    images = read_images(session, numbers)  # DataError naming a missing or corrupt image file
    titles, colours = [], []
    for k, row in zip(numbers, rows.itertuples(index=False)):
        t = f"{k:06d}.png"
        if getattr(row, "training", False):
            t += " (training)"
        if "residual" in reg.columns:
            t += f"\nresidual {row.residual:.3f}"
        t += "" if row.converged else ", NOT converged"
        titles.append(t)
        colours.append("black" if row.converged else "tab:red")
    figure_shape_modes(aam, out_paths["shape_modes"])
    figure_texture_modes(aam, out_paths["texture_modes"])
    figure_spectra(aam, out_paths["spectra"], n_training=n_training)
    figure_registered_sample(images, landmark_points(rows, "landmarks"), out_paths["registered"], n=len(numbers),
                             titles=titles, n_finger=aam.n_finger, finger_segments=aam.finger_segments,
                             title_colours=colours)
    figure_appearance_modes(aam, out_paths["appearance_modes"])
    registered = reg[~reg["set_aside"].astype(bool)] if "set_aside" in reg.columns else reg
    figure_parameter_pairs(registered, out_paths["parameter_pairs"])
    figure_covariance(aam, registered, out_paths["covariance"])
    figure_refinement(aam, refined, out_paths["refinement"], n_initial=n_training, n_added=n_added)
    log.info("AAM diagnostics of %s written; registered sample: %s", aam_path,
             ", ".join(f"{k:06d}.png" for k in numbers))
    return numbers
