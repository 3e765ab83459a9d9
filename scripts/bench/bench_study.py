"""Where a finished study's time, memory and disk go, from its run directory.

Reads every Snakemake benchmark file under ``RUN_DIR/benchmarks/`` (rules with a
``benchmark:`` directive; one TSV per job) and prints, per rule: jobs, summed and mean wall
time, the slowest job and the largest peak memory (``max_rss``). Then the size of
``RUN_DIR/results`` by artefact (the first path part under a data set, e.g. ``aam``,
``log.parquet``, or ``study``, ``controller``) and of ``RUN_DIR/data``.

    python scripts/bench/bench_study.py RUN_DIR

Last line: ``rules_s=… max_rss_mb=… max_rss_rule=… results_mb=… data_mb=…`` (``rules_s``
sums the benchmarked jobs' wall time, i.e. the CPU-slot time of the run, not its elapsed
time; rules without a benchmark are not counted).
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import pandas as pd


def benchmarks(run_dir: Path) -> pd.DataFrame:
    """One row per benchmarked job: ``rule``, ``job`` (the file below the rule), ``s``, ``max_rss_mb``."""
    rows = []
    root = run_dir / "benchmarks"
    for f in sorted(root.rglob("*.tsv")):
        t = pd.read_csv(f, sep="\t")
        if t.empty:
            continue
        last = t.iloc[-1]
        rss = pd.to_numeric(last.get("max_rss"), errors="coerce")
        rows.append({"rule": f.relative_to(root).parts[0], "job": f.relative_to(root / f.relative_to(root).parts[0]).as_posix(),
                     "s": float(last["s"]), "max_rss_mb": float(rss) if pd.notna(rss) else float("nan")})
    return pd.DataFrame(rows, columns=["rule", "job", "s", "max_rss_mb"])


def by_rule(jobs: pd.DataFrame) -> pd.DataFrame:
    """Per rule: ``jobs, sum_s, mean_s, max_s, max_rss_mb``, slowest total first."""
    g = jobs.groupby("rule")
    out = pd.DataFrame({"jobs": g.size(), "sum_s": g["s"].sum(), "mean_s": g["s"].mean(), "max_s": g["s"].max(),
                        "max_rss_mb": g["max_rss_mb"].max()})
    return out.sort_values("sum_s", ascending=False)


def disk_usage(results: Path) -> pd.Series:
    """Bytes under ``results`` by artefact: the first path part below a data set
    (``results/S01/index_white/aam/…`` → ``aam``), or the top-level directory."""
    sizes: dict[str, int] = defaultdict(int)
    for f in results.rglob("*") if results.is_dir() else []:
        if not f.is_file():
            continue
        parts = f.relative_to(results).parts
        key = parts[2] if len(parts) > 3 or (len(parts) == 3 and parts[0][:1] == "S") else parts[0]
        sizes[key] += f.stat().st_size
    return pd.Series(sizes, dtype="int64").sort_values(ascending=False)


def folder_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6 if path.is_dir() else 0.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Time and peak memory of a finished study by rule (from its "
                                            "benchmarks/), and the size of its results/ by artefact.")
    p.add_argument("run_dir", type=Path, help="the study's working directory (holds benchmarks/, results/, data/)")
    args = p.parse_args(argv)
    jobs = benchmarks(args.run_dir)
    if jobs.empty:
        print(f"{args.run_dir}/benchmarks: no benchmark files (has the study run there?)", file=sys.stderr)
        return 1
    table = by_rule(jobs)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(table.round({"sum_s": 1, "mean_s": 2, "max_s": 2, "max_rss_mb": 0}).to_string())
    disk = disk_usage(args.run_dir / "results")
    print("\nresults/ by artefact [MB]:")
    print((disk / 1e6).round(1).to_string())
    worst = jobs.loc[jobs["max_rss_mb"].idxmax()]
    print(f"rules_s={jobs['s'].sum():.1f} max_rss_mb={worst['max_rss_mb']:.0f} "
          f"max_rss_rule={worst['rule']}/{worst['job']} results_mb={disk.sum() / 1e6:.1f} "
          f"data_mb={folder_mb(args.run_dir / 'data'):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
