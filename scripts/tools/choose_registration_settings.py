"""Choose the registration's settings by measures a lab has, and (simulated runs) check the
choice against truth (fingernail/study/setting_choice.py).

Each setting is varied alone, the others at the configuration's values, on every data set
given; each value is scored by the kernel registration error and by EigenNail's validation
RMS, and, where the run has truth, by the landmark error against it. The run directory must
hold the workflow's artefacts up to the data sets' training annotations (and the oracle's
registration where simulated), e.g. from

    snakemake -j2 --configfile config/config.yaml results/S01/index_white/annotations ...

Writes ``OUT/results.csv`` (a row per data set × setting × value), ``OUT/choices.csv`` and
``OUT/choices.md`` (per setting and criterion: the value chosen, truth's choice, their
agreement). Example:

    python scripts/tools/choose_registration_settings.py /work/runs/seed1 --config config/config.yaml \\
        --datasets S01/index_white S01/thumb_green --out /tmp/choice \\
        --setting interpolation=linear,spline,smoothing_spline --setting snap_radius_px=0,3,6
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from fingernail.threads import one_blas_thread

one_blas_thread()

import pandas as pd  # noqa: E402
import yaml  # noqa: E402

DEFAULT_SETTINGS = ("interpolation=linear,spline,smoothing_spline", "snap_radius_px=0,3,6",
                    "max_search_pixels=null,6000", "kernel_rounds=0,1,2,3",
                    "annotation_refinement_rounds=0,1,2,3")


def parse_setting(text: str) -> tuple[str, list]:
    """``name=v1,v2,…`` -> (name, values), numbers and ``null`` parsed."""
    name, sep, values = text.partition("=")
    if not sep or not values:
        raise argparse.ArgumentTypeError(f"expected name=value,value,… got {text!r}")
    return name.strip(), [yaml.safe_load(v) for v in values.split(",")]


def base_settings(config: dict):
    """The configuration's registration settings."""
    from fingernail.registration.sequential import RegistrationParams
    from fingernail.study.setting_choice import RegistrationSettings

    analysis = config.get("analysis", {})
    smoothing = analysis.get("smoothing", {})
    return RegistrationSettings(interpolation=smoothing.get("interpolation", "linear"),
                                snap_radius_px=float(smoothing.get("snap_radius_px", 0.0)),
                                registration=RegistrationParams.from_config(analysis.get("registration", {})))


def one_dataset(run_dir: str, dataset: str, config: dict, settings: list[tuple[str, list]]) -> pd.DataFrame:
    """Every setting's values on one data set (run in its own process)."""
    from fingernail.study.setting_choice import evaluate_setting, load_dataset

    data = load_dataset(run_dir, dataset, int(config["study"]["seed"]),
                        allow_simulated=bool(config.get("analysis", {}).get("simulated_annotator", True)))
    base, cache = base_settings(config), {}
    parts = []
    for name, values in settings:
        part = evaluate_setting(data, base, name, values, cache)
        print(part.to_string(index=False, header=not parts), flush=True)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Choose registration settings by the kernel registration error and "
                                "EigenNail's validation error; check the choice against truth where there is some.")
    p.add_argument("run_dir", help="a workflow run directory (data/ and results/)")
    p.add_argument("--config", required=True, help="the run's configuration (its values are the base of each setting)")
    p.add_argument("--extra-config", action="append", default=[], help="further configuration files merged on top")
    p.add_argument("--datasets", nargs="+", help="S01/index_white-style data sets (default: every one with "
                   "training annotations under RUN_DIR/results)")
    p.add_argument("--setting", action="append", type=parse_setting,
                   help=f"name=v1,v2,… (repeatable; default: {' '.join(DEFAULT_SETTINGS)})")
    p.add_argument("--jobs", type=int, default=1, help="data sets registered in parallel (one process each)")
    p.add_argument("--out", required=True, help="output directory")
    a = p.parse_args(argv)
    config: dict = {}
    for path in [a.config, *a.extra_config]:
        _merge(config, yaml.safe_load(Path(path).read_text()) or {})
    settings = a.setting or [parse_setting(s) for s in DEFAULT_SETTINGS]
    run = Path(a.run_dir)
    datasets = a.datasets or sorted(f"{d.parent.parent.name}/{d.parent.name}"
                                    for d in run.glob("results/S*/*/annotations"))
    if not datasets:
        p.error(f"no data sets with training annotations under {run / 'results'}")
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        tables = list(pool.map(one_dataset, [str(run)] * len(datasets), datasets, [config] * len(datasets),
                               [settings] * len(datasets)))
    from fingernail.io.atomic import write_csv, write_text
    from fingernail.study.setting_choice import choice_table, markdown_table

    results = pd.concat(tables, ignore_index=True)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "results.csv", results)
    choices = choice_table(results)
    write_csv(out / "choices.csv", choices)
    write_text(out / "choices.md", markdown_table(choices))
    print(choices.to_string(index=False))
    return 0


def _merge(into: dict, other: dict) -> None:
    for k, v in other.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v


if __name__ == "__main__":
    sys.exit(main())
