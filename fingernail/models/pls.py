"""Partial least squares regression on registered pixels (beyond the dissertation).

PLS is the chemometrics alternative to the principal components regression of EigenNail:
its latent directions maximise covariance with the forces rather than pixel variance, so
fewer components can carry the force signal. This is PLS2 (one model for Fx, Fy, Fz) on
the centred pixels and forces, neither scaled (all pixels share one intensity unit, all
forces one unit, N).

The number of components is chosen by ``inner_folds``-fold cross-validation on the
training images only (the RMS over the three directions, smallest wins), up to
``max_components``.

Computation (n images ≪ d pixels): the *kernel* form of NIPALS PLS (Rännar et al. 1994;
Rosipal & Trejo 2001) works on the n × n Gram matrix ``K = X_c X_cᵀ``. For PLS2 the
NIPALS iteration for each component has a closed form: the X-weight is the leading left
singular vector of ``X_cᵀ Y``, so the score is ``t ∝ K Y a`` with ``a`` the leading
eigenvector of ``Yᵀ K Y`` (3 × 3). After deflation by ``t`` (of ``Y``; the deflated
kernel's products are ``(I − T Tᵀ) K Y``, so ``K`` itself is never rebuilt), the fitted
model predicts ``Ŷ = K_* U (Tᵀ K U)⁻¹ Tᵀ Y`` (``K_*`` the cross-Gram of new rows, on the
undeflated ``K``; ``U`` the Y-scores ``Y a``), which is exactly linear PLS (tested against
explicit NIPALS). The inner cross-validation gets the predictions of every component count
from one decomposition per fold.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fingernail.models.base import cached_map, check_xf, load_model_arrays, save_model
from fingernail.models.gram import centred_gram, centre_gram_blocks, inner_cv_rms


def kernel_pls_scores(k: np.ndarray, y: np.ndarray, n_components: int) -> tuple[np.ndarray, np.ndarray]:
    """X-scores ``T`` (orthonormal) and Y-scores ``U`` ``(m, a)`` of kernel PLS2 on a centred Gram ``k``.

    ``y`` is centred. The kernel is never deflated: with ``Y`` deflated by the previous
    scores, the deflated kernel's product is ``K_a Y_a = (I − T Tᵀ) K Y_a``. Stops early
    (fewer columns) when the deflated forces vanish.
    """
    k = np.asarray(k, dtype=np.float64)
    y = np.array(y, dtype=np.float64)
    m = k.shape[0]
    t_all = np.zeros((m, n_components))
    u_all = np.zeros((m, n_components))
    scale = max(float(np.trace(k)), 1e-300) * max(float(np.sum(y * y)), 1e-300)
    a = 0
    for a in range(n_components):
        ky = k @ y
        if a:
            ky -= t_all[:, :a] @ (t_all[:, :a].T @ ky)
        evals, evecs = np.linalg.eigh(y.T @ ky)
        if evals[-1] <= 1e-12 * scale:
            break
        w = evecs[:, -1]
        t = ky @ w
        tn = np.linalg.norm(t)
        if tn <= 0:
            break
        t /= tn
        t_all[:, a] = t
        u_all[:, a] = y @ w
        y -= np.outer(t, t @ y)
    else:
        a = n_components
    return t_all[:, :a], u_all[:, :a]


def kernel_pls_path(k: np.ndarray, y: np.ndarray, t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Tᵀ K U, Tᵀ Y)``: what the dual coefficients of every component count are made from."""
    return t.T @ (k @ u), t.T @ y


