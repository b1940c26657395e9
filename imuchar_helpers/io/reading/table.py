"""Parsing a CSV through its layout: the lines before the data (:func:`preamble`), the columns the layout maps
(:func:`map_columns`), and the table itself through pyarrow, hashed as it is read (:func:`read_table`).
"""

from __future__ import annotations

import csv
import gzip
import hashlib
import io
import zlib
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import suggest
from imuchar_helpers.io.layout import Column, Layout
from imuchar_helpers.io.reading.diagnosis import diagnose, is_number
from imuchar_helpers.io.reading.source import bytes_fault, gzip_reason, open_text
from imuchar_helpers.io.validation import mapped_twice, quoted


def preamble(path: Path, layout: Layout) -> tuple[int, list[str] | None, int]:
    """Count the leading comment lines, read the header, count the columns of the first data row."""
    skipped = 0
    header = None
    try:
        with open_text(path) as handle:
            reader = csv.reader(handle, delimiter=layout.delimiter)
            for row in reader:
                if layout.comment and row and row[0].lstrip().startswith(layout.comment):
                    skipped += 1
                    continue
                if not row or all(not cell.strip() for cell in row):
                    skipped += 1
                    continue
                if layout.header and header is None:
                    header = [cell.strip() for cell in row]
                    if all(cell and is_number(cell) for cell in header):
                        raise ImucharError(
                            f"{path} line {reader.line_num}: the header row is all numbers "
                            f"({quoted(', '.join(header[:4]))}"
                            f"{' ...' if len(header) > 4 else ''}), so the file has no header; set header = false in "
                            f"[layout] of {layout.path.name} and give the columns as 1-based indices"
                        )
                    continue
                return skipped, header, len(row)
    except (UnicodeDecodeError, csv.Error) as exc:
        fault = bytes_fault(path)
        if fault:
            raise ImucharError(fault) from None
        raise ImucharError(
            f"{path}: line {skipped + 1} is not CSV ({quoted(exc)}); check the layout's delimiter"
        ) from None
    except (OSError, EOFError, zlib.error) as exc:
        raise ImucharError(gzip_reason(path, exc)) from None
    if layout.header and header is None:
        raise ImucharError(f"{path}: the file is empty; it needs a header row and data rows")
    if header is not None:
        raise ImucharError(
            f"{path}: the file has a header but no data rows; record data or point the manifest at the right file"
        )
    raise ImucharError(f"{path}: the file is empty; point the manifest at a CSV with data rows")


def _column_index(
    column: Column, header: list[str] | None, n_columns: int, *, path: Path, layout: Layout, what: str
) -> int:
    """0-based index of a layout column (a header name or a 1-based index)."""
    if isinstance(column, int):
        if column > n_columns:
            raise ImucharError(
                f"{path}: the layout {layout.path.name} puts {what} in column {column}, but the file has "
                f"{n_columns} columns; check the delimiter ({layout.delimiter!r}) or the layout's column numbers"
            )
        return column - 1
    if header is None:
        raise ImucharError(
            f"{layout.path}: {what} is given by name ('{column}') but the layout says header = false; "
            "use a 1-based column index"
        )
    if column not in header:
        names = set(_layout_names(layout))
        if not set(header) & names:
            line = layout.delimiter.join(header)
            other = next(
                (
                    d
                    for d in (",", ";", "\t", "|", " ")
                    if d != layout.delimiter and set(c.strip() for c in line.split(d)) & names
                ),
                None,
            )
            if other is not None:
                raise ImucharError(
                    f"{path}: column '{column}' ({what}) is not in the header (only one column was "
                    "found: check the "
                    f"layout's delimiter; the header is separated by {other!r}, the layout "
                    f"{layout.path.name} says "
                    f"{layout.delimiter!r})"
                )
            # Nothing of the layout is in this first line: it may not be a recording at all, so none of it is quoted.
            raise ImucharError(
                f"{path}: none of the columns of the layout {layout.path.name} (such as '{column}') is "
                "in the file's "
                "first line, so it is not the header this layout describes; point the run at the "
                "recording, or "
                "fix the layout's column names or delimiter"
            )
        hint = suggest(
            column,
            header,
            cutoff=0.6,
            otherwise=f"the header has {quoted(', '.join(header[:12]))}{' ...' if len(header) > 12 else ''}",
        )
        delim = " (only one column was found: check the layout's delimiter)" if len(header) == 1 else ""
        raise ImucharError(
            f"{path}: column '{column}' ({what}) is not in the header{delim}; {hint}; fix the layout {layout.path.name}"
        )
    return header.index(column)


def _layout_names(layout: Layout) -> list[str]:
    """Every column name the layout maps (time included)."""
    names = [layout.time_column] if isinstance(layout.time_column, str) else []
    return names + [
        c for device in layout.devices.values() for spec in device.values() for c in spec.columns if isinstance(c, str)
    ]


def _named(header: list[str] | None, index: int) -> str:
    return f" ('{header[index]}')" if header and index < len(header) else ""


