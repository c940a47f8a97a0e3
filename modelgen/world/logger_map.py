"""How a sensor file maps a logger's file: its time, speed and position columns, and per channel
the column(s), unit, scale, offset and gravity (the agreed schema, docs/sensors.md).

The mapping is pure data parsed from the sensor file's tables; reading a file through it is
:mod:`modelgen.world.recording`, writing a file in the logger's layout is
:mod:`modelgen.world.logger_files`. Raw values become SI as
``si = (raw * scale + offset) * UNITS[unit]`` (then, for an acceleration whose reading
includes gravity, minus :data:`GRAVITY`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modelgen.errors import SpecError

#: Standard gravity (m/s^2), the SI value of the unit ``g``.
GRAVITY = 9.80665
#: SI factor of each channel unit and the SI unit it converts to.
UNITS: dict[str, tuple[float, str]] = {
    "m": (1.0, "m"), "mm": (1e-3, "m"), "m/s": (1.0, "m/s"), "mm/s": (1e-3, "m/s"),
    "m/s^2": (1.0, "m/s^2"), "g": (GRAVITY, "m/s^2"), "rad": (1.0, "rad"),
    "deg": (np.pi / 180.0, "rad"), "rad/s": (1.0, "rad/s"), "deg/s": (np.pi / 180.0, "rad/s"),
    "rad/s^2": (1.0, "rad/s^2"), "deg/s^2": (np.pi / 180.0, "rad/s^2"),
}
#: SI factor of each time unit (``iso8601``: date-time text, read as seconds from the first).
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "iso8601": 1.0}
#: SI factor of each speed unit.
SPEED_UNITS = {"m/s": 1.0, "km/h": 1.0 / 3.6, "mph": 0.44704}
#: Keys a [[channel]] table may carry for the mapping (the rest is modelgen's channel).
CHANNEL_KEYS = ("column", "columns", "unit", "scale", "offset", "gravity")
TABLES = ("time", "speed", "position")
GRAVITY_MODES = ("removed", "included")
DEFAULT_TIME_COLUMN = "time_s"


@dataclass(frozen=True)
class ChannelMap:
    """Where one channel is in the logger's file and how its raw values become SI.

    Attributes
    ----------
    name : str
        modelgen's channel name (the Measurement's key).
    columns : tuple of str
        The file's column (one; three for ``acceleration3``: x, y, z of the unit).
    unit : str
        A key of :data:`UNITS` (the SI unit of the channel when the table gives none; ``""``:
        the values are SI as written, a modelgen-format column).
    scale, offset : float
        ``value_in_unit = raw * scale + offset``.
    gravity : str
        ``"removed"`` or ``"included"`` (acceleration only; a three-axis unit: included).
    three_axis : bool
        The channel is the vertical of a three-axis unit (``kind = "acceleration3"``).
    si_unit : str
        The SI unit the channel's kind needs.
    """

    name: str
    columns: tuple[str, ...]
    unit: str
    scale: float = 1.0
    offset: float = 0.0
    gravity: str = "removed"
    three_axis: bool = False
    si_unit: str = ""

    @property
    def acceleration(self) -> bool:
        """Whether the channel is a translational acceleration (gravity applies)."""
        return self.si_unit == "m/s^2"

    @property
    def factor(self) -> float:
        """The SI value of one unit."""
        return UNITS[self.unit][0] if self.unit else 1.0

    def to_si(self, raw: np.ndarray) -> np.ndarray:
        """Raw values (any shape) in SI, gravity not yet removed."""
        return (raw * self.scale + self.offset) * self.factor

    def from_si(self, si: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`to_si`: SI values as the logger writes them."""
        return (si / self.factor - self.offset) / self.scale


