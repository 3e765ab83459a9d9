"""Adaptive calibration sessions against the full grid, tested on a later visit.

Each strategy of :mod:`fingernail.acquisition.adaptive` records the calibration sessions of the
same people (same seeds: the same person, rig, region order and placements draw); every data
set is calibrated on its session (the standard AAM and EigenNail) and predicts the same later
full-grid sessions of the person (visits: the finger steady, or placed anew half way) through
live prediction. The visits' frames are the test images, the same for every strategy, so
strategies are compared data set by data set (paired), each visit on its own.

Rows (:func:`strategy_rows`): a data set × strategy with its calibration's images and session
minutes (``session.json``) and the visit's RMS force error over the frames live prediction
registered (``rms_overall_N_all``; the share it lost is kept beside, a strategy that loses
frames must not look better for it).
Summary (:func:`strategy_summary`): per visit and strategy the mean over subjects (a subject's
fingers averaged first) with a 95 % t interval over subjects, and the paired difference to the
baseline (t and Wilcoxon tests over subjects).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from scipy import stats

from fingernail.io import read_session
from fingernail.study.stats import mean_ci


def session_facts(session_dir: str) -> dict[str, float]:
    """A recorded calibration session's images and timeline minutes (rests included)."""
    s = read_session(session_dir)
    return {"n_images": int(s.n_images), "session_min": float(s.rig.get("simulated_s", np.nan)) / 60.0,
            "n_faults": len(s.faults)}


def strategy_rows(visits: Mapping[str, pd.DataFrame], sessions: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per strategy × data set: the visit's error beside the calibration's cost.

    Parameters
    ----------
    visits
        Strategy → its study's ``visits.parquet`` (a row per data set × visit).
    sessions
        Strategy → a table of ``subject, finger, led`` with :func:`session_facts`' columns.
    """
    rows = []
    for strategy, v in visits.items():
        facts = sessions[strategy]
        merged = v.merge(facts, on=["subject", "finger", "led"], how="left", validate="many_to_one")
        if merged["n_images"].isna().any():
            missing = merged.loc[merged["n_images"].isna(), ["subject", "finger", "led"]].to_dict("records")
            raise ValueError(f"strategy {strategy}: no calibration session facts for {missing}")
        merged["lost_share"] = 1.0 - merged["n_good"] / merged["n_frames"]
        merged.insert(0, "strategy", strategy)
        rows.append(merged[["strategy", "subject", "finger", "led", "visit", "n_images", "session_min",
                            "n_faults", "rms_overall_N_all", "lost_share", "coverage_3d_all"]])
    out = pd.concat(rows, ignore_index=True).rename(columns={"rms_overall_N_all": "rms_N",
                                                             "coverage_3d_all": "coverage_3d"})
    return out.sort_values(["strategy", "subject", "finger", "led", "visit"], ignore_index=True)


def _interval(x: np.ndarray, confidence: float) -> tuple[float, float, float]:
    """Mean and the ends of its t interval (NaN ends for fewer than two values)."""
    m, half, _, _ = mean_ci(x, confidence)
    return m, m - half, m + half


def strategy_summary(rows: pd.DataFrame, baseline: str = "full", confidence: float = 0.95) -> pd.DataFrame:
    """Per visit and strategy: mean error, images and minutes over subjects with a
    ``confidence`` t interval (a subject's data sets averaged first), and the paired difference
    to ``baseline`` over subjects (t test, Wilcoxon signed-rank) and whether the mean lies
    within the baseline's interval."""
    per_subject = rows.groupby(["visit", "strategy", "subject"], as_index=False)[
        ["rms_N", "n_images", "session_min", "lost_share"]].mean()
    if baseline not in set(per_subject["strategy"]):
        raise ValueError(f"the baseline strategy {baseline!r} has no rows")
    out = []
    for visit, by_visit in per_subject.groupby("visit", sort=True):
        base = by_visit[by_visit["strategy"] == baseline].set_index("subject")
        _, base_lo, base_hi = _interval(base["rms_N"].to_numpy(), confidence)
        order = [baseline] + sorted(set(by_visit["strategy"]) - {baseline})
        for strategy in order:
            g = by_visit[by_visit["strategy"] == strategy].set_index("subject")
            mean, lo, hi = _interval(g["rms_N"].to_numpy(), confidence)
            common = g.index.intersection(base.index)
            d = g.loc[common, "rms_N"].to_numpy() - base.loc[common, "rms_N"].to_numpy()
            d = d[np.isfinite(d)]      # the interval leaves out a missing subject: so do the tests
            dm, dlo, dhi = _interval(d, confidence)
            testable = len(d) > 1 and bool(np.any(d != 0))
            out.append({"visit": visit, "strategy": strategy, "n_subjects": len(g), "rms_N": mean, "rms_lo_N": lo,
                        "rms_hi_N": hi, "n_images": float(g["n_images"].mean()),
                        "session_min": float(g["session_min"].mean()), "lost_share": float(g["lost_share"].mean()),
                        "image_share": float(g["n_images"].mean() / base["n_images"].mean()),
                        "within_baseline_ci": bool(base_lo <= mean <= base_hi),
                        "diff_N": dm, "diff_lo_N": dlo, "diff_hi_N": dhi,
                        "p_t": float(stats.ttest_1samp(d, 0.0).pvalue) if testable else float("nan"),
                        "p_wilcoxon": float(stats.wilcoxon(d).pvalue) if testable else float("nan")})
    return pd.DataFrame(out)


def figure_adaptive(rows: pd.DataFrame, summary: pd.DataFrame, path: str) -> None:
    """Each visit's error against the calibration's images, per strategy (mean over subjects
    with its interval, the baseline's interval shaded; faint dots: each data set)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fingernail.io.atomic import write_figure

    visits = list(dict.fromkeys(summary["visit"]))
    fig, axes = plt.subplots(1, len(visits), figsize=(max(7, 5 * len(visits)), 4), squeeze=False)
    strategies = list(dict.fromkeys(summary["strategy"]))
    colours = dict(zip(strategies, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for ax, visit in zip(axes[0], visits):
        table = summary[summary["visit"] == visit]
        span = float(np.ptp(summary["n_images"])) or float(summary["n_images"].max())
        for i, (_, s) in enumerate(table.iterrows()):
            c = colours[s["strategy"]]
            g = rows[(rows["strategy"] == s["strategy"]) & (rows["visit"] == visit)]
            shift = 0.02 * span * (i - (len(table) - 1) / 2)     # strategies at equal counts side by side
            ax.scatter(g["n_images"] + shift, g["rms_N"], s=10, color=c, alpha=0.3)
            ax.errorbar(s["n_images"] + shift, s["rms_N"], yerr=[[s["rms_N"] - s["rms_lo_N"]], [s["rms_hi_N"] - s["rms_N"]]],
                        fmt="o", color=c, capsize=4, label=f"{s['strategy']} ({s['session_min']:.1f} min)")
        base = table.iloc[0]
        ax.axhspan(base["rms_lo_N"], base["rms_hi_N"], color="0.88", zorder=0)
        ax.set_title(f"visit {visit}", fontsize=10)
        ax.set_xlabel("calibration images")
        ax.grid(alpha=0.3)
        ax.legend(title="calibration design (session)", fontsize=8)
    for ax in axes[0]:
        ax.set_ylabel("RMS force error on the later visit [N]")
    fig.suptitle("Adaptive calibration sessions: the same people's later sessions predicted "
                 f"(grey: {summary.iloc[0]['strategy']}'s 95 % interval over subjects)", fontsize=10)
    write_figure(path, fig, dpi=120)
