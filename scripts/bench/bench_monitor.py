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
    """Simulate (or reuse) one visit, play it through live prediction, return its figures."""
    from fingernail.io import read_images, read_session
    from fingernail.io.codec import decode_force
    from fingernail.live.cli import load_predictor
    from fingernail.workflow.ingest import ingest_session
    from fingernail.workflow.simulate import simulate_visit

    subject, fl = dataset.split("/")
    finger, led = fl.split("_")
    root = run_dir / "monitor_bench" / "visits" / dataset.replace("/", "_") / visit.replace(" ", "_")
    raw = root / "raw" / subject / fl
    first = read_session(run_dir / "data" / "raw" / dataset)
    if not (raw / "session.json").exists():
        simulate_visit(subject, finger, led, int(cfg["study"]["seed"]), cfg.get("simulation", {}), visit,
                       root / "raw", root / "truth", grid=first.grid, replace_at=replace_at, overwrite=True)
    forces_path = root / "forces.parquet"
    if not forces_path.exists():
        ingest_session(str(raw), str(root / "log.parquet"), str(forces_path), workers=1)
    table = pd.read_parquet(forces_path)
    session = read_session(raw)
    predictor = load_predictor(run_dir / "results" / dataset, "75_rgb", model, intervals)
    numbers = table["image"].astype(int).tolist()
    out = [predictor.step(img, k / 30.0) for k, img in enumerate(read_images(session, numbers))]
    f = np.stack([r.force_N for r in out])
    h = np.stack([r.halfwidth_N for r in out])
    measured = table[["fx_N", "fy_N", "fz_N"]].to_numpy()
    assert np.allclose(measured[:3], np.stack([decode_force(read_images(session, [k])[0], session.bits)
                                               for k in numbers[:3]]), atol=1e-6)
    ok = np.isfinite(f[:, 0])
    e = np.abs(f - measured)
    covered = np.column_stack([e[:, :3] <= h[:, :3], np.linalg.norm(e, axis=1) <= h[:, 3]])
    change = int(np.flatnonzero(table["trajectory"].to_numpy() >= replace_at[0])[0]) if replace_at else None
    m = predictor.monitor
    row = {"visit": visit, "re_placed": bool(replace_at), "n_frames": len(out), "n_good": int(ok.sum()),
           "change_frame": change, "alarm_frame": m.alarm_frame if m else None,
           "located_frame": m.change_frame if m else None}
    for part, sel in (("all", ok), ("before", ok & (np.arange(len(out)) < (change or len(out)))),
                      ("after", ok & (np.arange(len(out)) >= (change or len(out))))):
        if sel.any():
            for j, c in enumerate(("fx", "fy", "fz", "3d")):
                row[f"coverage_{c}_{part}"] = float(covered[sel, j].mean())
            row[f"rms_N_{part}"] = float(np.sqrt(np.mean((f[sel] - measured[sel]) ** 2)))
    for j, c in enumerate(("fx", "fy", "fz", "3d")):
        row[f"halfwidth_{c}_N"] = float(np.nanmean(h[ok, j]))
    # the other calibration's intervals on the same frames, for comparison
    from fingernail.evaluation.intervals import IntervalCalibration
    from fingernail.models import load_fitted_model

    _, meta = load_fitted_model(run_dir / "results" / dataset / "models" / model / "75_rgb.npz")
    other = "images" if intervals == "placements" else "placements"
    cal = IntervalCalibration.from_meta(meta, other)
    if cal is not None:
        h2 = cal.halfwidths(f[ok], np.array([r.residual for r in out])[ok])
        row[f"{other}_coverage_all"] = float(np.mean(e[ok, :3] <= h2[:, :3]))
        row[f"{other}_halfwidth_N"] = float(np.mean(h2[:, :3]))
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
    print(table.filter(regex="visit|frame|coverage_.*_all|rms_N_all").to_string())
    print(f"re-placed sessions: {int(detected.sum())} of {len(moved)} detected within {args.within} frames "
          f"(median delay {np.nanmedian(delay[detected]) if detected.any() else float('nan'):.0f} frames; "
          f"{int(early.sum())} alarm(s) before the re-placement)")
    print(f"steady sessions: {int(steady['alarm_frame'].notna().sum())} of {len(steady)} false alarm(s)")
    costly = moved["rms_N_after"] > 1.25 * moved["rms_N_before"]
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
          + f"; rms {steady['rms_N_all'].mean():.3f} N")
    other = [c for c in table if c.endswith("_coverage_all")]
    for c in other:
        kind = c.split("_")[0]
        print(f"{kind} calibration on the same frames (all sessions): coverage {table[c].mean():.3f} (mean of "
              f"Fx, Fy, Fz), half-width {table[f'{kind}_halfwidth_N'].mean():.3f} N")
    print(f"monitor_detected={detected.mean():.3f} monitor_false_alarms={steady['alarm_frame'].notna().mean():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
