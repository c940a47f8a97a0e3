"""The road from accelerometers alone, within the band the sensor check allows.

References: the simulated truth (band-passed RMS error and correlation, as
``modelgen bench accuracy`` scores them) and RIVA's events road with the acceleration of the
IRI golden car its authors simulated over it (``../shared/data/riva/pid_control.mat``, 36 km/h).
An accelerometer cannot see a constant or a ramp of the road (the check's double zero at
s = 0): on a record as short as RIVA's (50 m) those two components are taken out of the error
before it is scored against a simulation with modelgen's accelerometer noise; against RIVA's
own (noise-free) acceleration the raw error is scored.
"""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.analysis.bench.accuracy import available_estimators, run_accuracy
from modelgen.estimation.baselines import run_baseline
from modelgen.estimation.observer import Observer
from modelgen.model.vehicle import load_model
from modelgen.world.measurement import Measurement
from modelgen.world.obstacles import SampledProfile
from modelgen.world.roads import Road
from modelgen.world.scenarios import Scenario, scenario, simulate_drive
from modelgen.world.sensors import sensor_suite

BODY_ACC = '[[channel]]\nkind = "acceleration"\nat = "wheel"\n'


@pytest.fixture(scope="module")
def body_acc_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sensors") / "body.toml"
    path.write_text(BODY_ACC, encoding="utf-8")
    return path


def test_quarter_car_iso_c_36_kmh(body_acc_file):
    meas = scenario("quarter-car", sensors=body_acc_file, speed_kmh=36.0,
                    length_m=400.0).simulate()
    assert list(meas.channels) == ["acc_body_wheel_mps2"]
    results = run_accuracy(meas, estimators=["sta-implicit", "hosm-model-implicit", "akf",
                                             "akf-rts"])
    for name in ("sta-implicit", "akf-rts"):
        assert results[name].rms_mm <= 1.0 and results[name].corr >= 0.98, (name,
                                                                              results[name])


@pytest.fixture(scope="module")
def plates_accelerometers(tmp_path_factory):
    """lcpc-plates with the instrumented suite's accelerometers only (body above each tyre and
    hub): no deflection sensor, no laser."""
    model = load_model("full_car")
    chans = [c for c in sensor_suite(model, "instrumented") if c.kind == "acceleration"]
    path = tmp_path_factory.mktemp("sensors") / "acc.toml"
    lines = []
    for c in chans:
        where = f'of = "{c.of}"' if c.of else f'at = "{c.at}"'
        lines.append(f'[[channel]]\nname = "{c.name}"\nkind = "acceleration"\n{where}\n')
    path.write_text("".join(lines), encoding="utf-8")
    return scenario("lcpc-plates", sensors=path).simulate()


def test_full_car_accelerometers_only(plates_accelerometers):
    meas = plates_accelerometers
    assert all(n.startswith("acc_") for n in meas.channels) and len(meas.channels) == 8
    names = available_estimators(meas)
    assert "akf" in names and "sta-implicit" in names and "inertial" not in names
    results = run_accuracy(meas, estimators=["sta-implicit", "hosm-model-implicit", "akf"])
    assert results["akf"].corr >= 0.95, results["akf"]
    assert max(results[n].corr for n in ("sta-implicit", "hosm-model-implicit")) >= 0.95


@pytest.fixture(scope="module")
def riva(shared_file):
    from scipy.io import loadmat

    data = loadmat(shared_file("riva/pid_control.mat"))
    t, x, u, acc, severity = (np.asarray(data[k], float)[:, 0] for k in (
        "time", "distance", "inpfilt", "acceleration", "severity"))
    return t - t[0], x - x[0], u, acc, severity != 0


def events_rms(estimate, road, events, detrend):
    err = estimate - road
    if detrend:
        t = np.arange(err.size)
        err = err - np.polyval(np.polyfit(t, err, 1), t)
    return float(np.sqrt(np.mean(err[events] ** 2)))


def test_riva_events_from_the_file_s_acceleration(riva):
    t, x, u, acc, events = riva
    speed = (x[-1] - x[0]) / (t[-1] - t[0])
    assert speed == pytest.approx(10.0)
    meas = Measurement("quarter_car", "file", t, x, np.full(t.size, speed),
                       {"acc_body_wheel_mps2": acc}, None,
                       {"params": "golden", "noise_sigma": {"acc_body_wheel_mps2": 0.02}})
    est = run_baseline("akf-rts", meas)
    assert est.metadata["sensors"]["verdict"] == "band-limited"
    assert events_rms(est.u[:, 0], u, events, detrend=False) <= 0.6e-3


def test_riva_events_from_a_simulated_accelerometer(riva, body_acc_file):
    t, x, u, acc, events = riva
    sc = Scenario("riva", "quarter_car", "golden", 36.0, 1.0 / (t[1] - t[0]), float(x[-1]),
                  "C", sensors=body_acc_file)
    meas = simulate_drive(sc, road=Road(SampledProfile(x, u, outside="hold")))
    # the forward simulation reproduces RIVA's own golden-car acceleration (plus the noise)
    assert np.std(meas.channels["acc_body_wheel_mps2"] - acc) < 0.05 * np.std(acc)
    est = run_baseline("akf-rts", meas)
    assert events_rms(est.u[:, 0], u, events, detrend=True) <= 0.6e-3
    obs = Observer("quarter_car", "sta", "implicit", params="golden").run(meas)
    assert obs.metadata["sensors"]["zero_dynamics"] == ["z_u"]
