"""Standstill stretches are kept and marked not valid, not fatal: intervals, validity, estimates."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from modelgen.analysis.evaluation import accuracy
from modelgen.errors import DataError
from modelgen.estimation import preprocess
from modelgen.estimation.baselines import run_baseline
from modelgen.estimation.observer import Observer
from modelgen.world.scenarios import scenario
from modelgen.world.speed_profiles import SpeedProfile
from modelgen.world.standstill import (
    BELOW_MPS,
    mark_standstill,
    standstill_intervals,
    standstill_rows,
)

#: The simulator needs a speed > 0: the profile crawls at 1 mm/s (5 mm in 5 s, nothing of a
#: road), and the measurement is then given the speed 0 a logger would write there.
CRAWL_KMH = 3.6e-3
TWO_ACCELEROMETERS = """name = "two-accelerometers"
[[channel]]
kind = "acceleration"
at = "wheel"
[[channel]]
kind = "acceleration"
of = "z_u"
name = "acc_wheel_wheel_mps2"
"""


def test_intervals_of_a_known_speed_trace():
    t = np.arange(0.0, 20.0, 0.01)
    v = np.full(t.size, 10.0)
    v[(t >= 2.0) & (t < 5.0)] = 0.0           # 3 s standing
    v[(t >= 8.0) & (t < 8.5)] = 0.2           # 0.5 s crawl: shorter than min_s, kept
    v[(t >= 12.0) & (t < 14.0)] = BELOW_MPS   # at the threshold: moving
    v[t >= 18.0] = 0.3                        # crawling to the end
    assert standstill_intervals(t, v) == [(200, 500), (1800, 2000)]
    assert standstill_intervals(t, v, min_s=0.5) == [(200, 500), (800, 850), (1800, 2000)]
    assert standstill_intervals(t, v, below_mps=0.25) == [(200, 500)]
    assert standstill_intervals(t, np.full(t.size, 5.0)) == []
    # A jittery speed at a standstill (a wheel-speed sensor's scatter, 0.3 m/s, moments above
    # the threshold): the mean over a second stays below it, one stop.
    jitter = np.abs(np.random.default_rng(1).normal(0.0, 0.3, t.size))
    noisy = np.where((t >= 2.0) & (t < 5.0), jitter, v)
    assert np.sum(noisy[200:500] >= BELOW_MPS) > 10
    (a, b), end = standstill_intervals(t, noisy)
    # (the first jitter samples above the threshold are moving as far as anyone can tell)
    assert 200 <= a < 210 and b == 500 and end == (1800, 2000)


def test_a_stop_found_from_gps_speed():
    from modelgen.world.gps import EARTH_RADIUS_M, track
    from modelgen.world.gps_speed import speed_from_positions
    from modelgen.world.speed_profiles import drive_samples

    rate = 100.0
    t, v = drive_samples(SpeedProfile("stop", (0, 10, 20, 30, 40), (72, 72, CRAWL_KMH,
                                                                     CRAWL_KMH, 72)), 800, rate)
    d = np.concatenate([[0.0], np.cumsum(0.5 / rate * (v[1:] + v[:-1]))])
    pos = track(d, (48.0, 11.0, 0.0))
    rng = np.random.default_rng(4)
    fix = np.arange(t.size) // 10 * 10  # 10 Hz, held
    noise = rng.normal(0.0, 1.0, (2, t.size))[:, fix]  # 1 m per fix
    lat = pos["lat_deg"][fix] + np.degrees(noise[0] / EARTH_RADIUS_M)
    lon = pos["lon_deg"][fix] + np.degrees(noise[1] / (EARTH_RADIUS_M * np.cos(np.radians(48))))
    speed, _, _ = speed_from_positions(t, lat, lon)
    ((a, b),) = standstill_intervals(t, v)
    ((a2, b2),) = standstill_intervals(t, speed)
    # The smoothed speed (cut-off about 0.19 Hz) rounds the end of braking and the start of
    # pulling away: the stop is found within 1 s of the truth at either end, never outside it.
    assert a <= a2 < a + rate and b - rate < b2 <= b


def _drive(where: str, sensors: str):
    """A quarter car at 72 km/h that stands for about 5 s ``where`` (start, middle, end)."""
    c = CRAWL_KMH
    profile, length = {
        "middle": (SpeedProfile("stop", (0, 10, 20, 25, 35), (72, 72, c, c, 72)), 700.0),
        "start": (SpeedProfile("start", (0, 5, 15), (c, c, 72)), 500.0),
        # 400 m at 72 km/h, 100 m braking to the crawl, then 5 s of it before the end.
        "end": (SpeedProfile("end", (0, 20, 30), (72, 72, c)), 500.01),
    }[where]
    m = scenario("quarter-car", rate_hz=200, length_m=length, sensors=sensors,
                 speed_profile=profile).simulate()
    v = np.where(m.speed < 0.01, 0.0, m.speed)
    d = np.concatenate([[0.0], np.cumsum(0.5 * m.dt * (v[1:] + v[:-1]))])
    return replace(m, speed=v, distance=d)


def test_mark_standstill_keeps_the_signals_and_records_the_stretch():
    m = _drive("middle", "paper")
    marked, record = mark_standstill(m)
    (iv,) = record["intervals"]
    cut = slice(iv["first"], iv["end"])
    # The profile brakes at 2 m/s^2 to the crawl at t = 20 s: below 0.5 m/s from 19.75 s, and
    # accelerates from 25 s: above 0.5 m/s after 25.25 s.
    assert iv["start_s"] == pytest.approx(19.75, abs=0.01)
    assert iv["end_s"] == pytest.approx(25.25, abs=0.01)
    assert iv["last_s"] == pytest.approx(m.time[iv["end"] - 1])
    assert iv["end_m"] - iv["start_m"] == pytest.approx(0.125, abs=0.01)  # 2 x v^2 / (2 a)
    assert record["samples"] == iv["end"] - iv["first"]
    for name, values in marked.channels.items():  # the body is still measured at a stop
        assert values is m.channels[name], name
    assert marked.speed is m.speed and marked.distance is m.distance
    assert marked.metadata["standstill"] == record
    rows = standstill_rows(marked)
    np.testing.assert_array_equal(np.flatnonzero(rows), np.arange(len(m))[cut])
    # found by time: a piece of the drive finds its own part of the stretch
    piece = replace(marked, time=m.time[iv["first"] + 5:], distance=m.distance[iv["first"] + 5:],
                    speed=m.speed[iv["first"] + 5:],
                    channels={n: v[iv["first"] + 5:] for n, v in m.channels.items()})
    assert np.flatnonzero(standstill_rows(piece)).tolist() == list(range(iv["end"] -
                                                                          iv["first"] - 5))
    assert standstill_rows(m) is None
    moving = replace(m, speed=np.full(len(m), 20.0))
    same, empty = mark_standstill(moving)
    assert empty["intervals"] == [] and empty["samples"] == 0 and same is moving
    with pytest.raises(DataError, match="stands.*whole drive.*speed channel"):
        mark_standstill(replace(m, speed=np.zeros(len(m))))


def _rms(estimate, meas) -> float:
    return accuracy(estimate, meas).rms_mm


@pytest.mark.parametrize("where", ["middle", "start", "end"])
@pytest.mark.parametrize("suite", ["paper", "accelerometers"])
def test_estimates_across_a_standstill(where, suite, tmp_path):
    sensors = "paper"
    if suite == "accelerometers":
        sensors = str(tmp_path / "acc.toml")
        (tmp_path / "acc.toml").write_text(TWO_ACCELEROMETERS)
    m = _drive(where, sensors)
    marked, record = mark_standstill(m)
    (iv,) = record["intervals"]
    cut = np.zeros(len(m), dtype=bool)
    cut[iv["first"]:iv["end"]] = True
    obs = Observer(m.vehicle, method="smo1", scheme="implicit")
    for run in (obs.run, lambda x: run_baseline("akf-rts", x)):
        est, ref = run(marked), run(m)
        # The signals run through the stop: the estimate is the unmarked drive's, bit for bit,
        # with exactly the standstill's rows marked not valid (and recorded in its gaps).
        np.testing.assert_array_equal(est.u, ref.u)
        np.testing.assert_array_equal(est.valid, ~cut)
        assert ref.valid is None or ref.valid.all()
        gaps = est.metadata["gaps"]
        assert gaps["standstill_samples"] == cut.sum()
        assert gaps["invalid_runs"] == [[iv["first"], iv["end"]]]
        # the moving parts against the truth: the unmarked drive's accuracy
        assert _rms(est, marked) == pytest.approx(_rms(ref, m), rel=1e-9)


@pytest.mark.parametrize("gap_s, factor", [(0.1, 1.2), (2.0, 1.6)])
def test_a_long_gap_while_moving_splits_the_integrations(gap_s, factor, tmp_path, monkeypatch):
    (tmp_path / "acc.toml").write_text(TWO_ACCELEROMETERS)
    m = scenario("quarter-car", rate_hz=200, length_m=500, sensors=str(tmp_path / "acc.toml")
                 ).simulate()
    gapped = replace(m, channels={n: np.where((m.time > 10) & (m.time < 10 + gap_s), np.nan, v)
                                  for n, v in m.channels.items()})
    far = (m.time < 8) | (m.time > 14)  # 2 s and more from the gap

    def error(est) -> float:  # mm, raw (no band-pass), its mean removed
        e = (est.u[:, 0] - m.truth.u[:, 0])[far]
        return float(np.std(e) * 1e3)

    def both(meas):
        obs = Observer(m.vehicle, method="smo1", scheme="implicit").run(meas, check=False)
        return error(run_baseline("akf-rts", meas)), error(obs)

    clean, split = both(m), both(gapped)
    monkeypatch.setattr(preprocess, "SPLIT_GAP_S", np.inf)
    through = both(gapped)
    # Interpolated through the integrators, the wheel's acceleration (about 20 m/s^2 on this
    # class C road at 72 km/h) is held across the gap and integrated twice: a T^2 / 2, 0.1 m
    # over 0.1 s (measured 30-240 mm away from the gap, and the observer diverges). Split,
    # each piece integrated on its own, the estimate away from the gap is the clean drive's
    # (measured 0.87-0.96x for 0.1 s; 1.46-1.50x for 2 s, whose pieces' long-wave ends reach
    # further than 2 s at the high-pass's 0.08 Hz).
    for c, s_, t in zip(clean, split, through, strict=True):
        assert s_ < factor * c
        assert t > 5 * c
