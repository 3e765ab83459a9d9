"""A complete simulated mini session, read back through the data contract."""


import numpy as np
import pandas as pd
import pytest

from fingernail.acquisition.grids import GridSpec, make_grid, region_points
from fingernail.acquisition.sim.session import SessionConfig, run_session
from fingernail.acquisition.sim import CameraParams
from fingernail.io import EVENT_CODES, codec_step, decode_force, read_image, read_session, read_truth

CAM = CameraParams(frame_width=320, frame_height=240, aoi=(0, 0, 320, 240), finger_scale=0.4, bits=8)
FAULT_TRAJ, FAULT_TARGET = 2, 1


def _cfg(**kw):
    base = dict(subject="S02", finger="thumb", led="green", study_seed=11, grid="cartesian",
                grid_density="coarse", camera=CAM, forced_faults=((FAULT_TRAJ, FAULT_TARGET),))
    base.update(kw)
    return SessionConfig(**base)


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    root = tmp_path_factory.mktemp("mini")
    s = run_session(_cfg(), root / "raw", root / "truth")
    return root, s


def _logs(ses):
    out = []
    for p in ses.log_paths():
        lines = p.read_text().splitlines()
        meta = {l[2:].split(": ", 1)[0]: l[2:].split(": ", 1)[1] for l in lines if l.startswith("# ") and ": " in l}
        df = pd.read_csv(p, sep="\t", comment="#")
        out.append((meta, df))
    return out


def test_session_readable_by_the_contract(mini):
    root, s = mini
    ses = read_session(root / "raw" / "S02" / "thumb_green")
    assert ses.simulated and ses.grid == "cartesian" and ses.bits == 8
    assert ses.camera["aoi"] == [0, 0, 320, 240]
    n_points = len(make_grid(GridSpec("cartesian", coarsen=2)))
    assert ses.n_images == 3 * n_points
    images = sorted((ses.path / "images").glob("*.png"))
    assert [p.name for p in images] == [f"{i:06d}.png" for i in range(1, ses.n_images + 1)]
    table, contours = read_truth(root / "truth" / "S02" / "thumb_green")
    assert table["image"].tolist() == list(range(1, ses.n_images + 1))
    assert contours["finger"].shape[0] == ses.n_images
    assert read_image(images[0]).shape == (240, 320, 3)


def test_images_decode_to_the_logged_force(mini):
    root, s = mini
    ses = read_session(root / "raw" / "S02" / "thumb_green")
    logged = {}
    for meta, df in _logs(ses):
        cap = df[df.capture > 0]
        for _, r in cap.iterrows():
            assert int(r.capture) not in logged, "an image number appears twice in the logs"
            logged[int(r.capture)] = r[["fs_x_N", "fs_y_N", "fs_z_N"]].to_numpy(float)
    assert sorted(logged) == list(range(1, ses.n_images + 1))
    step = codec_step(8)
    for k in range(1, ses.n_images + 1, 7):
        f = decode_force(read_image(ses.image_path(k)), 8)
        assert np.abs(f - logged[k]).max() <= 1.5 * step
    table, _ = read_truth(root / "truth" / "S02" / "thumb_green")
    # exact and measured force agree to the controller's tolerance; pressing is Fz < 0
    meas = np.array([logged[k] for k in table["image"]])
    assert np.abs(meas - table[["fx_N", "fy_N", "fz_N"]].to_numpy()).max() < 0.1
    assert (table["fz_N"] < 0).all()


