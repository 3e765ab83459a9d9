"""Study figures (matplotlib, Agg backend, written atomically)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fingernail.io.atomic import write_figure  # noqa: E402
from fingernail.study.summary import DIRECTION_LABELS, force_rms_ci  # noqa: E402


def _panel(ax: plt.Axes, stats: pd.DataFrame, by: list[str], title: str) -> None:
    directions = list(DIRECTION_LABELS)
    groups = stats[by].drop_duplicates().itertuples(index=False, name=None) if by else [()]
    groups = list(groups)
    width = 0.8 / max(len(groups), 1)
    x = np.arange(len(directions))
    for gi, g in enumerate(groups):
        sel = stats
        for col, val in zip(by, g):
            sel = sel[sel[col] == val]
        sel = sel.set_index("direction").reindex(directions)
        n = int(np.nanmax(sel["n_subjects"].to_numpy(dtype=float))) if len(sel) else 0
        label = (" / ".join(str(v) for v in g) if g else "all data sets") + f" (n={n} subjects)"
        ci = sel["ci_N"].to_numpy(dtype=float)
        ax.bar(x + (gi - (len(groups) - 1) / 2) * width, sel["mean_N"].to_numpy(dtype=float), width,
               yerr=np.where(np.isfinite(ci), ci, 0.0), capsize=3, label=label)
    ax.set_xticks(x, [DIRECTION_LABELS[d] for d in directions])
    ax.set_xlabel("force direction")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)


def figure_force_rms(
    summary: pd.DataFrame,
    path: str | os.PathLike[str],
    models: Sequence[tuple[str, str]] = (("eigennail", "EigenNail, AAM-registered pixels"),),
    by: Sequence[str] = ("finger", "led"),
    confidence: float = 0.95,
) -> None:
    """Fig. 3.22 style: force-prediction RMS per direction, mean ± 95 % CI across subjects.

    Parameters
    ----------
    summary
        Study table from :func:`fingernail.study.summary.summarize`.
    path
        PNG to write (atomically).
    models
        ``(name, title)`` of each model, one panel each (sharing the y axis), in this order;
        every model needs values in the summary.
    by
        Grouping columns drawn as side-by-side bars (``()`` for one bar per direction).
    confidence
        Confidence level of the error bars (t-distribution across subjects).
    """
    by = list(by)
    if not models:
        raise ValueError("no model to draw")
    for name, _ in models:
        cols = [f"{name}_rms_{d}_N" for d in DIRECTION_LABELS]
        if not all(c in summary.columns for c in cols) or not summary[cols].notna().any().any():
            raise ValueError(f"the summary has no {name}_rms_* values to draw")
    ncols = len(models)
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 4.2), sharey=True, squeeze=False)
    pct = f"{confidence:.0%}"
    for ax, (name, title) in zip(axes[0], models):
        _panel(ax, force_rms_ci(summary, name, by, confidence), by, title)
    axes[0, 0].set_ylabel(f"force prediction RMS error (N), mean ± {pct} CI")
    axes[0, 0].set_ylim(bottom=0)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    # one legend under the panels: it never hides a bar, whatever the bar heights
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    write_figure(path, fig, dpi=120, tight=False)
