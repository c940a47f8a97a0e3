"""The accuracy metrics (modelgen.analysis.evaluation) against hand-built profiles with known
answers.

Independent references: errors made of sinusoids whose band-passed RMS follows from the
Butterworth magnitude response (scipy.signal.sosfreqz), energy ratios of scaled profiles
(exactly 20 log10(scale) dB), and plates of known height on sloped ground (the median
statistic is exact there). A fake measurement (time, speed, truth) drives the metric, so no
simulation is needed.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

from modelgen.analysis.evaluation import (
    PLATE_SMOOTH_M,
    Accuracy,
    accuracy,
    plate_height,
    summarize,
)
from modelgen.errors import DataError, SpecError
from modelgen.world.obstacles import Plate

V, DT, LENGTH = 20.0, 1e-3, 400.0
WHEEL = [("wheel", "left", 0.0)]


def drive(u: np.ndarray, v: float = V) -> SimpleNamespace:
    """A fake measurement: constant speed, the truth road u (N, n_u)."""
    n = u.shape[0]
    t = np.arange(n) * DT
    return SimpleNamespace(vehicle="quarter_car", time=t, speed=np.full(n, v), distance=v * t,
                           truth=SimpleNamespace(u=u), metadata={})


@pytest.fixture(scope="module")
def road():
    """(x, u): three sinusoids of 20, 3.1 and 1.2 m along a 400 m path."""
    x = V * np.arange(int(LENGTH / V / DT) + 1) * DT
    u = (3e-3 * np.sin(2 * np.pi * x / 20 + 0.3) + 1e-3 * np.sin(2 * np.pi * x / 3.1)
         + 5e-4 * np.sin(2 * np.pi * x / 1.2 + 1.0))
    return x, u


def envelope(x: np.ndarray) -> np.ndarray:
    """sin^2 window over 150-350 m: an error that vanishes smoothly before the record ends."""
    return np.where((x > 150) & (x < 350), np.sin(np.pi * (x - 150) / 200) ** 2, 0.0)


def test_perfect_estimate_scores_zero_error(road):
    x, u = road
    res = accuracy(u[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    assert res.rms_mm == pytest.approx(0.0, abs=1e-12)
    assert res.corr == pytest.approx(1.0, abs=1e-12)
    for value in res.band_db.values():
        assert value == pytest.approx(0.0, abs=1e-9)
    assert res.plates_err_mm == [] and list(res.per_wheel) == ["wheel"]


@pytest.mark.parametrize("wavelength", [1.0, 5.0, 20.0])
def test_in_band_error_rms_follows_the_filter_response(road, wavelength):
    x, u = road
    err = 1e-3 * np.sin(2 * np.pi * x / wavelength + 0.7) * envelope(x)
    res = accuracy((u + err)[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    # Forward-backward Butterworth: gain |H|^2 at the error's spatial frequency.
    sos = signal.butter(4, [1 / 50, 1 / 0.5], btype="bandpass", fs=1 / (V * DT), output="sos")
    _, h = signal.sosfreqz(sos, worN=[1 / wavelength], fs=1 / (V * DT))
    expected = np.sqrt(np.mean(err[x >= 100] ** 2)) * abs(h[0]) ** 2 * 1e3
    # 1e-3: the envelope spreads the line over +-1/200 cycles/m, where the gain varies < 0.1 %.
    assert res.rms_mm == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("wavelength", [0.2, 200.0])
def test_out_of_band_error_is_removed(road, wavelength):
    x, u = road
    err = 1e-3 * np.sin(2 * np.pi * x / wavelength + 0.7) * envelope(x)
    res = accuracy((u + err)[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    raw = np.sqrt(np.mean(err[x >= 100] ** 2)) * 1e3
    # Gain |H|^2 is 4.9e-4 at 0.2 m and 2.4e-5 at 200 m; allow 1 % of the raw RMS (the
    # envelope's sidebands leak a little closer to the corners).
    assert res.rms_mm < 0.01 * raw

def noise_bandwidth_rms(sigma: float) -> float:
    """RMS (mm) of white noise of std sigma (m) through the metric's forward-backward
    Butterworth: sigma sqrt(2 dx int |H|^4 df) over 0..Nyquist (Parseval)."""
    dx = V * DT
    sos = signal.butter(4, [1 / 50, 1 / 0.5], btype="bandpass", fs=1 / dx, output="sos")
    f, h = signal.sosfreqz(sos, worN=2**16, fs=1 / dx)
    return sigma * np.sqrt(2 * dx * np.trapezoid(np.abs(h) ** 4, f)) * 1e3


@pytest.mark.parametrize("last", [0.0, 4.0])
def test_white_noise_error_scores_its_in_band_share_whatever_its_last_sample(road, last):
    """A noisy estimate's error ends on one noisy sample. Its band-passed RMS is the noise's
    in-band share (Parseval on the filter's response), whether that last sample is ordinary
    or four sigmas out: the record's extension must not turn it into a step that the 50 m
    high-pass smears back over the last tens of metres (the reflection about the last sample
    did: x2.1 at four sigmas on this 400 m path)."""
    x, u = road
    sigma = 1e-3
    rms = []
    for seed in range(4):
        err = sigma * np.random.default_rng(seed).standard_normal(x.size)
        err[-1] = last * sigma
        rms.append(accuracy((u + err)[:, None], drive(u[:, None]), wheels=WHEEL,
                            plates=[]).rms_mm)
    # 300 m evaluated: the in-band share's own scatter is ~3 % per seed (about 600
    # independent 0.5 m cells); the mean of four is within 5 %.
    assert np.mean(rms) == pytest.approx(noise_bandwidth_rms(sigma), rel=0.05)


def test_an_in_band_error_that_runs_to_the_end_is_measured(road):
    """Turning the extension about a line over the last 5 m instead of the last sample keeps
    an in-band error that lasts to the record's end (its RMS follows the filter response
    within the few per cent the end's reflection adds)."""
    x, u = road
    err = 1e-3 * np.sin(2 * np.pi * x / 5.0 + 0.7)
    res = accuracy((u + err)[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    sos = signal.butter(4, [1 / 50, 1 / 0.5], btype="bandpass", fs=1 / (V * DT), output="sos")
    _, h = signal.sosfreqz(sos, worN=[1 / 5.0], fs=1 / (V * DT))
    assert res.rms_mm == pytest.approx(1e-3 / np.sqrt(2) * abs(h[0]) ** 2 * 1e3, rel=0.05)



def test_first_100_m_are_skipped(road):
    x, u = road
    err = np.where(x < 60.0, 0.05 * np.sin(2 * np.pi * x / 3.0), 0.0)
    res = accuracy((u + err)[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    # Only the tail of the band-pass's response to it reaches beyond 100 m: the long-wave
    # corner (1/50 cycles/m) decays by e every ~21 m, leaving 1.2e-2 mm here (measured) of a
    # 50 mm error; 1e-3 of it is the bound.
    assert res.rms_mm < 0.05


def test_band_db_of_a_scaled_estimate_is_exact(road):
    x, u = road
    res = accuracy(2.0 * u[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    for value in res.band_db.values():
        assert value == pytest.approx(20 * np.log10(2.0), abs=1e-9)
    # The error (here the truth itself) is faded in over the run-in before 100 m; what the
    # fade's slow start leaks past 100 m through the band-pass is 4e-8 of the correlation.
    assert res.corr == pytest.approx(1.0, abs=1e-6)
    inverted = accuracy(-u[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    assert inverted.corr == pytest.approx(-1.0, abs=1e-6)


def test_custom_wavebands_and_band(road):
    x, u = road
    res = accuracy(u[:, None], drive(u[:, None]), wheels=WHEEL, plates=[],
                   wavebands=[("short", 1.0, 4.0)], band=(1.0, 30.0))
    assert list(res.band_db) == ["short"]


def test_plate_height_on_sloped_ground_is_exact():
    x = np.arange(0.0, 20.0, 0.01)
    h = 0.01
    p = Plate(h, 1.0, 10.0, "left")
    z = 0.002 + 1e-3 * (x - 10.5) + p.profile(x)[0]  # a slope symmetric about the centre
    assert plate_height(x, z, 10.0, 1.0, ramp=p.ramp) == pytest.approx(h, abs=1e-12)
    assert plate_height(x, z, 10.0, 1.0, ramp=p.ramp, smooth=0.0) == pytest.approx(h, abs=1e-12)
    # Counting the edge ramps as ground biases the reference median upwards.
    assert plate_height(x, z, 10.0, 1.0, smooth=0.0) < h - 1e-4
    with pytest.raises(DataError, match="does not cover the plate"):
        plate_height(x, z, 19.5, 1.0)


def test_plate_statistic_reads_the_profile_at_the_moving_average_scale():
    """A zero-mean ripple on the plate whose period is the moving average's base (an error at
    wavelength 0.25 m, 80 Hz at 20 m/s) averages out of the smoothed profile exactly (a sum over
    whole periods) but moves the raw median: 17 of its 25 samples sit at -8/17 of its peak. A
    4 m wave reaches both (the moving average passes it with gain 0.97)."""
    dx = 0.01
    x = np.arange(0.0, 20.0, dx)
    p = Plate(0.01, 1.0, 10.0, "left")
    z = p.profile(x)[0]
    n = 2 * round(PLATE_SMOOTH_M / (2 * dx)) + 1  # the filter's odd sample count
    assert n == 25
    k = np.arange(x.size)
    ripple = np.where(k % n < 8, 1e-3, -8e-3 / 17) * ((x >= 10.0) & (x <= 11.0))
    assert plate_height(x, z + ripple, 10.0, 1.0, ramp=p.ramp) == pytest.approx(0.01, abs=1e-12)
    raw = plate_height(x, z + ripple, 10.0, 1.0, ramp=p.ramp, smooth=0.0)
    assert raw == pytest.approx(0.01 - 8e-3 / 17, abs=1e-12)
    wave = 2e-3 * np.cos(2 * np.pi * (x - 10.5) / 4.0)  # crest on the plate
    gain = np.sin(n * np.pi * dx / 4.0) / (n * np.sin(np.pi * dx / 4.0))  # the discrete average's
    smoothed = plate_height(x, z + wave, 10.0, 1.0, ramp=p.ramp)
    # the raw statistic of the attenuated wave over the same windows (moved out by half the base)
    same = plate_height(x, z + gain * wave, 10.0, 1.0, ramp=p.ramp + PLATE_SMOOTH_M, smooth=0.0)
    assert smoothed == pytest.approx(same, abs=1e-12) and smoothed - 0.01 > 1e-3


def test_plates_are_found_under_the_rear_wheel_by_its_offset():
    """Front (offset 0) and rear (offset 2.7 m) wheels on the left track, one plate at 200 m.

    The truth carries the plate where each wheel's path crosses it; the estimate has it 20 %
    too low: both errors are 0.2 h. Without the offset the rear wheel's windows would see no
    plate at all (error h).
    """
    n = int(300.0 / V / DT) + 1
    s = V * np.arange(n) * DT
    h = 0.008
    plate = Plate(h, 1.0, 200.0, "left")
    offsets = (0.0, 2.7)
    true = np.column_stack([plate.profile(s - o)[0] for o in offsets])
    est = 0.8 * true
    wheels = [("front", "left", 0.0), ("rear", "left", 2.7)]
    res = accuracy(est, drive(true), wheels=wheels, plates=[plate,
                                                           Plate(h, 1.0, 250.0, "right")])
    assert res.plates_err_mm == pytest.approx([0.2 * h * 1e3] * 2, abs=1e-9)
    assert res.per_wheel["rear"].plates_err_mm == pytest.approx([0.2 * h * 1e3], abs=1e-9)


def test_invalid_inputs_raise(road):
    x, u = road
    meas = drive(u[:, None])
    with pytest.raises(DataError, match="shape"):
        accuracy(np.zeros((10, 1)), meas, wheels=WHEEL)
    with pytest.raises(DataError, match="no truth"):
        accuracy(u[:, None], SimpleNamespace(**{**vars(meas), "truth": None}), wheels=WHEEL)
    with pytest.raises(DataError, match="wheels"):
        accuracy(u[:, None], meas, wheels=WHEEL * 2, plates=[])
    with pytest.raises(SpecError, match="band"):
        accuracy(u[:, None], meas, wheels=WHEEL, plates=[], band=(50.0, 0.5))
    with pytest.raises(DataError, match="NaN"):
        accuracy(np.full_like(u, np.nan)[:, None], meas, wheels=WHEEL, plates=[])


def test_as_dict_and_summary(road):
    x, u = road
    res = accuracy(u[:, None], drive(u[:, None]), wheels=WHEEL, plates=[])
    d = res.as_dict()
    assert set(d) == {"rms_mm", "corr", "band_db", "plates_err_mm", "per_wheel", "absolute_mm",
                      "plates_raw_err_mm"}
    assert set(d["per_wheel"]["wheel"]) == {"rms_mm", "corr", "band_db", "plates_err_mm",
                                            "absolute_mm", "plates_raw_err_mm"}
    # The plain form carries the metrics' values, and survives JSON.
    assert json.loads(json.dumps(d)) == d
    assert (d["rms_mm"], d["corr"], d["band_db"], d["plates_err_mm"]) == (
        res.rms_mm, res.corr, res.band_db, res.plates_err_mm)
    wheel = res.per_wheel["wheel"]
    assert d["per_wheel"]["wheel"] == {"rms_mm": wheel.rms_mm, "corr": wheel.corr,
                                       "band_db": wheel.band_db,
                                       "plates_err_mm": wheel.plates_err_mm,
                                       "absolute_mm": wheel.absolute_mm,
                                       "plates_raw_err_mm": wheel.plates_raw_err_mm}
    # One wheel: the vehicle-level figures are that wheel's.
    assert Accuracy(wheel.rms_mm, wheel.corr, wheel.band_db, wheel.plates_err_mm,
                    res.per_wheel, absolute_mm=wheel.absolute_mm) == res
    text = summarize({"perfect": res, "broken": "diverged: residual"})
    header, perfect, broken = text.splitlines()
    assert header.split() == ["estimator", "rms_mm", "corr", "PO_dB", "MO_dB", "GO_dB",
                              "plates_err_mm"]
    assert perfect.split() == ["perfect", "0.000", "1.0000", "0.00", "0.00", "0.00", "-"]
    assert broken.split(maxsplit=1) == ["broken", "diverged: residual"]
