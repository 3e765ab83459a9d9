"""fingernail-annotate: the page's server (checks, preview, atomic save in the data contract,
the workflow's list of images) and the page itself in a real browser (Debian's chromium driven
by selenium): clicks, undo, moving a point, navigation, save, and the workflow accepting it."""

from __future__ import annotations

import json
import shutil
import threading
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fingernail.acquisition.sim import CameraParams, Perfusion, FingerPose, make_subject, render, simulate_annotation
from fingernail.annotate import AnnotationServer, AnnotationWork, PreviewSettings, workflow_needs
from fingernail.annotate.cli import main as annotate_main
from fingernail.annotate.work import parse_image_list
from fingernail.io import (DataError, Session, SessionId, encode_force, image_name, raw_dir, read_annotation,
                           write_image, write_session)
from fingernail.io.atomic import write_parquet
from fingernail.landmarks.sources import NEEDED_FILE, AnnotationsNeeded
from fingernail.workflow.register import annotate_training, smooth_contours

W, H = 512, 384
CAM = CameraParams(frame_width=W, frame_height=H, finger_scale=1.0)
FORCES = [(0.0, 0.0, -1.0), (1.5, -0.5, -4.0), (-1.0, 1.0, -6.0)]
SETTINGS = PreviewSettings(interpolation="smoothing_spline", snap_radius_px=6.0)


