"""Longitudinal road profiles from two-column text and CSV files, and checks on profile arrays.

A profile file holds one sample per line: distance [m] and elevation [m] (or millimetres with
``units="mm"``), separated by whitespace, a comma, a semicolon or a tab (decimal points only).
``#`` starts a comment (whole line or trailing); blank lines are skipped; one header line naming
the columns is allowed before the data. Files with more than two columns need ``column`` to name
(from the header) or number (1-based, the distance being column 1) the elevation column. Every
error names the file and the line at fault.

:func:`read_profile` dispatches on the file suffix through ``READERS`` so that other formats (ERD,
...) can be added as readers ``(path, column) -> Profile``; any other suffix is read as text.

Bad data raises :class:`~modelgen.errors.DataError`. Doubtful but usable data emits a
:class:`ProfileWarning` through :func:`warnings.warn` (the CLI prints it as one ``warning:`` line).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from modelgen.errors import DataError, SpecError

#: Median ``|d elevation / d distance|`` above which elevations "in metres" look like millimetres.
#: Road grades stay below about 0.15 and local slopes of sampled profiles are mostly below 0.05,
#: so a median slope of 0.5 is far beyond any road in metres and typical of one in millimetres.
MM_SLOPE_LIMIT = 0.5


class ProfileWarning(UserWarning):
    """A profile is usable but doubtful: sparse sampling, suspicious units, resampling applied."""


@dataclass(frozen=True)
class Profile:
    """One longitudinal profile read from a file.

    Attributes
    ----------
    distance : ndarray, shape (N,)
        Distance along the road [m], strictly increasing.
    elevation : ndarray, shape (N,)
        Elevation [m] (converted from millimetres when read with ``units="mm"``).
    name : str
        Name of the elevation column (from the header, or ``"column N"``).
    source : str
        The file it came from.
    """

    distance: np.ndarray
    elevation: np.ndarray
    name: str
    source: str


def as_profile(distance, elevation, what: str = "profile") -> tuple[np.ndarray, np.ndarray]:
    """Check a profile given as arrays and return it as two float arrays.

    Parameters
    ----------
    distance, elevation : array_like, shape (N,)
        Distance [m] (strictly increasing) and elevation [m], all finite, N >= 2.
    what : str
        Name of the profile in error messages.

    Returns
    -------
    distance, elevation : ndarray, shape (N,)

    Raises
    ------
    DataError
        Wrong shapes, fewer than two samples, non-finite values, or distances that do not increase
        strictly (the message gives the first offending index).
    """
    x = np.asarray(distance, dtype=float)
    z = np.asarray(elevation, dtype=float)
    if x.ndim != 1 or z.shape != x.shape:
        raise DataError(f"{what}: distance and elevation must be 1-D arrays of equal length, "
                        f"got shapes {x.shape} and {z.shape}")
    if x.size < 2:
        raise DataError(f"{what}: needs at least 2 samples, got {x.size}")
    for name, arr in (("distance", x), ("elevation", z)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise DataError(f"{what}: {name}[{bad[0]}] is {arr[bad[0]]} ({bad.size} non-finite "
                            f"values); remove or fill them")
    bad = np.flatnonzero(np.diff(x) <= 0)
    if bad.size:
        i = bad[0] + 1
        kind = "repeats" if x[i] == x[i - 1] else "is below"
        raise DataError(f"{what}: distance[{i}] = {x[i]:.12g} m {kind} distance[{i - 1}] = "
                        f"{x[i - 1]:.12g} m; distances must increase strictly (no duplicates)")
    return x, z


def looks_like_millimetres(distance, elevation) -> bool:
    """Whether elevations said to be metres look like millimetres.

    True when the median ``|dz/dx|`` over the sample intervals exceeds :data:`MM_SLOPE_LIMIT`.
    """
    x = np.asarray(distance, dtype=float)
    z = np.asarray(elevation, dtype=float)
    return bool(np.median(np.abs(np.diff(z) / np.diff(x))) > MM_SLOPE_LIMIT)


def read_profile(path, *, column: str | None = None, units: str = "m") -> Profile:
    """Read a longitudinal profile from a file.

    Parameters
    ----------
    path : str or Path
        The file; its suffix chooses the reader (text and CSV for now).
    column : str, optional
        Elevation column: a header name or a 1-based column number. Required when the file has
        more than two columns.
    units : {"m", "mm"}
        Unit of the elevation column; distances are always metres.

    Returns
    -------
    Profile
        Elevation in metres.

    Warns
    -----
    ProfileWarning
        When ``units="m"`` and the elevations look like millimetres
        (:func:`looks_like_millimetres`).
    """
    if units not in ("m", "mm"):
        raise SpecError(f"units must be 'm' or 'mm', got {units!r}")
    path = Path(path)
    profile = READERS.get(path.suffix.lower(), _read_text)(path, column)
    if units == "mm":
        profile = Profile(profile.distance, profile.elevation / 1000.0, profile.name,
                          profile.source)
    elif looks_like_millimetres(profile.distance, profile.elevation):
        warnings.warn(ProfileWarning(
            f"{path}: elevations change by a median of more than {MM_SLOPE_LIMIT} m per metre of "
            f"distance, which looks like millimetres; read with units='mm' (--units mm) if so"),
            stacklevel=2)
    return profile


def _read_erd(path: Path, column: str | None) -> Profile:
    """An ERD profile (:mod:`modelgen.io.erd`): the channel named ``column`` (SHORTNAM or
    1-based number), or the first one; already in metres."""
    from modelgen.io.erd import read_erd

    erd = read_erd(path)
    names = list(erd.channels)
    if column is None:
        name = names[0]
    elif column in erd.channels:
        name = column
    elif column.isdigit() and 1 <= int(column) <= len(names):
        name = names[int(column) - 1]
    else:
        raise DataError(f"{path}: no ERD channel {column!r}; channels: {', '.join(names)} "
                        f"(or 1..{len(names)})")
    return Profile(erd.distance, erd.channels[name], name, str(path))


#: Readers by lower-case file suffix, ``(path, column) -> Profile``; text is the fallback.
READERS: dict[str, Callable[[Path, str | None], Profile]] = {".erd": _read_erd}


def _split(line: str, delimiter: str | None) -> list[str]:
    return [f.strip().strip('"').strip("'") for f in line.split(delimiter)]


def _read_table(path: Path) -> tuple[np.ndarray, list[str] | None, list[int]]:
    """The numeric rows (N, width), the header fields (or None) and each row's line number."""
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    header: list[str] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = _split(line, next((d for d in (";", "\t", ",") if d in line), None))
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if header is None and not rows:
                header = fields
                continue
            bad = next(f for f in fields if not _is_number(f))
            raise DataError(f"{path} line {number}: cannot read {bad!r} as a number (only one "
                            f"header line is allowed, before the data)") from None
        width = len(header) if header is not None else len(rows[0]) if rows else len(values)
        if len(values) != width:
            raise DataError(f"{path} line {number}: expected {width} columns, found {len(values)}")
        rows.append(values)
        lines.append(number)
    if not rows:
        raise DataError(f"{path}: no data rows (the file is empty or holds only comments and a "
                        f"header); expected lines of 'distance elevation'")
    return np.array(rows), header, lines


