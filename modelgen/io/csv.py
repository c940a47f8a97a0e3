"""Measurement tables as CSV: one time column, one column per channel, units in the header.

The schema (documented in ``docs/formats.md``)::

    # format: modelgen.measurement/1
    # vehicle: quarter_car
    # seed: 42
    time_s,z_body_m,acc_body_z_mps2,speed_mps
    0,0.0123,-0.41,20
    0.001,0.0124,-0.39,20

* ``#`` lines before the header row carry metadata as ``# key: value`` (read back as strings);
  ``#`` lines without a colon are free comments.
* The header row names ``time_s`` and one column per channel, ``<channel>_<unit>``, with the unit
  suffix from :data:`UNIT_SUFFIXES` (SI units only: convert before writing).
* A file modelgen writes holds at least one of ``speed_mps`` and ``distance_m``; a recording
  without them reads (a constant speed is then stated when it is loaded as a measurement).
* Every cell is a finite number, except that a sensor channel may hold ``nan`` (a gap: samples
  the logger lost, which the estimators bridge); time increases strictly. Numbers are written
  as the shortest text that reads back to the same float64 (Arrow's writer: ``0.1``,
  ``1e-05``, ``-0``, ``nan``), so a write/read round trip is bit-exact.

Rows are parsed and formatted by Arrow's CSV reader and writer (correctly rounded both ways,
several times faster than NumPy's text routines). Rows Arrow refuses go through
``numpy.loadtxt`` and the checks that name the line and the column at fault.
"""

from __future__ import annotations

import io
import logging
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv

from modelgen.errors import DataError, SpecError
from modelgen.io.atomic import atomic_open

log = logging.getLogger("modelgen")

__all__ = [
    "FORMAT_TAG", "TIME_COLUMN", "UNIT_SUFFIXES", "Table", "csv_header", "iter_measurement_csv",
    "read_measurement_csv", "require_channels", "split_unit", "write_csv_rows",
    "write_measurement_csv",
]

#: Known unit suffixes of column names and the SI unit each one stands for.
UNIT_SUFFIXES: dict[str, str] = {
    "m": "m", "mps": "m/s", "mps2": "m/s^2", "mps3": "m/s^3", "mpm": "m/m (slope)",
    "rad": "rad", "radps": "rad/s", "radps2": "rad/s^2", "s": "s", "hz": "Hz",
    "N": "N", "Nm": "N m", "Npm": "N/m", "Nspm": "N s/m", "kg": "kg",
    "deg": "deg",  # WGS84 latitude and longitude only (lat_deg, lon_deg)
}
TIME_COLUMN = "time_s"
#: The channels (before the unit suffix) that may carry degrees: a GPS position.
POSITION_CHANNELS = ("lat", "lon")
FORMAT_TAG = "modelgen.measurement/1"
_TRAVEL_COLUMNS = ("speed_mps", "distance_m")
#: Rows formatted per call of Arrow's writer: bounds the text held in memory (about 20 bytes a
#: value) while keeping the per-call overhead negligible.
WRITE_BLOCK_ROWS = 65_536


@dataclass
class Table:
    """A measurement: a time base and channels sampled on it.

    Attributes
    ----------
    time : numpy.ndarray, shape (n,)
        Sample times [s], strictly increasing.
    columns : dict of str to numpy.ndarray, each shape (n,)
        Channels in file order, keyed by column name WITH the unit suffix (``"z_body_m"``).
    metadata : dict of str to str
        Free-form metadata (vehicle, scenario, seed, sample_rate_hz, ...).
    source : str or None
        The file the table was read from, for error messages.

    A table unpacks as ``time, columns, metadata = table``.
    """

    time: np.ndarray
    columns: dict[str, np.ndarray]
    metadata: dict[str, str] = field(default_factory=dict)
    source: str | None = None

    def __iter__(self) -> Iterator[Any]:
        return iter((self.time, self.columns, self.metadata))

    def __getitem__(self, name: str) -> np.ndarray:
        if name == TIME_COLUMN:
            return self.time
        require_channels(self, [name])
        return self.columns[name]

    def unit(self, name: str) -> str:
        """SI unit of column ``name`` (e.g. ``"m/s^2"`` for ``"acc_body_z_mps2"``)."""
        return UNIT_SUFFIXES[split_unit(name)[1]]


