"""CSV and plain-text records: one column, or named columns with an optional time column.

Numbers are parsed by numpy/Python, never by the process locale. The delimiter is a comma,
a semicolon, a tab or white space; with a semicolon, tab or white space a decimal comma
(``0,125``) is read as a decimal point. Comment lines start with ``#`` and may give
``# fs_hz = 12000`` and ``# rpm = 1797``. A time column (``time``, ``t``, ``time_s``,
``time_ms``, ``time [s]``, ...) gives the rate; without a header, two columns whose first
is evenly increasing are read as time and signal.
"""

from __future__ import annotations

import io
import itertools
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    check_count,
    finish,
    positive_number,
)

_FMT = "csv"
_COMMENT_FIELD = re.compile(
    r"^#\s*(fs_hz|fs|sampling_rate|sample_rate|rpm)\s*[:=]\s*(\S+)", re.IGNORECASE
)
_TIME_NAMES = {"time": 1.0, "t": 1.0, "time_s": 1.0, "times": 1.0, "seconds": 1.0, "s": 1.0}
_TIME_NAMES_MS = {"time_ms": 1e-3, "t_ms": 1e-3, "ms": 1e-3}
_COMMENT_LINE = re.compile(r"^[ \t]*#.*$", re.MULTILINE)
_DATA_LINE = re.compile(r"^[ \t]*[^#\s]", re.MULTILINE)
_UNIT = re.compile(r"^(?P<name>.*?)\s*[\[(](?P<unit>[^\])]*)[\])]\s*$")
# More columns than this is not a record (and would only cost time to split and name).
MAX_COLUMNS = 1024
# Steps of a time column may differ from their mean by this share (printed times are rounded).
_TIME_STEP_TOLERANCE = 0.1


@dataclass(frozen=True)
class _Table:
    body: str  # the data lines (comment and blank lines may remain), header removed
    first_line: int  # 1-based line number in the file of the first line of ``body``
    header: list[str] | None
    delimiter: str | None  # None: white space
    n_columns: int
    comments: dict[str, float]

    def rows(self) -> Iterator[tuple[int, str]]:
        """(line number, stripped line) of each data line: for error messages only."""
        return _rows(self.body, self.first_line)

    @property
    def max_rows(self) -> int:
        """An upper bound of the number of data lines, at C speed."""
        return self.body.count("\n") + 1

    def count_rows(self) -> int:
        return len(_DATA_LINE.findall(self.body))

    def line_of_row(self, row: int) -> int:
        return next(itertools.islice(self.rows(), row, None))[0]


def _rows(text: str, first_line: int) -> Iterator[tuple[int, str]]:
    """Lazily: a large file is never split into a list of lines."""
    position, number = 0, first_line
    while position <= len(text):
        end = text.find("\n", position)
        end = len(text) if end < 0 else end
        stripped = text[position:end].strip()
        if stripped and not stripped.startswith("#"):
            yield number, stripped
        position, number = end + 1, number + 1


