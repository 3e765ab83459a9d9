"""Adaptive calibration sessions: the choices, the closed loop on the simulated rig, the comparison."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.acquisition.adaptive import (STRATEGIES, DesignChooser, DesignParams, d_optimal_choice,
                                             maximin_choice, share_count, uncertainty_choice)
from fingernail.acquisition.grids import GridSpec, make_grid, region_points
from fingernail.acquisition.sim import CameraParams
from fingernail.acquisition.sim.session import SessionConfig, run_session
from fingernail.evaluation.adaptive_sessions import strategy_rows, strategy_summary
from fingernail.evaluation.calibration_design import quadratic_design
from fingernail.live.session_model import kernel_uncertainty
from fingernail.io import read_session, read_truth

CAM = CameraParams(frame_width=320, frame_height=240, aoi=(0, 0, 320, 240), finger_scale=0.4, bits=8)
POINTS = make_grid(GridSpec("cartesian"))


def _lane(forces):
    """A recorded trajectory as the chooser sees it: its captures' measured forces."""
    return SimpleNamespace(captures=[SimpleNamespace(measured_N=np.asarray(f, float)) for f in forces])


def _region_plan(region):
    """A plan of 27 trajectories all on ``region`` (the chooser reads only regions and points)."""
    pts = region_points(POINTS, region)
    return [region] * 27, [pts] * 27


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(1, 40), n_existing=st.integers(0, 30))
def test_maximin_picks_distinct_candidates_each_farthest_from_what_is_there(seed, n, n_existing):
    rng = np.random.default_rng(seed)
    cand = rng.normal(size=(30, 3))
    existing = rng.normal(size=(n_existing, 3))
    picks = maximin_choice(cand, existing, n)
    assert len(picks) == min(n, 30) and len(set(picks.tolist())) == len(picks)
    assert np.all(np.diff(picks) > 0)
    if n_existing:
        # the first pick is the candidate farthest from the existing points
        far = np.min(np.linalg.norm(cand[:, None] - existing[None], axis=2), axis=1)
        assert far.max() == pytest.approx(max(far[picks]))


def test_spread_visits_of_a_region_cover_it_without_repeating_a_point():
    """Three visits at a third each partition the region; three random thirds repeat points."""
    region = 3
    regions, points = _region_plan(region)
    pts = points[0]
    n = share_count(len(pts), 1 / 3)
    assert 3 * n >= len(pts) - 1
    chooser = DesignChooser(DesignParams("spread", 1 / 3, 1), np.random.default_rng(0))
    recorded = []
    for k in range(3):
        (targets,) = chooser.choose(regions, points, k, recorded)
        recorded.append(_lane(targets))          # the rig reached every target
    chosen = np.vstack([np.array([c.measured_N for c in lane.captures]) for lane in recorded])
    unique = np.unique(np.round(chosen, 9), axis=0)
    assert len(unique) == len(chosen) == 3 * n                   # no point twice
    rand = DesignChooser(DesignParams("random", 1 / 3, 1), np.random.default_rng(0))
    again = np.vstack([rand.choose(regions, points, k, [_lane([])] * k)[0] for k in range(3)])
    assert len(np.unique(np.round(again, 9), axis=0)) < len(again)


def test_spread_avoids_the_forces_measured_not_the_targets_commanded():
    """Closed loop: when the rig measured other forces than the first visit's targets (a fault, a
    target it could not hold), the next visit is chosen around what was measured."""
    regions, points = _region_plan(1)
    pts = points[0]
    chooser = DesignChooser(DesignParams("spread", 0.25, 1), np.random.default_rng(0))
    (first,) = chooser.choose(regions, points, 0, [])
    measured = pts[~np.isin(np.arange(len(pts)), maximin_choice(pts, np.zeros((0, 3)), len(first)))][:len(first)]
    (second,) = chooser.choose(regions, points, 1, [_lane(measured)])
    d_measured = np.min(np.linalg.norm(second[:, None] - measured[None], axis=2))
    assert d_measured > 0                                        # never a point the rig already recorded
    assert not np.array_equal(second, chooser.choose(regions, points, 1, [_lane(first)])[0])


def test_chosen_targets_keep_the_regions_visiting_order():
    regions, points = _region_plan(5)
    for strategy in ("random", "spread", "d_optimal"):
        (targets,) = DesignChooser(DesignParams(strategy, 0.4, 1), np.random.default_rng(1)).choose(
            regions, points, 0, [])
        rows = [int(np.flatnonzero(np.all(np.isclose(points[0], t), axis=1))[0]) for t in targets]
        assert rows == sorted(rows) and len(targets) == share_count(len(points[0]), 0.4)


