"""Parameter identification (issue 15) against the simulated truth.

The truth's parameters are perturbed (Scenario.perturb) and recorded in the measurement; the
fit starts from the nominal set and must land on the truth, with the truth inside the reported
95 % intervals, and must say what it cannot identify rather than return arbitrary values.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from modelgen.errors import SpecError
from modelgen.identification.identify import identify_drives
from modelgen.identification.parameter_file import parameter_toml
from modelgen.model.vehicle import load_model
from modelgen.world.scenarios import scenario

TRUTH = {"k_s": 0.8, "c_s": 1.25, "k_t": 1.1, "m_u": 0.9}


@pytest.fixture(scope="module")
def drive():
    sc = scenario("quarter-car", sensors="instrumented", length_m=700.0, perturb=TRUTH)
    return sc.simulate()


def test_unknown_road_identifies_the_suspension_and_says_what_it_cannot(drive):
    model = load_model("quarter_car")
    start = model.load_parameters("passenger")
    truth = drive.metadata["param_values"]
    res = identify_drives([drive], model, start, bootstrap=40)
    assert set(res.free) == {"k_s", "c_s"}
    for name in res.free:
        assert res.params.values[name] == pytest.approx(truth[name], rel=0.01), name
        lo, hi = res.ci95[name]
        assert lo <= truth[name] <= hi, (name, lo, truth[name], hi)
    # the wheel row holds the unknown road: its parameters are reported, kept at the start
    assert {"m_u", "k_t", "c_t"} <= set(res.not_identifiable)
    for name in ("m_u", "k_t", "c_t"):
        assert res.params.values[name] == start.values[name]
    assert res.validation > 0.99


def test_a_known_road_identifies_the_wheel_too(drive):
    model = load_model("quarter_car")
    start = model.load_parameters("passenger")
    truth = drive.metadata["param_values"]
    res = identify_drives([drive], model, start, roads=[drive.truth.u], bootstrap=40)
    for name in ("k_s", "c_s", "m_u", "k_t"):
        assert res.params.values[name] == pytest.approx(truth[name], rel=0.02), name


def test_every_parameter_free_is_refused_as_scale_free(drive):
    model = load_model("quarter_car")
    start = model.load_parameters("passenger")
    with pytest.raises(SpecError, match="homogeneous"):
        identify_drives([drive], model, start, free=["m_s", "k_s", "c_s"], bootstrap=0)
    with pytest.raises(SpecError, match="unknown parameter"):
        identify_drives([drive], model, start, free=["k_spring"], bootstrap=0)


def test_the_identified_file_is_a_parameter_set(drive, tmp_path):
    model = load_model("quarter_car")
    start = model.load_parameters("passenger")
    res = identify_drives([drive], model, start, bootstrap=20)
    path = tmp_path / "identified.toml"
    path.write_text(parameter_toml(res, model), encoding="utf-8")
    loaded = model.load_parameters(path)
    assert loaded.values == pytest.approx(res.params.values, rel=1e-15)
    assert "identified from" in loaded.sources["k_s"]


def test_cli_identify_then_estimate_with_it(drive, tmp_path, capsys):
    from modelgen.cli import main
    from modelgen.world.measurement_files import save_measurement

    meas_path = tmp_path / "drive.csv"
    save_measurement(meas_path, drive)
    out = tmp_path / "id.toml"
    assert main(["identify", str(meas_path), "--params", "passenger", "--out", str(out),
                 "--bootstrap", "20", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    truth = drive.metadata["param_values"]
    assert doc["identified"]["k_s"]["value"] == pytest.approx(truth["k_s"], rel=0.01)
    assert "k_t" in doc["not_identifiable"]
    assert main(["estimate", str(meas_path), "--params", str(out), "--out",
                 str(tmp_path / "e.csv")]) == 0
    # an existing output is kept
    assert main(["identify", str(meas_path), "--params", "passenger", "--out", str(out)]) == 1


def test_identification_removes_the_cost_of_the_wrong_vehicle():
    """Identify on one drive of the perturbed vehicle, estimate on another (seed 2)."""
    from modelgen.analysis.bench.accuracy import run_estimator
    from modelgen.analysis.evaluation import accuracy

    model = load_model("quarter_car")
    start = model.load_parameters("passenger")
    factors = {"suspension_damping": 0.7, "suspension_stiffness": 0.8}
    learn = scenario("quarter-car", sensors="instrumented", length_m=700.0,
                     perturb=factors).simulate()
    res = identify_drives([learn], model, start, bootstrap=0)
    test = dataclasses.replace(scenario("quarter-car", seed=2, length_m=700.0),
                               perturb=factors).simulate()
    told = {**test.metadata, "params_file": "", "params": "",
            "estimator_param_values": dict(res.params.values)}
    nominal = accuracy(run_estimator("smo1-implicit", test), test).rms_mm
    after = accuracy(run_estimator("smo1-implicit", dataclasses.replace(test, metadata=told)),
                     test).rms_mm
    assert after < nominal
    assert np.isfinite(after)


@pytest.fixture(scope="module")
def body_accelerometer_drive(tmp_path_factory):
    """quartercar's setting in kind: a body accelerometer alone, 10 m/s, 100 Hz, ISO road."""
    path = tmp_path_factory.mktemp("sensors") / "body.toml"
    path.write_text('[[channel]]\nkind = "acceleration"\nat = "wheel"\n', encoding="utf-8")
    factors = {"k_s": 1.15, "c_s": 0.85, "m_u": 0.8, "k_t": 1.2}
    return scenario("quarter-car", sensors=path, speed_kmh=36.0, rate_hz=100.0,
                    length_m=2000.0, perturb=factors).simulate()


