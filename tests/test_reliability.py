"""Reliability of whole runs on a tiny study (config/mini.yaml cut to one subject, both
fingers, the white LED, the standard registration and EigenNail): other seeds complete; a
finger outside a too-tight frame is set aside, counted, never silent; two clean runs give the
same bytes, the second through SLURM; a run killed during simulate_session and during
register_images resumes, with the README's commands, to the same bytes; numba kernels compiled
by two jobs at once into a fresh cache neither fail nor corrupt it."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts" / "tools"))
import compare_artefacts  # noqa: E402

from fingernail.landmarks.sources import NEEDED_FILE  # noqa: E402

PROFILE = REPO / "profiles" / "default"
SEED = 11                  # the shared clean run's study seed (the mini config's is 7)
OTHER_SEEDS = (23,)        # a further seed that must complete at the shipped framing (and 11, 31)
TIGHT_SEED = 31


def tiny_config(path: Path, seed: int, fingers: tuple[str, ...] = ("index", "thumb"), **camera) -> Path:
    cfg = yaml.safe_load((REPO / "config" / "mini.yaml").read_text())
    cfg["study"].update(name="tiny", seed=seed, subjects=["S01"], fingers=list(fingers), leds=["white"])
    cfg["analysis"].update(variants=["75_rgb"], registration_methods=[], variant_models=["eigennail"],
                           models=["eigennail"])
    cfg["simulation"]["camera"].update(camera)
    path.write_text(yaml.safe_dump(cfg))
    return path


SUMMARY = "results/study/summary.parquet"
"""The target: every data set through validation into the study summary (the statistics and
figures after it are the mini study's, tests/test_workflow_e2e.py)."""
TIMED = ("/timing/", "study/timing.parquet")
"""Artefacts holding measured wall times (rule time_models): the only ones that differ
between runs."""


def command(work: Path, config: Path, *extra: str, profile: Path = PROFILE) -> list[str]:
    # the README's command, pointed at a working directory; the workflow profile is named
    # explicitly because Snakemake looks for it relative to the current directory (the
    # target goes before --configfile, which takes several values)
    cores = ["-j2"] if profile == PROFILE else []  # the SLURM profile sets its own job count
    return [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(work),
            "--workflow-profile", str(profile), SUMMARY, "--configfile", str(config), *cores, *extra]


def run(work: Path, config: Path, *extra: str, env: dict | None = None, timeout: float = 900,
        profile: Path = PROFILE) -> str:
    r = subprocess.run(command(work, config, *extra, profile=profile), capture_output=True, text=True,
                       timeout=timeout, env={**os.environ, **(env or {})})
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-6000:]
    return out


def manifest(work: Path) -> dict[str, str]:
    """SHA-256 of the bytes of every artefact but the timed ones (logs and benchmarks live
    outside data/ and results/)."""
    return {path: entry["bytes"] for path, entry in compare_artefacts.manifest(work).items()
            if not any(t in path for t in TIMED)}


NUMBA_CACHE = ".numba_cache"
"""The clean run's own numba cache, in its working directory (outside data/ and results/)."""


@pytest.fixture(scope="module")   # every test of this file that compares bytes reuses it
def clean_run(tmp_path_factory):
    # the numba kernels compiled afresh into an empty cache, by the two simulate_session jobs at once
    work = tmp_path_factory.mktemp("tiny_clean")
    run(work, tiny_config(work / "tiny.yaml", SEED), env={"NUMBA_CACHE_DIR": str(work / NUMBA_CACHE)})
    return work


def summary(work: Path) -> pd.DataFrame:
    return pd.read_parquet(work / "results" / "study" / "summary.parquet")


@pytest.mark.slow
def test_the_clean_run_registers_every_image_and_keeps_no_intermediates(clean_run):
    """… and its two simulate_session jobs, compiling numba's kernels at once into a fresh cache
    (``-j2``), neither failed nor corrupted it: the cache serves a third process without
    recompiling (the bytes of a run with it are the SLURM test's)."""
    cache = clean_run / NUMBA_CACHE
    assert any(cache.rglob("*.nbi")), "the fresh numba cache was not used"
    probe = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300,
                           env={**os.environ, "NUMBA_CACHE_DIR": str(cache)})
    assert probe.returncode == 0, probe.stderr[-3000:]
    assert probe.stdout.split()[-1] == "cached", probe.stdout
    s = summary(clean_run)
    assert len(s) == 2 and (s["n_registered"] == s["n_images"]).all() and (s["n_set_aside"] == 0).all()
    # textures are temporary; the standard AAM stays; the finished run is up to date
    assert not list(clean_run.glob("results/*/*/textures/*.npz"))
    assert (clean_run / "results" / "S01" / "index_white" / "aam" / "75_rgb.npz").is_file()
    assert "Nothing to be done" in run(clean_run, clean_run / "tiny.yaml", "-n")


