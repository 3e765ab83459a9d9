"""Which physics limits force prediction: EigenNail's validation error on sessions simulated
with one nuisance effect scaled, all else nominal (workflow target ``sensitivity``).

Each point (effect, magnitude, data set) simulates the session afresh with
:func:`fingernail.acquisition.sim.effects.apply_effect`, registers every image with the
ground-truth oracle (the true contours resampled to the 75 standard landmarks), so that
registration error does not mix in, samples the RGB textures in the frame of an AAM built
from 12 evenly spread images, and validates EigenNail over the data set's 100 random splits
— the study's own functions (``register_oracle``, ``extract_textures``, ``validate_model``, one model of rule ``validate_models``).
An effect's *contribution* is the RMS error it adds at its nominal size, ``rms(1) − rms(0)``.
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import replace
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fingernail.io import SessionId, read_images, read_session

log = logging.getLogger(__name__)

FRAME_IMAGES = 12   # images whose true landmarks build the texture frame (mean shape, triangulation)


def oracle_textures(session_dir: Path, truth_dir: Path, work: Path) -> tuple[Path, pd.DataFrame]:
    """A simulated session's images registered by the ground-truth oracle and sampled in the frame
    of an AAM built from :data:`FRAME_IMAGES` evenly spread images (the study's own functions).

    Writes ``log``, ``forces``, ``oracle`` (Parquet), ``frame_aam.npz`` and ``textures.npz`` into
    ``work``; returns the textures' path and the oracle registration's table.
    """
    from fingernail.aam import build_aam
    from fingernail.landmarks.table import landmark_points
    from fingernail.workflow.ingest import decode_forces, ingest_logs
    from fingernail.workflow.register import extract_textures, frame_size_of, register_oracle

    session = read_session(session_dir)
    paths = {k: str(work / f"{k}.parquet") for k in ("log", "forces", "oracle")}
    ingest_logs(str(session_dir), paths["log"])
    decode_forces(str(session_dir), paths["log"], paths["forces"], workers=1)
    reg = register_oracle(paths["forces"], str(truth_dir), paths["oracle"], frame_size=frame_size_of(session))
    kept = reg[~reg["set_aside"]]
    pick = np.unique(np.linspace(0, len(kept) - 1, min(FRAME_IMAGES, len(kept))).round().astype(int))
    numbers = kept["image"].astype(int).to_numpy()[pick].tolist()
    points = landmark_points(kept.iloc[pick], "landmarks")
    frame = build_aam(read_images(session, numbers), points, channel="rgb", n_finger=int(kept["n_finger"].iloc[0]))
    frame.save(str(work / "frame_aam.npz"))
    extract_textures(str(session_dir), paths["oracle"], str(work / "frame_aam.npz"), paths["forces"],
                     str(work / "textures.npz"), registration="oracle")
    return work / "textures.npz", reg


def run_point(effect: str, magnitude: float, sid: SessionId, study_seed: int, simulation: Mapping[str, Any],
              workdir: str | Path | None = None, n_splits: int = 100) -> dict[str, Any]:
    """EigenNail's validation figures on data set ``sid`` simulated with ``effect`` at
    ``magnitude`` × nominal (the configuration's ``simulation`` mapping otherwise).

    ``workdir`` keeps the simulated session and the intermediate files (a temporary directory,
    removed afterwards, if None).
    """
    from fingernail.acquisition.adaptive import DesignParams
    from fingernail.acquisition.sim.effects import apply_effect
    from fingernail.acquisition.sim.session import run_session
    from fingernail.workflow.evaluate import validate_model
    from fingernail.workflow.simulate import session_config

    with tempfile.TemporaryDirectory(prefix="sensitivity_") as tmp:
        work = Path(workdir) if workdir is not None else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        # the full grid, whatever the study's design: the effects are compared on the same sessions
        cfg = apply_effect(replace(session_config(sid.subject, sid.finger, sid.led, study_seed, simulation),
                                   design=DesignParams()), effect, magnitude)
        run_session(cfg, work / "raw", work / "truth", overwrite=True)
        textures, reg = oracle_textures(work / "raw" / sid.subject / sid.dataset,
                                        work / "truth" / sid.subject / sid.dataset, work)
        kept = reg[~reg["set_aside"]]
        summary = validate_model("eigennail", "oracle", str(textures), str(work / "validation.parquet"),
                                 str(work / "eigennail.npz"), study_seed, str(sid), n_splits=n_splits,
                                 progress=False)
    row = {"effect": effect, "magnitude": float(magnitude), "dataset": str(sid), "n_images": int(len(kept)),
           "n_set_aside": int(reg["set_aside"].sum())}
    row.update({k: summary[k] for k in ("rms_fx_N", "rms_fy_N", "rms_fz_N", "rms_overall_N", "rms_mag_N")})
    log.info("%s × %g on %s: EigenNail RMS %.4f N (%d images)", effect, magnitude, sid, row["rms_overall_N"],
             row["n_images"])
    return row


def run_effect(effect: str, magnitude: float, datasets: Sequence[SessionId], study_seed: int,
               simulation: Mapping[str, Any], n_splits: int = 100) -> pd.DataFrame:
    """:func:`run_point` for every data set: one row each."""
    return pd.DataFrame([run_point(effect, magnitude, sid, study_seed, simulation, n_splits=n_splits)
                         for sid in datasets])


def rank_effects(points: pd.DataFrame) -> pd.DataFrame:
    """Per effect: the mean RMS over data sets at each magnitude, and its contribution
    ``rms(1) − rms(0)`` (the error the nominal effect adds), ranked largest first.

    Needs magnitudes 0 and 1 of every effect.
    """
    mean = points.groupby(["effect", "magnitude"])["rms_overall_N"].mean().unstack("magnitude")
    missing = [m for m in (0.0, 1.0) if m not in mean.columns]
    if missing:
        raise ValueError(f"the ranking needs magnitudes 0 and 1 of every effect; missing {missing}")
    table = mean.rename(columns=lambda m: f"rms_at_{m:g}_N")
    table["contribution_N"] = mean[1.0] - mean[0.0]
    table["share_of_nominal"] = table["contribution_N"] / mean[1.0]
    table = table.sort_values("contribution_N", ascending=False).reset_index()
    table.insert(0, "rank", np.arange(1, len(table) + 1))
    return table


def draw_sensitivity(points: pd.DataFrame, out_png: str | Path) -> Path:
    """EigenNail RMS against each effect's magnitude, one line per effect: the mean over data
    sets (left), and the change from each data set's nominal simulation (right, the data sets'
    own level taken out, so the effects' slopes compare)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fingernail.io.atomic import write_figure

    fig, (ax, ax_d) = plt.subplots(1, 2, figsize=(11.0, 4.6))
    colours = plt.get_cmap("tab10")
    for k, (effect, g) in enumerate(points.groupby("effect")):
        c = colours(k % 10)
        mean = g.groupby("magnitude")["rms_overall_N"].mean()
        ax.plot(mean.index, mean.to_numpy(), marker="o", color=c, label=effect)
        nominal = g[g["magnitude"] == 1.0].set_index("dataset")["rms_overall_N"]
        if len(nominal):
            d = g.assign(change=g["rms_overall_N"] - g["dataset"].map(nominal)).groupby("magnitude")["change"]
            ax_d.plot(d.mean().index, 1e3 * d.mean().to_numpy(), marker="o", color=c, label=effect)
    ax.set_ylabel("EigenNail RMS error, N (oracle registration)")
    ax.set_title(f"mean over {points['dataset'].nunique()} data set(s)")
    ax_d.set_ylabel("change from the nominal simulation, mN")
    ax_d.axhline(0.0, color="0.5", lw=0.8)
    ax_d.set_title("per data set, then averaged")
    for a in (ax, ax_d):
        a.set_xlabel("effect magnitude (× nominal; 0 = off)")
        a.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.suptitle("Which physics limits force prediction")
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_figure(out, fig, dpi=120)
    plt.close(fig)
    return out
