"""EigenNail Magnitude Model (dissertation §4.4.2, eqs 4.3–4.4; §3.7).

Principal Components Regression: a PCA of the registered pixel vectors keeps the first
``k`` EigenNails explaining 99 % of the variance (eq. 4.3, ``g = ḡ + Σ w``); the Nail-Space
coordinates ``w`` of every image are related to Fx, Fy, Fz at once by linear least squares
with an offset (eq. 4.4, ``F = K w + F_0``). The pipeline passes the green channel.

Besides :meth:`EigenNail.fit`/:meth:`~EigenNail.predict`, :class:`EigenNail` offers the
validation shortcut used by :func:`fingernail.evaluation.validation.validate`: the Gram
matrix ``X Xᵀ`` of all images is computed once, and each split's PCA comes from the
eigen-decomposition of the centred training block of it — the same small-sample
computation :func:`fingernail.pca.fit_pca` performs, so predictions are identical up to
rounding (tested).

Beyond the text, ``components="inner_cv"`` chooses ``k`` instead by ``inner_folds``-fold
cross-validation on the training images alone (the pooled RMS over Fx, Fy, Fz, smallest
wins, up to ``max_components``): the 99 % rule keeps what the nuisances (sensor noise,
placement) need as well as what the force needs. One eigen-decomposition per inner fold
gives the predictions of every ``k`` (the training coordinates are orthogonal, so eq. 4.4's
coefficients do not change as components are added).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fingernail.io.errors import DataError
from fingernail.models.base import cached_map, check_xf, load_model_arrays, lstsq_with_offset, save_model
from fingernail.models.gram import centre_gram_blocks, centred_gram, inner_cv_rms
from fingernail.models.pls import inner_folds as deal_inner_folds
from fingernail.pca import PCAModel, fit_pca, n_components_for

VARIANCE_KEPT = 0.99  # §4.4.2: "retain 99% of the variation"
COMPONENT_RULES = ("variance", "inner_cv")


def centred_eigen(gc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (decreasing) and vectors of ``gc / (m − 1)``, the centred Gram of ``m`` rows."""
    ev, u = np.linalg.eigh(gc / max(gc.shape[0] - 1, 1))
    return ev[::-1], u[:, ::-1]


def usable_components(ev: np.ndarray, m: int, k: int) -> np.ndarray:
    """Which of the first ``k`` components carry variance above round-off (a mask of ``k``)."""
    lam = np.clip(ev[:k], 0, None)
    return lam > (ev[0] if ev.size else 0.0) * 1e-12 * m


def cv_components(gram: np.ndarray, f: np.ndarray, max_components: int, folds: np.ndarray) -> tuple[int, np.ndarray]:
    """Inner cross-validation of the EigenNail count: the ``k`` with the smallest pooled RMS.

    ``gram`` is a Gram matrix of the ``m`` training rows (any common centring), ``f`` their
    forces, ``folds`` ``(m,)`` their inner folds. Returns ``k`` (≥ 1) and the RMS of
    ``k = 0..max_components`` (0: the mean force).
    """
    def squared_errors(gc: np.ndarray, kc: np.ndarray, f_tr: np.ndarray, f_val: np.ndarray) -> np.ndarray:
        m = len(f_tr)
        ev, u = centred_eigen(gc)
        k = min(max_components, m - 1)
        ok = usable_components(ev, m, k)
        u, lam = u[:, :k] * ok, np.where(ok, np.clip(ev[:k], 0, None), 1.0)
        scale = 1.0 / np.sqrt((m - 1) * lam)
        fm = f_tr.mean(axis=0)
        coef = (u.T @ (f_tr - fm)) * scale[:, None]                        # (k, 3)
        w_val = (kc.T @ u) * scale                                         # (v, k)
        # predictions of every count at once: cumulative sums of the per-component terms
        steps = np.cumsum(w_val[:, :, None] * coef[None, :, :], axis=1)    # (v, k, 3)
        err = np.concatenate([np.zeros((len(f_val), 1, 3)), steps], axis=1) + (fm - f_val)[:, None, :]
        per_k = np.sum(err ** 2, axis=(0, 2))
        sq = np.full(max_components + 1, per_k[-1])                        # no more components to add
        sq[:per_k.size] = per_k
        return sq

    rms = inner_cv_rms(gram, f, folds, max_components + 1, squared_errors)
    return max(1, int(np.argmin(rms[1:]) + 1)), rms