def split_unit(column: str, where: str = "") -> tuple[str, str]:
    """Split ``"<channel>_<unit>"`` into channel and unit suffix, checking the suffix.

    Raises
    ------
    DataError
        No suffix, or one not in :data:`UNIT_SUFFIXES`; names the column (and ``where``).
    """
    channel, _, unit = column.rpartition("_")
    valid = ", ".join(UNIT_SUFFIXES)
    if not channel or unit not in UNIT_SUFFIXES:
        raise DataError(f"{where}column {column!r} has no known unit suffix; name it "
                        f"'<channel>_<unit>' with <unit> one of: {valid}")
    if unit == "deg" and channel not in POSITION_CHANNELS:
        raise DataError(f"{where}column {column!r}: angles are in rad ('deg' is only for the "
                        f"position channels lat_deg and lon_deg); units: {valid}")
    return channel, unit


def require_channels(table: Table, names: Iterable[str]) -> None:
    """Raise :class:`DataError` unless every column in ``names`` is in ``table``.

    ``names`` are full column names with unit suffix; ``"time_s"`` is always present.
    """
    missing = [n for n in names if n != TIME_COLUMN and n not in table.columns]
    if missing:
        src = f"{table.source}: " if table.source else ""
        raise DataError(f"{src}missing channel(s) {', '.join(missing)}; present: "
                        f"{', '.join([TIME_COLUMN, *table.columns]) }")


def _check_schema(names: list[str], where: str, travel: bool = False) -> None:
    """The header's rules; ``travel``: a speed or distance column is required (writing)."""
    if TIME_COLUMN not in names:
        raise DataError(f"{where}no time column {TIME_COLUMN!r}; columns: {', '.join(names)}")
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise DataError(f"{where}column {name!r} appears twice")
        seen.add(name)
        split_unit(name, where)
    if travel and not any(t in names for t in _TRAVEL_COLUMNS):
        raise DataError(f"{where}needs a speed or distance column ({' or '.join(_TRAVEL_COLUMNS)}"
                        f"); columns: {', '.join(names)}")


def _check_values(data: np.ndarray, names: list[str], first_line: int, where: str,
                  label: str = "line") -> None:
    """Finite values and strictly increasing time; row 0 is ``label`` number ``first_line``.

    A sensor channel may hold NaN (``nan`` in the file): a gap, samples the logger lost, which
    the estimators bridge; time, speed and distance may not, and no value may be infinite."""
    bad = ~np.isfinite(data)
    exact = [j for j, n in enumerate(names) if n == TIME_COLUMN or n in _TRAVEL_COLUMNS]
    gaps = np.isnan(data)
    gaps[:, exact] = False
    bad &= ~gaps
    if bad.any():
        cols = [j for j in range(data.shape[1]) if bad[:, j].any()]
        j = min(cols, key=lambda c: int(np.argmax(bad[:, c])))
        start = int(np.argmax(bad[:, j]))
        ends = np.flatnonzero(~bad[start:, j])
        run = int(ends[0]) if ends.size else data.shape[0] - start
        others = [names[c] for c in cols if c != j]
        also = f"; also in {', '.join(others)}" if others else ""
        raise DataError(f"{where}column {names[j]!r}: {run} non-finite value(s) (NaN/inf) from "
                        f"{label} {first_line + start} ({int(bad[:, j].sum())} in total){also}")
    time = data[:, names.index(TIME_COLUMN)]
    steps = np.flatnonzero(np.diff(time) <= 0)
    if steps.size:
        k = int(steps[0]) + 1
        raise DataError(f"{where}time is not strictly increasing at {label} {first_line + k} "
                        f"({float(time[k])!r} s after {float(time[k - 1])!r} s); sort the rows "
                        "by time and remove duplicate samples")


