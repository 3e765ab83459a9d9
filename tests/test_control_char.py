"""Controller characterisation metrics and the controller on the rig."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.characterize import margins, run_steps, step_metrics
from fingernail.acquisition.control import TABLE_2_2, Controller, ControllerState


def second_order(t, zeta, wn):
    wd = wn * np.sqrt(1 - zeta ** 2)
    phi = np.arccos(zeta)
    return 1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / np.sqrt(1 - zeta ** 2)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.15, 0.8), st.floats(20.0, 200.0))
def test_step_metrics_on_known_second_order_response(zeta, wn):
    t = np.arange(0, 3.0, 1e-5)
    y = second_order(t, zeta, wn)
    m = step_metrics(t, y, 0.0, 1.0)
    assert m.overshoot_pct == pytest.approx(100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta ** 2)), rel=1e-3)
    # the 2 % settling time lies between the envelope bound's crossing time for the inner
    # peaks and the classical 4/(ζωn) estimate's neighbourhood; check against brute force
    outside = np.abs(y - 1) > 0.02
    assert m.settling_s == pytest.approx(t[np.flatnonzero(outside)[-1] + 1], abs=2e-5)
    assert m.settling_s <= -np.log(0.02 * np.sqrt(1 - zeta ** 2)) / (zeta * wn) + 1e-4


def test_step_metrics_scaled_and_negative_step():
    t = np.arange(0, 2.0, 1e-4)
    y = -3.0 - 1.0 * second_order(t, 0.4, 60.0)       # −3 N → −4 N
    m = step_metrics(np.concatenate([[-0.1], t]), np.concatenate([[-3.0], y]), -3.0, -4.0, 0.0)
    assert m.overshoot_pct == pytest.approx(100 * np.exp(-np.pi * 0.4 / np.sqrt(1 - 0.16)), rel=1e-3)


def test_step_metrics_unsettled_and_no_overshoot():
    t = np.linspace(0, 1, 1001)
    assert step_metrics(t, np.minimum(t * 2, 1.0), 0, 1).overshoot_pct == 0.0
    assert step_metrics(t, 0.5 * np.ones_like(t), 0, 1).settling_s == float("inf")
    with pytest.raises(ValueError):
        step_metrics(t, t, 1.0, 1.0)


def test_pivf_force_input_is_eq_2_4():
    c = Controller()
    s = ControllerState.zeros(1)
    fd = np.array([[0.0], [0.0], [-3.0]])
    f = np.array([[0.0], [0.0], [-2.0]])
    v = np.array([[0.0], [0.0], [0.01]])
    fin = c.force_input(s, fd, f, v)
    # applied convention: F_d = 3, F = 2 → ΔF = 1; ∫ΔF = 1 ms
    expect = 0.5 * 1 + 40 * 1e-3 - 20 * 0.01 + 3.0
    assert fin[2, 0] == pytest.approx(expect)
    assert TABLE_2_2.force_kv == (5.0, 5.0, 20.0) and TABLE_2_2.angle_ki[2] == 0.0


def test_margins_of_a_known_loop():
    """L(s) = K/(s(s+1)(s+2)) in unity feedback: margins from T = L/(1+L)."""
    f = np.geomspace(0.001, 10, 400)
    s = 2j * np.pi * f
    K = 2.0
    L = K / (s * (s + 1) * (s + 2))
    T = L / (1 + L)
    import pandas as pd
    sweep = pd.DataFrame({"direction": "x", "freq_hz": f, "re": T.real, "im": T.imag})
    m = margins(sweep).iloc[0]
    assert m.gain_margin == pytest.approx(6.0 / K, rel=0.02)               # GM of K/(s(s+1)(s+2)) = 6/K
    assert m.phase_crossover_hz == pytest.approx(np.sqrt(2) / (2 * np.pi), rel=0.02)


def test_steps_on_the_rig_settle_and_reject_disturbances():
    _, metrics = run_steps(seed=0, duration=2.0)
    stepped = metrics[metrics.stepped]
    assert np.isfinite(stepped.settling_s).all() and (stepped.settling_s < 1.0).all()
    other = metrics[~metrics.stepped]
    assert (other.max_deviation_N < 0.5).all()          # §2.5.1: the other axes stay within 0.5 N
