"""Rig identification (§2.4.3, appendix A.2): the kinematic model and its calibration, the
tape-corner extraction, and the inertial least squares."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.devices import CalibrationCamera, PoseServo
from fingernail.acquisition.identify.corners import CornerParams, find_corners
from fingernail.acquisition.identify.experiments import calibration_poses, run_kinematic
from fingernail.acquisition.identify.inertial import (InertialParams, excitation_setpoints, identify_inertial,
                                                      phi_of, regressor, table_form, table_of)
from fingernail.acquisition.identify.kinematic import TABLE_A1, calibrate, jacobian, project
from fingernail.acquisition.sim.fiducial import KinematicTruth, SimFiducialCamera, render_tape
from fingernail.acquisition.sim.flotor import ActuatorModel, FlotorParams, dynamics_terms, perturbed_params, rotation_zyx
from fingernail.acquisition.sim.hardware import RigHardware, study_hardware
from fingernail.acquisition.sim.servo import ServoParams, SimServoFlotor

EXACT_SENSING = ServoParams(position_noise_m=0.0, angle_noise_rad=0.0)


def _truth(seed=3):
    return KinematicTruth.draw(np.random.default_rng(seed), 48.4e-3).phi


# ------------------------------------------------------------------ kinematic model
@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_jacobian_is_the_derivative_of_the_projection(seed):
    rng = np.random.default_rng(seed)
    phi = KinematicTruth.draw(rng, 48.1e-3).phi
    poses = calibration_poses(rng, 3)
    J = jacobian(phi, poses)
    eps = 1e-7
    for k in range(15):
        d = np.zeros(15)
        d[k] = eps
        numeric = (project(phi + d, poses) - project(phi - d, poses)) / (2 * eps)
        assert np.allclose(J[..., k], numeric, rtol=1e-5, atol=1e-2), f"column {k}"


def test_table_a1_puts_the_tape_in_the_middle_of_the_frame():
    # A.12–A.13 with u0 = −511, v0 = −384, f = −3600: Table A.1's camera sees the tape centred
    uv = project(TABLE_A1, np.zeros((1, 6)))[0]
    assert np.allclose(uv.mean(0), [512, 384], atol=40)
    assert 300 < np.ptp(uv[:, 0]) < 500 and 250 < np.ptp(uv[:, 1]) < 450      # ≈ 27 × 24 mm at 12.9 px/mm


def test_gauss_newton_recovers_the_parameters_exactly_from_noise_free_points():
    rng = np.random.default_rng(0)
    truth = _truth()
    poses = calibration_poses(rng, 40)
    uv = project(truth, poses)
    uv[3, 1] = np.nan                                   # a corner out of the frame drops its equations
    uv[7] = np.nan
    fit = calibrate(uv, poses, TABLE_A1)                # start from the "manual measurements"
    assert fit.converged and fit.iterations <= 10
    assert np.allclose(fit.phi, truth, atol=1e-10)
    assert fit.n_points == 40 * 4 - 5
    assert 10 < fit.condition_number < 100              # identifiable by Schröer's heuristic, like the 53–54 reported


def test_a_shared_pose_error_per_view_widens_the_clustered_intervals():
    # the four corners of a view share its pose error: treating them as independent
    # understates the uncertainty; clustering by view (or the jackknife over views) does not
    rng = np.random.default_rng(11)
    truth = _truth()
    true_poses = calibration_poses(rng, 60)
    measured = true_poses + rng.normal(0, 1, true_poses.shape) * np.r_[[5e-6] * 3, [1e-4] * 3]
    uv = project(truth, true_poses) + rng.normal(0, 0.01, (60, 4, 2))
    fits = {c: calibrate(uv, measured, TABLE_A1, covariance=c) for c in ("image", "jackknife", "iid")}
    assert np.median(fits["image"].std / fits["iid"].std) > 1.3
    assert np.all((fits["jackknife"].std / fits["image"].std > 0.8) & (fits["jackknife"].std / fits["image"].std < 1.5))
    assert np.allclose(fits["image"].phi, fits["iid"].phi)                        # the estimate is the same


def test_calibration_refuses_too_little_data_and_unknown_options():
    with pytest.raises(ValueError, match="equations for 15 parameters"):
        calibrate(np.full((2, 4, 2), np.nan), np.zeros((2, 6)), TABLE_A1)
    with pytest.raises(ValueError, match="uv must be"):
        calibrate(np.zeros((3, 4, 2)), np.zeros((2, 6)), TABLE_A1)
    with pytest.raises(ValueError, match="covariance"):
        calibrate(np.zeros((2, 4, 2)), np.zeros((2, 6)), TABLE_A1, covariance="robust")


# ------------------------------------------------------------------ corners
def test_corners_of_a_rendered_view_are_found_to_a_twentieth_of_a_pixel():
    rng = np.random.default_rng(1)
    phi = _truth()
    for pose in calibration_poses(rng, 4):
        image, exact = render_tape(phi, pose, rng)
        assert image.shape == (768, 1024, 3) and image.dtype == np.uint8
        found = find_corners(image, project(TABLE_A1, pose[None])[0])     # labelled from the rough prediction
        assert not (np.isnan(exact) & np.isfinite(found)).any()          # a corner out of the frame is not made up
        # a corner well inside the frame is found (one a few pixels from the edge may not
        # be: its other side is out of view)
        inside = np.isfinite(exact).all(1) & (exact.min(1) > 15) & (exact[:, 0] < 1024 - 15) & (exact[:, 1] < 768 - 15)
        assert inside.sum() >= 2 and np.isfinite(found[inside]).all()
        ok = np.isfinite(found).all(1)
        assert np.abs(found[ok] - exact[ok]).max() < 0.1


def test_a_side_out_of_the_frame_loses_its_corners_and_keeps_the_others():
    rng = np.random.default_rng(2)
    phi = _truth()
    pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    phi_far = phi.copy()
    phi_far[0] += 20e-3                                 # camera offset: the tape runs off one edge
    image, exact = render_tape(phi_far, pose, rng)
    assert np.isnan(exact).any() and np.isfinite(exact).any()
    found = find_corners(image, project(phi_far, pose[None])[0])
    assert np.array_equal(np.isnan(found), np.isnan(exact))
    ok = np.isfinite(exact).all(1)
    assert np.abs(found[ok] - exact[ok]).max() < 0.05


def test_cornersubpix_refinement_is_offered_and_lands_near_the_corner():
    rng = np.random.default_rng(4)
    image, exact = render_tape(_truth(), np.zeros(6), rng)
    found = find_corners(image, exact, CornerParams(refine="cornersubpix"))
    assert np.abs(found - exact).max() < 0.5
    with pytest.raises(ValueError, match="refine"):
        find_corners(image, exact, CornerParams(refine="harris"))


def test_without_a_prediction_corners_come_anticlockwise_from_the_origin():
    rng = np.random.default_rng(5)
    image, exact = render_tape(_truth(), np.zeros(6), rng)
    found = find_corners(image)
    assert np.isfinite(found).all()
    nearest_origin = exact[int(np.argmin(np.hypot(*exact.T)))]
    assert np.abs(found[0] - nearest_origin).max() < 0.05
    (ax, ay), (bx, by) = found[1] - found[0], found[2] - found[1]
    turn = ax * by - ay * bx
    assert turn > 0                                       # anticlockwise in image coordinates (y down)
    assert np.abs(np.sort(found, 0) - np.sort(exact, 0)).max() < 0.05


def test_a_blank_view_has_no_corners():
    assert np.isnan(find_corners(np.full((768, 1024, 3), 30, np.uint8), project(TABLE_A1, np.zeros((1, 6)))[0])).all()


def test_the_kinematic_experiment_recovers_the_rig_through_the_device_interfaces():
    hw = RigHardware.draw(np.random.default_rng(9))
    rng = np.random.default_rng(10)
    servo = SimServoFlotor(hw.flotor, hw.actuator, rng)
    camera = SimFiducialCamera(hw.kinematic, servo, rng)
    assert isinstance(servo, PoseServo) and isinstance(camera, CalibrationCamera)
    exp = run_kinematic(servo, camera, calibration_poses(rng, 30), truth=hw.kinematic.phi)
    err = np.abs(exp.fit.phi - hw.kinematic.phi)
    assert err[6] < 0.05e-3                              # z_s to 50 µm (the dissertation: ± 0.5 mm)
    assert np.all(err[7:] < 0.05e-3) and np.all(err[0:2] < 0.1e-3)
    assert exp.points.found.all() and len(exp.points) == 120


# ------------------------------------------------------------------ inertial
def test_the_regressor_is_the_newton_euler_equations_of_the_flotor():
    rng = np.random.default_rng(6)
    p = perturbed_params(FlotorParams(), rng)
    n = 5
    pose = np.column_stack([rng.uniform(-5e-3, 5e-3, (n, 3)), rng.uniform(-0.1, 0.1, (n, 3))])
    vel, acc = rng.normal(0, 1, (n, 6)), rng.normal(0, 20, (n, 6))
    H, V, G = dynamics_terms(p, rotation_zyx(pose[:, 3:]), vel[:, 3:])
    expected = np.einsum("nij,nj->ni", H, acc) + V + G                       # A.3
    assert np.allclose(regressor(pose, vel, acc) @ phi_of(p), expected, rtol=1e-10, atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_table_form_is_the_inverse_of_the_linear_parameters(seed):
    p = perturbed_params(FlotorParams(), np.random.default_rng(seed))
    assert np.allclose(table_form(phi_of(p)), table_of(p), rtol=1e-10, atol=1e-15)


def test_excitation_steps_between_grid_poses_of_the_dissertation():
    sp = excitation_setpoints(np.random.default_rng(0), duration_s=80.0)
    assert sp.shape == (80_000, 6)
    assert np.allclose(sp[0], 0) and np.allclose(sp[-1], 0)
    assert set(np.round(np.unique(sp[:, :3]) * 1e3, 6)) <= {-6.0, -3.0, 0.0, 3.0, 6.0}
    assert set(np.round(np.rad2deg(np.unique(sp[:, 3:])), 6)) <= {-4.0, -2.0, 0.0, 2.0, 4.0}


def test_least_squares_recovers_the_inertial_parameters_from_a_noise_free_trajectory():
    rng = np.random.default_rng(7)
    true = perturbed_params(FlotorParams(), rng)
    servo = SimServoFlotor(true, ActuatorModel(), rng, params=EXACT_SENSING)
    log = servo.run_setpoints(excitation_setpoints(rng, duration_s=20.0))
    fit = identify_inertial(log.pose, log.command)
    assert np.allclose(fit.table, table_of(true), rtol=1e-6)
    assert fit.residual_rms.max() < 1e-9
    assert fit.condition_number < 10                     # the dissertation: 4.4


def test_the_interval_holds_the_true_flotor_on_a_noisy_trajectory():
    rng = np.random.default_rng(8)
    true = perturbed_params(FlotorParams(), rng)
    servo = SimServoFlotor(true, ActuatorModel(), rng)
    log = servo.run_setpoints(excitation_setpoints(rng, duration_s=40.0))
    fit = identify_inertial(log.pose, log.command)
    z = (fit.table - table_of(true)) / fit.table_std
    assert np.abs(z).max() < 3.5
    lo, hi = fit.interval()
    assert ((lo <= table_of(true)) & (table_of(true) <= hi)).mean() >= 0.8


def test_a_coil_gain_error_is_absorbed_by_the_identified_parameters():
    # eq. 2.3 cannot tell a coil gain from the mass (gravity scales both): the identified
    # model is the one the commands see, not the rigid body
    rng = np.random.default_rng(9)
    true = perturbed_params(FlotorParams(), rng)
    act = ActuatorModel(error=np.diag([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]))       # F_z coil 5 % strong
    servo = SimServoFlotor(true, act, rng, params=EXACT_SENSING)
    log = servo.run_setpoints(excitation_setpoints(rng, duration_s=20.0))
    fit = identify_inertial(log.pose, log.command)
    assert fit.table[0] == pytest.approx(true.mass_kg / 1.05, rel=2e-3)


def test_identification_rejects_bad_logs():
    with pytest.raises(ValueError, match="finite"):
        identify_inertial(np.full((5000, 6), np.nan), np.zeros((5000, 6)))
    with pytest.raises(ValueError, match="equal"):
        identify_inertial(np.zeros((5000, 6)), np.zeros((5000, 5)))
    with pytest.raises(ValueError, match="too few"):
        identify_inertial(np.zeros((100, 6)), np.zeros((100, 6)))
    with pytest.raises(ValueError, match="weighting"):
        identify_inertial(np.zeros((5000, 6)), np.zeros((5000, 6)), params=InertialParams(weighting="robust"))


def test_one_rig_per_study():
    a, b = study_hardware(5), study_hardware(5)
    assert a.flotor == b.flotor and np.array_equal(a.kinematic.phi, b.kinematic.phi)
    assert study_hardware(6).flotor != a.flotor
    assert a.kinematic.phi[6] == a.flotor.z_s_m