def test_d_optimal_beats_random_subsets_given_what_was_recorded():
    rng = np.random.default_rng(4)
    pts = region_points(POINTS, 2)
    existing = pts[rng.choice(len(pts), 6, replace=False)]
    n = 12
    picks = d_optimal_choice(pts, existing, n)

    def logdet(sel):
        x = quadratic_design(np.vstack([existing, pts[sel]]))
        return np.linalg.slogdet(x.T @ x + 1e-9 * np.eye(x.shape[1]))[1]

    best = logdet(picks)
    assert all(best >= logdet(rng.choice(len(pts), n, replace=False)) for _ in range(200))


def test_design_params_refuse_what_a_session_cannot_run():
    with pytest.raises(ValueError, match="strategy must be one of"):
        DesignParams("greedy", 0.5)
    with pytest.raises(ValueError, match="fraction must be in"):
        DesignParams("spread", 0.0)
    with pytest.raises(ValueError, match="block_trajectories must be one of"):
        DesignParams("spread", 0.5, 4)
    with pytest.raises(ValueError, match="the full design records every grid point"):
        DesignParams("full", 0.5)
    with pytest.raises(ValueError, match="with one block of 27 trajectories it never would"):
        DesignParams("committee", 0.5, 27)
    with pytest.raises(ValueError, match="forced faults name targets of the fixed grid"):
        run_session(SessionConfig("S02", "index", "white", 11, grid="cartesian", grid_density="coarse", camera=CAM,
                                  design=DesignParams("spread", 0.5), forced_faults=((12, 0),)), "/nonexistent/raw",
                    "/nonexistent/truth")
    assert not DesignParams("spread", 1.0).adaptive and not DesignParams("full").adaptive
    assert DesignParams.from_config({"strategy": "d_optimal", "fraction": 0.3}) == DesignParams("d_optimal", 0.3, 9)


@pytest.fixture(scope="module")
def adaptive_session(tmp_path_factory):
    root = tmp_path_factory.mktemp("adaptive")
    cfg = SessionConfig("S02", "index", "white", 11, grid="cartesian", grid_density="coarse", camera=CAM,
                        design=DesignParams("spread", 0.5, 9))
    return root, cfg, run_session(cfg, root / "raw", root / "truth")


def test_an_adaptive_session_records_its_share_in_the_data_contract(adaptive_session):
    root, cfg, summary = adaptive_session
    ses = read_session(root / "raw" / "S02" / "index_white")
    pts = make_grid(GridSpec("cartesian", coarsen=2))
    design = ses.rig["calibration_design"]
    assert design["strategy"] == "spread" and design["block_trajectories"] == 9
    planned = sum(share_count(len(region_points(pts, int(r))), 0.5) for r in ses.region_order)
    skipped = sum(f["kind"] == "target_skipped" for f in ses.faults)
    assert design["planned_images"] == planned and ses.n_images == planned - skipped
    assert planned < 0.6 * 3 * len(pts)
    table, _ = read_truth(root / "truth" / "S02" / "index_white")
    assert table["image"].tolist() == list(range(1, ses.n_images + 1))
    for (traj, region), g in table.groupby(["trajectory", "region"]):
        region_pts = region_points(pts, int(region))
        targets = g[["target_fx_N", "target_fy_N", "target_fz_N"]].to_numpy()
        rows = [int(np.flatnonzero(np.all(np.isclose(region_pts, t), axis=1))[0]) for t in targets]
        assert rows == sorted(rows), f"trajectory {traj} left its region's visiting order"
    # the same seed gives the same session, every block of the closed loop
    again = run_session(cfg, root / "again" / "raw", root / "again" / "truth")

    def files(top):
        return {p.relative_to(top).as_posix(): p.read_bytes() for p in sorted(top.rglob("*")) if p.is_file()}

    for part in ("raw", "truth"):
        assert files(root / part) == files(root / "again" / part)


def test_a_visit_of_an_adaptive_calibration_records_the_full_grid(adaptive_session, tmp_path):
    from fingernail.workflow.simulate import session_config, simulate_visit

    simulation = {"grid": "cartesian", "grid_density": "coarse",
                  "camera": {"frame_width": 320, "frame_height": 240, "aoi": [0, 0, 320, 240], "finger_scale": 0.4},
                  "calibration_design": {"strategy": "random", "fraction": 0.5}}
    assert session_config("S02", "index", "white", 11, simulation).design == DesignParams("random", 0.5, 9)
    s = simulate_visit("S02", "index", "white", 11, simulation, "later", tmp_path / "raw", tmp_path / "truth")
    assert "calibration_design" not in s.session.rig
    assert s.session.n_images + sum(f["kind"] == "target_skipped" for f in s.session.faults) == \
        3 * len(make_grid(GridSpec("cartesian", coarsen=2)))


