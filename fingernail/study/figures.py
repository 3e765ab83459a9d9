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
from fingernail.study.summary import DIRECTION_LABELS, force_rms_ci, mean_ci, model_rms_ci  # noqa: E402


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
    ncols = min(len(models), 4)
    nrows = -(-len(models) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.9 * nrows + 0.6), sharey=True, squeeze=False)
    pct = f"{confidence:.0%}"
    for ax, (name, title) in zip(axes.ravel(), models):
        _panel(ax, force_rms_ci(summary, name, by, confidence), by, title)
    for ax in axes.ravel()[len(models):]:
        ax.set_visible(False)
    for r in range(nrows):
        axes[r, 0].set_ylabel(f"RMS error (N), mean ± {pct} CI")
    axes[0, 0].set_ylim(bottom=0)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    # one legend under the panels: it never hides a bar, whatever the bar heights
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.09 / nrows, 1, 1))
    write_figure(path, fig, dpi=120, tight=False)


def figure_models(models: pd.DataFrame, path: str | os.PathLike[str], labels: dict[str, str] | None = None,
                  confidence: float = 0.95) -> None:
    """Fig. 4.14 style: force-prediction RMS per direction for every model, mean ± CI across subjects.

    ``models`` is the long table (:func:`fingernail.study.summary.models_table`).
    """
    stats = model_rms_ci(models, (), confidence)
    if stats.empty:
        raise ValueError("no model validation to draw")
    names = list(dict.fromkeys(stats["model"]))
    directions = list(DIRECTION_LABELS)
    x = np.arange(len(directions))
    width = 0.84 / len(names)
    fig, ax = plt.subplots(figsize=(max(7.0, 1.1 * len(names) + 4), 4.4))
    for i, m in enumerate(names):
        sel = stats[stats["model"] == m].set_index("direction").reindex(directions)
        ci = sel["ci_N"].to_numpy(dtype=float)
        n = int(np.nanmax(sel["n_subjects"].to_numpy(dtype=float)))
        ax.bar(x + (i - (len(names) - 1) / 2) * width, sel["mean_N"].to_numpy(dtype=float), width,
               yerr=np.where(np.isfinite(ci), ci, 0.0), capsize=2,
               label=f"{(labels or {}).get(m, m)} (n={n})")
    ax.set_xticks(x, [DIRECTION_LABELS[d] for d in directions])
    ax.set_xlabel("force direction")
    ax.set_ylabel(f"force prediction RMS error (N), mean ± {confidence:.0%} CI")
    ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("Force prediction error by model (same 100 splits per data set; n = subjects)")
    ax.legend(fontsize=8, ncol=2, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


def figure_reduction(reduction: pd.DataFrame, path: str | os.PathLike[str], confidence: float = 0.95) -> None:
    """Figs 4.10–4.12 style: EigenNail RMS per direction against the fraction of images kept.

    ``reduction`` is the stacked per-data-set table (``removed_fraction``, ``n_images``,
    ``rms_*``); points are means across subjects with their CI.
    """
    if reduction.empty:
        raise ValueError("no reduction results to draw")
    df = reduction.copy()
    df["kept"] = 1.0 - df["removed_fraction"]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for d, label in DIRECTION_LABELS.items():
        col = f"rms_{d}_N"
        pts = []
        for kept, grp in df.groupby("kept"):
            per_subject = grp.groupby("subject")[col].mean().to_numpy()
            m, h, _ = mean_ci(per_subject, confidence)
            pts.append((kept, m, h, grp["n_images"].mean()))
        pts = np.array(pts)
        ax.errorbar(pts[:, 0], pts[:, 1], yerr=np.nan_to_num(pts[:, 2]), marker="o", capsize=3, label=label)
    ax.set_xlabel("fraction of the data set's images kept")
    ax.set_ylabel(f"EigenNail RMS error (N), mean ± {confidence:.0%} CI")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(title="direction", fontsize=8)
    sizes = df.groupby("kept")["n_images"].mean()
    ax.set_title("Data-set size reduction (mean images per data set: "
                 + ", ".join(f"{v:.0f}" for v in sizes.to_numpy()) + ")", fontsize=10)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


def figure_observability(obs: pd.DataFrame, path: str | os.PathLike[str]) -> None:
    """Fig. 4.13 style: O1–O4 and the condition number of every data set's calibration matrix, by size
    and (when the table names it) by calibration grid, one box per group."""
    if obs.empty:
        raise ValueError("no observability results to draw")
    keys = ["O1", "O2", "O3", "O4", "condition_number"]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.4 * len(keys), 3.8))
    df = obs.copy()
    df["kept"] = 1.0 - df["removed_fraction"]
    kept = sorted(df["kept"].unique())
    grids = sorted(df["grid"].unique()) if "grid" in df.columns else [None]
    width = 0.8 / len(grids)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, k in zip(axes, keys):
        for gi, g in enumerate(grids):
            sel = df if g is None else df[df["grid"] == g]
            data = [sel.loc[sel["kept"] == v, k].to_numpy(dtype=float) for v in kept]
            pos = np.arange(len(kept)) + (gi - (len(grids) - 1) / 2) * width
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, manage_ticks=False)
            for patch in bp["boxes"]:
                patch.set_facecolor(colours[gi % len(colours)])
                patch.set_alpha(0.6)
            if g is not None and k == keys[0]:
                ax.plot([], [], color=colours[gi % len(colours)], lw=6, alpha=0.6, label=g)
        ax.set_xticks(np.arange(len(kept)), [f"{v:.2f}" for v in kept])
        ax.set_title(k if k != "condition_number" else "condition number I", fontsize=10)
        ax.set_xlabel("fraction of images kept")
        ax.grid(axis="y", alpha=0.3)
    if grids != [None]:
        axes[0].legend(fontsize=8, title="grid")
    fig.suptitle(f"Observability of the calibration matrix ({df['matrix'].iloc[0]}, eqs 4.6–4.9; "
                 "all data sets)", fontsize=10)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


