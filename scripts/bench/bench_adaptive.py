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
full grid whatever the calibration's design), so they are simulated once, in the ``full``
study, and copied into each other strategy's data directory after its calibration sessions
(``--simulate-visits`` simulates them again in every study). A finished strategy is not rerun
(Snakemake finds its outputs); the runs share ``logs/`` and
``benchmarks/`` (one strategy's log of a data set replaces another's). Costs ≈ 2–2.5 min of one
core per data set and strategy at the default camera (the two visits ≈ 1.5 min of it).
"""

from __future__ import annotations

import argparse
import shutil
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
    p.add_argument("--simulate-visits", action="store_true",
                   help="simulate the visits in every strategy's study instead of copying the full study's")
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


def session_files(base: dict, cfg: dict) -> list[str]:
    """Every calibration session's ``session.json`` of a strategy's study."""
    study = {**base["study"], **cfg["study"]}
    return [f"{cfg['data_dir']}/raw/{s}/{f}_{led}/session.json"
            for s in study["subjects"] for f in study["fingers"] for led in study["leds"]]


def copy_visits(source: Path, dest: Path) -> None:
    """The full study's simulated visits (raw and truth) into another study's data directory,
    each data set's that is not there yet."""
    if not source.is_dir():
        raise FileNotFoundError(f"{source}: the full study's visits are missing (run the full strategy first)")
    for dataset in sorted(p for p in source.glob("*/*/*/*") if p.is_dir()):   # {visit}/{raw,truth}/{subject}/{set}
        target = dest / dataset.relative_to(source)
        if not target.exists():
            # copied now, so newer than the calibration session they follow (else Snakemake would
            # simulate them again)
            shutil.copytree(dataset, target, copy_function=shutil.copy)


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
            if strategy != "full" and not args.simulate_visits:
                run(snakemake + session_files(base, cfg))     # the calibration sessions, then the shared visits
                copy_visits(ROOT / f"{args.data}/full/visits", ROOT / cfg["data_dir"] / "visits")
            run(snakemake + [target])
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
