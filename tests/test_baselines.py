"""Baselines: the augmented Kalman filter / RTS smoother and the inertial profiler.

Independent references: Van Loan's discretization against a quadrature of the covariance
integral; the stationary gain against the Riccati recursion iterated to convergence; the
stationary filter and smoother against textbook time-varying implementations written here;
the shaping filter's spectrum against ISO 8608; the inertial profiler against an analytic
road and body motion. Accuracy floors on simulated drives are regression guards with the
measured figures quoted.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import integrate
from scipy.linalg import expm

from modelgen.analysis.bench.accuracy import simulate
from modelgen.analysis.evaluation import accuracy
from modelgen.errors import DataError, SpecError
from modelgen.estimation.baselines import BASELINES, available, run_baseline
from modelgen.estimation.baselines.akf import (
    continuous_model,
    discretize,
    filter_smooth,
    kalman_model,
    road_noise,
)
from modelgen.estimation.baselines.inertial import inertial_profile
from modelgen.metrics.iso8608 import iso8608_gd0
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_linear_model

DT = 1e-3
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quarter():
    model = VehicleModel("quarter_car")
    return compiled_linear_model(model, model.load_parameters())[0]


@pytest.fixture(scope="module")
def quarter_kalman(quarter):
    return kalman_model(quarter, DT, 20.0, "C", np.array([5e-5, 5e-5]))


def test_van_loan_matches_quadrature(quarter):
    a, q_w = road_noise("C", 20.0)
    F, Qc = continuous_model(quarter, a, q_w, model_noise=0.05)
    Ad, Qd = discretize(F, Qc, DT)
    np.testing.assert_allclose(Ad, expm(F * DT), rtol=0, atol=1e-13)
    ref = integrate.quad_vec(lambda s: expm(F * s) @ Qc @ expm(F * s).T, 0.0, DT,
                             epsabs=0, epsrel=1e-12)[0]
    np.testing.assert_allclose(Qd, ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_continuous_model_substitutes_the_road_rate(quarter):
    """Without noise, x' = F x must be the vehicle ODE with u' = -a u (D u' handled)."""
    a, _ = road_noise("C", 20.0)
    F, _ = continuous_model(quarter, a, 0.0)
    rng = np.random.default_rng(0)
    q, qd, u = rng.normal(size=2), rng.normal(size=2), rng.normal(size=1)
    x = np.concatenate([q, qd, u])
    M, B, K, C, D = quarter.M, quarter.B, quarter.K, quarter.C, quarter.D
    qdd = np.linalg.solve(M, C @ u + D @ (-a * u) - B @ qd - K @ q)
    np.testing.assert_allclose(F @ x, np.concatenate([qd, qdd, -a * u]), rtol=1e-12)


def test_shaping_filter_spectrum_is_iso8608():
    speed, corner = 20.0, 0.011
    a, q_w = road_noise("C", speed, corner)
    gd = iso8608_gd0("C")
    for n in (0.05, 0.5, 2.0):  # cycles/m
        f = n * speed
        psd_time = 2 * q_w / ((2 * np.pi * f) ** 2 + a**2)  # one-sided, m^2/Hz
        psd_distance = psd_time * speed  # m^3
        iso = gd * (n / 0.1) ** -2
        assert psd_distance == pytest.approx(iso / (1 + (corner / n) ** 2), rel=1e-12)


def test_stationary_gain_solves_the_riccati_recursion(quarter_kalman):
    km = quarter_kalman
    P = km.Qd.copy()
    for _ in range(20000):
        S = km.H @ P @ km.H.T + km.R
        K = P @ km.H.T @ np.linalg.inv(S)
        P = km.Ad @ (P - K @ km.H @ P) @ km.Ad.T + km.Qd
    np.testing.assert_allclose(km.P, P, rtol=1e-6, atol=1e-6 * np.abs(P).max())
    np.testing.assert_allclose(km.K, K, rtol=1e-5, atol=1e-6 * np.abs(K).max())


def _simulate_model(km, n, seed=1):
    rng = np.random.default_rng(seed)
    Lq = np.linalg.cholesky(km.Qd + 1e-30 * np.eye(km.Qd.shape[0]))
    x = np.zeros(km.Ad.shape[0])
    Y = np.empty((n, km.n_q))
    for k in range(n):
        Y[k] = km.H @ x + np.sqrt(np.diag(km.R)) * rng.standard_normal(km.n_q)
        x = km.Ad @ x + Lq @ rng.standard_normal(x.size)
    return Y


def _time_varying(km, Y, x0, P0):
    """Textbook Kalman filter and RTS smoother with the covariance sequence."""
    n, nx = Y.shape[0], km.Ad.shape[0]
    xp, Pp = x0.copy(), P0.copy()
    xf, Pf, xps, Pps = (np.empty((n, nx)), np.empty((n, nx, nx)), np.empty((n, nx)),
                        np.empty((n, nx, nx)))
    for k in range(n):
        xps[k], Pps[k] = xp, Pp
        S = km.H @ Pp @ km.H.T + km.R
        K = Pp @ km.H.T @ np.linalg.inv(S)
        xf[k] = xp + K @ (Y[k] - km.H @ xp)
        Pf[k] = Pp - K @ km.H @ Pp
        xp, Pp = km.Ad @ xf[k], km.Ad @ Pf[k] @ km.Ad.T + km.Qd
    xs = xf.copy()
    for k in range(n - 2, -1, -1):
        J = Pf[k] @ km.Ad.T @ np.linalg.inv(Pps[k + 1])
        xs[k] = xf[k] + J @ (xs[k + 1] - xps[k + 1])
    return xf, xs


def test_stationary_filter_and_smoother_equal_time_varying_ones(quarter_kalman):
    km = quarter_kalman
    Y = _simulate_model(km, 6000)
    x0 = np.zeros(km.Ad.shape[0])
    xf_tv, xs_tv = _time_varying(km, Y, x0, km.P)  # started at the stationary covariance
    xf, xs = filter_smooth(km, Y, x0, smooth=True)
    scale = np.abs(xf_tv).max(0)
    np.testing.assert_allclose(xf / scale, xf_tv / scale, rtol=0, atol=1e-9)
    # The smoother's covariances differ only at the end, where the time-varying one sees the
    # boundary; compare away from it.
    np.testing.assert_allclose(xs[:4000] / scale, xs_tv[:4000] / scale, rtol=0, atol=1e-6)
    # Started far from the stationary covariance, the filters agree once it has converged.
    xf_cold, _ = _time_varying(km, Y, x0, 1e3 * km.P)
    late = slice(3000, None)
    np.testing.assert_allclose(xf[late] / scale, xf_cold[late] / scale, rtol=0, atol=1e-6)


def test_akf_on_the_quarter_car():
    meas = simulate("quarter-car", 1, "paper")
    filt, smooth = run_baseline("akf", meas), run_baseline("akf-rts", meas)
    a, s = accuracy(filt, meas), accuracy(smooth, meas)
    # Measured (seed 1): akf 0.95 mm, corr 0.996; akf-rts 0.19 mm. Floors at about 2x.
    assert a.rms_mm < 2.0 and a.corr > 0.99
    assert s.rms_mm < 0.5 * a.rms_mm
    assert filt.q_hat.shape == (len(meas), 2) and filt.u.shape == (len(meas), 1)
    assert filt.metadata["road_class"] == "C"


def test_akf_rts_runs_the_full_car():
    # Its run time is a benchmark figure (`modelgen bench accuracy` reports "seconds"), not a
    # test assertion.
    meas = simulate("lcpc-plates", 1, "paper")  # 50k samples, 8 DOF: 20 states
    est = run_baseline("akf-rts", meas)
    n_q, n_u = len(VehicleModel("full_car").coordinates), len(meas.truth.inputs)
    assert est.q_hat.shape == est.qd_hat.shape == (len(meas), n_q)
    assert est.u.shape == (len(meas), n_u) and est.inputs == meas.truth.inputs
    assert np.isfinite(est.q_hat).all() and np.isfinite(est.u).all()


def test_inertial_profile_recovers_an_analytic_road():
    """Body motion h(t) and road u(x) given in closed form: acc = h'', laser = h - u.

    The road is faded in and out over the record (sin^2 envelope): the profiler's zero-phase
    high-pass leaves end transients over about a cut-off wavelength at each end, growing with
    the profile's curvature there (a 4 mm, 25 m wave ending mid-cycle gives 1.7 mm over the
    last 40 m), a property of the method that the simulated drives cover; here the
    integration and the pass band are tested.
    """
    v, n = 20.0, 20001
    t = np.arange(n) * DT
    x = v * t
    fade = np.sin(np.pi * x / x[-1]) ** 2
    u = fade * (4e-3 * np.sin(2 * np.pi * x / 25 + 0.4) + 1e-3 * np.sin(2 * np.pi * x / 2.2))
    w1, w2 = 2 * np.pi * 1.3, 2 * np.pi * 11.0
    h = 0.01 * np.sin(w1 * t) + 1e-3 * np.sin(w2 * t + 0.3)
    acc = -0.01 * w1**2 * np.sin(w1 * t) - 1e-3 * w2**2 * np.sin(w2 * t + 0.3)
    meas = SimpleNamespace(vehicle="quarter_car", time=t, speed=np.full(n, v), distance=x,
                           channels={"acc_body_wheel_mps2": acc, "laser_wheel_m": h - u},
                           metadata={}, validate=lambda **_: None,
                           truth=SimpleNamespace(u=u[:, None]))
    est = inertial_profile(meas)
    res = accuracy(est, meas, wheels=[("wheel", "left", 0.0)], plates=[])
    # Trapezoidal double integration errs by (w dt)^2 / 12 relative at 11 Hz (4e-4 of the
    # 1 mm body motion); the 100 m high-pass keeps 25 m waves to 1e-4.
    assert res.rms_mm < 2e-3
    assert res.corr > 0.99999


def test_inertial_profiler_on_the_instrumented_quarter_car():
    meas = simulate("quarter-car", 1, "instrumented")
    assert available(meas) == list(BASELINES)
    res = accuracy(run_baseline("inertial", meas), meas)
    # Noise floor: laser 0.1 mm white (0.03 mm in band), accelerometer 0.02 m/s^2 (0.05 mm in
    # band); measured 0.06 mm.
    assert res.rms_mm < 0.2 and res.corr > 0.999


def test_baseline_errors():
    meas = simulate("quarter-car", 1, "paper")
    assert available(meas) == ["akf", "akf-rts"]
    with pytest.raises(DataError, match="laser_wheel_m"):
        run_baseline("inertial", meas)
    with pytest.raises(SpecError, match="unknown baseline"):
        run_baseline("lidar", meas)
    with pytest.raises(SpecError, match="road model"):
        run_baseline("akf", meas, road_model="pink")
    with pytest.raises(SpecError, match="longest_wave_m"):
        inertial_profile(simulate("quarter-car", 1, "instrumented"), longest_wave_m=0.0)


def test_baselines_need_neither_sympy_nor_casadi():
    code = (
        "import numpy as np\n"
        "from modelgen.world.measurement import Measurement\n"
        "from modelgen.estimation.baselines import run_baseline\n"
        "import modelgen.analysis.evaluation, modelgen.estimation.gain_design\n"
        "import modelgen.estimation.preprocess\n"
        "n = 2000; t = np.arange(n) * 1e-3; rng = np.random.default_rng(0)\n"
        "ch = {'z_u_m': rng.normal(0, 1e-3, n), 'z_s_m': rng.normal(0, 1e-3, n)}\n"
        "m = Measurement('quarter_car', 'paper', t, 20 * t, np.full(n, 20.0), ch, None,\n"
        "    {'params': 'passenger', 'road_class': 'C',\n"
        "     'noise_sigma': {'z_u_m': 5e-5, 'z_s_m': 5e-5}})\n"
        "run_baseline('akf-rts', m)\n"
        "import sys, json\n"
        "print(json.dumps(sorted(k for k in sys.modules\n"
        "    if k.split('.')[0] in ('sympy', 'casadi'))))\n")
    out = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
