"""The 2-D-to-3-D registration (§3.2.1): ink marks and a stereo pair in the simulator, the
finger's 3-D model from the pair, and each image's pose through its marks."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.sim import CameraParams
from fingernail.acquisition.sim.devices import SimCamera, SimLedBox
from fingernail.acquisition.sim.ink import InkParams, mark_centres, relief_px, stereo_view
from fingernail.acquisition.sim.perfusion import Perfusion
from fingernail.acquisition.sim.placement import Placement
from fingernail.acquisition.sim.pose import FingerPose
from fingernail.acquisition.sim.session import SessionConfig, run_session
from fingernail.acquisition.sim.subject import make_subject
from fingernail.io import DataError, read_session
from fingernail.io.stereo import StereoCalibration, read_stereo_pair
from fingernail.registration import marks3d as m3

CAM = CameraParams(frame_width=352, frame_height=288, aoi=(0, 0, 352, 288), finger_scale=0.5, bits=8)
INK = InkParams(enabled=True)


@pytest.fixture(scope="module", params=[("index", "white"), ("thumb", "green")], ids=["index_white", "thumb_green"])
def rig(request):
    """A finger with marks, its camera, its stereo pair and the model triangulated from it."""
    finger, led = request.param
    subject = make_subject(5, finger, camera=CAM)
    camera = SimCamera(subject, CAM, SimLedBox(led), np.random.default_rng(3), ink=INK)
    first, second, cal, true_marks = camera.stereo_pair(Perfusion.initial(subject))
    calibration = StereoCalibration.from_dict(cal, "test")
    model = m3.triangulate(m3.detect_marks(first), m3.detect_marks(second), calibration)
    return subject, camera, calibration, true_marks, model


def nearest(a, b):
    """For each point of ``a``, the index of and the distance to the nearest point of ``b``."""
    d = np.linalg.norm(np.asarray(a)[:, None] - np.asarray(b)[None], axis=2)
    return d.argmin(1), d.min(1)


def test_every_mark_is_found_in_both_views_to_a_fraction_of_a_pixel(rig):
    subject, camera, cal, true_marks, model = rig
    n = len(mark_centres(subject, INK))
    assert len(model.points) == n            # every mark, and nothing of the rig, in the model
    _, err = nearest(model.points[:, :2], true_marks[0])
    assert err.max() < 0.3
    # the second view squashes the marks on the relief's falling side: their blobs' centroids
    # sit a little off the image of their centres, but each is found
    camera.set_scene(np.zeros(3), Perfusion.initial(subject), FingerPose())   # the pair's scene
    second = m3.detect_marks(camera.capture(0.0, view=stereo_view(subject, INK)))
    _, err2 = nearest(true_marks[1], second)
    assert len(second) == n and err2.max() < 1.0


def test_the_stereo_heights_are_the_simulated_relief(rig):
    """Known values: the triangulated height of each mark is the simulator's relief where the
    mark is, nearer than the marks' heights are to each other."""
    subject, camera, cal, true_marks, model = rig
    relief = relief_px(subject, INK)
    centres = mark_centres(subject, INK)
    j, _ = nearest(model.points[:, :2], true_marks[0])
    truth = np.array([relief[int(round(y)), int(round(x))] for x, y in centres[j]])
    error = np.abs(model.points[:, 2] - truth)
    assert np.mean(error) < 0.4 * np.mean(np.abs(truth - truth.mean())) and error.max() < 4.0


@pytest.mark.parametrize("roll_deg", [-4.0, 4.0])
def test_a_rolled_pressed_moved_finger_is_registered_to_its_marks(rig, roll_deg):
    """An image with the finger rolled about its axis, pressed and moved: the pose through its
    marks puts the model's marks within half a pixel of where the image shows them, where the
    unregistered model is pixels off."""
    subject, camera, cal, true_marks, model = rig
    nail_height_px = INK.nail_height_mm * subject.px_per_mm
    placement = Placement(nail_shift_px=float(nail_height_px * np.sin(np.deg2rad(roll_deg))), roll_deg=roll_deg)
    camera.set_scene(np.array([0.5, -0.3, -2.0]), Perfusion.initial(subject), FingerPose(3.0, -2.0, 0.01, 1.01),
                     placement)
    image = camera.capture(10.0)
    truth = camera.last_truth.marks
    fit = m3.register_image(model, m3.detect_marks(image))
    assert fit.converged and fit.n_matched >= len(model.points) - 1
    registered = np.median(nearest(fit.pose.project(model.points), truth)[1])
    unregistered = np.median(nearest(model.points[:, :2], truth)[1])
    assert registered < 0.6 and registered < 0.2 * unregistered, (registered, unregistered)


