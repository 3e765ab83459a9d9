import json

import numpy as np
import pytest

from fingernail.io import (Annotation, DataError, SessionId, discover_sessions, read_annotation,
                           read_annotations, read_session, write_annotation)
from fingernail.io.annotations import annotation_path
from fingernail.io.atomic import write_text


def test_session_round_trip(fixture_session):
    s = read_session(fixture_session.path)
    assert s == fixture_session
    assert s.id == SessionId("S01", "index", "white")
    assert s.image_size == (32, 24)
    assert len(s.log_paths()) == 27 and all(p.is_file() for p in s.log_paths())


def test_discover_sessions(tmp_path):
    from conftest import write_fixture_session

    ids = [SessionId("S02", "thumb", "green"), SessionId("S01", "index", "white")]
    for sid in ids:
        write_fixture_session(tmp_path / "data", sid, images_per_trajectory=1)
    assert discover_sessions(tmp_path / "data" / "raw") == sorted(ids)
    bad = tmp_path / "data" / "raw" / "S03" / "pinky_white"
    bad.mkdir(parents=True)
    (bad / "session.json").write_text("{}")
    with pytest.raises(DataError, match="pinky_white.*data contract"):
        discover_sessions(tmp_path / "data" / "raw")


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("grid"), "missing key.*grid"),
    (lambda d: d.update(n_images="12"), "'n_images' must be int"),
    (lambda d: d.update(region_order="123"), "27 digits"),
    (lambda d: d.update(grid="polar"), "grid 'polar'"),
    (lambda d: d.update(bits=12), "bits must be 8 or 16"),
    (lambda d: d.update(colour="red"), "unknown key.*colour"),
    (lambda d: d.update(finger="thumb"), "describes S01/thumb_white but lies in S01/index_white"),
])
def test_bad_session_json_names_file_and_problem(fixture_session, edit, message):
    path = fixture_session.path / "session.json"
    d = json.loads(path.read_text())
    edit(d)
    path.write_text(json.dumps(d))
    with pytest.raises(DataError, match=rf"session.json.*{message}"):
        read_session(fixture_session.path)


def test_session_json_syntax_error_has_line(fixture_session):
    path = fixture_session.path / "session.json"
    path.write_text('{\n  "subject": "S01",\n  oops\n}')
    with pytest.raises(DataError, match="session.json, line 3: not valid JSON"):
        read_session(path)


def test_annotation_round_trip_and_errors(tmp_path):
    a = Annotation("000123.png", np.array([[1, 2], [3, 4], [5, 6], [7, 8.5]]),
                   np.array([[0, 0], [1, 0], [1, 1], [0, 1]]), "simulated")
    p = annotation_path(tmp_path, a.image)
    write_annotation(p, a)
    b = read_annotation(p)
    assert b.number == 123 and b.annotator == "simulated"
    np.testing.assert_array_equal(b.finger, a.finger)
    assert list(read_annotations(tmp_path)) == [123]
    write_text(p, json.dumps({"image": "000123.png", "finger": [[0, 0]] * 3, "nail": [[0, 0]] * 5,
                              "annotator": "x"}))
    with pytest.raises(DataError, match=r"000123.json: 'finger' has 3 points; at least 4"):
        read_annotation(p)
    write_text(p, json.dumps({"image": "000123.png", "finger": [[0, 0, 1]] * 5, "nail": [[0, 0]] * 5,
                              "annotator": "x"}))
    with pytest.raises(DataError, match="pairs"):
        read_annotation(p)


def test_atomic_write_leaves_no_partial_file(tmp_path):
    from fingernail.io.atomic import atomic_path

    target = tmp_path / "x.parquet"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.parquet"]
