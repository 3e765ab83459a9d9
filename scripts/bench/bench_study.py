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
without the data set: ``evaluate_registration/…_rigid``, the rigid registration's
evaluation, is priced by rigid jobs, not by the rule's mean over its registrations), or of its rule when this run
has no job of that kind; summed and divided by ``--cores``. Rules this run did not benchmark are named; rules without a
``benchmark:`` directive (small ones) are not counted. The per-job cost carries over as
measured: a configuration with larger frames or more images per data set costs more.

``--cluster 1x32 4x32 16x32`` (with ``--estimate``) also prices CONFIG on clusters of N nodes ×
C cores: the dry run's job graph (each job waits for the jobs that write its inputs), each job
priced as above and waiting ``--queue-s`` seconds in the queue once it can run, scheduled
longest-remaining-path first (:func:`cluster_time`); it prints the wall time and the critical
path (the wall time of unlimited nodes).

    python scripts/bench/bench_study.py RUN_DIR --estimate config/paper.yaml --cluster 1x32 4x32 16x32

Last line: ``rules_s=… max_rss_mb=… max_rss_rule=… results_mb=… data_mb=…`` (``rules_s``
sums the benchmarked jobs' wall time, i.e. the CPU-slot time of the run, not its elapsed
time; rules without a benchmark are not counted).
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict
from collections.abc import Sequence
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
    return parse_dry_run(dry_run_text(config))


def dry_run_text(config: Path) -> str:
    """The output of ``config``'s dry run from clean (``snakemake -n`` in an empty directory)."""
    import subprocess
    import tempfile

    repo = Path(__file__).resolve().parents[2]
    with tempfile.TemporaryDirectory() as empty:
        r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(repo / "Snakefile"), "-d", empty,
                            "--configfile", str(config.resolve()), "-n"],
                           capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{config}: the dry run failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    return r.stdout + r.stderr


def parse_dry_run(text: str) -> pd.DataFrame:
    """``rule`` and ``kind`` of every job of a dry run's output with a ``benchmark:`` line."""
    files = re.findall(r"^\s*benchmark: benchmarks/([a-z_]+)/(\S+)$", text, re.M)
    return pd.DataFrame({"rule": [f[0] for f in files], "kind": [job_kind(*f) for f in files]},
                        columns=["rule", "kind"])


def parse_dry_run_graph(text: str) -> pd.DataFrame:
    """Every job of a dry run's output (``snakemake -n``) with what it waits for.

    Columns: ``jobid``, ``rule``, ``kind`` (:func:`job_kind` of its benchmark file; ``None``
    without a ``benchmark:`` line), ``threads`` (1 unless the job says more) and ``deps``
    (the jobids of the planned jobs that write its inputs)."""
    rows = []
    for block in re.split(r"\n(?=(?:local)?(?:rule|checkpoint) \w+:\n)", "\n" + text):
        head = re.match(r"^(?:local)?(?:rule|checkpoint) (\w+):\n", block)
        jobid = re.search(r"^\s*jobid: (\d+)$", block, re.M)
        if not head or not jobid:
            continue
        field = {k: re.search(rf"^\s*{k}: (.*)$", block, re.M) for k in ("input", "output", "benchmark", "threads")}
        files = {k: [f.strip() for f in field[k].group(1).split(",")] if field[k] else [] for k in ("input", "output")}
        bench = re.match(r"benchmarks/([a-z_]+)/(\S+)$", field["benchmark"].group(1)) if field["benchmark"] else None
        rows.append({"jobid": int(jobid.group(1)), "rule": head.group(1), "kind": job_kind(*bench.groups()) if bench
                     else None, "threads": int(field["threads"].group(1)) if field["threads"] else 1,
                     "input": files["input"], "output": files["output"]})
    writer = {f: r["jobid"] for r in rows for f in r["output"]}
    for r in rows:
        r["deps"] = sorted({writer[f] for f in r.pop("input") if f in writer} - {r["jobid"]})
        del r["output"]
    return pd.DataFrame(rows, columns=["jobid", "rule", "kind", "threads", "deps"])


