"""Measurements as ASAM MDF4 (``.mf4``) through :mod:`asammdf` (imported lazily: it is slow).

Writing stores each time base as one channel group (float64 samples and timestamps, channel
names as in the CSV schema, the SI unit in the channel's unit field) and the metadata as
``common_properties`` of the file header comment. Reading maps channels by name, or through a
mapping (a dict or a TOML file)::

    [channels]
    z_body_m = "BodyHeight"                                  # same unit, just renamed
    acc_body_z_mps2 = { name = "AccZ", factor = 9.80665 }    # SI = raw * factor + offset
    speed_mps = { name = "VehSpd", factor = 0.2777777777777778 }

Channels on different time bases (multi-rate groups) are resampled onto one uniform grid at
``rate_hz`` over the interval all channels cover: a channel sampled faster than ``rate_hz`` is
first low-pass filtered (zero-phase 8th-order Butterworth, forward and backward, cut-off 0.4 *
``rate_hz``, i.e. 80 % of the new Nyquist frequency; the ends padded by odd extension over 12
cut-off periods) unless ``antialias=False``; then every channel is linearly interpolated onto the
grid. Linear interpolation itself is not anti-aliased. The filter's start-up transient spans about
8 cut-off periods (8 / (0.4 * rate_hz)) at each end of a filtered channel; there the error can
reach a few per cent of the high-frequency content being removed.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import DataError, ModelgenError, SpecError
from modelgen.io.atomic import atomic_path, check_writable
from modelgen.io.csv import (
    TIME_COLUMN,
    UNIT_SUFFIXES,
    Table,
    _check_schema,
    _check_values,
    split_unit,
)
from modelgen.io.toml_file import read_toml

__all__ = ["load_mapping", "read_measurement_mdf", "write_mdf_groups", "write_measurement_mdf"]

_MAPPING_KEYS = {"name", "factor", "offset"}
ChannelMap = dict[str, tuple[str, float, float]]  # target column -> (source, factor, offset)


def _si_unit(name: str) -> str:
    try:
        return UNIT_SUFFIXES[split_unit(name)[1]]
    except DataError:
        return ""


def write_mdf_groups(path: str | os.PathLike[str],
                     groups: Sequence[tuple[np.ndarray, Mapping[str, np.ndarray]]],
                     metadata: Mapping[str, object] | None = None, *,
                     units: Mapping[str, str] | None = None, force: bool = False) -> Path:
    """Write channel groups, each with its own time base, to an MDF4 file atomically.

    Parameters
    ----------
    path : path-like
        Output ``.mf4`` file; an existing file is refused unless ``force``.
    groups : sequence of (time, channels)
        ``time`` shape (n_g,) [s] strictly increasing; ``channels`` name -> shape (n_g,) array.
        Names are free here (any unique non-empty string).
    metadata : mapping, optional
        Written as header ``common_properties`` (values through ``str``).
    units : mapping of str to str, optional
        Unit text per channel; default the SI unit of a known suffix, else empty.
    force : bool, optional
        Overwrite an existing file.
    """
    from asammdf import MDF, Signal

    check_writable(path, force)  # fail before building the file in memory
    seen: set[str] = set()
    mdf = MDF(version="4.10")
    try:
        for k, (time, channels) in enumerate(groups):
            t = np.asarray(time, dtype=np.float64)
            if t.ndim != 1 or t.size < 1 or np.any(np.diff(t) <= 0) or not np.isfinite(t).all():
                raise DataError(f"{path}: group {k}: time must be 1-D, finite and strictly "
                                "increasing")
            signals = []
            for name, values in channels.items():
                x = np.asarray(values, dtype=np.float64)
                if not name or name in seen or x.shape != t.shape:
                    raise DataError(f"{path}: group {k}: channel {name!r} is empty, repeated or "
                                    f"has shape {x.shape} instead of {t.shape}")
                seen.add(name)
                unit = (units or {}).get(name, _si_unit(name))
                signals.append(Signal(x, t, name=name, unit=unit))
            mdf.append(signals, comment=f"modelgen group {k}")
        root = ET.Element("HDcomment")
        ET.SubElement(root, "TX").text = "modelgen measurement"
        props = ET.SubElement(root, "common_properties")
        for key, value in (metadata or {}).items():
            ET.SubElement(props, "e", name=str(key)).text = str(value)
        mdf.header.comment = ET.tostring(root, encoding="unicode")
        with atomic_path(path, force=force) as tmp:
            mdf.save(tmp, overwrite=True)
    finally:
        mdf.close()
    return Path(path)


def write_measurement_mdf(path: str | os.PathLike[str], time: np.ndarray,
                          channels: Mapping[str, np.ndarray],
                          metadata: Mapping[str, object] | None = None, *,
                          force: bool = False) -> Path:
    """Write a measurement (CSV schema: ``<channel>_<unit>`` names, SI values) as one group.

    Parameters are those of :func:`modelgen.io.csv.write_measurement_csv`.
    """
    _check_schema([TIME_COLUMN, *channels], f"{path}: ", travel=True)
    return write_mdf_groups(path, [(time, channels)], metadata, force=force)


def load_mapping(source: str | os.PathLike[str] | Mapping[str, Any]) -> ChannelMap:
    """Parse a channel mapping: target column -> (source channel, factor, offset).

    ``source`` is a TOML file or an already parsed mapping with a ``channels`` table (or the
    ``channels`` table itself). Targets must carry a known unit suffix.

    Raises
    ------
    SpecError
        Unreadable TOML, unknown keys, wrong types, bad target names; names file and key.
    """
    where = ""
    if isinstance(source, Mapping):
        doc: Mapping[str, Any] = source
    else:
        where = f"{source}: "
        doc = read_toml(source, "channel mapping file")
    if "channels" in doc or where:
        table = doc.get("channels") if set(doc) == {"channels"} else None
    else:
        table = doc  # the [channels] table itself
    if not isinstance(table, Mapping):
        raise SpecError(f"{where}a mapping has exactly one table, [channels] (found keys "
                        f"{sorted(doc)})")
    out = {}
    for target, spec in table.items():
        try:
            split_unit(target)
        except DataError as exc:
            raise SpecError(f"{where}[channels] {exc}") from None
        if isinstance(spec, str):
            spec = {"name": spec}
        if (not isinstance(spec, Mapping) or not isinstance(spec.get("name"), str)
                or not set(spec) <= _MAPPING_KEYS
                or not all(_is_number(spec.get(k, 1.0)) for k in ("factor", "offset"))):
            raise SpecError(f"{where}[channels] {target}: expected a source channel name or "
                            "{ name = \"...\", factor = number, offset = number }")
        out[target] = (spec["name"], float(spec.get("factor", 1.0)), float(spec.get("offset", 0.0)))
    return out


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _unit_matches(unit: str, suffix: str) -> bool:
    norm = unit.replace(" ", "").replace("²", "^2").replace("³", "^3")
    si = UNIT_SUFFIXES[suffix].replace(" ", "").split("(")[0]
    return not norm or norm in {suffix, si, si.replace("^", "")}


def _resample(where: str, t: np.ndarray, x: np.ndarray, grid: np.ndarray, rate: float,
              antialias: bool, name: str) -> np.ndarray:
    dt = np.diff(t)
    step = float(np.median(dt))
    if antialias and 1.0 / step > rate * (1 + 1e-9):
        if np.max(np.abs(dt - step)) > 1e-3 * step:
            raise DataError(f"{where}channel {name!r} has a non-uniform time base; it cannot be "
                            "low-pass filtered before downsampling (pass antialias=False)")
        from scipy.signal import butter, sosfiltfilt

        sos = butter(8, 0.4 * rate, fs=1.0 / step, output="sos")
        pad = min(x.size - 1, int(np.ceil(12 / (0.4 * rate * step))))  # 12 cut-off periods
        try:
            x = sosfiltfilt(sos, x, padlen=pad)
        except ValueError as exc:
            raise DataError(f"{where}channel {name!r} is too short to filter: {exc}") from None
    return np.interp(grid, t, x)


def read_measurement_mdf(path: str | os.PathLike[str], *,
                         mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
                         rate_hz: float | None = None, antialias: bool = True) -> Table:
    """Read a measurement from an MDF file, optionally renaming, scaling and resampling.

    Parameters
    ----------
    path : path-like
        The ``.mf4`` (or other MDF) file.
    mapping : path-like or mapping, optional
        See :func:`load_mapping`. Default: every channel whose name has a known unit suffix.
    rate_hz : float, optional
        Resample every channel onto a uniform grid at this rate [Hz] (required when the channels
        do not share one time base). See the module docstring for the method.
    antialias : bool, optional
        Low-pass filter channels that are downsampled (default True).

    Returns
    -------
    Table
        ``time`` (n,) [s], ``columns`` (SI, CSV names), ``metadata`` from the header.

    Raises
    ------
    DataError
        Missing, ambiguous or unit-mismatched channels, different time bases without
        ``rate_hz``, non-finite values, or an unreadable file.
    """
    from asammdf import MDF

    where = f"{path}: "
    if rate_hz is not None and not rate_hz > 0:
        raise SpecError(f"{where}rate_hz must be > 0, not {rate_hz}")
    wanted = load_mapping(mapping) if mapping is not None else None
    try:
        mdf = MDF(path)
    except Exception as exc:  # asammdf raises many types for unreadable files
        raise DataError(f"{where}cannot be read as MDF: {exc}") from None
    try:
        masters = {(g, i) for g, i in mdf.masters_db.items()}
        places = {n: [e for e in es if tuple(e) not in masters] for n, es in
                  mdf.channels_db.items()}
        if wanted is None:
            wanted = {}
            for name, entries in places.items():
                try:
                    split_unit(name)
                except DataError:
                    continue
                if entries and name != TIME_COLUMN:
                    wanted[name] = (name, 1.0, 0.0)
        if not wanted:
            # a logger's channels (AccZ in g, ...): without a mapping nothing is read, and an
            # empty read must not reach the time base below (an IndexError, not a message)
            raise DataError(f"{where}no channel has a known unit suffix (e.g. _m, _mps2); "
                            f"channels: {', '.join(sorted(n for n, e in places.items() if e))}; "
                            "map them with a sensor file (--sensors)")
        series = {}
        for target, (source, factor, offset) in wanted.items():
            entries = places.get(source, [])
            if len(entries) != 1:
                state = "missing" if not entries else f"in {len(entries)} groups (ambiguous)"
                raise DataError(f"{where}channel {source!r} (for {target}) is {state}; channels: "
                                f"{', '.join(sorted(n for n, e in places.items() if e))}")
            sig = mdf.get(source, group=entries[0][0], index=entries[0][1])
            unit = sig.unit if isinstance(sig.unit, str) else ""
            if (factor, offset) == (1.0, 0.0) and not _unit_matches(unit, split_unit(target)[1]):
                raise DataError(f"{where}channel {source!r} has unit {unit!r}, {target} needs "
                                f"{UNIT_SUFFIXES[split_unit(target)[1]]}; give a factor in the "
                                "mapping")
            t = np.asarray(sig.timestamps, dtype=np.float64)
            series[target] = (t, np.asarray(sig.samples, dtype=np.float64) * factor + offset)
        comment = mdf.header.comment or ""
    except ModelgenError:
        raise
    except Exception as exc:  # a damaged file: asammdf fails in many ways (XML, struct, ...)
        raise DataError(f"{where}cannot be read as MDF: {type(exc).__name__}: "
                        f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
    finally:
        mdf.close()
    _check_schema([TIME_COLUMN, *series], where)
    metadata = {}
    try:
        for e in ET.fromstring(comment).iter("e"):
            metadata[e.get("name", "")] = e.text or ""
    except ET.ParseError:
        pass  # a plain-text comment carries no metadata
    times = [t for t, _ in series.values()]
    if rate_hz is None:
        if any(t.shape != times[0].shape or not np.array_equal(t, times[0]) for t in times):
            raise DataError(f"{where}channels have different time bases; pass rate_hz to resample")
        time, columns = times[0], {k: x for k, (_, x) in series.items()}
    else:
        t0, t1 = max(t[0] for t in times), min(t[-1] for t in times)
        if t1 <= t0:
            raise DataError(f"{where}the channels' time ranges do not overlap")
        time = t0 + np.arange(int(np.floor((t1 - t0) * rate_hz + 1e-9)) + 1) / rate_hz
        columns = {k: _resample(where, t, x, time, rate_hz, antialias, k)
                   for k, (t, x) in series.items()}
    names = [TIME_COLUMN, *columns]
    _check_values(np.column_stack([time, *columns.values()]), names, 0, where, "sample")
    return Table(time, dict(columns), metadata, source=str(path))
