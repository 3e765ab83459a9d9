"""Adaptive calibration sessions tested on later visits: one study per strategy, then the comparison.

For each strategy of ``fingernail.acquisition.adaptive`` (``full``, ``random``, ``spread``,
``committee``, ``d_optimal``) this writes a configuration beside the results (``OUT/configs/{strategy}.yaml``:
``config/adaptive.yaml`` with the strategy's ``simulation.calibration_design``, its own data
and results directories, the chosen subjects and fingers), runs Snakemake on it for the
visits' summary (simulation, the standard registration and EigenNail, the later visits through
live prediction), and then compares the strategies on the same visits
(:mod:`fingernail.evaluation.adaptive_sessions`): ``OUT/adaptive_sessions.csv`` (a row per
data set × strategy), ``OUT/adaptive_summary.csv`` and ``OUT/adaptive_sessions.png``.

    python scripts/bench/bench_adaptive.py                               # 8 subjects × both fingers
    python scripts/bench/bench_adaptive.py --subjects S01 S02 S03 S04 --fingers index --cores 2

The visits are the same sessions for every strategy (the same seeds, and a visit records the
full grid whatever the calibration's design; a default data set's two visits take ≈ 1.4 GB),
so only the ``full`` study simulates them, through Snakemake. Every other strategy's study runs
up to its data sets' fitted models, and the full study's visit sessions are then predicted
with them here, as rule ``predict_visit`` does (:func:`fingernail.workflow.visits.predict_visit`,
``--cores`` at a time), into the strategy's ``{data set}/visits/{visit}.parquet`` and its
study's ``visits.parquet`` (:func:`fingernail.workflow.visits.summarize_visits`).
A finished strategy is not rerun
(Snakemake finds its outputs); the runs share ``logs/`` and
``benchmarks/`` (one strategy's log of a data set replaces another's). Costs ≈ 2–2.5 min of one
core per data set and strategy at the default camera (the two visits ≈ 1.5 min of it).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from fingernail.acquisition.adaptive import STRATEGIES  # noqa: E402
from fingernail.evaluation.adaptive_sessions import (figure_adaptive, session_facts, strategy_rows,  # noqa: E402
                                                     strategy_summary)
from fingernail.io.atomic import write_csv, write_text  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--config", default="config/adaptive.yaml", help="the base configuration (config/adaptive.yaml)")
    p.add_argument("--strategies", nargs="+", choices=STRATEGIES, default=["full", "random", "spread", "committee", "d_optimal"],
                   help="the calibration designs compared (full is the baseline and always run)")
    p.add_argument("--fraction", type=float, default=0.5, help="share of the grid the adaptive sessions record (0.5)")
    p.add_argument("--block", type=int, default=9, help="trajectories per block (9: the model is refitted in the rests)")
    p.add_argument("--subjects", nargs="+", help="subjects (default: the configuration's)")
    p.add_argument("--fingers", nargs="+", choices=("index", "thumb"), help="fingers (default: the configuration's)")
    p.add_argument("--cores", type=int, default=2, help="Snakemake's -j (2)")
    p.add_argument("--out", default="results/adaptive", help="where the configurations and the comparison go")
    p.add_argument("--data", default="data/adaptive", help="where each strategy's sessions go ({data}/{strategy})")
    p.add_argument("--compare-only", action="store_true", help="do not run Snakemake; compare what is there")
    return p


def strategy_config(base: dict, strategy: str, args: argparse.Namespace) -> dict:
    """The configuration of one strategy's study (overrides merged into ``base`` by Snakemake)."""
    study = dict(base["study"])
    if args.subjects:
        study["subjects"] = list(args.subjects)
    if args.fingers:
        study["fingers"] = list(args.fingers)
    fraction = 1.0 if strategy == "full" else float(args.fraction)
    return {"study": study, "data_dir": f"{args.data}/{strategy}", "results_dir": f"{args.out}/{strategy}",
            "simulation": {"calibration_design": {"strategy": strategy, "fraction": fraction,
                                                  "block_trajectories": int(args.block)}}}


def datasets(base: dict, cfg: dict) -> list[tuple[str, str, str]]:
    """Every ``(subject, finger, led)`` of a strategy's study."""
    study = {**base["study"], **cfg["study"]}
    return [(s, f, led) for s in study["subjects"] for f in study["fingers"] for led in study["leds"]]