@settings(max_examples=20, deadline=None)
@given(roll_deg=st.floats(3.0, 10.0), sign=st.sampled_from([-1.0, 1.0]), seed=st.integers(0, 1000))
def test_the_3d_pose_follows_a_roll_that_no_similarity_of_the_marks_can(roll_deg, sign, seed):
    """Known case: marks at heights spread over 80 px, the finger rolled about its long (y)
    axis. The weak-perspective pose recovers the roll and puts every mark within the noise; the
    flat finger's similarity leaves the height-dependent shift (spread × sin roll)."""
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(0, 200, 10), rng.uniform(0, 200, 10), np.linspace(0, 80, 10)])
    roll = np.deg2rad(sign * roll_deg)
    rot = np.array([[np.cos(roll), 0, np.sin(roll)], [0, 1, 0], [-np.sin(roll), 0, np.cos(roll)]])
    x = X @ rot[:2].T + np.array([5.0, -3.0]) + rng.normal(0, 0.05, (10, 2))
    pose = m3.fit_pose(X, x)
    flat = m3.fit_similarity(X, x)
    err3d = np.abs(pose.project(X) - x).max()
    err2d = np.abs(flat.project(X) - x).max()
    assert err3d < 0.25 and err2d > 0.2 * 80 * np.sin(np.deg2rad(roll_deg))
    assert pose.tilt_rad[0] == pytest.approx(np.sin(roll), abs=0.01)


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(0.8, 1.2), angles=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
       shift=st.tuples(st.floats(-30, 30), st.floats(-30, 30)), seed=st.integers(0, 1000))
def test_a_scaled_orthographic_pose_is_recovered_exactly_from_its_projections(scale, angles, shift, seed):
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(0, 200, 8), rng.uniform(0, 200, 8), rng.uniform(0, 60, 8)])
    ax, ay, az = angles
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    M = scale * (rz @ ry @ rx)[:2]
    x = X @ M.T + np.asarray(shift)
    pose = m3.fit_pose(X, x)
    np.testing.assert_allclose(pose.project(X), x, atol=1e-6)
    assert pose.scale == pytest.approx(scale, rel=1e-9)
    # the detections in any order give the same pairs
    perm = rng.permutation(len(x))
    pairs = set(zip(*m3.match_marks(X[:, :2], x, radius_px=4.0)))
    mi, di = m3.match_marks(X[:, :2], x[perm], radius_px=4.0)
    assert set(zip(mi, perm[di])) == pairs


@settings(max_examples=30, deadline=None)
@given(theta=st.floats(-0.3, 0.3), shift=st.tuples(st.floats(-40, 40), st.floats(-40, 40)),
       noise=st.floats(0, 0.3), seed=st.integers(0, 1000))
def test_marks_moved_in_the_image_plane_are_matched_to_their_own_model_marks(theta, shift, noise, seed):
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid([0.0, 60.0, 120.0], [0.0, 60.0, 120.0]), -1).reshape(-1, 2)
    model = grid + rng.uniform(-15, 15, grid.shape)      # marks drawn at least 30 px apart
    c, s = np.cos(theta), np.sin(theta)
    moved = model @ np.array([[c, -s], [s, c]]).T + np.asarray(shift) + rng.normal(0, noise, model.shape)
    perm = rng.permutation(len(moved))
    mi, di = m3.match_marks(model, moved[perm], radius_px=4.0)
    assert len(mi) == len(model)
    np.testing.assert_array_equal(perm[di], mi)


def test_landmarks_lifted_onto_the_model_project_back_to_themselves(rig):
    subject, camera, cal, true_marks, model = rig
    pose = m3.MarksPose(np.array([[0.99, -0.05, 0.06], [0.05, 0.99, -0.02]]), np.array([4.0, -3.0]))
    landmarks = np.random.default_rng(0).uniform(60, 220, (30, 2))
    lifted = m3.lift_landmarks(model, pose, landmarks)
    np.testing.assert_allclose(pose.project(lifted), landmarks, atol=1e-6)
    np.testing.assert_allclose(lifted[:, 2], model.height(lifted[:, :2]), atol=1e-9)


