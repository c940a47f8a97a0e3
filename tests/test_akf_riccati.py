"""The augmented Kalman filter's stationary Riccati solution at any sample rate (issue 30).

SciPy's Schur method gave up ("Reordering of (A, B) failed ... very ill-conditioned") on a
half_tractor with two body accelerometers at high rates, depending on the last bits of dt. Each
solution is checked here against the DARE itself, written out independently of the module, and
the filter's estimate against the simulator's road.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from modelgen.analysis.bench.accuracy import run_accuracy
from modelgen.errors import DataError
from modelgen.estimation.baselines.akf import channel_rows, kalman_model
from modelgen.estimation.baselines.riccati import doubling, stationary_covariance
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_model
from modelgen.world.scenarios import scenario
from modelgen.world.sensors import channel_catalog

RATES = (100.0, 200.0, 413.0, 1000.0, 1500.0, 1652.0, 2000.0)
BODY = {"half_tractor": ("acc_body_left_mps2", "acc_body_right_mps2"),
        "quarter_car": ("acc_body_wheel_mps2",)}


def _dare_residual(km):
    """||P - (A P A^T + Q - A P H^T (H P H^T + R)^-1 H P A^T)||_F / ||P||_F."""
    A, P, H = km.Ad, km.P, km.H
    Q = km.Qd + 1e-18 * np.eye(A.shape[0])  # the regularization kalman_model adds
    gain = A @ P @ H.T @ np.linalg.inv(H @ P @ H.T + km.R)
    right = A @ P @ A.T + Q - gain @ H @ P @ A.T
    return np.linalg.norm(P - right) / np.linalg.norm(P)


def _body_accelerometers(vehicle, speed, sigma):
    model = VehicleModel(vehicle)
    p = model.load_parameters()
    if model.speed_parameter:
        p = p.replace(**{model.speed_parameter: speed})
    lin, _, geometry = compiled_model(model, p)
    catalog = channel_catalog(model, ())
    rows = channel_rows(model, [catalog[n] for n in BODY[vehicle]], geometry, p.values)
    return lin, rows, np.full(len(BODY[vehicle]), sigma)


@pytest.mark.parametrize("vehicle,speed,sigma", [("half_tractor", 5.0, 0.2),
                                                 ("half_tractor", 10.0, 0.02),
                                                 ("quarter_car", 10.0, 0.02)])
def test_stationary_gain_at_every_rate_solves_the_dare(vehicle, speed, sigma):
    lin, rows, sig = _body_accelerometers(vehicle, speed, sigma)
    for rate in RATES:
        km = kalman_model(lin, 1.0 / rate, speed, "C", sig, rows=rows)
        assert _dare_residual(km) < 1e-8, rate
        # what the filter states about it (the estimate's metadata carries it)
        assert km.riccati["method"] in ("schur", "doubling")
        assert km.riccati["residual"] == pytest.approx(_dare_residual(km), rel=0.5, abs=1e-14)
        # the stabilizing solution: the filter's closed loop A (I - K H) is stable
        closed = km.Ad @ (np.eye(km.Ad.shape[0]) - km.K @ km.H)
        assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0, rate
        assert np.linalg.eigvalsh(km.P).min() > -1e-9 * np.abs(km.P).max(), rate


def test_doubling_equals_the_schur_solution_where_both_work():
    lin, rows, sig = _body_accelerometers("quarter_car", 10.0, 0.02)
    km = kalman_model(lin, 1e-3, 10.0, "C", sig, rows=rows)
    Q = km.Qd + 1e-18 * np.eye(km.Ad.shape[0])
    schur = solve_discrete_are(km.Ad.T, km.H.T, Q, km.R)
    # the doubling's own residual is about 1e-10 on this problem (closed-loop radius
    # 0.9997); the covariance it gives then agrees to the conditioning, about 1e-6
    np.testing.assert_allclose(doubling(km.Ad, km.H, Q, km.R), schur, rtol=0,
                               atol=1e-5 * np.abs(schur).max())


def test_an_undetectable_unstable_mode_is_refused_in_one_line():
    # x1 grows by 1.5 per sample and no channel sees it: no stabilizing solution exists
    A, H = np.diag([1.5, 0.5]), np.array([[0.0, 1.0]])
    with pytest.raises(DataError, match="ill-conditioned") as info:
        stationary_covariance(A, H, np.eye(2), np.eye(1), what="the test filter")
    assert "\n" not in str(info.value) and "the test filter" in str(info.value)


def test_akf_rts_on_the_half_tractor_at_1652_hz(tmp_path):
    """The drive on which SciPy's Schur method failed: the smoother's road is as good as the
    super-twisting observer's on the same channels (measured: akf-rts 2.29 mm, corr 0.971;
    sta-implicit 2.36 mm, corr 0.971)."""
    sensors = tmp_path / "body.toml"
    sensors.write_text("".join(f'[[channel]]\nkind = "acceleration"\nat = "{side}"\n'
                               "sigma = 0.2\n" for side in ("left", "right")), encoding="utf-8")
    meas = scenario("tractor-roll", sensors=sensors, speed_kmh=18.0, length_m=250.0,
                    rate_hz=1652.0).simulate()
    res = run_accuracy(meas, estimators=["akf-rts", "sta-implicit"])
    assert res["akf-rts"].rms_mm <= 1.2 * res["sta-implicit"].rms_mm
    assert res["akf-rts"].corr > 0.95
