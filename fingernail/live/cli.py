"""``fingernail-predict``: force from a camera, a video or a directory of frames, with a
calibrated data set's AAM and fitted force model."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from tqdm import tqdm

from fingernail.io.errors import DataError

if TYPE_CHECKING:
    from fingernail.live.tracker import LivePredictor
    from fingernail.registration.sequential import RegistrationParams

log = logging.getLogger(__name__)

DESCRIPTION = """\
Read frames from a video, a directory of images or a camera, register each one with a
calibrated data set's AAM (from the previous frame; automatic initialisation when the fit is
lost) and predict its force with the data set's fitted model. Writes one row per frame:
frame, t_s, fx_N, fy_N, fz_N, each force's 95 % interval (fx_lo_N, fx_hi_N, … and radius_N, the
3-D ball about the force), residual, quality (tracked, reinitialised, lost, out_of_frame),
reason, monitor and alarm. Frames flagged lost or out_of_frame get no force (NaN).

The monitor compares each frame's blanching pattern (the AAM's texture parameters, after what
the predicted force explains) with the earlier frames of the session at the same predicted
force, over the latest 25 such frames; monitor is empty for a frame no earlier frame matches
(the first trajectories, a force not shown before). alarm is true from the frame where the
finger is judged re-placed or moved, after which the calibration no longer holds; the first 100
frames of a session raise no alarm (the monitor's warm-up).

The intervals are conformal, calibrated on the data set's validation: by default on folds of
whole trajectories (each a new placement of the finger, as in a new session: --intervals
placements), or on its random splits (--intervals images, narrower: for frames like the
calibration's own).
"""

EPILOG = """\
example:
  fingernail-predict --model results/S01/index_white --source session.avi --out forces.parquet \\
      --overlay overlay.mp4
"""


def search_pixels_option(text: str) -> int | None:
    """``--search-pixels``: a positive number of reference pixels per level, or ``all`` (None)."""
    if text == "all":
        return None
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive number of pixels or 'all', got {text!r}")
    return n


LIVE_SEARCH_PIXELS = 6000
"""The search's lattice live by default (about this many reference pixels per level): on
S01/index_white of the default study, 188 frames/s and 0.180 N against every pixel's 83 frames/s
and 0.174 N (``scripts/bench/bench_live.py --search-pixels``)."""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fingernail-predict", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True, metavar="DATASET_DIR",
                   help="a data set's results directory (results/{subject}/{finger}_{led}) holding aam/, models/ "
                        "and registration/ (the settings the data set was registered with)")
    p.add_argument("--source", required=True, metavar="VIDEO|DIRECTORY|DEVICE_INDEX",
                   help="a video file, a directory of images (name order) or a camera index such as 0")
    p.add_argument("--variant", default="75_rgb", help="the AAM variant the model was fitted on (default 75_rgb)")
    p.add_argument("--force-model", default="eigennail",
                   help="the fitted model under models/ (default eigennail; also lsm, pls, texture_params, …)")
    p.add_argument("--intervals", choices=("placements", "images"), default="placements",
                   help="the calibration of the 95%% intervals (default placements: a finger placed anew)")
    p.add_argument("--search-pixels", type=search_pixels_option, default=LIVE_SEARCH_PIXELS, metavar="N|all",
                   help="search each frame on a lattice of about N reference pixels per level, or on all of them "
                        f"(default {LIVE_SEARCH_PIXELS}: about twice as fast as all; the other registration settings "
                        "are the data set's own)")
    p.add_argument("--out", default="forces.parquet", help="the per-frame table (Parquet; default forces.parquet)")
    p.add_argument("--overlay", metavar="VIDEO", help="also write the frames with contours and a force gauge "
                                                      "(.mp4, or .avi for lossless FFV1)")
    p.add_argument("--show", action="store_true", help="show the overlaid frames in a window (needs a GUI build "
                                                       "of OpenCV); q or Esc stops")
    p.add_argument("--fps", type=float, help="frame rate for the time stamps of a directory (default 30) or to "
                                             "override a video's")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


COLUMNS = ("frame", "t_s", "fx_N", "fy_N", "fz_N", "fx_lo_N", "fx_hi_N", "fy_lo_N", "fy_hi_N", "fz_lo_N", "fz_hi_N",
           "radius_N", "residual", "quality", "reason", "monitor", "alarm")
"""The per-frame table's columns."""


def frame_row(r) -> dict:
    """One row of the per-frame table from a :class:`~fingernail.live.tracker.FrameForce`."""
    f, h = r.force_N, r.halfwidth_N
    row = {"frame": r.index, "t_s": r.t_s}
    for k, axis in enumerate(("fx", "fy", "fz")):
        row[f"{axis}_N"] = f[k]
    for k, axis in enumerate(("fx", "fy", "fz")):
        row[f"{axis}_lo_N"], row[f"{axis}_hi_N"] = f[k] - h[k], f[k] + h[k]
    return row | {"radius_N": h[3], "residual": r.residual, "quality": r.quality, "reason": r.reason,
                  "monitor": r.monitor, "alarm": r.alarm}


def dataset_registration(dataset_dir: str | Path, variant: str,
                         fallback: RegistrationParams | None = None) -> RegistrationParams:
    """The registration settings a data set's ``variant`` was registered with.

    Parameters
    ----------
    dataset_dir
        The data set's results directory.
    variant
        The AAM variant (its table is ``registration/{variant}.parquet``).
    fallback
        The settings to use when the table is missing or does not record them (a table written
        before they were recorded); None: the defaults. Either way a warning names the table.

    Returns
    -------
    RegistrationParams
        The recorded settings, or the fallback.

    Raises
    ------
    DataError
        The table cannot be read, or records settings this version does not know.
    """
    from fingernail.registration.sequential import RegistrationParams, read_registration_settings

    path = Path(dataset_dir) / "registration" / f"{variant}.parquet"
    settings = read_registration_settings(path) if path.is_file() else None
    if settings is None:
        log.warning("%s %s: registering with %s, which may differ from the data set's (copy the data set's "
                    "registration/ beside aam/ and models/, or rerun its register_images to record them)", path,
                    "is missing" if not path.is_file() else "does not record its registration settings",
                    "the default settings" if fallback is None else "the configuration's settings")
        return fallback or RegistrationParams()
    return settings


def load_predictor(dataset_dir: str | Path, variant: str, force_model: str, intervals: str = "placements",
                   search_pixels: int | None = LIVE_SEARCH_PIXELS,
                   fallback: RegistrationParams | None = None) -> LivePredictor:
    """The live predictor of a data set's results directory.

    Parameters
    ----------
    dataset_dir
        The data set's results directory (``aam/``, ``models/``, ``registration/``).
    variant, force_model
        The AAM variant and the fitted force model under ``models/``.
    intervals
        The calibration of the intervals: ``placements`` or ``images``.
    search_pixels
        The search's lattice, about this many reference pixels per level, or None for every
        pixel: real time asks for speed where the batch registration may search every pixel.
    fallback
        The registration settings when the data set's table does not record its own
        (:func:`dataset_registration`).

    Returns
    -------
    LivePredictor
        Registering frames with the data set's settings (its jump rule and frame tolerance) but
        for the search's lattice.

    Raises
    ------
    DataError
        The AAM or the fitted model is missing, or a file cannot be read.
    """
    from dataclasses import replace

    from fingernail.aam import AAM
    from fingernail.live.tracker import LiveParams, LivePredictor
    from fingernail.models import load_fitted_model

    d = Path(dataset_dir)
    aam_path, model_path = d / "aam" / f"{variant}.npz", d / "models" / force_model / f"{variant}.npz"
    for path, what in ((aam_path, "AAM"), (model_path, "fitted model")):
        if not path.is_file():
            raise DataError(path, f"{what} file is missing (has the workflow run for this data set, "
                                  "and is this the right --variant / --force-model?)")
    registration = dataset_registration(d, variant, fallback)
    registration = replace(registration, fit=replace(registration.fit, max_pixels=search_pixels))
    model, meta = load_fitted_model(model_path)
    return LivePredictor(AAM.load(aam_path), model, meta, LiveParams(registration=registration, intervals=intervals),
                         source=str(model_path))


def run(args: argparse.Namespace) -> pd.DataFrame:
    from fingernail.io.atomic import write_parquet
    from fingernail.live.overlay import OverlayWriter, draw_overlay
    from fingernail.live.sources import frames

    predictor = load_predictor(args.model, args.variant, args.force_model, args.intervals, args.search_pixels)
    if predictor.calibration is None:
        print(f"fingernail-predict: the model file has no {args.intervals} calibration (fitted by an older "
              "version?): forces without intervals", file=sys.stderr)
    writer = OverlayWriter(args.overlay, args.fps or 30.0) if args.overlay else None
    show = _window() if args.show else None
    rows = []
    t0 = time.perf_counter()
    try:
        for t_s, rgb in tqdm(frames(args.source, args.fps), desc="predict", unit="frame", disable=args.quiet,
                             mininterval=1.0):
            r = predictor.step(rgb, t_s)
            rows.append(frame_row(r))
            if writer or show:
                over = draw_overlay(rgb, r, predictor.aam.n_finger)
                if writer:
                    writer.write(over)
                if show and not show(over):
                    break
    except KeyboardInterrupt:
        print("interrupted: writing the frames so far", file=sys.stderr)
    finally:
        if writer:
            writer.close()
    wall = time.perf_counter() - t0
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    write_parquet(args.out, table)
    counts = table["quality"].value_counts()
    print(f"{len(table)} frames in {wall:.1f} s ({len(table) / max(wall, 1e-9):.1f} frames/s): "
          + ", ".join(f"{k} {int(counts.get(k, 0))}" for k in ("tracked", "reinitialised", "lost", "out_of_frame"))
          + f" -> {args.out}")
    if predictor.monitor is not None and predictor.monitor.alarmed:
        m = predictor.monitor
        print(f"warning: the re-placement monitor flags a change of the finger's placement near frame "
              f"{m.change_frame} (alarm at frame {m.alarm_frame}): check the forces from there against a "
              "reference (its false alarms vary between people: docs/analysis.md)", file=sys.stderr)
    return table


def _window():
    import cv2

    try:
        cv2.namedWindow("fingernail-predict")
    except cv2.error:
        raise SystemExit("fingernail-predict: --show needs a GUI build of OpenCV (pip install opencv-python); "
                         "this one is headless — use --overlay VIDEO instead") from None

    def show(rgb: np.ndarray) -> bool:
        cv2.imshow("fingernail-predict", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        return (cv2.waitKey(1) & 0xFF) not in (ord("q"), 27)

    return show


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        run(args)
    except DataError as exc:
        print(f"fingernail-predict: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
