"""Benchmark: median time of one 1024×768 render on one core.

Last line: ``render_ms_median=<ms> ...``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from fingernail.acquisition.sim import CameraParams, Perfusion, Pose, make_subject, render  # noqa: E402


def main(n: int = 40) -> None:
    cv2.setNumThreads(1)
    cam = CameraParams()
    subj = make_subject(7, "index", camera=cam)
    rng = np.random.default_rng(1)
    forces = rng.uniform([-3, -3, -8], [3, 3, 0], (n, 3))
    perf = Perfusion.initial(subj)
    render(subj, forces[0], perf, Pose(), "white", rng, cam)  # warm-up: static caches, noise bank
    times = []
    for i in range(n):
        perf = perf.advance(forces[i], 0.5)
        pose = Pose(rng.normal(0, 2), rng.normal(0, 2), rng.normal(0, 0.01), 1 + rng.normal(0, 0.005))
        t0 = time.perf_counter()
        render(subj, forces[i], perf, pose, "white", rng, cam, t_s=0.5 * i)
        times.append(time.perf_counter() - t0)
    ms = 1e3 * np.array(times)
    print(f"frames={n} size={cam.frame_width}x{cam.frame_height} threads=1")
    print(f"render_ms_median={np.median(ms):.2f} render_ms_p90={np.percentile(ms, 90):.2f}")


if __name__ == "__main__":
    main()
