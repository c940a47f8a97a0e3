"""One loader for every command: a recording as its logger wrote it, described by a sensor file.

:func:`load_recording` reads a modelgen-format measurement (``.csv``/``.mf4``) as
:func:`~modelgen.world.measurement_files.load_measurement` does, or, when the sensor file maps a
logger's file (:mod:`modelgen.world.logger_map`: ``[time]``, ``[speed]``, ``[position]``, a
channel's ``column``/``columns``/``unit``/``scale``/``offset``/``gravity``), the logger's own
CSV (any header text) or MDF4 (channels by name, any groups): time in s/ms/us/ns or ISO 8601,
stamps within the tolerance taken as uniform, anything else resampled onto one uniform base
(:mod:`modelgen.world.time_base`), units to SI, gravity removed, a three-axis unit's vertical
found, the speed from its column, the file's ``speed_mps``/``distance_m``, the GPS positions or
a constant, standstill recorded (marked not valid in the estimates). What was done is the
metadata's ``recording``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import DataError
from modelgen.io.metadata import decode_metadata
from modelgen.world.logger_map import (
    GRAVITY,
    SPEED_UNITS,
    TIME_UNITS,
    ChannelMap,
    LoggerMap,
)
from modelgen.world.measurement import Measurement
from modelgen.world.time_base import unify
from modelgen.world.travel import cut_standstill, travel

log = logging.getLogger("modelgen")
#: Columns of a modelgen-format file that are not sensor channels.
TRAVEL = ("speed_mps", "distance_m")
#: What the file reader noted that the recording record keeps.
READER_NOTES = ("truncated_line", "start_time", "encoding", "units_row")
#: A reading whose median is within this share of 1 g still carries gravity.
GRAVITY_BAND = 0.2


def check_recording_path(path: str | os.PathLike[str]) -> Path:
    """The path of a recording file, or the DataError for a folder or a missing file."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"{path} is a folder, not a measurement file; to estimate every drive "
                        f"in a folder run `modelgen batch {path}`")
    if not path.is_file():
        raise DataError(f"{path}: no such measurement file")
    return path


def load_recording(path: str | os.PathLike[str], *, vehicle: str | os.PathLike[str] | None = None,
                   sensors: Any = None, speed_kmh: float | None = None) -> Measurement:
    """Read a recording: a modelgen-format file or a logger's file mapped by a sensor file.

    Parameters
    ----------
    path : path-like
        ``.csv`` or ``.mf4``/``.mdf``.
    vehicle : str or path, optional
        Built-in vehicle or vehicle file; default the file's metadata (a logger's file has
        none: then required).
    sensors : str, path or SensorSuite, optional
        Sensor file or suite describing the channels (``--sensors``); a file with a logger
        mapping is read through it.
    speed_kmh : float, optional
        A constant speed (km/h, > 0) replacing any speed the file holds.

    Returns
    -------
    Measurement
        SI channels keyed by the channel names, ``time`` (N,) s uniform, ``speed`` (N,) m/s,
        ``distance`` (N,) m; ``metadata['recording']`` says how it was read (logger files).

    Raises
    ------
    DataError
        One line naming the file and what is wrong in it (a folder: naming ``modelgen batch``;
        a missing column: listing the file's columns; gravity left in a channel: naming the
        key).
    """
    path = check_recording_path(path)
    if sensors is None:
        return _modelgen_file(path, vehicle, speed_kmh)
    from modelgen.world.sensors import describe_channels, sensor_suite

    model = _model(path, vehicle)
    suite = sensor_suite(model, sensors)
    if suite.logger is None or not suite.logger.explicit:
        meas = _modelgen_file(path, vehicle or model.name, speed_kmh)
        meas.vehicle = model.name
        return describe_channels(meas, model, suite, str(path))
    meas = read_logger_file(path, suite.logger, speed_kmh)
    meas.vehicle = model.name
    meta = meas.metadata
    meta.setdefault("vehicle", model.name)
    for key, value in model.identity().items():
        meta.setdefault(key, value)
    stated = meta.get("noise_sigma")
    sigmas = dict(stated) if isinstance(stated, Mapping) else {}
    sigmas.update({c.name: c.sigma for c in suite})
    meta.update(channels=suite.descriptions(), sensors=suite.source or suite.name,
                noise_sigma=sigmas)
    meas.sensors = suite.name
    meta["recording"]["sensor_file"] = suite.source  # how to read the file again (report)
    return meas


