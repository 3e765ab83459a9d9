"""Linearized Sigmoid Model (dissertation §4.4.1, eqs 4.1–4.2; Sun, Hollerbach & Mascaro).

Every pixel responds to force roughly as a sigmoid (eq. 4.1): flat, then linear, then
saturated. Instead of fitting the sigmoid, the model:

1. fits, at every training image's force ``F_j``, a locally weighted *linear* regression
   (LWLR) of the pixel's intensity on the three forces; its slope is the pixel's local
   gradient ``∇p_i(F_j)``;
2. marks the images whose gradient magnitude exceeds ``gradient_fraction`` (20 %) of the
   pixel's largest as its *response range*;
3. rejects the pixel if its intensities over the response range span less than
   ``min_range`` (5 on a 0–255 scale: "not varying enough");
4. fits the hyperplane ``p_i = a_i f_x + b_i f_y + c_i f_z + d_i`` to the response range and
   rejects the pixel if its correlation coefficient is under ``min_correlation`` (0.8);
5. predicts force from the kept pixels by generalised least squares (eq. 4.2),
   ``F = (Lᵀ Σ⁻¹ L)⁻¹ Lᵀ Σ⁻¹ (p − d)``, with ``L = [a b c]`` and ``Σ`` diagonal.

Readings where the text is open (each is a parameter; the defaults are the text's):

- the LWLR kernel is Gaussian in force space with standard deviation ``kernel_width_N``
  (1 N), truncated to neighbours within ``neighbour_widths`` (3) widths; a local fit with
  fewer than ``min_neighbours`` (5) images, or a singular one, has no gradient (zero);
- ``local_weighting``: ``"kernel"`` minimises ``Σ w r²``, the locally weighted regression of
  the text's reference [56]; ``"squared"`` is the author's later public code, which multiplies
  the rows of the local fit by the kernel weight and so minimises ``Σ w² r²`` (an effective
  Gaussian of σ/√2 ≈ 0.71 N); that code has no minimum-neighbour guard (``min_neighbours=0``);
- the gradient magnitude is the Euclidean norm of the 3-D slope;
- the correlation coefficient of the hyperplane is the multiple correlation ``R`` (the
  correlation of the fitted with the measured intensities);
- ``Σ`` holds each kept pixel's intensity variance over the training images
  (``weights="intensity"``: "a diagonal matrix consisting of the variances of each of the M
  retained pixels"); ``"residual"`` uses its residual variance about its hyperplane instead;
- the saturation limits of eq. 4.1 are the minimum and maximum intensity over the pixel's
  response range (the text estimates them so); with ``clamp`` each pixel is clamped to them
  before the GLS solve of eq. 4.2, so a saturated pixel reads as its limit, and an image with
  fewer than ``min_in_range`` (a fraction) of the kept pixels inside their limits is left
  out: its forces are NaN, which validation counts (``n_unpredicted``).

Prediction is linear in the (clamped) pixels, ``F = Q p − Q d`` with
``Q = (Lᵀ Σ⁻¹ L)⁻¹ Lᵀ Σ⁻¹``, so ``Q`` is precomputed at fit time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from fingernail.models.base import cached, cached_map, check_xf, load_model_arrays, save_model

PIXEL_CHUNK = 1024
"""Pixels processed at a time while fitting (bounds the ``3n × chunk`` gradient block)."""


LOCAL_WEIGHTINGS = ("kernel", "squared")
SINGULAR_RCOND = 1e-10
"""A response range whose hyperplane's normal matrix has λ_min ≤ this × λ_max lies on a plane."""


def local_design(f_query: np.ndarray, f_points: np.ndarray, kernel_width_N: float,
                 neighbour_widths: float, local_weighting: str = "kernel") -> tuple[np.ndarray, np.ndarray]:
    """Weights and local design of the LWLR between query and point forces.

    Returns ``w`` ``(q, k)``, the Gaussian of σ = ``kernel_width_N`` truncated beyond
    ``neighbour_widths`` σ (squared for ``local_weighting="squared"``: rows multiplied by the
    kernel weight), and ``a`` ``(q, k, 4)`` = ``[1, F_k − F_j]``.
    """
    if local_weighting not in LOCAL_WEIGHTINGS:
        raise ValueError(f"local_weighting must be one of {LOCAL_WEIGHTINGS}, got {local_weighting!r}")
    d = np.asarray(f_points, np.float64)[None, :, :] - np.asarray(f_query, np.float64)[:, None, :]
    r2 = np.einsum("jkc,jkc->jk", d, d)
    w = np.exp(-0.5 * r2 / kernel_width_N ** 2)
    w[r2 > (neighbour_widths * kernel_width_N) ** 2] = 0.0
    if local_weighting == "squared":
        w = w * w
    return w, np.concatenate([np.ones(d.shape[:2] + (1,)), d], axis=2)