def figure_registrations(table: pd.DataFrame, path: str | os.PathLike[str], model: str = "eigennail",
                         confidence: float = 0.95) -> None:
    """Figs 3.18, 3.19 and 3.23–3.25 in one: per registration, mean ± CI across data sets of
    the kernel registration error (bars: its own; diamonds: as the dissertation computes it for
    a variant), the landmark error against truth (simulated sessions) and ``model``'s overall
    force RMS, grouped (point density, colour channel, shape, methods) with the oracle beside.
    """
    from fingernail.study.registrations import GROUPS, registration_stats

    panels = [("regerror_rms", "regerror_standard_rms", "kernel registration error\n(RMS, 0–255)"),
              ("landmark_rms_median_px", "landmark_rms_p90_px", "landmark error vs truth\n(median; ◆ p90, px)"),
              (f"{model}_rms_overall_N", None, f"{model} force RMS,\noverall (N)")]
    stats_ = registration_stats(table, [c for p in panels for c in p[:2] if c], confidence)
    names = list(dict.fromkeys(stats_["registration"]))
    labels = stats_.drop_duplicates("registration").set_index("registration").loc[names]
    colours = {g: plt.cm.tab10(i) for i, g in enumerate(GROUPS)}
    x = np.arange(len(names))
    fig, axes = plt.subplots(len(panels), 1, figsize=(max(8.0, 0.6 * len(names) + 2), 9.5), sharex=True)
    for ax, (col, marker_col, title) in zip(axes, panels):
        s = stats_[stats_["column"] == col].set_index("registration").reindex(names)
        ci = s["ci"].to_numpy(float)
        ax.bar(x, s["mean"].to_numpy(float), 0.7, yerr=np.where(np.isfinite(ci), ci, 0.0), capsize=3,
               color=[colours[g] for g in labels["group"]])
        if marker_col:
            m = stats_[stats_["column"] == marker_col].set_index("registration").reindex(names)
            mci = m["ci"].to_numpy(float)
            ax.errorbar(x + 0.2, m["mean"].to_numpy(float), yerr=np.where(np.isfinite(mci), mci, 0.0), fmt="D",
                        color="k", ms=4, capsize=2, lw=0.8,
                        label="standard contours converted to the variant (§3.6)" if col == "regerror_rms" else "p90")
            ax.legend(loc="upper left", fontsize=8)
        if not np.isfinite(s["mean"].to_numpy(float)).any():
            ax.text(0.5, 0.5, "no values (no truth for these sessions)", transform=ax.transAxes, ha="center")
        ax.set_ylabel(title)
        ax.grid(axis="y", alpha=0.3)
        edges = np.flatnonzero(labels["group"].to_numpy()[1:] != labels["group"].to_numpy()[:-1])
        for e in edges:
            ax.axvline(e + 0.5, color="0.6", lw=0.8, ls="--")
    axes[-1].set_xticks(x, labels["label"].tolist(), rotation=40, ha="right")
    n = int(stats_["n"].max()) if len(stats_) else 0
    fig.suptitle(f"Registrations compared: mean ± {confidence:.0%} CI across data sets (up to n={n})", y=0.995)
    present = [g for g in GROUPS if g in set(labels["group"])]
    fig.legend([plt.Rectangle((0, 0), 1, 1, color=colours[g]) for g in present], present, loc="upper center",
               bbox_to_anchor=(0.5, 0.965), fontsize=8, ncol=len(present), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.935))
    write_figure(path, fig, dpi=120, tight=False)