def _model(path: Path, vehicle: str | os.PathLike[str] | None) -> Any:
    from modelgen.model.vehicle import load_model

    if vehicle is None:
        meta = decode_metadata(_peek_metadata(path))
        vehicle = meta.get("vehicle_file") if meta.get("vehicle_file") not in (None, "builtin") \
            else meta.get("vehicle")
        if not vehicle:
            raise DataError(f"{path}: no vehicle in the file's metadata; pass --vehicle")
    return load_model(Path(vehicle) if str(vehicle).endswith(".py") else str(vehicle))


def _peek_metadata(path: Path) -> dict[str, str]:
    """The ``# key: value`` lines before a CSV's header, or an MDF4 header's properties."""
    if path.suffix.lower() != ".csv":
        from modelgen.world.logger_mdf import mdf_metadata

        return mdf_metadata(path)
    from modelgen.io.logger_csv import csv_head

    try:
        return csv_head(path)[0]
    except DataError:
        return {}  # an empty file: the reader says so


def _modelgen_file(path: Path, vehicle: Any, speed_kmh: float | None) -> Measurement:
    """A modelgen-format file; rounded or jittered stamps within the tolerance are accepted
    (read again through the default mapping: time_s, SI columns by their suffix)."""
    from modelgen.world.measurement_files import load_measurement

    try:
        return load_measurement(path, None if vehicle is None else str(vehicle),
                                speed_kmh=speed_kmh)
    except DataError as exc:
        if "not uniformly sampled" not in str(exc):
            raise
    from modelgen.io.csv import split_unit

    header = list(_peek_columns(path))
    channels = []
    for name in header:
        try:
            split_unit(name)
        except DataError:
            continue
        if name not in (*TRAVEL, "time_s") and not name.startswith("true_road_"):
            channels.append(ChannelMap(name, (name,), ""))
    meas = read_logger_file(path, LoggerMap(channels=tuple(channels)), speed_kmh)
    if vehicle is not None:
        meas.vehicle = str(vehicle)
    return meas


def _peek_columns(path: Path) -> list[str]:
    if path.suffix.lower() != ".csv":
        from modelgen.world.logger_mdf import mdf_channel_names

        return mdf_channel_names(path)
    from modelgen.io.logger_csv import csv_head

    try:
        return csv_head(path)[1]
    except DataError:
        return []  # an empty file: the reader says so


def _time_seconds(raw: np.ndarray, lmap: LoggerMap, first_line: int, where: str
                  ) -> tuple[np.ndarray, str | None]:
    """The time column in s from its first stamp (and that stamp as text unless 0), checked.

    Relative, because a logger's clock (epoch milliseconds, hours of uptime) leaves too few
    float64 digits for a uniform step once in seconds (1.7e9 s carries 2.4e-7 s of rounding).
    """
    if lmap.time_unit == "iso8601":
        from modelgen.io.logger_csv import parse_iso8601

        return parse_iso8601(raw, first_line, where)
    stamps = np.asarray(raw, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(stamps))
    if bad.size:
        raise DataError(f"{where}line {first_line + int(bad[0])}: the time column "
                        f"{lmap.time_column!r} is empty or not finite")
    first = float(stamps[0])
    t = (stamps - first) * TIME_UNITS[lmap.time_unit] if first else \
        stamps * TIME_UNITS[lmap.time_unit]
    return t, (f"{first:.17g} {lmap.time_unit}" if first else None)


def _check_increasing(t: np.ndarray, lmap: LoggerMap, first_line: int, where: str) -> None:
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        k = int(back[0]) + 1
        raise DataError(f"{where}time is not strictly increasing at line {first_line + k} "
                        f"(column {lmap.time_column!r}); sort the rows by time and remove "
                        "duplicate samples")


