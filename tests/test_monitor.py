"""The re-placement monitor (fingernail.evaluation.monitor) on synthetic calibrations and streams
whose placement effect, placement-specific force response and frame noise are known."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.evaluation.monitor import (PlacementMonitor, StreamMonitor, calibrate_monitor, force_terms,
                                           matched_differences)

P = 6                     # texture modes of the signature
PLACEMENT_SD = 1.5        # a placement's offset of the signature, against the noise's 0.5
RESPONSE_SD = 0.3         # a placement's own force response, per N (over the 5 N of a press: ±1.5)
ORDER = "716413515963242457297893688"    # the grid region of each of 27 trajectories
SHEAR = {r: 2.0 * np.array([np.cos(a), np.sin(a)]) for r, a in
         zip(range(2, 10), np.linspace(0, 2 * np.pi, 8, endpoint=False))} | {1: np.zeros(2)}


def _session(rng, coef, offsets, responses, frames=30):
    """A session of 27 trajectories of ``frames`` frames, each pressing from 1 to 6 N toward its
    region's shear: texture parameters = the force's effect (quadratic, ``coef``) + the
    trajectory's placement (an offset and a linear force response of its own) + AR(1) noise."""
    rows, forces, trajectory = [], [], []
    for k, r in enumerate(ORDER, start=1):
        ramp = np.linspace(0, 1, frames)
        f = np.column_stack([SHEAR[int(r)][0] * ramp, SHEAR[int(r)][1] * ramp, -1 - 5 * ramp])
        f += rng.normal(0, 0.05, f.shape)
        noise = np.zeros((frames, P))
        e = rng.normal(0, 1, P)
        for i in range(frames):
            e = 0.3 * e + 0.95 * rng.normal(0, 1, P)
            noise[i] = e
        rows.append(force_terms(f) @ coef + offsets[k - 1] + f @ responses[k - 1] + 0.5 * noise)
        forces.append(f + rng.normal(0, 0.1, f.shape))      # the model's predictions
        trajectory += [k] * frames
    return np.vstack(rows), np.vstack(forces), np.array(trajectory)


def _placements(rng, n):
    return rng.normal(0, PLACEMENT_SD, (n, P)), rng.normal(0, RESPONSE_SD, (n, 3, P))


@pytest.fixture(scope="module")
def world():
    rng = np.random.default_rng(7)
    coef = rng.normal(0, 0.3, (10, P))
    b_g, f, trajectory = _session(rng, coef, *_placements(rng, 27))
    mon = calibrate_monitor(np.zeros((len(b_g), 0)), b_g, np.ones(0), np.ones(P), f, trajectory,
                            np.random.default_rng(1))
    return rng, coef, mon


def _stream(world, re_placed=False):
    """A later session at one placement throughout, or re-placed before trajectory 14."""
    rng, coef, _ = world
    offset, response = _placements(rng, 2)
    offsets, responses = np.repeat(offset[:1], 27, axis=0), np.repeat(response[:1], 27, axis=0)
    if re_placed:
        offsets[13:], responses[13:] = offset[1], response[1]
    b_g, f, trajectory = _session(rng, coef, offsets, responses)
    return b_g, f, int(np.flatnonzero(trajectory >= 14)[0])


def _alarm(mon, b_g, f):
    return mon.alarm(mon.signature(np.zeros((len(b_g), 0)), b_g, f), f)


def test_a_re_placement_is_detected_soon_and_a_steady_finger_rarely_raises_the_alarm(world):
    """Each placement responds to force in its own way, so a steady session's signature moves
    from one grid region to the next by as much as a re-placement steps it; matched at equal
    force, only the re-placement remains."""
    rng, _, mon = world
    detected = false = 0
    for _ in range(20):
        b_g, f, change = _stream(world, re_placed=True)
        alarm, located = _alarm(mon, b_g, f)
        detected += alarm is not None and change <= alarm <= change + 50 and abs(located - change) <= 30
        false += _alarm(mon, *_stream(world)[:2])[0] is not None
    assert detected >= 18 and false <= 1, (detected, false)


def test_without_matching_the_force_a_steady_session_would_look_re_placed(world):
    """The case the monitor is built for: the steady sessions' window means, compared without
    matching the force (adjacent windows of 25 frames), step between grid regions by more than
    the matched differences do after a real re-placement's first window."""
    _, _, mon = world
    unmatched, matched = [], []
    for _ in range(10):
        b_g, f, _ = _stream(world)
        z = mon.signature(np.zeros((len(b_g), 0)), b_g, f)
        c = np.cumsum(np.vstack([np.zeros(P), z]), axis=0)
        diff = (c[50:] - c[25:-25]) / 25 - (c[25:-25] - c[:-50]) / 25
        unmatched.append(np.nanmax(((diff @ mon.precision) * diff).sum(axis=1)))
        matched.append(np.nanmax(mon.statistic(z, f)))
    assert np.median(unmatched) > mon.threshold > np.max(matched), (unmatched, matched, mon.threshold)