def test_the_spectrum_of_a_body_accelerometer_identifies_the_quarter_car(
        body_accelerometer_drive):
    """The mass ratio and the body frequency (what quartercar's EM misses by +312 % and
    +84 % in its own paper's setting) within a few per cent."""
    from modelgen.identification.spectral import identify_spectrum

    meas = body_accelerometer_drive
    model = load_model("quarter_car")
    start = model.load_parameters("passenger")
    truth = meas.metadata["param_values"]
    fit = identify_spectrum(meas, model, start)
    got = fit.params.values
    assert got["m_s"] / got["m_u"] == pytest.approx(truth["m_s"] / truth["m_u"], rel=0.08)
    assert np.sqrt(got["k_s"] / got["m_s"]) == pytest.approx(
        np.sqrt(truth["k_s"] / truth["m_s"]), rel=0.03)
    assert got["c_s"] == pytest.approx(truth["c_s"], rel=0.03)
    assert got["c_t"] == start.values["c_t"]  # not freed: it barely shapes the spectrum
    assert fit.rms_log_error < 0.15


def test_the_spectral_fit_refuses_several_road_inputs():
    from modelgen.identification.spectral import identify_spectrum

    model = load_model("half_tractor")
    with pytest.raises(SpecError, match="one road input"):
        identify_spectrum(None, model, model.load_parameters())