def figure_comparison(result, path: str | os.PathLike[str]) -> None:
    """One comparison (:class:`fingernail.study.comparisons.ComparisonResult`): cell means
    ± 95 % CI, the homogeneous groups (Tukey, α = 0.05) as letters over the bars, and the
    ANOVA's F and p in the title — the dissertation's figs 2.16–2.25, 3.18–3.25, 4.6–4.14."""
    from fingernail.study.comparisons import MEASURES, level_label
    from fingernail.study.stats import ALL

    c = result.comparison
    desc, unit = MEASURES.get(c.measure, (c.measure, ""))
    strata = list(result.strata.items())
    split = len(strata) > 1 or strata[0][0] is not None
    fig, axes = plt.subplots(1, len(strata), figsize=(max(4.0, 2.2 + 3.2 * len(strata)) if split else 7.5, 4.2),
                             squeeze=False)
    for ax, (stratum, r) in zip(axes[0], strata):
        cells = r.groups[r.groups["scope"] == "cell"]
        levels = list(dict.fromkeys(cells["factor"]))
        bys = [b for b in dict.fromkeys(cells["by"])]
        width = 0.8 / max(len(levels), 1)
        x = np.arange(len(bys))
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        heights = (cells["mean"] + cells["ci"].fillna(0)).to_numpy(float)
        top = float(np.nanmax(heights)) if np.isfinite(heights).any() else 1.0
        if not len(cells):
            ax.text(0.5, 0.5, f"no data ({r.design})", ha="center", va="center", transform=ax.transAxes)
        for li, lv in enumerate(levels):
            sel = cells[cells["factor"] == lv].set_index("by").reindex(bys)
            xs = x + (li - (len(levels) - 1) / 2) * width
            means = sel["mean"].to_numpy(float)
            ci = sel["ci"].to_numpy(float)
            ax.bar(xs, means, width, yerr=np.where(np.isfinite(ci), ci, 0.0), capsize=3,
                   color=colours[li % len(colours)], label=f"{level_label(c.factor, lv)}")
            for xi, m, h, letters in zip(xs, means, ci, sel["letters"].fillna("")):
                if letters and np.isfinite(m):
                    ax.text(xi, m + (h if np.isfinite(h) else 0) + 0.02 * top, letters, ha="center", va="bottom",
                            fontsize=8 if len(cells) <= 12 else 6, rotation=0 if len(letters) <= 3 else 90)
        if bys != [ALL]:
            ax.set_xticks(x, [level_label(c.by, b) for b in bys])
            ax.set_xlabel(c.by.replace("_", " "))
        else:
            ax.set_xticks([])
        ax.set_ylim(0, top * 1.18 if np.isfinite(top) and top > 0 else 1)
        stat = (f"F = {r.F('factor'):.2f}, p = {r.p('factor'):.3g}" if r.tested else r.design)
        head = f"{level_label(c.by, stratum)}: " if stratum is not None else ""
        ax.set_title(f"{head}{stat}", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].set_ylabel(f"{desc}" + (f" [{unit}]" if unit else ""), fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=max(1, min(len(labels), 6)), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.93))
    fig.suptitle(f"{c.title} ({c.source}) — mean ± 95 % CI; bars sharing a letter do not differ (Tukey HSD)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.86))
    write_figure(path, fig)


def figure_intervals(models: pd.DataFrame, path: str | os.PathLike[str], labels: dict[str, str] | None = None,
                     alpha: float = 0.05) -> None:
    """How sure each model's forces are (:mod:`fingernail.evaluation.intervals`): left, the held-out
    coverage of the 95 % intervals per model and axis (random splits, filled; placements the
    model was not fitted on, hatched) against the nominal band; right, the mean half-width of
    the intervals beside the RMS error, on held-out images and on unfitted placements.

    ``models`` is the long study table (one row per data set × model) with the interval columns.
    """
    if "images_coverage_fx" not in models:
        raise ValueError("the models table has no interval columns (validated by an older version?)")
    names = list(dict.fromkeys(models["model"]))
    axes3 = ("fx", "fy", "fz")
    mean = models.groupby("model", sort=False).mean(numeric_only=True).reindex(names)
    fig, (left, right) = plt.subplots(1, 2, figsize=(max(10.0, 1.6 * len(names) + 6), 5.4))
    x = np.arange(len(names))
    width = 0.8 / 6
    for j, a in enumerate(axes3):
        for k, (kind, hatch) in enumerate((("images", None), ("placements", "//"))):
            col = f"{kind}_coverage_{a}"
            if col in mean:
                left.bar(x + (2 * j + k - 2.5) * width, mean[col].to_numpy(float), width, color=f"C{j}",
                         hatch=hatch, edgecolor="white" if hatch is None else "black", linewidth=0.3,
                         label=f"{a.upper()[0]}{a[1:]} ({'held-out images' if kind == 'images' else 'unfitted placements'})")
    left.axhspan(1 - alpha - 0.02, 1 - alpha + 0.02, color="0.85", zorder=0)
    left.axhline(1 - alpha, color="k", linestyle="--", linewidth=0.8)
    lo = np.nanmin(mean.filter(like="_coverage_").to_numpy(float)) if len(mean) else 0.8
    left.set_ylim(min(0.8, lo - 0.02), 1.0)
    left.set_xticks(x, [(labels or {}).get(m, m) for m in names], rotation=20, ha="right", fontsize=8)
    left.set_ylabel("coverage of the 95 % intervals")
    left.set_title(f"Coverage (mean over {models[['subject', 'finger', 'led']].drop_duplicates().shape[0]} data sets)")
    left.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)
    bars = [("rms_overall_N", "RMS error, held-out images", "C7", None),
            ("images_halfwidth_mean", "half-width, held-out images", "C0", None),
            ("placements_rms_overall_N", "RMS error, unfitted placements", "C7", "//"),
            ("placements_halfwidth_mean", "half-width, unfitted placements", "C0", "//")]
    mean["images_halfwidth_mean"] = mean[[f"images_halfwidth_{a}_N" for a in axes3]].mean(axis=1)
    if "placements_halfwidth_fx_N" in mean:
        mean["placements_halfwidth_mean"] = mean[[f"placements_halfwidth_{a}_N" for a in axes3]].mean(axis=1)
    width = 0.8 / len(bars)
    for k, (col, label, color, hatch) in enumerate(bars):
        if col in mean:
            right.bar(x + (k - (len(bars) - 1) / 2) * width, mean[col].to_numpy(float), width, color=color,
                      hatch=hatch, edgecolor="black" if hatch else "white", linewidth=0.3, label=label)
    right.set_xticks(x, [(labels or {}).get(m, m) for m in names], rotation=20, ha="right", fontsize=8)
    right.set_ylabel("N (mean over data sets; half-width: mean of Fx, Fy, Fz)")
    right.set_yscale("log")
    right.set_title("Interval half-width beside the RMS error")
    right.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)
    for ax in (left, right):
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


