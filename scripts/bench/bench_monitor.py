"""Second sessions of a calibrated data set: interval coverage and the re-placement monitor.

For each of ``--sessions`` visits, two new sessions of the data set's person, finger and LED are
simulated (another day: new plan, placements, drift, noise, hemodynamics;
:func:`fingernail.workflow.simulate.simulate_visit`):

- *re-placed*: the finger stays where it is placed first, until it is lifted and placed anew
  before trajectory ``--replace-at`` (14 of 27: half way);
- *steady*: the finger is never re-placed.

Each is played frame by frame through live prediction (:class:`fingernail.live.LivePredictor`:
the data set's AAM and fitted model, the model file's intervals and monitor). Reported per
session: coverage of the 95 % intervals against the forces the rig encoded in pixel (1,1)
(before and after the re-placement), mean half-widths, and the monitor's alarm; overall, the
detection rate within ``--within`` frames of the re-placement and the false-alarm rate.

    python scripts/bench/bench_monitor.py RUN_DIR --config config/config.yaml [--sessions 20] [--jobs 2]

Writes ``RUN_DIR/monitor_bench/sessions_{subject}_{finger}_{led}.csv`` (a row per session) and
prints a summary; the simulated sessions go to ``RUN_DIR/monitor_bench/visits/`` and are reused
when present.
"""

from __future__ import annotations

from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import argparse  # noqa: E402
import sys  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402


def _config(paths: list[Path]) -> dict:
    cfg: dict = {}
    for p in paths:
        for k, v in (yaml.safe_load(p.read_text()) or {}).items():
            cfg[k] = (cfg.get(k) or {}) | v if isinstance(v, dict) else v
    return cfg