def _checked(path: Path, x: np.ndarray, z: np.ndarray, lines: list[int]) -> None:
    """Finite values and strictly increasing distances, or DataError naming the line."""
    for label, arr in (("distance", x), ("elevation", z)):
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            k = int(bad[0][0])
            raise DataError(f"{path} line {lines[k]}: {label} is {arr[bad[0][0]]} "
                            f"({bad.shape[0]} non-finite values in the file)")
    bad = np.flatnonzero(np.diff(x) <= 0)
    if bad.size:
        i = bad[0] + 1
        kind = "repeats" if x[i] == x[i - 1] else "is below"
        raise DataError(f"{path} line {lines[i]}: distance {x[i]:.12g} m {kind} "
                        f"{x[i - 1]:.12g} m on line {lines[i - 1]}; distances must increase "
                        f"strictly (no duplicates)")
    if x.size < 2:
        raise DataError(f"{path}: only one data row; a profile needs at least 2")


def _read_text(path: Path, column: str | None) -> Profile:
    data, header, lines = _read_table(path)
    index, name = _pick_column(path, data.shape[1], header, column)
    x, z = data[:, 0], data[:, index]
    _checked(path, x, z, lines)
    return Profile(x, z, name, str(path))


def read_tracks(path: str | PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """A road file of two or three columns: distance (N,) m and elevation (N,) m, or the left
    and right tracks (N, 2) m. Same syntax and errors as :func:`read_profile`."""
    path = Path(path)
    data, _, lines = _read_table(path)
    if data.shape[1] not in (2, 3):
        raise DataError(f"{path}: {data.shape[1]} columns; a road file has distance [m] and "
                        "elevation [m], or distance, left and right [m]")
    x, z = data[:, 0], data[:, 1] if data.shape[1] == 2 else data[:, 1:]
    _checked(path, x, z, lines)
    return x, z


def _is_number(field: str) -> bool:
    try:
        float(field)
    except ValueError:
        return False
    return True


def _pick_column(path: Path, width: int, header: list[str] | None,
                 column: str | None) -> tuple[int, str]:
    names = header or [f"column {i + 1}" for i in range(width)]
    if column is None:
        if width != 2:
            raise DataError(f"{path}: {width} columns; a profile file has two (distance m, "
                            f"elevation m), or choose the elevation column by name or number "
                            f"(--column) among {names[1:]}")
        return 1, names[1]
    if column in names[1:]:
        return names.index(column, 1), column
    if column.isdigit() and 2 <= int(column) <= width:
        return int(column) - 1, names[int(column) - 1]
    raise DataError(f"{path}: no elevation column {column!r}; choose one of {names[1:]} or a "
                    f"number from 2 to {width}")
