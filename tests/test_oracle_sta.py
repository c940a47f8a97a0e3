"""Super-twisting observer reference: convergence, accuracy orders, no chattering when implicit.

Truth data: the quarter car's linear model driven by the piecewise-linear interpolation of a
smooth road, discretized exactly (matrix exponential of the system augmented with the road's
value and slope), so the only errors are the observer's.
"""

from __future__ import annotations

import numpy as np
import pytest
from _shared import ROAD_W1, ROAD_W2
from _shared import exact_linear_response as simulate_linear
from _shared import two_sine_road as road

from modelgen.model.vehicle import load_model
from modelgen.observers.oracle import run_oracle

T_END, T_STEADY = 2.0, 1.0  # s: run length, start of the steady-state window




@pytest.fixture(scope="module")
def car():
    model = load_model("quarter_car")
    params = model.load_parameters("passenger")
    return model, model.linear(params), model.parameter_vector(params)


def truth(lin, dt):
    t = np.arange(int(round(T_END / dt)) + 1) * dt
    u, ud = road(t)
    return t, simulate_linear(lin, u, dt), u, ud


def gains(pv, tau_eq=0.01):
    # Perturbation bounds f+ (m/s^2): |G zeta| <= 35 on the wheel, 0 on the body plus the
    # coupling through M^-1 B; alpha = 1.1 f+, lambda = 1.5 sqrt(f+) (Davila et al. 2005).
    fplus = np.array([60.0, 10.0])
    return np.concatenate([pv, 1.5 * np.sqrt(fplus), 1.1 * fplus, [tau_eq]])


def wrong_start(X):
    """An initial state off by +1 cm (wheel) and -1 cm (body), at rest: x1, x2, w_f, u."""
    return np.concatenate([X[0, :2] + [0.01, -0.01], np.zeros(5)])


def total_variation_per_second(v, dt):
    return np.abs(np.diff(v, axis=0)).sum(axis=0) / (dt * (v.shape[0] - 1))


def slope(taus, errors):
    return np.polyfit(np.log(taus), np.log(errors), 1)[0]


def test_explicit_converges_in_finite_time_with_orders_tau2_and_tau(car):
    model, lin, pv = car
    taus = [1e-3, 5e-4, 2.5e-4, 1.25e-4]
    e1, e2 = [], []
    for dt in taus:
        t, X, _, _ = truth(lin, dt)
        R = run_oracle(model, "sta", "explicit", X[:, :2], gains(pv), dt, x0=wrong_start(X))
        err1, err2 = np.abs(R["q_hat"] - X[:, :2]), np.abs(R["qd_hat"] - X[:, 2:])
        steady = t >= T_STEADY
        e1.append(err1[steady].max(axis=0))
        e2.append(err2[steady].max(axis=0))
        # Finite time: within 0.1 s both errors are inside twice their steady-state band and
        # stay there (a linear observer would still carry exp(-t/T) of the 1 cm offset).
        after = t >= 0.1
        assert np.all(err1[after] <= 2 * e1[-1]) and np.all(err2[after] <= 2 * e2[-1])
        assert np.all(err1[0] == 0.01)
    e1, e2 = np.array(e1), np.array(e2)
    for j in range(2):  # wheel and body
        assert 1.7 <= slope(taus, e1[:, j]) <= 2.3, e1[:, j]
        assert 0.7 <= slope(taus, e2[:, j]) <= 1.3, e2[:, j]


def test_implicit_is_exact_in_position_and_first_order_in_velocity(car):
    model, lin, pv = car
    taus, e2 = [1e-3, 5e-4, 2.5e-4], []
    for dt in taus:
        t, X, _, _ = truth(lin, dt)
        R = run_oracle(model, "sta", "implicit", X[:, :2], gains(pv), dt, x0=wrong_start(X))
        steady = t >= T_STEADY
        # Sliding: the projection returns e = 0 exactly, so x1 = y to the last bit.
        assert np.all(R["residual"][steady] == 0.0)
        np.testing.assert_array_equal(R["q_hat"][steady], X[steady, :2])
        err2 = np.abs(R["qd_hat"] - X[:, 2:])[steady].max(axis=0)
        # x2_k is then the backward difference (y_k - y_{k-1}) / dt = q'(t_k - dt/2) + O(dt^2):
        # its error is at most max|q''| dt / 2 (plus a margin of 20 % for the O(dt^2) term).
        qdd = np.abs(np.diff(X[:, 2:], axis=0) / dt).max(axis=0)
        assert np.all(err2 <= 1.2 * qdd * dt / 2)
        e2.append(err2)
    for j in range(2):
        assert 0.9 <= slope(taus, np.array(e2)[:, j]) <= 1.1


def test_implicit_does_not_chatter(car):
    model, lin, pv = car
    dt = 1e-3
    t, X, _, _ = truth(lin, dt)
    steady = t >= T_STEADY
    tv = {}
    for scheme in ("explicit", "implicit"):
        R = run_oracle(model, "sta", scheme, X[:, :2], gains(pv), dt, x0=wrong_start(X))
        tv[scheme] = total_variation_per_second(R["injection"][steady], dt)
    ratio = tv["explicit"] / tv["implicit"]
    assert np.all(ratio > 10), ratio  # measured: about 260 (wheel) and 1e5 (body)


def test_equivalent_injection_gives_zeta_within_the_filter_lag(car):
    model, lin, pv = car
    dt, tau_eq = 5e-4, 2e-3
    t, X, u, ud = truth(lin, dt)
    kt, ct = lin.C[0, 0], lin.D[0, 0]
    zeta = (kt * u + ct * ud)[:, 0]
    w1, w2 = ROAD_W1, ROAD_W2
    dzeta = kt * (0.005 * w1 + 0.002 * w2) + ct * (0.005 * w1**2 + 0.002 * w2**2)
    R = run_oracle(model, "sta", "implicit", X[:, :2], gains(pv, tau_eq), dt,
                      x0=wrong_start(X))
    steady = t >= T_STEADY
    # The low-pass lags by at most tau_eq max|zeta'|; the backward differences behind the
    # projected injection add up to about two samples more.
    err = np.abs(R["zeta"][steady, 0] - zeta[steady])
    assert err.max() <= (tau_eq + 2 * dt) * dzeta, err.max()
