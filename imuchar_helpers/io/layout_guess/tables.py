"""Guessing a CSV's, a Parquet file's and an LVM file's layout: what each format gives the table guesser."""

from __future__ import annotations

import csv
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout_guess.table import guess_table
from imuchar_helpers.io.layout_guess.text import LayoutGuess, quote
from imuchar_helpers.io.lvm import read_lvm
from imuchar_helpers.io.reading.diagnosis import is_number
from imuchar_helpers.io.reading.source import open_text


def guess_csv(path: Path, rows: int, rate_hz: float | None) -> LayoutGuess:
    """The layout of a CSV from its first ``rows`` rows: delimiter, comments, header, then the column map."""
    try:
        with open_text(path) as handle:
            sample = handle.read(256 * 1024)
    except (UnicodeDecodeError, OSError, EOFError) as exc:
        raise ImucharError(f"{path}: cannot be read as a text table ({type(exc).__name__}); is it a bag, a .ulg or a "
                           "Parquet file with another suffix?") from None
    body = "\n".join(line for line in sample.splitlines() if not line.startswith("#"))
    try:
        delimiter = csv.Sniffer().sniff(body[:20000], delimiters=",;\t ").delimiter
    except csv.Error:
        delimiter = ","
    comments, lines = 0, []
    for line in sample.splitlines()[:-1] if len(sample) == 256 * 1024 else sample.splitlines():
        if line.startswith("#"):
            comments += 1
            continue
        if not line.strip():
            continue
        lines.append([c.strip() for c in next(csv.reader([line], delimiter=delimiter))])
        if len(lines) > rows:
            break
    if not lines:
        raise ImucharError(f"{path}: no data rows to guess a layout from")
    first = lines[0]
    has_header = not all(is_number(cell) for cell in first if cell)
    names = first if has_header else [str(i + 1) for i in range(len(first))]
    data_rows = [r for r in (lines[1:] if has_header else lines) if len(r) == len(names)]
    values = (np.array([[float(c) if is_number(c) else np.nan for c in r] for r in data_rows])
              if data_rows else np.zeros((0, len(names))))
    header = ['format = "csv"', f"header = {'true' if has_header else 'false'}"]
    if comments:
        header.append('comment = "#"')
    if delimiter != ",":
        header.append(f"delimiter = {quote(delimiter)}")
    return guess_table(path, "csv", names, values, named=has_header, header_lines=header, rate_hz=rate_hz)


def guess_parquet(path: Path, rows: int, rate_hz: float | None) -> LayoutGuess:
    """The layout of a Parquet file from its schema and first ``rows`` rows."""
    try:
        handle = pq.ParquetFile(path)
        batch = next(handle.iter_batches(batch_size=rows), None)
    except (pa.ArrowException, OSError) as exc:
        raise ImucharError(f"{path}: cannot be read as Parquet ({exc})") from None
    names = list(handle.schema_arrow.names)
    columns = []
    for name in names:
        array = batch.column(name) if batch is not None else pa.array([], pa.float64())
        kind = array.type
        if pa.types.is_timestamp(kind) or pa.types.is_duration(kind):
            columns.append(
                array.cast(pa.int64()).to_numpy(zero_copy_only=False).astype(float)
                * {"s": 1, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[kind.unit]
            )
        elif pa.types.is_integer(kind) or pa.types.is_floating(kind):
            columns.append(array.to_numpy(zero_copy_only=False).astype(float))
        else:
            columns.append(np.full(len(array), np.nan))
    values = np.column_stack(columns) if columns else np.zeros((0, 0))
    return guess_table(path, "parquet", names, values, named=True, header_lines=['format = "parquet"'], rate_hz=rate_hz)


def guess_lvm(path: Path, rate_hz: float | None) -> LayoutGuess:
    """The layout of a LabVIEW file from its channels (its time is the file's own)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        record = read_lvm(path, fs_hz=rate_hz)
    names = list(record.data.columns)
    header = ['format = "lvm"'] + ([f"sample_rate_hz = {rate_hz:g}  # given on the command line"] if rate_hz else [])
    guess = guess_table(
        path,
        "lvm",
        names,
        record.data.to_numpy(dtype=float),
        named=True,
        header_lines=header,
        rate_hz=rate_hz,
        time_allowed=False,
        rate_known=(record.fs_hz, record.fs_source),
    )
    notes = [f"time: the LVM reader's {record.fs_source}, {record.fs_hz:.6g} Hz"] + [str(w.message) for w in caught]
    return LayoutGuess(path=path, format="lvm", toml=guess.toml, notes=tuple(notes) + guess.notes)
