"""A logger's CSV as it comes: any header text, chosen columns, empty cells, a cut-off end.

The text is UTF-8 (a byte-order mark dropped) or, failing that, Latin-1 (``m/s\xb2`` from
Windows tools). ``#`` lines (and blank lines) before the header carry metadata
(``# key: value``) as in the modelgen format; the first other line is the header, its cells
any text (quoted or not), separated by ``,`` (or ``;`` or a tab when the header holds no
comma). Only the columns asked for are parsed (a logger writes many, some of them text);
numbers by Arrow's reader (correctly rounded), an empty cell is a missing sample (NaN: a
slower channel between its samples, or a gap). A row of unit texts right under the header
(``s,g,km/h``: no number in any column read) is skipped; its texts are kept as metadata
``units_row`` (the sensor file's ``unit`` is what counts). A text column (ISO 8601 time) is
returned as strings.

A file cut off mid-line (the last line has fewer fields than the header and no line end: the
logger lost power or the copy stopped) loses that line: the reader drops it and reports its
line number as ``truncated_line`` (the loader prints one ``warning:`` line); a short line
anywhere else is an error naming it.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv

from modelgen.errors import DataError


@dataclass
class RawColumns:
    """Columns of a logger's file, as read (no units applied).

    Attributes
    ----------
    header : list of str
        Every header cell, in file order.
    columns : dict of str to ndarray (n,)
        float64 (NaN for an empty cell) or, for a text column, object strings.
    metadata : dict of str to str
    first_line : int
        The 1-based line number of the first data row.
    truncated_line : int or None
        The number of a cut-off last line that was dropped.
    """

    header: list[str]
    columns: dict[str, np.ndarray]
    metadata: dict[str, str] = field(default_factory=dict)
    first_line: int = 2
    truncated_line: int | None = None


def _text(path: str | os.PathLike[str]) -> tuple[str, str]:
    """The file's text and its encoding: UTF-8 (a byte-order mark dropped), else Latin-1
    (Windows tools write ``m/s\xb2`` so; every byte is a Latin-1 character)."""
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8-sig"), "utf-8"
    except UnicodeDecodeError:
        return data.decode("latin-1"), "latin-1"


def _number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _is_units_row(row: str, header: Sequence[str], wanted: Sequence[str], text: Sequence[str],
                  delimiter: str) -> bool:
    """Whether the first data row is a row of unit texts (``s,g,km/h``): no numeric column
    the mapping reads holds a number there (nor one with a decimal comma), and one holds
    text."""
    cells = _split(row.rstrip("\r\n"), delimiter)
    if len(cells) != len(header):
        return False
    mine = [cells[header.index(w)].strip() for w in wanted if w not in text]
    return any(mine) and not any(_number(c.replace(",", ".")) for c in mine if c)


def _head(content: str, where: str) -> tuple[dict[str, str], list[str], str, int, int]:
    """The metadata, the header's cells, the delimiter, the header's 0-based line index and
    the offset of the first data row (read line by line: the body is not split)."""
    metadata: dict[str, str] = {}
    pos = i = 0
    while pos < len(content):
        nl = content.find("\n", pos)
        end = len(content) if nl < 0 else nl + 1
        line = content[pos:end]
        if line.strip() and not line.startswith("#"):
            delimiter = _delimiter(line)
            return (metadata, [h.strip() for h in _split(line.rstrip("\r\n"), delimiter)],
                    delimiter, i, end)
        key, colon, value = line[1:].partition(":")
        if line.startswith("#") and colon and key.strip():
            metadata[key.strip()] = value.strip()
        pos, i = end, i + 1
    raise DataError(f"{where}empty file: no header row and no data")


def csv_head(path: str | os.PathLike[str]) -> tuple[dict[str, str], list[str]]:
    """The ``# key: value`` metadata and the header cells of a logger's CSV."""
    with Path(path).open("rb") as fh:
        data = fh.read(1 << 20)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        text = data.decode("utf-8-sig" if exc.start > len(data) - 4 else "latin-1",
                           errors="ignore")
    try:
        head = _head(text, "")
    except DataError:
        head = _head(_text(path)[0], "")  # metadata longer than the first MiB
    return head[0], head[1]


def _delimiter(line: str) -> str:
    if "," in line:
        return ","
    return next((d for d in (";", "\t") if d in line), ",")


def _split(line: str, delimiter: str) -> list[str]:
    return next(csv.reader([line], delimiter=delimiter))


def missing_columns_error(where: str, missing: Sequence[str], header: Sequence[str],
                          what: str = "the sensor file") -> DataError:
    """The error for columns a mapping names that the file lacks (listing the file's)."""
    return DataError(f"{where}no column {', '.join(repr(m) for m in missing)} (named by {what});"
                     f" the file's columns: {', '.join(repr(h) for h in header)}")


