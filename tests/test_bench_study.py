"""scripts/bench/bench_study.py: where a run's time goes, and the estimate of another configuration."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_study", REPO / "scripts" / "bench" / "bench_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_job_kind_is_its_benchmark_file_without_the_data_set(bench):
    assert bench.job_kind("validate_model", "S01/index_white_lsm_75_rgb.tsv") == "validate_model/_lsm_75_rgb"
    assert bench.job_kind("validate_model", "S03/thumb_green_lsm_75_rgb.tsv") == "validate_model/_lsm_75_rgb"
    assert bench.job_kind("decode_forces", "S02/thumb_white.tsv") == "decode_forces/"
    assert bench.job_kind("characterize_controller", "controller.tsv") == "characterize_controller/controller.tsv"


def write_benchmark(root: Path, rule: str, job: str, seconds: float) -> None:
    f = root / "benchmarks" / rule / job
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text("s\th:m:s\tmax_rss\n" f"{seconds}\t0:00:01\t100.0\n")


def test_the_estimate_prices_each_job_by_its_kind_then_by_its_rule(bench, tmp_path):
    write_benchmark(tmp_path, "validate_model", "S01/index_white_lsm_75_rgb.tsv", 100.0)
    write_benchmark(tmp_path, "validate_model", "S01/index_white_eigennail_75_rgb.tsv", 8.0)
    write_benchmark(tmp_path, "validate_model", "S01/index_white_eigennail_rigid.tsv", 10.0)
    write_benchmark(tmp_path, "decode_forces", "S01/index_white.tsv", 3.0)
    jobs = bench.benchmarks(tmp_path)
    assert len(jobs) == 4 and set(jobs["rule"]) == {"validate_model", "decode_forces"}
    planned = pd.DataFrame({"rule": ["validate_model"] * 4 + ["decode_forces", "build_aam"],
                            "kind": ["validate_model/_lsm_75_rgb", "validate_model/_lsm_75_rgb",
                                     "validate_model/_eigennail_rigid",
                                     "validate_model/_pls_75_rgb",          # no such job measured: the rule's mean
                                     "decode_forces/", "build_aam/_75_rgb"]})
    table, unmeasured = bench.estimate(jobs, planned)
    rule_mean = (100.0 + 8.0 + 10.0) / 3
    assert table.loc["validate_model", "jobs"] == 4
    assert table.loc["validate_model", "sum_s"] == pytest.approx(100 + 100 + 10 + rule_mean)
    assert table.loc["decode_forces", "sum_s"] == pytest.approx(3.0)
    assert unmeasured == ["build_aam"]
    assert "build_aam" not in table.index


# two jobs as Snakemake 9 prints them in a dry run (`snakemake -n`), and one without a benchmark
DRY_RUN = """
[Sun Dec 20 16:58:27 2026]
rule decode_forces:
    input: data/raw/S01/index_white/session.json, data/raw/S01/index_white/images, results/S01/index_white/log.parquet
    output: results/S01/index_white/forces.parquet
    log: logs/decode_forces/S01/index_white.log
    jobid: 7
    benchmark: benchmarks/decode_forces/S01/index_white.tsv
    reason: Forced execution
    wildcards: subject=S01, finger=index, led=white
    resources: tmpdir=/tmp

[Sun Dec 20 16:58:27 2026]
rule validate_compared_model:
    output: results/S02/thumb_green/validation/eigennail/rigid.parquet
    log: logs/validate_model/S02/thumb_green_eigennail_rigid.log
    jobid: 81
    benchmark: benchmarks/validate_model/S02/thumb_green_eigennail_rigid.tsv

[Sun Dec 20 16:58:27 2026]
rule select_training:
    output: results/S01/index_white/training.parquet
    jobid: 9
"""


def test_the_dry_run_gives_each_benchmarked_job_its_kind(bench):
    planned = bench.parse_dry_run(DRY_RUN)
    assert planned.to_dict("list") == {"rule": ["decode_forces", "validate_model"],
                                       "kind": ["decode_forces/", "validate_model/_eigennail_rigid"]}


def test_the_cluster_time_of_a_small_graph_is_known(bench):
    # a (10 s) before b (10 s), and c (15 s) beside them
    seconds, threads, deps = [10.0, 10.0, 15.0], [1, 1, 1], [[], [0], []]
    # one core: a first (the longest remaining path), then c, then b
    assert bench.cluster_time(seconds, threads, deps, nodes=1, cores=1) == (35.0, 20.0)
    # two cores (or two nodes of one): a and c at once, b after a
    assert bench.cluster_time(seconds, threads, deps, nodes=1, cores=2) == (20.0, 20.0)
    assert bench.cluster_time(seconds, threads, deps, nodes=2, cores=1) == (20.0, 20.0)
    # a queue wait of 5 s before every job: a 5–15, b 20–30; the critical path counts both waits
    assert bench.cluster_time(seconds, threads, deps, nodes=1, cores=2, queue_s=5.0) == (30.0, 30.0)
    # a two-thread job waits for a node with two free cores
    assert bench.cluster_time([10.0, 10.0], [2, 1], [[], []], nodes=1, cores=2) == (20.0, 10.0)
    with pytest.raises(ValueError, match="cycle"):
        bench.cluster_time([1.0, 1.0], [1, 1], [[1], [0]], nodes=1, cores=1)


def test_the_dry_run_graph_links_each_job_to_the_jobs_writing_its_inputs(bench):
    text = DRY_RUN.replace("rule select_training:\n    output:", "rule select_training:\n"
                           "    input: results/S01/index_white/forces.parquet\n    output:")
    graph = bench.parse_dry_run_graph(text).set_index("jobid")
    assert graph.loc[9, "deps"] == [7] and graph.loc[7, "deps"] == [] and graph.loc[81, "deps"] == []
    assert graph.loc[7, "kind"] == "decode_forces/" and pd.isna(graph.loc[9, "kind"])
    assert list(graph["threads"]) == [1, 1, 1]
    # priced from the run's benchmarks: the decoding at its kind; the job without a benchmark and
    # the one of a rule this run did not measure take no time
    jobs = pd.DataFrame({"rule": ["decode_forces"], "job": ["S01/index_white.tsv"], "s": [3.0], "max_rss_mb": [1.0]})
    est = bench.estimate_cluster(jobs, graph.reset_index(), nodes=1, cores=1, queue_s=2.0)
    # decode (2 s queue + 3 s), select after it (2 s + 0 s); the validation beside them (2 s + 0 s)
    assert est["wall_h"] * 3600 == pytest.approx(7.0) and est["critical_path_h"] * 3600 == pytest.approx(7.0)
    assert est["jobs"] == 3
