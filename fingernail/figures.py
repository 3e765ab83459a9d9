"""Study figures (matplotlib, Agg backend, written atomically)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fingernail.io.atomic import atomic_path  # noqa: E402
from fingernail.study import DIRECTION_LABELS, force_rms_ci  # noqa: E402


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
    by: Sequence[str] = ("finger", "led"),
    confidence: float = 0.95,
    show_baseline: bool | None = None,
) -> None:
    """Fig. 3.22 style: force-prediction RMS per direction, mean ± 95 % CI across subjects.

    Parameters
    ----------
    summary
        Study table from :func:`fingernail.study.summarize`.
    path
        PNG to write (atomically).
    by
        Grouping columns drawn as side-by-side bars (``()`` for one bar per direction).
    confidence
        Confidence level of the error bars (t-distribution across subjects).
    show_baseline
        Add a second panel for EigenNail on fixed, unregistered crops; by default when the
        summary has baseline values. Both panels share the y axis.
    """
    by = list(by)
    reg = force_rms_ci(summary, "eigennail", by, confidence)
    has_bl = all(f"baseline_rms_{d}_N" in summary.columns for d in DIRECTION_LABELS) and \
        summary[[f"baseline_rms_{d}_N" for d in DIRECTION_LABELS]].notna().any().any()
    if show_baseline is None:
        show_baseline = bool(has_bl)
    if show_baseline and not has_bl:
        raise ValueError("show_baseline=True but the summary has no baseline_rms_* values")
    ncols = 2 if show_baseline else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 4.2), sharey=True, squeeze=False)
    pct = f"{confidence:.0%}"
    _panel(axes[0, 0], reg, by, "EigenNail, AAM-registered pixels")
    if show_baseline:
        _panel(axes[0, 1], force_rms_ci(summary, "baseline", by, confidence), by,
               "EigenNail, fixed unregistered crop")
    axes[0, 0].set_ylabel(f"force prediction RMS error (N), mean ± {pct} CI")
    axes[0, 0].set_ylim(bottom=0)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    # one legend under the panels: it never hides a bar, whatever the bar heights
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