@dataclass(frozen=True)
class ColumnMap:
    """Where a layout's columns are in a CSV, from its first lines.

    Attributes
    ----------
    skipped : int
        Comment and blank lines before the header (or the data).
    header : list of str or None
        The header's names (None with ``header = false``).
    n_columns : int
        The columns of the first data row.
    time_index : int or None
        The time column's 0-based index (None when the layout gives the rate).
    used : dict of int to str
        Every mapped column's 0-based index and what it holds ("time", "imu gyro x").
    wanted : list of tuple
        (device, sensor, axis, index, factor to deg/s or m/s², unit) of every mapped axis.
    """

    skipped: int
    header: list[str] | None
    n_columns: int
    time_index: int | None
    used: dict[int, str]
    wanted: list[tuple[str, str, str, int, float, str]]


def map_columns(path: Path, layout: Layout, devices: tuple[str, ...] | None) -> ColumnMap:
    """The layout's columns for ``devices`` (default: all) found in the CSV at ``path``, each mapped once."""
    chosen = devices if devices is not None else tuple(layout.devices)
    for device in chosen:
        if device not in layout.devices:
            raise ImucharError(
                f"{path}: device '{device}' is not in the layout {layout.path.name}; its devices are "
                f"{', '.join(layout.devices)}"
            )

    skipped, header, n_columns = preamble(path, layout)
    used: dict[int, str] = {}

    def claim(index: int, what: str) -> None:
        if index in used:
            raise mapped_twice(layout.path, f"column {index + 1}{_named(header, index)}", used[index], what)
        used[index] = what

    time_index = None
    if layout.time_column is not None:
        time_index = _column_index(layout.time_column, header, n_columns, path=path, layout=layout, what="time")
        claim(time_index, "time")
    wanted: list[tuple[str, str, str, int, float, str]] = []
    for device in chosen:
        for sensor, spec in layout.devices[device].items():
            for axis, column in zip(spec.axes, spec.columns):
                what = f"{device} {sensor} {axis}"
                index = _column_index(column, header, n_columns, path=path, layout=layout, what=what)
                claim(index, what)
                wanted.append((device, sensor, axis, index, spec.to_si, spec.unit))
    return ColumnMap(skipped, header, n_columns, time_index, used, wanted)


class _HashingReader(io.RawIOBase):
    """A read-only stream over a file that hashes every byte handed out, so the digest is of the bytes parsed."""

    def __init__(self, handle):
        self.handle = handle
        self.digest = hashlib.sha256()
        self.size = 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        n = self.handle.readinto(buffer)
        if n:
            self.digest.update(memoryview(buffer)[:n])
            self.size += n
        return n or 0

    def finish(self) -> str:
        while self.read(1 << 20):
            pass
        return self.digest.hexdigest()


def read_table(
    path: Path, layout: Layout, skipped: int, used: dict[int, str], n_columns: int
) -> tuple[pa.Table, list[str], str]:
    """The used columns as float64 through pyarrow, the repairs made and the sha256 of the bytes parsed."""
    names = [f"c{i}" for i in range(n_columns)]
    read_options = pacsv.ReadOptions(skip_rows=skipped + (1 if layout.header else 0), column_names=names)
    parse_options = pacsv.ParseOptions(delimiter=layout.delimiter)
    convert_options = pacsv.ConvertOptions(
        include_columns=[f"c{i}" for i in sorted(used)],
        column_types={f"c{i}": pa.float64() for i in used},
        null_values=[""],  # an empty cell is "empty", never mistaken for a NaN written in the file
    )
    try:
        with open(path, "rb") as handle:
            hashed = _HashingReader(handle)
            source = (
                gzip.GzipFile(fileobj=io.BufferedReader(hashed, 1 << 20), mode="rb")
                if path.suffix == ".gz"
                else io.BufferedReader(hashed, 1 << 20)
            )
            table = pacsv.read_csv(
                source, read_options=read_options, parse_options=parse_options, convert_options=convert_options
            )
            if path.suffix == ".gz":
                source.read()  # to the end of the gzip data: a truncated or trailing-garbage file fails here
            return table, [], hashed.finish()
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        message, drop_line = diagnose(path, layout, skipped, used, n_columns)
        if drop_line is None:
            raise ImucharError(message) from None
    except (OSError, EOFError, zlib.error) as exc:
        fault = gzip_reason(path, exc)
        raise ImucharError(fault) from None
    # The only problem is a truncated last line (a recording cut off mid-write): drop it and say so.
    raw = path.read_bytes()
    digest = hashlib.sha256(raw).hexdigest()
    text = (gzip.decompress(raw) if path.suffix == ".gz" else raw).decode("utf-8-sig")
    text = "".join(line for number, line in enumerate(text.splitlines(keepends=True), start=1) if number != drop_line)
    table = pacsv.read_csv(
        io.BytesIO(text.encode()),
        read_options=read_options,
        parse_options=parse_options,
        convert_options=convert_options,
    )
    return table, [f"{path} line {drop_line}: truncated last line dropped (it had fewer columns than the rest)"], digest
