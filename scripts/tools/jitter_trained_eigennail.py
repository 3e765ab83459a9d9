"""EigenNail trained to ignore small registration errors (a measurement on a finished run).

For one data set, EigenNail's validation RMS (the workflow's splits, the standard AAM's reference
frame, green textures) when each split's training images are joined by copies of themselves
sampled at jittered landmarks: every landmark moved by its own Gaussian offset
(``--landmark-px``) and every copy shifted as a whole (``--shift-px``), with the image's own
force. The held-out images are predicted from their textures as registered. The regression then
learns that the texture changes a misregistration makes carry no force. With ``--oracle`` (a
simulated run) the same for the true contours.

No force or truth enters the registration, so a lab can choose the jitter by the validation error.

    python scripts/tools/jitter_trained_eigennail.py RUN_DIR --dataset S01/thumb_white --copies 2 \\
        --landmark-px 0.3 --shift-px 0.3 --splits 20 --oracle
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from fingernail.threads import one_blas_thread

one_blas_thread()

import numpy as np  # noqa: E402


def rms_over_splits(textures: np.ndarray, copies: list[np.ndarray], forces: np.ndarray,
                    splits: np.ndarray) -> float:
    """EigenNail's validation RMS over ``splits`` (True = held out), the training rows of each
    split joined by the same rows of every array of ``copies``; pooled over the three directions
    of each image's mean error, as the workflow's ``rms_overall_N``.

    One Gram matrix of the images and all their copies serves every split
    (:meth:`fingernail.models.eigennail.EigenNail.fit_predict`, equal to refitting on the joined
    rows up to rounding): a split's training rows are its images' and their copies'.
    """
    from fingernail.models import get_model

    n = len(textures)
    model = get_model("eigennail").make(variance_kept=0.99)
    gram = model.prepare(np.vstack([textures, *copies]))
    err_sum, count = np.zeros_like(forces), np.zeros(n)
    for held_out in splits:
        train, test = np.flatnonzero(~held_out), np.flatnonzero(held_out)
        rows = np.concatenate([train + n * c for c in range(1 + len(copies))])
        predicted = model.fit_predict(gram, rows, test, np.vstack([forces[train]] * (1 + len(copies))))
        err_sum[test] += predicted - forces[test]
        count[test] += 1
    seen = count > 0
    return float(np.sqrt(np.mean((err_sum[seen] / count[seen][:, None]) ** 2)))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="EigenNail's validation error when its training images are joined "
                                "by copies sampled at jittered landmarks.")
    p.add_argument("run_dir", type=Path, help="a workflow run directory with the data set's standard registration")
    p.add_argument("--dataset", required=True, help="S01/index_white-style data set")
    p.add_argument("--study-seed", type=int, default=20140801, help="the run's study seed (its validation splits)")
    p.add_argument("--copies", type=int, default=2, help="jittered copies of each training image")
    p.add_argument("--landmark-px", type=float, default=0.3, help="SD of each landmark's own offset [px]")
    p.add_argument("--shift-px", type=float, default=0.3, help="SD of each copy's shift as a whole [px]")
    p.add_argument("--splits", type=int, default=100, help="the first this many of the workflow's splits")
    p.add_argument("--seed", type=int, default=11, help="seed of the jitter")
    p.add_argument("--oracle", action="store_true", help="also the oracle's registration (simulated runs)")
    a = p.parse_args(argv)
    from fingernail.study.setting_choice import green_textures, load_dataset, workflow_registration

    data = load_dataset(str(a.run_dir), a.dataset, a.study_seed)
    landmarks, model = workflow_registration(str(a.run_dir), data)
    frame = model.levels[0].frame
    registrations = {"registration": landmarks}
    if a.oracle:
        if data.oracle is None:
            p.error(f"{a.dataset} has no oracle registration: --oracle is for simulated runs")
        registrations["oracle"] = data.oracle
    rng = np.random.default_rng(a.seed)

    def textures(landmarks: np.ndarray) -> np.ndarray:
        return green_textures(data.images, landmarks, frame)

    splits = data.splits[:a.splits]
    for name, landmarks in registrations.items():
        plain = textures(landmarks)
        jittered = [textures(landmarks + rng.normal(0, a.landmark_px, landmarks.shape)
                             + rng.normal(0, a.shift_px, (len(landmarks), 1, 2))) for _ in range(a.copies)]
        for label, copies in (("as registered", []), (f"with {a.copies} jittered copies", jittered)):
            t = time.perf_counter()
            rms = rms_over_splits(plain, copies, data.forces, splits)
            print(f"{a.dataset} {name}: EigenNail trained {label}: {rms:.4f} N over {len(splits)} splits "
                  f"({time.perf_counter() - t:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