def test_cli_identify_spectral(body_accelerometer_drive, tmp_path, capsys):
    from modelgen.cli import main
    from modelgen.world.measurement_files import save_measurement

    path = tmp_path / "acc.csv"
    save_measurement(path, body_accelerometer_drive)
    out = tmp_path / "qc.toml"
    assert main(["identify", str(path), "--params", "passenger", "--method", "spectral",
                 "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    truth = body_accelerometer_drive.metadata["param_values"]
    assert doc["identified"]["c_s"]["value"] == pytest.approx(truth["c_s"], rel=0.03)
    assert load_model("quarter_car").load_parameters(out).values["c_s"] == pytest.approx(
        doc["identified"]["c_s"]["value"])


def test_quartercar_s_own_car_from_its_body_accelerometer(capsys):
    """quartercar's setting (its car1, body accelerometer alone, 10 m/s, 100 Hz): the four
    quantities its EM estimates within 3 % (its published EM: mass ratio +312 %, body
    frequency +84 %); the bench prints them."""
    from modelgen.analysis.bench.identification import CAR1, car1_ratios, run_car1
    from modelgen.cli import main

    assert car1_ratios(CAR1)["epsilon"] == pytest.approx(6.67, abs=0.01)
    assert car1_ratios(CAR1)["omega_s"] == pytest.approx(8.17, abs=0.01)
    row = run_car1(2, "C", 2000.0)
    assert row["max_error_pct"] < 3.0, row
    assert main(["bench", "identification", "--body-accelerometer", "--seeds", "1",
                 "--length", "1000", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert max(abs(e) for e in doc["drives"][0]["errors_pct"].values()) < 3.0


def test_a_calibration_gives_the_estimate_of_the_true_vehicle():
    """Weighed (body mass given) and one instrumented drive over a known road: the estimate
    with the identified parameters within 5 % of the estimate told the truth's own values,
    where the data sheet's cost +100 % or more (bench robustness, cell combined+cal)."""
    from modelgen.analysis.bench.accuracy import run_estimator
    from modelgen.analysis.bench.robustness import told_identified
    from modelgen.analysis.evaluation import accuracy

    worn = {"m_s": 1.2, "k_s": 0.8, "c_s": 0.7, "k_t": 1.1}
    meas = dataclasses.replace(scenario("quarter-car", length_m=500.0), perturb=worn).simulate()
    learn = dataclasses.replace(scenario("quarter-car", seed=7, sensors="instrumented",
                                         length_m=700.0), perturb=worn).simulate()
    told = told_identified(meas, learn, "calibration")
    truth = meas.metadata["param_values"]
    for name in ("k_s", "c_s", "k_t", "m_u"):
        assert told.metadata["estimator_param_values"][name] == pytest.approx(truth[name],
                                                                              rel=0.01)
    true_vehicle = dataclasses.replace(meas, metadata={
        **meas.metadata, "params": "", "params_file": "", "estimator_param_values": truth})

    def err(m):
        return accuracy(run_estimator("smo1-implicit", m), meas).rms_mm

    assert err(told) <= 1.05 * err(true_vehicle)
    assert err(meas) > 1.5 * err(true_vehicle)  # the data sheet's cost, for scale


def test_displacement_sensors_get_a_band_their_noise_allows():
    """The `paper` suite measures displacements: differentiated twice, their noise swamps the
    body's q'' above a few Hz and biases the equation-error fit low (errors in variables). The
    automatic band stops below that; the suspension of every corner then comes out as the
    truth's up to the scale (the data sheet's body mass), within 1 %, where the fixed 0.5-20 Hz
    band is off by more than 5 % on some damper."""
    from modelgen.analysis.bench.robustness import COMBINED
    from modelgen.identification.fit import road_free_rows
    from modelgen.identification.motion import noise_limited_band

    meas = scenario("lcpc-plates", length_m=600.0, perturb=dict(COMBINED)).simulate()
    model = load_model("full_car")
    start = model.load_parameters("passenger")
    truth = meas.metadata["param_values"]
    scale = start.values["m"] / truth["m"]  # the fit's scale: the body mass it is given
    band = noise_limited_band([meas], start, road_free_rows(model))
    assert band[0] == 0.5 and band[1] < 10.0, band
    springs = [f"{kind}_{i}" for kind in ("k", "B") for i in range(1, 5)]

    def worst(res):
        return max(abs(res.params.values[n] / (scale * truth[n]) - 1.0) for n in springs)

    auto = identify_drives([meas], model, start, bootstrap=0)
    fixed = identify_drives([meas], model, start, band=(0.5, 20.0), bootstrap=0)
    assert set(springs) <= set(auto.free)
    assert worst(auto) < 0.01, worst(auto)
    assert worst(fixed) > 0.05, worst(fixed)


def test_accelerometers_keep_the_widest_band(drive):
    """Integrated accelerometers (the `instrumented` suite) carry little noise into q'': the
    automatic band is the widest, 0.5-20 Hz."""
    from modelgen.identification.fit import road_free_rows
    from modelgen.identification.motion import UPPER_EDGES_HZ, noise_limited_band

    model = load_model("quarter_car")
    band = noise_limited_band([drive], model.load_parameters("passenger"),
                              road_free_rows(model))
    assert band == (0.5, UPPER_EDGES_HZ[0])


def test_cli_estimate_self_identify_recovers_a_worn_vehicle(tmp_path, capsys):
    """A vehicle far from its data sheet (the combined mismatch: body +20 %, springs -20 %,
    dampers -30 %, tyres +10 %), `paper` sensors: `estimate --self-identify` identifies the
    vehicle on the drive itself (the full car: both axles roll one road, the track fit) and
    estimates with it. The road error (against the simulated truth) falls to under a third
    (measured on 700 m, smo1-implicit: 0.306 -> 0.067 mm; sta-implicit, the default, 0.29 ->
    0.09), and the header records the identified values, the truth's within 5 % (measured: a
    common +3 % scale, the unsprung masses' small share of the wheel rows)."""
    from modelgen.analysis.bench.robustness import COMBINED
    from modelgen.analysis.evaluation import accuracy
    from modelgen.cli import main
    from modelgen.estimation.estimate_files import load_estimate
    from modelgen.io.csv import read_measurement_csv
    from modelgen.io.metadata import decode_metadata
    from modelgen.world.measurement_files import load_measurement, true_road

    meas_path = tmp_path / "worn.csv"
    perturb = ",".join(f"{k}={v}" for k, v in COMBINED.items())
    assert main(["simulate", "--scenario", "lcpc-plates", "--length", "800", "--perturb",
                 perturb, "--out", str(meas_path)]) == 0
    errors = {}
    for flag in ([], ["--self-identify"]):
        out = tmp_path / f"est{len(flag)}.csv"
        assert main(["estimate", str(meas_path), *flag, "--out", str(out)]) == 0
        est, _ = load_estimate(out)
        truth_u = true_road(meas_path, load_model("full_car").inputs)
        errors[bool(flag)] = accuracy(est, load_measurement(meas_path), truth_u=truth_u).rms_mm
    assert errors[True] < 0.33 * errors[False], errors
    meta = decode_metadata(read_measurement_csv(tmp_path / "est1.csv").metadata)
    record = meta["self_identified"]
    truth = load_measurement(meas_path).metadata["param_values"]
    for name in ("m", "k_1", "B_1", "k_4", "B_4", "k_r1", "k_f2"):
        assert record["values"][name] == pytest.approx(truth[name], rel=0.05), name
    assert record["validation"] > 0.95 and "track consistency" in record["method"]
