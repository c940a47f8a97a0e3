"""The observers' latency (modelgen.estimation.latency): the fractional advance against a
ramp, the delay of the raw estimate against the truth (cross-correlation), and the aligned
estimate's metadata."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.estimation.latency import advanced, latency_s
from modelgen.estimation.observer import Observer
from modelgen.world.scenarios import scenario


def test_a_ramp_advanced_by_a_fraction_of_a_sample():
    ramp = np.arange(20.0)[:, None] * np.array([[1.0, -2.0]])
    out = advanced(ramp, 2.25)
    np.testing.assert_allclose(out[:17], ramp[:17] + 2.25 * np.array([1.0, -2.0]),
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out[-2:], ramp[[-1, -1]])  # held past the end
    np.testing.assert_array_equal(advanced(ramp, 0.0), ramp)


def test_latency_is_the_equivalent_value_filter_s_time_constant():
    assert latency_s("smo1", {"tau_eq": 0.004}) == 0.004
    assert latency_s("sta", {"tau_eq": 0.002}) == 0.002
    assert latency_s("hosm-model", {"tau_eq": 0.004}) == 0.0


@pytest.fixture(scope="module")
def drive():
    return scenario("quarter-car", length_m=300.0).simulate()


def _lag_samples(estimate: np.ndarray, truth: np.ndarray, most: int = 15) -> float:
    """The delay (samples, parabolic peak) of ``estimate`` behind ``truth``: the shift that
    maximizes their correlation, over the differenced signals (the road's slope: its long
    waves would make the peak flat)."""
    e, t = np.diff(estimate)[most:-most], np.diff(truth)
    shifts = np.arange(-most + 1, most)
    c = np.array([np.dot(e, t[most - d:len(t) - most - d]) for d in shifts])
    k = int(np.argmax(c))
    assert 0 < k < len(c) - 1, "the peak is at the edge of the search"
    return shifts[k] + 0.5 * (c[k - 1] - c[k + 1]) / (c[k - 1] - 2 * c[k] + c[k + 1])


@pytest.mark.parametrize("method", ["smo1", "sta"])
def test_the_raw_estimate_lags_by_tau_eq_and_the_aligned_one_does_not(drive, method):
    raw = Observer("quarter_car", method, "implicit", params="passenger", align=False).run(drive)
    est = Observer("quarter_car", method, "implicit", params="passenger").run(drive)
    tau = est.metadata["design"]["gains"]["tau_eq"] / drive.dt
    assert est.metadata["latency"] == {"seconds": pytest.approx(tau * drive.dt),
                                       "removed": True}
    assert raw.metadata["latency"]["removed"] is False
    truth = drive.truth.u[:, 0]
    assert _lag_samples(raw.u[:, 0], truth) == pytest.approx(tau, abs=1.0)
    assert abs(_lag_samples(est.u[:, 0], truth)) < 1.0
    np.testing.assert_array_equal(est.q_hat, raw.q_hat)  # only the road is advanced