def one_session(run_dir: Path, dataset: str, cfg: dict, visit: str, replace_at: tuple[int, ...],
                model: str, intervals: str) -> dict:
    """Simulate (or reuse) one visit and play it as the workflow's rule predict_visit does
    (:func:`fingernail.workflow.visits.predict_visit`); its summary, with the other
    calibration's coverage and half-width on the same frames beside it."""
    from fingernail.evaluation.intervals import IntervalCalibration
    from fingernail.io import read_session
    from fingernail.models import load_fitted_model
    from fingernail.workflow.simulate import simulate_visit
    from fingernail.workflow.visits import predict_visit

    subject, fl = dataset.split("/")
    finger, led = fl.split("_")
    root = run_dir / "monitor_bench" / "visits" / dataset.replace("/", "_") / visit.replace(" ", "_")
    raw = root / "raw" / subject / fl
    if not (raw / "session.json").exists():
        first = read_session(run_dir / "data" / "raw" / dataset)
        simulate_visit(subject, finger, led, int(cfg["study"]["seed"]), cfg.get("simulation", {}), visit,
                       root / "raw", root / "truth", grid=first.grid, replace_at=replace_at, overwrite=True)
    results = run_dir / "results" / dataset
    out = root / f"{model}_{intervals}.parquet"
    row = {"visit": visit, "re_placed": bool(replace_at)} | predict_visit(
        str(raw), str(results), str(out), model=model, intervals=intervals, replace_at=replace_at or None)
    frames = pd.read_parquet(out)
    other = "images" if intervals == "placements" else "placements"
    cal = IntervalCalibration.from_meta(load_fitted_model(results / "models" / model / "75_rgb.npz")[1], other)
    good = frames["fx_N"].notna().to_numpy()
    if cal is not None and good.any():
        pred = frames.loc[good, ["fx_N", "fy_N", "fz_N"]].to_numpy()
        err = np.abs(pred - frames.loc[good, ["measured_fx_N", "measured_fy_N", "measured_fz_N"]].to_numpy())
        h = cal.halfwidths(pred, frames.loc[good, "residual"].to_numpy())
        row[f"{other}_coverage_all"] = float(np.mean(err <= h[:, :3]))
        row[f"{other}_halfwidth_N"] = float(np.mean(h[:, :3]))
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Interval coverage and the re-placement monitor on simulated "
                                            "second sessions of a calibrated data set.")
    p.add_argument("run_dir", type=Path, help="a finished study's directory (data/raw and results/)")
    p.add_argument("--config", type=Path, nargs="+", required=True,
                   help="the run's configuration file(s), in the order Snakemake read them")
    p.add_argument("--dataset", default="S01/index_white", help="subject/finger_led (default S01/index_white)")
    p.add_argument("--model", default="eigennail", help="the fitted model (default eigennail)")
    p.add_argument("--intervals", default="placements", choices=("placements", "images"))
    p.add_argument("--sessions", type=int, default=20, help="visits, each simulated re-placed and steady (20)")
    p.add_argument("--first-visit", type=int, default=1,
                   help="number of the first visit (1); skip visits a setting was chosen on")
    p.add_argument("--replace-at", type=int, default=14, help="the trajectory before which the finger is "
                                                               "placed anew (default 14 of 27)")
    p.add_argument("--within", type=int, default=50, help="frames after the re-placement an alarm counts (50)")
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args(argv)
    cfg = _config(args.config)
    tasks = []
    for k in range(args.first_visit, args.first_visit + args.sessions):
        tasks.append((f"monitor visit {k} re-placed", (args.replace_at,)))
        tasks.append((f"monitor visit {k} steady", ()))
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(one_session, *zip(*[(args.run_dir, args.dataset, cfg, v, r, args.model,
                                                   args.intervals) for v, r in tasks])))
    table = pd.DataFrame(rows)
    out = args.run_dir / "monitor_bench"
    out.mkdir(parents=True, exist_ok=True)
    table.insert(0, "dataset", args.dataset)
    table.to_csv(out / f"sessions_{args.dataset.replace('/', '_')}.csv", index=False)
    moved, steady = table[table["re_placed"]], table[~table["re_placed"]]
    delay = moved["alarm_frame"] - moved["change_frame"]
    detected = (delay >= 0) & (delay <= args.within)
    early = moved["alarm_frame"].notna() & (delay < 0)
    print(table.filter(regex="^visit$|_frame$|^coverage_.*_all|rms_overall_N_all").to_string())
    print(f"re-placed sessions: {int(detected.sum())} of {len(moved)} detected within {args.within} frames "
          f"(median delay {np.nanmedian(delay[detected]) if detected.any() else float('nan'):.0f} frames; "
          f"{int(early.sum())} alarm(s) before the re-placement)")
    print(f"steady sessions: {int(steady['alarm_frame'].notna().sum())} of {len(steady)} false alarm(s)")
    costly = moved["rms_overall_N_after"] > 1.25 * moved["rms_overall_N_before"]
    print(f"re-placements that raised the force RMS by more than 25 %: {int((detected & costly).sum())} of "
          f"{int(costly.sum())} detected; of the others {int((detected & ~costly).sum())} of {int((~costly).sum())}")
    for part in ("before", "after"):
        cols = [f"coverage_{c}_{part}" for c in ("fx", "fy", "fz", "3d")]
        print(f"coverage {part} the re-placement (re-placed sessions): "
              + ", ".join(f"{c.split('_')[1]} {moved[c].mean():.3f}" for c in cols if c in moved))
    cols = [f"coverage_{c}_all" for c in ("fx", "fy", "fz", "3d")]
    print("coverage, steady sessions: " + ", ".join(f"{c.split('_')[1]} {steady[c].mean():.3f}" for c in cols)
          + "; half-widths " + ", ".join(f"{table['halfwidth_' + c + '_N'].mean():.3f}" for c in ("fx", "fy", "fz", "3d"))
          + " N"
          + f"; rms {steady['rms_overall_N_all'].mean():.3f} N")
    other = [c for c in table if c.endswith("_coverage_all") and not c.startswith("coverage_")]
    for c in other:
        kind = c.split("_")[0]
        print(f"{kind} calibration on the same frames (all sessions): coverage {table[c].mean():.3f} (mean of "
              f"Fx, Fy, Fz), half-width {table[f'{kind}_halfwidth_N'].mean():.3f} N")
    print(f"monitor_detected={detected.mean():.3f} monitor_false_alarms={steady['alarm_frame'].notna().mean():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