def model_files(base: dict, cfg: dict) -> list[str]:
    """Each data set's fitted model of the standard registration (what a visit is predicted with)."""
    model = base["monitoring"]["model"]
    return [f"{cfg['results_dir']}/{s}/{f}_{led}/models/{model}/75_rgb.npz" for s, f, led in datasets(base, cfg)]


def _predict(job: tuple[str, str, str, dict]) -> str:
    from fingernail.threads import one_blas_thread

    one_blas_thread()
    from fingernail.workflow.visits import predict_visit

    visit_dir, dataset_dir, out, kw = job
    predict_visit(visit_dir, dataset_dir, out, **kw)
    return out


def predict_shared_visits(base: dict, cfg: dict, visits_root: Path, cores: int) -> None:
    """The full study's visit sessions predicted with a strategy's models, ``cores`` at a time,
    then the strategy's visits summary (what rules predict_visit and summarize_visits write)."""
    from concurrent.futures import ProcessPoolExecutor

    from fingernail.workflow.visits import summarize_visits

    monitoring = base["monitoring"]
    jobs, tables, names = [], [], []
    for s, f, led in datasets(base, cfg):
        for visit, replace_at in monitoring["visits"].items():
            visit_dir = visits_root / visit / "raw" / s / f"{f}_{led}"
            if not (visit_dir / "session.json").is_file():
                raise FileNotFoundError(f"{visit_dir}: the full study's visit is missing (run the full strategy first)")
            out = ROOT / cfg["results_dir"] / s / f"{f}_{led}" / "visits" / f"{visit}.parquet"
            tables.append(str(out))
            names.append(visit)
            if not out.is_file():
                jobs.append((str(visit_dir), str(out.parents[1]), str(out),
                             {"variant": "75_rgb", "model": monitoring["model"], "intervals": monitoring["intervals"],
                              "replace_at": list(replace_at), "registration": base["analysis"]["registration"]}))
    print(f"{cfg['results_dir']}: {len(jobs)} visit predictions ({len(tables) - len(jobs)} done before)", flush=True)
    with ProcessPoolExecutor(max_workers=max(1, cores)) as pool:
        for done in pool.map(_predict, jobs):
            print(f"  {done}", flush=True)
    study = ROOT / cfg["results_dir"] / "study"
    summarize_visits(tables, names, str(study / "visits.parquet"), str(study / "visits.csv"),
                     str(study / "figures" / "visits.png"))


def run(cmd: list[str]) -> None:
    print(" ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    base = yaml.safe_load((ROOT / args.config).read_text())
    strategies = ["full"] + [s for s in args.strategies if s != "full"]
    out = ROOT / args.out
    visits, sessions = {}, {}
    for strategy in strategies:
        cfg = strategy_config(base, strategy, args)
        cfg_path = out / "configs" / f"{strategy}.yaml"
        write_text(cfg_path, yaml.safe_dump(cfg, sort_keys=False))
        target = f"{cfg['results_dir']}/study/visits.parquet"
        if not args.compare_only:
            # rerun by file times and inputs: an unrelated edit of a rule's params or code must not redo a strategy
            snakemake = [sys.executable, "-m", "snakemake", "-j", str(args.cores), "--rerun-incomplete",
                         "--rerun-triggers", "mtime", "input", "--configfile",
                         str(ROOT / args.config), str(cfg_path), "--"]
            if strategy == "full":
                run(snakemake + [target])
            else:
                run(snakemake + model_files(base, cfg))
                predict_shared_visits(base, cfg, ROOT / f"{args.data}/full/visits", args.cores)
        visits[strategy] = pd.read_parquet(ROOT / target)
        sessions[strategy] = pd.DataFrame(
            [{"subject": r.subject, "finger": r.finger, "led": r.led,
              **session_facts(str(ROOT / cfg["data_dir"] / "raw" / r.subject / f"{r.finger}_{r.led}"))}
             for r in visits[strategy][["subject", "finger", "led"]].drop_duplicates().itertuples()])
    rows = strategy_rows(visits, sessions)
    summary = strategy_summary(rows, baseline="full")
    write_csv(out / "adaptive_sessions.csv", rows)
    write_csv(out / "adaptive_summary.csv", summary)
    figure_adaptive(rows, summary, str(out / "adaptive_sessions.png"))
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(summary.round(4).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
