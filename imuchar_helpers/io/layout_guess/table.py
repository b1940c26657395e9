"""The column map of a table (CSV, Parquet, LVM) guessed from its names and values: the time column, then the
sensors by name, else numeric columns in threes told apart by their magnitudes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import comment_text
from imuchar_helpers.io.layout_guess.evidence import accel_unit, gyro_unit, time_unit_from_values
from imuchar_helpers.io.layout_guess.names import is_time_name, parse_name
from imuchar_helpers.io.layout_guess.text import LayoutGuess, column_ref, name_line, quote, sensor_table
from imuchar_helpers.io.validation import table_rows
from imuchar_helpers.units import AXES, STANDARD_GRAVITY_M_S2


def guess_table(
    path: Path,
    fmt: str,
    names: list[str],
    values: np.ndarray,
    *,
    named: bool,
    header_lines: list[str],
    rate_hz: float | None,
    time_allowed: bool = True,
    rate_known: tuple[float, str] | None = None,
) -> LayoutGuess:
    """The column map of a table (CSV, Parquet, LVM): time, then sensors by name, then by values."""
    notes: list[str] = []
    n_columns = len(names)
    out = [
        f"# Layout guessed by imuchar from {comment_text(path.name)}. Lines marked GUESS rest on the evidence "
        "beside them: check them.",
        "",
        "[layout]",
        name_line(path),
        *header_lines,
    ]
    layout_end = len(out)
    finite = np.isfinite(values) if values.size else np.zeros((0, n_columns), dtype=bool)
    numeric = [i for i in range(n_columns) if values.shape[0] and finite[:, i].mean() > 0.9]

    time_index, time_unit, time_basis, column_basis = (
        _time_column(path, fmt, names, values, named=named, numeric=numeric) if time_allowed else (None, None, "", "")
    )
    rate = rate_hz
    if rate_known is not None:
        rate = rate_known[0]
    if time_index is not None:
        rate = _time_lines(
            out,
            notes,
            names,
            values,
            time_index,
            time_unit,
            time_basis,
            column_basis,
            named=named,
            rate=rate,
            rate_hz=rate_hz,
        )
    needs_rate = False
    if time_index is None and rate_known is None and time_allowed:
        needs_rate = _rate_lines(out, notes, layout_end, rate_hz)

    used = {time_index} if time_index is not None else set()
    groups, units = _named_groups(names, used, notes) if named else ({}, {})
    sensor_lines = _named_sensor_lines(groups, units, names, values, named=named, rate=rate, notes=notes)
    if not groups:
        sensor_lines = _unnamed_sensor_lines(path, names, values, numeric, used, named=named, rate=rate, notes=notes)
    out += sensor_lines
    return LayoutGuess(path=path, format=fmt, toml="\n".join(out) + "\n", notes=tuple(notes), needs_rate=needs_rate)


def _time_column(
    path: Path, fmt: str, names: list[str], values: np.ndarray, *, named: bool, numeric: list[int]
) -> tuple[int | None, str | None, str, str]:
    """(index, unit, the unit's evidence, the column's evidence) of the time column: by its name, else the first
    column that increases on every row; (None, None, "", "") when there is none.
    """
    time_index, time_unit, time_basis, column_basis = None, None, "", ""
    for i, name in enumerate(names):
        unit = is_time_name(name) if named else None
        if unit is not None:
            time_index, column_basis = i, "its name"
            if unit:
                time_unit, time_basis = unit, f"the name '{name}'"
            break
    if time_index is None and values.shape[0] > 2:
        for i in numeric:
            column = values[:, i]
            steps = np.diff(column[np.isfinite(column)])
            if steps.size and np.all(steps > 0) and not np.allclose(steps, 1.0):
                time_index, column_basis = i, "the first column that increases on every row"
                break
    if time_index is not None and time_unit is None:
        time_unit, time_basis = (
            time_unit_from_values(values[:, time_index], table_rows(path, fmt, values.shape[0]))
            if values.shape[0] > 2
            else ("s", "nothing: CHECK")
        )
    return time_index, time_unit, time_basis, column_basis


def _time_lines(
    out: list[str],
    notes: list[str],
    names: list[str],
    values: np.ndarray,
    time_index: int,
    time_unit: str,
    time_basis: str,
    column_basis: str,
    *,
    named: bool,
    rate: float | None,
    rate_hz: float | None,
) -> float | None:
    """The [time] table and its notes; returns the rate (the one known, else the time column's)."""
    column = values[:, time_index] * {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[time_unit]
    span = column[-1] - column[0] if column.size > 1 else 0
    rate = rate or ((column.size - 1) / span if span > 0 else None)
    ref = column_ref(names[time_index], time_index, named)
    out += [
        "",
        "[time]",
        f"column = {ref}  # GUESS: {comment_text(column_basis)}",
        f"unit = {quote(time_unit)}  # GUESS: from {comment_text(time_basis)}",
    ]
    notes.append(
        f"time: column {ref} ({column_basis}), unit {time_unit} from {time_basis}, {rate:.6g} Hz (GUESS)"
        if rate
        else f"time: column {ref} ({column_basis}), unit {time_unit} from {time_basis} (GUESS)"
    )
    if rate_hz:
        notes.append(
            f"time: the file has a time column, so the rate given ({rate_hz:g} Hz) is not written; the time "
            "column gives it"
        )
    return rate


def _rate_lines(out: list[str], notes: list[str], position: int, rate_hz: float | None) -> bool:
    """A table without a time column: the rate given, or a commented line to fill in; True when the rate is needed."""
    if rate_hz:
        out.insert(position, f"sample_rate_hz = {rate_hz:g}  # given on the command line (the file has no time column)")
        notes.append(f"time: no time column; the rate {rate_hz:g} Hz was given")
        return False
    out[position:position] = [
        "# The file has no time column, and its rate cannot be read from the numbers: give the rate it",
        "# was recorded at (Hz) and remove the leading '# ' (or pass RATE=... to make new-layout / make quick).",
        "# sample_rate_hz = <rate in Hz>",
    ]
    notes.append(
        "time: the file has no time column; the rate is NOT guessed: set sample_rate_hz (RATE=...) to the "
        "rate it was recorded at"
    )
    return True


def _named_groups(names: list[str], used: set, notes: list[str]) -> tuple[dict, dict]:
    """The columns whose names say sensor and axis, by (device, sensor): ``{axis: index}`` and the unit the names give.

    Adds each column taken to ``used``; a second column for an axis already mapped is left out (with a note).
    """
    groups: dict[tuple[str, str], dict[str, int]] = {}
    units: dict[tuple[str, str], str | None] = {}
    skipped: list[str] = []
    for i, name in enumerate(names):
        if i in used:
            continue
        parsed = parse_name(name)
        if parsed is None:
            continue
        key = (parsed.device, parsed.sensor)
        axis = parsed.axis or "x"
        if axis in groups.get(key, {}) or (parsed.axis is None and groups.get(key)):
            skipped.append(name)
            continue
        groups.setdefault(key, {})[axis] = i
        units.setdefault(key, parsed.unit)
        used.add(i)
    if skipped:
        notes.append(
            f"columns {', '.join(skipped)} also look like sensor axes already mapped; not used (GUESS: the "
            "first of each was kept)"
        )
    return groups, units


def _named_sensor_lines(
    groups: dict,
    units: dict,
    names: list[str],
    values: np.ndarray,
    *,
    named: bool,
    rate: float | None,
    notes: list[str],
) -> list[str]:
    """The sensor tables of the columns mapped by name, each unit from the names, else from the values."""
    sensor_lines: list[str] = []
    for (device, sensor), axes in groups.items():
        order = [a for a in AXES if a in axes]
        index = [axes[a] for a in order]
        refs = [column_ref(names[i], i, named) for i in index]
        named_axes = all(parse_name(names[i]).axis for i in index)
        unit, basis = units[(device, sensor)], "the unit in the column names"
        if unit is None and values.shape[0] > 1:
            block = values[:, index]
            unit, basis = accel_unit(block) if sensor == "accel" else gyro_unit(block, rate)
        unit = unit or ("m/s^2" if sensor == "accel" else "deg/s")
        axis_note = "" if named_axes else "the name gives no axis: x by default; set the axis this sensor measures"
        sensor_lines += sensor_table(device, sensor, refs, order, unit, basis, axis_note)
        notes.append(
            f"{device} {sensor}: columns {', '.join(refs)} as {', '.join(order)} by name; unit {unit} from "
            f"{basis} (GUESS)"
        )
    return sensor_lines


def _unnamed_sensor_lines(
    path: Path,
    names: list[str],
    values: np.ndarray,
    numeric: list[int],
    used: set,
    *,
    named: bool,
    rate: float | None,
    notes: list[str],
) -> list[str]:
    """No column named a sensor: the numeric columns in threes (at most two), told apart by their magnitudes."""
    n_columns = len(names)
    rest = [i for i in numeric if i not in used]
    what = "names not recognised" if named else "no header"
    if not rest:
        raise ImucharError(f"{path}: no numeric columns to map besides time; check the file (or its delimiter)")
    chunks = [rest[k : k + 3] for k in range(0, len(rest), 3)]
    if len(rest) > 6:
        notes.append(
            f"{len(rest)} numeric columns without usable names: the first six are mapped, the rest "
            f"({', '.join(column_ref(names[i], i, named) for i in rest[6:])}) are not; CHECK"
        )
        chunks = chunks[:2]
    sensor_lines: list[str] = []
    for chunk, (sensor, magnitude) in zip(chunks, _chunk_kinds(values, chunks)):
        block = values[:, chunk]
        unit, basis = accel_unit(block) if sensor == "accel" else gyro_unit(block, rate)
        refs = [column_ref(names[i], i, named) for i in chunk]
        why = f"|mean| {magnitude:.4g} is gravity" if sensor == "accel" else f"|mean| {magnitude:.4g} is not gravity"
        axes_note = (
            ""
            if len(chunk) == 3
            else "a single-axis sensor: x by default; set the axis it measures"
            if len(chunk) == 1
            else ""
        )
        which = f"columns {', '.join(refs)} are" if len(refs) > 1 else f"column {refs[0]} is"
        sensor_lines += [
            "",
            f"# GUESS: {which} {'a gyro' if sensor == 'gyro' else 'an accelerometer'}: {why} "
            f"({comment_text(what)})" + ("; taken in x, y, z order" if len(refs) > 1 else ""),
        ]
        sensor_lines += sensor_table("imu", sensor, refs, list(AXES[: len(chunk)]), unit, basis, axes_note)
        notes.append(
            f"imu {sensor}: columns {', '.join(refs)} ({what}), because {why}; unit {unit} from {basis} (GUESS)"
        )
    preview = ", ".join(
        (f"{i + 1}: {names[i]}" if named else f"{i + 1}")
        + (f" ({values[0, i]:g})" if values.shape[0] and np.isfinite(values[0, i]) else "")
        for i in range(min(n_columns, 40))
    )
    sensor_lines.append(f"# columns: {comment_text(preview)}")
    return sensor_lines


def _chunk_kinds(values: np.ndarray, chunks: list[list[int]]) -> list[tuple[str, float]]:
    """("accel" or "gyro", |mean|) of each chunk of columns: an accelerometer's |mean| is gravity in some unit."""
    kinds = []
    for chunk in chunks:
        block = values[:, chunk]
        magnitude = float(np.linalg.norm(np.nanmean(block, axis=0)))
        looks_accel = any(
            abs(magnitude - g) < tol for g, tol in ((STANDARD_GRAVITY_M_S2, 2.0), (1.0, 0.2), (1000.0, 200.0))
        )
        kinds.append(("accel" if looks_accel else "gyro", magnitude))
    if len(kinds) == 2 and kinds[0][0] == kinds[1][0]:
        # Two triples that look alike: the one nearer a gravity magnitude is the accelerometer.
        near = [min(abs(m - g) / g for g in (STANDARD_GRAVITY_M_S2, 1.0, 1000.0)) for _, m in kinds]
        first_accel = near[0] < near[1]
        kinds = [("accel" if first_accel else "gyro", kinds[0][1]), ("gyro" if first_accel else "accel", kinds[1][1])]
    return kinds