def _series(path: Path, lmap: LoggerMap, where: str
            ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, Any], list[str]]:
    """Every column the mapping reads as (stamps s, values) series, the file's metadata and
    the file's column names."""
    optional = [] if lmap.speed_column else list(TRAVEL)
    if path.suffix.lower() == ".csv":
        from modelgen.io.logger_csv import read_logger_csv

        if lmap.time_column == "master":
            raise DataError(f"{where}[time] column = \"master\" is an MDF4 group's time base; "
                            "a CSV names its time column's header text")
        header = _peek_columns(path)
        wanted = lmap.columns() + [c for c in optional if c in header]
        text = [lmap.time_column] if lmap.time_unit == "iso8601" else []
        raw = read_logger_csv(path, wanted, text)
        meta: dict[str, Any] = dict(raw.metadata)
        t, start = _time_seconds(raw.columns[lmap.time_column], lmap, raw.first_line, where)
        _check_increasing(t, lmap, raw.first_line, where)
        series = {c: (t, raw.columns[c]) for c in wanted if c != lmap.time_column}
        if raw.truncated_line is not None:
            meta["truncated_line"] = raw.truncated_line
            log.warning("warning: %s: line %d is cut off mid-line (truncated); dropped it",
                        path, raw.truncated_line)
        if start:
            meta["start_time"] = start
        return series, meta, raw.header
    from modelgen.world.logger_mdf import read_logger_mdf

    series, meta, names, units = read_logger_mdf(path, lmap, optional,
                                                 TIME_UNITS[lmap.time_unit])
    _check_mdf_units(units, lmap, where)
    first = min(float(t[0]) for t, _ in series.values()) if series else 0.0
    if first:  # one offset for every group: they stay aligned (as a CSV's, from the first)
        series = {n: (t - first, x) for n, (t, x) in series.items()}
        meta["start_time"] = f"{first:.17g} s"
    for name, (t, _) in series.items():
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            raise DataError(f"{where}channel {name!r}: time is not strictly increasing at "
                            f"sample {int(back[0]) + 1}")
    return series, meta, names


def _check_mdf_units(units: Mapping[str, str], lmap: LoggerMap, where: str) -> None:
    """An MDF4 channel's own unit text against the sensor file's unit (the SI one when it
    names none): a known unit that differs is refused, a factor of 9.81 or 3.6 otherwise.
    Unknown texts (``V``, ``-``) and channels with a scale or offset are the sensor file's."""
    from modelgen.world.logger_map import UNITS
    from modelgen.world.logger_mdf import unit_name

    declared = {c: ch.unit for ch in lmap.channels for c in ch.columns
                if ch.unit and (ch.scale, ch.offset) == (1.0, 0.0)}
    if lmap.speed_column:
        declared[lmap.speed_column] = lmap.speed_unit
    for column, text in units.items():
        stated = unit_name(text)
        if column in declared and stated != declared[column] and (
                stated in UNITS or stated in SPEED_UNITS):
            raise DataError(f"{where}channel {column!r} is in {text!r} by the file, the sensor "
                            f"file says {declared[column]!r}: set unit = \"{stated}\" in its "
                            "table (or a scale)")


def read_logger_file(path: str | os.PathLike[str], lmap: LoggerMap,
                     speed_kmh: float | None = None) -> Measurement:
    """A logger's file through a mapping (module doc); vehicle and channel descriptions are
    the caller's (:func:`load_recording`).

    Returns
    -------
    Measurement
        ``vehicle`` from the file's metadata (else ``""``), ``metadata['recording']``.
    """
    path = Path(path)
    where = f"{path}: "
    series, file_meta, _ = _series(path, lmap, where)
    tb = unify(series, lmap.tolerance_s, where,
               sparse=[c for c in (lmap.lat_column, lmap.lon_column) if c])
    record: dict[str, Any] = {
        "file": str(path), "time": {"column": lmap.time_column, "unit": lmap.time_unit},
        **{k: v for k, v in file_meta.items() if k in READER_NOTES}}
    record["time"].update({k: tb.record[k] for k in ("jitter_max_s", "jitter_rms_s",
                                                     "tolerance_s", "uniform")})
    record["rate_hz"] = tb.record["rate_hz"]
    if tb.record["resampled"]:
        record["resampling"] = tb.record["resampled"]
    if "trimmed_s" in tb.record:
        record["trimmed_s"] = tb.record["trimmed_s"]
        log.warning("warning: %s: a slower channel covers only %.6g s to %.6g s of the file; "
                    "the drive is cut to that stretch", path, *tb.record["trimmed_s"])
    speed, distance, record["speed_source"], extra = travel(tb, lmap, speed_kmh, where)
    record.update(extra)
    channels: dict[str, np.ndarray] = {}
    gravity_removed: list[str] = []
    three: dict[str, Any] = {}
    for ch in lmap.channels:
        if ch.three_axis:
            channels[ch.name], three[ch.name] = _three_axis(tb, ch, speed, where)
            continue
        x = ch.to_si(tb.values[ch.columns[0]])
        if ch.acceleration:
            x = _gravity(x, ch, where)
            if ch.gravity == "included":
                gravity_removed.append(ch.name)
        channels[ch.name] = x
    if gravity_removed:
        record["gravity_removed"] = gravity_removed
    if three:
        record["three_axis"] = three
    meta = {k: v for k, v in decode_metadata({k: str(v) for k, v in file_meta.items()
                                              if k not in record}).items()}
    meta.update(source=str(path), recording=record, mapping=lmap.description())
    if speed_kmh is not None:
        meta.update(speed_kmh=float(speed_kmh), speed_source="constant")
    meas = Measurement(str(meta.get("vehicle", "")), str(meta.get("sensors", "file")), tb.time,
                       distance, speed, channels, None, meta)
    try:
        meas.validate(gaps=True)
    except DataError as exc:
        raise DataError(f"{where}{exc}") from None
    if record["speed_source"] != "constant":
        meas = cut_standstill(meas, record, where)
    return meas


