"""Long gaps in an accelerometer: filled from the other channels, else split with margins.

References: the simulator's noise-free body acceleration and true coordinates, and the
model's own body row (m_b z_b'' = -k_s d - c_s d'), which the fill must find from the data.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from modelgen.estimation import preprocess
from modelgen.estimation.baselines import run_baseline
from modelgen.estimation.gap_fill import MIN_EXPLAINED, filled_from_others
from modelgen.estimation.observer import Observer
from modelgen.model.vehicle import as_vehicle
from modelgen.world.scenarios import scenario

ACC, DEFL = "acc_body_wheel_mps2", "defl_wheel_m"
SENSORS = ('[[channel]]\nname = "acc_body_wheel_mps2"\nkind = "acceleration"\nat = "wheel"\n'
           'sigma = 0.02\n\n'
           '[[channel]]\nname = "defl_wheel_m"\nkind = "deflection"\nof = "wheel"\n'
           'sigma = 5e-5\n')
RATE = 500.0


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    path = tmp_path_factory.mktemp("gap-fill") / "sensors.toml"
    path.write_text(SENSORS, encoding="utf-8")
    return scenario("quarter-car", seed=5, sensors=str(path), speed_kmh=36.0, length_m=300.0,
                    rate_hz=RATE).simulate()


def _gapped(m, rows, names):
    channels = dict(m.channels)
    for n in names:
        channels[n] = channels[n].copy()
        channels[n][rows] = np.nan
    return replace(m, channels=channels)


def _body_acceleration(m):
    """The body's true acceleration (m/s^2): the truth's body height differentiated twice."""
    z = m.truth.q[:, list(as_vehicle(m.vehicle).coordinates).index("z_s")]
    return np.gradient(np.gradient(z, m.dt), m.dt)


def test_a_body_accelerometer_gap_is_filled_from_the_deflection(drive):
    m = drive
    k0 = int(12.0 * RATE)
    gap = np.zeros(len(m), dtype=bool)
    gap[k0:k0 + int(0.5 * RATE)] = True
    values = np.column_stack([m.channels[ACC], m.channels[DEFL]])
    lost = np.column_stack([gap, np.zeros(len(m), dtype=bool)])
    values[gap, 0] = 0.0  # what was there must not matter
    filled, rows, explained = filled_from_others(values, lost, gap, (True, False), 0, m.dt,
                                                 10.0 / 0.5)
    assert explained > max(MIN_EXPLAINED, 0.995)
    np.testing.assert_array_equal(rows, gap)
    truth = _body_acceleration(m)[gap]
    err = filled[gap] - truth
    # within the accelerometer's own noise (0.02 m/s^2) plus the differentiation's, against a
    # signal of about 1 m/s^2; its integral over the gap (the body's velocity change) off by
    # under 5 mm/s
    assert np.std(err) < 0.06 < 0.3 * np.std(truth)
    assert abs(np.sum(err) * m.dt) < 5e-3
    # a channel the others do not explain (noise) is not filled
    noise = np.random.default_rng(1).normal(size=len(m))
    other = np.column_stack([noise, m.channels[DEFL]])
    _, none, share = filled_from_others(other, lost, gap, (True, False), 0, m.dt, 20.0)
    assert not none.any() and share < 0.1


def test_measured_coordinates_across_the_filled_gap_are_the_clean_ones(drive):
    m = drive
    model = as_vehicle(m.vehicle)
    params = model.load_parameters(m.metadata["params_file"] or m.metadata["params"])
    k0 = int(12.0 * RATE)
    rows = slice(k0, k0 + int(0.5 * RATE))
    gapped = _gapped(m, rows, [ACC])
    Y = preprocess.measured_coordinates(gapped, model, params)
    Yc = preprocess.measured_coordinates(m, model, params)
    assert np.isfinite(Y).all()  # the filled rows are data
    # The clean drive's coordinates to within 1 mm over the gap and the 5 s either side, and
    # within 0.3 mm at the waves scored (shorter than 50 m: 0.2 Hz at 10 m/s; measured 0.13
    # mm at 500 Hz, the fill's residual integrated over the gap); interpolated
    # through the integrators instead, up to 210 mm on the logger corpus
    from scipy.signal import butter, sosfiltfilt

    near = slice(k0 - int(5 * RATE), k0 + int(5.5 * RATE))
    diff = Y - Yc
    short = sosfiltfilt(butter(2, 0.2, "highpass", fs=RATE, output="sos"), diff, axis=0)
    assert np.abs(diff[near]).max() < 1e-3 and np.abs(short[near]).max() < 3e-4
    for est in (Observer(m.vehicle, method="sta", scheme="implicit").run(gapped),
                run_baseline("akf-rts", gapped)):
        assert est.valid is None or est.valid.all()
        fill = est.metadata["sensors"]["gap_fill"][ACC]  # recorded, and warned about
        assert fill["samples"] == int(0.5 * RATE) and fill["explained"] > MIN_EXPLAINED
        assert "split_margin" not in est.metadata["sensors"]


def test_a_gap_in_every_channel_splits_with_stated_margins(drive):
    m = drive
    model = as_vehicle(m.vehicle)
    params = model.load_parameters(m.metadata["params_file"] or m.metadata["params"])
    k0, k1 = int(12.0 * RATE), int(13.0 * RATE)
    gapped = _gapped(m, slice(k0, k1), [ACC, DEFL])
    Y = preprocess.measured_coordinates(gapped, model, params)
    margin = int(round(preprocess.SPLIT_MARGIN_SHARE * preprocess.DEFAULT_LONGEST_WAVE
                       / 10.0 * RATE))
    missing = np.isnan(Y).any(axis=1)
    np.testing.assert_array_equal(np.flatnonzero(missing), np.arange(k0 - margin, k1 + margin))
    # outside the margins the coordinates' error against the truth at the waves scored
    # (shorter than 50 m: above 0.2 Hz at 10 m/s) is near the unsplit drive's (measured 1.27x)
    from scipy.signal import butter, sosfiltfilt

    sos = butter(2, 0.2, "highpass", fs=RATE, output="sos")
    q = m.truth.q
    bridged = np.column_stack([np.interp(np.arange(len(m)), np.flatnonzero(~missing),
                                         col[~missing]) for col in (Y - q).T])
    err = sosfiltfilt(sos, bridged, axis=0)[~missing]
    clean = sosfiltfilt(sos, preprocess.measured_coordinates(m, model, params) - q,
                        axis=0)[~missing]
    assert np.sqrt(np.mean(err ** 2)) < 1.5 * np.sqrt(np.mean(clean ** 2))
    # the estimators mark the margins not valid
    for run in (Observer(m.vehicle, method="sta", scheme="implicit").run,
                lambda x: run_baseline("akf-rts", x)):
        est = run(gapped)
        assert not est.valid[k0 - margin:k1 + margin].any()
        assert est.valid[:k0 - margin].all()
        cut = est.metadata["sensors"]["split_margin"][ACC]
        assert cut["samples"] == 2 * margin and cut["margin_m"] == pytest.approx(30.0)
