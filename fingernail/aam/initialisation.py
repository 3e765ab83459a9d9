"""Automatic initialisation: find the finger in a whole image without a manual pose.

A coarse exhaustive search at a low pyramid level: the mean shape at every translation
over the image × a few rotations × a few scales, each placement scored by the zero-mean
normalised correlation of the image with the mean texture over the mesh (what the
photometric normalisation B.31–B.33 leaves of the texture residual; computed for all
translations and templates at once by one matrix product, :class:`TemplateBank`); the best
few well-separated placements are
searched down to ``InitParams.rank_level`` and the one of lowest residual there is searched on
to full resolution (``rank_level = 0``: every candidate to full resolution, lowest final residual).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from fingernail.aam.model import AAM
from fingernail.aam.search import (FitParams, FitResult, Pose, SearchImage, _fit, fit, halve, pyramid,
                                   search_levels)
from fingernail.aam.texture import to_channels


@dataclass(frozen=True)
class InitParams:
    """Settings of :func:`initialise`.

    Attributes
    ----------
    level
        Pyramid level of the coarse search; None = the coarsest level whose reference
        frame has at least ``min_pixels`` pixels, down to two levels below the model's own
        (:func:`search_level`).
    min_pixels
        See ``level``.
    rotations
        Rotations (rad) of the mean shape tried, relative to the model's mean orientation.
    scales
        Scales tried.
    candidates
        How many of the best, mutually separated placements are refined by ``fit``.
    fit_params
        Settings of the refining searches.
    rank_level
        Pyramid level at which the refined candidates are compared; only the best goes on to
        the finer levels (0 = every candidate searched to full resolution).
    """

    level: int | None = None
    min_pixels: int = 150
    rotations: tuple[float, ...] = (-0.2, -0.1, 0.0, 0.1, 0.2)
    scales: tuple[float, ...] = (0.9, 1.0, 1.1)
    candidates: int = 3
    fit_params: FitParams = FitParams()
    rank_level: int = 2


MAX_EXTRA_LEVELS = 2
"""How many levels below the model's coarsest the coarse search may go (see :func:`search_level`)."""


def search_level(model: AAM, p: InitParams) -> int:
    """Pyramid level of the coarse search (``InitParams.level``, or the coarsest level whose
    mesh has at least ``min_pixels`` pixels).

    The search may go up to :data:`MAX_EXTRA_LEVELS` below the model's own coarsest level:
    its template is then that level's mean texture halved again per level (a mesh of a
    quarter the pixels per level), as if the model had been built with more levels.
    """
    top = len(model.levels) - 1
    if p.level is not None:
        if not 0 <= p.level <= top + MAX_EXTRA_LEVELS:
            raise ValueError(f"init level must lie in 0..{top + MAX_EXTRA_LEVELS}")
        return p.level
    for l in range(top + MAX_EXTRA_LEVELS, -1, -1):
        n = model.levels[min(l, top)].frame.n_pixels / 4 ** max(0, l - top)
        if n >= p.min_pixels:
            return l
    return 0