def slope_rows(w: np.ndarray, a: np.ndarray, min_neighbours: int) -> np.ndarray:
    """``C_j`` ``(q, 3, 4)``: the slope rows of each local fit's inverse moment matrix.

    The local fit at query ``j`` has slope ``β_j = C_j Σ_k w_jk a_jk p_k``. A fit with fewer
    than ``min_neighbours`` neighbours, or a singular one (all neighbours on a plane or a
    line), gets ``C_j = 0``: no gradient.
    """
    m = np.matmul((a * w[..., None]).transpose(0, 2, 1), a)          # Σ_k w_jk a_jk a_jkᵀ
    ok = (w > 0).sum(axis=1) >= min_neighbours
    cond = np.linalg.cond(m[ok]) if ok.any() else np.array([])
    ok[np.flatnonzero(ok)[cond > 1e10]] = False
    c = np.zeros((w.shape[0], 3, 4))
    c[ok] = np.linalg.inv(m[ok])[:, 1:, :]
    return c


def lwlr_slope_operator(f: np.ndarray, kernel_width_N: float, neighbour_widths: float,
                        min_neighbours: int, local_weighting: str = "kernel") -> np.ndarray:
    """The linear map from pixel intensities to their LWLR slopes at every image's force.

    For query image ``j`` the local fit minimises ``Σ_k w_jk (p_k − α − βᵀ(F_k − F_j))²``
    with Gaussian weights ``w_jk``; its slope is ``β_j = H_j p`` for every pixel at once.

    Parameters
    ----------
    f
        ``(n, 3)`` forces [N].
    kernel_width_N, neighbour_widths, min_neighbours, local_weighting
        See :class:`LinearizedSigmoid`.

    Returns
    -------
    ndarray
        ``(n, 3, n)``: ``H[j, c]`` is the row giving the slope along force ``c`` at image ``j``.
    """
    w, a = local_design(f, f, kernel_width_N, neighbour_widths, local_weighting)
    return np.einsum("jcr,jkr,jk->jck", slope_rows(w, a, min_neighbours), a, w)


