"""ANOVA followed by Tukey's HSD, the test behind every conclusion of chapters 2–4.

The dissertation compares groups of data sets by a one- or two-way ANOVA and then Tukey's
honestly significant difference test, and draws the group means with 95 % confidence
intervals (figs 2.15–2.25, 3.18–3.25, 4.5–4.14). :func:`anova_tukey` does the same for one
measure of the tidy study table:

- **Cells.** The compared ``factor`` (LED, model, registration, …), optionally crossed with a
  second factor ``by`` (force direction, finger), as in "grouped by LED colour and force
  direction". Each cell's mean has a t-interval over its observations (data sets).
- **Design.** The same data set (or subject) is usually measured in every group — the
  design is repeated measures. We fit it as a randomised complete block design, the block an
  additive factor: ``value ~ C(factor) * C(by) + C(block)`` (statsmodels ``ols`` +
  ``anova_lm``, type II sums of squares). The block is the data set when every data set has
  every cell once, else the subject when every subject has every cell, else there is none
  (a between-data-sets design, e.g. the calibration grid, which is drawn per data set). This
  is the univariate repeated-measures ANOVA without a sphericity correction; statsmodels'
  ``AnovaRM`` would need exactly one observation per subject and cell, which the subject
  blocks (two data sets per subject and LED) do not have.
- **Tukey.** Tukey–Kramer on the cell means (and, with ``by``, on the factor's marginal
  means), with the fitted model's residual mean square and degrees of freedom, p from the
  studentised range. Without a block this is exactly ``pairwise_tukeyhsd`` (tested).
- **Homogeneous groups.** A compact letter display (Piepho 2004, insert-and-absorb): cells
  sharing a letter do not differ significantly.
"""

from __future__ import annotations

import string
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

ALPHA = 0.05
ALL = "all"
"""The ``by`` value of a factor level's marginal row (pooled over ``by``)."""


@dataclass(frozen=True)
class AnovaTukey:
    """The statistics of one comparison.

    Attributes
    ----------
    design
        ``blocked by data set``, ``blocked by subject``, ``between data sets``, or why no test
        was possible (``one level``, ``no residual degrees of freedom``).
    groups
        One row per cell: ``factor``, ``by`` (``"all"`` for the marginal rows), ``mean``,
        ``ci`` (95 % half-width), ``sd``, ``n``, ``letters`` (homogeneous groups among the
        rows of the same scope), ``scope`` (``cell`` or ``factor``).
    anova
        ``term`` (``factor``, ``by``, ``factor:by``, ``block``, ``residual``), ``df``,
        ``sum_sq``, ``F``, ``p``.
    tukey
        ``scope``, ``group1``, ``group2`` (cell labels ``level`` or ``level | by``),
        ``meandiff`` (group2 − group1), ``p_adj``, ``lower``, ``upper``, ``reject``.
    mse, df_resid
        The residual mean square and its degrees of freedom the Tukey test used.
    """

    design: str
    groups: pd.DataFrame
    anova: pd.DataFrame
    tukey: pd.DataFrame
    mse: float
    df_resid: float

    @property
    def tested(self) -> bool:
        return bool(len(self.anova))

    def p(self, term: str = "factor") -> float:
        """The ANOVA p-value of ``term`` (NaN when untested or absent)."""
        row = self.anova[self.anova["term"] == term]
        return float(row["p"].iloc[0]) if len(row) else float("nan")

    def F(self, term: str = "factor") -> float:
        row = self.anova[self.anova["term"] == term]
        return float(row["F"].iloc[0]) if len(row) else float("nan")

    def df(self, term: str = "factor") -> float:
        row = self.anova[self.anova["term"] == term]
        return float(row["df"].iloc[0]) if len(row) else float("nan")