def test_a_longer_stream_gets_a_higher_threshold_and_a_clear_step_always_crosses_it(world):
    """More frames give chance more windows to exceed: the threshold grows with the stream's
    length; a step three times the threshold in the statistic's own units crosses it within the
    50 frames after it in every stream."""
    rng, coef, mon = world
    b_g, f, trajectory = _session(np.random.default_rng(3), coef, *_placements(np.random.default_rng(4), 27))
    args = (np.zeros((len(b_g), 0)), b_g, np.ones(0), np.ones(P), f, trajectory)
    short = calibrate_monitor(*args, np.random.default_rng(1), stream_length=200)
    long = calibrate_monitor(*args, np.random.default_rng(1), stream_length=2000)
    assert short.threshold < long.threshold
    for _ in range(5):
        b_g, f, change = _stream(world)
        u = rng.normal(0, 1, P)
        step = np.linalg.cholesky(np.linalg.inv(mon.precision)) @ (u / np.linalg.norm(u)) * np.sqrt(3 * mon.threshold)
        b_g[change:] += step
        d = mon.statistic(mon.signature(np.zeros((len(b_g), 0)), b_g, f), f)
        assert np.nanmax(d[change:change + 51]) > mon.threshold, (np.nanmax(d[:change]), mon.threshold)


def test_the_stream_monitor_gives_the_batch_statistic_and_survives_the_model_file(world, caplog):
    _, _, mon = world
    back = PlacementMonitor.from_meta(mon.to_meta())
    assert back == PlacementMonitor.from_meta(back.to_meta())
    b_g, f, change = _stream(world, re_placed=True)
    batch = back.statistic(back.signature(np.zeros((len(b_g), 0)), b_g, f), f)
    assert np.isfinite(batch).sum() > len(b_g) / 2           # most frames find earlier ones at their force
    live = StreamMonitor(back)
    stream = np.array([live.update(k, np.zeros(0), b_g[k], f[k]) for k in range(len(b_g))])
    np.testing.assert_allclose(stream, batch, equal_nan=True, rtol=1e-9, atol=1e-9)
    assert live.alarmed and (live.alarm_frame, live.change_frame) == _alarm(back, b_g, f)
    assert PlacementMonitor.from_meta({}) is None
    # a model file from before the force-matched statistic is not run, and the user is told
    old = {k: v for k, v in mon.to_meta().items() if k not in ("monitor_kernel_width_N", "monitor_min_matches")}
    with caplog.at_level(logging.WARNING, logger="fingernail"):
        assert PlacementMonitor.from_meta(old | {"monitor_baseline": 25}) is None
    assert "earlier adjacent-window statistic" in caplog.text


def test_an_unpredicted_frame_is_left_out_live_and_in_the_batch_statistic(world):
    """A model may leave a frame unpredicted (NaN force, as the LSM does when too few pixels lie
    in their ranges): the monitor passes over it, live and in batch alike, and every other frame
    gets the statistic it would have had without it."""
    _, _, mon = world
    b_g, f, _ = _stream(world, re_placed=True)
    holes = np.random.default_rng(5).choice(len(f), 40, replace=False)
    f_holes = f.copy()
    f_holes[holes] = np.nan
    kept = np.setdiff1d(np.arange(len(f)), holes)
    no_bs = np.zeros((len(b_g), 0))
    batch = mon.statistic(mon.signature(no_bs, b_g, f_holes), f_holes)
    without = mon.statistic(mon.signature(no_bs[kept], b_g[kept], f[kept]), f[kept])
    assert np.isnan(batch[holes]).all()
    np.testing.assert_allclose(batch[kept], without, equal_nan=True, rtol=1e-9, atol=1e-9)
    live = StreamMonitor(mon)
    stream = np.array([live.update(k, np.zeros(0), b_g[k], f_holes[k]) for k in range(len(b_g))])
    np.testing.assert_allclose(stream, batch, equal_nan=True, rtol=1e-9, atol=1e-9)
    assert np.isfinite(stream[kept]).sum() > len(kept) / 2


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.integers(40, 300), gap=st.integers(1, 30),
       step_at=st.floats(0.3, 0.9))
