"""Speed and distance of a recording, and its standstill recorded.

The sources, in order: a constant speed (``--speed``), the sensor file's ``[speed]`` column in
its unit, the file's ``speed_mps`` (and ``distance_m``) or ``distance_m`` columns, the
``[position]`` GPS columns (:func:`modelgen.world.gps_speed.speed_from_positions`); without
any, the loader says what to add. The distance of a speed is its trapezoid integral from 0.
Standstill stretches are recorded; the estimates mark them not valid
(:mod:`modelgen.world.standstill`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from modelgen.errors import DataError
from modelgen.world.logger_map import SPEED_UNITS, LoggerMap
from modelgen.world.measurement import Measurement


def travel(tb: Any, lmap: LoggerMap, speed_kmh: float | None, where: str
            ) -> tuple[np.ndarray, np.ndarray, str, dict[str, Any]]:
    """Speed and distance on a recording's time base (module doc).

    Parameters
    ----------
    tb : TimeBase
        The columns on the base (:func:`modelgen.world.time_base.unify`).
    lmap : LoggerMap
    speed_kmh : float or None
        A constant speed (km/h), first in the order.
    where : str
        The file, for messages.

    Returns
    -------
    speed : (N,) m/s
    distance : (N,) m
    source : str
        ``constant``, ``column`` or ``gps``.
    record : dict
        What the source records (``gps``: the positions' method).
    """
    from modelgen.world.measurement_files import _distance

    t = tb.time
    if speed_kmh is not None:
        if not (isinstance(speed_kmh, int | float) and np.isfinite(speed_kmh) and speed_kmh > 0):
            raise DataError(f"{where}--speed must be > 0 km/h, got {speed_kmh!r}")
        v = np.full(t.size, speed_kmh / 3.6)
        return v, (t - t[0]) * (speed_kmh / 3.6), "constant", {}
    if lmap.speed_column:
        v = tb.values[lmap.speed_column] * SPEED_UNITS[lmap.speed_unit]
        return finite_speed(v, lmap.speed_column, where), _distance(t, v, None), "column", {}
    if "speed_mps" in tb.values:
        v = finite_speed(tb.values["speed_mps"], "speed_mps", where)
        d = tb.values.get("distance_m")
        return v, _distance(t, v, None) if d is None else d, "column", {}
    if "distance_m" in tb.values:
        d = tb.values["distance_m"]
        return np.gradient(d, t), d, "column", {}
    if lmap.lat_column:
        from modelgen.world.gps_speed import speed_from_positions

        try:
            v, d, info = speed_from_positions(t, tb.values[lmap.lat_column],
                                              tb.values[lmap.lon_column],
                                              columns=(lmap.lat_column, lmap.lon_column))
        except DataError as exc:
            raise DataError(f"{where}{exc}") from None
        return np.asarray(v, dtype=np.float64), np.asarray(d, dtype=np.float64), "gps", \
            {"gps": dict(info)}
    raise DataError(f"{where}no speed: the sensor file names no [speed] column (nor "
                    "[position] lat/lon) and the file has no speed_mps/distance_m; add one, or "
                    "state a constant speed (--speed KMH)")


def finite_speed(v: np.ndarray, column: str, where: str) -> np.ndarray:
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise DataError(f"{where}the speed column {column!r} has no value at sample "
                        f"{int(bad[0])}; fill it or state a constant speed (--speed KMH)")
    return v


def cut_standstill(meas: Measurement, record: dict[str, Any], where: str) -> Measurement:
    """The measurement with its standstill stretches recorded (the estimates mark them not
    valid, :mod:`modelgen.world.standstill`), also in ``record`` (its ``recording``)."""
    from modelgen.world.standstill import mark_standstill

    try:
        meas, stood = mark_standstill(meas)
    except DataError as exc:
        raise DataError(f"{where}{exc}") from None
    if stood.get("intervals"):
        record["standstill"] = stood
    meas.metadata["recording"] = record
    return meas
