"""HOSM differentiator and model-based HOSM observer references: exactness, accuracy orders,
robustness to noise, no chattering when implicit.

The differentiator acts coordinate by coordinate, so the quarter car's two coordinates carry
arbitrary test signals; the model only enters the zeta readout. Vehicle truth data: the quarter
car's linear model under the piecewise-linear interpolation of a smooth road, discretized
exactly (matrix exponential of the system augmented with the road's value and slope).
"""

from __future__ import annotations

import numpy as np
import pytest
from _shared import ROAD_W1, ROAD_W2
from _shared import exact_linear_response as simulate_linear
from _shared import two_sine_road as road

from modelgen.model.vehicle import load_model
from modelgen.observers.oracle import run_oracle

EPS = np.finfo(float).eps
LAMBDAS = [3.0, 1.5, 1.1]  # Levant's recursive-form values for order 2
OMEGA = 1000.0  # the implicit scheme's linear terms at the default omega dt = 1, dt = 1 ms
A, W = 0.5, 2.0  # test sinusoid q = A sin(W t): |q'''| = A W^3 = 4
L_SINE = 2 * A * W**3


@pytest.fixture(scope="module")
def car():
    model = load_model("quarter_car")
    params = model.load_parameters("passenger")
    return model, model.linear(params), model.parameter_vector(params)


def hosm_p(pv, L):
    return np.concatenate([pv, L, LAMBDAS, [OMEGA]])


def z2_of(R):
    return R["states"][:, 4:6]


def test_implicit_is_exact_on_a_quadratic(car):
    model, _, pv = car
    dt = 1e-3
    t = np.arange(2001)[:, None] * dt
    a, b, c = np.array([0.01, -0.02]), np.array([0.3, -0.1]), np.array([0.5, 0.2])
    Y = a + b * t + c * t**2  # q''' = 0 <= L: the differentiator is exact after convergence
    R = run_oracle(model, "hosm", "implicit", Y, hosm_p(pv, [10.0, 10.0]), dt)
    steady = t[:, 0] >= 1.0  # converged by ~0.33 s
    # The backward-Euler fixed point on a quadratic: z0 = q(t_k), z1 = (q_k - q_{k-1}) / dt =
    # q'(t_k - dt/2) exactly, z2 = q'' = 2c. Tolerance: rounding of y (eps max|y|) amplified by
    # one division by dt per derivative, with a factor 16 of margin (measured: ~4).
    scale = 16 * EPS * np.abs(Y).max()
    np.testing.assert_allclose(R["q_hat"][steady], Y[steady], rtol=0, atol=scale)
    np.testing.assert_allclose(R["qd_hat"][steady], (b + 2 * c * (t - dt / 2))[steady], rtol=0,
                               atol=scale / dt)
    np.testing.assert_allclose(z2_of(R)[steady], np.broadcast_to(2 * c, (steady.sum(), 2)),
                               rtol=0, atol=scale / dt**2)
    assert np.abs(z2_of(R)[steady] - 2 * c).max() / np.abs(2 * c).min() < 1e-8


def sine_errors(R, t, dt, steady):
    """Max errors of z0, z1, z2 per column; forward Euler's z1 is q' half a sample ahead."""
    tt = t[:, None]
    return np.array([
        np.abs(R["q_hat"] - A * np.sin(W * tt))[steady].max(axis=0),
        np.abs(R["qd_hat"] - A * W * np.cos(W * (tt + dt / 2)))[steady].max(axis=0),
        np.abs(z2_of(R) + A * W**2 * np.sin(W * tt))[steady].max(axis=0),
    ])


def slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def test_explicit_sampling_orders_on_a_sinusoid(car):
    model, _, pv = car
    taus, errs = [1e-3, 5e-4, 2.5e-4], []
    for dt in taus:
        t = np.arange(int(3.0 / dt) + 1) * dt
        Y = np.column_stack([A * np.sin(W * t)] * 2)
        R = run_oracle(model, "hosm", "explicit", Y, hosm_p(pv, [L_SINE] * 2), dt)
        errs.append(sine_errors(R, t, dt, t >= 1.5)[:, 0])  # converged by ~0.9 s
    errs = np.array(errs)
    # Levant 2003: |z_i - q^(i)| <= mu_i L tau^(3-i) with sampling alone (measured slopes
    # 2.8, 1.8, 0.92).
    for i in range(3):
        assert abs(slope(taus, errs[:, i]) - (3 - i)) <= 0.3, (i, errs[:, i])


def test_explicit_accuracy_orders_with_noise(car):
    model, _, pv = car
    dt = 2.5e-4  # L dt^3 = 1.25e-10: well below the noise, so noise sets the errors
    t = np.arange(int(3.0 / dt) + 1) * dt
    rng = np.random.default_rng(20080401)
    eps_pairs = [(1e-5, 1e-3), (1e-4, 1e-2)]
    eps, errs = [], []
    for pair in eps_pairs:
        noise = rng.uniform(-1.0, 1.0, (t.size, 2)) * np.array(pair)
        Y = A * np.sin(W * t)[:, None] + noise
        R = run_oracle(model, "hosm", "explicit", Y, hosm_p(pv, [L_SINE] * 2), dt)
        eps += list(pair)
        errs += list(sine_errors(R, t, dt, t >= 1.5).T)
    order = np.argsort(eps)
    eps, errs = np.array(eps)[order], np.array(errs)[order]
    # Levant 2003, Theorem 5: |z_i - q^(i)| <= mu_i L^(i/3) eps^((3-i)/3) with noise |n| <= eps.
    # Measured slopes: 0.95, 0.63, 0.31.
    for i in range(3):
        assert abs(slope(eps, errs[:, i]) - (3 - i) / 3) <= 0.15, (i, errs[:, i])


# ------------------------------------------------------------------------------ on the vehicle

def max_zeta_rate(lin):
    w1, w2 = ROAD_W1, ROAD_W2
    return lin.C[0, 0] * (0.005 * w1 + 0.002 * w2) + lin.D[0, 0] * (0.005 * w1**2 +
                                                                    0.002 * w2**2)



@pytest.fixture(scope="module")
def drive(car):
    _, lin, _ = car
    dt = 1e-3
    t = np.arange(2001) * dt
    u, ud = road(t)
    X = simulate_linear(lin, u, dt)
    return dt, t, X, (lin.C[0, 0] * u + lin.D[0, 0] * ud)[:, 0]


# L bounds d/dt of the wheel's unknown-input acceleration (max 490 m/s^3 here) for hosm-model,
# and |q'''| (about 600 m/s^3 on the wheel) for hosm; the body's are far smaller.
L_CAR = {"hosm": [2000.0, 100.0], "hosm-model": [2000.0, 100.0]}


@pytest.mark.parametrize("method", ["hosm", "hosm-model"])
def test_implicit_does_not_chatter_and_gives_zeta(car, drive, method):
    model, lin, pv = car
    dt, t, X, zeta = drive
    steady = t >= 1.0
    tv, err = {}, {}
    for scheme in ("explicit", "implicit"):
        R = run_oracle(model, method, scheme, X[:, :2], hosm_p(pv, L_CAR[method]), dt)
        inj = R["injection"][steady]
        tv[scheme] = np.abs(np.diff(inj, axis=0)).sum(axis=0) / (dt * (inj.shape[0] - 1))
        err[scheme] = np.abs(R["zeta"][steady, 0] - zeta[steady]).max()
    ratio = tv["explicit"] / tv["implicit"]
    assert np.all(ratio > 10), ratio  # measured: 6600 / 1500 (hosm), 780 / 1e5 (hosm-model)
    # Implicit z2 is a backward second difference (one sample late), z1 half a sample: zeta
    # lags by about one sample; tolerance two samples of max|zeta'|, 40 N (measured: 3 N and 6 N).
    assert err["implicit"] <= 2 * dt * max_zeta_rate(lin), err
    assert err["implicit"] < err["explicit"] / 10, err
