"""Shared fixtures: a small, hand-made session in the data contract (no simulator needed)."""

from __future__ import annotations


# one BLAS thread per process: the suite runs on 2 cores and multithreaded BLAS in small
# problems mostly contends (it must be set before numpy is imported)
from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import os  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from fingernail.io import (  # noqa: E402
    LOG_COLUMNS, Session, SessionId, encode_force, image_name, raw_dir,
                           write_image, write_session, write_trajectory_log)
from fingernail.io.session import REGION_ORDER_LENGTH  # noqa: E402



LONGEST_FILES = ("test_workflow_e2e.py", "test_reliability.py", "test_bad_input.py", "test_workflow_config.py",
                 "test_display.py", "test_sensitivity.py", "test_annotator.py", "test_identification.py")
"""The suite's longest files, longest first (measured with ``--durations``: 560, 400, 90, 70, 50,
30, 30 and 25 s on 2 cores). The first two start at once, one in each process: the mini
study's shared run (≈ 7 min) and the tiny study's runs, whose SLURM test mostly waits on the
cluster's polling (≈ 2.5 min) while the mini study keeps both cores busy."""


def pytest_collection_modifyitems(config, items):
    """Order the files for the two processes: the longest first (:data:`LONGEST_FILES`), then
    the rest, so that the suite ends on short files and neither process waits long for the other.

    Each file runs whole in one process (``--dist loadfile``) and the files are handed out in
    this order (``--no-loadscope-reorder``: xdist's default orders them by number of tests,
    which started the reliability file late and ended the suite on it, one process idle).
    Within the reliability file the SLURM test comes right after the shared clean run: the
    cluster it starts installs SLURM's commands, and while they exist without a controller
    every Snakemake start waits ≈ 10 s (the executor plugin asks ``scontrol`` at import), so
    the test removes them again before the file's other runs start."""

    def rank(item):
        name = item.path.name
        file_rank = LONGEST_FILES.index(name) if name in LONGEST_FILES else len(LONGEST_FILES)
        return file_rank, item.get_closest_marker("slurm") is None

    items.sort(key=rank)   # stable: the tests of a file keep their order otherwise


YIELDING_NICENESS = 5
"""The niceness of every suite process but the mini study's (parallel runs only)."""


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """In a parallel run, a process turns nicer before its first test outside the end-to-end
    file, and its workflow runs with it: the mini study's run is the suite's longest chain of
    work, and wherever it has two jobs ready the other processes yield it the cores, while
    they fill the cores it leaves idle (one job ready, or the study's final sequential steps).
    The process that starts with the end-to-end file keeps its priority until that file is done."""
    if os.environ.get("PYTEST_XDIST_WORKER") and item.path.name != "test_workflow_e2e.py":
        now = os.nice(0)
        if now < YIELDING_NICENESS:
            os.nice(YIELDING_NICENESS - now)


ROWS_PER_TRAJECTORY = 40
IMAGE_SIZE = (32, 24)  # (w, h)


def region_order(rng: np.random.Generator) -> str:
    digits = np.repeat(np.arange(1, 10), 3)
    return "".join(map(str, rng.permutation(digits)))


def write_fixture_session(data_root: Path, sid: SessionId, seed: int = 0,
                          images_per_trajectory: int = 2, bits: int = 8) -> Session:
    """Write a tiny but complete session: session.json, 27 logs, images with encoded forces."""
    rng = np.random.default_rng(seed)
    d = raw_dir(data_root, sid)
    order = region_order(rng)
    number = 0
    w, h = IMAGE_SIZE
    dtype = np.uint8 if bits == 8 else np.uint16
    for k in range(1, REGION_ORDER_LENGTH + 1):
        n = ROWS_PER_TRAJECTORY
        cols = {c: rng.normal(0, 0.1, n) for c in LOG_COLUMNS}
        cols["t_s"] = (k - 1) * n / 1000 + np.arange(n) / 1000
        force = rng.uniform(-3, 3, (n, 3))
        cols["fs_x_N"], cols["fs_y_N"], cols["fs_z_N"] = force.T
        cols["capture"] = np.zeros(n, np.int64)
        cols["event"] = np.zeros(n, np.int64)
        for j in range(images_per_trajectory):
            row = (j + 1) * n // (images_per_trajectory + 1)
            number += 1
            cols["capture"][row] = number
            # the rig encodes the logged sensor force (rounded as the log stores it)
            f = np.round(force[row], 5)
            img = rng.integers(0, 2**bits, (h, w, 3)).astype(dtype)
            write_image(d / "images" / image_name(number), encode_force(img, f, bits))
        write_trajectory_log(d / "logs" / f"traj_{k:02d}.txt",
                             {"trajectory": k, "region": order[k - 1], "visit": 1}, cols)
    s = Session(subject=sid.subject, finger=sid.finger, led=sid.led, grid="cartesian",
                region_order=order, n_images=number, bits=bits,
                camera={"frame_width": w, "frame_height": h, "aoi": [0, 0, w, h]},
                rig={}, software_version="test", start_time="2014-01-01T00:00:00", faults=[],
                simulated=False)
    write_session(d, s)
    s.path = d
    return s


@pytest.fixture
def fixture_session(tmp_path: Path) -> Session:
    return write_fixture_session(tmp_path / "data", SessionId("S01", "index", "white"))


# Debian's chromium driven by selenium: the annotation page's and the subject display's tests
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


@pytest.fixture
def browser():
    if os.environ.get("FINGERNAIL_SKIP_BROWSER") == "1":
        pytest.skip("FINGERNAIL_SKIP_BROWSER=1")
    assert Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists(), (
        "the browser test needs Debian's chromium and chromium-driver (apt-get install chromium "
        "chromium-driver; .ci/run installs them); FINGERNAIL_SKIP_BROWSER=1 skips it")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", "--window-size=1500,950"):
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()
