"""The RIVA events road (``../shared/data/riva/pid_control.mat``, asmusskar/RIVA, Apache-2.0):
50 m with events down to -99 mm, the IRI golden quarter car at 10 m/s (issue 13).

The file holds the filtered profile and the golden car's body acceleration over it from
RIVA's own simulation: our truth simulator reproduces that acceleration (an independent
check of the model and the data), then the estimators recover the road from the simulated
sensors. Figures (band-passed RMS mm beyond the first 5 m, seeds 1-3): paper suite
smo1-implicit 0.213 / 0.210 / 0.210, sta-implicit 0.351 / 0.367 / 0.351, hosm-model-implicit
1.9, akf 2.03, akf-rts 0.02-0.03 (before the metric's record ends turned about a line
instead of the last sample, modelgen.analysis.evaluation, smo1-implicit read 0.728 / 0.399 /
0.651: a 49 m record is short enough for its last, noisy sample to dominate); the issue's
goal is 0.7 mm; unfiltered over the event samples smo1-implicit is at 1.06-1.12 mm and
akf-rts at 0.62-0.65 (test below); the instrumented suite's accelerometers need longer
than 50 m for the integrators' high-pass to settle (about 3.3 mm for the observers and the
smoother; the inertial profiler, which high-passes its own profile, 0.06-0.42 mm).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _shared import data_file

from modelgen.analysis.bench.accuracy import run_estimator
from modelgen.analysis.evaluation import accuracy
from modelgen.world.obstacles import SampledProfile
from modelgen.world.scenarios import scenario, simulate_drive


@pytest.fixture(scope="module")
def riva():
    from scipy.io import loadmat

    data = loadmat(data_file("riva/pid_control.mat"))
    return {k: np.asarray(data[k], dtype=float).ravel()
            for k in ("distance", "inpfilt", "acceleration", "time", "severity")}


def drive(riva, sensors: str):
    road = SampledProfile(riva["distance"], riva["inpfilt"], outside="hold")
    sc = replace(scenario("quarter-car", sensors=sensors), params="golden", speed_kmh=36.0,
                 length_m=49.0)
    return simulate_drive(sc, road=road)


def test_our_golden_car_reproduces_riva_s_body_acceleration(riva):
    meas = drive(riva, "paper")
    body = meas.truth.qdd[:, 1]  # z_s''
    theirs = np.interp(meas.time, riva["time"], riva["acceleration"])
    rel = np.sqrt(np.mean((body - theirs) ** 2)) / np.sqrt(np.mean(theirs ** 2))
    assert rel < 0.01, rel


def test_the_events_are_recovered_from_the_paper_suite(riva):
    meas = drive(riva, "paper")
    assert meas.truth.u.min() < -0.09  # the deepest event is in the drive
    best = min(accuracy(run_estimator(name, meas), meas, skip_m=5.0).rms_mm
               for name in ("smo1-implicit", "sta-implicit"))
    kalman = accuracy(run_estimator("akf", meas), meas, skip_m=5.0).rms_mm
    assert best < 0.7 and best < 0.5 * kalman, (best, kalman)


def test_the_events_raw_error_is_the_observer_s_short_wave_noise(riva):
    """Unfiltered, over the file's event samples (severity != 0, 362 of 5001): smo1-implicit
    1.06-1.12 mm on seeds 1-3, the offline smoother akf-rts 0.62-0.65, akf 6.1. What the
    band-passed figure leaves out is the observer's error at wavelengths under 0.35 m (the
    sensor noise twice differentiated through the wheel, beyond tau_eq's roll-off): the
    issue's 0.7 mm over the events is met band-passed, not raw."""
    meas = drive(riva, "paper")
    x = riva["distance"] - riva["distance"][0]
    events = (riva["severity"] != 0) & (x <= meas.distance[-1])

    def raw(name):
        est = np.interp(x, meas.distance, run_estimator(name, meas).u[:, 0])
        return float(np.sqrt(np.mean((est - riva["inpfilt"])[events] ** 2)) * 1e3)

    smo1, smoother = raw("smo1-implicit"), raw("akf-rts")
    assert smo1 < 1.3 and smoother < smo1, (smo1, smoother)


def test_the_instrumented_suite_is_estimated_without_failing(riva):
    meas = drive(riva, "instrumented")
    err = accuracy(run_estimator("smo1-implicit", meas), meas, skip_m=5.0).rms_mm
    assert np.isfinite(err) and err < 5.0, err
