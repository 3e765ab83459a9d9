"""Benchmark of the simulated rig: one default-study session, end to end.

Runs one session of the default study's camera (paper-scale finger in a 512×384 AOI of
the 1024×768 frame, full grid, 8-bit) into a temporary directory, rendering and PNG
writing included, on one core, and prints

    realtime_factor = simulated session time (timeline incl. rests and resets) / wall time
    cpu_realtime_factor = the same over the process's CPU time (less sensitive to a loaded machine)
    active_factor   = time the rig ran trajectories / wall time

The compiled kernels (numba) are cached on disk; the first run after a fresh checkout or a
change to one of them compiles it as well (≈ 20 s in all), so measure the second run.

Usage: python scripts/bench/bench_rig.py [--grid cartesian|cylindrical] [--finger index|thumb] [--seed N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import cv2  # noqa: E402

from fingernail.acquisition.grids import GRID_DENSITIES  # noqa: E402
from fingernail.acquisition.sim.session import SessionConfig, default_camera, run_session  # noqa: E402
from fingernail.vocab import FINGERS, GRID_TYPES  # noqa: E402

cv2.setNumThreads(1)


def _du(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="cartesian", choices=GRID_TYPES)
    ap.add_argument("--finger", default="index", choices=FINGERS)
    ap.add_argument("--density", default="full", choices=tuple(GRID_DENSITIES))
    ap.add_argument("--bits", type=int, default=8, choices=(8, 16), help="image bit depth")
    ap.add_argument("--seed", type=int, default=20140801)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        cfg = SessionConfig("S01", a.finger, "white", a.seed, grid=a.grid, grid_density=a.density,
                            camera=replace(default_camera(), bits=a.bits))
        s = run_session(cfg, Path(tmp) / "raw", Path(tmp) / "truth")
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        size = _du(Path(tmp))
    n = s.session.n_images
    print(f"session {s.session.id} grid={s.session.grid} images={n} faults={len(s.session.faults)}")
    render = s.wall_render_s - s.wall_write_s
    print(f"simulated_s={s.simulated_s:.1f} active_s={s.active_s:.1f} wall_s={wall:.1f} cpu_s={cpu:.1f} "
          f"physics_s={s.wall_physics_s:.1f} render_s={render:.1f} write_s={s.wall_write_s:.1f} "
          f"render_ms_per_image={1e3 * render / max(n, 1):.1f} write_ms_per_image={1e3 * s.wall_write_s / max(n, 1):.1f} "
          f"disk_MB={size / 1e6:.1f} load_avg_1min={os.getloadavg()[0]:.1f}")
    print(f"realtime_factor={s.simulated_s / wall:.1f} cpu_realtime_factor={s.simulated_s / cpu:.1f} "
          f"active_factor={s.active_s / wall:.1f} physics_only_factor={s.active_s / s.wall_physics_s:.1f}")


if __name__ == "__main__":
    main()