def _template(model: AAM, level: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean texture and mask images of the mesh at ``level`` (pyramid-halved below the model's
    coarsest level) and the frame position of the model origin there."""
    top = len(model.levels) - 1
    lt = min(level, top)
    lv = model.levels[lt]
    tex = model.texture_image(lv.texture.mean, lt).astype(np.float32)
    msk = model.texture_image(np.ones(len(lv.texture.mean)), lt).astype(np.float32)
    offset = lv.frame.shape[0] - model.mean_shape[0] * 0.5 ** lt  # frame px = model·sc + offset
    for _ in range(level - lt):
        tex, msk = halve(tex), halve(msk)
        offset = offset / 2.0            # pyrDown's pixel i is the finer level's 2i
    return tex, (msk > 0.999).astype(np.float32), offset


def _placements(model: AAM, level: int, params: InitParams) -> list[tuple]:
    """The coarse search's templates, one per rotation × scale: ``(theta, scale, texture,
    mask, lo)``, the texture and mask of the mesh's bounding box drawn at that rotation and
    scale (the model origin at ``−lo`` in the template). They depend on the model alone, so
    they are drawn once per model, level and set of rotations and scales."""
    key = (level, tuple(params.rotations), tuple(params.scales))
    cache = model.cache.setdefault("init_templates", {})
    if key in cache:
        return cache[key]
    tex, msk, offset = _template(model, level)
    ys, xs = np.nonzero(msk[:, :, 0])
    rel = np.column_stack([xs, ys]) - offset   # mesh pixels about the model origin (level px)
    out = []
    for th in params.rotations:
        for s in params.scales:
            c, sn = s * np.cos(th), s * np.sin(th)
            a = np.array([[c, -sn], [sn, c]])
            q = rel @ a.T
            lo = np.floor(q.min(0)) - 2.0
            sx, sy = (int(v) for v in np.ceil(q.max(0)) + 3.0 - lo)
            # frame px p -> template px: sR(p − offset) − lo (the model origin sits at −lo)
            aff = np.hstack([a, (-lo - a @ offset)[:, None]])
            t_img = cv2.warpAffine(tex, aff, (sx, sy), flags=cv2.INTER_LINEAR)
            t_msk = cv2.warpAffine(msk, aff, (sx, sy), flags=cv2.INTER_LINEAR)
            if t_img.ndim == 2:
                t_img, t_msk = t_img[:, :, None], t_msk[:, :, None]
            out.append((th, s, t_img, (t_msk > 0.999).astype(np.float32), lo))
    cache[key] = out
    return out


def _coarse_image(model: AAM, image: np.ndarray, level: int) -> np.ndarray:
    """The image at ``level`` in the model's channels: halved in its own integer type (four
    times less memory to stream than float32; the rounding is far below the coarse search's
    resolution), converted once small."""
    img = np.asarray(image)
    if img.dtype not in (np.uint8, np.uint16):
        return pyramid(model, image, level + 1)[level]
    for _ in range(level):
        img = cv2.pyrDown(img)
    return to_channels(img, model.channel)


@dataclass(frozen=True)
class TemplateBank:
    """Every template of the coarse search as columns of one matrix, for the masked zero-mean
    normalised correlation (``cv2.TM_CCOEFF_NORMED`` with a mask) of all of them at every
    translation by one product (:meth:`scores`).

    With a binary mask ``M`` of ``n`` pixels and ``T'`` the template minus its masked mean per
    channel (zero off the mask), the correlation at a window ``I`` is
    ``Σ T'·I / √(Σ T'² · Σ_c (Σ M I_c² − (Σ M I_c)² / n))`` — the numerator and each sum of the
    denominator summed over the channels, a mean per channel, as OpenCV defines it. Each
    template is padded with zeros to the largest one's size, so one window size serves all (a
    zero column weighs nothing); masked ``matchTemplate`` per template was 5.6 ms of the
    initialisation's ≈ 15 ms on a 512×384 frame, this ≈ 0.7 ms, equal to ≈ 1e−6 wherever a
    window's variance is at least 1 % of its energy about the image's mean (the sums are float32;
    a nearly flat window, never a candidate, loses digits: float64 would take 4× the time).
    """

    columns: np.ndarray       # (H·W·C, 4 per template): T', then M on each channel
    squares: np.ndarray       # (H·W·C, templates): M on every channel, for Σ M I²
    norms: np.ndarray         # (templates,) Σ T'²
    counts: np.ndarray        # (templates,) n
    sizes: np.ndarray         # (templates, 2) each template's own (h, w)
    window: tuple[int, int]   # (H, W) the padded size
    origins: np.ndarray       # (templates, 2) each template's ``lo`` (the model origin sits at −lo)
    rotation_scale: np.ndarray  # (templates, 2) each template's (theta, scale)

    @classmethod
    def of(cls, templates: list[tuple]) -> "TemplateBank":
        """The bank of :func:`_placements`' templates."""
        hmax = max(t[2].shape[0] for t in templates)
        wmax = max(t[2].shape[1] for t in templates)
        c = templates[0][2].shape[2]
        cols = np.zeros((len(templates), hmax, wmax, c, 1 + c), np.float32)
        sq = np.zeros((len(templates), hmax, wmax, c), np.float32)
        norms, counts, sizes = [], [], []
        for k, (_, _, t_img, t_msk, _) in enumerate(templates):
            h, w = t_img.shape[:2]
            m = t_msk[:, :, 0] > 0
            t = t_img.astype(np.float64)
            tp = np.where(m[:, :, None], t - t[m].mean(axis=0), 0.0)
            cols[k, :h, :w, :, 0] = tp
            for ch in range(c):
                cols[k, :h, :w, ch, 1 + ch] = m
            sq[k, :h, :w] = m[:, :, None]
            norms.append(float((tp ** 2).sum()))
            counts.append(float(m.sum()))
            sizes.append((h, w))
        columns = cols.transpose(1, 2, 3, 0, 4).reshape(hmax * wmax * c, len(templates) * (1 + c))
        squares = sq.transpose(1, 2, 3, 0).reshape(hmax * wmax * c, len(templates))
        return cls(columns, squares, np.array(norms), np.array(counts), np.array(sizes), (hmax, wmax),
                   np.array([t[4] for t in templates]), np.array([(t[0], t[1]) for t in templates]))

    def scores(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every template's correlation at every translation of ``image`` ``(h, w, C)``:
        ``(templates, ny, nx)`` scores (−1 where a window is flat) and whether the template
        fits wholly in the image there (OpenCV's result map of template ``k`` is
        ``scores[k][valid[k]]``, in row-major order). ``ny, nx`` = 0 if no template fits."""
        img = np.asarray(image, np.float32)
        img = img - img.reshape(-1, img.shape[2]).mean(axis=0)      # the correlation ignores offsets
        h, w = img.shape[:2]
        hs, ws = self.sizes[:, 0], self.sizes[:, 1]
        fits = (hs <= h) & (ws <= w)
        if not fits.any():
            return np.zeros((len(self.sizes), 0, 0)), np.zeros((len(self.sizes), 0, 0), bool)
        ny, nx = h - hs[fits].min() + 1, w - ws[fits].min() + 1      # the smallest fitting template's map
        hh, ww = self.window
        padded = np.zeros((ny - 1 + hh, nx - 1 + ww, img.shape[2]), np.float32)
        padded[:h, :w] = img
        win = np.lib.stride_tricks.sliding_window_view(padded, (hh, ww), axis=(0, 1))[:ny, :nx]
        flat = win.transpose(0, 1, 3, 4, 2).reshape(ny * nx, -1)    # (translations, H·W·C)
        c = img.shape[2]
        r = (flat @ self.columns).reshape(ny * nx, len(self.sizes), 1 + c)
        s2 = (flat * flat) @ self.squares
        var = s2 - (r[:, :, 1:].astype(np.float64) ** 2).sum(axis=2) / self.counts
        with np.errstate(invalid="ignore", divide="ignore"):
            score = r[:, :, 0] / np.sqrt(self.norms * var)
        # flat: no variance beyond float32 rounding of the window's energy (OpenCV: NaN or inf)
        score[~(var > 1e-5 * s2) | ~np.isfinite(score)] = -1.0
        y, x = np.arange(ny)[None, :, None], np.arange(nx)[None, None, :]
        valid = (y <= (h - hs)[:, None, None]) & (x <= (w - ws)[:, None, None])
        return score.T.reshape(-1, ny, nx), valid


def _bank(model: AAM, level: int, params: InitParams) -> TemplateBank:
    """The :class:`TemplateBank` of :func:`_placements`, cached with them."""
    key = ("bank", level, tuple(params.rotations), tuple(params.scales))
    cache = model.cache.setdefault("init_templates", {})
    if key not in cache:
        cache[key] = TemplateBank.of(_placements(model, level, params))
    return cache[key]


def coarse_scores(model: AAM, image: np.ndarray, level: int, params: InitParams,
                  rng: np.random.Generator | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Candidate poses ``(k, 4)`` as ``(tx, ty, theta, scale)`` (level-0 pixels) and their
    scores ``(k,)`` (lower is better) over every translation of the level image.

    The score of a placement is 1 − the zero-mean normalised correlation between the image
    and the mean texture drawn at that rotation and scale, over the mesh's pixels (a
    monotone proxy of the normalised residual; every template at every translation at once,
    :class:`TemplateBank`). The template is the bounding box of the rotated, scaled mesh, so a
    finger that only just fits the image can still be found. A rotation or scale whose mesh
    does not fit the image is skipped; if none fits, the finger cannot lie wholly in the image
    and the one candidate is the mean shape centred in it (score 1), whose fit then leaves the
    frame (:func:`fingernail.registration.sequential.frame_reason`). ``rng`` is accepted for
    interface stability; the search is exhaustive and deterministic.
    """
    img = _coarse_image(model, image, level)
    h, w = img.shape[:2]
    sc = 0.5 ** level
    bank = _bank(model, level, params)
    score, valid = bank.scores(img)
    if not valid.any():
        centre = np.array([[(w - 1) / 2, (h - 1) / 2]]) / sc     # the model's origin at the image centre
        return np.column_stack([centre, [[0.0, 1.0]]]), np.ones(1)
    k, ys, xs = np.nonzero(valid)                  # template by template, each in row-major order
    lo = bank.origins
    t = np.column_stack([xs - lo[k, 0], ys - lo[k, 1]]) / sc
    return np.column_stack([t, bank.rotation_scale[k]]), 1.0 - score[k, ys, xs]


def separated_best(poses: np.ndarray, scores: np.ndarray, k: int, sep: float) -> np.ndarray:
    """Indices of up to ``k`` placements, best score first, each farther than ``sep`` (level-0
    px) in translation from every better one chosen (ties keep the earlier placement)."""
    order = np.argsort(scores, kind="stable")
    xy = poses[order, :2]
    free = np.ones(len(order), bool)
    chosen: list[int] = []
    while len(chosen) < k and free.any():
        j = int(np.argmax(free))                         # the best placement still free
        chosen.append(int(order[j]))
        free &= np.hypot(*(xy - xy[j]).T) > sep
    return np.array(chosen, int)


def initialise(model: AAM, image: np.ndarray | SearchImage, rng: np.random.Generator | None = None,
               params: InitParams = InitParams()) -> FitResult:
    """Find the finger in a whole image and fit the model there.

    Parameters
    ----------
    model
        A built AAM.
    image
        The whole image (e.g. the area of interest), or a :class:`SearchImage` of it.
    rng
        Accepted for interface stability; the coarse search is exhaustive and
        deterministic, so it is not used.
    params
        :class:`InitParams`.

    Returns
    -------
    FitResult
        The best refined fit; its ``landmarks`` / ``pose`` start a sequential search.
    """
    level = search_level(model, params)
    image = image if isinstance(image, SearchImage) else SearchImage(image)   # one pyramid for every search
    poses, scores = coarse_scores(model, image.image, level, params, rng)
    sep = 0.25 * model.size / np.sqrt(model.n_landmarks)  # ≈ a quarter of the shape radius
    chosen = poses[separated_best(poses, scores, params.candidates, sep)]
    levels = search_levels(model, params.fit_params)
    coarse, fine = (tuple(l for l in levels if l >= params.rank_level),
                    tuple(l for l in levels if l < params.rank_level))
    if not coarse or not fine:
        coarse, fine = levels, ()
    best = None
    for p in chosen:
        res = _fit(model, image, Pose(p[0], p[1], p[2], p[3]),
                   replace(params.fit_params, levels=coarse), report_full=not fine)
        if best is None or res.residual < best.residual:
            best = res
    if not fine:
        return best
    res = fit(model, image, best.landmarks, replace(params.fit_params, levels=fine))
    return replace(res, iterations=best.iterations + res.iterations)
