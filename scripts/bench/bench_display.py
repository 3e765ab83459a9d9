"""Benchmark of the subject display's live rate: frames per second a page receives.

Runs a simulated session (maglev or fixed sensor) paced to real time with its display served,
for ``--seconds`` of wall time, and counts the frames a server-sent-events client receives —
Python's (the stream) and, with ``--browser``, what headless Chromium draws
(``window.fingernailDisplay.drawn``). The session itself is stopped after the time (nothing is
kept: it writes into a temporary directory).

    python scripts/bench/bench_display.py [--rig maglev|fixed_sensor] [--seconds 10] [--browser]

Last line: ``stream_fps=… drawn_fps=… (or nan) frames_published=… rig=…``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
import urllib.request
from pathlib import Path


class _Stop(Exception):
    """Raised inside the session's thread to end it after the benchmark's time."""


def main(argv: list[str] | None = None) -> int:
    from fingernail.acquisition.sim import CameraParams
    from fingernail.acquisition.sim.session import SessionConfig, run_session
    from fingernail.display import DisplayFeed, SessionDisplay, serving

    p = argparse.ArgumentParser(description="Frames per second the subject display's page receives, in real time.")
    p.add_argument("--rig", choices=("maglev", "fixed_sensor"), default="maglev")
    p.add_argument("--seconds", type=float, default=10.0, help="wall time measured (default 10)")
    p.add_argument("--browser", action="store_true", help="also count what headless Chromium draws")
    args = p.parse_args(argv)

    stop = threading.Event()

    class Bounded(SessionDisplay):
        def _publish(self, **changes) -> None:
            if stop.is_set():
                raise _Stop
            super()._publish(**changes)

    feed = DisplayFeed()
    display = Bounded(feed, speed=1.0)
    cam = CameraParams(frame_width=320, frame_height=240, aoi=(64, 48, 192, 144), finger_scale=0.375, bits=8)
    cfg = SessionConfig("S01", "index", "white", 1, grid_density="coarse", camera=cam, rig_kind=args.rig)
    received: list[float] = []
    drawn = float("nan")
    with tempfile.TemporaryDirectory() as tmp, serving(feed) as server:
        def run() -> None:
            try:
                run_session(cfg, Path(tmp) / "raw", Path(tmp) / "truth", display=display)
            except _Stop:
                pass

        def listen() -> None:
            with urllib.request.urlopen(server.url + "events", timeout=30) as r:
                for line in r:
                    if line.startswith(b"data: "):
                        received.append(time.perf_counter())
                        if json.loads(line[6:])["status"] == "done" or stop.is_set():
                            return

        driver = None
        if args.browser:
            from selenium import webdriver
            from selenium.webdriver.chrome.service import Service

            opts = webdriver.ChromeOptions()
            opts.binary_location = "/usr/bin/chromium"
            for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
                opts.add_argument(flag)
            driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
            driver.get(server.url)
        runner, listener = threading.Thread(target=run), threading.Thread(target=listen, daemon=True)
        runner.start()
        listener.start()
        time.sleep(2.0)                      # the first trajectory is under way
        n0, t0 = len(received), time.perf_counter()
        d0 = driver.execute_script("return window.fingernailDisplay.drawn;") if driver else 0
        time.sleep(args.seconds)
        n1, t1 = len(received), time.perf_counter()
        if driver:
            drawn = (driver.execute_script("return window.fingernailDisplay.drawn;") - d0) / (t1 - t0)
            driver.quit()
        stop.set()
        runner.join()
    print(f"stream_fps={(n1 - n0) / (t1 - t0):.1f} drawn_fps={drawn:.1f} frames_published={display.frame.seq} "
          f"rig={args.rig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
