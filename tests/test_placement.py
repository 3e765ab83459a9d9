"""Placement variability (the finger re-placed at every trajectory): each trajectory's new placement moves the nail and the
colour pattern as the geometry says, and the truth follows."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fingernail.acquisition.sim import CameraParams, Perfusion, FingerPose, SubjectParams, make_subject, render
from fingernail.acquisition.sim.placement import Placement, PlacementParams, draw_placement

CAM = CameraParams(frame_width=512, frame_height=384, finger_scale=0.5, read_noise_dn=0.0, shot_dn_per_e=0.0,
                   drift_amplitude=(0.0, 0.0))
STILL = SubjectParams(cardiac_pulse=False, vasomotion=False, slow_pooling=False)


@pytest.fixture(scope="module")
def index():
    return make_subject(5, "index", params=STILL, camera=CAM)


def shot(subj, f=(0.0, 0.0, 0.0), placement=None):
    f = np.asarray(f, float)
    return render(subj, f, Perfusion.settled(subj, f), FingerPose(), "white", np.random.default_rng(0), CAM,
                  placement=placement)


def test_placements_are_drawn_with_the_stated_spreads_and_off_means_none():
    assert draw_placement(np.random.default_rng(0), PlacementParams(enabled=False), 13.6, 0.0) == Placement()
    assert PlacementParams().enabled                       # re-placement is the default
    rng = np.random.default_rng(1)
    p = PlacementParams(enabled=True)
    draws = [draw_placement(rng, p, 13.6, 0.0) for _ in range(4000)]
    assert np.std([d.roll_deg for d in draws]) == pytest.approx(3.0, rel=0.05)
    assert np.std([d.contact_mm for d in draws], axis=0) == pytest.approx([1.0, 1.5], rel=0.05)
    # the nail moves sideways by 6 mm · sin(roll); the pattern by half the contact shift, distal = −y
    for d in draws[:20]:
        assert d.nail_shift_px == pytest.approx(6.0 * np.sin(np.deg2rad(d.roll_deg)) * 13.6)
        assert d.pattern_shift_px == (round(0.5 * d.contact_mm[0] * 13.6), round(-0.5 * d.contact_mm[1] * 13.6))
    twice = draw_placement(np.random.default_rng(1), replace(p, scale=2.0), 13.6, 0.0)
    once = draw_placement(np.random.default_rng(1), p, 13.6, 0.0)
    assert twice.roll_deg == pytest.approx(2 * once.roll_deg)


def test_a_roll_moves_the_nail_over_the_outline_and_the_truth_with_it(index):
    _, rest = shot(index)
    img, rolled = shot(index, placement=Placement(nail_shift_px=4.0))
    # index finger: canonical x is image x (up to the finger's few degrees of tilt)
    move = rolled.nail.mean(axis=0) - rest.nail.mean(axis=0)
    assert move[0] == pytest.approx(4.0 * np.cos(index.ref_angle_rad), abs=0.15) and abs(move[1]) < 0.5
    # the silhouette's sides stay (its distal cap follows the nail, as under Fx: one field)
    moved_outline = np.abs(rolled.finger - rest.finger).max(axis=1)
    assert np.median(moved_outline) < 0.05 and moved_outline.max() <= 4.0 + 1e-6
    # and the image: the nail's edge sits on the moved truth (green rises across the lateral nail edge)
    row = int(round(rolled.nail[:, 1].mean()))
    right = rolled.nail[np.abs(rolled.nail[:, 1] - row) < 1.0][:, 0].max()
    g = img[row, :, 1].astype(float)
    grad = np.abs(np.diff(g))
    near = np.arange(int(right) - 6, int(right) + 7)
    assert abs(near[np.argmax(grad[near])] + 0.5 - right) <= 1.5


def test_the_colour_pattern_moves_with_the_contact_point(index):
    rest, _ = shot(index)
    # the colour of a settled 6 N press without its deformation: the pattern alone
    blanched = Perfusion.settled(index, np.array([0.0, 0.0, -6.0]))
    base, moved = (render(index, np.zeros(3), blanched, FingerPose(), "white", np.random.default_rng(0), CAM,
                          placement=p)[0] for p in (None, Placement(pattern_shift_px=(0, -6))))

    def darkening_centroid(img):
        # the reddening of the proximal nail and the skin beside it: well inside the finger (the
        # whitening at the very tip partly leaves the finger when moved distally)
        w = np.clip(np.float64(rest[..., 1]) - img[..., 1], 0, None)
        ys, xs = np.indices(w.shape)
        return np.array([(w * xs).sum(), (w * ys).sum()]) / w.sum()

    shift = darkening_centroid(moved) - darkening_centroid(base)
    # 6 patch px distally (−y) is 6 image px up for an index finger (scale 1 at Pose())
    assert shift[1] == pytest.approx(-6.0, abs=1.0) and abs(shift[0]) < 0.5


def test_a_session_draws_one_placement_per_trajectory(tmp_path):
    from fingernail.acquisition.sim.session import SessionConfig, run_session
    from fingernail.io import read_truth

    cfg = SessionConfig(subject="S01", finger="index", led="white", study_seed=3, grid_density="coarse",
                        camera=CameraParams(frame_width=352, frame_height=288, finger_scale=0.4, aoi=None),
                        placement=PlacementParams(enabled=True))
    run_session(cfg, tmp_path / "raw", tmp_path / "truth")
    table, _ = read_truth(tmp_path / "truth" / "S01" / "index_white")
    per = table.groupby("trajectory")["placement_roll_deg"]
    assert (per.nunique() == 1).all()                        # constant within a trajectory
    assert (table.loc[table["trajectory"] == 1, "placement_roll_deg"] == 0).all()   # the reference
    assert per.first().iloc[1:].nunique() == len(per) - 1    # a new one for every later trajectory
    assert np.std(per.first().iloc[1:]) == pytest.approx(3.0, rel=0.5)


@pytest.mark.parametrize("shift", [(0, -15), (9, 4), (-3000, 0), (0, 3000)])
def test_a_pattern_moved_partly_or_wholly_off_the_patch_renders(index, shift):
    """What a shift moves beyond the patch is dropped, never wrapped or an error; a pattern
    moved wholly off it leaves the rest colour (with the pulse and vasomotion running)."""
    subj = make_subject(5, "index", camera=CAM)           # physiology on: the pulse's blanch maps move too
    press = np.array([0.0, 0.0, -6.0])
    img, t = render(subj, press, Perfusion.settled(subj, press), FingerPose(), "white", np.random.default_rng(0), CAM,
                    t_s=3.0, placement=Placement(pattern_shift_px=shift))
    assert img.shape == (CAM.frame_height, CAM.frame_width, 3) and np.isfinite(t.nail).all()
    if max(abs(v) for v in shift) > 1000:
        rest, _ = render(subj, press, Perfusion.initial(subj), FingerPose(), "white", np.random.default_rng(0), CAM,
                         t_s=3.0)
        assert np.array_equal(img, rest)


def test_another_visit_re_placed_once_half_way_keeps_the_person_and_changes_the_session(tmp_path):
    """A visit re-keys the session's streams (a new region order and placements) but not the
    person; ``replace_at=(14,)`` keeps the first placement until trajectory 14, then one new one."""
    from dataclasses import replace as dc_replace

    from fingernail.acquisition.sim.session import SessionConfig, run_session
    from fingernail.io import read_session, read_truth

    base = SessionConfig(subject="S01", finger="index", led="white", study_seed=3, grid_density="coarse",
                         camera=CameraParams(frame_width=352, frame_height=288, finger_scale=0.4, aoi=None))
    cfg = dc_replace(base, visit="visit 2", placement=PlacementParams(replace_at=(14,)))
    assert cfg.seed_key == "S01/index_white/visit 2" and base.seed_key == "S01/index_white"
    run_session(cfg, tmp_path / "raw", tmp_path / "truth")
    table, _ = read_truth(tmp_path / "truth" / "S01" / "index_white")
    roll = table.groupby("trajectory")["placement_roll_deg"].first()
    assert (roll.loc[:13] == 0).all()                         # the first placement, kept
    assert roll.loc[14] != 0 and (roll.loc[14:] == roll.loc[14]).all()   # one new placement, kept
    from fingernail.acquisition.session import plan_session
    assert read_session(tmp_path / "raw" / "S01" / "index_white").region_order != \
        plan_session(3, base.sid, base.grid, base.grid_density).region_order
