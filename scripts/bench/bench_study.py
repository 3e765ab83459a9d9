"""Where a finished study's time, memory and disk go, from its run directory.

Reads every Snakemake benchmark file under ``RUN_DIR/benchmarks/`` (rules with a
``benchmark:`` directive; one TSV per job) and prints, per rule: jobs, summed and mean wall
time, the slowest job and the largest peak memory (``max_rss``). Then the size of
``RUN_DIR/results`` by artefact (the first path part under a data set, e.g. ``aam``,
``log.parquet``, or ``study``, ``controller``) and of ``RUN_DIR/data``.

    python scripts/bench/bench_study.py RUN_DIR
    python scripts/bench/bench_study.py RUN_DIR --estimate config/paper.yaml

``--estimate CONFIG`` also prices another configuration from this run: every job of CONFIG's
dry run (``snakemake -n``) at this run's mean time of the same kind of job (its benchmark file
without the data set: ``evaluate_compared_registration/…_rigid``, the rigid registration's
evaluation, is priced by rigid jobs, not by the rule's mean over its registrations), or of its rule when this run
has no job of that kind; summed and divided by ``--cores``. Rules this run did not benchmark are named; rules without a
``benchmark:`` directive (small ones) are not counted. The per-job cost carries over as
measured: a configuration with larger frames or more images per data set costs more.

Last line: ``rules_s=… max_rss_mb=… max_rss_rule=… results_mb=… data_mb=…`` (``rules_s``
sums the benchmarked jobs' wall time, i.e. the CPU-slot time of the run, not its elapsed
time; rules without a benchmark are not counted).
"""

from __future__ import annotations

import argparse
import re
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


def job_kind(rule: str, job: str) -> str:
    """``rule/suffix`` of a benchmark file ``{subject}/{finger}_{led}{suffix}.tsv`` (the kind of
    job, whatever the data set), or ``rule/job`` for a study-level file."""
    m = re.match(r"^[^/]+/[^_/]+_[^_/]+(.*)\.tsv$", job)
    return f"{rule}/{m.group(1)}" if m else f"{rule}/{job}"


def dry_run_jobs(config: Path) -> pd.DataFrame:
    """Every benchmarked job of ``config``'s study from clean (``snakemake -n`` in an empty
    directory): ``rule`` (the benchmark's directory) and ``kind`` (:func:`job_kind`)."""
    import subprocess
    import tempfile

    repo = Path(__file__).resolve().parents[2]
    with tempfile.TemporaryDirectory() as empty:
        r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(repo / "Snakefile"), "-d", empty,
                            "--configfile", str(config.resolve()), "-n"],
                           capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{config}: the dry run failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    return parse_dry_run(r.stdout + r.stderr)


def parse_dry_run(text: str) -> pd.DataFrame:
    """``rule`` and ``kind`` of every job of a dry run's output with a ``benchmark:`` line."""
    files = re.findall(r"^\s*benchmark: benchmarks/([a-z_]+)/(\S+)$", text, re.M)
    return pd.DataFrame({"rule": [f[0] for f in files], "kind": [job_kind(*f) for f in files]},
                        columns=["rule", "kind"])


def estimate(jobs: pd.DataFrame, planned: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Per benchmark directory (a rule, with the rules ``use rule … with`` made of it) of the
    ``planned`` jobs (:func:`dry_run_jobs`): ``jobs``, ``sum_s`` (each job at this run's mean of
    its kind, else of its rule) and ``mean_s``; and the rules with planned jobs but no
    measurement here."""
    kinds = jobs.assign(kind=[job_kind(r, j) for r, j in zip(jobs["rule"], jobs["job"])])
    per_kind = kinds.groupby("kind")["s"].mean()
    per_rule = jobs.groupby("rule")["s"].mean()
    s = planned["kind"].map(per_kind).fillna(planned["rule"].map(per_rule))
    priced = planned.assign(s=s)[s.notna()]
    g = priced.groupby("rule")["s"]
    table = pd.DataFrame({"jobs": g.size(), "sum_s": g.sum()})
    table["mean_s"] = table["sum_s"] / table["jobs"]
    return (table[["jobs", "mean_s", "sum_s"]].sort_values("sum_s", ascending=False),
            sorted(set(planned["rule"]) - set(per_rule.index)))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Time and peak memory of a finished study by rule (from its "
                                            "benchmarks/), and the size of its results/ by artefact.")
    p.add_argument("run_dir", type=Path, help="the study's working directory (holds benchmarks/, results/, data/)")
    p.add_argument("--estimate", type=Path, metavar="CONFIG",
                   help="also estimate CONFIG's study time from this run's time per job of each rule")
    p.add_argument("--cores", type=int, default=2, help="cores the estimate divides by (default 2)")
    p.add_argument("--more", type=Path, nargs="+", default=[], metavar="RUN_DIR",
                   help="with --estimate: other runs whose benchmarks price the rules RUN_DIR lacks")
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
    extra = ""
    if args.estimate is not None:
        measured = jobs
        for other in args.more:
            more = benchmarks(other)
            measured = pd.concat([measured, more[~more["rule"].isin(measured["rule"])]], ignore_index=True)
        table, unmeasured = estimate(measured, dry_run_jobs(args.estimate))
        print(f"\nestimate for {args.estimate} from this run's time per job:")
        print(table.round({"mean_s": 2, "sum_s": 0}).to_string())
        if unmeasured:
            print(f"not measured in this run (not counted): {', '.join(unmeasured)}")
        total = float(table["sum_s"].sum())
        extra = f" estimate_job_s={total:.0f} estimate_wall_h={total / args.cores / 3600:.2f}"
    print(f"rules_s={jobs['s'].sum():.1f} max_rss_mb={worst['max_rss_mb']:.0f} "
          f"max_rss_rule={worst['rule']}/{worst['job']} results_mb={disk.sum() / 1e6:.1f} "
          f"data_mb={folder_mb(args.run_dir / 'data'):.1f}{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
