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


def profile_rows(distance, valid=None) -> np.ndarray:
    """The rows of a recorded profile (a drive's estimate) a distance-domain metric may use.

    A recording sampled in time holds rows its estimator marks not valid (gaps, settling
    after a restart) and rows where the distance does not advance (a standstill). Kept are the
    valid rows whose distance exceeds that of every earlier kept row.

    Parameters
    ----------
    distance : array_like, shape (N,)
        Distance [m] per row, in time order.
    valid : array_like of bool, shape (N,), optional
        The estimate's validity per row (None: every row is).

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    d = np.asarray(distance, dtype=float)
    keep = np.isfinite(d) if valid is None else np.asarray(valid, dtype=bool) & np.isfinite(d)
    idx = np.flatnonzero(keep)
    if idx.size:
        dk = d[idx]
        before = np.maximum.accumulate(np.concatenate([[-np.inf], dk[:-1]]))
        keep[idx[~(dk > before)]] = False
    return keep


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


def _read_table(path: Path) -> tuple[np.ndarray, list[str] | None, list[int], dict[str, str]]:
    """The numeric rows (N, width), the header fields (or None), each row's line number and
    the ``# key: value`` lines before the data (a modelgen file's metadata)."""
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    header: list[str] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    meta: dict[str, str] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        if header is None and not rows and raw.startswith("#") and ":" in raw:
            key, value = raw[1:].split(":", 1)
            meta.setdefault(key.strip(), value.strip())
            continue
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
    return np.array(rows), header, lines, meta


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


#: Header names (lower case) of a distance column [m]; a recording's is ``distance_m``.
DISTANCE_NAMES = ("distance_m", "distance", "distance [m]", "distance (m)", "x_m", "station_m",
                  "chainage_m")


def _is_time(name: str) -> bool:
    n = name.lower()
    return n.startswith("time") or n in ("t", "t_s", "timestamp")


def _distance_index(path: Path, width: int, header: list[str] | None) -> int:
    """The distance column: one named so (:data:`DISTANCE_NAMES`), else the first of a
    two-column file (or of a file without header); DataError naming the columns otherwise."""
    if header is None:
        return 0
    lower = [h.lower() for h in header]
    found = next((lower.index(n) for n in DISTANCE_NAMES if n in lower), None)
    if found is not None:
        return found
    if width == 2 and not _is_time(header[0]):
        return 0
    what = (f"column {header[0]!r} is time, not distance" if _is_time(header[0]) else
            f"{width} columns and none is a distance")
    raise DataError(f"{path}: {what} (columns: {', '.join(header)}); a profile needs a "
                    f"distance column in m named distance_m (as `modelgen estimate` writes) or "
                    f"distance, or two columns: distance, elevation")


def _read_text(path: Path, column: str | None) -> Profile:
    data, header, lines, meta = _read_table(path)
    at = _distance_index(path, data.shape[1], header)
    index, name = _pick_column(path, data.shape[1], header, column, at)
    x, z = data[:, at], data[:, index]
    if header is not None and any(_is_time(h) for h in header) and data.shape[0] >= 2:
        return _recorded(path, x, z, name, meta, lines)
    _checked(path, x, z, lines)
    return Profile(x, z, name, str(path))


def _recorded(path: Path, x: np.ndarray, z: np.ndarray, name: str, meta: dict[str, str],
              lines: list[int]) -> Profile:
    """A profile from a time-sampled recording (an estimate): the rows :func:`profile_rows`
    keeps, with a ProfileWarning counting the others."""
    from modelgen.io.metadata import decode_metadata

    gaps = decode_metadata({k: v for k, v in meta.items() if k == "gaps"}).get("gaps")
    valid = None
    runs = gaps.get("invalid_runs") if isinstance(gaps, dict) else None
    if runs is not None:
        valid = np.ones(x.size, dtype=bool)
        for a, b in runs:
            valid[max(int(a), 0):min(int(b), x.size)] = False
    elif isinstance(gaps, dict) and gaps.get("invalid_samples"):
        raise DataError(f"{path}: the estimate has {gaps['invalid_samples']} rows not valid "
                        "(gaps) but does not say which; estimate it again with this modelgen")
    keep = profile_rows(x, valid)
    if keep.all():
        _checked(path, x, z, lines)
        return Profile(x, z, name, str(path))
    invalid = 0 if valid is None else int((~valid).sum())
    still = int((~keep).sum()) - invalid
    warnings.warn(ProfileWarning(
        f"{path}: {int((~keep).sum())} of {x.size} rows skipped: {invalid} the estimate marks "
        f"not valid (gaps, settling after a restart), {still} where the distance does not "
        f"advance (standstill); the IRI bridges them linearly"), stacklevel=3)
    kept = [lines[i] for i in np.flatnonzero(keep)]
    _checked(path, x[keep], z[keep], kept)
    return Profile(x[keep], z[keep], name, str(path))


def read_tracks(path: str | PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """A road file of two or three columns: distance (N,) m and elevation (N,) m, or the left
    and right tracks (N, 2) m. Same syntax and errors as :func:`read_profile`."""
    path = Path(path)
    data, _, lines, _ = _read_table(path)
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
                 column: str | None, distance: int = 0) -> tuple[int, str]:
    """The elevation column (index, name): ``column`` by name or 1-based number, any but the
    distance column (index ``distance``)."""
    names = header or [f"column {i + 1}" for i in range(width)]
    others = [n for i, n in enumerate(names) if i != distance]
    numbers = (f"a number from 2 to {width}" if distance == 0 else
               f"a number from 1 to {width} but {distance + 1} (the distance)")
    if column is None:
        if width != 2:
            raise DataError(f"{path}: {width} columns; a profile file has two (distance m, "
                            f"elevation m), or choose the elevation column by name or number "
                            f"(--column) among {others}")
        return 1 - distance, names[1 - distance]
    if column in others:
        return next(i for i, n in enumerate(names) if n == column and i != distance), column
    if column.isdigit() and 1 <= int(column) <= width and int(column) - 1 != distance:
        return int(column) - 1, names[int(column) - 1]
    raise DataError(f"{path}: no elevation column {column!r}; choose one of {others} or "
                    f"{numbers}")
