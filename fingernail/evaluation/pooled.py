"""Force models that start from other people: a basis and a head learnt from the other
subjects' data sets, and a new subject's few images to adapt them (leave one subject out).

Beyond the dissertation, whose every model is one person's (§4.4). All data sets of one finger
are registered into one *generic frame* (the Procrustes mean of their AAMs' mean shapes, the
same 75 landmarks; :func:`generic_shape`), so their green pixels correspond. For a new subject:

* the **pooled basis**: EigenNails (PCA, eq. 4.3) of the other subjects' images, each data set
  centred on its own mean image (what differs between people — skin, nail, placement — is
  mostly that mean), from up to ``basis_images`` images per data set;
* the **pooled head**: eq. 4.4 on all the other subjects' images, forces centred per data set too;
* the **new subject's head**: with ``n`` of the new subject's images, their mean image and mean
  force centre the new images, and the head is refitted on them shrunk toward the pooled head
  (ridge on the difference, its weight chosen by leave-one-out over the ``n`` images). With
  ``n = 0`` the pooled model predicts from the other data sets' mean image and force.

Beside it, per-subject EigenNail fitted on the same ``n`` images (in the same generic frame),
and both predict the same held-out test images of the new subject. Everything after the
pixels is done on inner products with the basis images (:func:`cross_products`), so the
pixels are read once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fingernail.aam.shape import centre_scale, generalised_procrustes
from fingernail.evaluation.calibration_design import ConfigSettings, rms_row, split_test_pool
from fingernail.models.eigennail import EigenNail, usable_components
from fingernail.pca import n_components_for
from fingernail.seeds import derive_rng

POOLED, PER_SUBJECT = "pooled", "per_subject"


@dataclass(frozen=True)
class PooledSettings(ConfigSettings):
    """How the pooled models are compared (``analysis.pooled``).

    ``counts``: the new subject's images the heads are fitted on (0: the pooled model alone;
    the whole pool is always added); ``n_repeats`` test/pool splits per data set, the test set
    ``test_fraction`` of its images; ``basis_images`` per other data set for the basis;
    ``variance_kept`` the EigenNails kept (99 %, §4.4.2); ``ridge_grid`` the shrinkage weights
    tried, relative to the mean eigenvalue of the basis.
    """

    counts: tuple[int, ...] = (0, 10, 25, 50, 100, 200)
    n_repeats: int = 5
    test_fraction: float = 0.25
    basis_images: int = 200
    variance_kept: float = 0.99
    ridge_grid: tuple[float, ...] = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3)

    def __post_init__(self) -> None:
        if not self.counts or min(self.counts) < 0:
            raise ValueError(f"counts must be image counts ≥ 0, got {self.counts}")
        if not 0 < self.test_fraction < 1 or self.n_repeats < 1 or self.basis_images < 3:
            raise ValueError("need 0 < test_fraction < 1, n_repeats ≥ 1 and basis_images ≥ 3")
        if not self.ridge_grid or min(self.ridge_grid) <= 0:
            raise ValueError(f"ridge_grid must be shrinkage weights > 0, got {self.ridge_grid}")



def generic_shape(mean_shapes: Sequence[np.ndarray]) -> np.ndarray:
    """The generic frame's shape: the generalised Procrustes mean (B.3.1) of the data sets'
    AAM mean shapes, at their mean size (Frobenius norm about the centroid)."""
    if len(mean_shapes) < 1:
        raise ValueError("no mean shapes")
    shapes = np.stack([np.asarray(s, np.float64) for s in mean_shapes])
    _, mean, _ = generalised_procrustes(shapes) if len(shapes) > 1 else (None, centre_scale(shapes[0])[1], 0)
    size = float(np.mean([centre_scale(s)[2] for s in shapes]))
    return mean * size


@dataclass
class DatasetPixels:
    """One data set's generic-frame pixels for the pooled comparison."""

    dataset: str
    subject: str
    x: np.ndarray          # (n, m) float16 green pixels
    forces: np.ndarray     # (n, 3) N


