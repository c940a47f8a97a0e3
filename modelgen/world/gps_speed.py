"""Speed and travelled distance from a logger's GPS positions (no speed channel in the file).

A 1-10 Hz receiver logged into a 100 Hz-1 kHz file appears either *held* (each fix repeated
until the next one) or *sparse* (NaN between fixes). The fixes are the finite samples whose
position differs from the previous finite one (held) or that are finite at all (sparse).

Method (stated in ``info``):

1. Each fix is put on a local east/north plane (metres, equirectangular about the track's mean
   latitude: within 1e-4 relative over tens of km) and the fixes are resampled linearly onto a
   uniform grid at the median fix interval (absorbs the jitter of fix times and short outages).
2. Both coordinates are low-passed with a zero-phase (forward-backward) second-order
   Butterworth filter (ends extended by a straight-line fit, :func:`_smoothed`). Position
   noise of a few metres, independent from fix to fix, makes raw fix-to-fix distances
   useless: at 10 Hz and 20 m/s a step is 2 m, the noise of a step sqrt(2) x 3 m, and the sum
   of step lengths measures the noise rather than the drive. White noise of sigma per fix
   leaves a speed noise of about sigma 2 pi fc sqrt(2 fc / (3 f_fix)); the smoothing, in
   turn, rounds the speed where the drive starts or stops braking (about 0.03 / fc m/s RMS in
   stop-and-go traffic at 2 m/s^2). The default cut-off balances the two for the fix noise
   measured on the track (:func:`position_noise`, :func:`cutoff`): about 0.19 Hz for 1 m of
   noise at 10 Hz, 0.12 Hz for 3 m, 1 Hz for clean fixes; never above a quarter of the fix
   rate.
3. The along-track distance is the cumulative great-circle (haversine) length between
   consecutive smoothed positions on the sphere of :data:`~modelgen.world.gps.EARTH_RADIUS_M`.
4. Distance is interpolated to every sample with a monotone cubic (PCHIP): distance never
   decreases and the speed, its derivative, is >= 0 and continuous.

Slowly varying receiver error (the metres of bias a consumer GPS drifts through over minutes)
moves the track as a whole and costs little; the fix-to-fix noise and the smoothing at speed
changes are what remain (tests/test_gps_speed.py measures both).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator
from scipy.signal import butter, sosfiltfilt

from modelgen.errors import DataError, SpecError
from modelgen.world.gps import EARTH_RADIUS_M, LATITUDE, LONGITUDE

Array = NDArray[np.float64]
#: Fewest fixes a speed is made from (the filter needs a few fix intervals to settle on).
MIN_FIXES = 10
#: A track whose smoothed positions stay within this of their start (m) does not move.
MIN_EXTENT_M = 20.0
#: The smoothing's speed error times its cut-off (m/s Hz), noise-free fixes: measured on a
#: stop-and-go drive (72 <-> 10 km/h at 2 m/s^2; 0.15 m/s RMS at 0.2 Hz, 0.036 at 0.5 Hz).
SMOOTHING_ERROR = 0.03
#: The range the automatic cut-off (Hz) is kept in.
CUTOFF_RANGE_HZ = (0.05, 1.0)


def position_noise(en: Array) -> float:
    """The fix-to-fix position noise (m): the robust scale of the third difference over
    sqrt(20), averaged over the axes; en (2, n) positions on a uniform fix grid (m)."""
    if en.shape[1] < 4:
        return 0.0
    d3 = np.diff(en, n=3, axis=1)
    mad = np.median(np.abs(d3 - np.median(d3, axis=1, keepdims=True)), axis=1)
    return float(np.mean(1.4826 * mad / np.sqrt(20.0)))


def cutoff(sigma_m: float, rate_hz: float) -> float:
    """The cut-off (Hz) that minimizes the predicted speed error.

    The smoothing error falls as A / fc (A = :data:`SMOOTHING_ERROR`), the noise's grows as
    B fc^1.5 with B = sigma 2 pi sqrt(2 / (3 f_fix)) (white noise through an ideal low-pass,
    differentiated); the sum of squares is least at fc^5 = 2 A^2 / (3 B^2). Kept within
    :data:`CUTOFF_RANGE_HZ` and below a quarter of the fix rate.
    """
    hi = min(CUTOFF_RANGE_HZ[1], 0.25 * rate_hz)
    b = sigma_m * 2.0 * np.pi * np.sqrt(2.0 / (3.0 * rate_hz))
    if b <= 0:
        return hi
    fc = (2.0 * SMOOTHING_ERROR ** 2 / (3.0 * b * b)) ** 0.2
    return float(min(max(fc, CUTOFF_RANGE_HZ[0]), hi))


def _fixes(lat: Array, lon: Array) -> NDArray[np.intp]:
    """Indices of the samples that carry a new fix (finite, and not a held repeat)."""
    finite = np.flatnonzero(np.isfinite(lat) & np.isfinite(lon))
    if finite.size == 0:
        return finite
    changed = (np.diff(lat[finite]) != 0) | (np.diff(lon[finite]) != 0)
    return finite[np.concatenate([[True], changed])]


def _haversine(lat1: Array, lon1: Array, lat2: Array, lon2: Array) -> Array:
    """Great-circle distance (m) between points given in radians."""
    a = (np.sin(0.5 * (lat2 - lat1)) ** 2
         + np.cos(lat1) * np.cos(lat2) * np.sin(0.5 * (lon2 - lon1)) ** 2)
    return 2.0 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def _smoothed(en: Array, fc: float, rate: float) -> Array:
    """en (2, n) low-passed forward and backward (zero phase).

    The ends are extended by the least-squares line through the last 1/fc seconds of fixes,
    not reflected about the end fix (scipy's default), which would carry that one fix's noise
    into the whole padding and tilt the speed over the last seconds of the drive.
    """
    n = en.shape[1]
    pad = int(round(3.0 * rate / fc))
    w = max(min(int(round(rate / fc)), n), 2)
    steps = np.arange(1, pad + 1)
    head, tail = np.arange(w), np.arange(n - w, n)
    out = []
    for row in en:
        b, a = np.polyfit(head, row[:w], 1)
        d, c = np.polyfit(tail, row[-w:], 1)
        out.append(np.concatenate([a + b * (-steps[::-1]), row, c + d * (n - 1 + steps)]))
    sos = butter(2, fc, fs=rate, output="sos")
    return sosfiltfilt(sos, np.vstack(out), axis=1, padlen=0)[:, pad:pad + n]


def speed_from_positions(time_s: Array, lat_deg: Array, lon_deg: Array, *,
                         cutoff_hz: float | None = None,
                         columns: tuple[str, str] = (LATITUDE, LONGITUDE)
                         ) -> tuple[Array, Array, dict[str, Any]]:
    """Speed and distance at every sample from GPS positions (module doc for the method).

    Parameters
    ----------
    time_s : (N,) s, increasing (the file's time base).
    lat_deg, lon_deg : (N,) WGS84 degrees; held between fixes or NaN between them.
    cutoff_hz : float, optional
        The smoothing's cut-off (Hz); default :func:`cutoff` of the measured fix noise.
    columns : (str, str)
        The file's latitude and longitude column names, for error messages.

    Returns
    -------
    speed_mps : (N,) m/s, >= 0.
    distance_m : (N,) m, non-decreasing, 0 at the first sample.
    info : dict
        ``source`` ("gps"), ``fix_rate_hz``, ``fixes``, ``smoothing`` (the method),
        ``cutoff_hz``, ``position_noise_m`` (fix-to-fix, measured), ``track_length_m``,
        ``columns``.

    Raises
    ------
    DataError
        Fewer than :data:`MIN_FIXES` fixes, positions out of range, or a track that does not
        move (stays within :data:`MIN_EXTENT_M` of its start); the message names the columns.
    """
    names = f"columns {columns[0]!r}, {columns[1]!r}"
    t = np.asarray(time_s, dtype=np.float64)
    lat = np.asarray(lat_deg, dtype=np.float64)
    lon = np.asarray(lon_deg, dtype=np.float64)
    if not (t.ndim == 1 and lat.shape == t.shape and lon.shape == t.shape):
        raise DataError(f"GPS {names}: time, latitude and longitude need one value per sample, "
                        f"got shapes {t.shape}, {lat.shape}, {lon.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise DataError(f"GPS {names}: the time base must be finite and increasing")
    if np.any(np.abs(lat[np.isfinite(lat)]) > 90) or np.any(np.abs(lon[np.isfinite(lon)]) > 180):
        raise DataError(f"GPS {names}: latitude must be within +-90 and longitude within "
                        "+-180 degrees (WGS84 degrees, not radians or 1e-7 units)")
    if np.isinf(lat).any() or np.isinf(lon).any():
        raise DataError(f"GPS {names}: a position is infinite (a missing fix is NaN)")
    idx = _fixes(lat, lon)
    if idx.size < MIN_FIXES:
        raise DataError(f"GPS {names}: {idx.size} distinct fixes, need at least {MIN_FIXES} "
                        "to make a speed; give a speed column ([speed] in the sensor file) or "
                        "--speed")
    tf = t[idx]
    step = float(np.median(np.diff(tf)))
    rate = 1.0 / step
    lat0 = np.radians(np.mean(lat[idx]))
    north = EARTH_RADIUS_M * np.radians(lat[idx] - lat[idx][0])
    # Unwrap across the antimeridian before projecting.
    dlon = np.degrees(np.unwrap(np.radians(lon[idx] - lon[idx][0])))
    east = EARTH_RADIUS_M * np.cos(lat0) * np.radians(dlon)
    n_grid = max(int(round((tf[-1] - tf[0]) / step)) + 1, 2)
    grid = tf[0] + (tf[-1] - tf[0]) * np.linspace(0.0, 1.0, n_grid)
    en = np.vstack([np.interp(grid, tf, east), np.interp(grid, tf, north)])
    sigma = position_noise(en)
    fc = cutoff(sigma, rate) if cutoff_hz is None else float(cutoff_hz)
    if not (0 < fc < 0.5 * rate):
        raise SpecError(f"GPS cutoff_hz must be > 0 and below half the fix rate "
                        f"({0.5 * rate:.3g} Hz), got {cutoff_hz!r}")
    en = _smoothed(en, fc, 1.0 / (grid[1] - grid[0]))
    extent = float(np.max(np.hypot(en[0] - en[0, 0], en[1] - en[1, 0])))
    if extent < MIN_EXTENT_M:
        raise DataError(f"GPS {names}: the positions do not move (the smoothed track stays "
                        f"within {extent:.1f} m of its start, need {MIN_EXTENT_M:g} m); give a "
                        "speed column or --speed")
    # Back to the sphere for the along-track length.
    lat_s = np.radians(lat[idx][0]) + en[1] / EARTH_RADIUS_M
    lon_s = np.radians(lon[idx][0]) + en[0] / (EARTH_RADIUS_M * np.cos(lat0))
    steps = _haversine(lat_s[:-1], lon_s[:-1], lat_s[1:], lon_s[1:])
    along = np.concatenate([[0.0], np.cumsum(steps)])
    curve = PchipInterpolator(grid, along, extrapolate=False)
    inside = np.clip(t, grid[0], grid[-1])
    distance = curve(inside)
    speed = np.maximum(curve.derivative()(inside), 0.0)
    # Before the first and after the last fix: the speed at the nearest fix, held.
    before, after = t < grid[0], t > grid[-1]
    speed[before], speed[after] = speed[~before][0], speed[~after][-1]
    distance[before] = distance[~before][0] - speed[before] * (grid[0] - t[before])
    distance[after] = distance[~after][-1] + speed[after] * (t[after] - grid[-1])
    distance = np.maximum.accumulate(distance - distance[0])
    info = {"source": "gps", "columns": list(columns), "fixes": int(idx.size),
            "fix_rate_hz": round(rate, 6),
            "smoothing": "positions on a local east/north plane, resampled to the median fix "
                         "interval, zero-phase 2nd-order Butterworth low-pass; along-track "
                         "haversine distance, monotone cubic (PCHIP) to every sample",
            "cutoff_hz": round(fc, 6), "position_noise_m": round(sigma, 3),
            "track_length_m": round(float(distance[-1]), 3)}
    return speed, distance, info
