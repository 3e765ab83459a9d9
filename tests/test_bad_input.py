"""Bad input, driven through the workflow: each case stops the run with one clear line naming
the file (and line or image) and the problem, exits non-zero, leaves no output of the rule that
met it, and shows no traceback (a data error is the user's to fix, not a bug)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from fingernail.io import SessionId

REPO = Path(__file__).resolve().parents[1]
SESSION = "data/raw/S01/index_white"
LOG_TARGET = "results/S01/index_white/log.parquet"
FORCES_TARGET = "results/S01/index_white/forces.parquet"


def _study(tmp_path: Path) -> Path:
    from conftest import write_fixture_session

    write_fixture_session(tmp_path / "data", SessionId("S01", "index", "white"), images_per_trajectory=1)
    cfg = tmp_path / "study.yaml"
    cfg.write_text(yaml.safe_dump({"study": {"seed": 1, "subjects": ["S01"], "fingers": ["index"], "leds": ["white"]},
                                   "data_source": "recorded"}))
    return cfg


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _edit_log(k: int, edit):
    def f(root: Path) -> None:
        p = root / SESSION / "logs" / f"traj_{k:02d}.txt"
        lines = _lines(p)
        first = next(i for i, l in enumerate(lines) if not l.startswith("#")) + 1      # first data row
        p.write_text("\n".join(edit(lines, first)) + "\n")
    return f


def _set_field(k: int, row: int, col: int, value: str):
    def edit(lines, first):
        f = lines[first + row].split("\t")
        f[col] = value
        lines[first + row] = "\t".join(f)
        return lines
    return _edit_log(k, edit)


def _truncate_mid_row(root: Path) -> None:
    p = root / SESSION / "logs" / "traj_05.txt"
    data = p.read_bytes()
    p.write_bytes(data[: len(data) - 25])


def _cut_row(lines, first):
    lines[first + 10] = lines[first + 10][: len(lines[first + 10]) // 2]
    return lines


def _extra_field(lines, first):
    lines[first + 3] += "\t1.0"
    return lines


def _drop_header_column(lines, first):
    h = lines[first - 1].split("\t")
    lines[first - 1] = "\t".join(h[:-1])
    return lines


def _rename_header_column(lines, first):
    lines[first - 1] = lines[first - 1].replace("fs_x_N", "fx_N")
    return lines


def _time_backwards(lines, first):
    a, b = lines[first + 6].split("\t"), lines[first + 7].split("\t")
    a[0], b[0] = b[0], a[0]
    lines[first + 6], lines[first + 7] = "\t".join(a), "\t".join(b)
    return lines


def _empty_log(root: Path) -> None:
    (root / SESSION / "logs" / "traj_09.txt").write_text("")


def _image(n: int) -> str:
    return f"{SESSION}/images/{n:06d}.png"


def _truncate_png(root: Path) -> None:
    p = root / _image(3)
    p.write_bytes(p.read_bytes()[:60])


def _not_png(root: Path) -> None:
    (root / _image(4)).write_text("this is not an image\n")


def _rewrite_image(n: int, change):
    def f(root: Path) -> None:
        p = root / _image(n)
        img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(p), change(img))
    return f


def _empty_image(root: Path) -> None:
    (root / _image(8)).write_bytes(b"")


def _huge_image(root: Path) -> None:
    """A header declaring 60000×60000 px, with a text chunk so that OpenCV reads it (its own
    assertion on the size used to end the run with a traceback)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))

    p = root / _image(9)
    data = p.read_bytes()
    p.write_bytes(data[:8] + chunk(b"IHDR", struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0))
                  + chunk(b"tEXt", b"Comment\0damaged") + data[33:])


def _jpeg_image(root: Path) -> None:
    p = root / _image(10)
    p.write_bytes(cv2.imencode(".jpg", cv2.imread(str(p), cv2.IMREAD_UNCHANGED))[1].tobytes())


def _extra_image(root: Path) -> None:
    src = root / _image(1)
    (root / _image(28)).write_bytes(src.read_bytes())


