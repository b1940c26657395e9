"""Reading a run's CSV through its layout into one :class:`~imuchar_helpers.io.reading.run_data.RunData`."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from imuchar_helpers.errors import ImucharWarning
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading.checks import check_scaled, check_time_order, numeric_column
from imuchar_helpers.io.reading.diagnosis import csv_locator, first_row_line
from imuchar_helpers.io.reading.run_data import RunData, sample_rate
from imuchar_helpers.io.reading.source import check_source, check_unchanged
from imuchar_helpers.io.reading.table import ColumnMap, map_columns, read_table
from imuchar_helpers.io.validation import check_time


def read_run(path: str | Path, layout: Layout, *, devices: tuple[str, ...] | None = None) -> RunData:
    """Read a CSV through ``layout`` into a :class:`RunData` in deg/s and m/s².

    Parameters
    ----------
    path : str or Path
        The CSV file (a ``.gz`` file is read through gzip). It is never modified.
    layout : Layout
        Where each column is and its unit.
    devices : tuple of str, optional
        Only these of the layout's devices.

    Raises
    ------
    ImucharError
        One line naming the file, the line or column, and the fix.
    """
    path = check_source(path)
    before = os.stat(path)
    columns = map_columns(path, layout, devices)
    table, repairs, digest = read_table(path, layout, columns.skipped, columns.used, columns.n_columns)
    check_unchanged(path, before)
    n = table.num_rows
    first_line = first_row_line(path, layout, columns.skipped)
    frame = _channels(table, columns, path, first_line)
    time_s = _time_base(table, columns, layout, path, first_line)
    rate, rate_source = sample_rate(layout, n, *time_s[[0, -1]] if n else (0.0, 0.0), source=path)
    repairs += check_time(
        path,
        layout,
        time_s,
        rate_hz=rate,
        rate_source=rate_source,
        stamped=columns.time_index is not None,
        unit=layout.time_unit,
        locate=csv_locator(path, first_line),
    )
    for message in repairs:
        warnings.warn(message, ImucharWarning, stacklevel=2)
    return RunData(
        source=path,
        time_s=np.ascontiguousarray(time_s, dtype=float),
        channels=frame,
        sample_rate_hz=float(rate),
        rate_source=rate_source,
        warnings=tuple(repairs),
        sha256=digest,
    )


def _channels(table: pa.Table, columns: ColumnMap, path: Path, first_line: int) -> pd.DataFrame:
    """The mapped columns in deg/s and m/s², checked, one (device, sensor, axis) column each."""
    out: dict[tuple[str, str, str], np.ndarray] = {}
    for device, sensor, axis, index, to_si, unit in columns.wanted:
        raw = numeric_column(table, index, path, first_line, columns.used[index])
        values = raw * to_si
        check_scaled(values, raw, path, first_line, index, columns.used[index], sensor, unit)
        out[(device, sensor, axis)] = values
    frame = pd.DataFrame(out)
    frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["device", "sensor", "axis"])
    return frame


def _time_base(table: pa.Table, columns: ColumnMap, layout: Layout, path: Path, first_line: int) -> np.ndarray:
    """The time column in s (checked), or the sample times the layout's rate gives."""
    time_index = columns.time_index
    if time_index is None:
        return np.arange(table.num_rows) / layout.sample_rate_hz
    raw_time = numeric_column(table, time_index, path, first_line, "time")
    time_s = raw_time * layout.time_unit_to_s
    check_scaled(time_s, raw_time, path, first_line, time_index, "time", "time", layout.time_unit)
    check_time_order(time_s, raw_time, path, first_line, time_index, layout.time_unit)
    return time_s
