"""The second rig: a fixed force sensor the simulated subject presses on (§2.2.2's limits of a
person), its sessions in the data contract, and its comparison with the maglev rig."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fingernail.acquisition.devices import ForceRig
from fingernail.acquisition.sim.press import PRESS_TRAJECTORY, FixedSensorRig, PressParams
from fingernail.acquisition.sim.session import RIG_KINDS, SessionConfig, run_session
from fingernail.acquisition.trajectory import run_trajectories
from fingernail.evaluation.rig_comparison import captures, compare_dataset, held, paired_tests
from fingernail.io import SessionId, read_session
from fingernail.io.forces import read_forces

QUIET = PressParams(noise_cv=0.0, noise_floor_N=0.0, tremor_N=0.0)


def hold(person: PressParams, target: np.ndarray, seconds: float, seed: int = 0, rig: FixedSensorRig | None = None):
    """The person pressing towards a constant ``target`` for ``seconds``; the rig and its block."""
    rig = rig or FixedSensorRig("index", [person], np.random.default_rng(seed))
    n = int(seconds / rig.dt_s)
    desired = np.broadcast_to(np.asarray(target, float)[None, :, None], (n, 3, 1)).copy()
    return rig, rig.run(desired, np.ones(1, bool))


def settle_time(block, target, tol=0.05) -> float:
    """First time after which the force stays within ``tol`` of ``target`` on every axis."""
    f = block.contact_force[:, :, 0]
    out = np.flatnonzero((np.abs(f - target) > tol).any(axis=1))
    return (out[-1] + 1) * 1e-3 if out.size else 0.0


def test_the_fixed_sensor_is_a_force_rig_without_a_flotor():
    rig, block = hold(PressParams(), [0.0, 0.0, -2.0], 2.0)
    assert isinstance(rig, ForceRig)
    assert rig.settings()["kind"] == "fixed_sensor"
    assert not block.pose.any() and not block.command.any() and not block.out_of_workspace.any()
    with pytest.raises(ValueError, match="no flotor angles"):
        rig.run(np.zeros((5, 3, 1)), np.ones(1, bool), desired_angles_rad=np.zeros((5, 3, 1)))


def test_a_person_reacts_late_then_reaches_and_holds_the_target():
    person = PressParams(reaction_delay_s=0.3)
    rig, block = hold(person, [0.5, 1.0, -3.0], 6.0)
    f = block.contact_force[:, :, 0]
    # nothing changes within the reaction time (the preload of place_finger is 0 N)
    assert np.abs(f[:280]).max() < 0.08
    assert np.abs(f[400]).max() > 0.1
    last = f[-1000:]
    np.testing.assert_allclose(last.mean(axis=0), [0.5, 1.0, -3.0], atol=0.1)
    # signal-dependent noise: σ ≈ cv·|F| + floor while holding (an OU fluctuation, plus tremor)
    sd = np.std(block.wrench[-3000:, 2, 0])
    expected = person.noise_cv * np.linalg.norm([0.5, 1.0, 3.0]) + person.noise_floor_N
    assert 0.4 * expected < sd < 2.0 * expected


def test_two_directions_at_once_are_slower_than_one():
    """§2.2.2: "independently controlling normal force and shear force was nearly impossible"."""
    normal_only = settle_time(hold(QUIET, [0.0, 0.0, -3.0], 12.0)[1], [0.0, 0.0, -3.0])
    both = settle_time(hold(QUIET, [2.0, 0.0, -3.0], 12.0)[1], [2.0, 0.0, -3.0])
    assert both > 1.3 * normal_only
    # pressing pushes the pad distally: a pure normal target first shows spurious distal shear
    block = hold(QUIET, [0.0, 0.0, -4.0], 3.0)[1]
    assert block.contact_force[:, 1, 0].max() > 0.2


def test_fatigue_grows_with_force_and_time_and_recovers_at_rest():
    light, _ = hold(QUIET, [0.0, 0.0, -2.0], 60.0)
    heavy, _ = hold(QUIET, [0.0, 0.0, -4.0], 60.0)
    # (|F| / F_fatigue)² / T: twice the force, four times the fatigue
    assert heavy.fatigue[0] == pytest.approx(4 * light.fatigue[0], rel=0.1)
    assert heavy.fatigue[0] == pytest.approx(60.0 * (4.0 / 4.0) ** 2 / QUIET.fatigue_time_s, rel=0.1)
    before = heavy.fatigue[0]
    heavy.rest(QUIET.recovery_time_s)
    assert heavy.fatigue[0] == pytest.approx(before * np.exp(-1.0))
    # a tired person is slower: the same target takes longer
    fresh = settle_time(hold(QUIET, [1.0, 0.0, -3.0], 15.0)[1], [1.0, 0.0, -3.0])
    tired_rig = FixedSensorRig("index", [QUIET], np.random.default_rng(0))
    tired_rig.fatigue[:] = 1.0
    tired = settle_time(hold(QUIET, [1.0, 0.0, -3.0], 15.0, rig=tired_rig)[1], [1.0, 0.0, -3.0])
    assert tired > 1.5 * fresh


def test_the_pad_never_pulls_and_slips_at_the_friction_cone():
    person = PressParams(mu_s=0.8, mu_k=0.6)
    _, block = hold(person, [3.0, 0.0, -2.0], 8.0)        # asks for shear beyond μ_s·normal
    f = block.contact_force[:, :, 0]
    assert (f[:, 2] <= 0).all()
    shear, normal = np.hypot(f[:, 0], f[:, 1]), -f[:, 2]
    assert (shear <= person.mu_s * normal + 1e-9).all()
    assert block.slipping[:, 0].any()


# ----------------------------------------------------------------------------- sessions

SMALL_SIM = {"grid_density": "coarse",
             "camera": {"frame_width": 320, "frame_height": 240, "aoi": [64, 48, 192, 144], "finger_scale": 0.375}}


@pytest.fixture(scope="module")
def sensor_session(tmp_path_factory):
    from fingernail.workflow.simulate import session_config

    root = tmp_path_factory.mktemp("fixed")
    cfg = session_config("S01", "index", "white", 7, {**SMALL_SIM, "rig": {"kind": "fixed_sensor"}})
    return cfg, run_session(cfg, root / "raw", root / "truth")


def test_a_fixed_sensor_session_is_in_the_data_contract(sensor_session, tmp_path):
    from fingernail.workflow.ingest import decode_forces, ingest_logs

    cfg, summary = sensor_session
    session = read_session(summary.raw_dir)
    assert cfg.rig_kind == "fixed_sensor" and session.rig["kind"] == "fixed_sensor"
    assert session.rig["trajectory"] == PRESS_TRAJECTORY.as_dict()
    ingest_logs(str(summary.raw_dir), str(tmp_path / "log.parquet"))
    decode_forces(str(summary.raw_dir), str(tmp_path / "log.parquet"), str(tmp_path / "forces.parquet"), workers=1)
    forces = read_forces(tmp_path / "forces.parquet")
    assert len(forces) == session.n_images
    # each image's force is the sensor's at its capture, as the rule held it to its target
    caps = captures(summary.raw_dir)
    np.testing.assert_allclose(forces[["log_fx_N", "log_fy_N", "log_fz_N"]].to_numpy(),
                               caps[["fs_x_N", "fs_y_N", "fs_z_N"]].to_numpy(), atol=2e-5)
    assert held(caps, PRESS_TRAJECTORY.settle_abs_N, PRESS_TRAJECTORY.settle_rel).mean() > 0.5


def test_a_person_is_slower_than_the_maglev_on_the_same_plan(sensor_session, tmp_path):
    from dataclasses import replace

    cfg, sensor = sensor_session
    maglev = run_session(replace(cfg, rig_kind="maglev"), tmp_path / "raw", tmp_path / "truth")
    assert maglev.session.region_order == sensor.session.region_order and maglev.session.grid == sensor.session.grid
    assert sensor.active_s > 1.5 * maglev.active_s


def test_rig_kinds_are_checked():
    assert RIG_KINDS == ("maglev", "fixed_sensor")
    with pytest.raises(ValueError, match="rig_kind must be one of"):
        SessionConfig("S01", "index", "white", 1, rig_kind="load_cell")
    with pytest.raises(ValueError, match="a fixed sensor has none"):
        run_session(SessionConfig("S01", "index", "white", 1, rig_kind="fixed_sensor", forced_faults=((1, 0),)),
                    "/nonexistent/raw", "/nonexistent/truth")


def test_one_trajectory_of_a_fixed_sensor_is_the_same_in_short_blocks():
    from fingernail.acquisition.session import plan_session

    plan = plan_session(3, SessionId("S02", "thumb", "green"), grid_density="coarse")
    logs = []
    for block in (None, 20):
        rig = FixedSensorRig("thumb", [PressParams()], np.random.default_rng(5))
        logs.append(run_trajectories(rig, plan.targets[:1], PRESS_TRAJECTORY, np.random.default_rng(1),
                                     max_block_ticks=block)[0].log)
    # the noise is drawn tick after tick whatever the blocks, so the display's short blocks change nothing
    assert len(logs[0]["t_s"]) > 1000
    for c in logs[0]:
        np.testing.assert_array_equal(logs[0][c], logs[1][c])


# ----------------------------------------------------------------------------- the comparison

def test_the_maglev_and_the_fixed_sensor_compared_on_one_person(tmp_path):
    from fingernail.workflow.rigs import compare_rigs_on

    table = compare_rigs_on("S01/index_white", 7, SMALL_SIM, str(tmp_path / "row.parquet"), n_splits=20)
    assert set(table["rig"]) == {"maglev", "fixed_sensor"}
    m, s = (table.set_index("rig").loc[r] for r in ("maglev", "fixed_sensor"))
    assert m["equal_time_s"] == m["session_s"] < s["session_s"]
    assert m["images_per_hour"] > s["images_per_hour"]
    assert s["n_images_at_T"] < s["n_images"] and m["n_images_at_T"] == m["n_images"]
    assert m["tracking_rms_N"] < s["tracking_rms_N"]
    assert m["coverage_at_T"] >= s["coverage_at_T"]
    # each rig's EigenNail beats the mean predictor on the same images and splits
    assert (table["eigennail_rms_N"] < 0.5 * table["mean_predictor_rms_N"]).all()
    assert pd.read_parquet(tmp_path / "row.parquet").shape == table.shape


def test_paired_tests_are_the_paired_t_test():
    rng = np.random.default_rng(0)
    rows = []
    for i in range(5):
        base = rng.normal(size=4)
        for rig, shift in (("maglev", 0.0), ("fixed_sensor", 1.0)):
            rows.append({"dataset": f"S0{i + 1}/index_white", "rig": rig, "images_per_hour": 1000 + base[0] - 300 * shift,
                         "coverage_at_T": 0.9 + 0.01 * base[1], "tracking_rms_N": 0.01 + 0.05 * shift + 0.001 * base[2],
                         "eigennail_rms_N": 0.3 + 0.01 * base[3] + 0.02 * shift + 0.01 * rng.normal()})
    table = pd.DataFrame(rows)
    tests = paired_tests(table).set_index("measure")
    e = table.pivot(index="dataset", columns="rig", values="eigennail_rms_N")
    d = e["fixed_sensor"] - e["maglev"]
    assert tests.loc["eigennail_rms_N", "difference"] == pytest.approx(d.mean())
    assert tests.loc["eigennail_rms_N", "p_value"] == pytest.approx(stats.ttest_rel(e["fixed_sensor"], e["maglev"]).pvalue)
    half = stats.t.ppf(0.975, 4) * d.std(ddof=1) / np.sqrt(5)
    assert tests.loc["eigennail_rms_N", "ci95_high"] == pytest.approx(d.mean() + half)
    assert tests.loc["images_per_hour", "difference"] == pytest.approx(-300.0)
