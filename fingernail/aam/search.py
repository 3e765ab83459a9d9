"""Multi-resolution AAM search (§3.4.6; Cootes, Edwards & Taylor 2001 §4).

At each pyramid level, coarsest first: sample the image at the current estimate, normalise
(B.31–B.33), predict the correction of the appearance parameters and the pose from the
residual with the learnt linear regression, and try damped steps (1, 0.5, 0.25); accept the
first that lowers the residual; at most 7 iterations per level; stop early when no step
improves or the residual is under a threshold.

An optional final Gauss-Newton refinement is not offered: a full-resolution
Gauss-Newton minimisation of the same residual over (c, pose) lowered the residual but
raised the landmark error against truth (simulated session, 15 held-out images: truth-
trained 0.18 -> 0.20 px, click-trained 1.43 -> 1.54 px; pose-only: unchanged), i.e. a
tighter texture fit follows the training annotation more closely, not the true contour.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fingernail.aam.model import AAM, Level
from fingernail.aam.shape import apply_similarity, compose, invert, similarity_fit
from fingernail.aam.lattice import LatticeLevel, lattice_step, lattice_level
from fingernail.aam.texture import to_channels
from fingernail.aam.texture import normalise as _photometric


@dataclass(frozen=True)
class Pose:
    """Similarity of the model-frame shape: ``landmarks = scale·R(theta)·x_model + (tx, ty)``.

    theta is positive clockwise in image coordinates (x right, y down), in radians.
    """

    tx: float
    ty: float
    theta: float = 0.0
    scale: float = 1.0

    def as_q(self) -> np.ndarray:
        return np.array([self.scale * np.cos(self.theta), self.scale * np.sin(self.theta),
                         self.tx, self.ty])

    @classmethod
    def from_q(cls, q: np.ndarray) -> "Pose":
        a, b, tx, ty = (float(v) for v in q)
        return cls(tx=tx, ty=ty, theta=float(np.arctan2(b, a)), scale=float(np.hypot(a, b)))


@dataclass(frozen=True)
class FitParams:
    """Search settings.

    Attributes
    ----------
    max_iter
        Iterations per level (§3.4.6: 7).
    steps
        Damped step sizes tried in turn.
    levels
        Pyramid levels to search, coarsest first; None = every level whose reference
        frame has at least ``min_level_pixels`` pixels, from the coarsest.
    min_level_pixels
        See ``levels`` (on small frames the top pyramid levels hold too few pixels to
        steer the search).
    residual_tol
        Stop a level when the relative residual is below this (the "predefined minimum").
    residual_tol_ref
        The same, as a multiple of the level's median leave-one-out training residual
        (``Level.residual_ref``: what a well-registered new image typically reaches);
        0 = off. The larger of the two thresholds applies.
    min_improvement
        Stop a level when an accepted step lowers the residual energy |r|² by less than
        this fraction (the residual "stops improving").
    min_step_px
        Stop a level when the predicted correction moves no landmark by more than this
        (full-resolution pixels): the estimate no longer changes; damped steps that would
        move no landmark by this much are not tried either.
    converged_factor
        ``converged`` rule: final relative residual ≤ converged_factor × the model's median
        leave-one-out residual of the training images at full resolution.
    max_pixels
        Search a level on a regular lattice of about this many of its reference pixels when
        it has more (:mod:`fingernail.aam.lattice`); None = every pixel (the dissertation).
        The reported residual is then the lattice's (an estimate of every pixel's: the
        ratio of two sums over the same regular sample of the frame; evaluating every pixel
        once more would cost a third of the whole search). The default searches the
        paper-scale model's full-resolution level (49 k pixels) on every 8th pixel and the
        next (12 k) on every 2nd, with the same landmark error against truth and the same
        convergence (``bench_aam.py``, three seeds).
    crop_margin
        Build the search's pyramid only of the part of the image around the initial shape:
        its bounding box grown by this × its larger side (:func:`crop_box`), which a search
        that converges never leaves; None = the whole image. Inside the crop every pixel
        and pyramid level is the whole image's, so only a search that wanders farther
        than that sees a different (empty) image there.
    """

    max_iter: int = 7
    steps: tuple[float, ...] = (1.0, 0.5, 0.25)
    levels: tuple[int, ...] | None = None
    min_level_pixels: int = 50
    residual_tol: float = 0.0
    residual_tol_ref: float = 0.0
    min_improvement: float = 0.05
    min_step_px: float = 0.3
    converged_factor: float = 3.0
    max_pixels: int | None = 6000
    crop_margin: float | None = 0.2

    def __post_init__(self) -> None:
        if self.max_pixels is not None and self.max_pixels < 1:
            raise ValueError(f"max_pixels must be a positive number of pixels or None, got {self.max_pixels}")


@dataclass(frozen=True)
class FitResult:
    """Outcome of a search.

    ``residual`` is the relative residual |g_image − g_model| / |g_model| of the normalised
    textures at full resolution (on the search's lattice of pixels, ``FitParams.max_pixels``);
    ``iterations`` counts accepted iterations per searched level, coarsest first.
    """

    landmarks: np.ndarray
    pose: Pose
    b_s: np.ndarray
    b_g: np.ndarray
    c: np.ndarray
    residual: float
    iterations: tuple[int, ...]
    converged: bool


def pyramid(model: AAM, image: np.ndarray, n_levels: int | None = None) -> list[np.ndarray]:
    """Gaussian pyramid of the image in the model's channels, ``(H, W, C)`` float32."""
    return _pyramid_from(to_channels(image, model.channel), model, n_levels)


def halve(img: np.ndarray) -> np.ndarray:
    """One Gaussian pyramid step, ``(H, W, C)`` kept ``(⌈H/2⌉, ⌈W/2⌉, C)`` (OpenCV drops a
    single channel axis)."""
    d = cv2.pyrDown(img)
    return d if d.ndim == 3 else d[:, :, None]


def _pyramid_from(img: np.ndarray, model: AAM, n_levels: int | None) -> list[np.ndarray]:
    n = len(model.levels) if n_levels is None else n_levels
    out = [img]
    for _ in range(1, n):
        out.append(halve(out[-1]))
    return out


def search_pyramid(model: AAM, image: np.ndarray, n_levels: int | None = None
                   ) -> list[np.ndarray]:
    """Like :func:`pyramid`, RGB as a 4-channel float image (``cv2.remap`` is faster on
    4-channel float images; the samples are cut back to RGB, the fourth channel unused)."""
    img = np.asarray(image)
    if model.channel == "rgb" and img.ndim == 3 and img.shape[2] == 3 \
            and img.dtype in (np.uint8, np.uint16, np.float32):
        img = cv2.cvtColor(img, cv2.COLOR_RGB2RGBA).astype(np.float32)
    else:
        img = to_channels(image, model.channel)
    return _pyramid_from(img, model, n_levels)


class SearchImage:
    """An image with its search pyramid, built on first use and kept for every later search
    on the same image (the automatic initialisation's several refining searches share it).

    Pass it to :func:`fit` or :func:`fingernail.aam.initialise` in place of the array.
    """

    def __init__(self, image: np.ndarray) -> None:
        self.image = np.asarray(image)
        self._pyramids: dict[str, list[np.ndarray]] = {}

    @property
    def shape(self) -> tuple[int, ...]:
        return self.image.shape

    def pyramid(self, model: AAM, n_levels: int) -> list[np.ndarray]:
        """The first ``n_levels`` levels of :func:`search_pyramid` for ``model``'s channels."""
        p = self._pyramids.get(model.channel)
        if p is None:
            p = self._pyramids[model.channel] = search_pyramid(model, self.image, n_levels)
        while len(p) < n_levels:
            p.append(halve(p[-1]))
        return p[:n_levels]


def shape_from_bs(model: AAM, b_s: np.ndarray) -> np.ndarray:
    """Model-frame shape ``(n, 2)`` of shape parameters (eq. 3.4)."""
    return model.size * (model.shape.mean + b_s @ model.shape.components).reshape(-1, 2)


def split_c(model: AAM, lv: Level, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(b_s, b_g)`` of appearance parameters (eq. 3.7)."""
    b = lv.appearance.mean + c @ lv.appearance.components
    ks = model.shape.n_components
    return b[:ks] / lv.r, b[ks:]


def c_from(lv: Level, b_s: np.ndarray, b_g: np.ndarray) -> np.ndarray:
    return lv.appearance.project(np.concatenate([lv.r * b_s, b_g]))


def sample_level(lv: Level, img_l: np.ndarray, landmarks_l: np.ndarray) -> np.ndarray:
    """Channel-major texture vector (float32) of a level image at level landmarks."""
    return np.ascontiguousarray(lv.frame.sample(img_l, landmarks_l).T).ravel()


class _LevelCache:
    """Per-level products that make every model quantity an affine function of ``c``
    (eq. 3.7 composed with 3.4 and 3.6): the model-frame shape ``S0 + c·Sc``, the warp's
    source coordinates in the model frame ``[1, c]·B`` (the piecewise-affine warp is
    linear in the landmarks) and the model texture ``[1, c]·T`` (internal layout).

    Also, stacked so that one matrix-vector product serves several quantities:
    ``Bm`` the source coordinates of the mean shape and of each shape mode; ``A`` the
    model texture rows and a row of ones (``[1, c, β/α]·A`` = model texture + offset);
    ``W`` = [gbar; ones; texture modes] (α, Σg and the texture projection of a sample in
    one pass); ``G`` the Gram matrix of the model-texture rows (|g_model|² = uᵀGu).
    """

    def __init__(self, model: AAM, lv: Level) -> None:
        ks = model.shape.n_components
        modes = np.vstack([model.shape.mean, model.shape.components]) * model.size
        Bm = np.stack([(lv.frame.matrix @ mo.reshape(-1, 2).astype(np.float32)).ravel()
                       for mo in modes]).astype(np.float64)
        am, ac = lv.appearance.mean, lv.appearance.components
        ws, wc = am[:ks] / lv.r, ac[:, :ks] / lv.r
        self.S0 = modes[0] + ws @ modes[1:]
        self.Sc = wc @ modes[1:]
        self.B = np.ascontiguousarray(np.vstack([Bm[0] + ws @ Bm[1:], wc @ Bm[1:]]),
                                      dtype=np.float32)
        self.Bm = Bm.astype(np.float32)
        t0 = lv.tex_mean32 + am[ks:].astype(np.float32) @ lv.tex_comp32
        tc = ac[:, ks:].astype(np.float32) @ lv.tex_comp32
        n = lv.n_internal
        self.A = np.ascontiguousarray(np.vstack([t0, tc, np.ones(n, np.float32)]))
        self.W = np.ascontiguousarray(np.vstack([lv.gbar32, np.ones(n, np.float32),
                                                 lv.tex_comp32]))
        t = self.A[:-1].astype(np.float64)
        self.G = t @ t.T
        self.tex_proj_mean = lv.tex_comp32.astype(np.float64) @ lv.tex_mean32
        if isinstance(lv, LatticeLevel):
            # [1, c]·these = the model texture's g·gbar and mean, on the lattice and the frame
            full = _cache(model, lv.parent)
            tf = full.A[:-1].astype(np.float64)
            self.lattice_dot = t @ lv.gbar32.astype(np.float64)
            self.lattice_mean = t.sum(axis=1) / lv.n_real
            self.lattice_gbar_sum = float(lv.gbar32.astype(np.float64).sum())
            self.frame_dot = tf @ lv.parent.gbar32.astype(np.float64)
            self.frame_mean = tf.sum(axis=1) / lv.parent.n_real


def _cache(model: AAM, lv: Level) -> _LevelCache:
    c = getattr(lv, "_cache", None)
    if c is None:
        c = lv._cache = _LevelCache(model, lv)
    return c


class _Evaluator:
    """Residual of parameters ``(c, q)`` at one level of one image.

    The normalisation B.31–B.33 is affine in the sample ``g`` (α = g·gbar because gbar
    has zero mean, β = Σg / n), so the residual ``(g − β)/α − g_model`` is one fused
    pass ``g/α + [−1, −c, −β/α]·A`` after one product ``W·g``; |g_model|² comes from
    the Gram matrix. Residuals live in two reused buffers (see :meth:`residual`).
    """

    def __init__(self, model: AAM, level: int, img_l: np.ndarray, lv: Level | None = None) -> None:
        self.model, self.level, self.img = model, level, img_l
        self.lv = model.levels[level] if lv is None else lv   # or a lattice of it (lattice.py)
        self.scale = 0.5 ** level
        self.cache = _cache(model, self.lv)
        f = self.lv.frame
        self._map_shape = (f._rows, f._cols, 2)
        # reused buffers: large temporary arrays cost page faults on every allocation
        nch = img_l.shape[2] if img_l.ndim == 3 else 1
        self._coords = np.empty(2 * f._rows * f._cols, np.float32)
        self._maps = np.empty(self._map_shape, np.float32)
        self._out = np.empty((f._rows, f._cols, nch) if nch > 1 else (f._rows, f._cols),
                             np.float32)
        self._rgb = np.empty((f._rows, f._cols, 3), np.float32) if nch == 4 else None
        n = self.lv.n_internal
        self._tmp = np.empty(n, np.float32)
        self._res = [np.empty(n, np.float32), np.empty(n, np.float32)]
        self._slot = 0
        self._u = np.empty(len(self.cache.A), np.float32)

    def landmarks(self, c: np.ndarray, q: np.ndarray) -> np.ndarray:
        x = (self.cache.S0 + c @ self.cache.Sc).reshape(-1, 2)
        a, b, tx, ty = q
        return x @ np.array([[a, b], [-b, a]]) + (tx, ty)

    def _sample_coords(self, coef: np.ndarray, basis: np.ndarray, q: np.ndarray
                       ) -> np.ndarray:
        """Warp with model-frame source coordinates ``coef·basis`` placed by pose ``q``:
        one product, one ``cv2.transform`` (the similarity) and one ``cv2.remap``. The
        result is a view of a reused buffer, valid until the next call."""
        np.dot(coef, basis, out=self._coords)
        a, b, tx, ty = q * self.scale
        cv2.transform(self._coords.reshape(self._map_shape),
                      np.array([[a, -b, tx], [b, a, ty]], np.float32), dst=self._maps)
        out = cv2.remap(self.img, self._maps, None, dst=self._out,
                        interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                        borderValue=0)
        if self._rgb is not None:
            out = cv2.cvtColor(out, cv2.COLOR_RGBA2RGB, dst=self._rgb)
        return out.reshape(-1)[: self.lv.n_internal]

    def sample(self, b_s: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Pixel-major texture (float32) at shape parameters and pose (no per-pixel
        gather: the source coordinates are a small product with per-mode maps)."""
        return self._sample_coords(np.concatenate([[1.0], b_s]).astype(np.float32),
                                   self.cache.Bm, q)

    def _finish(self, g: np.ndarray, c: np.ndarray, alpha: float, beta: float,
                keep: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """``normalise(g) − g_model(c)`` in a reused buffer (not ``keep``), and
        |g_model(c)|²."""
        inv = 1.0 / alpha if alpha != 0 else 1.0
        u = self._u
        u[0] = -1.0
        u[1:-1] = -c
        u[-1] = -beta * inv
        np.dot(u, self.cache.A, out=self._tmp)
        if keep is None:
            self._slot ^= 1
        else:
            self._slot = 1 if keep is self._res[0] else 0
        r = self._res[self._slot]
        cv2.scaleAdd(g, inv, self._tmp, dst=r)
        uc = np.concatenate([[1.0], c])
        return r, float(uc @ self.cache.G @ uc)

    def _photometric(self, dot: float, total: float, c: np.ndarray | None) -> tuple[float, float]:
        """α, β of B.31–B.33 from a sample's g·gbar and Σg (on a lattice: estimated through
        the model texture at ``c``, None = the mean appearance; see lattice.py)."""
        mean = total / self.lv.n_real
        if not isinstance(self.lv, LatticeLevel):
            return dot, mean
        k = self.cache
        uc = np.zeros(len(k.lattice_dot))
        uc[0] = 1.0
        if c is not None:
            uc[1:] = c
        tau, mu, sig = float(uc @ k.lattice_dot), float(uc @ k.lattice_mean), k.lattice_gbar_sum
        den = tau - mu * sig
        a = (dot - sig * mean) / den if den != 0 else 0.0
        b = mean - a * mu
        return a * float(uc @ k.frame_dot), a * float(uc @ k.frame_mean) + b

    def residual(self, c: np.ndarray, q: np.ndarray, keep: np.ndarray | None = None
                 ) -> tuple[np.ndarray, float]:
        """Residual ``g_image − g_model`` (pixel-major, float32) and |g_model|². The
        residual is one of two reused buffers: not ``keep`` (a residual returned before
        that the caller still needs), else the one not returned last."""
        u = np.empty(len(c) + 1, np.float32)
        u[0] = 1.0
        u[1:] = c
        g = self._sample_coords(u, self.cache.B, q)
        dot, total = self.cache.W[:2] @ g
        alpha, beta = self._photometric(float(dot), float(total), c)
        return self._finish(g, c, alpha, beta, keep)

    def start(self, b_s: np.ndarray, q: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, float]:
        """Appearance parameters at this level from shape parameters and the texture
        sampled there (its projection on the texture model), with their residual and
        |g_model|²."""
        lv = self.lv
        g = self.sample(b_s, q)
        w = (self.cache.W @ g).astype(np.float64)
        alpha, beta = self._photometric(w[0], w[1], None)
        inv = 1.0 / alpha if alpha != 0 else 1.0
        # b_g = P·(g − β)/α − P·mean, P·1 = the texture modes' sums (W rows 2:)
        b_g = (w[2:] - beta * self._mode_sums()) * inv - self.cache.tex_proj_mean
        if isinstance(lv, LatticeLevel):   # lattice modes are not orthonormal: least squares
            b_g = lv.projection @ b_g
        c = c_from(lv, b_s, b_g)
        r, gm2 = self._finish(g, c, alpha, beta)
        return c, r, gm2

    def _mode_sums(self) -> np.ndarray:
        s = getattr(self.cache, "mode_sums", None)
        if s is None:
            s = self.cache.mode_sums = self.lv.tex_comp32.astype(np.float64).sum(axis=1)
        return s


def _rel(r: np.ndarray, gm2: float) -> float:
    return float(np.sqrt(np.dot(r, r) / max(gm2, 1e-300)))


def params_from_landmarks(model: AAM, landmarks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose ``q`` and shape parameters ``b_s`` best matching image landmarks."""
    lm = np.asarray(landmarks, np.float64)
    q = similarity_fit(model.mean_shape, lm)
    x = apply_similarity(invert(q), lm) / model.size
    b_s = model.shape.project(x.ravel())
    return q, b_s


def search_level(ev: _Evaluator, c: np.ndarray, q: np.ndarray, params: FitParams,
                 start: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Regression search at one level; returns ``(c, q, relative residual, iterations)``.
    ``start`` = the residual and model texture at ``(c, q)`` if already known."""
    kc = len(c)
    r, gm2 = ev.residual(c, q) if start is None else start
    e = float(np.dot(r, r))
    rel = _rel(r, gm2)
    its = 0
    lm0 = ev.landmarks(c, q) if params.min_step_px > 0 else None
    tol = max(params.residual_tol, params.residual_tol_ref * ev.lv.residual_ref)
    for _ in range(params.max_iter):
        if rel <= tol:
            break
        dp = (ev.lv.reg32 @ r).astype(np.float64)
        move = np.inf
        if lm0 is not None:
            lm1 = ev.landmarks(c - dp[:kc], compose(q, invert(np.array(
                [1.0 + dp[kc], dp[kc + 1], dp[kc + 2], dp[kc + 3]]))))
            move = float(np.max(np.abs(lm1 - lm0)))
            if move < params.min_step_px:
                break
        accepted = False
        for k in params.steps:
            if k * move < params.min_step_px:  # a damped step this small changes nothing
                break
            d = k * dp
            c_new = c - d[:kc]
            dq = np.array([1.0 + d[kc], d[kc + 1], d[kc + 2], d[kc + 3]])
            q_new = compose(q, invert(dq))
            r_new, gm2_new = ev.residual(c_new, q_new, keep=r)
            e_new = float(np.dot(r_new, r_new))
            if e_new < e:
                accepted = True
                gain = (e - e_new) / e if e > 0 else 0.0
                c, q, r, gm2, e = c_new, q_new, r_new, gm2_new, e_new
                rel = _rel(r, gm2)
                if lm0 is not None:  # landmarks of the new estimate (known for k = 1)
                    lm0 = lm1 if k == 1.0 else ev.landmarks(c, q)
                break
        if not accepted:
            break
        its += 1
        if gain < params.min_improvement:
            break
    return c, q, rel, its


def search_levels(model: AAM, params: FitParams) -> tuple[int, ...]:
    """The pyramid levels a search visits, coarsest first (``FitParams.levels``)."""
    if params.levels is None:
        levels = tuple(l for l in range(len(model.levels) - 1, -1, -1)
                       if l == 0 or model.levels[l].frame.n_pixels >= params.min_level_pixels)
    else:
        levels = tuple(params.levels)
    if not levels or any(not 0 <= l < len(model.levels) for l in levels):
        raise ValueError(f"levels must lie in 0..{len(model.levels) - 1}, got {levels}")
    return levels


def crop_box(landmarks: np.ndarray, image_hw: tuple[int, int], n_levels: int, margin: float
             ) -> tuple[int, int, int, int] | None:
    """The part ``(x0, y0, x1, y1)`` of an image that a search from ``landmarks`` works in:
    their bounding box grown on every side by ``margin`` × its larger side (at least
    4 · 2^(n_levels − 1) px, beyond which the crop's own pyramid borders do not reach), its
    origin on the coarsest level's pixel grid so that every level of the crop's pyramid is
    the whole image's, cut. None when that is (nearly) the whole image."""
    h, w = image_hw
    lm = np.asarray(landmarks, np.float64)
    if not np.all(np.isfinite(lm)):
        return None
    lo, hi = lm.min(axis=0), lm.max(axis=0)
    g = 2 ** (n_levels - 1)
    grow = max(margin * float(np.max(hi - lo)), 4.0 * g)
    x0 = max(0, int(np.floor((lo[0] - grow) / g)) * g)
    y0 = max(0, int(np.floor((lo[1] - grow) / g)) * g)
    x1 = min(w, int(np.ceil(hi[0] + grow)) + 1)
    y1 = min(h, int(np.ceil(hi[1] + grow)) + 1)
    if x1 - x0 < 2 * g or y1 - y0 < 2 * g:      # the shape lies (almost) wholly off the image
        return None
    if (x1 - x0) * (y1 - y0) > 0.8 * w * h:
        return None
    return x0, y0, x1, y1


def fit(model: AAM, image: np.ndarray, init: np.ndarray | Pose,
        params: FitParams = FitParams()) -> FitResult:
    """Fit the model to an image by the multi-resolution regression search.

    Parameters
    ----------
    model
        A built :class:`AAM`.
    image
        ``(H, W, 3)`` RGB (or ``(H, W)`` gray for single-channel models), or a
        :class:`SearchImage` of it (whose pyramid later searches reuse).
    init
        Initial landmarks ``(n, 2)`` (e.g. the previous image's fit), or a :class:`Pose`
        of the mean shape.
    params
        :class:`FitParams`.

    Returns
    -------
    FitResult
        ``converged`` is True when the final relative residual is at most
        ``params.converged_factor`` times the model's median leave-one-out training
        residual (``Level.residual_ref`` at full resolution).
    """
    return _fit(model, image, init, params, report_full=True)


def _fit(model: AAM, image: np.ndarray, init: np.ndarray | Pose, params: FitParams,
         report_full: bool) -> FitResult:
    """:func:`fit`; with ``report_full`` False a search that ends above level 0 reports the
    relative residual of its last level (cheaper, for ranking candidates at that level)."""
    levels = search_levels(model, params)
    if isinstance(init, Pose):
        q, b_s = init.as_q(), np.zeros(model.shape.n_components)
        lm_init = apply_similarity(q, model.mean_shape)
    else:
        lm_init = np.asarray(init, np.float64)
        if lm_init.shape != (model.n_landmarks, 2):
            raise ValueError(f"init landmarks must be ({model.n_landmarks}, 2), got {lm_init.shape}")
        q, b_s = params_from_landmarks(model, lm_init)
    n_pyr = max(levels) + 1
    shift = np.zeros(4)
    if isinstance(image, SearchImage):   # its pyramid is built once, for the whole image
        pyr = image.pyramid(model, n_pyr)
    else:
        box = None if params.crop_margin is None else \
            crop_box(lm_init, np.shape(image)[:2], len(model.levels), params.crop_margin)
        if box is not None:   # search within the crop; translations in its coordinates
            x0, y0, x1, y1 = box
            image = np.asarray(image)[y0:y1, x0:x1]
            shift[2:] = x0, y0
        pyr = search_pyramid(model, image, n_pyr)
    q = q - shift
    its: list[int] = []
    rel = np.inf
    c = None
    for l in levels:
        lv = model.levels[l]
        slv = lattice_level(lv, lattice_step(lv.frame.n_pixels, params.max_pixels))
        ev = _Evaluator(model, l, pyr[l], slv)
        c, r0, gm0 = ev.start(b_s, q)
        c, q, rel, n_it = search_level(ev, c, q, params, (r0, gm0))
        b_s, _ = split_c(model, lv, c)
        its.append(n_it)
    last = levels[-1]
    lv = model.levels[last]
    if last != 0 and report_full:  # report the residual at full resolution
        c0, r, gm = _Evaluator(model, 0, pyr[0]).start(b_s, q)
        rel, lv, c = _rel(r, gm), model.levels[0], c0
    q = q + shift
    b_s, b_g = split_c(model, lv, c)
    lm = apply_similarity(q, shape_from_bs(model, b_s))
    conv = bool(np.isfinite(rel) and rel <= params.converged_factor * model.levels[0].residual_ref)
    return FitResult(landmarks=lm, pose=Pose.from_q(q), b_s=b_s, b_g=b_g, c=c, residual=rel,
                     iterations=tuple(its), converged=conv)


def sample_texture(model: AAM, image: np.ndarray, landmarks: np.ndarray,
                   normalise: bool = False, level: int = 0) -> np.ndarray:
    """Warp an image to the mean shape and raster-scan it (B.28).

    Returns a float64 vector ``(C · n_pixels,)``: the reference pixels in row-major order
    of the reference frame, channel after channel (``model.texture_image`` unravels it).
    With ``normalise`` the photometric normalisation B.31–B.33 against the model's mean
    texture is applied.
    """
    lm = np.asarray(landmarks, np.float64)
    if lm.shape != (model.n_landmarks, 2):
        raise ValueError(f"landmarks must be ({model.n_landmarks}, 2), got {lm.shape}")
    img = pyramid(model, image, level + 1)[level]
    lv = model.levels[level]
    g = sample_level(lv, img, lm * 0.5 ** level).astype(np.float64)
    return _photometric(g, lv.gbar) if normalise else g