def figure_visits(table: pd.DataFrame, curves: Sequence[tuple], path: str | os.PathLike[str],
                  alpha: float = 0.05) -> None:
    """Later sessions of the calibrated data sets (:mod:`fingernail.workflow.visits`): top, the
    re-placement monitor's statistic over each visit's frames, over its threshold (an alarm
    where a curve crosses 1; the known re-placement dotted); bottom, the share of frames whose
    95 % interval covered the measured force, per visit and axis, before and after the
    re-placement.

    ``curves``: ``(label, visit, statistic / threshold per frame, change frame, alarm frame)``.
    """
    visits = list(dict.fromkeys(table["visit"]))
    fig, axes = plt.subplots(2, len(visits), figsize=(6.0 * len(visits), 7.5), squeeze=False)
    for j, visit in enumerate(visits):
        ax = axes[0, j]
        for k, (label, v, ratio, change, alarm) in enumerate(c for c in curves if c[1] == visit):
            line, = ax.plot(np.arange(len(ratio)), ratio, linewidth=0.8, label=label.split(" ")[0], color=f"C{k % 10}")
            if change is not None and np.isfinite(change):
                ax.axvline(change, color=line.get_color(), linestyle=":", linewidth=0.8)
            if alarm is not None and np.isfinite(alarm):
                ax.plot([alarm], [ratio[int(alarm)]], "v", color=line.get_color(), markersize=6)
        ax.axhline(1.0, color="k", linewidth=1.0)
        ax.set_yscale("log")
        ax.set_xlabel("frame")
        ax.set_ylabel("monitor statistic / threshold")
        sub = table[table["visit"] == visit]
        alarms = int(sub["alarm_frame"].notna().sum())
        ax.set_title(f"visit '{visit}': {alarms} of {len(sub)} data sets alarmed (▼)")
        ax.legend(fontsize=7, ncol=2, loc="upper left")
        ax.grid(alpha=0.3)
        ax = axes[1, j]
        parts = [p for p in ("all", "before", "after") if f"coverage_fx_{p}" in sub and sub[f"coverage_fx_{p}"].notna().any()]
        x = np.arange(4)
        width = 0.8 / max(len(parts), 1)
        for k, part in enumerate(parts):
            vals = [sub[f"coverage_{a}_{part}"].mean() for a in ("fx", "fy", "fz", "3d")]
            n = int(sub[f"coverage_fx_{part}"].notna().sum())
            ax.bar(x + (k - (len(parts) - 1) / 2) * width, vals, width,
                   label=f"{part}{' the re-placement' if part != 'all' else ' frames'} ({n} data sets)")
        ax.axhline(1 - alpha, color="k", linestyle="--", linewidth=0.8)
        ax.set_xticks(x, ["Fx", "Fy", "Fz", "3-D"])
        ax.set_ylim(0, 1.02)
        ax.set_ylabel("frames whose 95 % interval covered the force")
        ax.legend(fontsize=8, loc="lower left")
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    write_figure(path, fig, dpi=110, tight=False)