def kernel_pls_dual(k: np.ndarray, y: np.ndarray, t: np.ndarray, u: np.ndarray, a: int,
                    path: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Dual coefficients ``α`` ``(m, 3)`` of the ``a``-component model: ``Ŷ_c = K_* α``."""
    if a == 0:
        return np.zeros((k.shape[0], y.shape[1]))
    tku, tty = path if path is not None else kernel_pls_path(k, y, t, u)
    return u[:, :a] @ np.linalg.solve(tku[:a, :a], tty[:a])


def choose_components(k: np.ndarray, y: np.ndarray, max_components: int, folds: np.ndarray) -> tuple[int, np.ndarray]:
    """Inner cross-validation: the component count with the smallest pooled RMS, and the RMS per count.

    ``folds`` ``(m,)`` assigns every training image to a fold; the RMS of counts ``0..max``
    (0 = predict the mean force) is returned.
    """
    def squared_errors(kc_tr: np.ndarray, kc_val: np.ndarray, y_tr: np.ndarray, y_val: np.ndarray) -> np.ndarray:
        ym = y_tr.mean(axis=0)
        yc = y_tr - ym
        t, u = kernel_pls_scores(kc_tr, yc, min(max_components, len(y_tr) - 2))
        tku, tty = kernel_pls_path(kc_tr, yc, t, u)
        kvu = kc_val.T @ u
        sq = np.zeros(max_components + 1)
        for a in range(max_components + 1):
            a_eff = min(a, t.shape[1])
            pred = ym + (kvu[:, :a_eff] @ np.linalg.solve(tku[:a_eff, :a_eff], tty[:a_eff]) if a_eff else 0.0)
            sq[a] = np.sum((pred - y_val) ** 2)
        return sq

    rms = inner_cv_rms(k, y, folds, max_components + 1, squared_errors)
    return int(np.argmin(rms)), rms


def inner_folds(m: int, n_folds: int, seed: int) -> np.ndarray:
    """Fold of each of ``m`` training images: a seeded permutation dealt into ``n_folds``."""
    perm = np.random.default_rng(seed).permutation(m)
    folds = np.empty(m, np.int64)
    folds[perm] = np.arange(m) % max(1, min(n_folds, m))
    return folds


@dataclass(frozen=True, eq=False)
class PLS:
    """PLS2 regression of the forces on registered pixels, components by inner cross-validation.

    Attributes
    ----------
    max_components
        Largest component count considered.
    inner_folds
        Folds of the inner cross-validation on the training images.
    seed
        Seed of the inner folds (fixed, so the model is a deterministic function of its data).
    n_components
        The chosen count (None before fitting).
    coef, x_mean, offset
        The fitted map ``F = (x − x̄) B + F̄``: ``B`` ``(d, 3)``, ``x̄`` ``(d,)``, ``F̄`` ``(3,)``.
    """

    max_components: int = 30
    inner_folds: int = 5
    seed: int = 0
    n_components: int | None = None
    coef: np.ndarray | None = None
    x_mean: np.ndarray | None = None
    offset: np.ndarray | None = None

    name = "pls"

    def __post_init__(self) -> None:
        if self.max_components < 1 or self.inner_folds < 2:
            raise ValueError("max_components must be >= 1 and inner_folds >= 2")

    def _select(self, k: np.ndarray, f: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """Choose the count on the training Gram ``k`` (uncentred block), fit, return dual coefficients."""
        m = k.shape[0]
        a, _ = choose_components(k, f, self.max_components, inner_folds(m, self.inner_folds, self.seed))
        idx = np.arange(m)
        kc, _ = centre_gram_blocks(k, idx, idx[:0])
        fm = f.mean(axis=0)
        t, u = kernel_pls_scores(kc, f - fm, a)
        a = t.shape[1]
        return a, kernel_pls_dual(kc, f - fm, t, u, a), fm, kc

    def fit(self, x: np.ndarray, f: np.ndarray, **aux: Any) -> "PLS":
        """Fit to pixels ``x`` ``(n, d)`` and forces ``f`` ``(n, 3)``; ``aux`` is not used."""
        x, f = check_xf(x, f)
        xm = x.mean(axis=0, dtype=np.float64)
        k = centred_gram(x)
        a, alpha, fm, _ = self._select(k, f)
        # primal coefficients: Ŷ_c = X_c* X_cᵀ α  ⇒  B = X_cᵀ α
        b = np.zeros((x.shape[1], 3))
        for s in range(0, x.shape[0], 256):
            b += (np.asarray(x[s:s + 256], np.float64) - xm).T @ alpha[s:s + 256]
        return replace(self, n_components=a, coef=b, x_mean=xm, offset=fm)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Forces ``(n, 3)`` for pixel rows ``x`` ``(n, d)``."""
        if self.coef is None:
            raise ValueError("the PLS model is not fitted: call fit() first")
        x, _ = check_xf(x)
        return cached_map(self, lambda: (self.coef, self.offset - self.x_mean @ self.coef))(x)

    def prepare(self, x: np.ndarray, f: np.ndarray | None = None) -> np.ndarray:
        """The Gram matrix of all images (see :func:`fingernail.models.gram.centred_gram`)."""
        return centred_gram(x)

    def fit_predict(self, gram: np.ndarray, train: np.ndarray, test: np.ndarray, f_train: np.ndarray) -> np.ndarray:
        """Fit on the ``train`` rows (count by inner CV on them only) and predict ``test``, from the Gram matrix."""
        f_train = np.asarray(f_train, np.float64)
        _, alpha, fm, _ = self._select(gram[np.ix_(train, train)], f_train)
        _, kc_test = centre_gram_blocks(gram, train, test)
        return kc_test.T @ alpha + fm

    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None) -> None:
        """Write the fitted model to ``path`` (NPZ)."""
        if self.coef is None:
            raise ValueError("the PLS model is not fitted: call fit() first")
        save_model(path, self.name, meta, max_components=np.array(self.max_components),
                   inner_folds=np.array(self.inner_folds), seed=np.array(self.seed),
                   n_components=np.array(self.n_components), coef=self.coef, x_mean=self.x_mean,
                   offset=self.offset)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "PLS":
        """Read a model written by :meth:`save`."""
        a = load_model_arrays(path, cls.name)
        return cls(max_components=int(a["max_components"]), inner_folds=int(a["inner_folds"]),
                   seed=int(a["seed"]), n_components=int(a["n_components"]), coef=a["coef"],
                   x_mean=a["x_mean"], offset=a["offset"])
