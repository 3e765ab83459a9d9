import numpy as np
import pyarrow as pa
import pytest

from fingernail.io.forces import decode_session_forces
from fingernail.io.logs import ingest_logs


def ingest_session_logs(session):
    return ingest_logs(session.log_paths())
from fingernail.io import DataError, codec_step, encode_force, read_image, write_image


def test_decode_matches_log(fixture_session):
    log = ingest_session_logs(fixture_session)
    res = decode_session_forces(fixture_session, log)
    t = res.table
    assert len(t) == fixture_session.n_images == 54
    assert t["image"].tolist() == list(range(1, 55))
    assert res.n_flagged == 0 and not t["mismatch"].any()
    assert np.abs(t[["dfx_N", "dfy_N", "dfz_N"]].to_numpy()).max() <= codec_step(8) / 2 + 1e-9


def test_mismatch_is_flagged_not_dropped(fixture_session):
    p = fixture_session.image_path(7)
    img = read_image(p)
    log = ingest_session_logs(fixture_session).to_pandas()
    row = log.loc[log["capture"] == 7, ["fs_x_N", "fs_y_N", "fs_z_N"]].to_numpy()[0]
    write_image(p, encode_force(img, row + [0, 2 * codec_step(8), 0]))  # 2 steps off in Fy
    res = decode_session_forces(fixture_session, pa.Table.from_pandas(log))
    assert res.n_flagged == 1
    assert res.table.loc[res.table["mismatch"], "image"].tolist() == [7]
    assert len(res.table) == 54


def test_missing_image(fixture_session):
    fixture_session.image_path(9).unlink()
    with pytest.raises(DataError, match="000009.png: image file is missing"):
        decode_session_forces(fixture_session, ingest_session_logs(fixture_session))


def test_unreadable_image(fixture_session):
    fixture_session.image_path(3).write_bytes(b"not a png")
    with pytest.raises(DataError, match="000003.png: image cannot be decoded"):
        decode_session_forces(fixture_session, ingest_session_logs(fixture_session))


def test_wrong_size(fixture_session):
    write_image(fixture_session.image_path(4), np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(DataError, match=r"000004.png, image 4: image is 10×10 px, session.json says 32×24"):
        decode_session_forces(fixture_session, ingest_session_logs(fixture_session))


def test_wrong_bit_depth(fixture_session):
    write_image(fixture_session.image_path(5), np.zeros((24, 32, 3), np.uint16))
    with pytest.raises(DataError, match="000005.png, image 5: image is 16-bit, session.json says 8-bit"):
        decode_session_forces(fixture_session, ingest_session_logs(fixture_session))


def test_unlisted_image_is_an_error(fixture_session):
    write_image(fixture_session.image_path(55), np.zeros((24, 32, 3), np.uint8))
    with pytest.raises(DataError, match="not counted in session.json"):
        decode_session_forces(fixture_session, ingest_session_logs(fixture_session))


def test_16_bit_session(tmp_path):
    from conftest import write_fixture_session
    from fingernail.io import SessionId

    s = write_fixture_session(tmp_path / "data", SessionId("S05", "thumb", "green"), bits=16,
                              images_per_trajectory=1)
    res = decode_session_forces(s, ingest_session_logs(s))
    assert res.n_flagged == 0
    assert np.abs(res.table["dfz_N"]).max() < codec_step(8) / 2