def figure_calibration_efficiency(efficiency: pd.DataFrame, per_dataset: pd.DataFrame,
                                  path: str | os.PathLike[str]) -> None:
    """Which images to calibrate on: EigenNail's test error against the images (and the rig's
    recording minutes) each strategy used, mean ± 95 % CI over subjects, beside the whole pool's
    error (left); each strategy's paired difference from the whole pool (right).

    ``efficiency`` is :func:`fingernail.evaluation.calibration_design.efficiency_table`,
    ``per_dataset`` the data sets' rows it was made from (for the caption's counts).
    """
    from fingernail.evaluation.calibration_design import FULL, strategy_order

    if efficiency.empty:
        raise ValueError("no calibration strategies to draw")
    full = efficiency[efficiency["strategy"] == FULL]
    strategies = [s for s in strategy_order(list(efficiency["strategy"].unique())) if s != FULL]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11.5, 4.4))
    if len(full):
        f = full.iloc[0]
        ax.axhspan(f["ci_low_N"], f["ci_high_N"], color="0.85", zorder=0,
                   label=f"whole pool ({f['n_images_mean']:.0f} images), 95 % CI")
        ax.axhline(f["rms_overall_N"], color="0.4", lw=1, zorder=1)
    for s in strategies:
        d = efficiency[efficiency["strategy"] == s].sort_values("n_images_mean")
        x = d["n_images_mean"].to_numpy()
        ax.errorbar(x, d["rms_overall_N"], yerr=np.nan_to_num(d["rms_overall_N"] - d["ci_low_N"]), marker="o",
                    ms=4, capsize=2, label=s.replace("_", " "))
        bx.errorbar(d["budget"], d["minus_full_N"], yerr=np.nan_to_num(d["minus_full_N"] - d["minus_full_ci_low_N"]),
                    marker="o", ms=4, capsize=2, label=s.replace("_", " "))
    ax.set_xlabel("calibration images per data set")
    ax.set_ylabel("EigenNail test RMS error (N), mean ± 95 % CI")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if "session_min_mean" in efficiency and len(full) and full["n_images_mean"].iloc[0] > 0:
        per_image = float(full["session_min_mean"].iloc[0] / full["n_images_mean"].iloc[0])
        top = ax.secondary_xaxis("top", functions=(lambda n: n * per_image, lambda t: t / per_image))
        top.set_xlabel("recording minutes per data set")
    bx.axhline(0, color="0.4", lw=1)
    bx.set_xlabel("fraction of the pool used")
    bx.set_ylabel("minus the whole pool's error (N), paired")
    bx.grid(alpha=0.3)
    n_sets, n_subjects = per_dataset["dataset"].nunique(), per_dataset["subject"].nunique()
    fig.suptitle(f"Which images to calibrate on ({n_sets} data set{'s' * (n_sets != 1)}, {n_subjects} "
                 f"subject{'s' * (n_subjects != 1)}; the same test images for every strategy)", fontsize=10)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)


