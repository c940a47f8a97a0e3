"""The ECU pipeline in Python: gain schedule, held speed, causal preprocessing, and
``estimate --causal`` against the offline estimate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import freqz

from modelgen.ecu.causal import causal_coordinates, causal_plan, channel_matrix, svf_transfer
from modelgen.ecu.mirror import EcuConfig, causal_estimate
from modelgen.ecu.schedule import (
    SPEED_QUANTUM,
    GainSchedule,
    held_speeds,
    node_speeds,
    parse_speed_range,
    schedule_vector,
)
from modelgen.errors import SpecError
from modelgen.estimation.observer import Observer
from modelgen.world.scenarios import scenario


def test_speed_range_and_nodes():
    assert parse_speed_range("20..130") == (20.0, 130.0)
    for bad in ("130..20", "20-130", "0..50", "x..y"):
        with pytest.raises(SpecError, match="LOW"):
            parse_speed_range(bad)
    v = node_speeds((20.0, 130.0), 10.0) * 3.6
    np.testing.assert_allclose(v, np.arange(20.0, 131.0, 10.0))
    assert node_speeds((20.0, 25.0), 10.0).tolist() == pytest.approx([20 / 3.6, 25 / 3.6])


def test_schedule_interpolates_linearly_and_clamps():
    sched = GainSchedule(np.array([10.0, 20.0, 30.0]),
                         np.array([[1.0, 100.0], [3.0, 50.0], [4.0, 0.0]]), ("a", "b"))
    s, clamped = schedule_vector(sched, 15.0)
    assert not clamped and s.tolist() == pytest.approx([15.0, 2.0, 75.0])
    s, _ = schedule_vector(sched, 20.0)
    assert s.tolist() == pytest.approx([20.0, 3.0, 50.0])
    s, clamped = schedule_vector(sched, 45.0)
    assert clamped and s.tolist() == pytest.approx([30.0, 4.0, 0.0])
    s, clamped = schedule_vector(sched, 0.0)
    assert clamped and s.tolist() == pytest.approx([10.0, 1.0, 100.0])


def test_held_speed_follows_by_the_quantum():
    v = np.array([20.0, 20.05, 20.09, 20.1, 20.15, 19.99, 19.95])
    held = held_speeds(v)
    assert held.tolist() == pytest.approx([20.0, 20.0, 20.0, 20.1, 20.1, 19.99, 19.99],
                                          abs=1e-6)
    assert SPEED_QUANTUM == 0.1


def test_state_variable_highpass_is_a_butterworth_highpass():
    """|H| = 1/sqrt(2) at the cut-off, 0 at DC, 1 well above; second-order roll-off."""
    fs, fc = 1000.0, 0.05
    f = 2.0 * np.sin(np.pi * fc / fs)
    b, a = svf_transfer(f, np.sqrt(2.0))
    _, h = freqz(b, a, worN=[1e-9, fc / 10, fc, fc * 100], fs=fs)
    mag = np.abs(h)
    assert mag[0] < 1e-12
    assert mag[1] == pytest.approx(0.01, rel=0.05)  # (f/fc)^2 below the cut-off
    assert mag[2] == pytest.approx(1 / np.sqrt(2), rel=1e-3)
    assert mag[3] == pytest.approx(1.0, abs=1e-3)


def test_causal_plan_of_a_direct_suite_passes_channels_through():
    meas = scenario("lcpc-plates", length_m=40.0).simulate()
    obs = Observer("full_car", "sta")
    plan = causal_plan(meas, obs.model, obs.params, 20.0, 20 / 3.6)
    assert plan.direct and plan.svf is None
    b = channel_matrix(meas, plan)
    np.testing.assert_array_equal(causal_coordinates(plan, b, meas.dt), b)


def test_causal_integration_is_the_designed_linear_filter():
    """The half tractor's paper suite integrates the body acceleration. After the start-up,
    a 2 Hz acceleration comes out as the steady state of trapezoid -> high-pass -> trapezoid
    -> high-pass predicted from their transfer functions (to 1e-4 of the amplitude), which at
    2 Hz is the displacement within 4 % (the high-passes' phase lead)."""
    meas = scenario("tractor-roll", length_m=30.0).simulate()
    obs = Observer("half_tractor", "sta")
    plan = causal_plan(meas, obs.model, obs.params, 15.0, 20 / 3.6)
    assert any(plan.integrated) and plan.svf is not None
    k = plan.integrated.index(True)
    dt, f0 = meas.dt, 2.0
    t = np.arange(0.0, 240.0, dt)
    w = 2 * np.pi * f0
    z = 0.01 * np.sin(w * t)
    b = np.zeros((len(t), len(plan.channels)))
    b[:, k] = -w**2 * z
    y = causal_coordinates(plan, b, dt)
    col = int(np.argmax(np.abs(plan.G[:, k])))
    rebuilt = y[:, col] / plan.G[col, k]
    num, den = svf_transfer(*plan.svf)
    _, hp = freqz(num, den, worN=[f0], fs=1 / dt)
    _, trap = freqz([dt / 2, dt / 2], [1.0, -1.0], worN=[f0], fs=1 / dt)
    gain = (trap[0] * hp[0]) ** 2
    predicted = 0.01 * w**2 * np.abs(gain) * np.sin(w * t + np.angle(gain) + np.pi)
    late = t > 200.0
    assert np.max(np.abs(rebuilt[late] - predicted[late])) < 1e-4 * 0.01
    assert np.sqrt(np.mean((rebuilt[late] - z[late]) ** 2)) < 0.04 * 0.01


def test_causal_estimate_at_a_node_speed_is_the_offline_estimate():
    """With a direct suite, at a speed on a schedule node, the ECU pipeline is the offline
    observer run with the gains designed at that speed (and its latency kept: causal)."""
    meas = scenario("lcpc-plates", length_m=60.0).simulate()
    obs = Observer("full_car", "sta", precision="f32", align=False)
    offline = obs.run(meas)
    causal = causal_estimate(obs, meas, EcuConfig((32.0, 72.0)))
    assert causal.metadata["design"]["causal"] is True
    assert np.max(np.abs(causal.u - offline.u)) < 1e-6


def test_causal_refuses_zero_dynamics():
    """The quarter car's body accelerometer alone leaves the wheel to the zero dynamics."""
    from modelgen.ecu.causal import causal_plan as plan_of

    meas = scenario("quarter-car", length_m=30.0, sensors="instrumented").simulate()
    keep = [c for c in meas.channels if c.startswith("acc_body")]
    meas.channels = {c: meas.channels[c] for c in keep}
    obs = Observer("quarter_car", "sta")
    with pytest.raises(SpecError, match="zero dynamics"):
        plan_of(meas, obs.model, obs.params, 20.0, 5.0)
