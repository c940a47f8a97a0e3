"""A corpus of logger files made from simulated drives, each with its sensor file (issue 30).

Every file is written the way a data logger writes it, not the way modelgen does: the logger's
own column names and units (g, mm, km/h), time in ms, us or ISO 8601 text, stamps rounded to the
microsecond or jittered, a 10 Hz CAN speed beside 1 kHz channels, GPS positions instead of a
speed, a tilted three-axis unit with gravity in its reading, an AC-coupled accelerometer, an
elliptic anti-alias filter, gaps, a standstill, a last line cut off, an MDF4 file with two
groups. Each has a sensor file (``<file>.toml``, the schema of docs/sensors.md) that maps it,
and the same drive's clean modelgen-format file (``clean-<drive>.csv``: ``time_s``, SI suffixes,
no filter, no jitter, with the true road) as the reference it is scored against.

The drives are short quarter-car runs (passenger set, class C road, 400 m at 36 km/h and 1 kHz;
the rounded stamps at 1652 Hz), so that the whole corpus estimates in about a minute.

Usage::

    python tests/logger_corpus.py OUTDIR            # write the corpus and its manifest.json
    python tests/logger_corpus.py --table OUTDIR    # write it, estimate every file, print the
                                                    # table of errors against the clean files
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

G = 9.80665  #: standard gravity (m/s^2): what a logger's "g" is
VEHICLE, PARAMS = "quarter_car", "passenger"
ACC, DEFL = "acc_body_wheel_mps2", "defl_wheel_m"
#: The sensor set of every drive: a body accelerometer above the tyre and a deflection sensor.
SENSORS = ('[[channel]]\nname = "acc_body_wheel_mps2"\nkind = "acceleration"\nat = "wheel"\n\n'
           '[[channel]]\nname = "defl_wheel_m"\nkind = "deflection"\nof = "wheel"\n')
SPEED_KMH, LENGTH_M, RATE_HZ = 36.0, 400.0, 1000.0
#: The tilted unit's mounting: intrinsic roll, pitch, yaw (deg) of its axes in the vehicle's.
TILT_DEG = (8.0, -6.0, 25.0)
#: The full car's sensors: a body accelerometer above each tyre and its deflection sensor.
FULL_CAR_SENSORS = ('[[channel]]\nfor_each = "input"\nkind = "acceleration"\nat = "{input}"\n\n'
                    '[[channel]]\nfor_each = "input"\nkind = "deflection"\nof = "{input}"\n')
CORNERS = {"front_left": "FL", "front_right": "FR", "rear_left": "RL", "rear_right": "RR"}
GPS_START = (48.8566, 2.3522, 30.0)  #: lat, lon (deg), heading (deg clockwise from north)
GPS_RATE_HZ, GPS_SIGMA_M = 5.0, 0.1
CAN_RATE_HZ = 10.0
ISO_START = np.datetime64("2026-05-01T10:00:00.000", "ms")


@dataclass
class CorpusFile:
    """One logger file of the corpus.

    Attributes
    ----------
    kind : str
        What the file exercises (``units``, ``time-ms``, ...).
    path, sensors, clean : str
        The logger file, its sensor file and the same drive's clean modelgen-format file.
    drive : str
        The drive's name (several files share one).
    expect : str
        ``"estimate"`` (estimated within the corpus tolerance) or ``"estimate-or-refuse"``
        (refused in one line naming ``refusal``, else estimated within the tolerance).
    refusal : str
        A word the refusal must contain (the fix it names), if it may be refused.
    notes : dict
        What was done to the drive (filters, rotation, gaps, ...), in SI units.
    axis : str
        How the estimate is lined up with the truth (:func:`score`): ``"distance"`` (its own
        ``distance_m``), or ``"time"`` for a distance known only to the GPS's precision (its
        road misplaced by the distance's error is no fault of the estimator: checked apart).
    vehicle, params : str
        What to tell ``estimate`` (a logger's file names no vehicle).
    estimators : tuple of str
        The estimators scored on it.
    """

    kind: str
    path: str
    sensors: str
    clean: str
    drive: str
    description: str
    expect: str = "estimate"
    refusal: str = ""
    notes: dict[str, Any] = field(default_factory=dict)
    axis: str = "distance"
    vehicle: str = VEHICLE
    params: str = PARAMS
    estimators: tuple[str, ...] = ("akf-rts", "sta")


# ---------------------------------------------------------------------------------- the drives

def _sensor_path(folder: Path) -> Path:
    path = folder / "drive-sensors.toml"
    if not path.is_file():
        path.write_text(SENSORS, encoding="utf-8")
    return path


def _speed_drive(folder: Path, seed: int, time: np.ndarray, speed: np.ndarray) -> Any:
    """A quarter-car drive at an arbitrary sampled speed (m/s, zero allowed: a standstill),
    built from the same pieces as :func:`modelgen.world.scenarios.simulate_drive`, whose speed
    profiles must stay above zero."""
    from modelgen.model.vehicle import as_vehicle
    from modelgen.runtime.core import compiled_geometry
    from modelgen.world.measurement import Measurement
    from modelgen.world.roads import iso8608_road
    from modelgen.world.sensors import measure, sensor_suite
    from modelgen.world.simulation import integrate
    from modelgen.world.wheels import vehicle_wheels

    model = as_vehicle(VEHICLE)
    params = model.load_parameters(PARAMS)
    suite = sensor_suite(model, _sensor_path(folder))
    dt = float(time[1] - time[0])
    distance = np.concatenate([[0.0], np.cumsum(0.5 * dt * (speed[1:] + speed[:-1]))])
    geometry = compiled_geometry(model, params)
    road = iso8608_road("C", float(distance[-1]) + 50.0, seed=seed,
                        track_width=geometry.track_width)
    wheels = vehicle_wheels(geometry)
    u, du = np.empty((time.size, len(wheels))), np.empty((time.size, len(wheels)))
    for j, w in enumerate(wheels):
        z, dz = road.evaluate(distance - w.offset, (w.track,))
        u[:, j], du[:, j] = z[:, 0], speed * dz[:, 0]
    truth = integrate(model, params, u, du, dt)
    channels, sigmas = measure(model, suite, truth, seed + 1, 1.0, params=params.values)
    meta = {"scenario": "logger-corpus", "seed": seed, "vehicle": model.name,
            **model.identity(), "params": params.name, "params_file": params.path,
            "param_values": dict(params.values), "rate_hz": 1.0 / dt, "road_class": "C",
            "noise_sigma": sigmas, "sensors": suite.source or suite.name,
            "channels": suite.descriptions(), "obstacles": []}
    return Measurement(model.name, suite.name, time, distance, speed, channels, truth, meta)


def _stop_speed(rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """36 km/h, braking at 2 m/s^2 to a stop at 15 s, 8 s standing, back to 36 km/h at
    2 m/s^2, on until the front axle has covered the corpus length (+ the stop's shortfall)."""
    v0, a = SPEED_KMH / 3.6, 2.0
    knots_t = np.array([0.0, 10.0, 10.0 + v0 / a, 18.0 + v0 / a, 18.0 + 2 * v0 / a])
    knots_v = np.array([v0, v0, 0.0, 0.0, v0])
    duration = knots_t[-1] + (LENGTH_M - v0 * (knots_t[2] - knots_t[1])) / v0
    time = np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    return time, np.interp(time, knots_t, knots_v)


def simulate(name: str, folder: Path, seed_offset: int = 0) -> Any:
    """The named drive of the corpus (a Measurement with the truth); ``seed_offset`` is added
    to its road's seed (another road, the same drive otherwise)."""
    from modelgen.world.scenarios import scenario
    from modelgen.world.speed_profiles import SpeedProfile

    sensors = _sensor_path(folder)
    base = {"sensors": sensors, "speed_kmh": SPEED_KMH, "length_m": LENGTH_M,
            "rate_hz": RATE_HZ, "params": PARAMS}
    if name == "base":
        return scenario("quarter-car", seed=11 + seed_offset, **base).simulate()
    if name == "fast-logger":  # the 1652 Hz logger
        return scenario("quarter-car", seed=12 + seed_offset,
                        **{**base, "rate_hz": 1652.0}).simulate()
    if name == "braking":  # 54 km/h, braking at 2 m/s^2 to 25.2 km/h at 12-16 s, on at 25.2
        profile = SpeedProfile("brake 54->25.2 km/h", (0.0, 12.0, 16.0, 200.0),
                               (54.0, 54.0, 25.2, 25.2))
        return scenario("quarter-car", seed=13 + seed_offset, speed_profile=profile,
                        **base).simulate()
    if name == "standstill":
        return _speed_drive(folder, 14 + seed_offset, *_stop_speed(RATE_HZ))
    if name == "full-car":  # four corners, 54 km/h at 500 Hz (the full car's estimates are slow)
        path = folder / "full-car-sensors.toml"
        path.write_text(FULL_CAR_SENSORS, encoding="utf-8")
        return scenario("lcpc-plates", seed=15 + seed_offset, sensors=path, speed_kmh=54.0,
                        length_m=LENGTH_M, rate_hz=500.0, road_class="C", obstacles=()).simulate()
    raise ValueError(f"unknown corpus drive {name!r}")


# ---------------------------------------------------------------------------------- writing

def _text(values: np.ndarray, fmt: str = "%.10g", empty: np.ndarray | None = None,
          nan: str = "NaN") -> np.ndarray:
    """Cells of a column: numbers in ``fmt``, NaN as ``nan``, ``empty`` (mask) as ''."""
    cells = np.char.mod(fmt, values).astype(object)
    cells[~np.isfinite(values)] = nan
    if empty is not None:
        cells[empty] = ""
    return cells


def write_csv(path: Path, header: Sequence[str], cells: Sequence[np.ndarray],
              preamble: Sequence[str] = ()) -> Path:
    """A logger CSV: optional preamble lines, one header row, then the rows of ``cells``."""
    rows = np.column_stack([np.asarray(c, dtype=object) for c in cells])
    with open(path, "w", encoding="utf-8", newline="") as f:
        for line in preamble:
            f.write(line + "\n")
        f.write(",".join(header) + "\n")
        f.writelines(",".join(r) + "\n" for r in rows)
    return path


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def write_sensor_file(path: Path, name: str, tables: dict[str, dict[str, Any]],
                      channels: Sequence[dict[str, Any]]) -> Path:
    """A sensor file of the agreed schema: ``[time]``/``[speed]``/``[position]`` tables and
    ``[[channel]]`` tables."""
    lines = [f"name = {_toml_value(name)}", ""]
    for table, keys in tables.items():
        lines += [f"[{table}]", *(f"{k} = {_toml_value(v)}" for k, v in keys.items()), ""]
    for ch in channels:
        lines += ["[[channel]]", *(f"{k} = {_toml_value(v)}" for k, v in ch.items()), ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _acc(meas: Any, **extra: Any) -> dict[str, Any]:
    return {"name": ACC, "kind": "acceleration", "at": "wheel", **extra,
            "sigma": meas.metadata["noise_sigma"][ACC]}


def _defl(meas: Any, **extra: Any) -> dict[str, Any]:
    return {"name": DEFL, "kind": "deflection", "of": "wheel", **extra,
            "sigma": meas.metadata["noise_sigma"][DEFL]}


def _raw(meas: Any, folder: Path, stem: str, *, time_header: str, time_cells: np.ndarray,
         time_unit: str, rows: slice | None = None, **sensor: Any) -> tuple[Path, Path]:
    """The common layout: time, acceleration in g, deflection in mm, speed in km/h."""
    sl = rows or slice(None)
    path = write_csv(folder / f"{stem}.csv",
                     [time_header, "AccZ Body [g]", "Defl [mm]", "VehSpd [km/h]"],
                     [time_cells[sl], _text(meas.channels[ACC][sl] / G),
                      _text(meas.channels[DEFL][sl] * 1e3), _text(meas.speed[sl] * 3.6)])
    toml = write_sensor_file(
        folder / f"{stem}.csv.toml", f"logger {stem}",
        {"time": {"column": time_header, "unit": time_unit, **sensor.get("time", {})},
         "speed": {"column": "VehSpd [km/h]", "unit": "km/h"}},
        [_acc(meas, column="AccZ Body [g]", unit="g"), _defl(meas, column="Defl [mm]", unit="mm")])
    return path, toml


# ---------------------------------------------------------------------------------- the kinds

def _units(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    path, toml = _raw(meas, folder, "units", time_header="Time [s]",
                      time_cells=_text(meas.time, "%.6f"), time_unit="s")
    return path, toml, {}


def _time_ms(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    stamps = np.round(meas.time * 1e3).astype(np.int64) + 5000  # a logger's ms counter
    path, toml = _raw(meas, folder, "time-ms", time_header="Time [ms]",
                      time_cells=stamps.astype(str), time_unit="ms")
    return path, toml, {"start_ms": 5000}


def _time_us(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    stamps = np.round(meas.time * 1e6).astype(np.int64) + 123_456_789
    path, toml = _raw(meas, folder, "time-us", time_header="timestamp_us",
                      time_cells=stamps.astype(str), time_unit="us")
    return path, toml, {"start_us": 123_456_789}


def _time_iso(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    stamps = ISO_START + np.round(meas.time * 1e3).astype("timedelta64[ms]")
    cells = np.char.add(np.datetime_as_string(stamps, unit="ms"), "Z")
    path, toml = _raw(meas, folder, "time-iso", time_header="DateTime",
                      time_cells=cells, time_unit="iso8601")
    return path, toml, {"start": str(ISO_START) + "Z"}


def _rounded(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    # 1652 Hz stamped to the microsecond: steps of 0.000605 and 0.000606 s
    path, toml = _raw(meas, folder, "rounded", time_header="t",
                      time_cells=_text(np.round(meas.time, 6), "%.6f"), time_unit="s")
    return path, toml, {"rate_hz": 1652.0, "rounding_s": 1e-6}


def _jittered(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """Samples taken at jittered instants (+-10 % of the step, uniform), stamped exactly: the
    values are the drive's channels interpolated (cubic) to those instants."""
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(5)
    dt = meas.dt
    t = meas.time + rng.uniform(-0.1, 0.1, meas.time.size) * dt
    t[0], t[-1] = meas.time[0], meas.time[-1]
    values = {k: CubicSpline(meas.time, v)(t) for k, v in
              {ACC: meas.channels[ACC], DEFL: meas.channels[DEFL], "v": meas.speed}.items()}
    path = write_csv(folder / "jittered.csv",
                     ["Time [s]", "AccZ Body [g]", "Defl [mm]", "VehSpd [km/h]"],
                     [_text(t, "%.7f"), _text(values[ACC] / G), _text(values[DEFL] * 1e3),
                      _text(values["v"] * 3.6)])
    toml = write_sensor_file(
        folder / "jittered.csv.toml", "logger jittered",
        {"time": {"column": "Time [s]", "unit": "s"},
         "speed": {"column": "VehSpd [km/h]", "unit": "km/h"}},
        [_acc(meas, column="AccZ Body [g]", unit="g"), _defl(meas, column="Defl [mm]", unit="mm")])
    return path, toml, {"jitter_share_of_step": 0.1, "distribution": "uniform"}


def _speed_10hz(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """A CAN speed at 10 Hz in its own column, empty between its samples."""
    every = int(round(1.0 / (CAN_RATE_HZ * meas.dt)))
    empty = np.ones(meas.time.size, bool)
    empty[::every] = False
    path = write_csv(folder / "speed-10hz.csv",
                     ["Time [s]", "AccZ Body [g]", "Defl [mm]", "CAN_VehSpd"],
                     [_text(meas.time, "%.6f"), _text(meas.channels[ACC] / G),
                      _text(meas.channels[DEFL] * 1e3),
                      _text(np.round(meas.speed * 3.6, 2), "%.2f", empty=empty)])
    toml = write_sensor_file(
        folder / "speed-10hz.csv.toml", "logger speed-10hz",
        {"time": {"column": "Time [s]", "unit": "s"},
         "speed": {"column": "CAN_VehSpd", "unit": "km/h"}},
        [_acc(meas, column="AccZ Body [g]", unit="g"), _defl(meas, column="Defl [mm]", unit="mm")])
    return path, toml, {"speed_rate_hz": CAN_RATE_HZ, "speed_resolution_kmh": 0.01}


def _gps(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """No speed column: latitude and longitude at 5 Hz (0.1 m white noise per axis)."""
    from modelgen.world.gps import EARTH_RADIUS_M, track

    every = int(round(1.0 / (GPS_RATE_HZ * meas.dt)))
    pos = track(meas.distance, GPS_START)
    rng = np.random.default_rng(6)
    deg = np.degrees(1.0 / EARTH_RADIUS_M)
    lat = pos["lat_deg"] + GPS_SIGMA_M * deg * rng.standard_normal(meas.time.size)
    lon = pos["lon_deg"] + GPS_SIGMA_M * deg * rng.standard_normal(meas.time.size) \
        / np.cos(np.radians(GPS_START[0]))
    empty = np.ones(meas.time.size, bool)
    empty[::every] = False
    path = write_csv(folder / "gps.csv",
                     ["Time [s]", "AccZ Body [g]", "Defl [mm]", "GPS_Lat", "GPS_Lon"],
                     [_text(meas.time, "%.6f"), _text(meas.channels[ACC] / G),
                      _text(meas.channels[DEFL] * 1e3), _text(lat, "%.9f", empty=empty),
                      _text(lon, "%.9f", empty=empty)])
    toml = write_sensor_file(
        folder / "gps.csv.toml", "logger gps",
        {"time": {"column": "Time [s]", "unit": "s"},
         "position": {"lat": "GPS_Lat", "lon": "GPS_Lon"}},
        [_acc(meas, column="AccZ Body [g]", unit="g"), _defl(meas, column="Defl [mm]", unit="mm")])
    return path, toml, {"gps_rate_hz": GPS_RATE_HZ, "gps_sigma_m": GPS_SIGMA_M,
                        "start": list(GPS_START)}


def tilt_rotation() -> np.ndarray:
    """(3, 3): the tilted unit's axes in the vehicle's (x ahead, y left, z up), as columns:
    a vehicle-frame vector f reads ``R.T @ f`` in the unit."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", TILT_DEG, degrees=True).as_matrix()


def _tilted(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """A three-axis unit, gravity included, mounted tilted: its vertical is the drive's body
    accelerometer (same noise), its forward axis reads the braking (dv/dt), each other axis
    carries the accelerometer's noise."""
    rng = np.random.default_rng(7)
    sigma = meas.metadata["noise_sigma"][ACC]
    n = meas.time.size
    forward = np.gradient(meas.speed, meas.time) + sigma * rng.standard_normal(n)
    lateral = sigma * rng.standard_normal(n)
    vehicle = np.column_stack([forward, lateral, meas.channels[ACC] + G])
    reading = vehicle @ tilt_rotation()  # row-wise R.T @ f
    path = write_csv(folder / "tilted.csv",
                     ["Time [s]", "Ax", "Ay", "Az", "Defl [mm]", "VehSpd [km/h]"],
                     [_text(meas.time, "%.6f"), *(_text(reading[:, i] / G) for i in range(3)),
                      _text(meas.channels[DEFL] * 1e3), _text(meas.speed * 3.6)])
    toml = write_sensor_file(
        folder / "tilted.csv.toml", "logger tilted",
        {"time": {"column": "Time [s]", "unit": "s"},
         "speed": {"column": "VehSpd [km/h]", "unit": "km/h"}},
        [{"name": ACC, "kind": "acceleration3", "at": "wheel", "columns": ["Ax", "Ay", "Az"],
          "unit": "g", "sigma": sigma},
         _defl(meas, column="Defl [mm]", unit="mm")])
    return path, toml, {"roll_pitch_yaw_deg": list(TILT_DEG),
                        "rotation": tilt_rotation().tolist(), "braking_mps2": 2.0}


def _filtered(meas: Any, folder: Path, stem: str, sos: np.ndarray, stages: list[dict[str, Any]],
              channels: Sequence[str]) -> tuple[Path, Path]:
    """The channels passed causally through ``sos`` (from rest at the first sample's value,
    as the simulator's pre-filters), the logger declaring the filter ``stages``."""
    from scipy.signal import sosfilt, sosfilt_zi

    out = {}
    for name in (ACC, DEFL):
        x = meas.channels[name]
        out[name] = sosfilt(sos, x, zi=sosfilt_zi(sos) * x[0])[0] if name in channels else x
    path = write_csv(folder / f"{stem}.csv",
                     ["Time [s]", "AccZ Body [g]", "Defl [mm]", "VehSpd [km/h]"],
                     [_text(meas.time, "%.6f"), _text(out[ACC] / G), _text(out[DEFL] * 1e3),
                      _text(meas.speed * 3.6)])
    extra = {"prefilter": stages}
    toml = write_sensor_file(
        folder / f"{stem}.csv.toml", f"logger {stem}",
        {"time": {"column": "Time [s]", "unit": "s"},
         "speed": {"column": "VehSpd [km/h]", "unit": "km/h"}},
        [_acc(meas, column="AccZ Body [g]", unit="g", **(extra if ACC in channels else {})),
         _defl(meas, column="Defl [mm]", unit="mm", **(extra if DEFL in channels else {}))])
    return path, toml


def _ac_coupled(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    from scipy.signal import butter

    sos = butter(1, 0.1, "highpass", fs=1.0 / meas.dt, output="sos")
    stage = {"type": "butterworth", "btype": "highpass", "order": 1, "cutoff_hz": 0.1}
    path, toml = _filtered(meas, folder, "ac-coupled", sos, [stage], [ACC])
    return path, toml, {"filter": stage, "channels": [ACC]}


ELLIPTIC = {"type": "elliptic", "btype": "lowpass", "order": 4, "cutoff_hz": 60.0,
            "ripple_db": 0.5, "attenuation_db": 60.0}


def _elliptic(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    from scipy.signal import ellip

    e = ELLIPTIC
    sos = ellip(e["order"], e["ripple_db"], e["attenuation_db"], e["cutoff_hz"], "lowpass",
                fs=1.0 / meas.dt, output="sos")
    path, toml = _filtered(meas, folder, "elliptic", sos, [dict(e)], [ACC, DEFL])
    return path, toml, {"filter": dict(e), "channels": [ACC, DEFL]}


def gap_rows(meas: Any) -> dict[str, tuple[int, int]]:
    """The gaps of the ``gaps`` file (rows, end excluded): 1 s of NaN cells in every channel at
    15 s, 0.5 s of empty cells in the accelerometer's column at 25 s."""
    r = 1.0 / meas.dt
    return {"nan": (int(15.0 * r), int(16.0 * r)), "empty": (int(25.0 * r), int(25.5 * r))}


def _gaps(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    rows = gap_rows(meas)
    acc, defl = meas.channels[ACC].copy(), meas.channels[DEFL].copy()
    a, b = rows["nan"]
    acc[a:b] = defl[a:b] = np.nan
    empty = np.zeros(acc.size, bool)
    empty[slice(*rows["empty"])] = True
    path = write_csv(folder / "gaps.csv",
                     ["Time [s]", "AccZ Body [g]", "Defl [mm]", "VehSpd [km/h]"],
                     [_text(meas.time, "%.6f"), _text(acc / G, empty=empty),
                      _text(defl * 1e3), _text(meas.speed * 3.6)])
    toml = write_sensor_file(
        folder / "gaps.csv.toml", "logger gaps",
        {"time": {"column": "Time [s]", "unit": "s"},
         "speed": {"column": "VehSpd [km/h]", "unit": "km/h"}},
        [_acc(meas, column="AccZ Body [g]", unit="g"), _defl(meas, column="Defl [mm]", unit="mm")])
    return path, toml, {"nan_rows": list(rows["nan"]), "empty_rows": list(rows["empty"])}


def _standstill(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    path, toml = _raw(meas, folder, "standstill", time_header="Time [s]",
                      time_cells=_text(meas.time, "%.6f"), time_unit="s")
    still = np.flatnonzero(meas.speed == 0.0)
    return path, toml, {"standstill_s": [float(meas.time[still[0]]),
                                         float(meas.time[still[-1]])]}


def _truncated(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """The ``units`` layout with its last line cut off in its second cell (no newline)."""
    path, toml = _raw(meas, folder, "truncated", time_header="Time [s]",
                      time_cells=_text(meas.time, "%.6f"), time_unit="s")
    text = path.read_bytes()
    last = text.rstrip(b"\n").rfind(b"\n") + 1
    cut = text.index(b",", last) + 4
    path.write_bytes(text[:cut])
    return path, toml, {"last_line": text[last:cut].decode()}


def _mdf4(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """Two groups, as a logger with a CAN interface writes them: the analogue channels at
    1 kHz (AccZ in g, Defl in mm) and the CAN speed at 10 Hz (km/h), each on its own master."""
    from asammdf import MDF, Signal

    every = int(round(1.0 / (CAN_RATE_HZ * meas.dt)))
    mdf = MDF(version="4.10")
    mdf.append([Signal(meas.channels[ACC] / G, meas.time, name="AccZ", unit="g"),
                Signal(meas.channels[DEFL] * 1e3, meas.time, name="Defl", unit="mm")],
               comment="analogue 1 kHz")
    mdf.append([Signal(meas.speed[::every] * 3.6, meas.time[::every], name="VehSpd",
                       unit="km/h")], comment="CAN 10 Hz")
    path = folder / "mdf4.mf4"
    mdf.save(path, overwrite=True)
    mdf.close()
    toml = write_sensor_file(
        folder / "mdf4.mf4.toml", "logger mdf4",
        {"time": {"column": "master", "unit": "s"},
         "speed": {"column": "VehSpd", "unit": "km/h"}},
        [_acc(meas, column="AccZ", unit="g"), _defl(meas, column="Defl", unit="mm")])
    return path, toml, {"groups": {"AccZ": 0, "Defl": 0, "VehSpd": 1},
                        "speed_rate_hz": CAN_RATE_HZ}


def _full_car(meas: Any, folder: Path) -> tuple[Path, Path, dict[str, Any]]:
    """Four corners in a logger's names (``AccZ FL [g]``, ``Susp FL [mm]``, ...), the columns
    in the logger's order (not modelgen's), time as a ms counter, speed in km/h."""
    sigma = meas.metadata["noise_sigma"]
    header, cells, channels = ["Time [ms]"], [
        (np.round(meas.time * 1e3).astype(np.int64)).astype(str)], []
    for corner, short in CORNERS.items():
        acc, defl = f"acc_body_{corner}_mps2", f"defl_{corner}_m"
        header += [f"AccZ {short} [g]", f"Susp {short} [mm]"]
        cells += [_text(meas.channels[acc] / G), _text(meas.channels[defl] * 1e3)]
        channels += [{"name": acc, "kind": "acceleration", "at": corner,
                      "column": f"AccZ {short} [g]", "unit": "g", "sigma": sigma[acc]},
                     {"name": defl, "kind": "deflection", "of": corner,
                      "column": f"Susp {short} [mm]", "unit": "mm", "sigma": sigma[defl]}]
    header.append("VehSpd [km/h]")
    cells.append(_text(meas.speed * 3.6))
    path = write_csv(folder / "full-car.csv", header, cells)
    toml = write_sensor_file(folder / "full-car.csv.toml", "logger full-car",
                             {"time": {"column": "Time [ms]", "unit": "ms"},
                              "speed": {"column": "VehSpd [km/h]", "unit": "km/h"}}, channels)
    return path, toml, {"rate_hz": 500.0}


Maker = Callable[[Any, Path], tuple[Path, Path, dict[str, Any]]]
#: kind -> (drive, maker, description, expect, refusal word)
KINDS: dict[str, tuple[str, Maker, str, str, str]] = {
    "units": ("base", _units, "logger column names, acceleration in g, deflection in mm, "
              "speed in km/h", "estimate", ""),
    "time-ms": ("base", _time_ms, "time as an integer ms counter starting at 5000",
                "estimate", ""),
    "time-us": ("base", _time_us, "time as an integer us counter", "estimate", ""),
    "time-iso": ("base", _time_iso, "time as ISO 8601 text (ms, UTC)", "estimate", ""),
    "rounded": ("fast-logger", _rounded, "1652 Hz stamped to the microsecond", "estimate", ""),
    "jittered": ("base", _jittered, "sampling instants jittered by +-10 % of the step",
                 "estimate", ""),
    "speed-10hz": ("base", _speed_10hz, "a 10 Hz CAN speed with empty cells between its "
                   "samples beside 1 kHz channels", "estimate", ""),
    "gps": ("base", _gps, "no speed: GPS latitude/longitude at 5 Hz", "estimate", ""),
    "tilted": ("braking", _tilted, "a tilted three-axis unit in g with gravity, braking "
               "54->25.2 km/h", "estimate", ""),
    "ac-coupled": ("base", _ac_coupled, "AC-coupled accelerometer (first-order high-pass "
                   "0.1 Hz)", "estimate", ""),
    "elliptic": ("base", _elliptic, "elliptic anti-alias filter (4th order, 60 Hz, 0.5 dB, "
                 "60 dB) on both channels", "estimate", ""),
    "gaps": ("base", _gaps, "1 s of NaN cells in every channel, 0.5 s of empty cells in one",
             "estimate", ""),
    "standstill": ("standstill", _standstill, "braking to a stop, 8 s standing, driving on",
                   "estimate", ""),
    "truncated": ("base", _truncated, "the last line cut off mid-line", "estimate-or-refuse",
                  "truncated"),
    "mdf4": ("base", _mdf4, "MDF4, two groups: 1 kHz analogue channels, 10 Hz CAN speed",
             "estimate", ""),
    "full-car": ("full-car", _full_car, "a full car's four corners in logger names, time in ms",
                 "estimate", ""),
}
#: Drives other than the quarter car's: (vehicle, parameter set, estimators scored). The full
#: car is scored by akf-rts alone (its observers take about 8 s a run here).
OTHER_VEHICLES = {"full-car": ("full_car", "passenger", ("akf-rts",))}


def generate(folder: str | Path, kinds: Sequence[str] | None = None,
             seed_offset: int = 0) -> list[CorpusFile]:
    """Write the corpus (the logger files, their sensor files, the clean files of their drives
    and ``manifest.json``) into ``folder``; returns the files in the order of :data:`KINDS`.
    ``seed_offset``: every drive on another road (:func:`simulate`)."""
    from modelgen.world.measurement_files import save_measurement

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    kinds = list(KINDS) if kinds is None else list(kinds)
    drives: dict[str, Any] = {}
    files = []
    for kind in kinds:
        drive, maker, description, expect, refusal = KINDS[kind]
        if drive not in drives:
            drives[drive] = simulate(drive, folder, seed_offset)
            save_measurement(folder / f"clean-{drive}.csv", drives[drive], force=True)
        path, toml, notes = maker(drives[drive], folder)
        vehicle, params, estimators = OTHER_VEHICLES.get(drive, (VEHICLE, PARAMS,
                                                                 ("akf-rts", "sta")))
        files.append(CorpusFile(kind, str(path), str(toml), str(folder / f"clean-{drive}.csv"),
                                drive, description, expect, refusal, notes,
                                "time" if kind == "gps" else "distance", vehicle, params,
                                estimators))
    (folder / "manifest.json").write_text(
        json.dumps([asdict(f) for f in files], indent=1), encoding="utf-8")
    return files


# ---------------------------------------------------------------------------------- scoring

def _invalid_rows(table: Any) -> np.ndarray:
    """(N,) bool: the rows an estimate file's ``# gaps`` header marks not valid."""
    from modelgen.io.metadata import decode_metadata

    gaps = decode_metadata(table.metadata).get("gaps") or {}
    bad = np.zeros(table.time.size, bool)
    for a, b in gaps.get("invalid_runs", []):
        bad[int(a):int(b)] = True
    return bad


#: The length (m) over which the error next to a stated gap gives the level it is bridged
#: from (:func:`score`): the shortest wave scored.
BRIDGE_END_M = 0.5


def score(estimate_csv: str | Path, clean_csv: str | Path, axis: str = "distance") -> Any:
    """The band-passed (0.5-50 m) accuracy of an estimate file against a clean file's true road.

    ``axis="distance"``: both are put on one regular grid of the front axle's distance (the
    clean drive's distance per sample, a standstill's repeated distances dropped), the estimate
    by linear interpolation of its ``road_<input>_m`` over its own ``distance_m``, so that an
    estimate on another time base (resampled, standstill cut out, another clock) is scored on
    the same road, and where its distance is wrong (GPS) the misplaced road counts as error.
    ``axis="time"``: sample by sample (the estimate's ``time_s`` from its start against the
    clean drive's time), what the estimator made of the signals whatever the distance. Over rows
    the estimate's header marks not valid (a gap and its settling, ``# gaps: invalid_runs``) the
    error is bridged linearly between its values at their ends: what is stated missing is not
    a wrong number, what is next to it is. Then
    :func:`modelgen.analysis.evaluation.accuracy` at the clean drive's mean moving speed.
    """
    from types import SimpleNamespace

    from modelgen.analysis.evaluation import accuracy, vehicle_wheels
    from modelgen.io.csv import read_measurement_csv
    from modelgen.world.measurement_files import load_measurement, true_road

    clean = load_measurement(clean_csv)
    wheels = vehicle_wheels(clean)
    inputs = tuple(name for name, _, _ in wheels)
    truth = true_road(clean_csv, inputs)
    table = read_measurement_csv(estimate_csv)
    u_est = np.column_stack([table.columns[f"road_{n}_m"] for n in inputs])
    invalid = _invalid_rows(table)
    moving = np.concatenate([[True], np.diff(clean.distance) > 0])
    v = float(np.mean(clean.speed[moving]))
    if axis == "distance":
        x_est, x_true = table.columns["distance_m"], clean.distance
    elif axis == "time":
        x_est, x_true = (table.time - table.time[0]) * v, (clean.time - clean.time[0]) * v
    else:
        raise ValueError(f"axis must be 'distance' or 'time', got {axis!r}")
    keep = np.concatenate([[True], np.diff(x_est) > 0])
    x_true, u_true = x_true[moving], truth[moving]
    step = float(np.mean(clean.speed) * clean.dt)
    grid = np.arange(0.0, min(x_true[-1], x_est[keep][-1]), step)
    est = np.column_stack([np.interp(grid, x_est[keep], u[keep]) for u in u_est.T])
    ref = np.column_stack([np.interp(grid, x_true, u) for u in u_true.T])
    rows = np.flatnonzero(keep)
    nearest = rows[np.clip(np.searchsorted(x_est[keep], grid), 0, rows.size - 1)]
    bad = invalid[nearest]
    if bad.any() and not bad.all():
        # the error across a stated gap: bridged linearly from its ends (no step, whatever
        # level the estimate restarts at); an end's level is the error's mean over the
        # shortest wave scored (0.5 m) next to it, not its last sample, whose share of the
        # error below 0.5 m (a few mm, out of the band) would be held across the bridge
        err, k = est - ref, np.arange(grid.size)
        width = max(int(round(BRIDGE_END_M / step)), 1)
        good = np.flatnonzero(~bad)
        level = np.empty_like(err)
        for j, e in enumerate(err.T):
            c = np.cumsum(np.concatenate([[0.0], e[good]]))
            lo = np.clip(np.arange(good.size) - width // 2, 0, good.size)
            hi = np.clip(lo + width, 0, good.size)
            level[good, j] = (c[hi] - c[lo]) / (hi - lo)
        bridged = np.column_stack([np.interp(k, good, lv[good]) for lv in level.T])
        est = ref + np.where(bad[:, None], bridged, err)
    meas = SimpleNamespace(time=grid / v, speed=np.full(grid.size, v), metadata={})
    return accuracy(est, meas, truth_u=ref, wheels=wheels, plates=[])


def kind_estimators(kind: str) -> tuple[str, ...]:
    """The estimators scored on a kind of the corpus (before it is written)."""
    return OTHER_VEHICLES.get(KINDS[kind][0], (VEHICLE, PARAMS, ESTIMATORS))[2]


def estimate_args(file: str | Path, estimator: str, out: str | Path,
                  sensors: str | Path | None = None, vehicle: str = VEHICLE,
                  params: str = PARAMS) -> list[str]:
    """The ``modelgen estimate`` arguments of a corpus file (vehicle and parameters stated:
    a logger's file carries no modelgen metadata)."""
    args = ["estimate", str(file), "--vehicle", vehicle, "--params", params,
            "--estimator", estimator, "--out", str(out), "--force"]
    return args + (["--sensors", str(sensors)] if sensors else [])


#: The estimators scored on the quarter car: akf-rts and the best observer for a body
#: accelerometer with a deflection sensor (clean base drive: akf-rts 0.130 mm, sta-implicit
#: 0.160 mm, hosm-implicit 0.643 mm).
ESTIMATORS = ("akf-rts", "sta")


def table(files: Sequence[CorpusFile], folder: Path) -> list[dict[str, Any]]:
    """Estimate every file (and each drive's clean file) with its estimators; rows of
    kind, estimator, clean and logger RMS (mm), ratio, correlation, or the refusal."""
    import contextlib
    import io

    from modelgen.cli import main

    clean_rms: dict[tuple[str, str], Any] = {}
    rows = []
    for f in files:
        for est in f.estimators:
            key = (f.clean, est)
            if key not in clean_rms:
                out = folder / f"est-clean-{f.drive}-{est}.csv"
                with contextlib.redirect_stderr(io.StringIO()), \
                        contextlib.redirect_stdout(io.StringIO()):
                    main(estimate_args(f.clean, est, out, None, f.vehicle, f.params))
                clean_rms[key] = score(out, f.clean)
            out = folder / f"est-{f.kind}-{est}.csv"
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                try:
                    code = main(estimate_args(f.path, est, out, f.sensors, f.vehicle,
                                              f.params))
                except SystemExit as exc:
                    code = exc.code
            row = {"kind": f.kind, "estimator": est, "clean_mm": clean_rms[key].rms_mm}
            if code:
                row["refused"] = err.getvalue().strip().splitlines()[-1:] or ["(no message)"]
            else:
                acc = score(out, f.clean, f.axis)
                row.update(logger_mm=acc.rms_mm, ratio=acc.rms_mm / clean_rms[key].rms_mm,
                           corr=acc.corr, axis=f.axis)
                if f.axis != "distance":
                    row["on_distance_mm"] = score(out, f.clean).rms_mm
            rows.append(row)
    return rows


def print_table(rows: Sequence[dict[str, Any]], stream: Any = sys.stdout) -> None:
    print(f"{'kind':<12} {'estimator':<9} {'clean mm':>9} {'logger mm':>10} {'ratio':>6} "
          f"{'corr':>6}", file=stream)
    for r in rows:
        if "refused" in r:
            print(f"{r['kind']:<12} {r['estimator']:<9} {r['clean_mm']:9.3f}  refused: "
                  f"{r['refused'][0]}", file=stream)
        else:
            extra = (f"  (on its own distance: {r['on_distance_mm']:.3f} mm)"
                     if "on_distance_mm" in r else "")
            print(f"{r['kind']:<12} {r['estimator']:<9} {r['clean_mm']:9.3f} "
                  f"{r['logger_mm']:10.3f} {r['ratio']:6.2f} {r['corr']:6.3f}{extra}",
                  file=stream)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("outdir", type=Path, help="folder to write the corpus into")
    p.add_argument("--table", action="store_true", help="also estimate every file and print "
                   "the errors against the clean files")
    p.add_argument("--kinds", nargs="*", choices=list(KINDS), help="only these kinds")
    p.add_argument("--seed-offset", type=int, default=0, help="added to every drive's road "
                   "seed (default 0: the corpus's own roads)")
    args = p.parse_args(argv)
    files = generate(args.outdir, args.kinds, args.seed_offset)
    for f in files:
        print(f"{f.kind:<12} {f.path}  ({f.description})")
    if args.table:
        print_table(table(files, args.outdir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