@pytest.mark.slow
@pytest.mark.parametrize("seed", OTHER_SEEDS)
def test_other_seeds_complete(tmp_path, seed):
    """… and, the finger drawn with fiducial marks, the 2-D-to-3-D registration runs through its
    rule from the session's stereo pair: every image registered, its landmarks nearer the truth
    than the scaled rigid body's."""
    # the thumb is framed and registered in the clean run
    config = tiny_config(tmp_path / "tiny.yaml", seed, fingers=("index",))
    cfg = yaml.safe_load(config.read_text())
    cfg["simulation"]["fiducial_marks"] = True
    cfg["analysis"]["registration_methods"] = ["rigid", "marks_3d"]
    config.write_text(yaml.safe_dump(cfg))
    run(tmp_path, config)
    s = summary(tmp_path)
    assert len(s) == 1 and (s["n_registered"] + s["n_set_aside"] == s["n_images"]).all()
    assert s["eigennail_rms_overall_N"].notna().all()
    res = tmp_path / "results" / "S01" / "index_white"
    marks = pd.read_parquet(res / "registration" / "marks_3d.parquet")
    assert len(marks) == s["n_images"].iloc[0] and marks["converged"].all()
    errors = {name: pd.read_parquet(res / "regerror" / f"{name}.parquet")["landmark_rms_px"].median()
              for name in ("rigid", "marks_3d")}
    assert errors["marks_3d"] < errors["rigid"], errors


def tight_aoi(seed: int, shave_px: int = 7) -> list[int]:
    """An AOI framed too tightly for S01's index finger: the window that just holds the finger
    at rest in the restraint (no reach, no margin), its top edge shaved by ``shave_px``."""
    from fingernail.acquisition.sim import CameraParams, make_subject
    from fingernail.acquisition.sim.framing import Framing, frame_aoi
    from fingernail.seeds import derive_seed

    cam = yaml.safe_load((REPO / "config" / "mini.yaml").read_text())["simulation"]["camera"]
    params = CameraParams.from_config({**cam, "aoi": None})
    subject = make_subject(derive_seed(seed, "S01", "anatomy"), "index", camera=params)
    x0, y0, w, h = frame_aoi(subject, (params.frame_width, params.frame_height),
                             Framing(reach_mm=0.0, margin_mm=0.0, step_px=1)).window
    return [x0, y0 + shave_px, w, h - shave_px]


@pytest.mark.slow
def test_a_finger_leaving_a_too_tight_frame_is_set_aside_counted_and_named(tmp_path):
    """In an AOI that only just holds the finger at rest, the fingertip leaves the frame
    whenever the subject moves the finger distally: the study still completes; those images
    are set aside with their reason, counted in the summary and left out of the textures;
    every set-aside image has its true outline at or beyond the edge, and every image whose
    true outline is well beyond it is set aside — none is registered silently, none vanishes."""
    run(tmp_path, tiny_config(tmp_path / "tiny.yaml", TIGHT_SEED, fingers=("index",), aoi=tight_aoi(TIGHT_SEED)))
    s = summary(tmp_path).iloc[0]
    res = tmp_path / "results" / "S01" / "index_white"
    reg = pd.read_parquet(res / "registration" / "75_rgb.parquet")
    aside = reg[reg["set_aside"]]
    assert 0 < len(aside) == s["n_set_aside"] and s["n_registered"] + s["n_set_aside"] == s["n_images"]
    assert aside["set_aside_reason"].str.startswith("finger outside the frame: ").all()
    regerror = pd.read_parquet(res / "regerror" / "75_rgb.parquet")      # one row per textured image
    assert sorted(regerror["image"].tolist() + aside["image"].tolist()) == reg["image"].tolist()
    w, h = json.loads((tmp_path / "data" / "raw" / "S01" / "index_white" / "session.json").read_text()
                      )["camera"]["aoi"][2:]
    with np.load(tmp_path / "data" / "truth" / "S01" / "index_white" / "contours.npz") as z:
        outline = np.concatenate([z["finger"], z["nail"]], axis=1)
        beyond = dict(zip(z["image"].tolist(), np.maximum(-outline.min(1), outline.max(1) - [w - 1, h - 1]).max(1)))
    set_aside = set(aside["image"].astype(int))
    assert all(beyond[k] > -2.0 for k in set_aside)
    assert all(k in set_aside for k, b in beyond.items() if b > 4.0)
    log = (tmp_path / "logs" / "register_images" / "S01" / "index_white_75_rgb.log").read_text()
    assert f"{len(aside)} of {len(reg)} image(s) set aside" in log


