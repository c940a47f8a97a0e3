"""Measurements as files (``.csv`` or ``.mf4``): the sensor channels, the drive, the truth.

A measurement file holds the sensor channels, ``speed_mps`` and ``distance_m``, and, when
simulated, the true road height under each tyre as ``true_road_<input>_m`` (ignored when
estimating, so anyone can score an estimate without modelgen). Its metadata say what was
measured and how: ``vehicle``, ``vehicle_file`` and ``vehicle_sha256`` (the vehicle file, for a
user's vehicle), ``params``, ``params_file`` and ``param_values`` (the truth's full parameter
values), ``sensors``, ``noise_sigma`` (per channel), ``scenario``, ``seed``, ``obstacles``.
Typed values (numbers, mappings) are JSON (:mod:`modelgen.io.metadata`). Formats:
docs/formats.md.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import DataError, SpecError
from modelgen.io.csv import read_measurement_csv, write_measurement_csv
from modelgen.io.mdf import read_measurement_mdf, write_measurement_mdf
from modelgen.io.metadata import decode_metadata, encode_metadata
from modelgen.world.measurement import Measurement

TRUE_ROAD = "true_road_{}_m"


def _writer(path: Path) -> Any:
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return write_measurement_csv
    if suffix in (".mf4", ".mdf"):
        return write_measurement_mdf
    raise SpecError(f"{path}: unknown measurement format {suffix!r}; valid: .csv, .mf4")


def save_measurement(path: str | os.PathLike[str], meas: Measurement, *,
                     force: bool = False) -> Path:
    """Write a measurement (and its true road, if simulated) atomically."""
    path = Path(path)
    channels = dict(meas.channels)
    channels["speed_mps"] = meas.speed
    channels["distance_m"] = meas.distance
    if meas.truth is not None:
        for j, name in enumerate(meas.truth.inputs):
            channels[TRUE_ROAD.format(name)] = meas.truth.u[:, j]
    # "source" is where a loaded measurement came from, not part of what it is.
    meta = {k: v for k, v in meas.metadata.items() if k != "source"}
    meta = encode_metadata({**meta, "vehicle": meas.vehicle, "sensors": meas.sensors})
    return _writer(path)(path, meas.time, channels, meta, force=force)


def load_measurement(path: str | os.PathLike[str], vehicle: str | None = None,
                     speed_kmh: float | None = None) -> Measurement:
    """Read a measurement file; the vehicle comes from ``vehicle`` or the file's metadata.

    ``speed_kmh`` (km/h, > 0) states a constant speed: it replaces the file's ``speed_mps`` and
    ``distance_m`` (a recording without them), the distance then being speed times time; the
    metadata record it as ``speed_kmh`` and ``speed_source: constant``.

    Raises
    ------
    DataError
        Naming the file: unreadable, no vehicle, no speed/distance, a time base that is not
        uniform or increasing, NaN runs.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such measurement file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        table = read_measurement_csv(path)
    elif suffix in (".mf4", ".mdf"):
        table = read_measurement_mdf(path)
    else:
        raise DataError(f"{path}: unknown measurement format {suffix!r}; valid: .csv, .mf4")
    meas = _measurement(path, table, vehicle, speed_kmh)
    _check_rate(path, meas.metadata, meas.dt)
    return meas


def iter_measurement(path: str | os.PathLike[str], vehicle: str | None = None,
                     speed_kmh: float | None = None, chunk_rows: int = 60_000
                     ) -> Iterator[Measurement]:
    """A measurement CSV as consecutive pieces of ``chunk_rows`` samples, one in memory at a
    time: concatenated, the pieces are :func:`load_measurement`'s arrays bit for bit (the
    distance from the speed is accumulated across pieces in the same order).

    Raises
    ------
    DataError
        As :func:`load_measurement`; also for an MDF4 file or a file with distance_m but no
        speed_mps (its speed is a central difference over the whole record): load those whole.
    """
    from modelgen.io.csv import iter_measurement_csv

    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such measurement file")
    if path.suffix.lower() != ".csv":
        raise DataError(f"{path}: only CSV measurements are read in pieces; load it whole")
    previous: tuple[float, float, float] | None = None
    t0 = None
    for k, table in enumerate(iter_measurement_csv(path, chunk_rows)):
        if k == 0:
            t0 = float(table.time[0])
            if speed_kmh is None and "speed_mps" not in table.columns:
                raise DataError(f"{path}: distance_m without speed_mps: the speed is a "
                                "difference over the whole record; load it whole")
        meas = _measurement(path, table, vehicle, speed_kmh, previous, t0)
        if k == 0:
            _check_rate(path, meas.metadata, meas.dt)
        previous = (float(meas.time[-1]), float(meas.distance[-1]), float(meas.speed[-1]))
        yield meas


