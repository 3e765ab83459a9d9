"""The re-placement monitor (fingernail.evaluation.monitor) on synthetic calibrations and streams
whose placement effect, grid-region effect and frame noise are known."""

from __future__ import annotations

import numpy as np
import pytest

from fingernail.evaluation.monitor import PlacementMonitor, StreamMonitor, calibrate_monitor, force_terms

P = 6                     # texture modes of the signature
PLACEMENT_SD = 1.5        # a placement's effect on the signature, against the noise's 0.5 and the regions' 0.3
ORDER = "716413515963242457297893688"


def _session(rng, region_effect, coef, placements, frames=30):
    """A session of 27 trajectories of ``frames`` frames: texture parameters = the force's effect
    (quadratic, ``coef``) + the grid region's effect + the trajectory's placement + AR(1) noise."""
    rows, forces, trajectory, region = [], [], [], []
    for k, r in enumerate(ORDER, start=1):
        f = np.column_stack([rng.normal(0, 1, frames), rng.normal(0, 1, frames), -rng.uniform(0.5, 6, frames)])
        noise = np.zeros((frames, P))
        e = rng.normal(0, 1, P)
        for i in range(frames):
            e = 0.3 * e + 0.95 * rng.normal(0, 1, P)
            noise[i] = e
        rows.append(force_terms(f) @ coef + region_effect[int(r)] + placements[k - 1] + 0.5 * noise)
        forces.append(f + rng.normal(0, 0.2, f.shape))      # the model's predictions
        trajectory += [k] * frames
        region += [int(r)] * frames
    return np.vstack(rows), np.vstack(forces), np.array(trajectory), np.array(region)


@pytest.fixture(scope="module")
def world():
    rng = np.random.default_rng(7)
    coef = rng.normal(0, 0.3, (10, P))
    region_effect = {r: rng.normal(0, 0.3, P) for r in range(1, 10)}
    b_g, f, trajectory, region = _session(rng, region_effect, coef, rng.normal(0, PLACEMENT_SD, (27, P)))
    mon = calibrate_monitor(np.zeros((len(b_g), 0)), b_g, np.ones(0), np.ones(P), f, trajectory,
                            np.random.default_rng(1), region=region, n_bootstrap=200)
    return rng, coef, region_effect, mon


def _stream(world, step=None):
    rng, coef, region_effect, _ = world
    place = rng.normal(0, PLACEMENT_SD, P)
    placements = np.tile(place, (27, 1))
    if step is not None:
        placements[13:] = place + step
    b_g, f, trajectory, _ = _session(rng, region_effect, coef, placements)
    return b_g, f, int(np.flatnonzero(trajectory >= 14)[0])


def test_a_re_placement_is_detected_soon_and_a_steady_finger_rarely_raises_the_alarm(world):
    rng, _, _, mon = world
    detected = false = 0
    for _ in range(20):
        b_g, f, change = _stream(world, step=rng.normal(0, PLACEMENT_SD, P))
        alarm, located = mon.alarm(mon.signature(np.zeros((len(b_g), 0)), b_g, f))
        detected += alarm is not None and change <= alarm <= change + 50 and abs(located - change) <= 30
        b_g, f, _ = _stream(world)
        false += mon.alarm(mon.signature(np.zeros((len(b_g), 0)), b_g, f))[0] is not None
    # a new placement is the difference of two draws; a few land close to the first and pass
    assert detected >= 16 and false <= 2, (detected, false)


def test_a_longer_stream_gets_a_higher_threshold_and_a_clear_step_always_crosses_it(world):
    """More frames give chance more windows to exceed: the threshold grows with the stream's
    length; a step three times the threshold in the statistic's own units crosses it in every
    stream, within the 50 frames after it."""
    rng, coef, region_effect, mon = world
    b_g, f, trajectory, region = _session(np.random.default_rng(3), region_effect, coef,
                                          np.random.default_rng(4).normal(0, PLACEMENT_SD, (27, P)))
    args = (np.zeros((len(b_g), 0)), b_g, np.ones(0), np.ones(P), f, trajectory)
    short = calibrate_monitor(*args, np.random.default_rng(1), region=region, stream_length=200, n_bootstrap=200)
    long = calibrate_monitor(*args, np.random.default_rng(1), region=region, stream_length=2000, n_bootstrap=200)
    assert short.threshold < long.threshold
    for _ in range(5):
        u = rng.normal(0, 1, P)
        step = np.linalg.cholesky(np.linalg.inv(mon.precision)) @ (u / np.linalg.norm(u)) * np.sqrt(3 * mon.threshold)
        b_g, f, change = _stream(world, step=step)
        z = mon.signature(np.zeros((len(b_g), 0)), b_g, f)
        alarm, _ = mon.alarm(z)
        d = mon.statistic(z)
        assert alarm is not None and change <= alarm <= change + 50, (alarm, change, np.nanmax(d[:change]),
                                                                        np.nanmax(d[change:]), mon.threshold)


def test_the_stream_monitor_gives_the_batch_statistic_and_survives_the_model_file(world):
    _, _, _, mon = world
    back = PlacementMonitor.from_meta(mon.to_meta())
    b_g, f, change = _stream(world, step=np.full(P, 2.0))
    batch = back.statistic(back.signature(np.zeros((len(b_g), 0)), b_g, f))
    live = StreamMonitor(back)
    stream = np.array([live.update(k, np.zeros(0), b_g[k], f[k]) for k in range(len(b_g))])
    np.testing.assert_allclose(stream, batch, equal_nan=True, rtol=1e-9, atol=1e-9)
    assert live.alarmed and live.alarm_frame == back.alarm(back.signature(np.zeros((len(b_g), 0)), b_g, f))[0]
    assert PlacementMonitor.from_meta({}) is None


def test_too_small_a_calibration_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="at least 12 calibration images"):
        calibrate_monitor(np.zeros((5, 0)), np.zeros((5, 3)), np.ones(0), np.ones(3), np.zeros((5, 3)),
                          np.arange(5), np.random.default_rng(0))