@dataclass(frozen=True)
class LoggerMap:
    """A sensor file's mapping of a logger's file (module doc).

    Attributes
    ----------
    time_column, time_unit : str
    tolerance_s : float or None
        Stamps within this of a uniform grid count as uniform (None: 0.5 us + 0.1 % of the
        step).
    speed_column, speed_unit : str or None
    lat_column, lon_column : str or None
    channels : tuple of ChannelMap
    explicit : bool
        Whether the file maps anything (a [time], [speed], [position] table or a channel
        ``column``); a suite without is read as a modelgen-format file.
    """

    time_column: str = DEFAULT_TIME_COLUMN
    time_unit: str = "s"
    tolerance_s: float | None = None
    speed_column: str | None = None
    speed_unit: str = "m/s"
    lat_column: str | None = None
    lon_column: str | None = None
    channels: tuple[ChannelMap, ...] = field(default_factory=tuple)
    explicit: bool = False

    def columns(self) -> list[str]:
        """Every file column the mapping reads (time first), in order, once each."""
        names = [self.time_column, self.speed_column, self.lat_column, self.lon_column]
        names += [c for ch in self.channels for c in ch.columns]
        return list(dict.fromkeys(n for n in names if n))

    def description(self) -> dict[str, Any]:
        """The mapping as plain data (what a measurement's metadata record)."""
        out: dict[str, Any] = {"time": {"column": self.time_column, "unit": self.time_unit}}
        if self.tolerance_s is not None:
            out["time"]["tolerance_s"] = self.tolerance_s
        if self.speed_column:
            out["speed"] = {"column": self.speed_column, "unit": self.speed_unit}
        if self.lat_column:
            out["position"] = {"lat": self.lat_column, "lon": self.lon_column}
        out["channels"] = {c.name: {"columns": list(c.columns), "unit": c.unit,
                                    "scale": c.scale, "offset": c.offset,
                                    **({"gravity": c.gravity} if c.acceleration else {})}
                           for c in self.channels}
        return out