def _rows():
    visits, sessions = {}, {}
    errors = {"full": [0.20, 0.30, 0.25, 0.22], "spread": [0.21, 0.33, 0.26, 0.24], "random": [0.30, 0.40, 0.31, 0.29]}
    for strategy, err in errors.items():
        visits[strategy] = pd.DataFrame({"subject": ["S01", "S02", "S03", "S04"], "finger": "index", "led": "white",
                                         "visit": "later", "rms_overall_N_all": err, "n_good": 800, "n_frames": 807,
                                         "coverage_3d_all": 0.95})
        sessions[strategy] = pd.DataFrame({"subject": ["S01", "S02", "S03", "S04"], "finger": "index", "led": "white",
                                           "n_images": 807 if strategy == "full" else 404, "session_min": 20.0,
                                           "n_faults": 0})
    return visits, sessions, errors


def test_the_comparison_pairs_each_strategy_with_the_full_grid_on_the_same_people():
    visits, sessions, errors = _rows()
    rows = strategy_rows(visits, sessions)
    table = strategy_summary(rows)
    assert table["visit"].unique().tolist() == ["later"]
    summary = table.set_index("strategy")
    assert list(summary.index) == ["full", "random", "spread"]
    assert summary.loc["full", "diff_N"] == 0 and summary.loc["full", "within_baseline_ci"]
    diff = np.subtract(errors["spread"], errors["full"])
    assert summary.loc["spread", "diff_N"] == pytest.approx(diff.mean())
    assert summary.loc["spread", "image_share"] == pytest.approx(404 / 807)
    assert summary.loc["spread", "within_baseline_ci"] and not summary.loc["random", "within_baseline_ci"]
    assert summary.loc["random", "p_t"] < 0.01 < summary.loc["spread", "p_t"]
    assert rows["lost_share"].iloc[0] == pytest.approx(7 / 807)
    sessions["random"] = sessions["random"].iloc[1:]
    with pytest.raises(ValueError, match="strategy random: no calibration session facts"):
        strategy_rows(visits, sessions)


def test_the_committees_uncertainty_is_carried_to_targets_by_the_recorded_forces_nearby():
    forces = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -3.0]])
    d = np.array([0.1, 0.5])
    u = kernel_uncertainty(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -2.0], [0.0, 0.0, -3.0], [4.0, 0.0, -6.0]]),
                           forces, d, bandwidth_N=0.3)
    assert u[0] == pytest.approx(0.1, abs=1e-6) and u[2] == pytest.approx(0.5, abs=1e-6)
    assert u[1] == pytest.approx(0.3)                           # half way: the mean of both
    assert u[3] == 0.5                                          # far from everything: the most uncertain


def test_uncertainty_picks_start_where_the_model_is_least_sure_and_do_not_pile_up():
    c = np.column_stack([np.zeros(11), np.zeros(11), -np.linspace(0, 5, 11)])
    u = np.exp(-(c[:, 2] + 4.0) ** 2)                          # most uncertain at 4 N
    first = uncertainty_choice(c, u, np.zeros((0, 3)), 1, 0.5)
    assert c[first[0], 2] == pytest.approx(-4.0)
    picks = uncertainty_choice(c, u, np.zeros((0, 3)), 3, 0.5)
    assert np.min(np.diff(np.sort(c[picks, 2]))) > 0.5 - 1e-9     # not three neighbours
    # a recorded force damps its neighbourhood: the first pick moves away from it
    moved = uncertainty_choice(c, u, np.array([[0.0, 0.0, -4.0]]), 1, 0.5)
    assert c[moved[0], 2] != pytest.approx(-4.0)


def test_a_committee_session_builds_its_model_from_the_first_blocks_clicks(tmp_path, monkeypatch):
    """The model-driven design in closed loop: the first block's training images are clicked,
    the AAM registers every recorded image, and its choices differ from the force-only spread."""
    import fingernail.live.session_model as session_model

    updates = []
    original = session_model.SessionModel.update

    def spy(self, images, forces):
        original(self, images, forces)
        updates.append((len(images), self.n_registered, len(self.textures), list(self.training)))

    monkeypatch.setattr(session_model.SessionModel, "update", spy)
    runs = {}
    for strategy in ("committee", "spread"):
        cfg = SessionConfig("S01", "index", "white", 5, grid="cartesian", grid_density="coarse", camera=CAM,
                            design=DesignParams(strategy, 0.5, 9))
        runs[strategy] = run_session(cfg, tmp_path / strategy / "raw", tmp_path / strategy / "truth")
    assert len(updates) == 2                                    # refitted before blocks 2 and 3
    assert runs["committee"].session.rig["calibration_design"]["model_fallbacks"] == []
    (n1, reg1, seen1, training), (n2, reg2, seen2, _) = updates
    assert 3 <= len(training) <= 10 and max(training) <= n1     # clicked from the first block only
    assert seen2 == n1 + n2 and reg2 >= 0.9 * seen2             # every recorded image, nearly all registered
    committee, spread = (read_truth(tmp_path / s / "truth" / "S01" / "index_white")[0] for s in ("committee", "spread"))
    assert runs["committee"].session.rig["calibration_design"]["strategy"] == "committee"
    cols = ["trajectory", "target_fx_N", "target_fy_N", "target_fz_N"]
    first_block = committee["trajectory"] <= 9
    assert committee.loc[first_block, cols].to_numpy().tolist() == \
        spread.loc[spread["trajectory"] <= 9, cols].to_numpy().tolist()      # no model yet: spread's choice
    assert committee.loc[~first_block, cols].to_numpy().tolist() != \
        spread.loc[spread["trajectory"] > 9, cols].to_numpy().tolist()


