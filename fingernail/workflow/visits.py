"""Rule functions of ``rules/visits.smk``: later sessions of a calibrated data set, played
through live prediction with each force's interval and the re-placement monitor.

A *visit* is another session of a data set's person, finger and LED (the afternoon after a
morning's calibration), in the raw-data contract under ``{data}/visits/{visit}/raw/``. With
simulated data the workflow makes them (:func:`fingernail.workflow.simulate.simulate_visit`):
each configured visit names the trajectories before which the finger is placed anew (``[]``:
steady; ``[14]``: once, half way). A lab records its own there.

Each frame is registered and predicted as ``fingernail-predict`` does; its force is compared
with the one the rig encoded in pixel (1,1), so the table says per frame whether each interval
covered the measured force, and the summary gives coverage and width, before and after a known
re-placement, and the monitor's verdict.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from fingernail.io import DataError, read_images, read_session
from fingernail.io import logs as trajectory_logs
from fingernail.io.atomic import read_parquet_summary, write_parquet
from fingernail.io.forces import decode_session_forces
from fingernail.progress import progress

log = logging.getLogger("fingernail")

AXES = ("fx", "fy", "fz")


def predict_visit(session_dir: str, dataset_dir: str, out_path: str, *, variant: str = "75_rgb",
                  model: str = "eigennail", intervals: str = "placements",
                  replace_at: Sequence[int] | None = None, within: int = 50, workers: int = 1,
                  registration: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Rule predict_visit: every frame of a visit through live prediction with the data set's
    AAM and fitted ``model`` (:func:`fingernail.live.cli.load_predictor`), against the forces
    of pixel (1,1).

    Parameters
    ----------
    session_dir
        The visit's raw session directory.
    dataset_dir
        The calibrated data set's results directory (``aam/``, ``models/``, ``registration/``:
        the frames are registered with the settings the data set was registered with).
    out_path
        The per-frame table (Parquet); its summary carries the figures.
    variant, model, intervals
        What predicts and which calibration sizes the intervals.
    replace_at
        The trajectories before which the finger was placed anew, when known (a simulated
        visit); the first frame of the first one is the change the monitor should find.
    within
        Frames after the change within which an alarm counts as a detection.
    workers
        Threads decoding the force pixels.
    registration
        The configuration's ``analysis.registration``: the settings used when the data set's
        registration table does not record its own (written before they were recorded).
    """
    from fingernail.live.cli import frame_row, load_predictor
    from fingernail.registration.sequential import RegistrationParams

    session = read_session(session_dir)
    table = trajectory_logs.ingest_logs(session.log_paths())
    forces = decode_session_forces(session, table, workers=workers).table
    fallback = None if registration is None else RegistrationParams.from_config(registration)
    predictor = load_predictor(dataset_dir, variant, model, intervals, fallback=fallback)
    numbers = forces["image"].astype(int).tolist()
    t_s = forces["t_s"].to_numpy(np.float64) if "t_s" in forces else np.arange(len(numbers)) / 30.0
    rows = [frame_row(predictor.step(image, float(t_s[k])))
            for k, image in enumerate(progress(read_images(session, numbers), desc=f"predict {session.id}",
                                               unit="frame"))]
    out = pd.DataFrame(rows)
    out.insert(1, "image", numbers)
    out.insert(2, "trajectory", forces["trajectory"].to_numpy())
    measured = forces[["fx_N", "fy_N", "fz_N"]].to_numpy(np.float64)
    for j, a in enumerate(AXES):
        out[f"measured_{a}_N"] = measured[:, j]
        out[f"covered_{a}"] = (out[f"{a}_lo_N"] <= measured[:, j]) & (measured[:, j] <= out[f"{a}_hi_N"])
    err = out[[f"{a}_N" for a in AXES]].to_numpy() - measured
    out["covered_3d"] = np.linalg.norm(err, axis=1) <= out["radius_N"].to_numpy()
    summary = visit_summary(out, err, predictor, replace_at, within)
    summary |= {"session": str(session.id), "visit_dir": str(session_dir), "model": model, "intervals": intervals}
    write_parquet(out_path, out, summary=summary)
    log.info("visit %s: %s", session_dir, summary)
    return summary


def visit_summary(frames: pd.DataFrame, err: np.ndarray, predictor: Any, replace_at: Sequence[int] | None,
                  within: int) -> dict[str, Any]:
    """Coverage, width and RMS of a visit's frames with a force (before and after a known
    re-placement), and the monitor's alarm, threshold and whether it found the change."""
    good = np.isfinite(err).all(axis=1)
    n = len(frames)
    change = None
    if replace_at:
        after = np.flatnonzero(frames["trajectory"].to_numpy() >= min(replace_at))
        change = int(after[0]) if after.size else None
    out: dict[str, Any] = {"n_frames": n, "n_good": int(good.sum()), "change_frame": change}
    idx = np.arange(n)
    parts = {"all": good}
    if change is not None:
        parts |= {"before": good & (idx < change), "after": good & (idx >= change)}
    for part, sel in parts.items():
        if not sel.any():
            continue
        for a in (*AXES, "3d"):
            out[f"coverage_{a}_{part}"] = float(frames.loc[sel, f"covered_{a}"].mean())
        out[f"rms_overall_N_{part}"] = float(np.sqrt(np.mean(err[sel] ** 2)))
    for a in AXES:
        out[f"halfwidth_{a}_N"] = float(np.nanmean(frames.loc[good, f"{a}_hi_N"] - frames.loc[good, f"{a}_N"]))
    out["halfwidth_3d_N"] = float(np.nanmean(frames.loc[good, "radius_N"]))
    monitor = predictor.monitor
    out["monitor_threshold"] = float(monitor.monitor.threshold) if monitor is not None else float("nan")
    out["alarm_frame"] = monitor.alarm_frame if monitor is not None else None
    out["located_frame"] = monitor.change_frame if monitor is not None else None
    if change is not None and monitor is not None:
        a = monitor.alarm_frame
        out["detected"] = bool(a is not None and change <= a <= change + within)
        out["delay_frames"] = None if a is None else int(a - change)
    elif monitor is not None:
        out["false_alarm"] = monitor.alarm_frame is not None
    return out


def summarize_visits(paths: Sequence[str], visits: Sequence[str], out_table: str, out_csv: str,
                     out_figure: str) -> pd.DataFrame:
    """Rule summarize_visits: a row per data set × visit (its :func:`predict_visit` summary) and
    the figure of the monitor's statistic over each visit's frames and the intervals' coverage."""
    from fingernail.io.atomic import write_csv
    from fingernail.study.figures import figure_visits

    if len(paths) != len(visits):
        raise ValueError(f"{len(paths)} visit predictions for {len(visits)} visit names")
    rows, curves = [], []
    for path, visit in zip(paths, visits):
        s = read_parquet_summary(path)
        if "session" not in s:
            raise DataError(path, "is not a visit's prediction table (no summary)")
        subject, dataset = s["session"].split("/")
        finger, led = dataset.split("_")
        rows.append({"subject": subject, "finger": finger, "led": led, "visit": visit} | s)
        frames = pd.read_parquet(path, columns=["frame", "monitor"])
        curves.append((f"{s['session']} {visit}", visit, frames["monitor"].to_numpy() / s["monitor_threshold"],
                       s.get("change_frame"), s.get("alarm_frame")))
    table = pd.DataFrame(rows)
    write_parquet(out_table, table)
    write_csv(out_csv, table)
    figure_visits(table, curves, out_figure)
    log.info("visits:\n%s", table.to_string())
    return table
