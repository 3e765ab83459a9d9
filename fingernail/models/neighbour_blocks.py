"""Products with a truncated force-space kernel, skipping the blocks it makes zero.

The LSM's local fits weigh image pairs by a Gaussian of their force difference, cut to zero
beyond a few kernel widths: on a default data set about half the pairs are zero. Grouping the
rows by where their forces lie (k-means in force space) and multiplying each group only by the
columns it has a non-zero weight on skips 35–40 % of a product's arithmetic. The dense product
is faster per multiply, so the groups are few (tens of rows each) and the result equals it to
float rounding (the skipped terms are exact zeros).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FORCE_GROUPS = 16
"""Groups of images by force (measured on a default data set: 16 and 24 groups skip 39 and 42 %
of the held-out product, 8 skip 32 %; fewer rows per block run the dense kernel less well)."""


def force_groups(f: np.ndarray, n_groups: int = FORCE_GROUPS) -> np.ndarray:
    """A group label per image: k-means of the forces ``f`` ``(n, 3)``, seeded (reproducible).

    At most as many groups as distinct forces. Any grouping gives the same products (it only
    decides which zeros are skipped), so k-means' warnings of an empty group are not shown.
    """
    import warnings

    from scipy.cluster.vq import kmeans2  # not at import: every job that imports the models would pay for it

    f = np.asarray(f, np.float64)
    k = int(min(n_groups, len(np.unique(f, axis=0)) if len(f) else 0))
    if k <= 1:
        return np.zeros(len(f), np.int64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, labels = kmeans2(f, k, seed=np.random.default_rng(0), minit="++")
    return labels.astype(np.int64)


@dataclass(frozen=True)
class BlockedRows:
    """A matrix ``M`` ``(r, q)`` kept as the non-zero columns of each group of its rows.

    Attributes
    ----------
    rows
        Per group, its rows of ``M`` (index arrays, or slices where they are contiguous).
    cols
        Per group, the columns where any of its rows is non-zero.
    blocks
        Per group, ``M[rows][:, cols]`` (contiguous, in ``M``'s dtype).
    shape
        ``M``'s shape.
    """

    rows: tuple
    cols: tuple[np.ndarray, ...]
    blocks: tuple[np.ndarray, ...]
    shape: tuple[int, int]

    @classmethod
    def build(cls, m: np.ndarray, row_groups: list) -> "BlockedRows":
        """Keep ``m`` by the row groups ``row_groups`` (index arrays or slices covering every row)."""
        rows, cols, blocks = [], [], []
        for r in row_groups:
            sub = m[r]
            c = np.flatnonzero((sub != 0).any(axis=0))
            rows.append(r)
            cols.append(c)
            blocks.append(np.ascontiguousarray(sub[:, c]))
        return cls(tuple(rows), tuple(cols), tuple(blocks), tuple(m.shape))

    @property
    def density(self) -> float:
        """The fraction of ``M``'s entries the blocks hold (the arithmetic a product does)."""
        return sum(b.size for b in self.blocks) / max(self.shape[0] * self.shape[1], 1)

    def matmul(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``M @ q`` for ``q`` ``(q, c)``, into ``out`` ``(r, c)`` if given."""
        if out is None:
            out = np.empty((self.shape[0], q.shape[1]), np.result_type(q, *self.blocks[:1]))
        for r, c, b in zip(self.rows, self.cols, self.blocks):
            if isinstance(r, slice):
                np.matmul(b, q[c], out=out[r])
            else:
                out[r] = b @ q[c]
        return out


def group_slices(labels: np.ndarray, width: int = 1) -> list[slice]:
    """Contiguous row slices of each run of equal ``labels`` (sorted), ``width`` rows per label."""
    edges = np.flatnonzero(np.diff(labels)) + 1
    bounds = np.concatenate([[0], edges, [labels.size]])
    return [slice(width * int(a), width * int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