def test_every_design_is_a_configuration_choice():
    import yaml
    from pathlib import Path

    schema = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "schema" / "config.schema.yaml").read_text())
    design = schema["properties"]["simulation"]["properties"]["calibration_design"]["properties"]
    assert design["strategy"]["enum"] == list(STRATEGIES)
    with pytest.raises(ValueError, match="needs a session model"):
        DesignChooser(DesignParams("committee", 0.5), np.random.default_rng(0))


def test_a_session_whose_model_cannot_be_built_goes_on_by_spread_and_says_so():
    from fingernail.io.annotations import Annotation
    from fingernail.live.session_model import CommitteeParams, SessionModel

    regions, points = _region_plan(4)
    model = SessionModel(lambda k: Annotation.not_in_view(f"{k:06d}.png", "nobody"), CommitteeParams(),
                         np.random.default_rng(0))
    chooser = DesignChooser(DesignParams("committee", 0.5, 1), np.random.default_rng(0), model)
    spread = DesignChooser(DesignParams("spread", 0.5, 1), np.random.default_rng(0))
    (first,) = chooser.choose(regions, points, 0, [])
    images = [np.zeros((8, 8, 3), np.uint8)] * len(first)
    (second,) = chooser.choose(regions, points, 1, [_lane(first)], images)
    assert np.array_equal(second, spread.choose(regions, points, 1, [_lane(first)])[0])
    (fallback,) = chooser.settings()["model_fallbacks"]
    assert fallback.startswith("trajectories 2-2") and "could be clicked" in fallback
    assert model.n_recorded == len(first) and model.n_registered == 0      # the images still counted


def test_a_model_that_fails_once_is_built_on_everything_recorded_with_the_right_image_numbers():
    """A training image that cannot be clicked (an annotator's error, not a RuntimeError) leaves the
    session going by spread; the next block's build sees every image recorded so far, numbered
    from the session's first."""
    from fingernail.io.annotations import Annotation
    from fingernail.live.session_model import CommitteeParams, SessionModel

    asked = []

    def annotate(number):
        asked.append(number)
        if len(asked) <= 3:
            raise ValueError("the contours cross: redrawn too often")    # skipped: the group's next image
        return Annotation.not_in_view(f"{number:06d}.png", "nobody")

    regions, points = _region_plan(4)
    model = SessionModel(annotate, CommitteeParams(), np.random.default_rng(0))
    chooser = DesignChooser(DesignParams("committee", 0.5, 1), np.random.default_rng(0), model)
    recorded = []
    for k in range(3):
        (targets,) = chooser.choose(regions, points, k, recorded, [np.zeros((8, 8, 3), np.uint8)] * (
            len(recorded[-1].captures) if recorded else 0))
        recorded.append(_lane(targets))
    fallbacks = chooser.settings()["model_fallbacks"]
    assert len(fallbacks) == 2 and all("could be clicked" in f for f in fallbacks)
    n1, n2 = (len(lane.captures) for lane in recorded[:2])
    assert max(asked) > n1 and max(asked) <= n1 + n2            # the second try reached block 2's images
    assert model.n_recorded == n1 + n2 and model.n_registered == 0


def test_the_committee_judges_each_image_by_the_members_that_left_it_out():
    from fingernail.live.session_model import committee_disagreement
    from fingernail.models.eigennail import EigenNail

    rng = np.random.default_rng(2)
    x, f = rng.normal(size=(60, 40)), rng.normal(size=(60, 3))
    d = committee_disagreement(x, f, 8, np.random.default_rng(0))
    draw = np.random.default_rng(0)                           # the members' resamples, drawn the same way
    samples = [draw.integers(0, 60, 60) for _ in range(8)]
    preds = np.stack([EigenNail().fit(x[i], f[i]).predict(x) for i in samples])
    for image in (0, 17, 42):
        out = [b for b, i in enumerate(samples) if image not in i]
        assert len(out) >= 2
        p = preds[out, image]
        assert d[image] == pytest.approx(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))
    assert np.array_equal(d, committee_disagreement(x, f, 8, np.random.default_rng(0)))