def _text(data: bytes | memoryview) -> str:
    raw = bytes(data)
    if b"\x00" in raw[:4096]:
        raise ReaderError(
            "csv: binary data (NUL bytes): not a text file; UTF-16 is not supported",
            source_format=_FMT,
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")  # numbers are ASCII; only a header could be non-UTF-8


def _delimiter(line: str) -> str | None:
    for candidate in ("\t", ";", ","):
        if candidate in line:
            return candidate
    return None


def _split(line: str, delimiter: str | None) -> list[str]:
    n_fields = line.count(delimiter) + 1 if delimiter else len(line.split(None, MAX_COLUMNS))
    if n_fields > MAX_COLUMNS:
        raise ReaderError(
            f"csv: a line of {n_fields if delimiter else 'more than ' + str(MAX_COLUMNS)} "
            f"fields: a record has at most {MAX_COLUMNS} columns",
            source_format=_FMT,
        )
    fields = line.split(delimiter) if delimiter else line.split()
    return [f.strip().strip('"').strip("'").strip() for f in fields]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _comment_value(key: str, value: str, number: int) -> float:
    try:
        return float(value.replace(",", "."))
    except ValueError:
        raise ReaderError(
            f"csv: line {number}: {key} in a comment must be a number, got {value!r}",
            source_format=_FMT,
        ) from None


def _comments(text: str) -> dict[str, float]:
    comments: dict[str, float] = {}
    if "#" not in text:
        return comments
    for line in _COMMENT_LINE.finditer(text):
        match = _COMMENT_FIELD.match(line[0].strip())
        if match:
            key = "rpm" if match[1].lower() == "rpm" else "fs_hz"
            number = text.count("\n", 0, line.start()) + 1
            comments[key] = _comment_value(match[1], match[2], number)
    return comments


def _table(text: str) -> _Table:
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    comments = _comments(text)
    rows = _rows(text, 1)
    first = next(rows, None)
    if first is None:
        raise ReaderError("csv: no data lines (the file is empty)", source_format=_FMT)
    first_data = _uncommented(first[1])
    delimiter = _delimiter(first_data)
    fields = _split(first_data, delimiter)
    if all(_is_number(f.replace(",", ".") if delimiter != "," else f) for f in fields):
        return _Table(text, 1, None, delimiter, len(fields), comments)
    second = next(rows, None)
    if second is None:
        raise ReaderError(
            f"csv: a header ({', '.join(fields)}) but no data lines", source_format=_FMT
        )
    # The first data line tells the delimiter: a header may hold spaces, commas, units.
    second_data = _uncommented(second[1])
    delimiter = _delimiter(second_data)
    header = _split(first[1], delimiter)
    n_columns = len(_split(second_data, delimiter))
    if n_columns == 1:
        header = [first[1].strip('"').strip("'")]
    elif len(header) != n_columns:
        raise ReaderError(
            f"csv: the header (line {first[0]}) has {len(header)} names but line "
            f"{second[0]} has {n_columns} fields",
            source_format=_FMT,
        )
    body_start = _nth_line_end(text, first[0])
    return _Table(text[body_start:], first[0] + 1, header, delimiter, n_columns, comments)


def _uncommented(line: str) -> str:
    return line.split("#", 1)[0].strip()


def _nth_line_end(text: str, line: int) -> int:
    """Offset just past the end of 1-based ``line``."""
    position = 0
    for _ in range(line):
        found = text.find("\n", position)
        if found < 0:
            return len(text)
        position = found + 1
    return position


def _locate_error(table: _Table, decimal_comma: bool) -> ReaderError:
    """The first line that does not parse, named by its line number in the file."""
    for number, line in table.rows():
        fields = _split(_uncommented(line), table.delimiter)
        if len(fields) != table.n_columns:
            return ReaderError(
                f"csv: line {number} has {len(fields)} fields, expected {table.n_columns}",
                source_format=_FMT,
            )
        for column, field in enumerate(fields):
            text = field.replace(",", ".") if decimal_comma else field
            if not _is_number(text):
                what = "an empty field" if not field else f"{field!r}, not a number"
                return ReaderError(
                    f"csv: line {number}, column {column + 1}: {what}", source_format=_FMT
                )
    return ReaderError("csv: the numbers could not be parsed", source_format=_FMT)


def _parse(table: _Table) -> np.ndarray:
    body = table.body
    decimal_comma = table.delimiter != "," and "," in body
    if decimal_comma:
        body = body.replace(",", ".")
    try:
        values = np.loadtxt(
            io.StringIO(body),
            delimiter=table.delimiter,
            dtype=np.float64,
            ndmin=2,
            quotechar='"',
            comments="#",
        )
    except ValueError:
        raise _locate_error(table, decimal_comma) from None
    if values.shape[1] != table.n_columns:
        raise _locate_error(table, decimal_comma)
    return values


def _time_scale(name: str) -> float | None:
    """Seconds per unit if ``name`` names a time column, else None."""
    key = name.strip().lower()
    match = _UNIT.match(key)
    if match:
        base, unit = match["name"].strip(), match["unit"].strip()
        if base in ("time", "t"):
            return {"s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6}.get(unit)
        return None
    key = key.replace(" ", "_")
    return _TIME_NAMES.get(key, _TIME_NAMES_MS.get(key))


def _evenly_increasing(t: np.ndarray) -> bool:
    steps = np.diff(t)
    if steps.size == 0 or not np.all(steps > 0):
        return False
    mean = (t[-1] - t[0]) / steps.size
    return bool(np.all(np.abs(steps - mean) <= _TIME_STEP_TOLERANCE * mean))


def _fs_from_time(t: np.ndarray, scale: float, name: str, table: _Table) -> float:
    if t.size < 2:
        raise ReaderError(
            f"csv: time column {name!r} needs at least 2 rows to give a rate", source_format=_FMT
        )
    if not np.all(np.isfinite(t)):
        bad = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ReaderError(
            f"csv: time column {name!r}: line {table.line_of_row(bad)} is not finite",
            source_format=_FMT,
        )
    steps = np.diff(t)
    mean = (t[-1] - t[0]) / steps.size
    off = np.flatnonzero((steps <= 0) | (np.abs(steps - mean) > _TIME_STEP_TOLERANCE * abs(mean)))
    if off.size:
        i = int(off[0])
        raise ReaderError(
            f"csv: time column {name!r} is not evenly increasing: the step to line "
            f"{table.line_of_row(i + 1)} is {steps[i]:.6g}, the mean step is {mean:.6g}",
            source_format=_FMT,
        )
    return positive_number(1.0 / (mean * scale), _FMT, f"rate from time column {name!r}")


def _pick_column(
    table: _Table, names: list[str], channel: str | int | None, skip: int | None
) -> int:
    if channel is not None:
        if isinstance(channel, int) or str(channel).strip().isdigit():
            index = int(channel)
            if not 0 <= index < table.n_columns:
                raise ReaderError(
                    f"csv: no column {index}: the file has {table.n_columns} "
                    f"(0..{table.n_columns - 1})",
                    source_format=_FMT,
                )
            return index
        wanted = str(channel).strip().lower()
        for index, name in enumerate(names):
            if name.strip().lower() == wanted:
                return index
        raise ReaderError(
            f"csv: no column named {channel!r} (columns: {', '.join(names)})", source_format=_FMT
        )
    candidates = [i for i in range(table.n_columns) if i != skip]
    if len(candidates) == 1:
        return candidates[0]
    for index in candidates:
        if names[index].strip().lower() == "signal":
            return index
    shown = ", ".join(names[i] for i in candidates)
    raise ReaderError(
        f"csv: {len(candidates)} data columns ({shown}): choose one with channel "
        "(a name or a 0-based index)",
        source_format=_FMT,
    )


def decode_csv(
    source: Input, *, channel: str | int | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
    table = _table(_text(source.read()))
    if max_samples is not None and table.max_rows > max_samples:
        check_count(table.count_rows(), max_samples, _FMT, "file")
    values = _parse(table)
    names = table.header or [str(i) for i in range(table.n_columns)]
    time_index: int | None = None
    scale = 1.0
    if table.header is not None:
        for index, name in enumerate(table.header):
            found = _time_scale(name)
            if found is not None:
                time_index, scale = index, found
                break
    elif table.n_columns == 2 and channel is None and _evenly_increasing(values[:, 0]):
        time_index = 0
    column = _pick_column(table, names, channel, time_index)
    fs_hz = table.comments.get("fs_hz")
    if fs_hz is not None:
        fs_hz = positive_number(fs_hz, _FMT, "fs_hz in a comment")
    if time_index is not None and time_index != column:
        fs_hz = _fs_from_time(values[:, time_index], scale, names[time_index], table)
    rpm = table.comments.get("rpm")
    if rpm is not None:
        rpm = positive_number(rpm, _FMT, "rpm in a comment")
    metadata: dict[str, Any] = {"n_columns": table.n_columns}
    if table.header is not None:
        metadata["columns"] = table.header
    if time_index is not None:
        metadata["time_column"] = names[time_index]
    return finish(
        values[:, column],
        fmt=_FMT,
        what=f"column {names[column]!r}" if table.header else f"column {column}",
        max_samples=max_samples,
        fs_hz=fs_hz,
        rpm=rpm,
        channel=names[column] if table.n_columns > 1 else None,
        metadata=metadata,
    )