def _text(value: object, key: str, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise SpecError(f"{where}: {key} must be a column's header text, got {value!r}")
    return value


def _choice(value: object, key: str, valid: Sequence[str], where: str) -> str:
    if value not in valid:
        raise SpecError(f"{where}: {key} must be one of {', '.join(valid)}, got {value!r}")
    return str(value)


def _table(data: Mapping[str, Any], name: str, keys: Sequence[str], where: str
           ) -> Mapping[str, Any] | None:
    table = data.get(name)
    if table is None:
        return None
    if not isinstance(table, Mapping):
        raise SpecError(f"{where}: [{name}] must be a table ({', '.join(keys)})")
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise SpecError(f"{where}: [{name}] has unknown key(s) {unknown}; valid: "
                        f"{', '.join(keys)}")
    return table


def _si_unit(channel: Any, coordinate_units: Mapping[str, str]) -> str:
    """The SI unit a channel (modelgen.world.sensors.Channel) measures in."""
    if channel.kind in ("deflection", "laser"):
        return "m"
    if channel.kind == "acceleration" and channel.at is not None:
        return "m/s^2"
    unit = coordinate_units[channel.of]
    return {"displacement": unit, "rate": f"{unit}/s", "acceleration": f"{unit}/s^2"}[
        channel.kind]


def _channel_map(table: Mapping[str, Any], channel: Any, si_unit: str, where: str
                 ) -> ChannelMap:
    three = table.get("kind") == "acceleration3"
    if three:
        cols = table.get("columns")
        if (not isinstance(cols, list | tuple) or len(cols) != 3
                or not all(isinstance(c, str) and c.strip() for c in cols)):
            raise SpecError(f"{where}: a kind = \"acceleration3\" channel names its three "
                            f"columns, columns = [\"X\", \"Y\", \"Z\"], got {cols!r}")
        if "column" in table:
            raise SpecError(f"{where}: a three-axis channel takes columns = [x, y, z], not "
                            "column")
        columns = tuple(cols)
    else:
        if "columns" in table:
            raise SpecError(f"{where}: columns = [x, y, z] is for kind = \"acceleration3\"; "
                            "a channel of one column takes column = \"...\"")
        columns = (_text(table.get("column", channel.name), "column", where),)
    valid = [u for u, (_, si) in UNITS.items() if si == si_unit]
    unit = table.get("unit")
    if unit is None:
        unit = si_unit
    elif unit not in valid:
        raise SpecError(f"{where}: unit {unit!r} does not measure a {channel.kind} in "
                        f"{si_unit}; valid: {', '.join(valid)}")
    numbers = {}
    for key, default in (("scale", 1.0), ("offset", 0.0)):
        value = table.get(key, default)
        if (isinstance(value, bool) or not isinstance(value, int | float)
                or not np.isfinite(value) or (key == "scale" and value == 0)):
            raise SpecError(f"{where}: {key} must be a finite number"
                            f"{' other than 0' if key == 'scale' else ''}, got {value!r}")
        numbers[key] = float(value)
    gravity = table.get("gravity")
    if gravity is not None and si_unit != "m/s^2":
        raise SpecError(f"{where}: gravity applies to an acceleration in m/s^2, not to a "
                        f"{channel.kind} in {si_unit}")
    if three:
        if gravity not in (None, "included"):
            raise SpecError(f"{where}: a three-axis unit's reading always includes gravity; "
                            f"drop gravity = {gravity!r}")
        gravity = "included"
    gravity = _choice(gravity or "removed", "gravity", GRAVITY_MODES, where)
    return ChannelMap(channel.name, columns, str(unit), numbers["scale"], numbers["offset"],
                      gravity, three, si_unit)


def parse_logger_map(data: Mapping[str, Any], tables: Sequence[Mapping[str, Any]],
                     channels: Sequence[Any], coordinate_units: Mapping[str, str],
                     where: str) -> LoggerMap:
    """The mapping of a sensor file.

    Parameters
    ----------
    data : mapping
        The whole sensor file (its ``[time]``, ``[speed]``, ``[position]`` tables).
    tables : sequence of mapping
        The ``[[channel]]`` tables, ``for_each`` expanded, in the order of ``channels``.
    channels : sequence of Channel
        The checked channels (:func:`modelgen.world.sensors.make_channel`) of those tables.
    coordinate_units : mapping
        Coordinate name -> ``"m"`` or ``"rad"`` (the vehicle's).
    where : str
        The file, for messages.

    Raises
    ------
    SpecError
        Naming the file, table and key at fault and what would be valid.
    """
    time = _table(data, "time", ("column", "unit", "tolerance_s"), where) or {}
    speed = _table(data, "speed", ("column", "unit"), where)
    position = _table(data, "position", ("lat", "lon"), where)
    tolerance = time.get("tolerance_s")
    if tolerance is not None and (isinstance(tolerance, bool)
                                  or not isinstance(tolerance, int | float)
                                  or not (np.isfinite(tolerance) and tolerance >= 0)):
        raise SpecError(f"{where}: [time] tolerance_s must be a number >= 0 (s), got "
                        f"{tolerance!r}")
    maps = tuple(_channel_map(t, c, _si_unit(c, coordinate_units), f"{where} channel {i}")
                 for i, (t, c) in enumerate(zip(tables, channels, strict=True)))
    explicit = bool(data.get("time") or speed or position
                    or any(k in t for t in tables for k in CHANNEL_KEYS))
    return LoggerMap(
        _text(time.get("column", DEFAULT_TIME_COLUMN), "[time] column", where),
        _choice(time.get("unit", "s"), "[time] unit", tuple(TIME_UNITS), where),
        None if tolerance is None else float(tolerance),
        None if speed is None else _text(speed.get("column"), "[speed] column", where),
        "m/s" if speed is None else _choice(speed.get("unit", "m/s"), "[speed] unit",
                                            tuple(SPEED_UNITS), where),
        None if position is None else _text(position.get("lat"), "[position] lat", where),
        None if position is None else _text(position.get("lon"), "[position] lon", where),
        maps, explicit)