@dataclass
class CrossProducts:
    """Inner products of every image with the basis images, and the basis's own (float64).

    ``basis_rows[d]`` are the rows of data set ``d`` in the basis (each centred on its data set's
    mean image); ``xb[d]`` ``(n_d, nb)`` its images' products with every basis row, ``mean_b[d]``
    ``(nb,)`` its mean image's; ``bb`` ``(nb, nb)``; ``owner`` ``(nb,)`` the data set of each row.
    """

    xb: list[np.ndarray]
    mean_b: np.ndarray
    bb: np.ndarray
    owner: np.ndarray
    basis_rows: list[np.ndarray]


def cross_products(data: Sequence[DatasetPixels], basis_images: int, rngs: Sequence[np.random.Generator],
                   block: int = 256) -> CrossProducts:
    """The basis (up to ``basis_images`` random images per data set, centred on their data
    set's mean, drawn by that data set's ``rngs`` entry) and every image's inner products with it
    (float32 products, stored in float64; ≈ 1e-6 relative error at 20 k pixels)."""
    if len(rngs) != len(data):
        raise ValueError(f"{len(rngs)} generators for {len(data)} data sets")
    means = [d.x.mean(axis=0, dtype=np.float64) for d in data]
    rows = [np.sort(rng.choice(len(d.x), min(basis_images, len(d.x)), replace=False)) for d, rng in zip(data, rngs)]
    basis = np.concatenate([(d.x[r].astype(np.float64) - mu).astype(np.float32)
                            for d, r, mu in zip(data, rows, means)])
    owner = np.concatenate([np.full(len(r), i) for i, r in enumerate(rows)])
    xb = []
    for d in data:
        out = np.empty((len(d.x), len(basis)))
        for s in range(0, len(d.x), block):
            out[s:s + block] = d.x[s:s + block].astype(np.float32) @ basis.T
        xb.append(out)
    mean_b = np.stack([mu @ basis.T.astype(np.float64) for mu in means])
    bb = basis.astype(np.float64) @ basis.T.astype(np.float64)
    return CrossProducts(xb, mean_b, bb, owner, rows)


@dataclass(frozen=True)
class PooledBasis:
    """EigenNails and head from the basis rows ``rows`` (other subjects' images, each centred on
    its data set's mean image): eigenvectors ``u`` ``(nb_o, k)`` and eigenvalues ``lam`` ``(k,)``
    of their Gram matrix centred on their mean, and the head ``coef`` ``(k, 3)``."""

    rows: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    coef: np.ndarray

    def scores(self, products: np.ndarray) -> np.ndarray:
        """Nail-Space coordinates ``(n, k)`` of images ``z`` centred on their data set's mean,
        from their products ``B z`` with the basis rows ``(n, nb_o)``: the projections of ``z``
        on the EigenNails ``B_cᵀ U Λ^{-1/2}``. As ``Uᵀ1 = 0`` (the eigenvectors of a centred Gram
        matrix), ``Uᵀ B_c z = Uᵀ B z``: the basis rows' own mean drops out, and a data set's
        images centred on its own mean keep zero-mean scores."""
        return (products @ self.u) / np.sqrt(self.lam)


def pooled_basis(cp: CrossProducts, others: np.ndarray, forces_centred_all: Sequence[np.ndarray],
                 variance_kept: float) -> PooledBasis:
    """The basis of the basis rows of the data sets ``others`` (indices into the data sets), and
    the head fitted on all their images: ``forces_centred_all[d]`` ``(n_d, 3)`` are data set
    ``d``'s forces minus its mean force, its images centred on its mean image likewise."""
    rows = np.flatnonzero(np.isin(cp.owner, others))
    g = cp.bb[np.ix_(rows, rows)]
    r = g.mean(axis=1)
    gc = g - r[:, None] - r[None, :] + r.mean()
    ev, u = np.linalg.eigh(gc)
    ev, u = ev[::-1], u[:, ::-1]
    k = min(n_components_for(np.clip(ev, 0, None), variance_kept), len(rows) - 1)
    ok = usable_components(ev, len(rows), k)
    u, lam = u[:, :k][:, ok], np.clip(ev[:k], 0, None)[ok]
    basis = PooledBasis(rows, u, lam, np.zeros((len(lam), 3)))
    # the head (eq. 4.4) on every image of those data sets, each centred on its data set's means
    w = np.concatenate([basis.scores(cp.xb[d][:, rows] - cp.mean_b[d, rows]) for d in others])
    f = np.concatenate([forces_centred_all[d] for d in others])
    coef = np.linalg.lstsq(w, f, rcond=None)[0]
    return PooledBasis(rows, u, lam, coef)