def test_forced_fault_resumes_without_losing_or_duplicating(mini):
    root, s = mini
    ses = read_session(root / "raw" / "S02" / "thumb_green")
    assert any(f["trajectory"] == FAULT_TRAJ and f["simulated"] and f["kind"] in ("slip", "workspace")
               for f in ses.faults)
    meta, df = _logs(ses)[FAULT_TRAJ - 1]
    ev = df.event.to_numpy()
    i = int(np.flatnonzero(np.isin(ev, [EVENT_CODES["fault_slip"], EVENT_CODES["fault_workspace"]]))[0])
    assert ev[i + 1] == EVENT_CODES["reset"] and ev[i + 2] == EVENT_CODES["resume"]
    assert df.t_s.iloc[i + 1] - df.t_s.iloc[i] >= 30.0             # re-levitation costs simulated time
    region = int(meta["region"])
    n_targets = len(region_points(make_grid(GridSpec("cartesian", coarsen=2)), region))
    assert (df.capture > 0).sum() == n_targets                      # every target once, the failed one too
    assert df.capture[:i].gt(0).sum() == FAULT_TARGET               # captures before the fault are kept
    table, _ = read_truth(root / "truth" / "S02" / "thumb_green")
    t = table[table.trajectory == FAULT_TRAJ]
    assert len(np.unique(t[["target_fx_N", "target_fy_N", "target_fz_N"]].to_numpy(), axis=0)) == n_targets


def test_logs_metadata_and_rest_breaks(mini):
    root, s = mini
    ses = read_session(root / "raw" / "S02" / "thumb_green")
    logs = _logs(ses)
    assert [int(m["trajectory"]) for m, _ in logs] == list(range(1, 28))
    assert "".join(m["region"] for m, _ in logs) == ses.region_order
    assert logs[9][1].event.iloc[0] == EVENT_CODES["rest"] and logs[18][1].event.iloc[0] == EVENT_CODES["rest"]
    assert all(np.allclose(np.diff(df.t_s[df.event < 1][:200]), 1e-3, atol=2e-6) for _, df in logs)


def test_same_seed_same_bytes(mini, tmp_path):
    root, s = mini
    run_session(_cfg(), tmp_path / "raw", tmp_path / "truth")
    a, b = root / "raw" / "S02" / "thumb_green", tmp_path / "raw" / "S02" / "thumb_green"
    assert (a / "session.json").read_bytes() == (b / "session.json").read_bytes()
    for name in ("logs/traj_05.txt", "images/000010.png", "images/000100.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    assert (root / "truth/S02/thumb_green/truth.parquet").read_bytes() == (tmp_path / "truth/S02/thumb_green/truth.parquet").read_bytes()


def test_existing_session_is_not_overwritten_silently(mini):
    root, s = mini
    with pytest.raises(FileExistsError, match="session.json"):
        run_session(_cfg(), root / "raw", root / "truth")


def test_the_finger_moves_in_the_image_as_the_subject_moves_it(mini):
    """The camera is static (§2.2): the truth pose follows the finger's displacement at the rig."""
    root, s = mini
    table, _ = read_truth(root / "truth" / "S02" / "thumb_green")
    assert {"finger_x_mm", "finger_y_mm", "finger_z_mm"} <= set(table.columns)
    assert table[["finger_x_mm", "finger_y_mm"]].abs().max().max() > 0.1   # the subject moves
    # thumb points left: distal (y) motion shows as −x in the image, lateral (x) as −y; within
    # a trajectory (one placement: the finger's seat in the restraint is constant)
    ppm = 13.6 * CAM.finger_scale
    within = table[["finger_y_mm", "tx_px"]] - table.groupby("trajectory")[["finger_y_mm", "tx_px"]].transform("mean")
    r = np.corrcoef(within["finger_y_mm"], -within["tx_px"])[0, 1]
    assert r > 0.9
    resid = within["tx_px"] + ppm * within["finger_y_mm"]
    assert resid.std() < 0.5 * (ppm * within["finger_y_mm"]).std()


def test_the_rig_alone_runs_the_recorded_session(mini):
    # run_rig_only (controller comparisons) is the same physics as the recorded session
    from fingernail.acquisition.sim.session import run_rig_only

    root, _ = mini
    ses = read_session(root / "raw" / "S02" / "thumb_green")
    alone = run_rig_only(_cfg())
    assert sorted(alone.trajectory.unique()) == list(range(1, 28))
    for k, (meta, df) in enumerate(_logs(ses)[:3], start=1):
        mine = alone[alone.trajectory == k]
        assert len(mine) == len(df)
        assert np.allclose(mine["fs_z_N"].to_numpy(), df["fs_z_N"].to_numpy(), atol=1e-3)
    assert ses.rig["compensation"] == "nominal" and ses.rig["gains_name"] == "table_2_2"
