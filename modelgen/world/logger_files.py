"""A measurement written in a logger's layout: the inverse of :mod:`modelgen.world.recording`.

The sensor file's mapping (:mod:`modelgen.world.logger_map`) decides the file: its time column
and unit (ISO 8601 stamps from ``start_time``), its ``[speed]`` column and unit (else
``speed_mps`` and ``distance_m``), its ``[position]`` columns (the measurement's ``lat_deg``
and ``lon_deg`` as 10 Hz fixes, empty cells between), every channel under its column in its
unit, raw = (value_in_unit - offset) / scale, with +1 g added where ``gravity = "included"``.
A three-axis unit is written untilted: x the longitudinal acceleration (the speed's
derivative), y zero, z the vertical plus 1 g. The true road (``true_road_<input>_m``, SI)
follows, so anyone can score an estimate; a gap (NaN) is an empty cell. The measurement's
metadata are ``# key: value`` lines before the header (a CSV) or the header's properties
(MDF4), so the file names its vehicle.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv

from modelgen.errors import SpecError
from modelgen.io.atomic import atomic_open, check_writable
from modelgen.io.metadata import encode_metadata
from modelgen.world.logger_map import GRAVITY, SPEED_UNITS, TIME_UNITS, LoggerMap
from modelgen.world.measurement import Measurement

DEFAULT_START = "2026-01-01T00:00:00"
#: The rate (Hz) of the GPS fixes written for ``[position]`` (a receiver's 1-10 Hz).
GPS_RATE_HZ = 10.0


def logger_columns(meas: Measurement, lmap: LoggerMap, start_time: str = DEFAULT_START
                   ) -> tuple[dict[str, Any], dict[str, str]]:
    """The file's columns (header text -> values, time first; ISO 8601 time as text) and
    their unit texts."""
    t = meas.time
    out: dict[str, Any] = {}
    units: dict[str, str] = {}
    if lmap.time_unit == "iso8601":
        start = np.datetime64(start_time.rstrip("Z"), "ns")
        stamps = start + np.round(t * 1e9).astype("timedelta64[ns]")
        out[lmap.time_column] = [s + "Z" for s in np.datetime_as_string(stamps, unit="ns")]
    elif lmap.time_column != "master":
        out[lmap.time_column] = t / TIME_UNITS[lmap.time_unit]
        units[lmap.time_column] = lmap.time_unit
    if lmap.speed_column:
        out[lmap.speed_column] = meas.speed / SPEED_UNITS[lmap.speed_unit]
        units[lmap.speed_column] = lmap.speed_unit
    elif not lmap.lat_column:
        out["speed_mps"], out["distance_m"] = meas.speed, meas.distance
    if lmap.lat_column:
        if not {"lat_deg", "lon_deg"} <= set(meas.channels):
            raise SpecError("the sensor file maps [position] columns, but the drive has no GPS "
                            "track (simulate with --gps LAT,LON)")
        every = max(1, int(round(1.0 / (GPS_RATE_HZ * meas.dt))))
        for col, name in ((lmap.lat_column, "lat_deg"), (lmap.lon_column, "lon_deg")):
            fixes = np.full(t.size, np.nan)  # a receiver's fixes, empty cells between
            fixes[::every] = meas.channels[name][::every]
            out[col] = fixes
    for ch in lmap.channels:
        si = meas.channel(ch.name)
        if ch.three_axis:
            ax = np.gradient(meas.speed, t)
            for col, axis in zip(ch.columns, (ax, np.zeros_like(si), si + GRAVITY),
                                 strict=True):
                out[col] = ch.from_si(axis)
                units[col] = ch.unit
            continue
        if ch.acceleration and ch.gravity == "included":
            si = si + GRAVITY
        out[ch.columns[0]] = ch.from_si(si)
        units[ch.columns[0]] = ch.unit
    if meas.truth is not None:
        for j, name in enumerate(meas.truth.inputs):
            out.setdefault(f"true_road_{name}_m", meas.truth.u[:, j])
    return out, units


def _metadata(meas: Measurement) -> dict[str, str]:
    meta = {k: v for k, v in meas.metadata.items() if k not in ("source", "channels")}
    return encode_metadata({**meta, "vehicle": meas.vehicle, "sensors": meas.sensors})


def save_logger_file(path: str | os.PathLike[str], meas: Measurement, lmap: LoggerMap, *,
                     start_time: str = DEFAULT_START, force: bool = False) -> Path:
    """Write a measurement in a logger's layout (module doc), atomically.

    Parameters
    ----------
    path : path-like
        ``.csv`` or ``.mf4``.
    meas : Measurement
        SI channels (those the mapping names), speed, distance, the truth if simulated.
    lmap : LoggerMap
        The sensor file's mapping.
    start_time : str
        The first ISO 8601 stamp (UTC) when the time unit is ``iso8601``.
    force : bool
        Overwrite an existing file.
    """
    path = Path(path)
    check_writable(path, force)
    columns, units = logger_columns(meas, lmap, start_time)
    meta = _metadata(meas)
    suffix = path.suffix.lower()
    if suffix in (".mf4", ".mdf"):
        from modelgen.io.mdf import write_mdf_groups

        if lmap.time_unit == "iso8601":
            raise SpecError(f"{path}: an MDF4 file keeps its time in s; [time] unit = "
                            "\"iso8601\" is for a CSV")
        return write_mdf_groups(path, [(meas.time, columns)], meta, units=units, force=force)
    if suffix != ".csv":
        raise SpecError(f"{path}: unknown measurement format {suffix!r}; valid: .csv, .mf4")
    head = io.StringIO()
    writer = csv.writer(head, lineterminator="\n")
    for key, value in meta.items():
        head.write(f"# {key}: {value}\n")
    writer.writerow(list(columns))
    arrays = [pa.array(v) if isinstance(v, list) else
              pa.array(np.asarray(v, dtype=np.float64), from_pandas=True)  # NaN: empty cell
              for v in columns.values()]
    table = pa.table(arrays, names=[f"c{j}" for j in range(len(arrays))])
    sink = pa.BufferOutputStream()
    pa_csv.write_csv(table, sink, pa_csv.WriteOptions(include_header=False,
                                                      quoting_style="none"))
    with atomic_open(path, "w", force=force) as handle:
        handle.write(head.getvalue())
        handle.write(sink.getvalue().to_pybytes().decode("ascii"))
    return path