def _dist_to_polyline(p: np.ndarray, line: np.ndarray, closed: bool) -> np.ndarray:
    a = line
    b = np.roll(line, -1, axis=0) if closed else line[1:]
    a = a if closed else line[:-1]
    ab = b - a
    t = np.clip(((p[:, None, :] - a) * ab).sum(-1) / np.maximum((ab ** 2).sum(-1), 1e-12), 0, 1)
    return np.linalg.norm(p[:, None, :] - (a + t[..., None] * ab), axis=-1).min(axis=1)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 'recorded' session (no truth, no simulated annotator) of three rendered 512×384 images,
    the workflow's training table (image 1 chosen) and its note that image 2 is needed too;
    the truth is kept aside for the checks."""
    root = tmp_path_factory.mktemp("annotate")
    sid = SessionId("S01", "index", "white")
    d = raw_dir(root / "data", sid)
    subject = make_subject(5, "index", camera=CAM)
    truths = {}
    for k, f in enumerate(FORCES, start=1):
        f = np.asarray(f)
        img, truth = render(subject, f, Perfusion.settled(subject, f), FingerPose(), "white",
                            np.random.default_rng(k), CAM)
        write_image(d / "images" / image_name(k), encode_force(img, f, 8))
        truths[k] = truth
    s = Session(subject="S01", finger="index", led="white", grid="cartesian",
                region_order="123456789" * 3, n_images=len(FORCES), bits=8,
                camera={"frame_width": W, "frame_height": H, "aoi": [0, 0, W, H]}, rig={},
                software_version="test", start_time="2026-12-18T00:00:00", faults=[], simulated=False)
    write_session(d, s)
    results = root / "results" / "S01" / "index_white"
    results.mkdir(parents=True)
    write_parquet(results / "training.parquet", pd.DataFrame(
        {"image": [1, 2, 3], "image_index": [0, 1, 2], "group": [0, 1, 1], "chosen": [True, False, False]}))
    (results / NEEDED_FILE).write_text(json.dumps({"images": ["000002.png"], "rule": "register_images"}))
    clicks = {k: simulate_annotation(t, np.random.default_rng(100 + k), image_name(k)) for k, t in truths.items()}
    return {"root": root, "session": d, "results": results, "truths": truths, "clicks": clicks}


@pytest.fixture
def session_copy(recorded, tmp_path):
    """A writable copy of the recorded session (saves must not leak between tests)."""
    d = tmp_path / "data" / "raw" / "S01" / "index_white"
    shutil.copytree(recorded["session"], d)
    return d


class Served:
    def __init__(self, work: AnnotationWork, annotator: str = ""):
        self.server = AnnotationServer(work, annotator=annotator)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()
        self.url = self.server.url

    def get(self, path: str):
        with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=30) as r:
            return r.status, r.read()

    def post(self, path: str, body) -> tuple[int, dict]:
        data = body if isinstance(body, bytes) else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path.lstrip("/"), data=data,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def served(recorded, session_copy):
    s = Served(AnnotationWork(session_copy, None, recorded["results"], SETTINGS))
    yield s
    s.close()


# ----------------------------------------------------------------------------- the list of images

def test_default_images_are_those_the_workflow_asked_for(recorded, session_copy):
    needs = workflow_needs(recorded["results"])
    assert set(needs) == {"000001.png", "000002.png"}
    assert "force group 0" in needs["000001.png"] and "register_images" in needs["000002.png"]
    work = AnnotationWork(session_copy, None, recorded["results"], SETTINGS)
    assert [e.name for e in work.entries] == ["000001.png", "000002.png"]
    assert all(e.needed and not e.annotated for e in work.entries)


def test_no_list_from_the_workflow_is_a_clear_error(session_copy, tmp_path):
    with pytest.raises(DataError, match="no images to annotate.*select_training.*--images"):
        AnnotationWork(session_copy, None, tmp_path / "nothing", SETTINGS)


def test_image_lists_parse_numbers_names_and_all():
    assert parse_image_list("3, 000001.png 3", 5) == ["000003.png", "000001.png"]
    assert parse_image_list("all", 2) == ["000001.png", "000002.png"]
    with pytest.raises(ValueError, match="'7' is not an image of the session"):
        parse_image_list("7", 5)
    with pytest.raises(ValueError, match="'abc' is not an image number"):
        parse_image_list("abc", 5)


def test_the_workflow_records_the_images_it_stops_for(recorded, session_copy, tmp_path):
    results = tmp_path / "results" / "S01" / "index_white"
    results.mkdir(parents=True)
    shutil.copy(recorded["results"] / "training.parquet", results)
    with pytest.raises(AnnotationsNeeded, match="fingernail-annotate"):
        annotate_training(str(session_copy), str(results / "training.parquet"), None,
                                 str(results / "annotations"), allow_simulated=False, study_seed=0)
    assert json.loads((results / NEEDED_FILE).read_text()) == {"images": ["000001.png"],
                                                               "rule": "annotate_training"}
    assert set(workflow_needs(results)) == {"000001.png"}


# ----------------------------------------------------------------------------- checks and preview

def test_preview_says_what_is_missing_and_what_is_wrong(served, recorded):
    a = recorded["clicks"][1]
    _, r = served.post("/api/preview", {"image": "000001.png", "finger": a.finger[:3].tolist(), "nail": []})
    assert not r["ok"] and r["finger"] is None
    texts = " ".join(m["text"] for m in r["messages"])
    assert "finger contour: 3 point(s); click at least 4" in texts and "nail contour: 0 point(s)" in texts

    bowtie = a.nail[[0, 2, 1, 3]].tolist()  # the loop crosses itself
    _, r = served.post("/api/preview", {"image": "000001.png", "finger": a.finger.tolist(), "nail": bowtie})
    assert not r["ok"] and r["messages"][0] == {"level": "error", "text": "nail contour intersects itself"}

    outside = (a.nail + [200, 0]).tolist()  # right of the finger, on the background
    _, r = served.post("/api/preview", {"image": "000001.png", "finger": a.finger.tolist(), "nail": outside})
    assert not r["ok"] and "nail lies outside the finger contour" in r["messages"][0]["text"]

    off_image = a.nail.tolist() + [[W + 20, 10]]
    _, r = served.post("/api/preview", {"image": "000001.png", "finger": a.finger.tolist(), "nail": off_image})
    assert not r["ok"] and f"outside the {W}×{H} image" in r["messages"][0]["text"]


def test_preview_draws_the_workflows_landmarks_on_the_true_edges(served, recorded):
    a, truth = recorded["clicks"][1], recorded["truths"][1]
    _, r = served.post("/api/preview", {"image": "000001.png", "finger": a.finger.tolist(), "nail": a.nail.tolist()})
    assert r["ok"], r["messages"]
    finger, nail = np.asarray(r["finger"]), np.asarray(r["nail"])
    assert finger.shape == (30, 2) and nail.shape == (45, 2)
    assert "75 landmarks (30 finger + 45 nail, smoothing_spline); snapped to edges within 6 px" in \
        r["messages"][-1]["text"]
    # the landmarks lie on the true contours (the clicks scatter 1–2 px about them)
    assert np.median(_dist_to_polyline(nail, truth.nail, True)) < 1.0
    assert np.median(_dist_to_polyline(finger, truth.finger, False)) < 1.0


# ----------------------------------------------------------------------------- save

def test_save_writes_the_data_contract_atomically_and_refuses_bad_clicks(served, recorded, session_copy):
    a = recorded["clicks"][2]
    path = session_copy / "annotations" / "000002.json"
    _, r = served.post("/api/save", {"image": "000002.png", "finger": a.finger.tolist(), "nail": a.nail.tolist(),
                                     "annotator": "  "})
    assert not r["ok"] and r["saved"] is None and not path.exists()
    assert r["messages"][-1]["text"] == "enter your name as annotator before saving"
    _, r = served.post("/api/save", {"image": "000002.png", "finger": a.finger[:2].tolist(),
                                     "nail": a.nail.tolist(), "annotator": "A. Person"})
    assert not r["ok"] and not path.exists()

    _, r = served.post("/api/save", {"image": "000002.png", "finger": a.finger.tolist(), "nail": a.nail.tolist(),
                                     "annotator": "A. Person"})
    assert r["ok"] and r["saved"] == str(path) and r["messages"][-1]["text"] == "saved annotations/000002.json"
    saved = read_annotation(path)
    assert saved.image == "000002.png" and saved.annotator == "A. Person"
    np.testing.assert_allclose(saved.finger, a.finger, atol=5e-4)
    np.testing.assert_allclose(saved.nail, a.nail, atol=5e-4)
    assert [p.name for p in path.parent.iterdir()] == ["000002.json"]  # no temporary file left
    _, body = served.get("/api/annotation/000002.png")
    assert json.loads(body) == saved.to_json()
    _, body = served.get("/api/session")
    assert {e["name"]: e["annotated"] for e in json.loads(body)["images"]} == {"000001.png": False,
                                                                              "000002.png": True}


def test_only_offered_images_are_served_or_written(served):
    for path in ("/api/image/000003.png", "/api/image/..%2Fsession.json", "/api/annotation/000009.png",
                 "/static/../work.py", "/nothing"):
        with pytest.raises(urllib.error.HTTPError) as e:
            served.get(path)
        assert e.value.code == 404, path
    code, r = served.post("/api/save", {"image": "000003.png", "finger": [], "nail": [], "annotator": "x"})
    assert code == 404 and "not an image offered" in r["messages"][0]["text"]
    code, r = served.post("/api/preview", b"not json")
    assert code == 400
    status, png = served.get("/api/image/000001.png")
    assert status == 200 and png[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_help_and_a_clear_error_for_a_bad_session(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        annotate_main(["--help"])
    assert e.value.code == 0 and "Enter" in capsys.readouterr().out
    assert annotate_main([str(tmp_path / "nowhere"), "--no-browser"]) == 2
    assert "session.json" in capsys.readouterr().err


# ----------------------------------------------------------------------------- in a real browser

def _wait(driver, condition, what, timeout=30):
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.support.ui import WebDriverWait

    # the page re-renders its list and messages: an element read mid-render is asked again
    return WebDriverWait(driver, timeout, ignored_exceptions=(StaleElementReferenceException,)).until(
        lambda d: condition(d), message=what)


def _page_point(driver, x: float, y: float) -> tuple[int, int]:
    """Viewport position of image point (x, y) through the page's own view transform."""
    sx, sy = driver.execute_script("return window.fingernailAnnotator.imageToCanvas(arguments[0], arguments[1])",
                                   float(x), float(y))
    rect = driver.execute_script("const r = document.getElementById('canvas').getBoundingClientRect();"
                                 "return [r.left, r.top];")
    return int(round(rect[0] + sx)), int(round(rect[1] + sy))