def _edit_session(change):
    def f(root: Path) -> None:
        p = root / SESSION / "session.json"
        d = json.loads(p.read_text())
        change(d)
        p.write_text(json.dumps(d))
    return f


def _huge_number(root: Path) -> None:
    p = root / SESSION / "session.json"
    d = json.loads(p.read_text())
    p.write_text(json.dumps(d).replace(f'"n_images": {d["n_images"]}', '"n_images": ' + "9" * 5000))


def _region_order(d):
    d["region_order"] = d["region_order"][:-1] + "0"


def _edit_config(change):
    def f(root: Path) -> None:
        p = root / "study.yaml"
        d = yaml.safe_load(p.read_text())
        change(d)
        p.write_text(yaml.safe_dump(d))
    return f


ANNOTATIONS_TARGET = "results/S01/index_white/annotations"
GOOD_FINGER = [[2, 23], [2, 5], [16, 1], [30, 5], [30, 23]]          # the fixture's images are 32×24
GOOD_NAIL = [[10, 8], [22, 8], [22, 16], [10, 16]]


@pytest.fixture(scope="module")
def trained_study(tmp_path_factory) -> Path:
    """The fixture study run up to its training-image choice, once for every annotation case
    (each case copies it: the workflow's run up to there is the same for all)."""
    root = tmp_path_factory.mktemp("trained")
    _study(root)
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(root),
                        "results/S01/index_white/training.parquet", "-j1", "--configfile", str(root / "study.yaml")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return root


def _annotate(bad: dict | str | None = None, bad_image: int | None = None):
    """Hand-clicked contours for every training image, one of them replaced by ``bad`` (the
    study at ``root`` is a copy of :func:`trained_study`)."""
    def f(root: Path) -> None:
        import pandas as pd
        numbers = pd.read_parquet(root / "results/S01/index_white/training.parquet")["image"].tolist()
        d = root / SESSION / "annotations"
        d.mkdir(exist_ok=True)
        for n in numbers:
            (d / f"{n:06d}.json").write_text(json.dumps({"image": f"{n:06d}.png", "finger": GOOD_FINGER,
                                                         "nail": GOOD_NAIL, "annotator": "test"}))
        n = bad_image or numbers[0]
        if bad is not None:
            (d / f"{n:06d}.json").write_text(bad if isinstance(bad, str) else
                                             json.dumps({"image": f"{n:06d}.png", "annotator": "test", **bad}))
    return f


