"""Accuracy regression floors on the benchmark scenarios, and ``modelgen bench accuracy``.

The goals (docs/accuracy.md) are benchmark figures; these tests assert floors a broken
observer, gain design, preprocessing or metric cannot pass, each with the figure measured
when it was set (seed 1). Simulations are shared per process
(``modelgen.analysis.bench.accuracy.simulate`` caches them): lcpc-plates takes 2-9 s, the others
about a second.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy import signal

from modelgen.analysis.bench.accuracy import (
    BASELINE_NAMES,
    OBSERVER_NAMES,
    as_json,
    best_observer,
    run_accuracy,
    run_estimator,
    simulate,
)
from modelgen.analysis.evaluation import Accuracy, accuracy
from modelgen.cli import main
from modelgen.estimation.preprocess import measured_coordinates, measurement_sigmas
from modelgen.model.vehicle import VehicleModel


@pytest.fixture(scope="module")
def lcpc():
    meas = simulate("lcpc-plates", 1, "paper")
    return meas, run_accuracy(meas)


def test_lcpc_reports_every_estimator(lcpc):
    meas, res = lcpc
    assert list(res) == list(OBSERVER_NAMES) + ["akf", "akf-rts"]  # no laser: no inertial
    doc = json.loads(json.dumps(as_json("lcpc-plates", 1, "paper", "auto", res)))
    assert {"scenario", "seed", "sensors", "estimators"} <= set(doc)
    assert (doc["scenario"], doc["seed"], doc["sensors"]) == ("lcpc-plates", 1, "paper")
    assert doc["best_observer"] == best_observer(res)
    assert list(doc["estimators"]) == list(res)
    for name, entry in doc["estimators"].items():
        assert {"rms_mm", "corr", "band_db", "plates_err_mm", "per_wheel"} <= set(entry), name
        assert entry["rms_mm"] == res[name].rms_mm and entry["corr"] == res[name].corr, name
        assert set(entry["band_db"]) == {"PO", "MO", "GO"}
        assert set(entry["per_wheel"]) == {"rear_left", "rear_right", "front_left",
                                           "front_right"}
        # One crossing per wheel: the left plate under both left wheels, the right one under
        # both right wheels.
        assert len(entry["plates_err_mm"]) == 4
        assert all(np.isfinite(v) for v in entry["plates_err_mm"])


def test_lcpc_best_observer_floors(lcpc):
    _, res = lcpc
    name = best_observer(res)
    best = res[name]
    # Measured: smo1-implicit, 0.070 mm, corr 0.9997, PO -0.00 dB, MO -0.03 dB, plates <= 0.28
    # mm read at the 250 mm moving average (the goal: 0.5), <= 0.62 mm unsmoothed (its
    # half-metre median reads the wavelengths under 0.5 m that no other metric scores).
    assert best.rms_mm <= 0.2
    assert best.corr >= 0.995
    assert abs(best.band_db["PO"]) <= 1.0 and abs(best.band_db["MO"]) <= 1.0
    assert max(best.plates_err_mm) <= 0.5
    assert max(best.plates_raw_err_mm) <= 1.0
    assert len(best.plates_raw_err_mm) == len(best.plates_err_mm) == 4


def test_lcpc_implicit_beats_explicit(lcpc):
    _, res = lcpc
    # Measured (implicit / explicit, mm): smo1 0.30 / 4.5, sta 0.36 / 3.7 (chattering),
    # hosm 0.62 / 0.69, hosm-model 0.49 / 0.53 (explicit Euler's accuracy loss).
    for method, factor in (("smo1", 0.5), ("sta", 0.5), ("hosm", 1.0), ("hosm-model", 1.0)):
        assert res[f"{method}-implicit"].rms_mm <= factor * res[f"{method}-explicit"].rms_mm


def test_lcpc_best_observer_is_at_or_below_the_kalman_filter(lcpc):
    _, res = lcpc
    # Measured: best observer 0.30 mm, akf 0.40 mm, akf-rts (offline) 0.064 mm.
    assert res[best_observer(res)].rms_mm <= res["akf"].rms_mm
    assert res["akf-rts"].rms_mm < res["akf"].rms_mm
    assert max(res["akf"].plates_err_mm) <= 2.0


def test_lcpc_paper_gains_are_far_too_small_in_si_units(lcpc):
    meas, _ = lcpc
    est = run_estimator("smo1-implicit", meas, gains="paper")
    res = accuracy(est, meas)
    nothing = accuracy(dataclasses.replace(est, u=1e-9 * est.u), meas)  # ~ a flat road
    # f+ = 2 m/s^2 against an unknown input of ~80 m/s^2: the estimate does not follow the
    # road, its error is about the road's own band-passed RMS (the error of estimating a flat
    # road; measured 2.60 against 2.70 mm, corr 0.59).
    assert res.rms_mm > 0.9 * nothing.rms_mm, (res.rms_mm, nothing.rms_mm)
    assert res.corr < 0.8


@pytest.mark.parametrize("name", ["quarter-car", "tractor-roll"])
def test_best_observer_correlates_on_class_c(name):
    meas = simulate(name, 1, "paper")
    res = run_accuracy(meas, estimators=[n for n in OBSERVER_NAMES if n.endswith("implicit")])
    best = res[best_observer(res)]
    # Measured: quarter-car smo1-implicit 0.71 mm, corr 0.998; tractor-roll smo1-implicit
    # 0.87 mm, corr 0.997.
    assert best.corr >= 0.95
    assert best.rms_mm <= 3.0


def _band_error(meas, Y, truth, speed):
    sos = signal.butter(4, [speed / 50, speed / 0.5], btype="bandpass", fs=1 / meas.dt,
                        output="sos")
    err = signal.sosfiltfilt(sos, Y - truth, axis=0)
    core = slice(int(100 / speed / meas.dt), -int(100 / speed / meas.dt))
    return np.sqrt(np.mean(err[core] ** 2, axis=0))


@pytest.mark.parametrize("name", ["quarter-car", "tractor-roll", "lcpc-plates"])
def test_instrumented_preprocessing_against_the_truth(name):
    """y from body accelerometers and deflection sensors vs the true coordinates.

    Noise floor in the 0.5-50 m band: deflection 0.05 mm, plus the accelerometer's 0.02 m/s^2
    integrated twice, about 0.05 mm above the 50 m wave; measured 0.02-0.07 mm (m or mrad).
    """
    meas = simulate(name, 1, "instrumented")
    model = VehicleModel(meas.vehicle)
    params = model.load_parameters(meas.metadata["params"])
    Y = measured_coordinates(meas, model, params)
    speed = float(meas.speed.mean())
    band = _band_error(meas, Y, meas.truth.q, speed)
    sensed = [i for i, c in enumerate(model.coordinates) if c != "psi"]
    assert np.all(band[sensed] < 2e-4), dict(zip(model.coordinates, band, strict=True))
    if "psi" in model.coordinates:
        assert np.all(Y[:, model.coordinates.index("psi")] == 0.0)
    sig = measurement_sigmas(meas, model, params)
    # The white-noise-equivalent sigmas the Kalman baseline uses describe the in-band error
    # within a factor 3.
    ratio = band[sensed] / sig[sensed]
    assert np.all((ratio > 1 / 3) & (ratio < 3)), ratio


def test_instrumented_suite_runs_every_estimator():
    meas = simulate("quarter-car", 1, "instrumented")
    res = run_accuracy(meas, estimators=["smo1-implicit", "hosm-model-implicit",
                                         *BASELINE_NAMES])
    assert all(isinstance(r, Accuracy) for r in res.values())
    # Measured: smo1-implicit 0.74 mm (corr 0.998), inertial 0.063 mm, akf 1.1 mm.
    assert res["smo1-implicit"].corr >= 0.95 and res["smo1-implicit"].rms_mm <= 3.0
    assert res["inertial"].rms_mm <= 0.3


def test_cli_json_and_table(capsys):
    code = main(["bench", "accuracy", "--scenario", "quarter-car", "--json",
                 "--estimators", "smo1-implicit,akf"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenario"] == "quarter-car" and doc["seed"] == 1 and doc["sensors"] == "paper"
    assert list(doc["estimators"]) == ["smo1-implicit", "akf"]
    assert doc["estimators"]["smo1-implicit"]["per_wheel"]["wheel"]["corr"] > 0.95
    code = main(["bench", "accuracy", "--scenario", "quarter-car", "--estimators",
                 "sta-implicit"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    # The run the table reports: the same (cached) drive, the same deterministic observer.
    expected = run_accuracy(simulate("quarter-car", 1, "paper"),
                            estimators=["sta-implicit"])["sta-implicit"]
    assert out[0] == ("# accuracy: quarter-car, seed 1, paper sensors, auto gains; "
                      "band-passed 0.5-50 m, first 100 m skipped")
    assert out[1].split() == ["estimator", "rms_mm", "corr", "PO_dB", "MO_dB", "GO_dB",
                              "plates_err_mm"]
    # title, header, one estimator, the sensor gap's title and row, best observer
    assert len(out) == 6
    gap = expected.metadata["sensor_gap"]
    assert out[4].split() == ["sta-implicit", f"{100 * gap.score:.2f}", "%"]
    name, rms, corr, po, mo, go, plates = out[2].split()
    assert name == "sta-implicit" and plates == "-"  # no plates on the quarter-car drive
    assert float(rms) == pytest.approx(expected.rms_mm, abs=5e-4)
    assert float(corr) == pytest.approx(expected.corr, abs=5e-5)
    for band, shown in zip(("PO", "MO", "GO"), (po, mo, go), strict=True):
        assert float(shown) == pytest.approx(expected.band_db[band], abs=5e-3), band
    assert float(rms) <= 3.0 and float(corr) >= 0.95
    assert out[5] == f"# best observer: sta-implicit ({expected.rms_mm:.3f} mm)"


def test_cli_rejects_an_estimator_the_sensors_do_not_allow(capsys):
    code = main(["bench", "accuracy", "--scenario", "quarter-car", "--estimators", "inertial"])
    assert code == 1
    # No laser on the paper suite: the inertial profiler is refused, the others are listed.
    valid = ", ".join([*OBSERVER_NAMES, "akf", "akf-rts"])
    assert capsys.readouterr().err.strip() == (
        f"modelgen bench: error: estimator(s) ['inertial'] not available on the paper suite; "
        f"valid: {valid}")