def figure_pooled_models(table: pd.DataFrame, path: str | os.PathLike[str]) -> None:
    """Models that start from other people: test RMS against the new subject's images for the
    pooled model and per-subject EigenNail, mean ± 95 % CI over subjects (each subject's data
    sets and repeats averaged first); the whole pool drawn at its mean count."""
    from fingernail.evaluation.pooled import PER_SUBJECT, POOLED

    if table.empty:
        raise ValueError("no pooled models to draw")
    t = table.copy()
    t["count"] = np.where(t["whole_pool"], -1, t["n_images"])
    whole_n = float(t.loc[t["whole_pool"], "n_images"].mean()) if t["whole_pool"].any() else np.nan
    fig, ax = plt.subplots(figsize=(6.8, 4.4))
    labels = {POOLED: "pooled basis and head, adapted", PER_SUBJECT: "per-subject EigenNail"}
    for model, label in labels.items():
        d = t[t["model"] == model]
        pts = []
        for c, grp in d.groupby("count"):
            m, h, _ = mean_ci(grp.groupby("subject")["rms_overall_N"].mean().to_numpy())
            pts.append((whole_n if c == -1 else max(float(c), 0.5), m, h))
        if not pts:
            continue
        pts = np.array(sorted(pts))
        # the lower bar clipped above zero on the log axis
        low = np.minimum(np.nan_to_num(pts[:, 2]), 0.9 * pts[:, 1])
        ax.errorbar(pts[:, 0], pts[:, 1], yerr=[low, np.nan_to_num(pts[:, 2])], marker="o", ms=4, capsize=2,
                    label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")      # without the subject's images the error is an order of magnitude above
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(plain)
    ax.yaxis.set_minor_formatter(plain)
    ax.set_xlabel("the new subject's calibration images (0 drawn at 0.5; the last point: all of them)")
    ax.set_ylabel("test RMS error (N), mean ± 95 % CI over subjects")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    n_sub, n_sets = t["subject"].nunique(), t["dataset"].nunique()
    ax.set_title(f"Models that start from other people ({n_sets} data sets, {n_sub} subjects, leave one "
                 "subject out)", fontsize=10)
    fig.tight_layout()
    write_figure(path, fig, dpi=120, tight=False)
