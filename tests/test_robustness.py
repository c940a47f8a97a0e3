"""Model error, sensor faults, speed profiles and gaps as scenarios (issue 13).

References: the perturbation is checked against the parameter file's own values times the
factor; faults against their definitions (multiples of the step, NaN run lengths, a linear
drift); the speed profile against the distance it must cover; the gap bridging against the
NumPy oracle and against the same drive without the gap; the absolute-error metric against
analytic cases.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from modelgen.analysis.evaluation import absolute_error_mm
from modelgen.errors import DataError, SpecError
from modelgen.estimation.gaps import gap_plan, prediction
from modelgen.estimation.inputs import parameters_of
from modelgen.estimation.observer import Observer
from modelgen.model.perturbation import GROUPS, matching, perturbed
from modelgen.model.vehicle import load_model
from modelgen.world.faults import SensorFaults, apply_faults
from modelgen.world.scenarios import scenario
from modelgen.world.speed_profiles import drive_samples, ramp, stop_and_go

VEHICLES = ("quarter_car", "half_tractor", "full_car", "full_car_7dof")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_every_builtin_vehicle_has_the_robustness_groups(vehicle):
    model = load_model(vehicle)
    for group in ("body_mass", "suspension_stiffness", "suspension_damping",
                  "tyre_stiffness"):
        names = matching(model.parameters, group)
        assert names, f"{vehicle} has no {group}"
        units = {p.unit for p in model.parameters if p.name in names}
        assert units == {{"body_mass": "kg", "suspension_stiffness": "N/m",
                          "suspension_damping": "N*s/m", "tyre_stiffness": "N/m"}[group]}
    # a parameter is in one group at most
    seen = [n for g in GROUPS for n in matching(model.parameters, g)]
    assert len(seen) == len(set(seen))


def test_perturbation_multiplies_exactly_the_selected_values():
    model = load_model("full_car")
    nominal = model.load_parameters("passenger")
    out = perturbed(nominal, model.parameters, {"body_mass": 1.2, "k_*": 0.5})
    for name, value in nominal.values.items():
        factor = 1.2 if name == "m" else 0.5 if name.startswith("k_") else 1.0
        assert out.values[name] == pytest.approx(value * factor, rel=1e-15)
    with pytest.raises(SpecError, match="selects no parameter"):
        perturbed(nominal, model.parameters, {"spring_*": 0.9})
    with pytest.raises(SpecError, match="factor must be a number > 0"):
        perturbed(nominal, model.parameters, {"body_mass": -1.0})


def test_truth_and_estimator_parameters_are_separate():
    factors = {"body_mass": 1.2, "suspension_damping": 0.7}
    sc = scenario("quarter-car", length_m=120.0, perturb=factors)
    meas = sc.simulate()
    model = load_model("quarter_car")
    nominal = model.load_parameters("passenger")
    # the estimators are told the data sheet ...
    assert parameters_of(meas, model).values == nominal.values
    # ... while the file records the vehicle that drove
    truth = perturbed(nominal, model.parameters, factors)
    assert meas.metadata["param_values"] == truth.values
    assert meas.metadata["truth_params"]["perturbation"] == factors
    # and the truth really is that vehicle: the nominal simulation differs
    nominal_run = scenario("quarter-car", length_m=120.0).simulate()
    assert not np.allclose(nominal_run.truth.q, meas.truth.q)
    assert "truth_params" not in nominal_run.metadata


def test_an_estimator_set_that_is_no_file_travels_in_the_metadata():
    model = load_model("quarter_car")
    told = model.load_parameters("passenger").replace(k_s=21000.0)
    meas = scenario("quarter-car", length_m=60.0, params=told).simulate()
    assert parameters_of(meas, model).values == told.values


def _faulty(values, sigma, faults, seed=3):
    t = np.arange(values.size) * 1e-3
    return apply_faults({"z_m": values, "a_mps2": values.copy()},
                        {"z_m": sigma, "a_mps2": sigma}, t, faults, seed)


def test_faults_follow_their_definitions():
    rng = np.random.default_rng(0)
    clean = rng.normal(0.0, 0.01, 20000)
    out, _ = _faulty(clean, 0.002, SensorFaults(quantization={"*_m": 0.0005}))
    assert np.allclose(out["z_m"] / 0.0005, np.round(out["z_m"] / 0.0005), atol=1e-9)
    assert np.array_equal(out["a_mps2"], clean)  # the pattern spares other channels
    out, _ = _faulty(clean, 0.002, SensorFaults(bias=3.0, drift=0.5))
    t = np.arange(clean.size) * 1e-3
    assert np.allclose(out["z_m"] - clean, 0.006 + 0.001 * t, atol=1e-15)
    out, _ = _faulty(clean, 0.002, SensorFaults(saturation=0.015))
    assert np.max(np.abs(out["z_m"])) == 0.015
    out, record = _faulty(clean, 0.002, SensorFaults(dropout_s=0.05, dropout_every_s=2.0))
    runs = record["dropouts"]
    assert 4 <= len(runs) <= 20
    for name, first, count in runs:
        assert count == 50
        assert np.isnan(out[name][first:first + count]).all()
    assert sum(np.isnan(v).sum() for v in out.values()) == 50 * len(runs)
    with pytest.raises(SpecError, match="matches no channel"):
        _faulty(clean, 0.002, SensorFaults(quantization={"laser_*": 0.001}))


def test_speed_profiles_cover_the_length():
    profile = ramp(36.0, 108.0, 500.0)
    time, speed = drive_samples(profile, 500.0, 1000.0)
    x = np.concatenate([[0.0], np.cumsum(0.5e-3 * (speed[1:] + speed[:-1]))])
    assert x[-1] >= 500.0 > x[-2]
    assert speed[0] == pytest.approx(10.0) and speed[-1] == pytest.approx(30.0, rel=1e-3)
    # uniform acceleration: mean speed is the mid value
    assert np.mean(speed) == pytest.approx(20.0, rel=2e-3)
    traffic = stop_and_go(50.0, 5.0)
    assert traffic.at(np.array([0.0]))[0] == pytest.approx(50 / 3.6)
    assert min(traffic.at(np.linspace(0, 80, 8001))) == pytest.approx(5 / 3.6)
    with pytest.raises(SpecError):
        ramp(36.0, 0.0, 100.0)


def test_a_ramp_drive_is_simulated_at_the_profile_speed():
    meas = scenario("quarter-car", length_m=200.0,
                    speed_profile=ramp(36.0, 72.0, 200.0)).simulate()
    assert meas.speed[0] == pytest.approx(10.0)
    assert meas.distance[-1] >= 200.0
    assert meas.metadata["speed_profile"].startswith("ramp")


def test_absolute_error_removes_the_level_per_segment_only():
    x = np.arange(0.0, 400.0, 0.02)
    assert absolute_error_mm(x, np.full_like(x, 0.004)) == pytest.approx(0.0, abs=1e-12)
    # a drift of 1 mm per 100 m: within a segment a ramp of 1 mm, RMS 1/sqrt(12) mm
    assert absolute_error_mm(x, 1e-5 * x) == pytest.approx(1 / np.sqrt(12), rel=1e-3)


def _with_gap(meas, channel, first, count):
    channels = dict(meas.channels)
    channels[channel] = channels[channel].copy()
    channels[channel][first:first + count] = np.nan
    return replace(meas, channels=channels)


@pytest.fixture(scope="module")
def quarter_drive():
    return scenario("quarter-car", length_m=200.0).simulate()


@pytest.mark.parametrize("bridge", ("interpolate", "predict"))
@pytest.mark.parametrize("method,scheme", [("smo1", "implicit"), ("sta", "implicit"),
                                           ("hosm", "explicit")])
def test_a_short_gap_is_bridged_like_the_oracle_bridges_it(quarter_drive, method, scheme,
                                                           bridge):
    meas = _with_gap(quarter_drive, "z_s_m", 3000, 40)
    obs = Observer("quarter_car", method, scheme, params="passenger", bridge=bridge)
    est, ref = obs.run(meas), obs.run_oracle(meas)
    np.testing.assert_allclose(est.u, ref.u, rtol=0, atol=1e-12)
    assert est.metadata["gaps"]["missing_samples"] == 40
    assert not est.valid[3000:3040].any() and est.valid[:3000].all()
    # the drive goes on: 1 s after the gap the estimate equals the gap-free one closely
    clean = obs.run(quarter_drive)
    after = slice(4100, None)
    assert np.max(np.abs(est.u[after] - clean.u[after])) < 1e-6


def test_a_long_gap_restarts_the_observer(quarter_drive):
    meas = _with_gap(quarter_drive, "z_s_m", 2000, 400)  # 0.4 s > 50 ms
    est = Observer("quarter_car", "sta", "implicit", params="passenger").run(meas)
    gaps = est.metadata["gaps"]
    assert gaps["restarts_s"] == [pytest.approx(2.4)]
    assert not est.valid[2400:2900].any() and est.valid[2900:].all()
    assert np.isfinite(est.u).all()


def test_gaps_are_refused_only_when_they_cannot_be_bridged(quarter_drive):
    meas = replace(quarter_drive, channels={**quarter_drive.channels,
                                            "z_s_m": np.full(len(quarter_drive), np.nan)})
    with pytest.raises(DataError, match="NaN at every sample"):
        Observer("quarter_car", "sta", "implicit", params="passenger").run(meas)
    Y = np.zeros((10, 2))
    Y[3, 1] = np.inf
    with pytest.raises(DataError, match="infinite"):
        gap_plan(Y, 1e-3)


@pytest.mark.parametrize("method", ["hosm-model", "sta"])
def test_prediction_zeroes_the_implicit_model_error(method):
    """For the model-based implicit steps y solves y = a + dt^2 f(p, v), p the position the
    step evaluates f at (y for hosm-model, the mid-step y - dt v / 2 for sta): check the
    residual."""
    rng = np.random.default_rng(1)
    n, dt = 3, 1e-3
    M = np.diag(rng.uniform(1, 3, n))
    K = rng.uniform(0, 1e4, (n, n))
    K = K + K.T
    B = rng.uniform(0, 1e2, (n, n))
    x = rng.normal(size=3 * n)
    y = prediction(method, "implicit", x, n, dt, M, B, K)
    x1, x2 = x[:n], x[n:2 * n]
    if method == "sta":
        a, p = x1 + dt * x2, y - 0.5 * dt * x2
    else:
        a, p = x1 + dt * x2 + dt * dt * x[2 * n:], y
    f = -np.linalg.solve(M, B @ x2 + K @ p)
    np.testing.assert_allclose(y, a + dt * dt * f, rtol=1e-13, atol=1e-15)


def test_bench_robustness_runs_the_matrix(capsys):
    from modelgen.cli import main

    code = main(["bench", "robustness", "--scenario", "quarter-car", "--length", "250",
                 "--cells", "nominal,damping-30%,dropouts,quant-0.5mm",
                 "--estimators", "smo1-implicit,akf,akf+model", "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc["results"]) == ["nominal", "damping-30%", "quant-0.5mm", "dropouts"]
    for cell, by_name in doc["results"].items():
        for name, (entry,) in by_name.items():
            assert "failed" not in entry, (cell, name, entry)
            assert entry["rms_mm"] > 0
    nominal = doc["results"]["nominal"]["smo1-implicit"][0]["rms_mm"]
    assert doc["results"]["damping-30%"]["smo1-implicit"][0]["rms_mm"] != nominal
    assert doc["summary"]["nominal"]["best_observer"] == "smo1-implicit"


def test_noise_is_estimated_from_the_data():
    """White noise on a smooth signal with steps (a plate): the third-difference MAD gives
    sigma back; a gap is ignored."""
    from modelgen.estimation.noise import estimated_sigmas

    rng = np.random.default_rng(4)
    t = np.arange(20000) * 1e-3
    smooth = 0.01 * np.sin(2 * np.pi * 1.3 * t) + 0.002 * np.sin(2 * np.pi * 12 * t)
    smooth[8000:9000] += 0.01  # a 10 mm plate
    Y = np.column_stack([smooth + rng.normal(0, s, t.size) for s in (5e-5, 2.5e-4)])
    Y[100:150, 0] = np.nan
    np.testing.assert_allclose(estimated_sigmas(Y), [5e-5, 2.5e-4], rtol=0.03)


def test_the_gains_cover_the_drive_s_own_noise():
    meas = scenario("quarter-car", length_m=150.0, noise=5.0).simulate()
    obs = Observer("quarter_car", "sta", "implicit", params="passenger", noise="measured")
    design = obs.run(meas).metadata["design"]
    stated = meas.metadata["noise_sigma"]
    for coord, sigma in design["noise_sigma"].items():
        assert sigma == pytest.approx(stated[f"{coord}_m"], rel=0.05)
    nominal = Observer("quarter_car", "sta", "implicit", params="passenger", noise="design")
    assert obs.run(meas).metadata["design"]["gains"]["alpha_z_u"] > \
        nominal.run(meas).metadata["design"]["gains"]["alpha_z_u"]


SCENARIO_OF = {"quarter_car": "quarter-car", "half_tractor": "tractor-roll",
               "full_car": "lcpc-plates"}


@pytest.mark.parametrize("vehicle", sorted(SCENARIO_OF))
def test_every_world_option_on_every_builtin_vehicle(vehicle):
    """Model error, faults, gaps and a speed ramp together; every observer family runs
    through them without raising, and the estimate marks the gaps."""
    from modelgen.world.speed_profiles import ramp

    sc = scenario(SCENARIO_OF[vehicle], length_m=150.0, obstacles=(),
                  perturb={"suspension_damping": 0.8, "tyre_stiffness": 1.1},
                  faults=SensorFaults(bias=1.0, drift=0.1, dropout_s=0.03, dropout_every_s=1.0),
                  speed_profile=ramp(36.0, 72.0, 150.0), noise=2.0)
    meas = sc.simulate()
    assert meas.metadata["dropouts"] and meas.metadata["truth_params"]
    assert meas.speed[0] == pytest.approx(10.0) and meas.speed[-1] > 19.0
    lost = np.zeros(len(meas), dtype=bool)
    for _name, first, count in meas.metadata["dropouts"]:
        lost[first:first + count] = True
    for method in ("smo1", "sta", "hosm-model"):
        est = Observer(vehicle, method, "implicit").run(meas)
        assert np.isfinite(est.u).all()
        # a sample is marked where a channel the observer uses was lost (rates are unused)
        assert not est.valid.all() and (~est.valid <= lost).all()


def test_bench_robustness_self_identify_removes_the_damper_s_cost(capsys):
    """With --self-identify each cell's observer is told the suspension identified on its own
    drive: a 30 % weaker damper then costs at most 25 % over nominal (measured +17.5 %,
    0.149 against 0.127 mm on this 600 m quarter-car drive), far less than told the data sheet
    (+534 %): the equation-error fit recovers the damping the truth drove with."""
    from modelgen.cli import main

    def run(*extra):
        assert main(["bench", "robustness", "--scenario", "quarter-car", "--length", "600",
                     "--cells", "nominal,damping-30%", "--estimators", "smo1-implicit",
                     "--json", *extra]) == 0
        doc = json.loads(capsys.readouterr().out)
        return {c: by["smo1-implicit"][0]["rms_mm"] for c, by in doc["results"].items()}, doc

    sheet, _ = run()
    told, doc = run("--self-identify")
    assert doc["self_identify"] is True
    cost_sheet = sheet["damping-30%"] / sheet["nominal"] - 1.0
    cost_told = told["damping-30%"] / told["nominal"] - 1.0
    assert cost_told <= 0.25 and cost_told < 0.1 * cost_sheet, (sheet, told)
