"""A starting layout guessed from a recording: ``make new-layout FILE=path/to/recording``.

Every format the readers take is guessed (:func:`guess`):

* **bags** (ROS 1 ``.bag``, a ROS 2 bag folder, ``.db3`` or ``.mcap``): the topics are listed
  with their types, counts and rates, and the layout reads the ``sensor_msgs/Imu`` topic
  (one device per topic when there are several, each with its ``topic``: one run each);
* **PX4 ULog**: its IMU topics and instances are listed; ``sensor_combined`` is read;
* **CSV, Parquet and LVM** tables: column names are matched against the usual spellings
  (``gx``, ``gyro_x``, ``wx``, ``angular_velocity_x``, ``omega_x``, ``ax``, ``acc_x``,
  ``accel_x``, ``linear_acceleration_x``, with or without unit suffixes such as ``_dps``,
  ``_rads``, ``_g``, ``_mps2``, and ``GyroX``-style or ``gyro_x [rad/s]`` spellings); one to
  three axes per sensor; columns without usable names are grouped in threes and told apart
  by their values. Units come from the suffix first and from the magnitudes second: an
  accelerometer at rest reads |g| ≈ 9.81 (m/s²), ≈ 1 (g) or ≈ 1000 (mg); a gyro's noise and
  bias must be plausible in the unit chosen (:func:`imuchar_helpers.units.gyro_unit_evidence`).

Every guess is written as one, with its evidence, beside the line it sets (``# GUESS: ...``),
and returned in :attr:`LayoutGuess.notes`. A table with no time column gets no rate: the
layout holds a commented ``sample_rate_hz`` line to fill in (or pass ``--rate``), because a
rate cannot be read from the numbers.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import comment_text, toml_string
from imuchar_helpers.io.reading.source import open_text
from imuchar_helpers.io.validation import guess_time_unit, regular_file, table_rows
from imuchar_helpers.units import AXES, STANDARD_GRAVITY_M_S2, PLAUSIBLE_ARW_DEG_RT_HR, gyro_unit_evidence

_GYRO_WORDS = ("gyro", "gyr", "gyroscope", "omega", "angvel", "angular", "ang", "rate", "rot", "w", "g")
_ACCEL_WORDS = ("acc", "accel", "accelerometer", "acceleration", "linacc", "linear", "a", "f")
#: Unit spellings in names (as token sequences after normalisation), per sensor.
_UNIT_TOKENS = {
    "gyro": {("dps",): "deg/s", ("degs",): "deg/s", ("deg", "s"): "deg/s", ("degps",): "deg/s", ("deg", "sec"): "deg/s",
             ("deg",): "deg/s", ("rads",): "rad/s", ("rad", "s"): "rad/s", ("radps",): "rad/s", ("rad", "sec"): "rad/s",
             ("rad",): "rad/s", ("dph",): "deg/h", ("deg", "h"): "deg/h", ("degph",): "deg/h", ("deg", "hr"): "deg/h"},
    "accel": {("mps2",): "m/s^2", ("m", "s2"): "m/s^2", ("ms2",): "m/s^2", ("m", "s", "2"): "m/s^2", ("mss",): "m/s^2",
              ("m", "s", "s"): "m/s^2", ("g",): "g", ("mg",): "mg"},
    "time": {("s",): "s", ("sec",): "s", ("secs",): "s", ("seconds",): "s", ("ms",): "ms", ("msec",): "ms", ("us",): "us",
             ("usec",): "us", ("micros",): "us", ("ns",): "ns", ("nsec",): "ns"},
}
_TIME_WORDS = ("t", "time", "timestamp", "stamp", "seconds", "secs", "sec", "epoch", "elapsed")
#: Array indices as axes: ``gyro_rad[0]`` is x.
_INDEX_AXES = {"0": "x", "1": "y", "2": "z"}
#: Leading name parts that do not name a device (``field.angular_velocity.x`` from rostopic echo).
_NOISE_PREFIXES = ("field", "msg", "data", "raw", "meas", "measured", "sensor", "value", "values")
#: Sample rates an IMU is usually logged at lie around this, Hz (the guess of a time unit prefers it).
_TYPICAL_RATE_HZ = 200.0
_TYPICAL_ARW_DEG_RT_HR = math.sqrt(PLAUSIBLE_ARW_DEG_RT_HR[0] * PLAUSIBLE_ARW_DEG_RT_HR[1])


@dataclass(frozen=True)
class LayoutGuess:
    """A guessed layout: its TOML text (with a comment on every guess) and the guesses with their evidence.

    Attributes
    ----------
    path : Path
        The recording as named (the run's ``csv`` key should name this).
    format : str
        The layout's format.
    toml : str
        The layout, ready to save and edit.
    notes : tuple of str
        Every guess and its evidence, one line each.
    needs_rate : bool
        The recording has no time column and no rate was given: ``sample_rate_hz`` must be filled in.
    device_topics : tuple of (str, str)
        A bag with several IMU topics: (device, topic) of each, one device per topic; each is its own run.
    """

    path: Path
    format: str
    toml: str
    notes: tuple[str, ...] = field(default=())
    needs_rate: bool = False
    device_topics: tuple[tuple[str, str], ...] = field(default=())


def _tokens(name: str) -> list[str]:
    """``"GyroX [rad/s]"`` → ``["gyro", "x", "rad", "s"]``; ``"gyro_rad[0]"`` → ``["gyro", "rad", "0"]``."""
    spaced = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name.strip())
    return [t for t in re.split(r"[^a-z0-9]+", spaced.lower()) if t]


def _strip_unit(tokens: list[str], sensor: str) -> tuple[list[str], str | None]:
    """Remove a trailing unit spelling of ``sensor`` from ``tokens``."""
    for spelling, unit in sorted(_UNIT_TOKENS[sensor].items(), key=lambda item: -len(item[0])):
        k = len(spelling)
        if len(tokens) > k and tuple(tokens[-k:]) == spelling:
            return tokens[:-k], unit
    return tokens, None


@dataclass(frozen=True)
class _Name:
    sensor: str
    axis: str | None
    unit: str | None
    device: str


def _parse_name(name: str) -> _Name | None:
    """What a column name says: sensor, axis, unit (from a suffix) and device (from a prefix); None if nothing."""
    index = re.search(r"\[([0-2])\]\s*$", name)  # gyro_rad[0]: the index is the axis
    raw = _tokens(name[: index.start()] if index else name)
    if not raw:
        return None
    for sensor, words in (("accel", _ACCEL_WORDS), ("gyro", _GYRO_WORDS)):
        axis = _INDEX_AXES[index.group(1)] if index else None
        tokens = raw
        if axis is None and len(tokens) > 1 and tokens[-1] in AXES:
            axis, tokens = tokens[-1], tokens[:-1]
        tokens, unit = _strip_unit(tokens, sensor)
        if axis is None and tokens:
            if len(tokens) > 1 and tokens[-1] in AXES:
                axis, tokens = tokens[-1], tokens[:-1]
            elif len(tokens[-1]) > 1 and tokens[-1][-1] in AXES:
                axis, tokens = tokens[-1][-1], tokens[:-1] + [tokens[-1][:-1]]
        for i, token in enumerate(tokens):
            single = token in ("w", "g", "a", "f")
            word = next((w for w in words if token == w or (len(w) > 2 and token.startswith(w))), None)
            if word is None or (single and (i != len(tokens) - 1 or axis is None)):
                continue
            if word in ("angular", "ang") and "velocity" not in tokens and "vel" not in tokens and "rate" not in tokens:
                continue
            if word == "linear" and not any(t.startswith("acc") for t in tokens):
                continue
            if word == "rate" and any(t in ("sample", "sampling", "data", "baud", "frame") for t in tokens):
                continue
            prefix = [t for t in tokens[:i] if t not in _NOISE_PREFIXES]
            if axis is None:  # a one-axis sensor: what follows the sensor word names it (accelerometer_base)
                prefix += [t for t in tokens[i + 1:] if t not in _NOISE_PREFIXES and t not in ("velocity", "vel", "acceleration")]
            device = re.sub(r"[^a-z0-9_]", "_", "_".join(prefix)) or "imu"
            return _Name(sensor, axis, unit, device)
    return None


def _is_time_name(name: str) -> str | None:
    """The unit a time column's name gives ("" when it names time without a unit), or None when it is not one."""
    tokens = _tokens(name)
    if not tokens:
        return None
    if tuple(tokens) in _UNIT_TOKENS["time"]:  # a column named just "ms" or "s"
        return _UNIT_TOKENS["time"][tuple(tokens)]
    tokens, unit = _strip_unit(tokens, "time")
    if tokens and all(t in _TIME_WORDS or t in ("sys", "system", "log", "recv", "receive", "header", "utc", "unix", "sample", "field")
                      for t in tokens) and any(t in _TIME_WORDS for t in tokens):
        return unit or ""
    return None


def _time_unit_from_values(column: np.ndarray, n_rows: float | None = None) -> tuple[str, str]:
    """A time column's unit from its values: epoch magnitudes first, then the rules of
    :func:`imuchar_helpers.io.validation.guess_time_unit` (a plausible rate, and a plausible span of ``n_rows``)."""
    first = float(np.nanmedian(column[: min(column.size, 50)]))
    for unit, epoch in (("s", 1e9), ("ms", 1e12), ("us", 1e15), ("ns", 1e18)):
        if 0.8 * epoch < abs(first) < 4 * epoch:
            return unit, f"values near {first:.3g} are Unix epoch {unit}"
    steps = np.diff(column)
    step = float(np.median(steps[steps > 0])) if (steps > 0).any() else 0.0
    if step <= 0:
        return "s", "nothing (the column does not increase): CHECK"
    factors = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
    unit = guess_time_unit(step, n_rows) or guess_time_unit(step)
    if unit is None:
        unit = min(factors, key=lambda u: abs(math.log(1.0 / (step * factors[u]) / _TYPICAL_RATE_HZ)))
        return unit, f"a median step of {step:g}, {1.0 / (step * factors[unit]):.4g} Hz if in {unit}, though no unit gives an IMU's rate: CHECK"
    span = f", {n_rows * step * factors[unit]:.4g} s in all" if n_rows else ""
    return unit, f"a median step of {step:g}, {1.0 / (step * factors[unit]):.4g} Hz if in {unit}{span}"


def _accel_unit(block: np.ndarray) -> tuple[str, str]:
    """An accelerometer's unit from its magnitude at rest (|mean| of the mapped axes)."""
    magnitude = float(np.linalg.norm(np.nanmean(block, axis=0)))
    axes = block.shape[1]
    rest = "(assumes the record starts at rest)"
    if abs(magnitude - STANDARD_GRAVITY_M_S2) < 2:
        return "m/s^2", f"|mean| = {magnitude:.4g}, gravity in m/s^2 {rest}"
    if abs(magnitude - 1) < 0.2:
        return "g", f"|mean| = {magnitude:.4g}, gravity in g {rest}"
    if abs(magnitude - 1000) < 200:
        return "mg", f"|mean| = {magnitude:.4g}, gravity in mg {rest}"
    if axes < 3:
        return "m/s^2", (f"nothing: {axes} axis/axes cannot show |g| (|mean| = {magnitude:.4g}); default m/s^2, CHECK")
    return "m/s^2", f"nothing (|mean| = {magnitude:.4g} is not gravity in any unit): default m/s^2, CHECK"


def _gyro_unit(block: np.ndarray, rate_hz: float | None) -> tuple[str, str]:
    """A gyro's unit from its noise and bias sizes (see :func:`imuchar_helpers.units.gyro_unit_evidence`)."""
    fs = rate_hz or 100.0
    assumed = "" if rate_hz else " at an assumed 100 Hz (no rate known)"
    evidence = gyro_unit_evidence(block, fs)
    plausible = [u for u, (_, _, ok) in evidence.items() if ok]
    pool = plausible or list(evidence)
    unit = min(pool, key=lambda u: abs(math.log(max(evidence[u][0], 1e-300) / _TYPICAL_ARW_DEG_RT_HR)))
    arw, bias, _ = evidence[unit]
    told = f"noise {arw:.3g} deg/√h and |bias| {bias:.3g} deg/s if in {unit}{assumed}"
    others = "; ".join(f"{u}: {evidence[u][0]:.3g} deg/√h, {evidence[u][1]:.3g} deg/s" for u in evidence if u != unit)
    if len(plausible) == 1:
        return unit, f"{told}, the only plausible unit ({others})"
    if plausible:
        return unit, f"{told}, closest to a typical MEMS of the plausible units ({others}); CHECK"
    return unit, f"{told}; no unit is plausible (a moving record?) ({others}); CHECK"


def _quote(text: str) -> str:
    return toml_string(text)


def _column_ref(name: str, index: int, named: bool) -> str:
    return _quote(name) if named else str(index + 1)


def _sensor_lines(device: str, sensor: str, refs: list[str], axes: list[str], unit: str, basis: str, axis_note: str = "") -> list[str]:
    lines = ["", f"[devices.{device}.{sensor}]", f"columns = [{', '.join(refs)}]"]
    if tuple(axes) != AXES[: len(axes)] or axis_note:
        lines.append(f"axes = [{', '.join(_quote(a) for a in axes)}]" + (f"  # GUESS: {comment_text(axis_note)}" if axis_note else ""))
    lines.append(f"unit = {_quote(unit)}  # GUESS: from {comment_text(basis)}")
    return lines


def _name_line(path: Path) -> str:
    stem = path.name
    for suffix in (".gz", ".csv", ".txt", ".tsv", ".dat", ".parquet", ".pq", ".lvm", ".ulg", ".bag", ".mcap", ".db3"):
        if stem.lower().endswith(suffix) and len(stem) > len(suffix):
            stem = stem[: -len(suffix)]
    return f"name = {_quote(re.sub(r'[^A-Za-z0-9_]', '_', stem) or 'recording')}"


def _guess_table(path: Path, fmt: str, names: list[str], values: np.ndarray, *, named: bool, header_lines: list[str],
                 rate_hz: float | None, time_allowed: bool = True, rate_known: tuple[float, str] | None = None) -> LayoutGuess:
    """The column map of a table (CSV, Parquet, LVM): time, then sensors by name, then by values."""
    notes: list[str] = []
    n_columns = len(names)
    out = [f"# Layout guessed by imuchar from {comment_text(path.name)}. Lines marked GUESS rest on the evidence beside them: check them.",
           "", "[layout]", _name_line(path), *header_lines]
    layout_end = len(out)
    finite = np.isfinite(values) if values.size else np.zeros((0, n_columns), dtype=bool)
    numeric = [i for i in range(n_columns) if values.shape[0] and finite[:, i].mean() > 0.9]

    time_index, time_unit, time_basis, column_basis = None, None, "", ""
    if time_allowed:
        for i, name in enumerate(names):
            unit = _is_time_name(name) if named else None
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
            time_unit, time_basis = (_time_unit_from_values(values[:, time_index], table_rows(path, fmt, values.shape[0]))
                                     if values.shape[0] > 2 else ("s", "nothing: CHECK"))
    rate = rate_hz
    if rate_known is not None:
        rate = rate_known[0]
    if time_index is not None:
        column = values[:, time_index] * {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[time_unit]
        span = column[-1] - column[0] if column.size > 1 else 0
        rate = rate or ((column.size - 1) / span if span > 0 else None)
        ref = _column_ref(names[time_index], time_index, named)
        out += ["", "[time]", f"column = {ref}  # GUESS: {comment_text(column_basis)}", f"unit = {_quote(time_unit)}  # GUESS: from {comment_text(time_basis)}"]
        notes.append(f"time: column {ref} ({column_basis}), unit {time_unit} from {time_basis}, {rate:.6g} Hz (GUESS)"
                     if rate else f"time: column {ref} ({column_basis}), unit {time_unit} from {time_basis} (GUESS)")
        if rate_hz:
            notes.append(f"time: the file has a time column, so the rate given ({rate_hz:g} Hz) is not written; the time column gives it")
    needs_rate = False
    if time_index is None and rate_known is None and time_allowed:
        position = layout_end
        if rate_hz:
            out.insert(position, f"sample_rate_hz = {rate_hz:g}  # given on the command line (the file has no time column)")
            notes.append(f"time: no time column; the rate {rate_hz:g} Hz was given")
        else:
            out[position:position] = ["# The file has no time column, and its rate cannot be read from the numbers: give the rate it",
                                      "# was recorded at (Hz) and remove the leading '# ' (or pass RATE=... to make new-layout / make quick).",
                                      "# sample_rate_hz = <rate in Hz>"]
            notes.append("time: the file has no time column; the rate is NOT guessed: set sample_rate_hz (RATE=...) to the rate it was recorded at")
            needs_rate = True

    used = {time_index} if time_index is not None else set()
    groups: dict[tuple[str, str], dict[str, int]] = {}
    units: dict[tuple[str, str], str | None] = {}
    skipped: list[str] = []
    if named:
        for i, name in enumerate(names):
            if i in used:
                continue
            parsed = _parse_name(name)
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
            notes.append(f"columns {', '.join(skipped)} also look like sensor axes already mapped; not used (GUESS: the first of each was kept)")
    sensor_lines: list[str] = []
    for (device, sensor), axes in groups.items():
        order = [a for a in AXES if a in axes]
        index = [axes[a] for a in order]
        refs = [_column_ref(names[i], i, named) for i in index]
        named_axes = all(_parse_name(names[i]).axis for i in index)
        unit, basis = units[(device, sensor)], "the unit in the column names"
        if unit is None and values.shape[0] > 1:
            block = values[:, index]
            unit, basis = _accel_unit(block) if sensor == "accel" else _gyro_unit(block, rate)
        unit = unit or ("m/s^2" if sensor == "accel" else "deg/s")
        axis_note = "" if named_axes else "the name gives no axis: x by default; set the axis this sensor measures"
        sensor_lines += _sensor_lines(device, sensor, refs, order, unit, basis, axis_note)
        notes.append(f"{device} {sensor}: columns {', '.join(refs)} as {', '.join(order)} by name; unit {unit} from {basis} (GUESS)")

    if not groups:
        rest = [i for i in numeric if i not in used]
        what = "names not recognised" if named else "no header"
        if not rest:
            raise ImucharError(f"{path}: no numeric columns to map besides time; check the file (or its delimiter)")
        chunks = [rest[k:k + 3] for k in range(0, len(rest), 3)]
        if len(rest) > 6:
            notes.append(f"{len(rest)} numeric columns without usable names: the first six are mapped, the rest "
                         f"({', '.join(_column_ref(names[i], i, named) for i in rest[6:])}) are not; CHECK")
            chunks = chunks[:2]
        kinds = []
        for chunk in chunks:
            block = values[:, chunk]
            magnitude = float(np.linalg.norm(np.nanmean(block, axis=0)))
            looks_accel = any(abs(magnitude - g) < tol for g, tol in ((STANDARD_GRAVITY_M_S2, 2.0), (1.0, 0.2), (1000.0, 200.0)))
            kinds.append(("accel" if looks_accel else "gyro", magnitude))
        if len(kinds) == 2 and kinds[0][0] == kinds[1][0]:
            # Two triples that look alike: the one nearer a gravity magnitude is the accelerometer.
            near = [min(abs(m - g) / g for g in (STANDARD_GRAVITY_M_S2, 1.0, 1000.0)) for _, m in kinds]
            first_accel = near[0] < near[1]
            kinds = [("accel" if first_accel else "gyro", kinds[0][1]), ("gyro" if first_accel else "accel", kinds[1][1])]
        for chunk, (sensor, magnitude) in zip(chunks, kinds):
            block = values[:, chunk]
            unit, basis = _accel_unit(block) if sensor == "accel" else _gyro_unit(block, rate)
            refs = [_column_ref(names[i], i, named) for i in chunk]
            why = (f"|mean| {magnitude:.4g} is gravity" if sensor == "accel" else f"|mean| {magnitude:.4g} is not gravity")
            axes_note = "" if len(chunk) == 3 else "a single-axis sensor: x by default; set the axis it measures" if len(chunk) == 1 else ""
            which = f"columns {', '.join(refs)} are" if len(refs) > 1 else f"column {refs[0]} is"
            sensor_lines += ["", f"# GUESS: {which} {'a gyro' if sensor == 'gyro' else 'an accelerometer'}: {why} ({comment_text(what)})"
                                 + ("; taken in x, y, z order" if len(refs) > 1 else "")]
            sensor_lines += _sensor_lines("imu", sensor, refs, list(AXES[: len(chunk)]), unit, basis, axes_note)
            notes.append(f"imu {sensor}: columns {', '.join(refs)} ({what}), because {why}; unit {unit} from {basis} (GUESS)")
        preview = ", ".join((f"{i + 1}: {names[i]}" if named else f"{i + 1}") +
                            (f" ({values[0, i]:g})" if values.shape[0] and np.isfinite(values[0, i]) else "")
                            for i in range(min(n_columns, 40)))
        sensor_lines.append(f"# columns: {comment_text(preview)}")
    out += sensor_lines
    return LayoutGuess(path=path, format=fmt, toml="\n".join(out) + "\n", notes=tuple(notes), needs_rate=needs_rate)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False


def _guess_csv(path: Path, rows: int, rate_hz: float | None) -> LayoutGuess:
    try:
        with open_text(path) as handle:
            sample = handle.read(256 * 1024)
    except (UnicodeDecodeError, OSError, EOFError) as exc:
        raise ImucharError(f"{path}: cannot be read as a text table ({type(exc).__name__}); is it a bag, a .ulg or a Parquet file with another suffix?") from None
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
    has_header = not all(_is_number(cell) for cell in first if cell)
    names = first if has_header else [str(i + 1) for i in range(len(first))]
    data_rows = [r for r in (lines[1:] if has_header else lines) if len(r) == len(names)]
    values = (np.array([[float(c) if _is_number(c) else np.nan for c in r] for r in data_rows])
              if data_rows else np.zeros((0, len(names))))
    header = [f'format = "csv"', f"header = {'true' if has_header else 'false'}"]
    if comments:
        header.append('comment = "#"')
    if delimiter != ",":
        header.append(f"delimiter = {_quote(delimiter)}")
    return _guess_table(path, "csv", names, values, named=has_header, header_lines=header, rate_hz=rate_hz)


def _guess_parquet(path: Path, rows: int, rate_hz: float | None) -> LayoutGuess:
    import pyarrow as pa
    import pyarrow.parquet as pq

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
            columns.append(array.cast(pa.int64()).to_numpy(zero_copy_only=False).astype(float) * {"s": 1, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[kind.unit])
        elif pa.types.is_integer(kind) or pa.types.is_floating(kind):
            columns.append(array.to_numpy(zero_copy_only=False).astype(float))
        else:
            columns.append(np.full(len(array), np.nan))
    values = np.column_stack(columns) if columns else np.zeros((0, 0))
    return _guess_table(path, "parquet", names, values, named=True, header_lines=['format = "parquet"'], rate_hz=rate_hz)


def _guess_lvm(path: Path, rate_hz: float | None) -> LayoutGuess:
    import warnings

    from imuchar_helpers.io.lvm import read_lvm

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        record = read_lvm(path, fs_hz=rate_hz)
    names = list(record.data.columns)
    header = ['format = "lvm"'] + ([f"sample_rate_hz = {rate_hz:g}  # given on the command line"] if rate_hz else [])
    guess = _guess_table(path, "lvm", names, record.data.to_numpy(dtype=float), named=True, header_lines=header,
                         rate_hz=rate_hz, time_allowed=False, rate_known=(record.fs_hz, record.fs_source))
    notes = [f"time: the LVM reader's {record.fs_source}, {record.fs_hz:.6g} Hz"] + [str(w.message) for w in caught]
    return LayoutGuess(path=path, format="lvm", toml=guess.toml, notes=tuple(notes) + guess.notes)


def _guess_rosbag(path: Path) -> LayoutGuess:
    from imuchar_helpers.io.rosbag import bag_location, bag_topics

    location = bag_location(path)
    topics = bag_topics(path)
    imu = sorted((t for t in topics if t.is_imu), key=lambda t: -t.count)
    out = [f"# Layout guessed by imuchar from the bag {comment_text(path.name)}. Lines marked GUESS rest on the evidence beside them.",
           "# Its topics:"] + [f"#   {comment_text(t.describe())}" for t in topics] + ["", "[layout]", _name_line(location), 'format = "rosbag"']
    notes = [f"topics: {'; '.join(t.describe() for t in topics) or 'none'}"]
    if not imu:
        out += ['topic = "..."  # the bag has no sensor_msgs/Imu topic: name the topic that carries the IMU and map its fields']
        notes.append("no sensor_msgs/Imu topic: the topic and the field paths must be filled in")
        out += _sensor_lines("imu", "gyro", ['"x"', '"y"', '"z"'], list(AXES), "rad/s", "nothing: CHECK")
        return LayoutGuess(path=path, format="rosbag", toml="\n".join(out) + "\n", notes=tuple(notes))
    rep = "sensor_msgs/Imu carries rad/s and m/s^2 (REP 145)"
    names = _topic_devices([t.topic for t in imu])
    if len(imu) == 1:
        chosen, device = imu[0], names[0]
        why = "the only sensor_msgs/Imu topic"
        out.append(f"topic = {_quote(chosen.topic)}  # GUESS: {comment_text(why)}")
        notes.append(f"topic {chosen.topic}: {why} (GUESS)")
    out += ["", "[time]", 'source = "header"  # the header stamp; "receive" takes the time the bag recorded each message']
    for info, device in zip(imu, names):
        if len(imu) > 1:  # one device per IMU topic, each on its own clock (make quick builds one run per device)
            out += ["", f"[devices.{device}]", f"topic = {_quote(info.topic)}  # GUESS: one of {len(imu)} sensor_msgs/Imu topics"]
            notes.append(f"{device}: topic {info.topic}, one of {len(imu)} sensor_msgs/Imu topics (GUESS)")
        out += _sensor_lines(device, "gyro", [_quote(f"angular_velocity.{a}") for a in AXES], list(AXES), "rad/s", rep)
        out += _sensor_lines(device, "accel", [_quote(f"linear_acceleration.{a}") for a in AXES], list(AXES), "m/s^2", rep)
        notes.append(f"{device}: angular_velocity and linear_acceleration of {info.topic}, in rad/s and m/s^2 by REP 145")
    return LayoutGuess(path=path, format="rosbag", toml="\n".join(out) + "\n", notes=tuple(notes),
                       device_topics=tuple((d, t.topic) for d, t in zip(names, imu)) if len(imu) > 1 else ())


def _topic_devices(topics: list[str]) -> list[str]:
    """A device name per topic: its first name part ("/imu/data" -> "imu"), the whole topic where two would share one."""
    def clean(text: str) -> str:
        name = re.sub(r"[^a-z0-9_]", "_", text.lower()).strip("_")[:40] or "imu"
        return name if name[0].isalnum() else f"imu{name}"[:40]

    first = [clean(t.strip("/").split("/")[0]) for t in topics]
    names = [f if first.count(f) == 1 else clean(t.strip("/").replace("/", "_")) for f, t in zip(first, topics)]
    seen: dict[str, int] = {}
    out = []
    for name in names:  # still equal (topics differing only in punctuation): number them
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name[:36]}_{seen[name]}")
    return out


def _guess_ulog(path: Path) -> LayoutGuess:
    from imuchar_helpers.io.ulog import IMU_TOPICS, ulog_topics

    topics = ulog_topics(path)
    imu = [t for t in topics if t.name in IMU_TOPICS]
    out = [f"# Layout guessed by imuchar from the PX4 log {comment_text(path.name)}. Lines marked GUESS rest on the evidence beside them.",
           "# Its IMU topics:"] + [f"#   {comment_text(t.describe())}" for t in imu] + ["", "[layout]", _name_line(path), 'format = "ulog"']
    notes = [f"IMU topics: {'; '.join(t.describe() for t in imu) or 'none'}"]
    combined = sorted((t for t in imu if t.name == "sensor_combined"), key=lambda t: t.instance)
    gyros = sorted((t for t in imu if t.name == "sensor_gyro"), key=lambda t: t.instance)
    if combined:
        chosen = combined[0]
        out.append('topic = "sensor_combined"  # the gyro and accelerometer on one clock')
        if len(combined) > 1:
            out.append(f"instance = {chosen.instance}  # GUESS: the first of {len(combined)} instances; CHECK")
        gyro = [_quote(f"gyro_rad[{i}]") for i in range(3)]
        accel = [_quote(f"accelerometer_m_s2[{i}]") for i in range(3)]
        out += _sensor_lines("px4", "gyro", gyro, list(AXES), "rad/s", "the field name gyro_rad")
        out += _sensor_lines("px4", "accel", accel, list(AXES), "m/s^2", "the field name accelerometer_m_s2")
        notes.append("sensor_combined: gyro_rad[0..2] in rad/s and accelerometer_m_s2[0..2] in m/s^2, by their field names")
    elif gyros:
        chosen = gyros[0]
        out.append('topic = "sensor_gyro"  # no sensor_combined; sensor_accel has its own clock: read it through a layout of its own')
        if len(gyros) > 1:
            out.append(f"instance = {chosen.instance}  # GUESS: the first of {len(gyros)} instances; CHECK")
        out += _sensor_lines("px4", "gyro", ['"x"', '"y"', '"z"'], list(AXES), "rad/s", "PX4's sensor_gyro, which is in rad/s")
        notes.append("sensor_gyro: x, y, z in rad/s (PX4's convention)")
    else:
        raise ImucharError(f"{path}: the log has no sensor_combined or sensor_gyro topic (its topics are "
                           f"{', '.join(sorted({t.name for t in topics}))}); write the layout by hand (format = \"ulog\", topic, columns)")
    return LayoutGuess(path=path, format="ulog", toml="\n".join(out) + "\n", notes=tuple(notes))


def recording_format(path: str | Path) -> str:
    """The format a recording's name (or, for a folder, its ``metadata.yaml``) says it is."""
    path = Path(path)
    if path.is_dir() or path.suffix in (".bag", ".db3", ".mcap"):
        return "rosbag"
    suffix = path.suffix.lower()
    if suffix == ".ulg":
        return "ulog"
    if suffix == ".lvm":
        return "lvm"
    if suffix in (".parquet", ".pq"):
        return "parquet"
    return "csv"


def guess(path: str | Path, *, rows: int = 2000, rate_hz: float | None = None) -> LayoutGuess:
    """Guess the layout of the recording at ``path`` (any format; see the module docstring).

    Parameters
    ----------
    path : str or Path
        The recording: a CSV (optionally ``.gz``), ``.parquet``, ``.lvm``, ``.ulg``, ``.bag``, or a ROS 2 bag.
    rows : int
        How many rows of a table to look at.
    rate_hz : float, optional
        The sampling rate, Hz, for a table without a time column (written as ``sample_rate_hz``).

    Raises
    ------
    ImucharError
        When the file is missing or cannot be read as its format.
    """
    path = Path(path)
    if not path.exists():
        raise ImucharError(f"{path}: file not found; give the recording to guess a layout from")
    regular_file(path, "a recording", folder_ok=True)  # a FIFO or device is refused before anything opens it
    if rate_hz is not None and not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ImucharError(f"the rate {rate_hz!r} is not a positive number of Hz; give RATE=100 for 100 Hz")
    fmt = recording_format(path)
    if fmt == "rosbag":
        return _guess_rosbag(path)
    if fmt == "ulog":
        return _guess_ulog(path)
    if path.is_dir():
        raise ImucharError(f"{path}: a folder; give a recording file (or a ROS 2 bag folder with its metadata.yaml)")
    if fmt == "lvm":
        return _guess_lvm(path, rate_hz)
    if fmt == "parquet":
        return _guess_parquet(path, rows, rate_hz)
    return _guess_csv(path, rows, rate_hz)


def guess_layout(path: str | Path, *, rows: int = 2000, rate_hz: float | None = None) -> str:
    """The guessed layout's TOML text for ``path`` (see :func:`guess`)."""
    return guess(path, rows=rows, rate_hz=rate_hz).toml


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.io.layout_guess",
                                     description="Print a starting layout for a recording (CSV, Parquet, LVM, ULog, ROS bag).")
    parser.add_argument("recording", type=Path)
    parser.add_argument("--rate", type=float, default=None, help="sampling rate, Hz, for a table without a time column")
    args = parser.parse_args(argv)
    try:
        result = guess(args.recording, rate_hz=args.rate)
    except ImucharError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(result.toml)
    for note in result.notes:
        print(f"guess: {note}", file=sys.stderr)
    if result.needs_rate:
        print("the file has no time column: set sample_rate_hz in the layout (or pass RATE=...)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
