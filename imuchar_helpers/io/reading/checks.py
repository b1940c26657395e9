"""The checks of a parsed CSV column, naming its line and column: empty cells, NaN or inf written in the file,
values beyond any sensor after unit scaling, and time that goes backwards (a wrapping counter named).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.reading.diagnosis import row_lines
from imuchar_helpers.io.validation import PLAUSIBLE_LIMIT, limit_message


def numeric_column(table: pa.Table, index: int, path: Path, first_data_line: int, what: str) -> np.ndarray:
    """A float column; empty cells, NaN and inf written in the file are errors naming the first line."""
    column = table.column(f"c{index}")
    values = column.to_numpy(zero_copy_only=False).astype(float, copy=False)
    empty = column.is_null().to_numpy(zero_copy_only=False) if column.null_count else None
    if empty is not None:
        first = int(np.argmax(empty))
        line = row_lines(path, first_data_line, [first])[0]
        raise ImucharError(f"{path} line {line}, column {index + 1} ({what}): {int(empty.sum())} empty cell(s) "
                           "starting here; "
                           "fill them or remove those rows before analysis")
    bad = ~np.isfinite(values)
    if bad.any():
        first = int(np.argmax(bad))
        line = row_lines(path, first_data_line, [first])[0]
        nans = int(np.isnan(values).sum())
        infs = int(bad.sum()) - nans
        kinds = " and ".join(k for k in (f"{nans} NaN" if nans else "", f"{infs} infinite" if infs else "") if k)
        raise ImucharError(f"{path} line {line}, column {index + 1} ({what}): {kinds} value(s) starting here; "
                           "remove or fill those rows before analysis")
    return values


def check_scaled(
    values: np.ndarray, raw: np.ndarray, path: Path, first_data_line: int, index: int, what: str, sensor: str, unit: str
) -> None:
    """After unit scaling: finite, and within what any sensor of that kind can read."""
    bad = ~np.isfinite(values)
    limit = PLAUSIBLE_LIMIT.get(sensor)
    if not bad.any() and limit is not None:
        bad = np.abs(values) > limit
        if not bad.any():
            return
        first = int(np.argmax(bad))
        line = row_lines(path, first_data_line, [first])[0]
        raise ImucharError(
            f"{path} line {line}, column {index + 1} ({what}): "
            + limit_message(sensor, float(values[first]), f"{raw[first]:.6g} {unit}")
        )
    if bad.any():
        first = int(np.argmax(bad))
        line = row_lines(path, first_data_line, [first])[0]
        raise ImucharError(
            f"{path} line {line}, column {index + 1} ({what}): {raw[first]:.6g} overflows to infinity when converted "
            "from "
            f"'{unit}'; it is not a reading: check the cell, the unit and the column map"
        )


def check_time_order(
    time_s: np.ndarray, raw: np.ndarray, path: Path, first_data_line: int, index: int, unit: str | None
) -> None:
    """Time never going backwards, else one line naming the first (a wrapping counter's bits named)."""
    steps = np.diff(time_s)
    backwards = steps < 0
    if backwards.any():
        first = int(np.argmax(backwards)) + 1
        line = row_lines(path, first_data_line, [first])[0]
        before, after = raw[first - 1], raw[first]
        wrap = next(
            (
                bits
                for bits in (16, 24, 32, 64)
                if 0.5 * 2.0**bits <= before < 2.0**bits
                and after < 0.5 * 2.0**bits
                and before - after > 0.5 * 2.0**bits
            ),
            None,
        )
        if wrap is not None:
            raise ImucharError(
                f"{path} line {line}, column {index + 1} (time): the time counter wraps around ({before:.10g} then "
                f"{after:.10g} "
                f"{unit}: an unsigned {wrap}-bit counter restarting at 0); unwrap it (add 2^{wrap} after each wrap) "
                "or split the file at the wrap"
            )
        raise ImucharError(
            f"{path} line {line}, column {index + 1} (time): time goes backwards "
            f"({time_s[first - 1]:.6g} s then {time_s[first]:.6g} s); sort the rows by time or split the file into runs"
        )
