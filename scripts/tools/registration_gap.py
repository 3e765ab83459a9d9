"""Where a registration's landmark errors cost force accuracy (simulated sessions only).

For one data set of a finished run, EigenNail's validation RMS (the workflow's splits, the
standard AAM's reference frame) of:

* the registration and the oracle (the true contours resampled like the landmarks);
* the registration's landmarks moved onto the true contours (only its error *along* them left);
* the oracle moved by the registration's error *across* the contours, everywhere and in each
  contour region alone (``fingernail.study.registration_diagnostics.landmark_regions``);
* the oracle shifted by random translations and by independent landmark jitter of a few tenths
  of a pixel (how precise a registration must be for a given loss).

    python scripts/tools/registration_gap.py RUN_DIR --dataset S01/thumb_white [--registration 75_rgb]

Last line: ``registration_N=… oracle_N=… along_only_N=… across_only_N=…``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fingernail.threads import one_blas_thread

one_blas_thread()

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def nearest_on(polyline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The point of ``polyline`` nearest each of ``points``."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(np.einsum("psk,sk->ps", points[:, None] - a[None], ab) /
                np.maximum(np.einsum("sk,sk->s", ab, ab), 1e-12), 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    j = np.linalg.norm(q - points[:, None], axis=2).argmin(axis=1)
    return q[np.arange(len(points)), j]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="EigenNail's error with parts of a registration's landmark error "
                                "put on the oracle, or taken off the registration (simulated sessions).")
    p.add_argument("run_dir", type=Path)
    p.add_argument("--dataset", required=True, help="S01/index_white-style data set with an oracle registration")
    p.add_argument("--registration", default="75_rgb")
    p.add_argument("--study-seed", type=int, default=20140801, help="the study seed of the run (its validation "
                   "splits; default: the default study's)")
    a = p.parse_args(argv)
    from fingernail.aam import AAM
    from fingernail.evaluation.validation import validate
    from fingernail.io.truth import read_truth
    from fingernail.landmarks.table import landmark_points
    from fingernail.models import get_model
    from fingernail.study.registration_diagnostics import LANDMARK_REGIONS, landmark_regions
    from fingernail.study.setting_choice import green_textures, load_dataset

    data = load_dataset(str(a.run_dir), a.dataset, a.study_seed)
    if data.oracle is None or data.truth_dir is None:
        p.error(f"{a.dataset} has no oracle registration or no truth: this tool is for simulated runs")
    res = a.run_dir / "results" / a.dataset
    frame = AAM.load(res / "aam" / "75_rgb.npz").levels[0].frame
    reg = pd.read_parquet(res / "registration" / f"{a.registration}.parquet").set_index("image")
    fitted = np.stack(landmark_points(reg.loc[data.numbers].reset_index(), "landmarks"))
    oracle = data.oracle
    n_finger = int(reg["n_finger"].iloc[0])
    _, contours = read_truth(data.truth_dir)
    pos = pd.Index(contours["image"]).get_indexer(data.numbers)
    on_truth = np.empty_like(fitted)
    for k, i in enumerate(pos):
        nail = np.asarray(contours["nail"][i], np.float64)
        on_truth[k, :n_finger] = nearest_on(np.asarray(contours["finger"][i], np.float64), fitted[k, :n_finger])
        on_truth[k, n_finger:] = nearest_on(np.vstack([nail, nail[:1]]), fitted[k, n_finger:])
    across = fitted - on_truth
    model = get_model("eigennail")

    def eigennail(landmarks: np.ndarray) -> float:
        x = green_textures(data.images, landmarks, frame)
        m = model.make(variance_kept=0.99)
        return validate(m, x, data.forces, data.splits, progress=False, state=m.prepare(x, data.forces)).overall

    rows = {"registration": eigennail(fitted), "oracle": eigennail(oracle), "along_only": eigennail(on_truth),
            "across_only": eigennail(oracle + across)}
    regions = landmark_regions(n_finger, fitted.shape[1] - n_finger)
    for r in LANDMARK_REGIONS:
        lm = oracle.copy()
        lm[:, regions == r] += across[:, regions == r]
        rows[f"across_in_{r.replace(' ', '_')}"] = eigennail(lm)
    rng = np.random.default_rng(3)
    for s in (0.25, 0.5, 1.0):
        rows[f"oracle_translated_{s:g}px"] = eigennail(oracle + rng.normal(0, s, (len(oracle), 1, 2)))
        rows[f"oracle_jittered_{s:g}px"] = eigennail(oracle + rng.normal(0, s, oracle.shape))
    for k, v in rows.items():
        print(f"{a.dataset} {a.registration}: EigenNail RMS with {k.replace('_', ' ')}: {v:.4f} N "
              f"({v / rows['oracle']:.2f} × the oracle's)", flush=True)
    print(" ".join(f"{k}_N={v:.4f}" for k, v in rows.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