def _actions(driver):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.actions.action_builder import ActionBuilder

    chain = ActionChains(driver, duration=0)
    return chain, chain.w3c_actions if hasattr(chain, "w3c_actions") else ActionBuilder(driver)


def _click_at(driver, points) -> None:
    chain, builder = _actions(driver)
    for x, y in points:
        builder.pointer_action.move_to_location(*_page_point(driver, x, y))
        builder.pointer_action.click()
    chain.perform()


def _drag(driver, start, end) -> None:
    chain, builder = _actions(driver)
    builder.pointer_action.move_to_location(*_page_point(driver, *start))
    builder.pointer_action.pointer_down()
    for t in (0.3, 0.7, 1.0):
        p = np.asarray(start) + t * (np.asarray(end) - np.asarray(start))
        builder.pointer_action.move_to_location(*_page_point(driver, *p))
    builder.pointer_action.pointer_up()
    chain.perform()


def _draft(driver) -> dict:
    return driver.execute_script("return window.fingernailAnnotator.draft()")


def _keys(driver, *keys) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    ActionChains(driver).send_keys(*keys).perform()


def _chord(driver, modifier: str, key: str) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    ActionChains(driver).key_down(modifier).send_keys(key).key_up(modifier).perform()


def test_annotate_in_the_browser_and_the_workflow_accepts_it(browser, recorded, session_copy, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    served = Served(AnnotationWork(session_copy, None, recorded["results"], SETTINGS), annotator="")
    try:
        browser.get(served.url)
        view = browser.find_element(By.ID, "view")
        _wait(browser, lambda d: view.get_attribute("data-ready") == "true", "the page shows the first image")
        assert view.get_attribute("data-image") == "000001.png"
        assert "fingernail-annotate · S01/index_white" == browser.title
        a, truth = recorded["clicks"][1], recorded["truths"][1]

        # the finger contour, a stray click undone with the keyboard, Enter, then the nail
        _click_at(browser, a.finger)
        _click_at(browser, [(40.0, 40.0)])
        assert len(_draft(browser)["finger"]) == len(a.finger) + 1
        _keys(browser, "u")
        assert len(_draft(browser)["finger"]) == len(a.finger)
        _keys(browser, Keys.ENTER)
        assert _draft(browser)["active"] == "nail"
        _click_at(browser, a.nail)

        # a point dragged away shows at once as an error, and undo puts it back
        far = np.array([-4.0, a.nail[0][1]])  # just left of the image
        _drag(browser, a.nail[0], far)
        moved = np.asarray(_draft(browser)["nail"][0])
        assert np.linalg.norm(moved - far) < 1.0
        messages = browser.find_element(By.ID, "messages")
        _wait(browser, lambda d: messages.get_attribute("data-ok") == "false" and
              f"lies outside the {W}×{H} image" in messages.text, "the dragged point is reported")
        _chord(browser, Keys.CONTROL, "z")
        np.testing.assert_allclose(_draft(browser)["nail"][0], a.nail[0], atol=1.0)
        _wait(browser, lambda d: messages.get_attribute("data-ok") == "true", "the smoothed landmarks are drawn")
        assert "75 landmarks (30 finger + 45 nail" in messages.text

        # saving without a name is refused on the page; with one, the file is written
        _keys(browser, "s")
        _wait(browser, lambda d: "enter your name" in messages.text, "save asks for the annotator")
        assert not (session_copy / "annotations" / "000001.json").exists()
        browser.find_element(By.ID, "annotator").send_keys("A. Person", Keys.ENTER)
        shot = tmp_path / "annotate.png"
        browser.save_screenshot(str(shot))
        _keys(browser, "s")
        _wait(browser, lambda d: view.get_attribute("data-saved") == "000001.png", "the annotation is saved")
        assert "saved annotations/000001.json" in messages.text

        # next and previous: the other image, then back to the saved one
        _keys(browser, "n")
        _wait(browser, lambda d: view.get_attribute("data-image") == "000002.png"
              and view.get_attribute("data-ready") == "true", "n goes to the next image")
        assert _draft(browser)["finger"] == [] and _draft(browser)["active"] == "finger"
        # "the finger is not wholly in this image" is an answer too: v saves it instead of clicks
        _keys(browser, "v")
        _wait(browser, lambda d: view.get_attribute("data-saved") == "000002.png", "not in view is saved")
        assert "not wholly in view" in messages.text
        _keys(browser, Keys.ARROW_LEFT)
        _wait(browser, lambda d: view.get_attribute("data-image") == "000001.png", "← goes back")
        assert len(_draft(browser)["nail"]) == len(a.nail)
        _wait(browser, lambda d: [li.get_attribute("data-name") for li in
                                  d.find_elements(By.CSS_SELECTOR, "#images li.annotated")] == ["000001.png",
                                                                                                 "000002.png"],
              "the list marks the saved images, and only them")
    finally:
        served.close()

    assert shot.stat().st_size > 20_000 and shot.read_bytes()[:4] == b"\x89PNG"
    saved = read_annotation(session_copy / "annotations" / "000001.json")
    assert saved.annotator == "A. Person"
    # the clicks landed where they were made (the page's pixel-centre convention), to a screen pixel
    scale = 1.0 / 1.4  # the image is shown at ≈ 1.4–1.9 screen px per image px in this window
    assert np.abs(saved.finger - a.finger).max() < scale and np.abs(saved.nail - a.nail).max() < scale

    assert not read_annotation(session_copy / "annotations" / "000002.json").in_view

    # the workflow takes the page's annotation as the session's own and smooths it onto the edges;
    # its chosen training image 000002.png, not in view, is replaced by its group's other image
    results = tmp_path / "results"
    results.mkdir()
    write_parquet(results / "training.parquet", pd.DataFrame(
        {"image": [1, 2], "image_index": [0, 1], "group": [0, 0], "chosen": [False, True]}))
    sources = annotate_training(str(session_copy), str(results / "training.parquet"), None,
                                       str(results / "annotations"), allow_simulated=False, study_seed=0)
    assert sources == {"000001.png": "session"}
    table = smooth_contours(str(results / "annotations"), "75_rgb", str(results / "landmarks.parquet"),
                            SETTINGS.interpolation, SETTINGS.snap_radius_px, str(session_copy))
    pts = np.asarray(table["points"].iloc[0]).reshape(-1, 2)
    assert np.median(_dist_to_polyline(pts[30:], truth.nail, True)) < 1.0


def test_not_in_view_is_saved_as_an_annotation_and_the_workflow_asks_for_another(served, session_copy, tmp_path):
    code, r = served.post("/api/not_in_view", {"image": "000002.png", "annotator": ""})
    assert code == 200 and not r["ok"] and "enter your name" in r["messages"][0]["text"]
    assert not (session_copy / "annotations" / "000002.json").exists()
    code, r = served.post("/api/not_in_view", {"image": "000002.png", "annotator": "A. Person"})
    assert code == 200 and r["ok"] and r["not_in_view"] and r["saved"].endswith("000002.json")
    saved = json.loads((session_copy / "annotations" / "000002.json").read_text())
    assert saved == {"image": "000002.png", "finger": [], "nail": [], "annotator": "A. Person", "in_view": False}
    a = read_annotation(session_copy / "annotations" / "000002.json")
    assert not a.in_view and a.finger.shape == (0, 2)
    # the chosen image of group 1 is not in view: its group's other image is asked for instead
    results = tmp_path / "results"
    results.mkdir()
    write_parquet(results / "training.parquet", pd.DataFrame(
        {"image": [1, 2, 3], "image_index": [0, 1, 2], "group": [0, 1, 1], "chosen": [False, True, False]}))
    with pytest.raises(AnnotationsNeeded) as exc:
        annotate_training(str(session_copy), str(results / "training.parquet"), None, str(results / "annotations"),
                          allow_simulated=False, study_seed=0)
    assert exc.value.images == ["000003.png"] and '"in_view": false' in str(exc.value)


@pytest.mark.parametrize("body, problem", [
    ({"finger": [[1, 2]] * 4, "nail": [], "in_view": False}, "not in view ('in_view': false) but has clicked"),
    ({"finger": [], "nail": [], "in_view": "no"}, "'in_view' must be true or false"),
    ({"finger": [], "nail": []}, "'finger' has 0 points"),
])
def test_a_not_in_view_annotation_is_checked(tmp_path, body, problem):
    path = tmp_path / "000004.json"
    path.write_text(json.dumps({"image": "000004.png", "annotator": "A. Person", **body}))
    with pytest.raises(DataError) as exc:
        read_annotation(path)
    assert str(exc.value).startswith(str(path)) and problem in str(exc.value)


def test_outlying_registrations_are_offered_and_clicked_images_join_the_training_set(recorded, session_copy,
                                                                                       tmp_path):
    results = tmp_path / "results"
    (results / "regerror").mkdir(parents=True)
    write_parquet(results / "training.parquet", pd.DataFrame(
        {"image": [1, 2, 3], "image_index": [0, 1, 2], "group": [0, 1, 1], "chosen": [True, False, False]}))
    write_parquet(results / "regerror" / "75_rgb.parquet", pd.DataFrame(
        {"image": [1, 2, 3], "regerror_rms": [3.0, 9.0, 3.1], "outlier": [False, True, False],
         "regerror_z": [0.0, 6.2, 0.3]}))
    needs = workflow_needs(results)
    assert set(needs) == {"000001.png", "000002.png"} and "outlier" in needs["000002.png"]
    # the person clicks the outlier: on the next run it trains the model with the chosen image
    a = recorded["clicks"][2]
    from fingernail.io import write_annotation
    write_annotation(session_copy / "annotations" / "000002.json", a)
    write_annotation(session_copy / "annotations" / "000001.json", recorded["clicks"][1])
    sources = annotate_training(str(session_copy), str(results / "training.parquet"), None,
                                str(results / "annotations"), allow_simulated=False, study_seed=0)
    assert sources == {"000001.png": "session", "000002.png": "session"}