def mean_ci(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> tuple[float, float, float, int]:
    """Mean, t-interval half-width, standard deviation and count of the finite values."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    if n == 1:
        return float(v[0]), float("nan"), float("nan"), 1
    from scipy import stats  # here, not at import: the workflow's Snakefile imports this module's users

    sd = float(v.std(ddof=1))
    return float(v.mean()), float(stats.t.ppf(0.5 + confidence / 2, n - 1) * sd / np.sqrt(n)), sd, n


def tukey_kramer(labels: Sequence[str], means: np.ndarray, counts: np.ndarray, mse: float, df_resid: float,
                 alpha: float = ALPHA) -> pd.DataFrame:
    """All pairwise Tukey–Kramer comparisons of group means.

    Parameters
    ----------
    labels, means, counts
        The groups, their means and their numbers of observations.
    mse, df_resid
        Residual mean square of the fitted model and its degrees of freedom.
    alpha
        Family-wise error rate.

    Returns
    -------
    DataFrame
        ``group1, group2, meandiff`` (mean2 − mean1), ``p_adj``, ``lower``, ``upper``
        (simultaneous interval of the difference), ``reject``.
    """
    k = len(labels)
    means = np.asarray(means, dtype=np.float64)
    counts = np.asarray(counts, dtype=np.float64)
    cols = ["group1", "group2", "meandiff", "p_adj", "lower", "upper", "reject"]
    if k < 2 or not (mse > 0 and df_resid > 0):
        return pd.DataFrame(columns=cols)
    i, j = (np.array(a, dtype=int) for a in zip(*combinations(range(k), 2)))
    diff = means[j] - means[i]
    se = np.sqrt(mse / 2.0 * (1.0 / counts[i] + 1.0 / counts[j]))
    q = np.abs(diff) / se
    from fingernail.study import studentized_range  # (imports SciPy's statistics: see mean_ci)

    p = studentized_range.sf(q, k, df_resid)
    q_crit = studentized_range.ppf(1 - alpha, k, df_resid)
    return pd.DataFrame({"group1": [labels[a] for a in i], "group2": [labels[b] for b in j],
                         "meandiff": diff, "p_adj": np.clip(p, 0.0, 1.0), "lower": diff - q_crit * se,
                         "upper": diff + q_crit * se, "reject": p < alpha}, columns=cols)


def compact_letters(labels: Sequence[str], means: Sequence[float], differ: set[frozenset[str]]) -> dict[str, str]:
    """Homogeneous groups as letters (Piepho 2004's insert-and-absorb).

    ``differ`` holds the pairs found significantly different. Groups that share a letter do
    not differ; letters run from the largest mean (``a``) down.
    """
    columns: list[set[str]] = [set(labels)]
    for pair in differ:
        a, b = tuple(pair)
        grown: list[set[str]] = []
        for col in columns:
            if a in col and b in col:
                grown += [col - {a}, col - {b}]
            else:
                grown.append(col)
        # absorb: a column contained in another says nothing new
        grown = [c for c in grown if c]
        columns = [c for n, c in enumerate(grown)
                   if not any((c < d) or (c == d and m < n) for m, d in enumerate(grown) if m != n)]
    rank = {lab: r for r, lab in enumerate(sorted(labels, key=lambda s: -means[list(labels).index(s)]))}
    columns.sort(key=lambda c: min(rank[x] for x in c))
    names = _letter_names(len(columns))
    return {lab: "".join(names[n] for n, col in enumerate(columns) if lab in col) for lab in labels}


def _letter_names(n: int) -> list[str]:
    letters = list(string.ascii_lowercase)
    return [letters[i] if i < 26 else letters[i // 26 - 1] + letters[i % 26] for i in range(n)]


def choose_block(data: pd.DataFrame, cells: Sequence[str], dataset: Sequence[str] = ("subject", "finger", "led"),
                 subject: str = "subject") -> tuple[str | None, str]:
    """The block of the repeated-measures design and its description.

    The data set blocks when each data set has every cell exactly once; the subject when
    every subject has every cell; else there is no block (between data sets).
    """
    cells = list(cells)
    n_cells = data.groupby(cells, observed=True).ngroups
    if all(c in data for c in dataset):
        counts = data.groupby(list(dataset) + cells, observed=True).size()
        per_set = counts.groupby(level=list(range(len(dataset)))).size()
        if len(per_set) > 1 and (counts == 1).all() and (per_set == n_cells).all():
            return "dataset", "blocked by data set (repeated measures)"
    if subject in data:
        per_subject = data.groupby([subject] + cells, observed=True).size().groupby(level=0).size()
        if len(per_subject) > 1 and (per_subject == n_cells).all():
            return subject, "blocked by subject (repeated measures)"
    return None, "between data sets"


def anova_tukey(data: pd.DataFrame, value: str, factor: str, by: str | None = None,
                block: str | None | bool = True, levels: Sequence[str] | None = None,
                by_levels: Sequence[str] | None = None, alpha: float = ALPHA,
                confidence: float = 0.95) -> AnovaTukey:
    """ANOVA and Tukey's HSD of ``value`` across the levels of ``factor`` (× ``by``).

    Parameters
    ----------
    data
        One row per observation (a data set in one cell); rows with a non-finite ``value`` are
        left out.
    value, factor, by
        Column names: the measure, the compared factor, the optional crossed factor.
    block
        ``True``: chosen by :func:`choose_block`; ``False``/``None``: no block; a column name:
        that column (for example ``"subject"``).
    levels, by_levels
        Order (and subset) of the factor's and ``by``'s levels; default: first seen.
    alpha, confidence
        Family-wise error rate of the Tukey test; level of the groups' intervals.
    """
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    d = data[np.isfinite(pd.to_numeric(data[value], errors="coerce"))].copy()
    d[value] = d[value].astype(np.float64)
    levels = [lv for lv in (levels or list(dict.fromkeys(d[factor]))) if (d[factor] == lv).any()]
    d = d[d[factor].isin(levels)]
    cells = [factor] if by is None else [factor, by]
    if by is not None:
        by_levels = [lv for lv in (by_levels or list(dict.fromkeys(d[by]))) if (d[by] == lv).any()]
        d = d[d[by].isin(by_levels)]
    if block is True:
        block_col, design = choose_block(d, cells)
        if block_col == "dataset":
            d["_block"] = d["subject"].astype(str) + "/" + d["finger"].astype(str) + "_" + d["led"].astype(str)
            block_col = "_block"
    elif block:
        block_col, design = str(block), f"blocked by {block}"
    else:
        block_col, design = None, "between data sets"

    groups = _group_table(d, value, factor, by, levels, by_levels, confidence)
    empty_anova = pd.DataFrame(columns=["term", "df", "sum_sq", "F", "p"])
    if len(levels) < 2:
        return AnovaTukey("no data" if not levels else "one level: nothing to compare", _with_letters(groups, {}), empty_anova,
                          tukey_kramer([], np.array([]), np.array([]), 0.0, 0.0), float("nan"), float("nan"))

    frame = pd.DataFrame({"y": d[value].to_numpy(), "f": d[factor].astype(str).to_numpy()})
    terms = "C(f)"
    if by is not None and len(by_levels) > 1:
        frame["g"] = d[by].astype(str).to_numpy()
        terms = "C(f) * C(g)"
    if block_col is not None:
        frame["b"] = d[block_col].astype(str).to_numpy()
        if frame["b"].nunique() > 1:
            terms += " + C(b)"
    fit = _full_rank_fit(smf, frame, terms)
    if fit is None:
        return AnovaTukey("not tested: the factors are confounded (cells missing)", _with_letters(groups, {}),
                          empty_anova, tukey_kramer([], np.array([]), np.array([]), 0.0, 0.0), float("nan"),
                          float("nan"))
    df_resid = float(fit.df_resid)
    if df_resid <= 0:
        return AnovaTukey("no residual degrees of freedom", _with_letters(groups, {}), empty_anova,
                          tukey_kramer([], np.array([]), np.array([]), 0.0, 0.0), float("nan"), df_resid)
    table = anova_lm(fit, typ=2)
    names = {"C(f)": "factor", "C(g)": "by", "C(f):C(g)": "factor:by", "C(b)": "block", "Residual": "residual"}
    anova = pd.DataFrame({"term": [names.get(t, t) for t in table.index], "df": table["df"].to_numpy(),
                          "sum_sq": table["sum_sq"].to_numpy(), "F": table["F"].to_numpy(),
                          "p": table["PR(>F)"].to_numpy()})
    mse = float(fit.mse_resid)

    parts, letters = [], {}
    for scope, sel in (("cell", groups[groups["scope"] == "cell"]), ("factor", groups[groups["scope"] == "factor"])):
        sel = sel[sel["n"] > 0]
        if len(sel) < 2:
            continue
        labels = [_label(r.factor, r.by) for r in sel.itertuples()]
        t = tukey_kramer(labels, sel["mean"].to_numpy(), sel["n"].to_numpy(), mse, df_resid, alpha)
        t.insert(0, "scope", scope)
        parts.append(t)
        differ = {frozenset((a, b)) for a, b, r in zip(t["group1"], t["group2"], t["reject"]) if r}
        letters.update({(scope, lab): v for lab, v in
                        compact_letters(labels, list(sel["mean"]), differ).items()})
    tukey = pd.concat(parts, ignore_index=True) if parts else tukey_kramer([], np.array([]), np.array([]), 0, 0)
    return AnovaTukey(design, _with_letters(groups, letters), anova, tukey, mse, df_resid)


def _full_rank_fit(smf, frame: pd.DataFrame, terms: str):
    """The OLS fit of ``terms``, without the interaction when some cells are empty (its
    columns would be aliased); ``None`` when even the main effects are confounded."""
    for t in (terms, terms.replace("C(f) * C(g)", "C(f) + C(g)")):
        model = smf.ols(f"y ~ {t}", data=frame)
        if np.linalg.matrix_rank(model.exog) == model.exog.shape[1]:
            return model.fit()
    return None


def _label(level: object, by: object) -> str:
    return str(level) if by in (None, ALL) or (isinstance(by, float) and np.isnan(by)) else f"{level} | {by}"


def _group_table(d: pd.DataFrame, value: str, factor: str, by: str | None, levels: Sequence[str],
                 by_levels: Sequence[str] | None, confidence: float) -> pd.DataFrame:
    rows = []
    for lv in levels:
        at = d[d[factor] == lv]
        for b in (by_levels or [None]):
            sel = at if b is None else at[at[by] == b]
            m, h, sd, n = mean_ci(sel[value].to_numpy(), confidence)
            rows.append({"factor": lv, "by": ALL if b is None else b, "mean": m, "ci": h, "sd": sd, "n": n,
                         "scope": "cell"})
        if by is not None:
            m, h, sd, n = mean_ci(at[value].to_numpy(), confidence)
            rows.append({"factor": lv, "by": ALL, "mean": m, "ci": h, "sd": sd, "n": n, "scope": "factor"})
    return pd.DataFrame(rows, columns=["factor", "by", "mean", "ci", "sd", "n", "scope"])


def _with_letters(groups: pd.DataFrame, letters: dict[tuple[str, str], str]) -> pd.DataFrame:
    g = groups.copy()
    g["letters"] = [letters.get((r.scope, _label(r.factor, r.by)), "") for r in g.itertuples()]
    return g
