"""Road profiles in the UMTRI ERD text format (RoadRuf, ProVAL, LTPP), in SI at the boundary.

Layout read and written (details and sources in ``docs/formats.md``)::

    ERDFILEV2.00
          2,    401,     -1,      1,      5,         0.25,            0,
    TITLE   Test section 1
    SHORTNAMLeft    Right
    UNITSNAMmm      mm
    XUNITS  m
    END
    1.25 -0.5
    ...

* line 1 is exactly ``ERDFILEV2.00``;
* line 2, the storage line, has seven comma-separated fields: number of channels, number of
  samples, three format fields kept verbatim (``-1, 1, 5`` in the files we know and by default),
  the sample spacing and the start of the x axis, both in ``XUNITS``;
* keyword lines follow, the keyword in columns 1-8 and its value after it; ``SHORTNAM`` and
  ``UNITSNAM`` list one whitespace-separated entry per channel; unknown lines are kept in order
  and written back;
* ``END`` closes the header; then one row per sample, one column per channel (numbers separated by
  blanks or commas; rows may wrap).

Elevations are converted to metres with the channel's ``UNITSNAM`` entry (:data:`LENGTH_UNITS`)
times an optional per-channel scale factor line (``SCALFACT``; ``SCALEFAC`` and ``UNITSCAL`` are
accepted too), and distance with ``XUNITS``. Binary ERD data (a separate ``.bin`` file) is not
supported.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modelgen.errors import DataError, SpecError
from modelgen.io.atomic import atomic_open

__all__ = [
    "ERD_MAGIC", "LENGTH_UNITS", "ErdProfile", "profile_from_arrays", "read_erd", "write_erd",
]

ERD_MAGIC = "ERDFILEV2.00"
#: Length units understood in ``UNITSNAM`` and ``XUNITS`` (case-insensitive), in metres.
LENGTH_UNITS: dict[str, float] = {
    "m": 1.0, "mm": 1e-3, "cm": 1e-2, "km": 1e3, "um": 1e-6, "micron": 1e-6, "in": 0.0254,
    "inch": 0.0254, "ft": 0.3048, "feet": 0.3048, "mi": 1609.344, "mils": 25.4e-6,
}
_SCALE_KEYS = ("SCALFACT", "SCALEFAC", "UNITSCAL")
_OWNED = ("TITLE", "SHORTNAM", "UNITSNAM", "XUNITS", *_SCALE_KEYS)
_DEFAULT_FORMAT = ("-1", "1", "5")


@dataclass
class ErdProfile:
    """One or more profiles on a common regular distance grid, in SI units.

    Attributes
    ----------
    dx : float
        Sample spacing [m], > 0.
    channels : dict of str to numpy.ndarray, each shape (n,)
        Elevation [m] per channel, keyed by short name (``SHORTNAM``), in file order.
    x0 : float
        Distance of the first sample [m].
    units : dict of str to str
        Unit each channel is (or will be) stored in (``UNITSNAM``); default ``"mm"``.
    xunits : str
        Unit of the distance axis in the file (``XUNITS``); default ``"m"``.
    title : str
        ``TITLE`` line.
    header_lines : list of str
        Other header lines between the storage line and ``END``, verbatim and in order.
    format_fields : tuple of str
        Storage-line fields 3 to 5, kept verbatim.
    """

    dx: float
    channels: dict[str, np.ndarray]
    x0: float = 0.0
    units: dict[str, str] = field(default_factory=dict)
    xunits: str = "m"
    title: str = ""
    header_lines: list[str] = field(default_factory=list)
    format_fields: tuple[str, ...] = _DEFAULT_FORMAT

    @property
    def distance(self) -> np.ndarray:
        """Distance of each sample [m], shape (n,)."""
        n = len(next(iter(self.channels.values()))) if self.channels else 0
        return self.x0 + self.dx * np.arange(n)


def _factor(unit: str, what: str) -> float:
    try:
        return LENGTH_UNITS[unit.lower()]
    except KeyError:
        raise DataError(f"{what}: unit {unit!r} is not a known length unit; valid: "
                        f"{', '.join(LENGTH_UNITS)}") from None


def _fail(path: object, line: int, message: str) -> DataError:
    return DataError(f"{path}: line {line}: {message}")


def _parse_storage(path: object, text: str) -> tuple[int, int, tuple[str, ...], float, float]:
    fields = [f.strip() for f in text.split(",")]
    if fields and fields[-1] == "":
        fields.pop()
    expected = ("expected the storage line 'nchan, nsamp, fmt, fmt, fmt, dx, x0,' (seven "
                f"comma-separated numbers), found {text.strip()!r}")
    if len(fields) < 7:
        raise _fail(path, 2, expected)
    try:
        nchan, nsamp = int(fields[0]), int(fields[1])
        dx, x0 = float(fields[5]), float(fields[6])
    except ValueError:
        raise _fail(path, 2, expected) from None
    if nchan < 1 or nsamp < 1 or not dx > 0 or not np.isfinite(dx) or not np.isfinite(x0):
        raise _fail(path, 2, f"{expected} with nchan >= 1, nsamp >= 1, dx > 0")
    return nchan, nsamp, tuple(fields[2:5]), dx, x0


def _per_channel(path: object, line: int, key: str, rest: str, nchan: int) -> list[str]:
    values = rest.split()
    if len(values) != nchan:
        raise _fail(path, line, f"{key} lists {len(values)} entries, expected one per channel "
                                f"({nchan})")
    return values


def _read_data(path: object, rows: list[str], first_line: int, nchan: int,
               nsamp: int) -> np.ndarray:
    text = "\n".join(rows)
    try:
        values = np.array(re.split(r"[,\s]+", text.strip()) if text.strip() else [],
                          dtype=np.float64)
    except ValueError:
        for k, row in enumerate(rows):
            for token in re.split(r"[,\s]+", row.strip()):
                try:
                    float(token)
                except ValueError:
                    raise _fail(path, first_line + k, f"{token!r} is not a number") from None
        raise
    if values.size != nchan * nsamp:
        raise DataError(f"{path}: expected {nsamp} samples x {nchan} channels = {nchan * nsamp} "
                        f"numbers after END (line {first_line - 1}), found {values.size}")
    return values.reshape(nsamp, nchan)


def read_erd(path: str | os.PathLike[str], *, default_units: str | None = None) -> ErdProfile:
    """Read a text ERD profile file, converting elevation and distance to metres.

    Parameters
    ----------
    path : path-like
        The ``.erd`` file.
    default_units : str, optional
        Unit of every channel when the file has no ``UNITSNAM`` line (otherwise an error).

    Returns
    -------
    ErdProfile
        Channels in metres on the distance grid ``x0 + dx * arange(n)`` [m].

    Raises
    ------
    DataError
        Malformed header (the message names file, line and what was expected), unknown unit,
        wrong number of data values, non-numeric data, binary data.
    """
    lines = Path(path).read_text(encoding="latin-1").splitlines()
    if not lines or lines[0].strip() != ERD_MAGIC:
        found = lines[0].strip() if lines else "an empty file"
        raise _fail(path, 1, f"expected {ERD_MAGIC!r}, found {found!r}")
    if len(lines) < 2:
        raise _fail(path, 2, "expected the storage line, found the end of the file")
    nchan, nsamp, fmt, dx, x0 = _parse_storage(path, lines[1])
    try:
        end = next(i for i in range(2, len(lines)) if lines[i].strip().upper() == "END")
    except StopIteration:
        raise _fail(path, len(lines), "expected an END line closing the header") from None
    names = [f"ch{j + 1}" for j in range(nchan)]
    units = [default_units] * nchan
    scale = np.ones(nchan)
    title, xunits, others = "", "m", []
    for i in range(2, end):
        key, rest = lines[i][:8].strip().upper(), lines[i][8:]
        if key == "TITLE":
            title = rest.strip()
        elif key == "SHORTNAM":
            names = _per_channel(path, i + 1, key, rest, nchan)
        elif key == "UNITSNAM":
            units = _per_channel(path, i + 1, key, rest, nchan)
        elif key == "XUNITS":
            xunits = rest.strip()
        elif key in _SCALE_KEYS:
            try:
                scale = np.array(_per_channel(path, i + 1, key, rest, nchan), dtype=np.float64)
            except ValueError:
                raise _fail(path, i + 1, f"{key} entries must be numbers") from None
        else:
            others.append(lines[i])
    if len(set(names)) != nchan:
        raise DataError(f"{path}: SHORTNAM has repeated channel names {names}")
    if any(u is None for u in units):
        raise DataError(f"{path}: no UNITSNAM line; cannot convert to metres (pass "
                        "default_units=...)")
    rows = lines[end + 1:]
    if not any(r.strip() for r in rows) and Path(path).with_suffix(".bin").exists():
        raise DataError(f"{path}: the data are in a binary .bin file, which is not supported")
    raw = _read_data(path, rows, end + 2, nchan, nsamp)
    xf = _factor(xunits, f"{path}: XUNITS")
    channels = {}
    for j, name in enumerate(names):
        factor = _factor(str(units[j]), f"{path}: UNITSNAM of channel {name!r}") * scale[j]
        channels[name] = raw[:, j] * factor if factor != 1.0 else raw[:, j].copy()
    return ErdProfile(dx=dx * xf, channels=channels, x0=x0 * xf,
                      units=dict(zip(names, map(str, units), strict=True)), xunits=xunits,
                      title=title, header_lines=others, format_fields=fmt)


def _columns(values: list[str]) -> str:
    width = max(8, -(-(max(map(len, values)) + 1) // 8) * 8)
    return "".join(v.ljust(width) for v in values).rstrip()


def write_erd(path: str | os.PathLike[str], profile: ErdProfile, *, force: bool = False) -> Path:
    """Write ``profile`` as a text ERD file atomically.

    Values are written as ``value_SI / factor(unit)`` with ``%.17g``, so channels stored in metres
    round-trip bit for bit and other units to within one rounding of the unit factor. Header lines
    the profile does not own (``header_lines``) are written back in order after the owned ones.

    Parameters
    ----------
    path : path-like
        Output file; an existing file is refused unless ``force``.
    profile : ErdProfile
        Channels [m] of equal length n >= 1; names without blanks.
    force : bool, optional
        Overwrite an existing file.
    """
    names = list(profile.channels)
    if not names:
        raise SpecError(f"{path}: an ERD file needs at least one channel")
    cols = [np.asarray(profile.channels[n], dtype=np.float64) for n in names]
    n = cols[0].size
    if n < 1 or any(c.shape != (n,) for c in cols):
        raise DataError(f"{path}: channels must be 1-D with the same length >= 1; shapes "
                        f"{[c.shape for c in cols]}")
    if any(not name or any(ch.isspace() for ch in name) for name in names):
        raise SpecError(f"{path}: channel names must be non-empty without blanks: {names}")
    if any(c in f"{profile.title}{profile.xunits}" for c in "\r\n"):
        raise SpecError(f"{path}: the title and xunits must be single lines")
    if not (profile.dx > 0 and np.isfinite(profile.dx) and np.isfinite(profile.x0)):
        raise SpecError(f"{path}: dx must be > 0 and finite, x0 finite (got {profile.dx}, "
                        f"{profile.x0})")
    units = [profile.units.get(nm, "mm") for nm in names]
    factors = [_factor(u, f"{path}: unit of channel {nm!r}") for u, nm in
               zip(units, names, strict=True)]
    xf = _factor(profile.xunits, f"{path}: xunits")
    data = np.column_stack([c / f if f != 1.0 else c for c, f in zip(cols, factors,
                                                                      strict=True)])
    fmt = (tuple(profile.format_fields) + _DEFAULT_FORMAT)[:3]
    storage = (f"{len(names):7d},{n:7d}," + "".join(f"{f:>7}," for f in fmt)
               + f"{float(profile.dx / xf)!r:>13},{float(profile.x0 / xf)!r:>13},")
    header = [ERD_MAGIC, storage, f"{'TITLE':<8}{profile.title}".rstrip(),
              f"{'SHORTNAM':<8}{_columns(names)}", f"{'UNITSNAM':<8}{_columns(units)}",
              f"{'XUNITS':<8}{profile.xunits}"]
    for line in profile.header_lines:
        if line[:8].strip().upper() in _OWNED or line.strip().upper() == "END" or "\n" in line:
            raise SpecError(f"{path}: header line {line!r} is owned by the writer or invalid")
        header.append(line)
    header.append("END")
    with atomic_open(path, "w", force=force, encoding="latin-1") as handle:
        handle.write("\n".join(header) + "\n")
        np.savetxt(handle, data, fmt="%.17g", delimiter=" ")
    return Path(path)


def profile_from_arrays(dx: float, channels: Mapping[str, np.ndarray], *, x0: float = 0.0,
                        units: str = "mm", title: str = "",
                        header_lines: list[str] | None = None) -> ErdProfile:
    """Build an :class:`ErdProfile` from SI arrays, every channel stored in ``units``;
    ``header_lines`` are written verbatim before ``END``."""
    return ErdProfile(dx=float(dx), channels={k: np.asarray(v, dtype=np.float64)
                                              for k, v in channels.items()},
                      x0=float(x0), units=dict.fromkeys(channels, units), title=title,
                      header_lines=list(header_lines or []))