# (id, target, mutate, the file named, the problem's words)
CASES = [
    ("log truncated mid-row", LOG_TARGET, _truncate_mid_row, "logs/traj_05.txt", "last line is truncated"),
    ("log row cut short", LOG_TARGET, _edit_log(6, _cut_row), "logs/traj_06.txt, line", "tab-separated fields"),
    ("non-numeric field", LOG_TARGET, _set_field(7, 4, 14, "abc"), "logs/traj_07.txt, line", "abc"),
    ("NaN in a field", LOG_TARGET, _set_field(8, 5, 14, "nan"), "logs/traj_08.txt, line", "finite number"),
    ("inf in a field", LOG_TARGET, _set_field(10, 2, 3, "inf"), "logs/traj_10.txt, line", "finite number"),
    ("extra column in a row", LOG_TARGET, _edit_log(11, _extra_field), "logs/traj_11.txt, line", "fields"),
    ("missing column in the header", LOG_TARGET, _edit_log(12, _drop_header_column), "logs/traj_12.txt", "header"),
    ("header differing between trajectories", LOG_TARGET, _edit_log(13, _rename_header_column), "logs/traj_13.txt",
     "header"),
    ("time not increasing", LOG_TARGET, _edit_log(14, _time_backwards), "logs/traj_14.txt, line", "does not increase"),
    ("empty log file", LOG_TARGET, _empty_log, "logs/traj_09.txt", "empty"),
    ("log region out of range", LOG_TARGET,
     _edit_log(16, lambda lines, first: [("# region: 300" if l.startswith("# region:") else l) for l in lines]),
     "logs/traj_16.txt", "'region' must be 1–9"),
    # Snakemake itself meets this one, before any rule runs: its message names the file on the next line
    ("missing trajectory file", LOG_TARGET, lambda r: (r / SESSION / "logs" / "traj_15.txt").unlink(),
     "logs/traj_15.txt", "Missing input files"),
    ("truncated PNG", FORCES_TARGET, _truncate_png, "images/000003.png", "cannot be decoded"),
    ("not a PNG", FORCES_TARGET, _not_png, "images/000004.png", "cannot be decoded"),
    ("empty image file", FORCES_TARGET, _empty_image, "images/000008.png", "image file is empty"),
    ("image declaring a huge size", FORCES_TARGET, _huge_image, "images/000009.png", "declares 60000×60000 px"),
    ("JPEG named .png", FORCES_TARGET, _jpeg_image, "images/000010.png", "a JPEG file, not a PNG"),
    ("image of the wrong size", FORCES_TARGET, _rewrite_image(5, lambda im: im[:-2]), "images/000005.png",
     "session.json says"),
    ("image of the wrong bit depth", FORCES_TARGET, _rewrite_image(6, lambda im: im.astype(np.uint16) * 257),
     "images/000006.png", "-bit"),
    ("grey instead of RGB", FORCES_TARGET, _rewrite_image(7, lambda im: im[..., 0]), "images/000007.png",
     "3-channel"),
    ("more images than session.json says", FORCES_TARGET, _extra_image, "images", "not counted in session.json"),
    ("session.json missing a key", LOG_TARGET, _edit_session(lambda d: d.pop("grid")), "session.json", "missing key"),
    ("session.json wrong type", LOG_TARGET, _edit_session(lambda d: d.__setitem__("n_images", "27")), "session.json",
     "n_images"),
    ("unknown finger", LOG_TARGET, _edit_session(lambda d: d.__setitem__("finger", "middle")), "session.json",
     "middle"),
    ("region order malformed", LOG_TARGET, _edit_session(_region_order), "session.json", "region"),
    ("session.json with a 5000-digit number", LOG_TARGET, _huge_number, "session.json", "more than 4300 digits"),
    ("annotation malformed JSON", ANNOTATIONS_TARGET, _annotate('{"image": "0000'), "annotations/0000", "JSON"),
    ("annotation with too few points", ANNOTATIONS_TARGET, _annotate({"finger": GOOD_FINGER[:3], "nail": GOOD_NAIL}),
     "annotations/0000", "at least 4"),
    ("annotation with a coordinate beyond float", ANNOTATIONS_TARGET,
     _annotate({"finger": [[10 ** 400, 23]] + GOOD_FINGER[1:], "nail": GOOD_NAIL}), "annotations/0000", "too large"),
    ("annotation with a self-intersecting nail", ANNOTATIONS_TARGET,
     _annotate({"finger": GOOD_FINGER, "nail": [[10, 8], [22, 16], [22, 8], [10, 16]]}), "annotations/0000",
     "intersects itself"),
    ("annotation with points outside the image", ANNOTATIONS_TARGET,
     _annotate({"finger": GOOD_FINGER[:-1] + [[45, 23]], "nail": GOOD_NAIL}), "annotations/0000", "outside the 32×24"),
    ("annotation for an image that does not exist", ANNOTATIONS_TARGET,
     _annotate({"finger": GOOD_FINGER, "nail": GOOD_NAIL}, bad_image=99), "annotations/000099.json",
     "the session has images 1–27"),
    ("config with an unknown key", LOG_TARGET, _edit_config(lambda d: d.__setitem__("studdy", {})), "", "'studdy'"),
    ("config with a wrong type", LOG_TARGET, _edit_config(lambda d: d["study"].__setitem__("seed", "one")), "",
     "'one' is not of type 'integer'"),
    ("config with an empty study", LOG_TARGET, _edit_config(lambda d: d["study"].__setitem__("subjects", [])), "",
     "subjects"),
    ("a subject without data", "results/S02/index_white/log.parquet",
     _edit_config(lambda d: d["study"].__setitem__("subjects", ["S01", "S02"])),
     "data/raw/S02/index_white", "Missing input files"),
]


