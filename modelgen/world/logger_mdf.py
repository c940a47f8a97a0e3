"""A logger's MDF4 file through a sensor file's mapping: channels by name, in any groups.

Each mapped channel keeps its own group's time stamps (the group's master, in s, or, with
``[time] column = "NAME"``, that channel of the same group in the ``[time]`` unit); the groups'
rates are brought onto one base by :mod:`modelgen.world.time_base`. asammdf is imported lazily
(it is slow).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import DataError, ModelgenError

#: Unit texts MDF4 writers use, as the sensor file's unit names.
UNIT_SPELLINGS = {"m/s²": "m/s^2", "m/s2": "m/s^2", "m/s/s": "m/s^2", "°": "deg",
                  "°/s": "deg/s", "rad/s²": "rad/s^2", "°/s²": "deg/s^2", "kph": "km/h",
                  "kmh": "km/h", "km/hr": "km/h", "sec": "s"}


def unit_name(text: str) -> str:
    """An MDF channel's unit text in the sensor file's spelling (as is when unknown)."""
    norm = text.strip().replace(" ", "")
    return UNIT_SPELLINGS.get(norm, UNIT_SPELLINGS.get(norm.lower(), norm))


def _open(path: str | os.PathLike[str]) -> Any:
    from asammdf import MDF

    try:
        return MDF(path)
    except Exception as exc:  # asammdf raises many types for unreadable files
        raise DataError(f"{path}: cannot be read as MDF: {exc}") from None


def _properties(comment: str) -> dict[str, str]:
    try:
        return {e.get("name", ""): e.text or "" for e in ET.fromstring(comment).iter("e")}
    except ET.ParseError:
        return {}  # a plain-text comment carries no metadata


def _places(mdf: Any) -> dict[str, list[tuple[int, int]]]:
    masters = {(g, i) for g, i in mdf.masters_db.items()}
    return {n: [tuple(e) for e in es if tuple(e) not in masters]
            for n, es in mdf.channels_db.items()}


def mdf_metadata(path: str | os.PathLike[str]) -> dict[str, str]:
    """The header comment's ``common_properties`` of an MDF file (empty if none)."""
    mdf = _open(path)
    try:
        return _properties(mdf.header.comment or "")
    finally:
        mdf.close()


def mdf_channel_names(path: str | os.PathLike[str]) -> list[str]:
    """Every non-master channel name of an MDF file."""
    mdf = _open(path)
    try:
        return sorted(n for n, e in _places(mdf).items() if e)
    finally:
        mdf.close()


def read_logger_mdf(path: str | os.PathLike[str], lmap: Any, optional: Sequence[str],
                    time_factor: float
                    ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, str],
                               list[str], dict[str, str]]:
    """The mapped channels of an MDF file as (stamps s, values) series, the header's metadata,
    the file's channel names and each mapped channel's unit text.

    Raises
    ------
    DataError
        A mapped channel missing (listing the file's channels) or in several groups, a time
        channel in another group than a channel, an unreadable file.
    """
    from modelgen.io.logger_csv import missing_columns_error

    where = f"{Path(path)}: "
    if lmap.time_unit == "iso8601":
        raise DataError(f"{where}[time] unit = \"iso8601\" is for date-time text in a CSV; an "
                        "MDF4 time base is in s (column = \"master\")")
    mdf = _open(path)
    try:
        places = _places(mdf)
        names = sorted(n for n, e in places.items() if e)
        wanted = [c for c in lmap.columns() if c != "master" and c != lmap.time_column]
        wanted += [c for c in optional if places.get(c)]
        missing = [c for c in [*wanted, lmap.time_column]
                   if c != "master" and not places.get(c)]
        if missing:
            raise missing_columns_error(where, missing, names)
        twice = [c for c in wanted if len(places[c]) > 1]
        if twice:
            raise DataError(f"{where}channel(s) {twice} are in several groups; the sensor file "
                            "cannot tell which is meant")
        own_time = None
        if lmap.time_column != "master":
            g, i = places[lmap.time_column][0]
            own_time = (g, np.asarray(mdf.get(lmap.time_column, group=g, index=i).samples,
                                      dtype=np.float64) * time_factor)
        series, units = {}, {}
        for c in wanted:
            g, i = places[c][0]
            sig = mdf.get(c, group=g, index=i)
            t = np.asarray(sig.timestamps, dtype=np.float64) * time_factor
            if own_time is not None:
                if g != own_time[0]:
                    raise DataError(f"{where}channel {c!r} is in group {g}, the time channel "
                                    f"{lmap.time_column!r} in group {own_time[0]}; use "
                                    "[time] column = \"master\" (each group's time base)")
                t = own_time[1]
            series[c] = (t, np.asarray(sig.samples, dtype=np.float64))
            units[c] = sig.unit if isinstance(sig.unit, str) else ""
        meta = _properties(mdf.header.comment or "")
    except ModelgenError:
        raise
    except Exception as exc:  # a damaged file: asammdf fails in many ways
        raise DataError(f"{where}cannot be read as MDF: {type(exc).__name__}: "
                        f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
    finally:
        mdf.close()
    return series, meta, names, units