SLURM_PROFILE = REPO / "profiles" / "slurm"
# a one-node test cluster answers at once: poll it every second instead of the profile's 10 s
# (40 s before the first check), which suit a shared cluster's scheduler
SLURM_POLLING = ("--slurm-init-seconds-before-status-checks", "1", "--seconds-between-status-checks", "1")


SLURM_PACKAGES = ("slurm-wlm", "slurm-client", "slurmctld", "slurmd", "munge")


@pytest.fixture
def slurm_cluster():
    """A single-node SLURM cluster on this machine, started (and installed if need be) by the
    project's own script, stopped afterwards. Packages the script installed are removed again:
    with SLURM's commands present but no controller, every Snakemake start waits ≈ 10 s, and
    this file's other tests and the suite's other process go on starting Snakemake (the fixture
    is the test's own, so they are removed as soon as it ends)."""
    import importlib.util

    assert importlib.util.find_spec("snakemake_executor_plugin_slurm") is not None, (
        "the SLURM test needs the executor plugin: pip install -r requirements-slurm.lock (or -e '.[slurm]'), "
        "as the README's test command does")
    installed_before = shutil.which("sbatch") is not None
    start = subprocess.run(["bash", str(REPO / "scripts" / "slurm" / "start_cluster.sh")], capture_output=True,
                           text=True, timeout=900)
    assert start.returncode == 0, start.stdout + start.stderr
    yield start.stdout.strip().splitlines()[-1]
    subprocess.run(["bash", str(REPO / "scripts" / "slurm" / "stop_cluster.sh")], capture_output=True, timeout=120)
    if not installed_before:
        sudo = [] if os.geteuid() == 0 else ["sudo"]
        subprocess.run([*sudo, "apt-get", "remove", "-y", "-qq", *SLURM_PACKAGES], capture_output=True, timeout=300,
                       env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})


@pytest.mark.slow
@pytest.mark.slurm
def test_a_second_clean_run_on_slurm_gives_the_same_bytes(clean_run, slurm_cluster, tmp_path):
    """The index finger's study (one of the clean run's two data sets, the same seed) goes
    through SLURM (profiles/slurm: every rule a SLURM job, with its declared threads, memory and
    run time); it must neither fail nor change a byte of the local run's artefacts of that data
    set, and its study summary row is the clean run's. One data set runs every rule the two do
    (the thumb's differ only in their wildcards), at half the suite's time."""
    work = tmp_path / "again"
    work.mkdir()
    config = tiny_config(work / "tiny.yaml", SEED, fingers=("index",))
    out = run(work, config, *SLURM_POLLING, profile=SLURM_PROFILE, timeout=1200)
    submitted = re.findall(r"Job \d+ has been submitted with SLURM jobid (\d+) \(log: .*/rule_(\w+)/", out)
    rules = {rule for _, rule in submitted}
    assert {"simulate_session", "register_images", "evaluate_registration", "summarize_study"} <= rules, out[-3000:]
    assert "Executing locally" not in out
    # the study's own files summarise one data set here, two in the clean run
    first = {p: b for p, b in manifest(clean_run).items() if "/S01/index_white/" in p}
    second = {p: b for p, b in manifest(work).items() if not p.startswith("results/study/")}
    assert sorted(first) == sorted(second)
    differ = sorted(p for p in first if first[p] != second[p])
    assert differ == [], differ
    index_row = summary(clean_run).query("finger == 'index'").reset_index(drop=True)
    pd.testing.assert_frame_equal(summary(work), index_row)


# runs the rig (its tick and bookkeeping kernels) and counts numba's cache hits and misses
PROBE = """
from numba.core.dispatcher import Dispatcher
import fingernail.acquisition.sim.kernels as k, fingernail.acquisition.trajectory as t
from fingernail.acquisition.sim.session import SessionConfig, run_rig_only
run_rig_only(SessionConfig(subject="S01", finger="index", led="white", study_seed=1, grid_density="coarse"))
used = [d for m in (k, t) for d in vars(m).values() if isinstance(d, Dispatcher) and d.signatures]
hits = sum(sum(d.stats.cache_hits.values()) for d in used)
misses = sum(sum(d.stats.cache_misses.values()) for d in used)
print(len(used), hits, misses, "cached" if used and hits and not misses else "compiled")
"""