@dataclass(frozen=True, eq=False)
class EigenNail:
    """The EigenNail Magnitude Model; unfitted until :meth:`fit` returns it with its parameters.

    Attributes
    ----------
    variance_kept
        Fraction of the pixel variance the EigenNails keep (eq. 4.3: 99 %).
    components
        How ``k`` is chosen: ``"variance"`` (the 99 % rule of eq. 4.3) or ``"inner_cv"``
        (inner cross-validation on the training images, beyond the text).
    max_components, inner_folds, seed
        For ``"inner_cv"``: the largest ``k`` tried, the folds, and their seed (fixed, so the
        fit is a deterministic function of its data).
    pca
        The EigenNails (``pca.components`` are ``Σᵀ`` of eq. 4.3); None before fitting.
    coef
        ``(k, 3)`` = ``Kᵀ`` of eq. 4.4 (one column per force direction).
    offset
        ``(3,)`` = ``F_0``.
    """

    variance_kept: float = VARIANCE_KEPT
    components: str = "variance"
    max_components: int = 400
    inner_folds: int = 5
    seed: int = 0
    pca: PCAModel | None = None
    coef: np.ndarray | None = None
    offset: np.ndarray | None = None
    folded: dict[str, np.ndarray] | None = None

    name = "eigennail"

    def __post_init__(self) -> None:
        if self.components not in COMPONENT_RULES:
            raise ValueError(f"components must be one of {COMPONENT_RULES}, got {self.components!r}")
        if self.max_components < 1 or self.inner_folds < 2:
            raise ValueError("max_components must be >= 1 and inner_folds >= 2")

    def chosen_components(self, gram: np.ndarray, f: np.ndarray) -> int | None:
        """``k`` by inner cross-validation on the rows of ``gram`` (``"inner_cv"``), else None."""
        if self.components != "inner_cv":
            return None
        m = gram.shape[0]
        return cv_components(gram, f, min(self.max_components, m - 2),
                             deal_inner_folds(m, self.inner_folds, self.seed))[0]

    def fit(self, x: np.ndarray, f: np.ndarray, **aux: Any) -> "EigenNail":
        """Fit to pixels ``x`` ``(n, d)`` and forces ``f`` ``(n, 3)``; ``aux`` is not used."""
        x, f = check_xf(x, f)
        k = self.chosen_components(centred_gram(x), f) if self.components == "inner_cv" else None
        pca = (fit_pca(x, variance_kept=self.variance_kept) if k is None
               else fit_pca(x, variance_kept=1.0, max_components=k))
        coef, offset = lstsq_with_offset(pca.project(x), f)
        return replace(self, pca=pca, coef=coef, offset=offset, folded=None)

    def _fitted(self) -> PCAModel:
        if self.pca is None:
            raise ValueError("the EigenNail model is not fitted: call fit() first" if self.folded is None else
                             "this EigenNail model was saved without its EigenNails (save(..., eigennails=True) "
                             "keeps them); it predicts and draws maps but has no Nail Space")
        return self.pca

    def _fold(self) -> dict[str, np.ndarray]:
        """The model as per-pixel maps: ``weights`` ``Σ Kᵀ`` (d, 3), ``contribution`` (eq. 4.10), ``mean``."""
        if self.folded is not None:
            return self.folded
        pca = self._fitted()
        f = {"weights": pca.components.T @ self.coef,
             "contribution": (pca.components.T * np.sqrt(pca.variances)) @ self.coef,
             "mean": pca.mean, "variances": pca.variances}
        object.__setattr__(self, "folded", f)
        return f

    def nail_space(self, x: np.ndarray) -> np.ndarray:
        """Nail-Space coordinates ``w`` ``(n, k)`` of pixel rows ``x``."""
        return self._fitted().project(x)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Forces ``(n, 3)`` predicted for pixel rows ``x`` ``(n, d)``."""
        if self.pca is None and self.folded is None:
            self._fitted()
        x, _ = check_xf(x)
        # (x − ḡ) Σ Kᵀ + F_0 folded once into x W + b with W = Σ Kᵀ (d, 3): one product per frame
        f = self._fold()
        return cached_map(self, lambda: (f["weights"], self.offset - f["mean"] @ f["weights"]))(x)

    def maps(self) -> dict[str, np.ndarray]:
        """Contribution of every pixel to each force (eq. 4.10): ``p_j = Σ_i a_ji φ_i √λ_i``, ``(d,)`` each."""
        p = self._fold()["contribution"]
        return {"fx": p[:, 0], "fy": p[:, 1], "fz": p[:, 2]}

    @property
    def mean(self) -> np.ndarray:
        """The mean pixel vector ``ḡ``."""
        return self._fold()["mean"]

    @property
    def n_components(self) -> int:
        return int(self._fold()["variances"].size)

    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None,
             eigennails: bool = False) -> None:
        """Write the fitted model to ``path`` (NPZ).

        By default only what prediction and the contribution maps need is kept (the folded
        ``(d, 3)`` maps, a few MB); ``eigennails=True`` also keeps the ``k × d`` EigenNails
        (hundreds of MB at full resolution) so that :meth:`nail_space` works after loading.
        """
        f = self._fold()
        full = {}
        if eigennails:
            pca = self._fitted()
            full = {"components": pca.components, "total_variance": np.array(pca.total_variance)}
        save_model(path, self.name, meta, variance_kept=np.array(self.variance_kept),
                   component_rule=np.array(self.components), max_components=np.array(self.max_components),
                   inner_folds=np.array(self.inner_folds), seed=np.array(self.seed), mean=f["mean"],
                   variances=f["variances"], weights=f["weights"], contribution=f["contribution"],
                   coef=self.coef, offset=self.offset, **full)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "EigenNail":
        """Read a model written by :meth:`save`."""
        a = load_model_arrays(path, cls.name)
        pca = None
        if "components" in a:
            pca = PCAModel(mean=a["mean"], components=a["components"], variances=a["variances"],
                           total_variance=float(a["total_variance"]))
        keys = ("weights", "contribution", "mean", "variances")
        folded = {k: a[k] for k in keys} if all(k in a for k in keys) else None
        if pca is None and folded is None:
            raise DataError(path, "EigenNail file has neither EigenNails nor folded maps")
        rule = {k: a[k].item() for k in ("max_components", "inner_folds", "seed") if k in a}
        if "component_rule" in a:
            rule["components"] = str(a["component_rule"])
        return cls(variance_kept=float(a["variance_kept"]), **rule, pca=pca, coef=a["coef"], offset=a["offset"],
                   folded=folded)

    def fit_prepared(self, gram: np.ndarray, x: np.ndarray, f: np.ndarray) -> "EigenNail":
        """The fit on every row from the Gram matrix :meth:`prepare` made for the validation,
        as the folded model :meth:`save` writes by default (no EigenNails: ``nail_space`` needs
        :meth:`fit`). Equal to ``fit(x, f)`` up to rounding (tested) for one ``(d, n)·(n, 3)``
        product instead of a second Gram matrix and the ``k × d`` EigenNails.

        With ``G = X_c X_cᵀ = U (n−1)Λ Uᵀ`` the Nail-Space coordinates are ``w = U sqrt((n−1)Λ)``,
        so eq. 4.4 gives ``Kᵀ = Uᵀ (F − F̄) / sqrt((n−1)Λ)``, ``F_0 = F̄``, and the folded maps are
        ``Σ Kᵀ = X_cᵀ U Kᵀ / sqrt((n−1)Λ)`` and (eq. 4.10) ``Σ √Λ Kᵀ = X_cᵀ U Kᵀ / sqrt(n−1)``.
        """
        x, f = check_xf(x, f)
        n = x.shape[0]
        if gram.shape != (n, n):
            raise ValueError(f"Gram matrix must be ({n}, {n}) for {n} rows, got {gram.shape}")
        if n < 2:
            raise ValueError(f"need at least 2 images, got {n}")
        u, lam, scale, coef, offset = self._from_centred_gram(gram, f, self.chosen_components(gram, f))
        mean = x.mean(axis=0, dtype=np.float64)
        a = np.column_stack([u @ (coef * scale[:, None]), u @ coef / np.sqrt(n - 1)])  # (n, 6)
        maps = -np.outer(mean, a.sum(axis=0))  # X_cᵀ a = Xᵀ a − x̄ 1ᵀa, Xᵀ a by row blocks (float16 pixels)
        for s in range(0, n, 128):
            maps += x[s:s + 128].astype(np.float64).T @ a[s:s + 128]
        folded = {"weights": maps[:, :3], "contribution": maps[:, 3:], "mean": mean, "variances": lam}
        return replace(self, pca=None, coef=coef, offset=offset, folded=folded)

    def prepare(self, x: np.ndarray, f: np.ndarray | None = None) -> np.ndarray:
        """Gram matrix of all images (:func:`fingernail.models.gram.centred_gram`)."""
        return centred_gram(x)

    def fit_predict(self, gram: np.ndarray, train: np.ndarray, test: np.ndarray,
                    f_train: np.ndarray) -> np.ndarray:
        """Fit on the ``train`` rows and predict the ``test`` rows, from the Gram matrix.

        With ``C`` the centring of the ``m`` training rows and ``G`` the Gram matrix:
        ``C G_TT C / (m−1) = U Λ Uᵀ`` gives the EigenNails ``P = X_Tcᵀ U / sqrt((m−1)Λ)``
        (as in :func:`fingernail.pca.fit_pca`), so the Nail-Space coordinates of any image
        ``j`` are ``w_j = Uᵀ C (G_Tj − G_TT 1/m) / sqrt((m−1)Λ)`` — pixels never touched.
        """
        m = train.size
        if m < 2:
            raise ValueError(f"need at least 2 training images, got {m}")
        gc, kc = centre_gram_blocks(gram, train, test)
        k = self.chosen_components(gram[np.ix_(train, train)], f_train)
        u, lam, scale, coef, offset = self._from_centred_gram(gc, f_train, k)
        return ((kc.T @ u) * scale) @ coef + offset

    def training_coordinates(self, gram: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Nail-Space coordinates ``w`` ``(m, k)`` of the images ``rows`` under the EigenNails
        fitted on those images alone (eq. 4.3), from a Gram matrix of all images (:meth:`prepare`):
        ``w = U sqrt((m−1)Λ)`` of the centred block, the matrix eq. 4.4 is solved on."""
        rows = np.asarray(rows, dtype=np.int64)
        if rows.size < 2:
            raise ValueError(f"need at least 2 images, got {rows.size}")
        gc, _ = centre_gram_blocks(gram, rows, rows[:0])
        u, _, scale, _, _ = self._from_centred_gram(gc, np.zeros((rows.size, 3)))
        return u / scale

    def _from_centred_gram(self, gc: np.ndarray, f: np.ndarray, k: int | None = None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """EigenNails and eq. 4.4 from the centred Gram matrix ``gc`` of ``m`` rows and their forces:
        ``(U, Λ, 1/sqrt((m−1)Λ), Kᵀ, F_0)``; ``k`` EigenNails if given, else by the 99 % rule."""
        m = gc.shape[0]
        ev, u = centred_eigen(gc)
        if k is None:
            total = float(np.clip(ev, 0, None).sum())
            k = n_components_for(ev, self.variance_kept) if total > 0 else 0
        k = min(k, m - 1)
        # directions with round-off variance only (rank-deficient data, variance_kept≈1)
        # would be amplified by 1/sqrt(λ); they carry nothing, so drop them
        ok = usable_components(ev, m, k)
        u, lam = u[:, :k][:, ok], np.clip(ev[:k], 0, None)[ok]
        scale = 1.0 / np.sqrt((m - 1) * lam)
        # the training coordinates w_T = U sqrt((m−1)Λ) have zero mean and orthogonal
        # columns, so the least squares of eq. 4.4 is closed-form: F_0 = mean F and
        # Kᵀ = (w_Tᵀ w_T)⁻¹ w_Tᵀ F = Uᵀ (F − F̄) / sqrt((m−1)Λ)
        f = np.asarray(f, dtype=np.float64)
        offset = f.mean(axis=0)
        coef = (u.T @ (f - offset)) * scale[:, None]
        return u, lam, scale, coef, offset
