from pathlib import Path

import numpy as np
import pytest

from fingernail.io import LOG_COLUMNS, DataError, write_trajectory_log
from fingernail.io.logs import ingest_logs, read_trajectory_log


def _cols(n=50, seed=0):
    rng = np.random.default_rng(seed)
    c = {k: rng.normal(0, 2, n) for k in LOG_COLUMNS}
    c["t_s"] = np.arange(n) / 1000
    c["capture"] = np.zeros(n, int)
    if n > 10:
        c["capture"][10] = 3
    c["event"] = np.zeros(n, int)
    return c


def _write(path: Path, n=50, seed=0, **meta):
    meta = {"trajectory": 1, "region": 4, "visit": 2, **meta}
    write_trajectory_log(path, meta, _cols(n, seed))
    return path


def test_round_trip_typed_with_metadata(tmp_path):
    cols = _cols()
    p = _write(tmp_path / "traj_01.txt")
    t = read_trajectory_log(p)
    assert t.column_names == list(LOG_COLUMNS) + ["trajectory", "region", "visit"]
    assert str(t.schema.field("capture").type) == "int32"
    assert str(t.schema.field("fs_z_N").type) == "double"
    np.testing.assert_allclose(t["fs_z_N"].to_numpy(), cols["fs_z_N"], atol=5e-6)
    assert t["capture"].to_numpy()[10] == 3
    assert set(t["region"].to_numpy()) == {4} and set(t["visit"].to_numpy()) == {2}


def test_ingest_keeps_file_order(tmp_path):
    paths = [_write(tmp_path / f"traj_{k:02d}.txt", seed=k, trajectory=k) for k in (1, 2, 3)]
    t = ingest_logs(paths)
    assert t.num_rows == 150
    assert t["trajectory"].to_numpy().tolist() == [1] * 50 + [2] * 50 + [3] * 50


def _lines(p):
    return p.read_text().splitlines(keepends=True)


def test_truncated_last_line(tmp_path):
    p = _write(tmp_path / "traj_01.txt")
    text = p.read_text()
    p.write_text(text[: len(text) - 20])
    n_lines = len(p.read_text().splitlines())
    with pytest.raises(DataError, match=rf"traj_01.txt, line {n_lines}: last line is truncated"):
        read_trajectory_log(p)


def test_non_numeric_field_names_line_and_column(tmp_path):
    p = _write(tmp_path / "traj_01.txt")
    lines = _lines(p)
    fields = lines[20].split("\t")
    fields[13] = "abc"
    lines[20] = "\t".join(fields)
    p.write_text("".join(lines))
    with pytest.raises(DataError, match=r"line 21: column 'fs_x_N': 'abc' is not a number"):
        read_trajectory_log(p)


@pytest.mark.parametrize("change, what", [("drop", "expected 24 tab-separated fields, got 23"),
                                          ("add", "expected 24 tab-separated fields, got 25")])
def test_missing_or_extra_field_in_a_row(tmp_path, change, what):
    p = _write(tmp_path / "traj_01.txt")
    lines = _lines(p)
    fields = lines[30].rstrip("\n").split("\t")
    fields = fields[:-1] if change == "drop" else fields + ["1.0"]
    lines[30] = "\t".join(fields) + "\n"
    p.write_text("".join(lines))
    with pytest.raises(DataError, match=rf"line 31: {what}"):
        read_trajectory_log(p)


@pytest.mark.parametrize("header, what", [
    ([c for c in LOG_COLUMNS if c != "fs_y_N"], r"missing column\(s\) \['fs_y_N'\]"),
    (list(LOG_COLUMNS) + ["extra_N"], r"unexpected column\(s\) \['extra_N'\]"),
    (["x_mm", "t_s"] + list(LOG_COLUMNS[2:]), "wrong order"),
])
def test_header_mismatch(tmp_path, header, what):
    p = _write(tmp_path / "traj_01.txt")
    lines = _lines(p)
    i = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    lines[i] = "\t".join(header) + "\n"
    p.write_text("".join(lines))
    with pytest.raises(DataError, match=rf"traj_01.txt, line {i + 1}: header does not match.*{what}"):
        read_trajectory_log(p)


def test_header_mismatch_between_files_names_the_bad_file(tmp_path):
    good = _write(tmp_path / "traj_01.txt")
    bad = _write(tmp_path / "traj_02.txt", trajectory=2)
    lines = _lines(bad)
    i = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    lines[i] = lines[i].replace("fs_x_N", "fs_X_N")
    bad.write_text("".join(lines))
    with pytest.raises(DataError, match="traj_02.txt.*header"):
        ingest_logs([good, bad])


def test_empty_file_and_header_only(tmp_path):
    p = tmp_path / "traj_01.txt"
    p.write_text("")
    with pytest.raises(DataError, match="traj_01.txt: log file is empty"):
        read_trajectory_log(p)
    q = _write(tmp_path / "traj_02.txt", n=0)
    with pytest.raises(DataError, match="traj_02.txt: log has a header but no data rows"):
        read_trajectory_log(q)


def test_missing_metadata(tmp_path):
    p = _write(tmp_path / "traj_01.txt")
    p.write_text("".join(line for line in _lines(p) if not line.startswith("# region")))
    with pytest.raises(DataError, match=r"'# region: …' is missing"):
        read_trajectory_log(p)


def test_bad_log_writes_nothing(tmp_path, fixture_session):
    """The ingest rule writes its parquet only after every log has parsed."""
    from fingernail.workflow.ingest import ingest_logs

    bad = fixture_session.log_paths()[5]
    bad.write_text(bad.read_text()[:-30])
    out = tmp_path / "log.parquet"
    with pytest.raises(DataError, match="traj_06.txt"):
        ingest_logs(fixture_session.path, out)
    assert not out.exists() and not list(tmp_path.glob(".log.parquet*"))