def _locate_parse_error(rows: list[str], names: list[str], first_line: int, where: str) -> None:
    for k, row in enumerate(rows):
        cells = row.split(",")
        line = first_line + k
        if len(cells) != len(names):
            raise DataError(f"{where}line {line} has {len(cells)} fields, the header has "
                            f"{len(names)}")
        for cell, name in zip(cells, names, strict=True):
            try:
                float(cell)
            except ValueError:
                raise DataError(f"{where}line {line}, column {name!r}: {cell.strip()!r} is not a "
                                f"number") from None
    raise DataError(f"{where}could not parse the data rows")  # pragma: no cover - defensive


def read_measurement_csv(path: str | os.PathLike[str]) -> Table:
    """Read a measurement CSV (schema in the module docstring and ``docs/formats.md``).

    Returns
    -------
    Table
        ``time`` (n,) [s], ``columns`` name-with-unit -> (n,) array, ``metadata`` dict.

    Raises
    ------
    DataError
        Empty file, missing time or travel column, unknown unit suffix, ragged row, non-numeric
        cell, non-finite run, time not strictly increasing; the message names file and line.
    """
    where = f"{path}: "
    text = io.StringIO(_text(path, where))
    metadata, names, i = _read_header(text, where)
    rows = text.read()
    if rows and rows[-1] not in "\r\n":  # the writer ends every row: the last one is cut off
        cut = rows.rfind("\n")
        _truncated(where, metadata, i + 2 + rows.count("\n"))
        rows = rows[:max(cut, 0)]
    rows = rows.rstrip()  # trailing blank lines end the file
    if not rows:
        raise DataError(f"{where}no data rows after the header (line {i + 1})")
    return _table(rows, names, i + 2, where, metadata, str(path))


def _truncated(where: str, metadata: dict[str, str], line: int) -> None:
    """Drop a last line without a line end (a file cut off mid-line: its last number may be
    cut short, so it cannot be trusted), say so once and record it as ``truncated_line``."""
    log.warning("warning: %sline %d has no line end: the file is cut off mid-line (truncated); "
                "dropped that line", where, line)
    metadata["truncated_line"] = str(line)


def _text(path: str | os.PathLike[str], where: str) -> str:
    """The file as UTF-8 text; DataError naming the byte that is not."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        bad = exc.object[exc.start:exc.start + 1]
        raise DataError(f"{where}not UTF-8 text (byte {exc.start}: {bad!r}); a measurement "
                        "CSV is UTF-8") from None


def _read_header(lines: Iterator[str], where: str) -> tuple[dict[str, str], list[str], int]:
    """The metadata, the column names and the header's 0-based line index."""
    metadata: dict[str, str] = {}
    i = 0
    line = None
    for i, line in enumerate(lines):  # noqa: B007 - i is the header's index afterwards
        if not (line.startswith("#") or not line.strip()):
            break
        key, colon, value = line[1:].partition(":")
        if colon and key.strip():
            key = key.strip()
            if key in metadata:
                raise DataError(f"{where}line {i + 1}: metadata key {key!r} given twice")
            metadata[key] = value.strip()
    else:
        raise DataError(f"{where}empty file: no header row and no data")
    tag = metadata.pop("format", FORMAT_TAG)
    if tag != FORMAT_TAG:
        raise DataError(f"{where}format {tag!r} is not supported (expected {FORMAT_TAG!r})")
    names = [c.strip() for c in line.split(",")]
    _check_schema(names, where)
    return metadata, names, i


def _table(text: str, names: list[str], first: int, where: str,
           metadata: dict[str, str], source: str) -> Table:
    """The rows in ``text`` (line ``first`` onward) as a Table, every value checked."""
    data = _parse_fast(text, len(names))
    if data is None:
        data = _parse_slow(text, names, first, where)
    _check_values(data, names, first, where)
    columns = {n: np.ascontiguousarray(data[:, j]) for j, n in enumerate(names) if n != TIME_COLUMN}
    time = np.ascontiguousarray(data[:, names.index(TIME_COLUMN)])
    return Table(time, columns, metadata, source=source)