def kill_when(work: Path, config: Path, ready, timeout: float = 600) -> bool:
    """Start the README command and SIGKILL its whole process group as soon as ``ready()``
    (a power cut: no handler runs). False if the run ended first."""
    p = subprocess.Popen(command(work, config), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < timeout:
        if ready():
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            return True
        time.sleep(0.05)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGKILL)
    return False


@pytest.mark.slow
def test_a_run_killed_during_simulation_and_registration_resumes_to_the_same_bytes(clean_run, tmp_path):
    """Killed twice and resumed, the index finger's study (one of the clean run's two data sets,
    the same seed) ends with every artefact of that data set byte-identical to the clean run's,
    and its study summary row equal."""
    work = tmp_path / "killed"
    work.mkdir()
    config = tiny_config(work / "tiny.yaml", SEED, fingers=("index",))
    images = work / "data" / "raw" / "S01" / "index_white" / "images"
    # killed with a session half written: some of its images on disk, session.json not yet
    assert kill_when(work, config, lambda: len(list(images.glob("*.png"))) >= 20)
    assert not (images.parent / "session.json").exists()
    # the README: after a crash, unlock, then the same command (the profile reruns incomplete jobs)
    run(work, config, "--unlock")
    reg_log = work / "logs" / "register_images" / "S01"
    assert kill_when(work, config, lambda: any(reg_log.glob("*.log")) and time.sleep(0.5) is None)
    run(work, config, "--unlock")
    run(work, config)
    # the study's own files summarise one data set here, two in the clean run
    first = {p: b for p, b in manifest(clean_run).items() if "/S01/index_white/" in p}
    resumed = {p: b for p, b in manifest(work).items() if not p.startswith("results/study/")}
    assert sorted(first) == sorted(resumed)
    differ = sorted(p for p in first if first[p] != resumed[p])
    assert differ == [], differ
    index_row = summary(clean_run).query("finger == 'index'").reset_index(drop=True)
    pd.testing.assert_frame_equal(summary(work), index_row)


@pytest.mark.slow
def test_recorded_sessions_name_the_images_to_annotate_then_complete_without_truth(clean_run, tmp_path):
    """data_source: recorded, no truth, no annotations: the run stops naming exactly the
    training images to click and where; with those files written (by a person; here by the
    simulated annotator from the first run's truth) it completes and never reads a truth."""
    import re
    import shutil

    from fingernail.io import annotation_path, image_name, write_annotation
    from fingernail.landmarks.sources import AnnotationSource

    session = Path("data") / "raw" / "S01" / "index_white"
    shutil.copytree(clean_run / session, tmp_path / session)
    assert not (tmp_path / "data" / "truth").exists()
    config = tiny_config(tmp_path / "recorded.yaml", SEED, fingers=("index",))
    cfg = yaml.safe_load(config.read_text())
    cfg["data_source"] = "recorded"
    cfg["analysis"]["simulated_annotator"] = False
    config.write_text(yaml.safe_dump(cfg))
    clicker = AnnotationSource.for_session(clean_run / session, clean_run / "data" / "truth" / "S01" / "index_white",
                                           True, SEED)
    asked: list[list[str]] = []
    for _ in range(4):
        r = subprocess.run(command(tmp_path, config), capture_output=True, text=True, timeout=900)
        if r.returncode == 0:
            break
        out = r.stdout + r.stderr
        line = next((l for l in out.splitlines() if "need hand-clicked contours" in l), None)
        assert line is not None, out[-4000:]
        assert f"{(session / 'annotations').as_posix()}: " in line and "Traceback" not in out
        asked.append(line.split("need hand-clicked contours: ")[1].split(". Write one")[0].split(", "))
        assert all(re.fullmatch(r"\d{6}\.png", name) for name in asked[-1]), line
        # the same list is left for fingernail-annotate's default
        needed = json.loads((tmp_path / "results" / "S01" / "index_white" / NEEDED_FILE).read_text())
        assert needed["images"] == asked[-1], needed
        for name in asked[-1]:
            a, _ = clicker.get(int(name[:6]))
            write_annotation(annotation_path(tmp_path / session, image_name(int(name[:6]))), a)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    training = pd.read_parquet(tmp_path / "results" / "S01" / "index_white" / "training.parquet")
    assert sorted(asked[0]) == sorted(f"{k:06d}.png" for k in training.loc[training["chosen"], "image"])
    assert not (tmp_path / "data" / "truth").exists()
    s = summary(tmp_path)
    assert len(s) == 1 and s["eigennail_rms_overall_N"].notna().all() and s["n_registered"].iloc[0] > 0
    sources = json.loads((tmp_path / "results" / "S01" / "index_white" / "annotations" / "sources.json").read_text())
    assert set(sources.values()) == {"session"}
