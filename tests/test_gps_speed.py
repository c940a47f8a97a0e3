"""Speed and distance from logged GPS positions against a simulated drive's truth."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.errors import DataError
from modelgen.world.gps import EARTH_RADIUS_M, track
from modelgen.world.gps_speed import SMOOTHING_ERROR, speed_from_positions
from modelgen.world.speed_profiles import drive_samples, stop_and_go

RATE_HZ = 100.0
START = (48.0, 11.0, 30.0)
#: The slow receiver error: sinusoids of these periods (s) and amplitudes (m) per axis.
DRIFT = ((240.0, 2.0), (90.0, 1.0))


def _drive(length_m: float = 1200.0):
    """Stop-and-go traffic 72 <-> 10 km/h, braking and accelerating at 2 m/s^2."""
    t, v = drive_samples(stop_and_go(72.0, 10.0, cruise_s=15.0, crawl_s=5.0, accel_mps2=2.0),
                         length_m, RATE_HZ)
    d = np.concatenate([[0.0], np.cumsum(0.5 / RATE_HZ * (v[1:] + v[:-1]))])
    return t, v, d


def _logged(t, d, fix_hz, white_m, seed, held=True, jitter_s=0.0):
    """Positions as a logger writes a GPS: fixes every 1/fix_hz s (with jittered stamps), each
    off by a slow drift plus white noise of ``white_m``; held or NaN between fixes."""
    rng = np.random.default_rng(seed)
    k = int(round(RATE_HZ / fix_hz))
    fix = np.arange(0, t.size, k)
    if jitter_s:
        fix = np.clip(fix + rng.integers(-1, 2, fix.size) * int(jitter_s * RATE_HZ), 0,
                      t.size - 1)
        fix = np.unique(fix)
    pos = track(d, START)
    phase = rng.uniform(0, 2 * np.pi, (2, len(DRIFT)))
    off = [sum(a * np.sin(2 * np.pi * t[fix] / p + phase[ax, i])
               for i, (p, a) in enumerate(DRIFT)) for ax in range(2)]
    east = off[0] + rng.normal(0.0, white_m, fix.size)
    north = off[1] + rng.normal(0.0, white_m, fix.size)
    lat = np.full(t.size, np.nan)
    lon = np.full(t.size, np.nan)
    lat[fix] = pos["lat_deg"][fix] + np.degrees(north / EARTH_RADIUS_M)
    lon[fix] = pos["lon_deg"][fix] + np.degrees(
        east / (EARTH_RADIUS_M * np.cos(np.radians(START[0]))))
    if held:
        last = np.maximum.accumulate(np.where(np.isfinite(lat), np.arange(t.size), 0))
        lat, lon = lat[last], lon[last]
    return lat, lon


def _bound(sigma, fix_hz, fc):
    """The speed RMS error a drive may have (m/s): the smoothing's A / fc, the white noise's
    sigma 2 pi fc sqrt(2 fc / (3 f)) (gps_speed's module doc), and the drift's rate
    (sum of 2 pi a / period, the bound of its derivative), summed in quadrature; x1.5 for the
    approximations (ideal low-pass, a drive's own braking pattern)."""
    smooth = SMOOTHING_ERROR / fc
    noise = sigma * 2 * np.pi * fc * np.sqrt(2 * fc / (3 * fix_hz))
    drift = sum(2 * np.pi * a / p for p, a in DRIFT) / np.sqrt(2)
    return 1.5 * float(np.sqrt(smooth ** 2 + noise ** 2 + drift ** 2))


@pytest.mark.parametrize("fix_hz, white_m, held", [(10, 1.0, True), (10, 3.0, False),
                                                   (5, 2.0, True), (1, 1.0, True)])
def test_speed_and_distance_against_the_truth(fix_hz, white_m, held):
    t, v, d = _drive()
    lat, lon = _logged(t, d, fix_hz, white_m, seed=7, held=held)
    speed, distance, info = speed_from_positions(t, lat, lon)
    assert speed.shape == distance.shape == t.shape
    assert np.all(speed >= 0) and np.all(np.diff(distance) >= 0) and distance[0] == 0
    assert info["fix_rate_hz"] == pytest.approx(fix_hz, rel=1e-6)
    assert info["fixes"] == pytest.approx(t[-1] * fix_hz, abs=2)
    # The measured fix noise: the third difference's robust scale, within 20 % of the truth
    # (a median over 100-1000 fixes; the drive's own jerk inflates it a little at 1 Hz).
    assert info["position_noise_m"] == pytest.approx(white_m, rel=0.2)
    assert 0.05 <= info["cutoff_hz"] <= min(1.0, fix_hz / 4)
    rms = float(np.sqrt(np.mean((speed - v) ** 2)))
    assert rms < _bound(white_m, fix_hz, info["cutoff_hz"])
    # Distance: the slow drift moves the start and end points by up to its amplitude each
    # (sum of amplitudes, both axes: sqrt(2)), the white noise is averaged over the
    # smoothing window; 1 m more for the along-track length of the residual wiggle.
    drift = np.sqrt(2) * sum(a for _, a in DRIFT)
    assert np.max(np.abs(distance - d)) < 2 * drift + white_m + 1.0
    assert abs(distance[-1] - d[-1]) / d[-1] < 0.01


def test_held_and_sparse_fixes_agree_and_jitter_is_absorbed():
    t, v, d = _drive(600.0)
    held = speed_from_positions(t, *_logged(t, d, 10, 1.0, seed=3, held=True))
    sparse = speed_from_positions(t, *_logged(t, d, 10, 1.0, seed=3, held=False))
    # The same fixes: the same arithmetic.
    np.testing.assert_allclose(held[0], sparse[0], rtol=0, atol=1e-12)
    jittered = speed_from_positions(t, *_logged(t, d, 10, 1.0, seed=3, jitter_s=0.01))
    rms = float(np.sqrt(np.mean((jittered[0] - v) ** 2)))
    assert rms < _bound(1.0, 10, jittered[2]["cutoff_hz"])


def test_raw_fix_steps_would_overestimate_but_the_smoothed_track_does_not():
    # The reason for smoothing: summing the raw fix-to-fix steps of 3 m noise at 10 Hz adds
    # E|noise step| per fix, metres per second of drive; the smoothed track stays within 1 %.
    t, v, d = _drive(600.0)
    lat, lon = _logged(t, d, 10, 3.0, seed=5, held=False)
    ok = np.isfinite(lat)
    la, lo = np.radians(lat[ok]), np.radians(lon[ok])
    raw = np.sum(2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(
        np.sin(np.diff(la) / 2) ** 2 + np.cos(la[1:]) * np.cos(la[:-1])
        * np.sin(np.diff(lo) / 2) ** 2)))
    _, distance, _ = speed_from_positions(t, lat, lon)
    assert raw > 1.2 * d[-1]
    assert abs(distance[-1] - d[-1]) < 0.01 * d[-1]


def test_refusals_name_the_columns():
    t, v, d = _drive(300.0)
    lat, lon = _logged(t, d, 10, 0.0, seed=1)
    few = np.full(t.size, np.nan)
    few[:5] = lat[:500:100]
    with pytest.raises(DataError, match=r"'GPS_Lat', 'GPS_Lon'.*5 distinct fixes"):
        speed_from_positions(t, few, lon, columns=("GPS_Lat", "GPS_Lon"))
    rng = np.random.default_rng(2)
    parked = START[0] + np.degrees(rng.normal(0, 2.0, t.size) / EARTH_RADIUS_M)
    with pytest.raises(DataError, match="do not move"):
        speed_from_positions(t, parked, np.full(t.size, START[1]))
    with pytest.raises(DataError, match="within"):
        speed_from_positions(t, lat * 1e7, lon)


def test_a_track_across_the_antimeridian():
    # Heading east from 179.996 deg E: longitudes wrap to -180; the distance does not jump.
    t = np.arange(0.0, 60.0, 0.01)
    d = 15.0 * t
    pos = track(d, (10.0, 179.996, 90.0))
    lon = (pos["lon_deg"] + 180.0) % 360.0 - 180.0
    assert lon.min() < -179.9 and lon.max() > 179.9
    k = np.arange(t.size) // 10 * 10  # 10 Hz fixes, held
    speed, distance, _ = speed_from_positions(t, pos["lat_deg"][k], lon[k])
    # Noise-free fixes: only the smoothing of the 0.1 s hold is left.
    assert abs(distance[-1] - d[-1]) < 1.0
    np.testing.assert_allclose(speed[500:-500], 15.0, atol=0.05)