def _parse_fast(text: str, width: int) -> np.ndarray | None:
    """Rows of ``width`` comma-separated numbers as an (n, width) float64 array by Arrow's
    reader, or None when it refuses them (a ragged row, an empty cell, a word): then the
    caller's slow path reads or explains them. No cell becomes a null
    (``nan`` is a value, an empty cell an error), no quotes, no empty lines skipped, so Arrow
    accepts a subset of what ``loadtxt`` accepts, with the same values."""
    names = [f"c{j}" for j in range(width)]
    try:
        table = pa_csv.read_csv(
            pa.py_buffer(text.encode("utf-8")),
            read_options=pa_csv.ReadOptions(column_names=names),
            parse_options=pa_csv.ParseOptions(quote_char=False, ignore_empty_lines=False),
            convert_options=pa_csv.ConvertOptions(
                column_types=dict.fromkeys(names, pa.float64()), null_values=[],
                strings_can_be_null=False, quoted_strings_can_be_null=False))
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return None
    data = np.empty((table.num_rows, width))
    for j, column in enumerate(table.columns):
        data[:, j] = column.to_numpy()
    return data


def _parse_slow(text: str, names: list[str], first: int, where: str) -> np.ndarray:
    """The rows Arrow refused, by ``numpy.loadtxt``, or the DataError naming the first empty
    line, ragged row or cell that is not a number."""
    rows = text.splitlines()
    blank = next((k for k, row in enumerate(rows) if not row.strip()), None)
    if blank is not None:
        raise DataError(f"{where}line {first + blank} is empty; expected {len(names)} fields")
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=",", dtype=np.float64, ndmin=2,
                          comments=None)
        if data.shape[1] != len(names):
            raise ValueError("column count")
    except ValueError:
        _locate_parse_error(rows, names, first, where)
    return data


def _format_rows(data: np.ndarray) -> str:
    """Rows of an (n, m) float64 array as CSV text, each number the shortest text that reads
    back to the same float64 (Arrow's writer), ``nan`` for NaN; one line per row."""
    out = []
    for start in range(0, len(data), WRITE_BLOCK_ROWS):
        block = data[start:start + WRITE_BLOCK_ROWS]
        table = pa.table([pa.array(block[:, j]) for j in range(block.shape[1])],
                         names=[f"c{j}" for j in range(block.shape[1])])
        sink = pa.BufferOutputStream()
        pa_csv.write_csv(table, sink, pa_csv.WriteOptions(include_header=False,
                                                          quoting_style="none"))
        out.append(sink.getvalue().to_pybytes().decode("ascii"))
    return "".join(out)


def iter_measurement_csv(path: str | os.PathLike[str], chunk_rows: int) -> Iterator[Table]:
    """Read a measurement CSV in chunks of ``chunk_rows`` rows (the last chunk takes the
    remainder; a remainder of one row joins the chunk before it), each a Table with the file's
    metadata: the values of :func:`read_measurement_csv`, with the same checks and messages
    (line numbers of the whole file), in memory one chunk at a time."""
    if chunk_rows < 2:
        raise SpecError(f"chunk_rows must be >= 2, got {chunk_rows!r}")
    where = f"{path}: "
    try:
        yield from _chunks(path, chunk_rows, where)
    except UnicodeDecodeError as exc:
        raise DataError(f"{where}not UTF-8 text (byte {exc.start} of a chunk); a measurement "
                        "CSV is UTF-8") from None


def _chunks(path: str | os.PathLike[str], chunk_rows: int, where: str) -> Iterator[Table]:
    from itertools import islice

    with Path(path).open(encoding="utf-8") as fh:
        metadata, names, i = _read_header(fh, where)
        first, previous, pending = i + 2, None, None
        while True:
            rows = list(islice(fh, chunk_rows))
            full = len(rows) == chunk_rows
            if rows and rows[-1][-1] not in "\r\n":  # only the file's last line can lack one
                _truncated(where, metadata, first + len(rows) - 1)
                rows.pop()
                full = False
            if not full:
                while rows and not rows[-1].strip():  # trailing blank lines end the file
                    rows.pop()
            if rows:
                table = _table("".join(rows), names, first, where, metadata, str(path))
                if previous is not None and not table.time[0] > previous:
                    raise DataError(f"{where}time is not strictly increasing at line {first} "
                                    f"({float(table.time[0])!r} s after {previous!r} s); sort "
                                    "the rows by time and remove duplicate samples")
                previous, first = float(table.time[-1]), first + len(rows)
                if pending is None:
                    pending = table
                elif len(rows) < 2:
                    pending = _joined(pending, table)
                else:
                    yield pending
                    pending = table
            if not full:
                break
        if pending is None:
            raise DataError(f"{where}no data rows after the header (line {i + 1})")
        yield pending