def _one_by_one(case) -> bool:
    """Whether a case needs a run of its own: a missing file or a bad configuration stops
    Snakemake before any job runs, a bad annotation needs the trained study, and a subject
    without data is the study's; every other case is a bad file of one session, met by the job
    that ingests it, and runs beside the others."""
    _, target, mutate, named, problem = case
    return target not in (LOG_TARGET, FORCES_TARGET) or problem == "Missing input files" or named == ""


BATCHED = [c for c in CASES if not _one_by_one(c)]


@pytest.fixture(scope="module")
def batched_run(tmp_path_factory):
    """Every session-file case in one run: case ``k`` is subject ``S{10 + k}``'s session, damaged
    as the case says, and Snakemake goes on past each failing job (``--keep-going``), so that
    one start-up serves them all. Returns the working directory, the run's output and the
    subject of each case."""
    from conftest import write_fixture_session

    root = tmp_path_factory.mktemp("bad_sessions")
    subjects = {}
    for k, case in enumerate(BATCHED):
        subject = f"S{10 + k}"
        subjects[case[0]] = subject
        write_fixture_session(root / "data", SessionId(subject, "index", "white"), images_per_trajectory=1)
        # the case's damage, made where it expects the session (data/raw/S01/index_white)
        alias = tmp_path_factory.mktemp("alias") / SESSION
        alias.parent.mkdir(parents=True)
        alias.symlink_to(root / "data" / "raw" / subject / "index_white", target_is_directory=True)
        case[2](alias.parents[3])
    cfg = root / "study.yaml"
    cfg.write_text(yaml.safe_dump({"study": {"seed": 1, "subjects": list(subjects.values()), "fingers": ["index"],
                                             "leds": ["white"]}, "data_source": "recorded"}))
    targets = [case[1].replace("S01", subjects[case[0]]) for case in BATCHED]
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(root), *targets,
                        "-j2", "--keep-going", "--configfile", str(cfg)], capture_output=True, text=True, timeout=600)
    assert r.returncode != 0, r.stdout + r.stderr
    return root, r.stdout + r.stderr, subjects


def _check_stopped(out: str, root: Path, target: str, named: str, problem: str, subject: str = "S01") -> None:
    """The run stopped the case's job with one line naming the file and the problem (of the
    case's session), no traceback on the terminal or in its logs, and no output of the job."""
    if problem == "Missing input files":
        assert problem in out and named in out, out[-3000:]
    else:
        where = f"{subject}/index_white"
        hits = [l for l in out.splitlines() if named in l and problem in l and (not named or where in l)]
        assert hits, f"no line naming {named!r} of {where} with {problem!r}:\n{out[-3000:]}"
    assert "Traceback" not in out, out[-3000:]
    assert not (root / target).exists()
    for log in (root / "logs").rglob(f"{subject}/*.log"):
        assert "Traceback" not in log.read_text(), log


@pytest.mark.parametrize("case", BATCHED, ids=[c[0] for c in BATCHED])
def test_a_bad_session_file_stops_its_job_with_one_clear_line(batched_run, case):
    root, out, subjects = batched_run
    name, target, _, named, problem = case
    subject = subjects[name]
    _check_stopped(out, root, target.replace("S01", subject), named, problem, subject)


@pytest.mark.parametrize("case", [c for c in CASES if _one_by_one(c)], ids=[c[0] for c in CASES if _one_by_one(c)])
def test_bad_input_stops_with_one_clear_line(tmp_path, case, request):
    _, target, mutate, named, problem = case
    if target == ANNOTATIONS_TARGET:
        shutil.copytree(request.getfixturevalue("trained_study"), tmp_path, symlinks=True, dirs_exist_ok=True)
        cfg = tmp_path / "study.yaml"
    else:
        cfg = _study(tmp_path)
    mutate(tmp_path)
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path), target,
                        "-j1", "--configfile", str(cfg)], capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    _check_stopped(out, tmp_path, target, named, problem)
