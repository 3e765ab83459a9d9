"""Benchmark: median time of one 1024×768 render on one core.

The default camera (tissue optics, contact blanching, specular highlights); ``--colour fixed``,
``--blanching drawn`` and ``--no-glare`` give the earlier camera's settings, ``--placement`` a new
placement per frame. Last line: ``render_ms_median=<ms> ...``.
"""

from __future__ import annotations


from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import argparse  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from fingernail.acquisition.sim import (CameraParams, Perfusion, FingerPose, SubjectParams, make_subject,  # noqa: E402
                                        render)
from fingernail.acquisition.sim.placement import PlacementParams, draw_placement  # noqa: E402


def main(n: int = 40, colour: str = "spectral", placement: bool = False, glare: bool = True,
         blanching: str = "contact") -> None:
    cv2.setNumThreads(1)
    cam = CameraParams(glare=glare)
    subj = make_subject(7, "index", SubjectParams(spectral_colour=colour == "spectral", blanching=blanching),
                        camera=cam)
    places = PlacementParams(enabled=placement)
    rng = np.random.default_rng(1)
    forces = rng.uniform([-3, -3, -8], [3, 3, 0], (n, 3))
    perf = Perfusion.initial(subj)
    render(subj, forces[0], perf, FingerPose(), "white", rng, cam)  # warm-up: static caches, noise bank
    times = []
    for i in range(n):
        perf = perf.advance(forces[i], 0.5)
        pose = FingerPose(rng.normal(0, 2), rng.normal(0, 2), rng.normal(0, 0.01), 1 + rng.normal(0, 0.005))
        placed = draw_placement(rng, places, subj.px_per_mm, subj.ref_angle_rad)
        t0 = time.perf_counter()
        render(subj, forces[i], perf, pose, "white", rng, cam, t_s=0.5 * i, placement=placed)
        times.append(time.perf_counter() - t0)
    ms = 1e3 * np.array(times)
    print(f"frames={n} size={cam.frame_width}x{cam.frame_height} threads=1 colour={colour} "
          f"placement={placement} glare={glare} blanching={blanching}")
    print(f"render_ms_median={np.median(ms):.2f} render_ms_p90={np.percentile(ms, 90):.2f}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="Median time of one simulated-camera render on one core.")
    ap.add_argument("--frames", type=int, default=40, help="frames timed")
    ap.add_argument("--colour", choices=["fixed", "spectral"], default="spectral", help="the finger's colour model")
    ap.add_argument("--placement", action="store_true", help="a new placement for every frame")
    ap.add_argument("--glare", action=argparse.BooleanOptionalAction, default=True,
                    help="specular highlights (on by default)")
    ap.add_argument("--blanching", choices=["drawn", "contact"], default="contact", help="where the force moves blood")
    a = ap.parse_args()
    main(a.frames, a.colour, a.placement, a.glare, a.blanching)