def shrunk_head(w: np.ndarray, f: np.ndarray, prior: np.ndarray, grid: Sequence[float],
                scale: float) -> tuple[np.ndarray, float]:
    """The head fitted on centred scores ``w`` ``(n, k)`` and forces ``f`` ``(n, 3)``, shrunk toward
    ``prior`` ``(k, 3)``: ``prior + (WᵀW + αI)⁻¹ Wᵀ (F − W prior)``, with α from ``grid`` × ``scale``
    by exact leave-one-out in its hat-matrix form (``e_i / (1 − h_ii)``, with ``h_ii`` including
    the ``1/n`` of the training mean that centres ``w`` and ``f``). Returns the head and α (NaN
    when nothing is fitted: fewer than two images)."""
    y = f - w @ prior
    if len(w) < 2 or not np.any(y):
        return prior, float("nan")
    uu, s, vt = np.linalg.svd(w, full_matrices=False)
    uty = uu.T @ y
    best = (np.inf, None, None)
    for a in grid:
        alpha = a * scale
        err = float(np.mean(ridge_loo_residuals(uu, s, y, alpha) ** 2))
        if err < best[0]:
            best = (err, alpha, vt.T @ ((s / (s ** 2 + alpha))[:, None] * uty))
    return prior + best[2], float(best[1])


def ridge_loo_residuals(uu: np.ndarray, s: np.ndarray, y: np.ndarray, alpha: float) -> np.ndarray:
    """Leave-one-out residuals ``(n, 3)`` of ridge regression of centred ``y`` on centred scores
    with SVD ``U S Vᵀ`` (``uu``, ``s``), the training mean refitted with each image left out:
    ``e_i / (1 − h_ii)`` with the hat matrix ``1/n + U diag(s²/(s²+α)) Uᵀ``."""
    filt = s ** 2 / (s ** 2 + alpha)
    fit = uu @ (filt[:, None] * (uu.T @ y))
    h = 1.0 / len(uu) + np.einsum("ij,j,ij->i", uu, filt, uu)
    return (y - fit) / np.maximum(1.0 - h, 1e-12)[:, None]