def _measurement(path: Path, table: Any, vehicle: str | None, speed_kmh: float | None,
                 previous: tuple[float, float, float] | None = None,
                 t0: float | None = None) -> Measurement:
    """A Measurement from a table; for a piece after the first, ``previous`` (time, distance
    and speed of the sample before) continues the distance integrated from the speed and
    ``t0`` (the drive's first time) the distance of a constant speed."""
    columns = dict(table.columns)
    meta: dict[str, Any] = decode_metadata(table.metadata)
    vehicle = vehicle or meta.get("vehicle")
    if not vehicle:
        raise DataError(f"{path}: no vehicle in the file's metadata; pass --vehicle")
    if speed_kmh is not None:
        if not (isinstance(speed_kmh, int | float) and np.isfinite(speed_kmh) and speed_kmh > 0):
            raise DataError(f"{path}: a constant speed must be > 0 km/h, got {speed_kmh!r}")
        columns.pop("speed_mps", None)
        columns.pop("distance_m", None)
        speed = np.full(table.time.size, speed_kmh / 3.6)
        start = table.time[0] if t0 is None else t0
        distance = (table.time - start) * speed_kmh / 3.6
        meta.update(speed_kmh=float(speed_kmh), speed_source="constant")
    elif "speed_mps" in columns:
        speed = columns.pop("speed_mps")
        distance = columns.pop("distance_m", None)
        if distance is None:
            distance = _distance(table.time, speed, previous)
    elif "distance_m" in columns:
        distance = columns.pop("distance_m")
        speed = np.gradient(distance, table.time)
    else:
        raise DataError(f"{path}: neither speed_mps nor distance_m; a measurement needs one, "
                        "or state a constant speed (--speed KMH)")
    for name in [c for c in columns if c.startswith("true_road_")]:
        columns.pop(name)
    meta["source"] = str(path)
    meas = Measurement(str(vehicle), str(meta.get("sensors", "file")), table.time, distance,
                       speed, columns, None, meta)
    try:
        meas.validate(gaps=True)  # NaN runs are gaps: the estimators bridge them
    except DataError as exc:
        raise DataError(f"{path}: {exc}") from None
    return meas


def _distance(time: np.ndarray, speed: np.ndarray,
              previous: tuple[float, float, float] | None) -> np.ndarray:
    """The trapezoid integral of the speed from 0 at the drive's start, continued from the
    previous piece's last sample (the same sums in the same order as over the whole)."""
    if previous is None:
        steps = np.diff(time) * (speed[1:] + speed[:-1]) / 2
        return np.concatenate([[0.0], np.cumsum(steps)])
    t, d, v = previous
    tt, vv = np.concatenate([[t], time]), np.concatenate([[v], speed])
    steps = np.diff(tt) * (vv[1:] + vv[:-1]) / 2
    return np.cumsum(np.concatenate([[d], steps]))[1:]


def _check_rate(path: Path, meta: dict[str, Any], dt: float) -> None:
    """A stated sample rate (metadata ``rate_hz`` or ``sample_rate_hz``) must match the time."""
    for key in ("rate_hz", "sample_rate_hz"):
        if key not in meta:
            continue
        try:
            stated = float(meta[key])
        except (TypeError, ValueError):
            raise DataError(f"{path}: metadata {key} = {meta[key]!r} is not a number") from None
        if not abs(stated * dt - 1.0) <= 1e-6:
            raise DataError(f"{path}: metadata {key} = {stated:g} Hz disagrees with the time "
                            f"column's {1.0 / dt:.9g} Hz; fix the metadata or the time column")


def true_road(path: str | os.PathLike[str], inputs: tuple[str, ...]) -> np.ndarray | None:
    """The ``true_road_<input>_m`` columns of a simulated measurement CSV (N, n_u), or None."""
    columns = read_measurement_csv(path).columns
    names = [TRUE_ROAD.format(n) for n in inputs]
    if not all(n in columns for n in names):
        return None
    return np.column_stack([columns[n] for n in names])