def test_matched_differences_cancel_what_the_force_does_and_keep_a_step(seed, n, gap, step_at):
    """On forces that repeat exactly (a lattice far wider than the kernel), a signature that is
    any function of the force has zero matched difference; adding a step after frame k, a frame
    whose earlier matches all precede k differs by exactly the step; a constant added to every
    frame changes nothing; a frame with no earlier frame at its force has none."""
    rng = np.random.default_rng(seed)
    corners = np.array([(i, j, k) for i in range(3) for j in range(3) for k in range(3)], float)
    lattice = 10.0 * corners[rng.choice(27, 6, replace=False)]   # forces ≥ 20 kernel widths apart
    which = rng.integers(0, 6, n)
    f = lattice[which]
    signature_of = rng.normal(0, 1, (6, 4))
    z = signature_of[which]
    d = matched_differences(z, f, 0.5, gap, 1.0)
    matched = np.isfinite(d).all(axis=1)
    np.testing.assert_allclose(d[matched], 0, atol=1e-9)
    first_seen = {w: int(np.flatnonzero(which == w)[0]) for w in np.unique(which)}
    for t in range(n):                                        # matched iff its force came ≥ gap frames earlier
        assert matched[t] == (first_seen[which[t]] <= t - gap)
    np.testing.assert_allclose(matched_differences(z + 3.0, f, 0.5, gap, 1.0), d, atol=1e-9)
    k = int(step_at * n)
    step = rng.normal(0, 1, 4)
    stepped = z.copy()
    stepped[k:] += step
    ds = matched_differences(stepped, f, 0.5, gap, 1.0)
    for t in range(k + gap, n):
        if matched[t] and first_seen[which[t]] < k and not np.any(which[k:t - gap + 1] == which[t]):
            np.testing.assert_allclose(ds[t], step, atol=1e-9)


def test_too_small_a_calibration_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="at least 12 calibration images"):
        calibrate_monitor(np.zeros((5, 0)), np.zeros((5, 3)), np.ones(0), np.ones(3), np.zeros((5, 3)),
                          np.arange(5), np.random.default_rng(0))
    with pytest.raises(ValueError, match="at least two trajectories"):
        calibrate_monitor(np.zeros((30, 0)), np.random.default_rng(0).normal(size=(30, 3)), np.ones(0), np.ones(3),
                          np.random.default_rng(1).normal(size=(30, 3)), np.ones(30), np.random.default_rng(0))


def test_no_alarm_during_the_warm_up_and_the_same_step_after_it_alarms(world):
    """A step in the signature during the session's first ``warmup`` frames raises no alarm
    before the warm-up ends, live and in the batch statistic alike; without the warm-up the same
    step alarms before it."""
    from dataclasses import replace

    _, _, mon = world
    assert mon.warmup == 100
    b_g, f, _ = _stream(world)
    u = np.ones(P) / np.sqrt(P)
    b_g[40:] += np.linalg.cholesky(np.linalg.inv(mon.precision)) @ u * np.sqrt(10 * mon.threshold)
    none = replace(mon, warmup=0)
    early, _ = _alarm(none, b_g, f)
    assert early is not None and early < mon.warmup, early
    alarm, _ = _alarm(mon, b_g, f)
    assert alarm is not None and alarm >= mon.warmup, alarm
    live = StreamMonitor(mon)
    for k in range(len(b_g)):
        live.update(k, np.zeros(0), b_g[k], f[k])
    assert live.alarm_frame == alarm
    # a model file from before the warm-up reads back with today's
    old = {k: v for k, v in mon.to_meta().items() if k != "monitor_warmup"}
    assert PlacementMonitor.from_meta(old) == mon


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n_cal=st.integers(20, 120), n=st.integers(30, 400),
       gap=st.integers(1, 40), min_matches=st.sampled_from([0.5, 3.0]))
def test_a_bootstrap_stream_matches_its_frames_as_the_batch_monitor_does(seed, n_cal, n, gap, min_matches):
    """The compiled stream (weights read from the calibration's kernel) equals
    matched_differences on the stream's own frames and forces."""
    from fingernail.evaluation.monitor import force_kernel
    from fingernail.evaluation.monitor_kernels import stream_matched_differences

    rng = np.random.default_rng(seed)
    f = rng.uniform(-2, 2, (n_cal, 3))
    z = rng.normal(size=(n_cal, 5))
    kernel = force_kernel(f, f, 0.6)
    rows = rng.integers(0, n_cal, n)
    fast = stream_matched_differences(kernel, rows, z, gap, min_matches)
    batch = matched_differences(z[rows], f[rows], 0.6, gap, min_matches)
    np.testing.assert_allclose(fast, batch, rtol=1e-10, atol=1e-10, equal_nan=True)
    assert np.array_equal(np.isnan(fast), np.isnan(batch))