def cluster_time(seconds: Sequence[float], threads: Sequence[int], deps: Sequence[Sequence[int]], nodes: int,
                 cores: int, queue_s: float = 0.0) -> tuple[float, float]:
    """Wall time of a job graph on ``nodes`` × ``cores``, and its critical path.

    Each job, once every job it waits for has ended, waits ``queue_s`` in the cluster's queue
    (submission and scheduling), then runs for ``seconds`` on ``threads`` cores of one node.
    Ready jobs start longest-remaining-path first on the first node with enough free cores
    (list scheduling). ``deps`` holds indices into the job lists.

    Returns
    -------
    tuple of float
        ``(wall_s, critical_path_s)``; the critical path counts the queue wait of each of its jobs.
    """
    import heapq

    n = len(seconds)
    dur = [float(s) for s in seconds]
    need = [min(int(t), cores) for t in threads]
    after: list[list[int]] = [[] for _ in range(n)]
    waiting = [len(set(d)) for d in deps]
    for j, ds in enumerate(deps):
        for d in set(ds):
            after[d].append(j)
    rest = [0.0] * n                                    # longest path from a job's submission to the end
    order, indeg = [], list(waiting)
    stack = [j for j in range(n) if indeg[j] == 0]
    while stack:                                        # topological order
        j = stack.pop()
        order.append(j)
        for k in after[j]:
            indeg[k] -= 1
            if indeg[k] == 0:
                stack.append(k)
    if len(order) != n:
        raise ValueError("the job graph has a cycle")
    for j in reversed(order):
        rest[j] = queue_s + dur[j] + max((rest[k] for k in after[j]), default=0.0)
    critical = max(rest, default=0.0)
    free = [cores] * nodes
    ready: list[tuple[float, int]] = []                 # (-remaining path, job) of queued-out jobs
    events: list[tuple[float, int, int, int]] = []      # (time, kind 0 = end / 1 = ready, job, node)
    for j in range(n):
        if waiting[j] == 0:
            heapq.heappush(events, (queue_s, 1, j, -1))
    now, end = 0.0, 0.0
    while events or ready:
        if events:
            now = events[0][0]
            while events and events[0][0] == now:
                _, kind, j, node = heapq.heappop(events)
                if kind == 0:
                    free[node] += need[j]
                    end = max(end, now)
                    for k in after[j]:
                        waiting[k] -= 1
                        if waiting[k] == 0:
                            heapq.heappush(events, (now + queue_s, 1, k, -1))
                else:
                    heapq.heappush(ready, (-rest[j], j))
        held = []
        while ready:
            _, j = heapq.heappop(ready)
            node = next((i for i in range(nodes) if free[i] >= need[j]), None)
            if node is None:
                held.append(j)
                continue
            free[node] -= need[j]
            heapq.heappush(events, (now + dur[j], 0, j, node))
        for j in held:
            heapq.heappush(ready, (-rest[j], j))
        if held and not events:
            raise ValueError("a job needs more cores than a node has")
    return end, critical


def job_seconds(jobs: pd.DataFrame, planned: pd.DataFrame) -> pd.Series:
    """Each planned job (``rule`` = its benchmark's directory, ``kind``) at this run's mean time
    of its kind, else of its rule; NaN where this run has neither."""
    kinds = jobs.assign(kind=[job_kind(r, j) for r, j in zip(jobs["rule"], jobs["job"])])
    per_kind = kinds.groupby("kind")["s"].mean()
    per_rule = jobs.groupby("rule")["s"].mean()
    return planned["kind"].map(per_kind).fillna(planned["rule"].map(per_rule))


def estimate_cluster(jobs: pd.DataFrame, graph: pd.DataFrame, nodes: int, cores: int,
                     queue_s: float) -> dict[str, float]:
    """The study of the dry run ``graph`` (:func:`parse_dry_run_graph`) on ``nodes`` × ``cores``:
    each benchmarked job priced as :func:`job_seconds` (unmeasured and unbenchmarked jobs take
    no time), each waiting ``queue_s`` in the queue (:func:`cluster_time`). Returns
    ``wall_h``, ``critical_path_h`` and ``jobs``."""
    benchmarked = graph["kind"].notna()
    planned = pd.DataFrame({"rule": graph["kind"].where(benchmarked, "").str.split("/").str[0],
                            "kind": graph["kind"].fillna("")})
    seconds = job_seconds(jobs, planned).where(benchmarked, 0.0).fillna(0.0)
    index = {j: i for i, j in enumerate(graph["jobid"])}
    wall, critical = cluster_time(seconds.to_numpy(), graph["threads"].to_numpy(),
                                  [[index[d] for d in ds] for ds in graph["deps"]], nodes, cores, queue_s)
    return {"wall_h": wall / 3600, "critical_path_h": critical / 3600, "jobs": float(len(graph))}


def estimate(jobs: pd.DataFrame, planned: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Per benchmark directory (a rule, with the rules ``use rule … with`` made of it) of the
    ``planned`` jobs (:func:`dry_run_jobs`): ``jobs``, ``sum_s`` (each job at this run's mean of
    its kind, else of its rule) and ``mean_s``; and the rules with planned jobs but no
    measurement here."""
    s = job_seconds(jobs, planned)
    per_rule = jobs.groupby("rule")["s"].mean()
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
    p.add_argument("--cluster", nargs="+", default=[], metavar="NODESxCORES",
                   help="with --estimate: also the wall time on clusters of NODES nodes of CORES cores "
                        "(e.g. 1x32 4x32 16x32), from the job graph of CONFIG's dry run")
    p.add_argument("--queue-s", type=float, default=30.0,
                   help="with --cluster: seconds each job waits in the queue once it can run (default 30)")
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
        if args.cluster:
            graph = parse_dry_run_graph(dry_run_text(args.estimate))
            for shape in args.cluster:
                nodes, cores = (int(v) for v in re.fullmatch(r"(\d+)x(\d+)", shape).groups())
                c = estimate_cluster(measured, graph, nodes, cores, args.queue_s)
                print(f"cluster {nodes} x {cores} cores, {args.queue_s:g} s queue: wall {c['wall_h']:.2f} h "
                      f"= {c['wall_h'] * 60:.1f} min (critical path {c['critical_path_h'] * 60:.1f} min, "
                      f"{c['jobs']:.0f} jobs)")
                extra += f" cluster_{nodes}x{cores}_wall_h={c['wall_h']:.2f}"
    print(f"rules_s={jobs['s'].sum():.1f} max_rss_mb={worst['max_rss_mb']:.0f} "
          f"max_rss_rule={worst['rule']}/{worst['job']} results_mb={disk.sum() / 1e6:.1f} "
          f"data_mb={folder_mb(args.run_dir / 'data'):.1f}{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
