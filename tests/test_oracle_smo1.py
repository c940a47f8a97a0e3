"""Step-by-step first-order observer reference: the latch, the equivalent injection, chattering.

Truth data: the quarter car's linear model driven by the piecewise-linear interpolation of a
smooth road, discretized exactly (matrix exponential of the system augmented with the road's
value and slope).
"""

from __future__ import annotations

import numpy as np
import pytest
from _shared import ROAD_W1, ROAD_W2
from _shared import exact_linear_response as simulate_linear
from _shared import two_sine_road as road

from modelgen.model.vehicle import load_model
from modelgen.observers.oracle import run_oracle

T_END, T_STEADY = 2.0, 1.0  # s
W1, W2 = ROAD_W1, ROAD_W2  # rad/s, the road's two components
L1 = np.array([0.5, 0.2])  # m/s: bounds the velocity error (initial error ~0.1 m/s)
L2 = np.array([100.0, 10.0])  # m/s^2: bounds |G zeta| (35 on the wheel) plus the mismatch




@pytest.fixture(scope="module")
def car():
    model = load_model("quarter_car")
    params = model.load_parameters("passenger")
    return model, model.linear(params), model.parameter_vector(params)


def run(car, scheme, dt, tau_eq):
    model, lin, pv = car
    t = np.arange(int(round(T_END / dt)) + 1) * dt
    u, ud = road(t)
    X = simulate_linear(lin, u, dt)
    p = np.concatenate([pv, L1, L2, [tau_eq]])
    x0 = np.concatenate([X[0, :2] + [0.01, -0.01], np.zeros(9)])  # 1 cm off, at rest, E1 = 0
    zeta = (lin.C[0, 0] * u + lin.D[0, 0] * ud)[:, 0]
    return t, X, zeta, run_oracle(model, "smo1", scheme, X[:, :2], p, dt, x0=x0)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_first_stage_slides_and_latches_the_second(car, scheme):
    dt = 1e-3
    t, X, _, R = run(car, scheme, dt, 2e-3)
    E1 = R["states"][:, 8:10]
    assert np.all(np.diff(E1, axis=0) >= 0) and set(np.unique(E1)) == {0.0, 1.0}
    on = np.argmax(E1 > 0, axis=0)
    # From 1 cm away at most L1 closes the gap (the velocity error helps or hinders by <= 0.1):
    # the latch cannot fire before 0.01 / (L1 + 0.1) nor long after 0.01 / (L1 - 0.1).
    assert np.all(t[on] >= 0.01 / (L1 + 0.1)) and np.all(t[on] <= 0.01 / (L1 - 0.1) + dt)
    after = np.arange(t.size)[:, None] > on[None, :] + 1
    res = np.abs(R["residual"])
    if scheme == "explicit":  # forward Euler keeps e1 within one step of the gain, each way
        assert np.all(res <= 2 * L1 * dt + (~after) * 1.0)
    else:  # the projection returns e1 = 0 exactly once sliding
        assert np.all(res[after] == 0.0)


@pytest.mark.parametrize(("dt", "tau_eq"), [(1e-3, 2e-3), (1e-3, 5e-3), (5e-4, 2e-3)])
def test_implicit_equivalent_injection_gives_zeta(car, dt, tau_eq):
    t, X, zeta, R = run(car, "implicit", dt, tau_eq)
    lin = car[1]
    dzeta = lin.C[0, 0] * (0.005 * W1 + 0.002 * W2) + lin.D[0, 0] * (0.005 * W1**2 +
                                                                     0.002 * W2**2)
    # Tolerance: the first-order low-pass on s2 lags by at most tau_eq max|zeta'|; the first
    # stage's s1 and the second stage's projection are backward differences of y, which add up
    # to two samples of lag (the first stage's own low-pass is inside a loop that tracks the
    # velocity with a lag of about dt, not tau_eq, at these frequencies).
    steady = t >= T_STEADY
    err = np.abs(R["zeta"][steady, 0] - zeta[steady])
    assert err.max() <= (tau_eq + 2 * dt) * dzeta, err.max()
    # and the velocity is the backward difference's, within max|q''| dt / 2 (+20 %)
    qdd = np.abs(np.diff(X[:, 2:], axis=0) / dt).max(axis=0)
    assert np.all(np.abs(R["qd_hat"] - X[:, 2:])[steady].max(axis=0) <= 1.2 * qdd * dt / 2)


def test_implicit_does_not_chatter(car):
    dt = 1e-3
    tv = {}
    for scheme in ("explicit", "implicit"):
        t, _, _, R = run(car, scheme, dt, 2e-3)
        inj = R["injection"][t >= T_STEADY]
        tv[scheme] = np.abs(np.diff(inj, axis=0)).sum(axis=0) / (dt * (inj.shape[0] - 1))
    ratio = tv["explicit"] / tv["implicit"]
    assert np.all(ratio > 10), ratio  # measured: about 700 (wheel) and 2e5 (body)
