"""How close an AAM gets to the oracle when its training annotations are perfect (simulated runs).

For each data set of a finished run, EigenNail's validation RMS (the workflow's 100 splits, the
standard AAM's reference frame), the kernel registration error and the landmark error against
truth of:

* ``workflow``: the run's standard registration (``registration/75_rgb.parquet``);
* ``oracle``: the true contours resampled like the landmarks;
* ``truth_N``: an AAM built, with the run's build settings but no refinement, on the *true*
  contours (the oracle's landmarks) of the run's training images, and of those plus
  ``--extra-images`` random others; every image searched from its workflow registration with
  the dissertation's search (every pixel);
* ``tight`` (``--tight``): the run's own model, every image searched again from its workflow
  registration with a tighter stop (0.03 px steps, 0.2 % improvement, 20 iterations a level).

If an AAM with perfect annotations stays far above the oracle, better clicks or more of them
cannot close the gap: the model and its search are what limit the registration.

    python scripts/tools/aam_ceiling.py RUN_DIR --datasets S01/index_white S02/thumb_white --out ceiling.csv
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from fingernail.threads import one_blas_thread

one_blas_thread()

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

TIGHT = {"min_step_px": 0.03, "min_improvement": 0.002, "max_iter": 20}
"""The tighter stop of ``--tight`` (the shipped search: 0.3 px, 5 %, 7 iterations)."""


def one_dataset(run_dir: str, dataset: str, study_seed: int, extra_images: int, tight: bool) -> pd.DataFrame:
    """The rows of one data set (run in its own process)."""
    from fingernail.aam import AAM, build_aam
    from fingernail.aam.search import FitParams, fit
    from fingernail.study.setting_choice import load_dataset, score, workflow_registration

    data = load_dataset(run_dir, dataset, study_seed)
    if data.oracle is None:
        raise ValueError(f"{dataset}: no oracle registration under {run_dir}/results; run the workflow's "
                         "register_oracle for it first (simulated sessions only)")
    workflow, model = workflow_registration(run_dir, data)
    frame, n_finger = model.levels[0].frame, model.n_finger
    position = {int(k): i for i, k in enumerate(data.numbers)}
    training = [position[int(k)] for k in data.annotations]
    others = np.setdiff1d(np.arange(len(workflow)), training)
    extra = list(np.random.default_rng(7).choice(others, min(extra_images, len(others)), replace=False))

    def searched(m: AAM, params: FitParams) -> np.ndarray:
        return np.stack([fit(m, img, start, params).landmarks for img, start in zip(data.images, workflow)])

    registrations = {"workflow": (workflow, len(training)), "oracle": (data.oracle, 0)}
    build = replace(model.params, refine_rounds=0)
    for images in (training, training + extra):
        m = build_aam([data.images[i] for i in images], [data.oracle[i] for i in images], channel=model.channel,
                      params=build, n_finger=n_finger, finger_segments=model.finger_segments)
        registrations[f"truth_{len(images)}"] = (searched(m, FitParams(max_pixels=None)), len(images))
    if tight:
        registrations["tight"] = (searched(model, FitParams(max_pixels=None, **TIGHT)), len(training))
    rows = []
    for name, (landmarks, n_training) in registrations.items():
        r = score(data, landmarks, frame, n_finger)
        rows.append({"dataset": dataset, "registration": name, "training_images": n_training,
                     "kernel_error": r.kernel_error, "eigennail_rms_N": r.eigennail_rms_N,
                     "landmark_median_px": r.landmark_median_px, "landmark_p90_px": r.landmark_p90_px})
    table = pd.DataFrame(rows)
    oracle = table.loc[table["registration"] == "oracle", "eigennail_rms_N"].iloc[0]
    table["vs_oracle"] = table["eigennail_rms_N"] / oracle
    print(table.to_string(index=False), flush=True)
    return table


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="EigenNail on AAMs trained on the true contours, beside the workflow's "
                                "registration and the oracle (simulated runs): the AAM's ceiling.")
    p.add_argument("run_dir", help="a workflow run directory with each data set's standard registration and oracle")
    p.add_argument("--datasets", nargs="+", required=True, help="S01/index_white-style data sets")
    p.add_argument("--study-seed", type=int, default=20140801, help="the run's study seed (its validation splits)")
    p.add_argument("--extra-images", type=int, default=18,
                   help="random images added to the training images for the larger truth-trained model")
    p.add_argument("--tight", action="store_true", help="also search the run's own model with a tighter stop")
    p.add_argument("--jobs", type=int, default=1, help="data sets in parallel (one process each)")
    p.add_argument("--out", required=True, help="CSV of every row")
    a = p.parse_args(argv)
    n = len(a.datasets)
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        tables = list(pool.map(one_dataset, [a.run_dir] * n, a.datasets, [a.study_seed] * n,
                               [a.extra_images] * n, [a.tight] * n))
    from fingernail.io.atomic import write_csv

    table = pd.concat(tables, ignore_index=True)
    write_csv(Path(a.out), table)
    means = table.groupby("registration", sort=False)[["vs_oracle", "landmark_median_px"]].mean()
    print("\nmeans over data sets:\n" + means.to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
