"""Parquet tables through a layout, read with pyarrow.

A layout with ``format = "parquet"`` maps columns as a CSV layout does: names
(or 1-based indices into the schema), a ``[time]`` column and unit, or
``[layout] sample_rate_hz``. A time column of Arrow's timestamp or duration type
carries its own unit (the layout's ``unit`` is then not used). The decisions are
the CSV reader's: null, NaN or inf in a used column and time that goes backwards
are errors; repeated timestamps are kept and counted; and every sample passes
:mod:`imuchar_helpers.io.validation` (value limits, which catch a corrupt data
page's absurd values, time unit, jumps, rate changes, the rate override). Pages
written with checksums are verified as they are read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import suggest
from imuchar_helpers.io.layout import Column, Layout
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.records import assemble, chosen_devices, wanted_columns
from imuchar_helpers.io.validation import quoted, regular_file

_ARROW_UNIT_TO_S = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


def _name(column: Column, names: list[str], *, path: Path, layout: Layout, what: str) -> str:
    if isinstance(column, int):
        if column > len(names):
            raise ImucharError(f"{path}: the layout {layout.path.name} puts {what} in column {column}, but the table "
                               f"has {len(names)} columns; fix the layout's column numbers")
        return names[column - 1]
    if column not in names:
        hint = suggest(column, names, cutoff=0.6,
                       otherwise=f"the table has {', '.join(names[:12])}{' ...' if len(names) > 12 else ''}")
        raise ImucharError(f"{path}: column '{column}' ({what}) is not in the table; {hint}; fix the layout "
                           f"{layout.path.name}")
    return column


def _numbers(table: pa.Table, name: str, *, path: Path, what: str) -> np.ndarray:
    array = table.column(name)
    if array.null_count:
        first = int(np.argmax(np.asarray(array.is_null())))
        raise ImucharError(f"{path}: column '{name}' ({what}) has {array.null_count} empty value(s), the first in row "
                           f"{first + 1}; fill or drop those rows before analysis")
    kind = array.type
    if pa.types.is_timestamp(kind) or pa.types.is_duration(kind):
        return array.cast(pa.int64()).to_numpy().astype(np.float64) * _ARROW_UNIT_TO_S[kind.unit]
    if not (pa.types.is_integer(kind) or pa.types.is_floating(kind)):
        raise ImucharError(f"{path}: column '{name}' ({what}) holds {kind}, not numbers; map a numeric column in the "
                           "layout")
    return array.to_numpy().astype(np.float64)


def read_parquet(path: str | Path, layout: Layout, *, devices: Sequence[str] | None = None) -> RunData:
    """Read a Parquet file through ``layout`` into a :class:`RunData` in deg/s and m/s².

    Raises
    ------
    ImucharError
        One line naming the file, the column and the fix.
    """
    path = regular_file(path, "a Parquet file")
    chosen = chosen_devices(path, layout, devices)
    wanted = wanted_columns(layout, chosen)
    try:
        handle = pq.ParquetFile(path, page_checksum_verification=True)
    except (pa.ArrowException, OSError) as exc:
        raise ImucharError(f"{path}: cannot be read as Parquet ({quoted(exc, 120)}); check that the file is complete "
                           "or the layout's format") from None
    names = list(handle.schema_arrow.names)
    mapped = {(device, sensor, axis): _name(column, names, path=path, layout=layout, what=f"{device} {sensor} {axis}")
              for device, sensor, axis, column, _ in wanted}
    time_name = None if layout.time_column is None else _name(layout.time_column, names, path=path, layout=layout,
                                                              what="time")
    try:
        table = handle.read(columns=sorted(set(mapped.values()) | ({time_name} if time_name else set())))
    except (pa.ArrowException, OSError) as exc:
        raise ImucharError(f"{path}: cannot be read as Parquet ({quoted(exc, 120)}); the file is damaged: "
                           "copy it again") from None
    n = table.num_rows
    if n == 0:
        raise ImucharError(f"{path}: the table has no rows; record data or point the manifest at the right file")
    columns = {key: _numbers(table, name, path=path, what=" ".join(key)) * to_si
               for (device, sensor, axis, _, to_si), (key, name) in zip(wanted, mapped.items())}
    unit, unit_fixed = layout.time_unit, None
    if time_name is not None:
        time_s = _numbers(table, time_name, path=path, what="time")
        kind = table.column(time_name).type
        if not (pa.types.is_timestamp(kind) or pa.types.is_duration(kind)):
            time_s = time_s * layout.time_unit_to_s
        else:
            unit = kind.unit
            unit_fixed = (f"the column's type ({kind}) gives its unit, so the program that wrote the table stored the "
                          "times in the wrong unit: write them again, or remove [time] and set [layout] sample_rate_hz")
        time_source = "time column"
    else:
        time_s = np.arange(n) / layout.sample_rate_hz
        time_source = "sample_rate_hz (no time column)"
    return assemble(path, layout, time_s, columns, names={k: f"column '{v}'" for k, v in mapped.items()},
                    time_source=time_source, step_name="mean time step", order_by_time=False,
                    stamped=time_name is not None, unit=unit, unit_fixed=unit_fixed,
                    time_name=None if time_name is None else f"column '{time_name}'")
