"""The maglev rig against a fixed force sensor, for the same simulated people (target ``compare_rigs``).

Each data set's session is simulated on both rigs — the same person (anatomy, pad, friction,
colour, behaviour drawn from the subject's seed), the same grid and region order — and measured:

- **images per hour** of session time (pauses, rests and fault resets included);
- **force coverage of the grid**: the fraction of the grid's targets captured while the force
  was held within the rig's own tolerance of the target (``max(settle_abs_N, settle_rel·|F|)``
  on every axis, as its capture rule asks), over the whole session and within the equal time;
- **tracking error**: the RMS of measured minus target force at the captures, per direction
  (how far each image's force is from the grid point it was taken for);
- **EigenNail's validation error at equal session time**: every image registered by the
  ground-truth oracle (so that registration does not mix in; the sensitivity target's path,
  :func:`fingernail.evaluation.sensitivity.oracle_textures`), and EigenNail validated over 100
  random splits of the images each rig captured within ``T``, the shorter of the two sessions
  (the maglev's: a person pressing to targets is slower).

:func:`paired_tests` compares the rigs across data sets (paired t-test on each measure).
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from fingernail.io import SessionId, read_session
from fingernail.io.logs import read_log_header, read_trajectory_log
from fingernail.seeds import derive_rng

log = logging.getLogger(__name__)

RIGS = ("maglev", "fixed_sensor")
MEASURES = {"images_per_hour": "images per hour", "coverage_at_T": "grid coverage at equal time",
            "tracking_rms_N": "tracking RMS at the captures [N]", "eigennail_rms_N": "EigenNail RMS at equal time [N]"}
"""The compared measures and their labels (the figure's panels, the paired tests)."""


def captures(session_dir: Path) -> pd.DataFrame:
    """Every capture of a recorded session from its logs: ``image``, ``trajectory``,
    ``session_s`` (on the session timeline: the log's ``start_s`` + its ``t_s``), measured
    ``fs_*_N`` and target ``fd_*_N``."""
    rows = []
    for path in sorted((session_dir / "logs").glob("traj_*.txt")):
        meta, _, _ = read_log_header(path)
        t = read_trajectory_log(path).to_pandas()
        c = t[t["capture"] > 0]
        rows.append(pd.DataFrame({"image": c["capture"].to_numpy(np.int64), "trajectory": int(meta["trajectory"]),
                                  "session_s": float(meta["start_s"]) + c["t_s"].to_numpy(),
                                  **{f"{k}_{a}_N": c[f"{k}_{a}_N"].to_numpy() for k in ("fs", "fd") for a in "xyz"}}))
    return pd.concat(rows, ignore_index=True).sort_values("image").reset_index(drop=True)


def held(caps: pd.DataFrame, settle_abs_N: float, settle_rel: float) -> np.ndarray:
    """Whether each capture's force was within the capture rule's tolerance of its target."""
    fs = caps[[f"fs_{a}_N" for a in "xyz"]].to_numpy()
    fd = caps[[f"fd_{a}_N" for a in "xyz"]].to_numpy()
    tol = np.maximum(settle_abs_N, settle_rel * np.abs(fd).max(axis=1))
    return (np.abs(fs - fd) <= tol[:, None] + 1e-9).all(axis=1)


def grid_coverage(caps: pd.DataFrame, is_held: np.ndarray, n_targets: int) -> float:
    """Fraction of the ``n_targets`` distinct grid targets with at least one held capture."""
    fd = np.round(caps.loc[is_held, [f"fd_{a}_N" for a in "xyz"]].to_numpy(), 3)
    return float(len(np.unique(fd, axis=0)) / n_targets) if len(fd) else 0.0


def eigennail_rms(textures: Path, keep: np.ndarray, study_seed: int, sid: str, rig: str,
                  n_splits: int) -> dict[str, float]:
    """EigenNail's repeated-split validation on the images ``keep`` (numbers) of an
    oracle-registered session, and the mean predictor's RMS on the same splits."""
    from fingernail.evaluation.validation import repeated_random_splits, validate
    from fingernail.models import get_model
    from fingernail.models.features import load_features
    from fingernail.workflow.evaluate import model_settings

    spec = get_model("eigennail")
    feats = load_features(spec, "oracle", str(textures))
    rows = np.flatnonzero(np.isin(feats.numbers, keep))
    x, f = feats.x[rows], feats.forces[rows]
    splits = repeated_random_splits(len(rows), n_splits, 0.25, derive_rng(study_seed, sid, "rig_comparison", rig))
    model = spec.make(**model_settings("eigennail", 0.99, None, feats.meta))
    result = validate(model, x, f, splits, progress=False)
    # the mean predictor on the same splits: the floor a useful model must beat
    err = np.zeros_like(f)
    for val in splits:
        err[val] += f[~val].mean(axis=0) - f[val]
    mean_err = err / np.maximum(splits.sum(axis=0), 1)[:, None]
    seen = splits.any(axis=0)
    return {"eigennail_rms_N": result.overall, "mean_predictor_rms_N": float(np.sqrt(np.mean(mean_err[seen] ** 2))),
            "n_validated": int(len(rows))}


def compare_dataset(sid: SessionId, study_seed: int, simulation: Mapping[str, Any], n_splits: int = 100,
                    workdir: str | Path | None = None) -> pd.DataFrame:
    """Both rigs on data set ``sid``: one row per rig (see the module docstring)."""
    from fingernail.acquisition.adaptive import DesignParams
    from fingernail.acquisition.session import plan_session
    from fingernail.acquisition.sim.session import run_session
    from fingernail.acquisition.trajectory import cap_targets
    from fingernail.evaluation.sensitivity import oracle_textures
    from fingernail.workflow.simulate import session_config

    with tempfile.TemporaryDirectory(prefix="rigs_") as tmp:
        root = Path(workdir) if workdir is not None else Path(tmp)
        sessions = {}
        for rig in RIGS:
            # the full grid on both rigs (coverage below counts the grid's targets), whatever the study's design
            cfg = replace(session_config(sid.subject, sid.finger, sid.led, study_seed, simulation), rig_kind=rig,
                          design=DesignParams())
            summary = run_session(cfg, root / rig / "raw", root / rig / "truth", overwrite=True)
            sessions[rig] = (cfg, summary)
        T = min(s.simulated_s for _, s in sessions.values())
        cfg0 = sessions["maglev"][0]
        plan = plan_session(study_seed, sid, cfg0.grid, cfg0.grid_density)
        targets = np.unique(np.round(np.vstack([cap_targets(t, cfg0.timing.target_margin_N,
                                                            cfg0.timing.contact_preload_N) for t in plan.targets]), 3),
                            axis=0)
        rows = []
        for rig, (cfg, summary) in sessions.items():
            raw = root / rig / "raw" / sid.subject / sid.dataset
            caps = captures(raw)
            timing = cfg.timing
            ok = held(caps, timing.settle_abs_N, timing.settle_rel)
            within = caps["session_s"].to_numpy() <= T + 1e-9
            work = root / rig / "work"
            work.mkdir(parents=True, exist_ok=True)
            textures, reg = oracle_textures(raw, root / rig / "truth" / sid.subject / sid.dataset, work)
            kept = set(reg.loc[~reg["set_aside"], "image"].astype(int))
            keep = np.array([n for n in caps.loc[within, "image"] if n in kept], np.int64)
            err = (caps.loc[within, [f"fs_{a}_N" for a in "xyz"]].to_numpy()
                   - caps.loc[within, [f"fd_{a}_N" for a in "xyz"]].to_numpy())
            row = {"dataset": str(sid), "subject": sid.subject, "rig": rig, "session_s": float(summary.simulated_s),
                   "equal_time_s": float(T), "n_images": int(len(caps)), "n_images_at_T": int(within.sum()),
                   "images_per_hour": float(3600.0 * len(caps) / summary.simulated_s),
                   "held_fraction": float(ok.mean()), "coverage": grid_coverage(caps, ok, len(targets)),
                   "coverage_at_T": grid_coverage(caps[within], ok[within], len(targets)),
                   "tracking_rms_N": float(np.sqrt(np.mean(err ** 2))),
                   **{f"tracking_rms_{a}_N": float(np.sqrt(np.mean(err[:, i] ** 2))) for i, a in enumerate("xyz")},
                   "n_faults": int(len(read_session(raw).faults))}
            row.update(eigennail_rms(textures, keep, study_seed, str(sid), rig, n_splits))
            log.info("%s on the %s: %d images in %.0f s (%.0f/h), coverage at T %.2f, tracking %.3f N, "
                     "EigenNail %.3f N on %d images", sid, rig, row["n_images"], row["session_s"],
                     row["images_per_hour"], row["coverage_at_T"], row["tracking_rms_N"], row["eigennail_rms_N"],
                     row["n_validated"])
            rows.append(row)
    return pd.DataFrame(rows)


def paired_tests(table: pd.DataFrame) -> pd.DataFrame:
    """Fixed sensor minus maglev for each measure across data sets: mean difference, its 95 %
    confidence interval and the paired t-test's p-value (one row per measure)."""
    wide = table.pivot(index="dataset", columns="rig")
    out = []
    for m, label in MEASURES.items():
        d = (wide[(m, "fixed_sensor")] - wide[(m, "maglev")]).dropna().to_numpy()
        n = len(d)
        mean = float(d.mean()) if n else float("nan")
        if n >= 2 and d.std(ddof=1) > 0:
            half = float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n))
            p = float(stats.ttest_rel(wide[(m, "fixed_sensor")].dropna(), wide[(m, "maglev")].dropna()).pvalue)
        else:
            half, p = float("nan"), float("nan")
        out.append({"measure": m, "label": label, "n_datasets": n,
                    "maglev_mean": float(wide[(m, "maglev")].mean()),
                    "fixed_sensor_mean": float(wide[(m, "fixed_sensor")].mean()),
                    "difference": mean, "ci95_low": mean - half, "ci95_high": mean + half, "p_value": p})
    return pd.DataFrame(out)


def draw_rig_comparison(table: pd.DataFrame, out_png: str | Path) -> Path:
    """One panel per measure: each data set's two rigs joined by a line, the means as bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fingernail.io.atomic import write_figure

    fig, axes = plt.subplots(1, len(MEASURES), figsize=(3.2 * len(MEASURES), 3.6))
    wide = table.pivot(index="dataset", columns="rig")
    colours = {"maglev": "#1f77b4", "fixed_sensor": "#d62728"}
    for ax, (m, label) in zip(axes, MEASURES.items()):
        means = [wide[(m, r)].mean() for r in RIGS]
        ax.bar([0, 1], means, color=[colours[r] for r in RIGS], alpha=0.35, width=0.6)
        for _, row in wide.iterrows():
            ax.plot([0, 1], [row[(m, r)] for r in RIGS], color="0.4", lw=0.8, marker="o", ms=3)
        ax.set_xticks([0, 1], ["maglev", "fixed\nsensor"])
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle("The maglev rig and a fixed force sensor, same simulated people", fontsize=10)
    fig.tight_layout()
    write_figure(out_png, fig)
    return Path(out_png)