def _joined(a: Table, b: Table) -> Table:
    return Table(np.concatenate([a.time, b.time]),
                 {k: np.concatenate([v, b.columns[k]]) for k, v in a.columns.items()},
                 a.metadata, source=a.source)


def csv_header(names: list[str], metadata: Mapping[str, object] | None, where: str) -> str:
    """The metadata lines and the header row of a measurement CSV (validated)."""
    _check_schema(names, where, travel=True)
    header = [f"# format: {FORMAT_TAG}"]
    for key, value in (metadata or {}).items():
        text = str(value)
        if (not isinstance(key, str) or not key.strip() or ":" in key or key != key.strip()
                or key == "format" or "\n" in key or "\n" in text or "\r" in text):
            raise SpecError(f"{where}metadata {key!r}: keys are non-empty strings without ':' "
                            "or surrounding blanks ('format' is reserved), values one line")
        header.append(f"# {key}: {text}")
    header.append(",".join(names))
    return "\n".join(header) + "\n"


def write_csv_rows(handle: IO[str], time: np.ndarray, channels: Mapping[str, np.ndarray],
                   names: list[str], first: int, where: str) -> None:
    """Append rows (the columns ``names`` after time) to an open measurement CSV, checked;
    ``first`` numbers the first row in messages. The same text as
    :func:`write_measurement_csv` writes for those rows."""
    t = np.asarray(time, dtype=np.float64)
    data = np.column_stack([t] + [np.asarray(channels[n], dtype=np.float64) for n in names[1:]])
    _check_values(data, names, first, where, "sample")
    handle.write(_format_rows(data))


def write_measurement_csv(path: str | os.PathLike[str], time: np.ndarray,
                          channels: Mapping[str, np.ndarray],
                          metadata: Mapping[str, object] | None = None, *,
                          force: bool = False) -> Path:
    """Write a measurement CSV atomically (bit-exact shortest round-trip numbers).

    Parameters
    ----------
    path : path-like
        Output file; an existing file is refused unless ``force``.
    time : array_like, shape (n,)
        Sample times [s], finite and strictly increasing.
    channels : mapping of str to array_like, each shape (n,)
        Column name with unit suffix (``"z_body_m"``) -> SI values. Must include ``speed_mps``
        or ``distance_m``.
    metadata : mapping, optional
        ``key -> value`` written as ``# key: value`` (values through ``str``).
    force : bool, optional
        Overwrite an existing file.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    where = f"{path}: "
    names = [TIME_COLUMN, *channels]
    if TIME_COLUMN in channels:
        raise DataError(f"{where}pass the time base as `time`, not as channel {TIME_COLUMN!r}")
    _check_schema(names, where, travel=True)
    t = np.asarray(time, dtype=np.float64)
    arrays = [t] + [np.asarray(channels[n], dtype=np.float64) for n in names[1:]]
    for name, arr in zip(names, arrays, strict=True):
        if t.ndim != 1 or arr.shape != t.shape:
            raise DataError(f"{where}{name} has shape {arr.shape}; every column must have the "
                            f"time shape ({t.size},)")
    if not t.size:
        raise DataError(f"{where}no samples to write")
    data = np.column_stack(arrays)
    _check_values(data, names, 0, where, "sample")
    header = csv_header(names, metadata, where)
    with atomic_open(path, "w", force=force) as handle:
        handle.write(header)
        handle.write(_format_rows(data))
    return Path(path)