def compare_pooled(data: Sequence[DatasetPixels], settings: PooledSettings, study_seed: int,
                   progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Leave one subject out over ``data`` (the data sets of one finger and LED): for each data
    set, the pooled model of the other subjects' data sets adapted with ``n`` of its images,
    beside per-subject EigenNail on the same images, on the same test images.

    Returns one row per data set, repeat, count and model: ``dataset, subject, repeat, n_images,
    whole_pool, model, rms_fx_N, rms_fy_N, rms_fz_N, rms_overall_N`` (and ``alpha``, the head's
    shrinkage, for the pooled model). Each data set's basis images, splits and draws come from
    the study seed and its name.
    """
    subjects = np.array([d.subject for d in data])
    if len(set(subjects)) < 2:
        raise ValueError(f"pooled models need data sets of at least two subjects, got {sorted(set(subjects))}")
    # each data set's basis images its own draw: the same whichever others are pooled with it
    cp = cross_products(data, settings.basis_images, [derive_rng(study_seed, d.dataset, "pooled_basis") for d in data])
    fbar = np.stack([d.forces.mean(axis=0) for d in data])
    f_centred = [d.forces - fb for d, fb in zip(data, fbar)]
    rows = []
    for t, target in enumerate(data):
        others = np.flatnonzero(subjects != target.subject)
        basis = pooled_basis(cp, others, f_centred, settings.variance_kept)
        products = cp.xb[t][:, basis.rows]                          # the target's images · basis rows
        pooled_mean = cp.mean_b[np.ix_(others, basis.rows)].mean(axis=0)
        scale = float(np.mean(basis.lam))
        gram = EigenNail(variance_kept=settings.variance_kept).prepare(target.x)
        n = len(target.x)
        for r in range(settings.n_repeats):
            rng = derive_rng(study_seed, target.dataset, "pooled", str(r))
            test, pool = split_test_pool(n, settings.test_fraction, rng)
            order = rng.permutation(pool)
            f = target.forces
            counts = sorted({min(c, pool.size) for c in settings.counts} | {int(pool.size)})
            for c in counts:
                train = order[:c]
                if c == 0:
                    w = basis.scores(products[test] - pooled_mean)
                    pred = fbar[others].mean(axis=0) + w @ basis.coef
                    alpha = float("nan")
                else:
                    centre = products[train].mean(axis=0)
                    head, alpha = shrunk_head(basis.scores(products[train] - centre),
                                              f[train] - f[train].mean(axis=0), basis.coef,
                                              settings.ridge_grid, scale)
                    pred = f[train].mean(axis=0) + basis.scores(products[test] - centre) @ head
                base = {"dataset": target.dataset, "subject": target.subject, "repeat": r, "n_images": c,
                        "whole_pool": c == pool.size}
                rows.append({**base, "model": POOLED, **rms_row(pred, f[test]), "alpha": alpha})
                if c >= 3:
                    own = EigenNail(variance_kept=settings.variance_kept).fit_predict(gram, train, test, f[train])
                    rows.append({**base, "model": PER_SUBJECT, **rms_row(own, f[test]), "alpha": float("nan")})
        if progress is not None:
            progress(1)
    return pd.DataFrame(rows)


def paired_difference(table: pd.DataFrame, counts: Sequence[int]) -> pd.DataFrame:
    """At each of ``counts`` (``-1``: the whole pool), pooled minus per-subject test RMS, per
    subject (mean over its data sets and repeats), with the paired t-test and (from six subjects
    on) Wilcoxon's signed-rank test across subjects. Counts without both models (0: per-subject
    EigenNail needs three images) are left out."""
    from scipy import stats

    out = []
    for c in counts:
        sel = table[table["whole_pool"]] if c == -1 else table[table["n_images"] == c]
        wide = sel.pivot_table(index="subject", columns="model", values="rms_overall_N", aggfunc="mean")
        if POOLED not in wide or PER_SUBJECT not in wide:
            continue
        d = (wide[POOLED] - wide[PER_SUBJECT]).dropna()
        row = {"n_images": int(c), "n_subjects": int(d.size), "pooled_N": float(wide.loc[d.index, POOLED].mean()),
               "per_subject_N": float(wide.loc[d.index, PER_SUBJECT].mean()),
               "pooled_minus_per_subject_N": float(d.mean())}
        if d.size >= 2 and d.std() > 0:
            t = stats.ttest_rel(wide.loc[d.index, POOLED], wide.loc[d.index, PER_SUBJECT])
            half = float(stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size))
            row.update(ci_low_N=float(d.mean()) - half, ci_high_N=float(d.mean()) + half, t=float(t.statistic),
                       p_t=float(t.pvalue), p_wilcoxon=float(stats.wilcoxon(d).pvalue) if d.size >= 6 else float("nan"))
        out.append(row)
    return pd.DataFrame(out)


PREANNOTATION_TOLERANCES_PX = (1.0, 2.0, 3.0)
"""RMS distance from the person's own contours [px] within which a pre-annotation is counted as
one the annotator would only check."""


def preannotation_summary(table: pd.DataFrame, tolerances: Sequence[float] = PREANNOTATION_TOLERANCES_PX
                          ) -> pd.DataFrame:
    """Per data set (``table``: one row per training image with ``dataset``, ``subject``,
    ``landmark_rms_px``, ``contour_rms_px`` and ``clicks``), the generic AAM's pre-annotation error (median and 90th
    percentile of both) and, per tolerance on the contour error (the outline an annotator
    checks), the share of training images within it and the clicks they would have saved."""
    rows = []
    for ds, d in table.groupby("dataset", sort=False):
        e = d["contour_rms_px"].to_numpy(float)
        lm = d["landmark_rms_px"].to_numpy(float)
        row = {"dataset": ds, "subject": d["subject"].iloc[0], "n_images": int(len(d)),
               "clicks": int(d["clicks"].sum()), "contour_rms_median_px": float(np.median(e)),
               "contour_rms_p90_px": float(np.percentile(e, 90)),
               "landmark_rms_median_px": float(np.median(lm)), "landmark_rms_p90_px": float(np.percentile(lm, 90))}
        for tol in tolerances:
            ok = e <= tol
            row[f"within_{tol:g}px"] = float(ok.mean())
            row[f"clicks_saved_{tol:g}px"] = int(d.loc[ok, "clicks"].sum())
        rows.append(row)
    return pd.DataFrame(rows)
