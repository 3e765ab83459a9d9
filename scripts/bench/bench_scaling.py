"""Benchmark: how the study's wall time grows with the number of subjects and the frame size.

Runs the workflow from clean (``snakemake -j CORES all``) once per point — the first 1, 2, 4
subjects of a base configuration (each with its fingers and LEDs) × each frame size — each
in its own directory under ``--out``, and records the elapsed wall time and the summed job
time of each run (``benchmarks/``, as ``bench_study.py`` reads it). A smaller frame is the same
field of view on a smaller sensor: ``finger_scale`` = width / 1024 (the default camera's).

    python scripts/bench/bench_scaling.py --config config/config.yaml --out /tmp/scaling

Writes ``OUT/scaling.csv`` (one row per point, kept between calls: a point already measured is
not rerun unless ``--rerun``) and ``OUT/scaling.png`` (wall time against data sets, a line per
frame size, with the least-squares line through each). Last line:
``per_dataset_s_<W>x<H>=… intercept_s_<W>x<H>=… …`` (the fitted slope and intercept per size;
linear growth means a constant slope and a small intercept).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_study import benchmarks  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
REFERENCE_WIDTH = 1024     # the default camera's sensor width: finger_scale 1.0


def point_config(base: dict, n_subjects: int, width: int, height: int) -> dict:
    """``base`` with its first ``n_subjects`` subjects and a ``width × height`` sensor of the
    same field of view (finger scale ``width / 1024``)."""
    subjects = base["study"]["subjects"]
    if n_subjects > len(subjects):
        raise ValueError(f"the base configuration has {len(subjects)} subjects, asked for {n_subjects}")
    cfg = yaml.safe_load(yaml.safe_dump(base))
    cfg["study"]["subjects"] = subjects[:n_subjects]
    cam = cfg.setdefault("simulation", {}).setdefault("camera", {})
    cam.update(frame_width=width, frame_height=height, finger_scale=width / REFERENCE_WIDTH)
    cam.setdefault("aoi", "auto")
    return cfg


def linear_fit(n: np.ndarray, seconds: np.ndarray) -> tuple[float, float]:
    """Least-squares ``seconds ≈ intercept + slope · n``: ``(slope, intercept)`` (one point:
    the line through the origin)."""
    n, seconds = np.asarray(n, float), np.asarray(seconds, float)
    if len(np.unique(n)) < 2:
        return float(seconds.mean() / n.mean()), 0.0
    slope, intercept = np.polyfit(n, seconds, 1)
    return float(slope), float(intercept)


def run_point(cfg: dict, workdir: Path, cores: int) -> dict:
    """Run the study of ``cfg`` from clean in ``workdir``; its wall time, job time and outcome."""
    if workdir.exists():
        subprocess.run(["rm", "-rf", str(workdir)], check=True)
    workdir.mkdir(parents=True)
    (workdir / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(workdir),
           "--configfile", str(workdir / "config.yaml"), "-j", str(cores), "all", "--quiet"]
    t0 = time.perf_counter()
    with open(workdir / "snakemake.log", "w") as log:
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=workdir).returncode
    wall = time.perf_counter() - t0
    jobs = benchmarks(workdir)
    return {"wall_s": wall, "jobs_s": float(jobs["s"].sum()) if len(jobs) else float("nan"),
            "jobs": int(len(jobs)), "returncode": rc}


def draw(table: pd.DataFrame, path: Path) -> None:
    """Wall time against data sets, a line (and its least-squares fit) per frame size."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for (size, rows), colour in zip(table.groupby("frame", sort=False), plt.cm.tab10.colors):
        rows = rows.sort_values("datasets")
        ax.plot(rows["datasets"], rows["wall_s"] / 60, "o", color=colour)
        slope, intercept = linear_fit(rows["datasets"], rows["wall_s"])
        x = np.array([0, rows["datasets"].max()])
        ax.plot(x, (intercept + slope * x) / 60, "-", color=colour, lw=1,
                label=f"{size}: {slope:.0f} s per data set + {intercept:.0f} s")
    ax.set_xlabel("data sets (subjects × fingers × LEDs)")
    ax.set_ylabel("wall time, snakemake from clean (min)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Study time from clean on {int(table['cores'].iloc[0])} cores (points: measured; "
                 f"lines: least squares)", fontsize=9)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Wall time of the study from clean against the number of "
                                            "subjects and the frame size; writes scaling.csv and scaling.png.")
    p.add_argument("--config", type=Path, default=REPO / "config" / "config.yaml",
                   help="base configuration (its first N subjects are used)")
    p.add_argument("--out", type=Path, required=True, help="directory for the runs, scaling.csv and scaling.png")
    p.add_argument("--subjects", type=int, nargs="+", default=[1, 2, 4], help="numbers of subjects")
    p.add_argument("--frames", nargs="+", default=["512x384", "1024x768"], help="sensor sizes, WxH")
    p.add_argument("--cores", type=int, default=2, help="snakemake -j")
    p.add_argument("--rerun", action="store_true", help="run points already in scaling.csv again")
    p.add_argument("--keep", action="store_true", help="keep each run's directory (default: remove data/ "
                                                       "and results/ once measured)")
    a = p.parse_args(argv)
    base = yaml.safe_load(a.config.read_text())
    per_set = len(base["study"]["fingers"]) * len(base["study"]["leds"])
    a.out.mkdir(parents=True, exist_ok=True)
    csv = a.out / "scaling.csv"
    table = pd.read_csv(csv) if csv.exists() else pd.DataFrame()
    for frame in a.frames:
        width, height = (int(v) for v in frame.lower().split("x"))
        for n in a.subjects:
            done = (not table.empty and not a.rerun
                    and ((table["frame"] == frame) & (table["subjects"] == n) & (table["returncode"] == 0)).any())
            if done:
                continue
            workdir = a.out / f"{frame}_{n}subj"
            print(f"running {frame}, {n} subject(s) in {workdir} ...", flush=True)
            row = {"frame": frame, "subjects": n, "datasets": n * per_set, "cores": a.cores,
                   **run_point(point_config(base, n, width, height), workdir, a.cores)}
            print(f"  wall {row['wall_s']:.0f} s, job time {row['jobs_s']:.0f} s, rc {row['returncode']}", flush=True)
            if row["returncode"] != 0:
                print(f"  failed: see {workdir}/snakemake.log", file=sys.stderr)
            elif not a.keep:
                subprocess.run(["rm", "-rf", str(workdir / "data"), str(workdir / "results")], check=True)
            if not table.empty:
                table = table[~((table["frame"] == frame) & (table["subjects"] == n))]
            table = pd.concat([table, pd.DataFrame([row])], ignore_index=True)
            table.to_csv(csv.with_suffix(".tmp"), index=False)
            os.replace(csv.with_suffix(".tmp"), csv)
    ok = table[table["returncode"] == 0]
    if ok.empty:
        print("no successful runs", file=sys.stderr)
        return 1
    draw(ok, a.out / "scaling.png")
    print(ok.to_string(index=False))
    fits = []
    for frame, rows in ok.groupby("frame", sort=False):
        slope, intercept = linear_fit(rows["datasets"], rows["wall_s"])
        fits.append(f"per_dataset_s_{frame}={slope:.1f} intercept_s_{frame}={intercept:.1f}")
    print(" ".join(fits))
    return 0 if len(ok) == len(table) else 1


if __name__ == "__main__":
    sys.exit(main())
