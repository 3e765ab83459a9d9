"""The dissertation's readings of the force models against the alternatives, on a finished run.

For each data set given, on one registration's textures (the green channel, as the models):

* the Linearized Sigmoid Model (§4.4.1) under each reading — the text's (Σ of the pixels'
  intensity variances, each pixel clamped to its saturation limits, images with too few
  pixels inside them left out), the project's earlier one (residual Σ, no clamping), and the
  author's later code's local fit (rows multiplied by the kernel weight, no neighbour guard) —
  with the fraction of pixels kept (the fit on all images), the validation RMS and the share
  of held-out predictions left out; and the text's reading at several ``min_in_range``;
* EigenNail with the 99 % rule (eq. 4.3) and with ``k`` by inner cross-validation;
* the identifiability index of both observability readings (eqs 4.6–4.9).

Validation: ``--splits`` random 75/25 splits of the workflow's seeding (the study seed and
the data set), fewer than the workflow's 100 to keep the tool quick.

    python scripts/tools/compare_model_readings.py RUN_DIR --dataset S01/index_white [...] \\
        [--registration 75_rgb] [--splits 20] [--out readings.csv]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from fingernail.threads import one_blas_thread

one_blas_thread()

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fingernail.evaluation.validation import dataset_splits, validate  # noqa: E402
from fingernail.io.atomic import write_parquet, write_text  # noqa: E402
from fingernail.models import EigenNail, LinearizedSigmoid, get_model  # noqa: E402
from fingernail.models.features import load_features  # noqa: E402
from fingernail.workflow.evaluate import compute_observability  # noqa: E402

LSM_READINGS = {
    "text": LinearizedSigmoid(),
    "earlier (residual Σ, no clamp)": LinearizedSigmoid(weights="residual", clamp=False, min_in_range=0.0),
    "author's code local fit": LinearizedSigmoid(local_weighting="squared", min_neighbours=0),
}
MIN_IN_RANGE = (0.0, 0.5, 0.7)


def compare(textures: Path, dataset: str, seed: int, n_splits: int) -> list[dict]:
    """Rows (data set, model, reading, measure values) for one data set's textures."""
    feats = load_features(get_model("eigennail"), "", str(textures))
    x, f = feats.x, feats.forces
    full_scale = float(feats.meta.get("intensity_full_scale", 255.0))
    splits = dataset_splits(seed, dataset, len(x), n_splits, 0.25)
    rows = []
    base = {"dataset": dataset, "n_images": len(x), "n_pixels": x.shape[1]}
    readings = {name: replace(m, full_scale=full_scale) for name, m in LSM_READINGS.items()}
    for t in MIN_IN_RANGE:
        if t != LinearizedSigmoid().min_in_range:
            readings[f"text, min_in_range {t:g}"] = LinearizedSigmoid(full_scale=full_scale, min_in_range=t)
    for name, model in readings.items():
        fitted = model.fit(x, f)
        r = validate(model, x, f, splits, progress=False)
        held = int(splits.sum())
        rows.append({**base, "model": "lsm", "reading": name, "rms_overall_N": r.overall,
                     "kept_fraction": fitted.n_kept / x.shape[1], "left_out_fraction": r.n_unpredicted / held,
                     "k": np.nan})
        print(f"{dataset} lsm [{name}]: {r.overall:.3f} N, kept {fitted.n_kept / x.shape[1]:.1%}, "
              f"left out {r.n_unpredicted / held:.1%}", flush=True)
    for name, model in (("99 % rule", EigenNail()), ("inner CV", get_model("eigennail_cv").make())):
        r = validate(model, x, f, splits, progress=False)
        k = model.fit_prepared(model.prepare(x), x, f).n_components
        rows.append({**base, "model": "eigennail", "reading": name, "rms_overall_N": r.overall,
                     "kept_fraction": np.nan, "left_out_fraction": 0.0, "k": k})
        print(f"{dataset} eigennail [{name}]: {r.overall:.3f} N, k = {k}", flush=True)
    with tempfile.TemporaryDirectory() as scratch:    # the rule's table is not wanted, only its rows
        obs = compute_observability(str(textures), str(Path(scratch) / "observability.parquet"), seed, dataset,
                                    [0.5])
    full = obs[obs["removed_fraction"] == 0].iloc[0]
    for name, col in (("eigennail_design", "condition_number"), ("force_design", "force_design_condition_number")):
        rows.append({**base, "model": "observability", "reading": name, "condition_number": float(full[col]),
                     "k": float(full["n_parameters"]) - 1 if name == "eigennail_design" else 3.0})
    return rows


def markdown(table: pd.DataFrame) -> str:
    """Per reading, the mean over data sets (and the range) of each measure."""
    lines = ["| model | reading | RMS overall (N) | pixels kept | predictions left out | k | condition number I |",
             "|---|---|---|---|---|---|---|"]
    for (model, reading), g in table.groupby(["model", "reading"], sort=False):
        def cell(col: str, fmt: str) -> str:
            v = g[col].dropna() if col in g else pd.Series(dtype=float)
            return "" if v.empty else f"{fmt.format(v.mean())} ({fmt.format(v.min())}–{fmt.format(v.max())})"
        lines.append(f"| {model} | {reading} | {cell('rms_overall_N', '{:.3f}')} | {cell('kept_fraction', '{:.1%}')} "
                     f"| {cell('left_out_fraction', '{:.1%}')} | {cell('k', '{:.0f}')} "
                     f"| {cell('condition_number', '{:.1f}')} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path, help="a finished run (its results/ holds the textures)")
    ap.add_argument("--dataset", action="append", required=True, help="SUBJECT/FINGER_LED, repeatable")
    ap.add_argument("--registration", default="75_rgb", help="whose textures (default: the standard, 75_rgb)")
    ap.add_argument("--splits", type=int, default=20, help="random validation splits (default 20)")
    ap.add_argument("--seed", type=int, default=20140801, help="the study seed (default: the shipped one)")
    ap.add_argument("--out", type=Path, default=Path("model_readings.parquet"),
                    help="table to write (a Markdown summary is written beside it)")
    args = ap.parse_args(argv)
    rows = []
    for dataset in args.dataset:
        textures = args.run_dir / "results" / dataset / "textures" / f"{args.registration}.npz"
        if not textures.is_file():
            print(f"error: {textures} does not exist (is {dataset} in this run?)", file=sys.stderr)
            return 2
        rows += compare(textures, dataset, args.seed, args.splits)
    table = pd.DataFrame(rows)
    write_parquet(args.out, table)
    write_text(args.out.with_suffix(".md"), markdown(table))
    print(markdown(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