@dataclass(frozen=True, eq=False)
class LinearizedSigmoid:
    """The Linearized Sigmoid Model; unfitted until :meth:`fit` returns it with its parameters.

    Attributes
    ----------
    kernel_width_N
        Standard deviation of the Gaussian LWLR kernel in force space (1 N).
    neighbour_widths
        Neighbours farther than this many kernel widths get no weight (3).
    min_neighbours
        Fewest images in a local fit for it to give a gradient.
    gradient_fraction
        An image is in a pixel's response range where the gradient magnitude exceeds this
        fraction of the pixel's largest (0.2).
    min_range
        Smallest intensity span over the response range, on a 0–255 scale (5).
    full_scale
        The intensity of a saturated pixel (255 for 8-bit images, 65535 for 16-bit):
        ``min_range`` is scaled by ``full_scale / 255``.
    min_correlation
        Smallest correlation coefficient of the response-range hyperplane (0.8).
    weights
        ``"intensity"`` (Σ from the pixels' intensity variances, the text's) or ``"residual"``
        (from the hyperplane residuals).
    local_weighting
        ``"kernel"`` (``Σ w r²``, the text's) or ``"squared"`` (``Σ w² r²``, the author's code).
    clamp
        Clamp each pixel to its saturation limits before the GLS solve (the text's limits).
    min_in_range
        Fraction of the kept pixels that must lie inside their saturation limits for an image
        to be predicted (else NaN forces); 0 predicts every image.
    keep
        ``(d,)`` bool, the pixels kept (None before fitting); ``coef`` ``(M, 3)`` = ``L``,
        ``offset`` ``(M,)`` = ``d``, ``variance`` ``(M,)`` = ``diag Σ``, ``low``/``high``
        ``(M,)`` the saturation limits of the kept pixels.
    rejected
        Counts of the rejected pixels by reason (``flat``: no gradient anywhere,
        ``range``, ``correlation``, ``underdetermined``: < 5 images in the response range, or all on a plane).
    """

    kernel_width_N: float = 1.0
    neighbour_widths: float = 3.0
    min_neighbours: int = 5
    gradient_fraction: float = 0.2
    min_range: float = 5.0
    min_correlation: float = 0.8
    weights: str = "intensity"
    full_scale: float = 255.0
    local_weighting: str = "kernel"
    clamp: bool = True
    min_in_range: float = 0.5
    keep: np.ndarray | None = None
    coef: np.ndarray | None = None
    offset: np.ndarray | None = None
    variance: np.ndarray | None = None
    low: np.ndarray | None = None
    high: np.ndarray | None = None
    rejected: dict[str, int] = field(default_factory=dict)

    name = "lsm"

    def __post_init__(self) -> None:
        if self.weights not in ("residual", "intensity"):
            raise ValueError(f"weights must be 'residual' or 'intensity', got {self.weights!r}")
        if self.kernel_width_N <= 0 or self.neighbour_widths <= 0:
            raise ValueError("kernel_width_N and neighbour_widths must be > 0")
        if not 0 <= self.gradient_fraction < 1:
            raise ValueError(f"gradient_fraction must be in [0, 1), got {self.gradient_fraction}")
        if self.local_weighting not in LOCAL_WEIGHTINGS:
            raise ValueError(f"local_weighting must be one of {LOCAL_WEIGHTINGS}, got {self.local_weighting!r}")
        if not 0 <= self.min_in_range <= 1:
            raise ValueError(f"min_in_range must be in [0, 1], got {self.min_in_range}")

    # ------------------------------------------------------------------ fitting
    def fit(self, x: np.ndarray, f: np.ndarray, **aux: Any) -> "LinearizedSigmoid":
        """Fit to pixels ``x`` ``(n, d)`` and forces ``f`` ``(n, 3)``; ``aux`` is not used.

        Raises ValueError if fewer than 3 pixels survive (force is then not estimable).
        """
        x, f = check_xf(x, f)
        # one dense product per chunk: blocking the truncated kernel's ~45 % non-zeros by
        # force-space neighbourhoods was measured no faster (small GEMMs plus row gathers)
        h = lwlr_slope_operator(f, self.kernel_width_N, self.neighbour_widths, self.min_neighbours,
                                self.local_weighting)
        h32 = h.reshape(-1, h.shape[2]).astype(np.float32)           # (3n, n)

        def gradient_norms(pc: np.ndarray, chunk: slice) -> np.ndarray:
            g = (h32 @ pc).reshape(pc.shape[0], 3, pc.shape[1])
            return np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2 + g[:, 2] ** 2)

        def centred(chunk: slice) -> tuple[np.ndarray, np.ndarray]:
            p = np.asarray(x[:, chunk], dtype=np.float32)
            mu = p.mean(axis=0, dtype=np.float64)
            return p - mu.astype(np.float32), mu              # centred: precise float32 sums

        return self._fit_pixels(x.shape[1], f, centred, gradient_norms)

    def _fit_pixels(self, n_pixels: int, f: np.ndarray, centred: Any, gradient_norms: Any) -> "LinearizedSigmoid":
        """Steps 2–4 for every pixel chunk: ``centred(chunk) -> (p − μ, μ)`` gives the training
        intensities, ``gradient_norms(p − μ, chunk)`` their LWLR gradient magnitudes."""
        n = f.shape[0]
        a_design = np.hstack([f, np.ones((n, 1))])                           # [fx fy fz 1]
        outer = np.einsum("kr,ks->krs", a_design, a_design).reshape(n, 16).astype(np.float32)
        a_design = a_design.astype(np.float32)
        keep = np.zeros(n_pixels, bool)
        coef = np.zeros((n_pixels, 3))
        offset = np.zeros(n_pixels)
        variance = np.zeros(n_pixels)
        low, high = np.zeros(n_pixels), np.zeros(n_pixels)
        reasons = np.zeros(n_pixels, np.int8)  # 0 kept, 1 flat, 2 range, 3 correlation, 4 underdetermined
        for s in range(0, n_pixels, PIXEL_CHUNK):
            sl = slice(s, min(s + PIXEL_CHUNK, n_pixels))
            pc, mu = centred(sl)
            r = self._select_chunk(pc, mu, gradient_norms(pc, sl), a_design, outer)
            keep[sl], coef[sl], offset[sl], variance[sl], low[sl], high[sl], reasons[sl] = r
        n_keep = int(keep.sum())
        rejected = {k: int((reasons == i).sum()) for i, k in
                    enumerate(("kept", "flat", "range", "correlation", "underdetermined")) if i}
        if n_keep < 3:
            raise ValueError(f"the Linearized Sigmoid Model kept {n_keep} of {n_pixels} pixels (rejected: {rejected}); "
                             "at least 3 are needed to estimate three forces")
        return replace(self, keep=keep, coef=coef[keep], offset=offset[keep], variance=variance[keep],
                       low=low[keep], high=high[keep], rejected=rejected)

    def _select_chunk(self, pc: np.ndarray, mu: np.ndarray, gnorm: np.ndarray, a_design: np.ndarray,
                      outer: np.ndarray) -> tuple[np.ndarray, ...]:
        """Response range, span and hyperplane tests of a pixel chunk; ``pc + μ`` are the intensities."""
        from fingernail.models.lsm_kernels import response_range_sums, solve_hyperplanes  # numba: only when fitting

        n, c = pc.shape
        # 2.–3. the response range, its saturation limits (extremes) and sums, in one pass
        gmax, rm, pm, top, bottom, cnt, s1, s2, tot1, tot2 = response_range_sums(
            np.ascontiguousarray(pc, np.float32), np.ascontiguousarray(gnorm, np.float32),
            np.float32(self.gradient_fraction))
        flat = gmax <= 0
        span = top - bottom
        # 4. hyperplane over the response range: normal equations per pixel (float32 products
        # of centred intensities; the sums of squares in float64)
        normal = (rm.T @ outer).reshape(c, 4, 4).astype(np.float64)
        rhs = (pm.T @ a_design).astype(np.float64)                         # (c, 4)
        under = cnt < 5
        # a response range on a plane: λ_min ≤ 1e-10 λ_max; the kernel solves the systems it
        # proves well posed and leaves the eigenvalue test the rest
        beta, unsure = solve_hyperplanes(normal, rhs, under, SINGULAR_RCOND)
        if unsure.any():
            ev = np.linalg.eigvalsh(normal[unsure])
            plane = ev[:, 0] <= SINGULAR_RCOND * ev[:, -1]
            idx = np.flatnonzero(unsure)
            under[idx[plane]] = True
            solved = idx[~plane]
            beta[solved] = np.linalg.solve(normal[solved], rhs[solved][..., None])[..., 0]
        beta[under] = rhs[under]                  # not fitted (rejected): the identity's solution
        ss_res = np.maximum(s2 - np.einsum("pr,pr->p", beta, rhs), 0.0)
        ss_tot = s2 - s1 ** 2 / np.maximum(cnt, 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = np.sqrt(np.clip(1.0 - ss_res / ss_tot, 0.0, 1.0))
        corr[~(ss_tot > 0)] = 0.0
        reasons = np.zeros(c, np.int8)
        reasons[corr < self.min_correlation] = 3
        reasons[span < self.min_range * self.full_scale / 255.0] = 2
        reasons[under & ~flat] = 4
        reasons[flat] = 1
        keep = reasons == 0
        if self.weights == "residual":
            var = ss_res / np.maximum(cnt - 4, 1)
        else:
            var = (tot2 - tot1 ** 2 / n) / (n - 1)
        keep &= var > 0
        return keep, beta[:, :3], beta[:, 3] + mu, var, bottom + mu, top + mu, reasons

    # ------------------------------------------------------------------ validation shortcut
    def prepare(self, x: np.ndarray, f: np.ndarray) -> dict[str, np.ndarray]:
        """Kernel sums over *all* images, shared by every split (see :meth:`fit_predict`).

        With the truncated Gaussian weights ``w_jk`` of all images and pixels centred on
        their overall mean, ``S_0 = W P`` and ``S_c = W (F_c ∘ P)`` (c = x, y, z).
        """
        from fingernail.models.neighbour_blocks import force_groups

        x, f = check_xf(x, f)
        p32 = np.asarray(x, np.float32)
        mu = p32.mean(axis=0, dtype=np.float64)
        pc = p32 - mu.astype(np.float32)
        w32 = local_design(f, f, self.kernel_width_N, self.neighbour_widths,
                           self.local_weighting)[0].astype(np.float32)
        f32 = f.astype(np.float32)
        # one contiguous block per pixel chunk: a split's rows are then gathered fast. The
        # product is dense: gathering each force group's columns of the 4 × 1024-wide right
        # side costs more than the zeros it would skip (measured 85 against 65 ms a chunk)
        pcs, sums = [], []
        n = pc.shape[0]
        for s in range(0, pc.shape[1], PIXEL_CHUNK):
            p = np.ascontiguousarray(pc[:, s:s + PIXEL_CHUNK])
            q = np.empty((n, 4, p.shape[1]), np.float32)                # [P, F_x P, F_y P, F_z P]
            q[:, 0] = p
            q[:, 1:] = p[:, None, :] * f32[:, :, None]
            blk = np.empty_like(q)                                      # (image, [S_0, S_x, S_y, S_z], pixel)
            np.matmul(w32, q.reshape(n, -1), out=blk.reshape(n, -1))
            pcs.append(p)
            sums.append(blk)
        return {"pc": pcs, "mu": mu, "f": f, "sums": sums, "n_pixels": pc.shape[1], "groups": force_groups(f)}

    def fit_predict(self, state: dict[str, np.ndarray], train: np.ndarray, test: np.ndarray,
                    f_train: np.ndarray) -> np.ndarray:
        """Fit on the ``train`` rows and predict ``test``, from :meth:`prepare`'s sums.

        The local fit at training image ``j`` needs ``Σ_{k∈T} w_jk a_jk p_k`` with
        ``a_jk = [1, F_k − F_j]``: the sum over all images (from the shared sums) minus the
        held-out images' part, ``β_j = C_j S_j − H_jV p_V`` (``C_j`` the slope rows of the
        inverse local moment matrix). This costs ``3 m v d`` instead of ``3 m² d`` per split,
        and about 60 % of that on a default data set: the training images are taken in the
        force groups of :meth:`prepare`, and each group skips the held-out images beyond the
        kernel's reach (:mod:`fingernail.models.neighbour_blocks`). Float32 rounding makes the
        gradients differ from :meth:`fit` by ~1e-5 relative.
        """
        from fingernail.models.lsm_kernels import gradient_norms_from_sums  # numba: only when validating
        from fingernail.models.neighbour_blocks import BlockedRows, group_slices

        f = state["f"]
        pcs, mu, sums = state["pc"], state["mu"], state["sums"]
        train, test = np.asarray(train, np.int64), np.asarray(test, np.int64)
        # training images in force groups (the fit does not depend on their order), so that the
        # held-out product skips the groups' zero columns
        groups = state["groups"]
        train = train[np.argsort(groups[train], kind="stable")]
        ft = f[train]
        cmat = slope_rows(*local_design(ft, ft, self.kernel_width_N, self.neighbour_widths, self.local_weighting),
                          self.min_neighbours)
        w_tv, a_tv = local_design(ft, f[test], self.kernel_width_N, self.neighbour_widths, self.local_weighting)
        hv = np.matmul(cmat, (a_tv * w_tv[..., None]).transpose(0, 2, 1)).reshape(-1, test.size)
        hv = BlockedRows.build(hv.astype(np.float32), group_slices(groups[train], width=3))
        # local coordinates: Σ w (F_k − F_j) p = S_c − F_jc S_0, folded into the slope rows
        shift = np.tile(np.eye(4), (train.size, 1, 1))
        shift[:, 1:, 0] = -ft
        dmat = np.matmul(cmat, shift).astype(np.float32)          # (m, 3, 4)

        correction = np.empty((3 * train.size, PIXEL_CHUNK), np.float32)

        def centred(chunk: slice) -> tuple[np.ndarray, np.ndarray]:
            return pcs[chunk.start // PIXEL_CHUNK][train], mu[chunk]

        def gradient_norms(pct: np.ndarray, chunk: slice) -> np.ndarray:
            k = chunk.start // PIXEL_CHUNK
            # the gradient over all images from the shared sums, minus the held-out images' part
            # one output buffer for every chunk: it stays in cache
            corr = hv.matmul(pcs[k][test], out=correction[:, :pct.shape[1]])
            return gradient_norms_from_sums(dmat, sums[k], train, corr)

        fitted = self._fit_pixels(int(state["n_pixels"]), ft, centred, gradient_norms)
        x_test = np.concatenate([p[test] for p in pcs], axis=1) + mu.astype(np.float32)
        return fitted.predict(x_test)

    # ------------------------------------------------------------------ prediction
    def _fitted(self) -> np.ndarray:
        if self.keep is None:
            raise ValueError("the Linearized Sigmoid Model is not fitted: call fit() first")
        return self.keep

    @property
    def gls_operator(self) -> np.ndarray:
        """``Q = (Lᵀ Σ⁻¹ L)⁻¹ Lᵀ Σ⁻¹`` ``(3, M)`` of eq. 4.2 over the kept pixels."""
        self._fitted()
        lw = self.coef / self.variance[:, None]                # Σ⁻¹ L
        return np.linalg.solve(self.coef.T @ lw, lw.T)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Forces ``(n, 3)`` by eq. 4.2 for pixel rows ``x`` ``(n, d)``.

        With :attr:`clamp` the kept pixels are clamped to their saturation limits first; rows
        with fewer than :attr:`min_in_range` of them inside the limits are NaN (left out).
        """
        keep = self._fitted()
        x, _ = check_xf(x)
        if x.shape[1] != keep.size:
            raise ValueError(f"X has {x.shape[1]} pixels, the model was fitted on {keep.size}")
        if not self.clamp and self.min_in_range <= 0:
            def fold() -> tuple[np.ndarray, np.ndarray]:
                # F = Q (p_kept − d) = x W + b with W zero on the rejected pixels
                q = self.gls_operator
                w = np.zeros((keep.size, 3))
                w[keep] = q.T
                return w, -(q @ self.offset)
            return cached_map(self, fold)(x)
        q = self._gls_cached()
        p = np.asarray(x[:, keep], dtype=np.float64)
        inside = self.fraction_in_range(p)
        if self.clamp:
            np.clip(p, self.low, self.high, out=p)
        f = (p - self.offset) @ q.T
        f[inside < self.min_in_range] = np.nan
        return f

    def fraction_in_range(self, p_kept: np.ndarray) -> np.ndarray:
        """Per row, the fraction of the kept pixels ``p_kept`` ``(n, M)`` inside their saturation limits."""
        self._fitted()
        if self.low is None or self.high is None:
            raise ValueError("this Linearized Sigmoid Model has no saturation limits (saved before they were kept)")
        return ((p_kept >= self.low) & (p_kept <= self.high)).mean(axis=1)

    def _gls_cached(self) -> np.ndarray:
        return cached(self, "_gls", lambda: self.gls_operator)

    @property
    def n_kept(self) -> int:
        return int(self._fitted().sum())

    def maps(self) -> dict[str, np.ndarray]:
        """Per-pixel maps over all ``d`` pixels (0 where rejected): ``d`` and ``fx, fy, fz`` = ``a, b, c``."""
        keep = self._fitted()
        out = {}
        for name, col in (("d", self.offset), ("fx", self.coef[:, 0]), ("fy", self.coef[:, 1]),
                          ("fz", self.coef[:, 2])):
            v = np.zeros(keep.size)
            v[keep] = col
            out[name] = v
        return out

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None) -> None:
        """Write the fitted model to ``path`` (NPZ)."""
        self._fitted()
        settings = {k: np.array(getattr(self, k)) for k in SETTINGS}
        save_model(path, self.name, meta, keep=self.keep, coef=self.coef, offset=self.offset,
                   variance=self.variance, low=self.low, high=self.high,
                   rejected=np.array([self.rejected.get(k, 0) for k in REJECT_REASONS]), **settings)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "LinearizedSigmoid":
        """Read a model written by :meth:`save`."""
        a = load_model_arrays(path, cls.name)
        settings = {k: a[k].item() for k in SETTINGS if k in a}
        return cls(**settings, keep=a["keep"], coef=a["coef"], offset=a["offset"], variance=a["variance"],
                   low=a.get("low"), high=a.get("high"), rejected=dict(zip(REJECT_REASONS, (int(v) for v in a["rejected"]))))


SETTINGS = ("kernel_width_N", "neighbour_widths", "min_neighbours", "gradient_fraction", "min_range",
            "min_correlation", "weights", "full_scale", "local_weighting", "clamp", "min_in_range")
REJECT_REASONS = ("flat", "range", "correlation", "underdetermined")
