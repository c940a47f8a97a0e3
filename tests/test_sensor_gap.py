"""The truth-free score (modelgen.analysis.sensor_gap) against physical facts and the truth.

- Over the true road the predicted channels differ from the measured ones by the sensor noise
  alone: the gap's standard deviation is the stated sigma (every vehicle, both suites).
- Noise-free, the true road leaves (almost) no gap: the prediction is the simulator's own.
- The score ranks estimators as their true error does, grows with a wrong road, and grows with
  wrong vehicle parameters under the true road (it scores road and model together).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import modelgen
from modelgen.analysis.bench.accuracy import run_estimator
from modelgen.analysis.evaluation import accuracy
from modelgen.analysis.sensor_gap import SensorGap, after_run_in, predicted_channels, sensor_gap
from modelgen.errors import DataError


@pytest.fixture(scope="module")
def plates():
    return modelgen.scenario("lcpc-plates", length_m=700.0).simulate()


@pytest.mark.parametrize(("name", "sensors"), [
    ("lcpc-plates", "paper"), ("lcpc-plates", "instrumented"), ("tractor-roll", "paper"),
    ("quarter-car", "paper")])
def test_true_road_leaves_the_sensor_noise(name, sensors):
    m = modelgen.scenario(name, length_m=300.0, sensors=sensors).simulate()
    gap = sensor_gap(m.truth.u, m)
    sigma = m.metadata["noise_sigma"]
    for channel, g in gap.channels.items():
        assert g.noise == pytest.approx(sigma[channel])
        # 1.5 k samples past the run-in: the sample std of white noise is within ~4 %
        assert g.std == pytest.approx(sigma[channel], rel=0.08), channel
        assert g.rms == pytest.approx(g.std, rel=0.02), channel  # no offset to explain


def test_noise_free_true_road_is_predicted_exactly():
    m = modelgen.scenario("lcpc-plates", length_m=300.0, noise=0.0).simulate()
    gap = sensor_gap(m.truth.u, m)
    # the only difference to the simulator's run: the road rate is a central difference
    assert gap.score < 2e-3
    pred = predicted_channels(m.truth.u, m)
    keep = after_run_in(m.distance)
    for name, values in pred.items():
        measured = m.channels[name][keep]
        if np.std(measured) > 0:
            assert np.corrcoef(measured, values[keep])[0, 1] > 0.9999, name


def test_yaw_is_not_scored_on_a_straight_drive(plates):
    gap = sensor_gap(plates.truth.u, plates)
    assert {n for n, g in gap.channels.items() if not g.excited} == {"psi_rad", "psi_d_radps"}
    assert gap.score == pytest.approx(np.median(
        [g.relative for g in gap.channels.values() if g.excited]))


def test_score_ranks_estimators_as_their_true_error(plates):
    names = ("akf-rts", "smo1-implicit", "smo1-explicit")
    scores, errors = [], []
    for name in names:
        est = run_estimator(name, plates)
        scores.append(sensor_gap(est, plates).score)
        errors.append(accuracy(est, plates).rms_mm)
    assert np.argsort(errors).tolist() == [0, 1, 2]
    assert np.argsort(scores).tolist() == [0, 1, 2]
    floor = sensor_gap(plates.truth.u, plates).score  # the true road: the noise alone
    assert floor < scores[1] and floor < 1.1 * scores[0]


def test_a_wrong_road_or_wrong_parameters_widen_the_gap(plates):
    floor = sensor_gap(plates.truth.u, plates).score
    assert sensor_gap(1.2 * plates.truth.u, plates).score > 5 * floor
    from modelgen.model.vehicle import load_model

    model = load_model(plates.vehicle)
    nominal = model.load_parameters(plates.metadata["params"])
    softer = nominal.replace(**{k: 0.7 * v for k, v in nominal.values.items()
                                if k.startswith("B_") and not k.startswith("B_r")
                                and not k.startswith("B_f")})
    assert sensor_gap(plates.truth.u, plates, softer).score > 3 * floor


def test_bad_roads_are_refused(plates):
    u = plates.truth.u.copy()
    with pytest.raises(DataError, match="shape"):
        sensor_gap(u[:, :2], plates)
    u[100, 1] = np.nan
    with pytest.raises(DataError, match="NaN"):
        sensor_gap(u, plates)
    bare = dataclasses.replace(plates, channels={"gps_lat_deg": plates.distance * 0})
    with pytest.raises(DataError, match="no channel"):
        sensor_gap(plates.truth.u, bare)


def test_record_round_trips(plates):
    gap = sensor_gap(plates.truth.u, plates)
    back = SensorGap.from_dict(gap.as_dict())
    assert back == gap
    with pytest.raises(DataError, match="sensor gap record"):
        SensorGap.from_dict({"channels": {}})


def test_estimate_score_prints_and_records(tmp_path, capsys):
    from modelgen.cli import main

    meas, est = tmp_path / "m.csv", tmp_path / "e.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--length", "300",
                 "--out", str(meas)]) == 0
    capsys.readouterr()
    assert main(["estimate", str(meas), "--score", "--out", str(est)]) == 0
    out = capsys.readouterr().out
    assert "sensor gap of sta-implicit" in out and "z_s_m" in out
    from modelgen.estimation.estimate_files import load_estimate

    e, _ = load_estimate(est)
    recorded = SensorGap.from_dict(e.metadata["sensor_gap"])
    assert f"{100 * recorded.score:.2f} %" in out
    assert set(recorded.channels) == {"z_u_m", "z_s_m"}