def test_too_few_paired_marks_is_a_clear_error(rig):
    subject, camera, cal, true_marks, model = rig
    with pytest.raises(ValueError, match="pair with the second.s.*model needs 4"):
        m3.triangulate(model.points[:3, :2], model.points[:3, :2], cal)


@pytest.fixture(scope="module")
def marked_session(tmp_path_factory):
    root = tmp_path_factory.mktemp("marked")
    cfg = SessionConfig(subject="S01", finger="index", led="white", study_seed=3, grid="cartesian",
                        grid_density="coarse", camera=CAM, ink=INK)
    run_session(cfg, root / "raw", root / "truth")
    return root


def test_a_marked_session_records_its_stereo_pair_and_registers_every_image(marked_session):
    """Through the data contract: the stereo pair and its calibration in session.json, the
    model from them, every image registered, its marks within a pixel of the truth where an
    unregistered image's are several pixels off."""
    from fingernail.io import read_image

    raw = marked_session / "raw" / "S01" / "index_white"
    session = read_session(raw)
    first, second, cal = read_stereo_pair(raw, session.camera)
    model = m3.triangulate(m3.detect_marks(first), m3.detect_marks(second), cal)
    truth = np.load(marked_session / "truth" / "S01" / "index_white" / "marks.npz")
    assert truth["marks"].shape == (session.n_images, len(model.points), 2)
    errors, baseline = [], []
    for k in range(0, session.n_images, 7):
        image = read_image(raw / "images" / f"{k + 1:06d}.png")
        fit = m3.register_image(model, m3.detect_marks(image))
        assert fit.converged, k
        errors.append(np.median(nearest(fit.pose.project(model.points), truth["marks"][k])[1]))
        baseline.append(np.median(nearest(model.points[:, :2], truth["marks"][k])[1]))
    assert np.median(errors) < 0.5 and np.median(errors) < 0.2 * np.median(baseline)
    assert json.loads((raw / "session.json").read_text())["camera"]["stereo"]["angle_deg"] == INK.stereo_angle_deg


def test_a_session_without_marks_has_no_stereo_pair_to_register_with(marked_session, tmp_path):
    raw = marked_session / "raw" / "S01" / "index_white"
    session = read_session(raw)
    camera = {k: v for k, v in session.camera.items() if k != "stereo"}
    with pytest.raises(DataError, match="session.json.*no stereo pair.*without fiducial marks"):
        read_stereo_pair(raw, camera)


def test_a_template_without_marks_is_refused_and_a_failed_data_set_keeps_every_image(rig):
    """The method fails on a data set whose marks it cannot see (very dark skin under the green
    LED): the registration says so, and the workflow's table keeps every image, flagged."""
    subject, camera, cal, true_marks, model = rig
    bare = SimCamera(subject, CAM, SimLedBox("white"), np.random.default_rng(4))
    bare.set_scene(np.zeros(3), Perfusion.initial(subject), FingerPose())
    image = bare.capture(0.0)
    with pytest.raises(ValueError, match="template image shows 0 marks.*cannot be lifted"):
        m3.register_marks([[image]], model, image, np.zeros((5, 2)))
    table = m3.failed_marks_table(7, np.arange(10.0).reshape(5, 2))
    assert len(table) == 7 and not table["converged"].any()
    assert all(row == list(np.arange(10.0)) for row in table["landmarks"])


@settings(max_examples=20, deadline=None)
@given(scale=st.floats(0.8, 1.2), theta=st.floats(-0.5, 0.5), shift=st.tuples(st.floats(-30, 30), st.floats(-30, 30)))
def test_the_flat_finger_pose_is_the_similarity_of_the_marks(scale, theta, shift):
    """The ablation ``pose="similarity"``: a 2-D similarity of the marks is recovered exactly, and
    it carries no depth (a landmark's height does not move it)."""
    X = np.column_stack([np.random.default_rng(1).uniform(0, 200, (8, 2)), np.linspace(0, 70, 8)])
    c, s = scale * np.cos(theta), scale * np.sin(theta)
    x = X[:, :2] @ np.array([[c, -s], [s, c]]).T + np.asarray(shift)
    pose = m3.fit_similarity(X, x)
    np.testing.assert_allclose(pose.project(X), x, atol=1e-6)
    assert pose.scale == pytest.approx(scale) and pose.theta_rad == pytest.approx(theta)
    assert np.all(pose.matrix[:, 2] == 0)
    with pytest.raises(ValueError, match="pose must be one of"):
        m3.MarksParams(pose="affine")