def read_logger_csv(path: str | os.PathLike[str], wanted: Sequence[str],
                    text: Sequence[str] = ()) -> RawColumns:
    """The ``wanted`` columns of a logger's CSV (module doc).

    Parameters
    ----------
    path : path-like
    wanted : sequence of str
        Header texts to read (numbers).
    text : sequence of str
        Those of ``wanted`` to return as strings (ISO 8601 stamps).

    Raises
    ------
    DataError
        Not UTF-8, no header or no rows, a wanted column missing (listing the file's columns),
        a row with another number of fields or a cell that is not a number (naming the line
        and column).
    """
    where = f"{path}: "
    content, encoding = _text(path)
    metadata, header, delimiter, i, offset = _head(content, where)
    missing = [w for w in wanted if w not in header]
    if missing:
        raise missing_columns_error(where, missing, header)
    twice = sorted({w for w in wanted if header.count(w) > 1})
    if twice:
        raise DataError(f"{where}the header names column(s) {twice} more than once; the "
                        "sensor file cannot tell which is meant")
    raw = content[offset:]
    body = raw.rstrip()  # trailing blank lines end the file
    del content
    first = i + 2
    truncated = None
    if "\n" not in raw[len(body):] and "\r" not in raw[len(body):]:  # no line end at all
        cut = body.rfind("\n")
        if len(_split(body[cut + 1:], delimiter)) < len(header):
            truncated = first + body.count("\n")
            body = body[:max(cut, 0)]
    del raw
    units_row = None
    nl = body.find("\n")
    row0 = body if nl < 0 else body[:nl]
    if body and _is_units_row(row0, header, wanted, text, delimiter):
        units_row = [c.strip() for c in _split(row0.rstrip("\r"), delimiter)]
        body = "" if nl < 0 else body[nl + 1:]
        first += 1
    if not body.strip():
        raise DataError(f"{where}no data rows after the header (line {i + 1})")
    if encoding != "utf-8":
        metadata.setdefault("encoding", encoding)
    if units_row is not None:
        metadata.setdefault("units_row", ",".join(units_row))
    # Unique names for Arrow (unwanted columns may repeat), the wanted ones under their own.
    names = [h if h in wanted else f"\0{j}" for j, h in enumerate(header)]
    kinds = {w: pa.string() if w in text else pa.float64() for w in wanted}
    try:
        table = pa_csv.read_csv(
            pa.py_buffer((body + "\n").encode("utf-8")),
            read_options=pa_csv.ReadOptions(column_names=names),
            parse_options=pa_csv.ParseOptions(delimiter=delimiter, ignore_empty_lines=False),
            convert_options=pa_csv.ConvertOptions(
                include_columns=list(dict.fromkeys(wanted)), column_types=kinds,
                null_values=[""], strings_can_be_null=True))
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        _locate(body.splitlines(), header, wanted, text, delimiter, first, where)
        raise DataError(f"{where}could not parse the data rows") from None
    columns = {}
    for w in dict.fromkeys(wanted):
        col = table.column(w)
        if w in text:
            columns[w] = np.asarray(col.to_pylist(), dtype=object)
        else:
            columns[w] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)
    return RawColumns(header, columns, metadata, first, truncated)


def _locate(body: Sequence[str], header: Sequence[str], wanted: Sequence[str],
            text: Sequence[str], delimiter: str, first: int, where: str) -> None:
    """Raise the DataError naming the first row Arrow refused and why."""
    index = {w: header.index(w) for w in wanted if w not in text}
    for k, row in enumerate(body):
        line = first + k
        if not row.strip():
            raise DataError(f"{where}line {line} is empty; expected {len(header)} fields")
        cells = _split(row.rstrip("\r\n"), delimiter)
        if len(cells) != len(header):
            raise DataError(f"{where}line {line} has {len(cells)} fields, the header has "
                            f"{len(header)}")
        for name, j in index.items():
            cell = cells[j].strip()
            if cell and not _number(cell):
                hint = ("; decimal commas are not read: export with decimal points"
                        if _number(cell.replace(",", ".")) else "")
                raise DataError(f"{where}line {line}, column {name!r}: {cell!r} is not a "
                                f"number{hint}")


def parse_iso8601(stamps: np.ndarray, first_line: int, where: str) -> tuple[np.ndarray, str]:
    """ISO 8601 date-time texts (n,) as seconds from the first (float64) and the first stamp
    (UTC when the texts carry a zone, else as written)."""
    bad = [k for k, s in enumerate(stamps) if s is None]
    if bad:
        raise DataError(f"{where}line {first_line + bad[0]}: the time cell is empty")
    arr = pa.array(list(stamps), type=pa.string())
    try:
        ts = arr.cast(pa.timestamp("ns", tz="UTC"))
    except pa.ArrowInvalid:
        try:
            ts = arr.cast(pa.timestamp("ns"))
        except pa.ArrowInvalid as exc:
            for k, s in enumerate(stamps):
                try:
                    pa.array([s]).cast(pa.timestamp("ns"))
                except pa.ArrowInvalid:
                    try:
                        pa.array([s]).cast(pa.timestamp("ns", tz="UTC"))
                    except pa.ArrowInvalid:
                        raise DataError(f"{where}line {first_line + k}: {s!r} is not an ISO "
                                        "8601 date-time (e.g. 2026-05-01T10:00:00.125Z)"
                                        ) from None
            raise DataError(f"{where}the ISO 8601 stamps mix times with and without a zone "
                            f"offset ({exc}); write them all in one form") from None
    ns = np.asarray(ts.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=np.int64)
    seconds = (ns - ns[0]).astype(np.float64) * 1e-9
    return seconds, str(ts[0])
