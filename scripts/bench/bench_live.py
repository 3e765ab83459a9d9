"""Benchmark of live force prediction (``fingernail-predict``) on a finished data set.

Loads a data set's standard AAM and fitted EigenNail model from a run directory, decodes its
images once (a camera delivers decoded frames), then times
:meth:`fingernail.live.LivePredictor.step` — registration from the previous frame (automatic
initialisation when lost) plus the force prediction — on every frame, one core.

    python scripts/bench/bench_live.py RUN_DIR [--dataset S01/index_white] [--frames 400] [--search-pixels N|all]

Last line: ``live_fps=… ms_median=… ms_p95=… frame=W×H frames=… lost_pct=… force_rms_N=…``
(``live_fps`` from the median time per frame; ``force_rms_N`` against the forces decoded from
pixel (1,1), over the frames with a force).
"""

from __future__ import annotations

import os

from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    from fingernail.io import read_images, read_session
    from fingernail.live import GOOD
    from fingernail.live.cli import LIVE_SEARCH_PIXELS, load_predictor, search_pixels_option

    p = argparse.ArgumentParser(description="Time live registration + force prediction per frame on one core.")
    p.add_argument("run_dir", type=Path, help="a finished study's directory (data/raw and results/)")
    p.add_argument("--dataset", default="S01/index_white", help="subject/finger_led (default S01/index_white)")
    p.add_argument("--variant", default="75_rgb")
    p.add_argument("--frames", type=int, default=400, help="frames timed (the data set's first ones)")
    p.add_argument("--search-pixels", type=search_pixels_option, default=LIVE_SEARCH_PIXELS, metavar="N|all",
                   help=f"the search's lattice, as fingernail-predict's option (default {LIVE_SEARCH_PIXELS})")
    args = p.parse_args(argv)
    cv2.setNumThreads(1)
    res = args.run_dir / "results" / args.dataset
    session = read_session(args.run_dir / "data" / "raw" / args.dataset)
    forces = pd.read_parquet(res / "forces.parquet").iloc[: args.frames]
    images = read_images(session, forces["image"].astype(int).tolist())
    predictor = load_predictor(res, args.variant, "eigennail", search_pixels=args.search_pixels)
    predictor.step(images[0], 0.0)          # warm-up: caches of the AAM's levels
    predictor = load_predictor(res, args.variant, "eigennail", search_pixels=args.search_pixels)
    times, out = [], []
    for k, img in enumerate(images):
        t0 = time.perf_counter()
        out.append(predictor.step(img, k / 30.0))
        times.append(time.perf_counter() - t0)
    ms = 1e3 * np.asarray(times)
    good = np.array([r.quality in GOOD for r in out])
    pred = np.stack([r.force_N for r in out])
    truth = forces[["fx_N", "fy_N", "fz_N"]].to_numpy()
    rms = float(np.sqrt(np.mean((pred[good] - truth[good]) ** 2)))
    h, w = images[0].shape[:2]
    print(f"{args.dataset} {args.variant}: {len(images)} frames {w}×{h}, AAM {predictor.aam.n_pixels} pixels per "
          f"channel, search lattice {predictor.params.registration.fit.max_pixels or 'every pixel'}; first frame "
          f"(automatic initialisation) {ms[0]:.1f} ms; load average "
          f"{os.getloadavg()[0]:.2f}")
    print(f"live_fps={1e3 / np.median(ms):.1f} ms_median={np.median(ms):.2f} ms_p95={np.percentile(ms, 95):.2f} "
          f"frame={w}x{h} frames={len(images)} lost_pct={100 * (1 - good.mean()):.1f} force_rms_N={rms:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