def _gravity(x: np.ndarray, ch: ChannelMap, where: str) -> np.ndarray:
    """Gravity removed from an acceleration (SI), or the refusal of a reading that still holds
    it (module doc, schema)."""
    median = float(np.nanmedian(x))
    near = abs(abs(median) - GRAVITY) <= GRAVITY_BAND * GRAVITY
    column = ch.columns[0]
    if ch.gravity == "removed" and near:
        fix = ('gravity = "included"' if median > 0 else
               'scale = -1 and gravity = "included" (the sensor is mounted upside down)')
        raise DataError(f"{where}column {column!r} (channel {ch.name}) reads "
                        f"{median / GRAVITY:+.3f} g at its median: gravity is still in it; "
                        f"set {fix} in its [[channel]]")
    if ch.gravity == "included":
        if abs(median + GRAVITY) <= GRAVITY_BAND * GRAVITY:
            raise DataError(f"{where}column {column!r} (channel {ch.name}) reads -1 g at its "
                            "median: the sensor is mounted upside down; set scale = -1 in its "
                            "[[channel]]")
        x = x - GRAVITY
    return x


def _three_axis(tb: Any, ch: ChannelMap, speed: np.ndarray, where: str
                ) -> tuple[np.ndarray, dict[str, Any]]:
    """The vertical of a tilted three-axis unit (gravity removed) and the rotation found."""
    from modelgen.world.three_axis import vertical_acceleration

    xyz = np.column_stack([ch.to_si(tb.values[c]) for c in ch.columns])
    dt = float(tb.time[1] - tb.time[0])
    try:
        vertical, info = vertical_acceleration(xyz, dt, speed, columns=ch.columns)
    except DataError as exc:
        raise DataError(f"{where}channel {ch.name}: {exc}") from None
    return np.asarray(vertical, dtype=np.float64), dict(info)


def recorded_true_road(path: str | os.PathLike[str], inputs: tuple[str, ...], *,
                       vehicle: str | os.PathLike[str] | None = None, sensors: Any = None
                       ) -> np.ndarray | None:
    """The ``true_road_<input>_m`` columns (N, n_u) of a simulated file on its recording's
    time base (as :func:`load_recording` reads it), or None when the file has none.

    A logger's layout (``modelgen simulate --sensors LOGGER.toml``) is read through its sensor
    file, so the truth lines up sample for sample with the loaded channels.
    """
    from dataclasses import replace

    from modelgen.world.measurement_files import true_road

    path = check_recording_path(path)
    try:
        return true_road(path, inputs)
    except DataError:
        if sensors is None:
            return None
    from modelgen.world.sensors import sensor_suite

    lmap = sensor_suite(_model(path, vehicle), sensors).logger
    names = [f"true_road_{name}_m" for name in inputs]
    if lmap is None or not set(names) <= set(_peek_columns(path)):
        return None
    truth = replace(lmap, channels=tuple(ChannelMap(n, (n,), "") for n in names))
    meas = read_logger_file(path, truth)
    return np.column_stack([meas.channels[n] for n in names])
