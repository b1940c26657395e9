"""The checks every reader's samples pass, in physical units, before they become a run.

Every reader (the CSV reader in memory and the cache's chunked conversion,
Parquet, LVM, ROS 1 and ROS 2 bags, ULog) hands its converted samples here
(:func:`check_mapping`, :func:`check_values`, :func:`check_time`), so one
fault gets one message and one fix whatever the format. A reader only adds
where a sample is (its line in a CSV, its message in a bag) through ``locate``.

Decisions (the fault table in ``tests/io/test_fault_table.py`` runs each through every reader):

* errors: one column or field mapped twice; a value beyond any sensor after
  unit scaling (:data:`PLAUSIBLE_LIMIT`: a wrong unit or column, or a
  corrupt file); a median time step that gives a rate no IMU log has
  (outside :data:`PLAUSIBLE_RATE_HZ`, limits included) or a span longer
  than :data:`MAX_RECORD_S` (a time unit declared wrong: the message names
  the unit that gives a plausible rate); time jumps (pauses) that move the
  rate from the time span more than :data:`RATE_ERROR` away from the rate of
  the median step; a rate that changes inside the record (one part's mean
  step more than :data:`RATE_CHANGE` from another's); a ``sample_rate_hz``
  more than :data:`RATE_ERROR` from the time stamps; more than
  :data:`MAX_REPEATED` of the stamps repeated (a clock too coarse for the
  rate, or rows written twice);
* warnings: a ``sample_rate_hz`` :data:`RATE_WARNING` to :data:`RATE_ERROR`
  from the stamps; a jump that moves the rate by less than that (counted by
  the timing table); repeated stamps (kept, counted).

Quoting a recording's content in a message goes through :func:`quoted`
(bounded, control characters escaped).
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import SI_UNITS, TIME_UNITS_TO_S

#: Beyond these magnitudes (after unit scaling) a value is no sensor's reading: a wrong unit or column, or a corrupt
#: file.
#: 30 000 deg/s is 1.5 times the widest gyro range on sale (±20 000 deg/s); 10⁶ m/s² is about 100 000 g (shock sensors).
PLAUSIBLE_LIMIT = {"gyro": 3e4, "accel": 1e6}  # deg/s, m/s²
#: Rates an IMU log can have, Hz, limits included (a median step of 1 s to 10 µs).
PLAUSIBLE_RATE_HZ = (1.0, 1e5)
#: The longest record, s, that a time column can span (14 days); longer is a time unit declared too coarse.
MAX_RECORD_S = 14 * 86400.0
#: Rate override against the time stamps, and the rate from the span against the median step's: warning, error
#: (relative).
RATE_WARNING, RATE_ERROR = 0.01, 0.10
#: A step larger than this many median steps is a gap; over 1 s too, a jump in time (see :func:`_jumps`).
JUMP_STEPS = 10.0
#: Two parts of a record whose mean steps differ by more than this (relative) are at different rates.
RATE_CHANGE = 0.2
#: Parts a record is cut into to look for a change of rate.
RATE_PARTS = 8
#: More than this share of the steps repeated is an error.
MAX_REPEATED = 0.1
#: Characters of a recording's content quoted in a message at most.
QUOTE_LIMIT = 80
#: Samples whose steps are summarised at a time (bounded memory on a memory-mapped time base).
_BLOCK = 1 << 22

Locate = Callable[[int], str]


def quoted(text: object, limit: int = QUOTE_LIMIT) -> str:
    """``text`` in quotes, at most ``limit`` characters, every control or non-printing character escaped."""
    text = str(text)
    cut = len(text) > limit
    text = text[:limit]
    escaped = "".join(c if c.isprintable() and c not in "'\\" else (f"\\{c}" if c in "'\\" else repr(c)[1:-1])
                      for c in text)
    return f"'{escaped}'" + (" ..." if cut else "")


def sample_at(index: int) -> str:
    """The default ``locate``: "sample 12" (1-based)."""
    return f"sample {index + 1}"


def mapped_twice(layout_path: Path, column: str, first: str, second: str) -> ImucharError:
    """The one error of a column mapped to two quantities."""
    return ImucharError(f"{layout_path}: {column} is mapped twice, as {first} and as {second}; each column holds one "
                        "quantity: fix the layout's column map")


def check_mapping(layout_path: Path, names: Mapping[tuple[str, str, str], str], time_name: str | None = None) -> None:
    """Each column, field or channel mapped once (the time column included); else :func:`mapped_twice`."""
    used: dict[str, str] = {}
    if time_name is not None:
        used[time_name] = "time"
    for key, name in names.items():
        what = " ".join(key)
        if name in used:
            raise mapped_twice(layout_path, name, used[name], what)
        used[name] = what


def value_fault(values: np.ndarray, sensor: str) -> int | None:
    """The index of the first value beyond :data:`PLAUSIBLE_LIMIT` for ``sensor`` (or not finite), else None."""
    limit = PLAUSIBLE_LIMIT.get(sensor, math.inf)
    values = np.asarray(values)
    for start in range(0, values.size, _BLOCK):
        block = values[start:start + _BLOCK]
        bad = ~(np.abs(block) <= limit)
        if bad.any():
            return start + int(np.argmax(bad))
    return None


def limit_message(sensor: str, value_si: float, raw: str | None = None) -> str:
    """``"700 rad/s is 4.01e+04 deg/s, beyond any gyro (limit 30000 deg/s); ..."``
    with the fix for a unit or a corrupt file.

    ``raw`` is the value as written with its unit; without it the value is given in deg/s or m/s² only.
    """
    limit = PLAUSIBLE_LIMIT[sensor]
    unit = SI_UNITS[sensor]
    said = f"{raw} is {abs(value_si):.3g} {unit}," if raw else f"{value_si:.3g} {unit} is"
    return (f"{said} beyond any {sensor} (limit {limit:g} {unit}); check the layout's unit and "
            "column map, and if they are right the recording is corrupt there: copy it again from the logger")


def check_values(source: Path, columns: Mapping[tuple[str, str, str], np.ndarray], names: Mapping[tuple[str, str, str],
                                                                                                  str],
                 *, locate: Locate = sample_at) -> None:
    """Every value finite and within :data:`PLAUSIBLE_LIMIT` of its sensor."""
    for key, values in columns.items():
        first = value_fault(values, key[1])
        if first is None:
            continue
        value = float(np.asarray(values)[first])
        if not math.isfinite(value):
            raise ImucharError(f"{source}: {names[key]} ({' '.join(key)}) is NaN or infinite at {locate(first)}; "
                               "remove those samples before analysis")
        raise ImucharError(f"{source} {locate(first)}: {names[key]} ({' '.join(key)}): " + limit_message(key[1], value))


def _step_summary(time_s: np.ndarray) -> dict:
    """Counts and positions of a time base's steps, in blocks (bounded memory on a memory map)."""
    n = time_s.size
    out = {"back": 0, "first_back": None, "zero": 0, "first_zero": None}
    sample = []
    stride = max(1, (n - 1) // 2_000_000)  # the median step from at most about 2 million steps
    for start in range(0, n - 1, _BLOCK):
        block = np.diff(np.asarray(time_s[start:start + _BLOCK + 1], dtype=float))
        back, zero = block < 0, block == 0
        if back.any():
            if out["first_back"] is None:
                out["first_back"] = start + int(np.argmax(back)) + 1
            out["back"] += int(back.sum())
        if zero.any():
            if out["first_zero"] is None:
                out["first_zero"] = start + int(np.argmax(zero)) + 1
            out["zero"] += int(zero.sum())
        positive = block[::stride]
        sample.append(positive[positive > 0])
    steps = np.concatenate(sample) if sample else np.empty(0)
    out["median"] = float(np.median(steps)) if steps.size else 0.0
    return out


def _likely_unit(step_s: float, declared: str) -> str | None:
    """The time unit that makes a median step of ``step_s`` (read in ``declared``) a plausible rate nearest 100 Hz."""
    raw = step_s / TIME_UNITS_TO_S[declared]
    low, high = PLAUSIBLE_RATE_HZ
    plausible = [u for u in TIME_UNITS_TO_S if low <= 1.0 / (raw * TIME_UNITS_TO_S[u]) <= high]
    if not plausible:
        return None
    return min(plausible, key=lambda u: abs(math.log10(raw * TIME_UNITS_TO_S[u] / 0.01)))


def unit_fix(step_s: float, unit: str | None, layout_name: str, fixed: str | None) -> str:
    """The fix for a time base at an implausible rate: the unit to declare, or what else to check."""
    if fixed is not None:
        return fixed
    likely = _likely_unit(step_s, unit) if unit in TIME_UNITS_TO_S else None
    if likely is not None and likely != unit:
        raw = step_s / TIME_UNITS_TO_S[unit]
        return (f"the time column is likely in {likely} ({1.0 / (raw * TIME_UNITS_TO_S[likely]):.4g} Hz): set unit = "
                f"\"{likely}\" in [time] of {layout_name} (the gyro's unit is not the cause)")
    return f"check the [time] column and unit in {layout_name} (the gyro's unit is not the cause)"


def check_time(source: Path, layout, time_s: np.ndarray, *, rate_hz: float, rate_source: str, stamped: bool = True,
               unit: str | None = None, unit_fixed: str | None = None, locate: Locate = sample_at,
               stamp_rate_hz: float | None = None, what: str = "time column") -> list[str]:
    """The time base of a run against every rule of the module docstring; returns the warnings, raises the errors.

    Parameters
    ----------
    time_s : numpy.ndarray
        The sample times, s, in the order the run keeps them (a memory map is read in blocks).
    rate_hz, rate_source : float, str
        The run's rate and where it came from (``"layout override"`` for ``sample_rate_hz``).
    stamped : bool
        False when ``time_s`` was made from ``sample_rate_hz`` (no time stamps to check).
    unit : str, optional
        The time unit the layout declared (its fix is named when the rate is implausible).
    unit_fixed : str, optional
        The fix to name instead when the format fixes its time unit (a bag's nanosecond stamps).
    stamp_rate_hz : float, optional
        The stamps' own rate when ``time_s`` was remade from an override (an LVM file's time column).
    what : str
        What the stamps are called in messages ("time column", "header stamps").
    """
    warnings_out: list[str] = []
    name = layout.path.name
    override = rate_source == "layout override"
    low, high = PLAUSIBLE_RATE_HZ
    if override and not (low <= rate_hz <= high):
        raise ImucharError(f"{layout.path}: sample_rate_hz = {rate_hz:g} in [layout] is not an IMU's rate (plausible: "
                           f"{low:g} Hz to {high:g} Hz); give the rate the recording was made at")
    n = int(time_s.size)
    if not stamped:
        return warnings_out if stamp_rate_hz is None else _override(layout, rate_hz, stamp_rate_hz, source, what)
    if n < 2:
        return warnings_out
    summary = _step_summary(time_s)
    if summary["back"]:
        first = summary["first_back"]
        raise ImucharError(f"{source} {locate(first)}: time goes backwards ({float(time_s[first - 1]):.6g} s then "
                           f"{float(time_s[first]):.6g} s); sort the rows by time or split the file into runs")
    steps_total = n - 1
    if summary["zero"] > MAX_REPEATED * steps_total:
        raise ImucharError(f"{source}: {summary['zero']} of {steps_total} time steps are zero (repeated stamps, the "
                           f"first at {locate(summary['first_zero'])}): the {what} is too coarse for the rate, or rows "
                           "were written twice; log a finer clock, or remove the repeated rows")
    step = summary["median"]
    span = float(time_s[-1]) - float(time_s[0])
    if step <= 0 or span <= 0:
        return warnings_out
    median_rate = 1.0 / step
    if not (low <= median_rate <= high):
        raise ImucharError(f"{source}: with {what} unit '{unit or 's'}' the median time step is {step:.6g} s, a "
                           f"{median_rate:.4g} Hz record, which no IMU log is (plausible: {low:g} Hz to {high:g} Hz); "
                           + unit_fix(step, unit, name, unit_fixed))
    if span > MAX_RECORD_S:
        raise ImucharError(f"{source}: with {what} unit '{unit or 's'}' the record spans {span / 86400:.4g} days "
                           f"({n} samples at {median_rate:.4g} Hz), longer than any IMU record "
                           f"({MAX_RECORD_S / 86400:g} days); "
                           + unit_fix(step, unit, name, unit_fixed))
    jumps = _jumps(source, layout, time_s, step, span, n, locate=locate, what=what)
    warnings_out += jumps
    _rate_change(source, time_s, step, n, locate=locate)
    if summary["zero"]:
        warnings_out.append(f"{source} {locate(summary['first_zero'])}: {summary['zero']} repeated timestamp(s); kept, "
                            "and counted in the timing diagnostics")
    if override:
        # with jumps in the stamps their rate is the median step's (the span's is the jump's, not the override's, fault)
        warnings_out += _override(layout, rate_hz, stamp_rate_hz or (median_rate if jumps else (n - 1) / span), source,
                                  what)
    return warnings_out


def _jumps(source: Path, layout, time_s: np.ndarray, step: float, span: float, n: int, *, locate: Locate,
           what: str) -> list[str]:
    """Gaps (steps over :data:`JUMP_STEPS` median steps): an error when together they move the span's rate more than
    :data:`RATE_ERROR` from the median step's; else a warning for the jumps over 1 s (shorter gaps are the timing
    table's).
    """
    found = {}  # threshold -> [count, time without samples, largest, first index, first size]
    for name, threshold in (("gap", JUMP_STEPS * step), ("jump", max(JUMP_STEPS * step, 1.0))):
        found[name] = [0, 0.0, 0.0, None, 0.0]
        for start in range(0, n - 1, _BLOCK):
            block = np.diff(np.asarray(time_s[start:start + _BLOCK + 1], dtype=float))
            big = block > threshold
            if big.any():
                tally = found[name]
                if tally[3] is None:
                    tally[3] = start + int(np.argmax(big)) + 1
                    tally[4] = float(block[tally[3] - 1 - start])
                tally[0] += int(big.sum())
                tally[1] += float((block[big] - step).sum())
                tally[2] = max(tally[2], float(block[big].max()))
    span_rate, median_rate = (n - 1) / span, 1.0 / step
    off = abs(span_rate - median_rate) / median_rate

    def said(kind: str) -> str:
        count, lost, largest, first, size = found[kind]
        return (f"{source} {locate(first)}: the {what} jumps by {size:.6g} s ({size / step:.3g} steps of {step:.3g} s)"
                + (f", {count} {kind}s in all (largest {largest:.6g} s, {lost:.6g} s without samples)"
                   if count > 1 else ""))

    if found["gap"][0] and off > RATE_ERROR and layout.sample_rate_hz is None:
        raise ImucharError(f"{said('gap')}: the rate over the span would be {span_rate:.4g} Hz against "
                           f"{median_rate:.4g} Hz between samples; split the recording at the jump into separate runs "
                           "(or give the run's segments in the manifest)")
    if not found["jump"][0]:
        return []
    return [f"{said('jump')}; the samples either side are kept (the rate over the span is {100 * off:.2g} % from the "
            "median step's), and the timing diagnostics count it as a gap"]


def _rate_change(source: Path, time_s: np.ndarray, step: float, n: int, *, locate: Locate) -> None:
    """A record whose parts run at different rates
    (the mean step of each of :data:`RATE_PARTS` parts, jumps left out).
    """
    if n < 20 * RATE_PARTS:
        return
    edges = np.linspace(0, n - 1, RATE_PARTS + 1).astype(int)
    means = []
    threshold = max(JUMP_STEPS * step, 1.0)
    for a, b in zip(edges[:-1], edges[1:]):
        block = np.diff(np.asarray(time_s[a:b + 1], dtype=float))
        block = block[block <= threshold]
        means.append(float(block.mean()) if block.size else step)
    means = np.asarray(means)
    reference = means[0]
    changed = np.abs(means - reference) > RATE_CHANGE * reference
    if not changed.any():
        return
    part = int(np.argmax(changed))
    most = means[int(np.argmax(np.abs(means - reference)))]
    raise ImucharError(f"{source}: the rate changes inside the record, from {1.0 / reference:.4g} Hz to "
                       f"{1.0 / most:.4g} Hz by {locate(int(edges[part]))} (part {part + 1} of {RATE_PARTS}); split "
                       "the recording where the rate changes into separate runs, one rate each")


def _override(layout, rate_hz: float, derived: float, source: Path, what: str) -> list[str]:
    """The layout's sample_rate_hz against the stamps' rate:
    a warning above :data:`RATE_WARNING`, an error above :data:`RATE_ERROR`.
    """
    off = abs(rate_hz - derived) / derived
    if off > RATE_ERROR:
        raise ImucharError(f"{layout.path}: sample_rate_hz = {rate_hz:g} in [layout] but the {what} of "
                           f"{Path(source).name} gives {derived:.6g} Hz ({rate_hz / derived:.3g}× apart); remove the "
                           "override, or fix the [time] unit")
    if off > RATE_WARNING:
        return [f"{layout.path}: sample_rate_hz = {rate_hz:g} in [layout] is {100 * off:.1f} % from the {what}'s "
                f"{derived:.6g} Hz; the override is the run's rate (the Allan deviation's τ follows it), the time "
                "stamps only order and space the samples: fix whichever is wrong"]
    return []


def guess_time_unit(step: float, n_rows: float | None = None) -> str | None:
    """The time unit a median step ``step`` (in the column's own numbers) most likely has,
    by the same rules as :func:`check_time`.

    A unit must give a rate within :data:`PLAUSIBLE_RATE_HZ` and, when the number of rows is known, a span of
    at least 10 s and at most :data:`MAX_RECORD_S`; of those, the one nearest 100 Hz. None when no unit fits.
    """
    low, high = PLAUSIBLE_RATE_HZ
    fits = []
    for unit, factor in TIME_UNITS_TO_S.items():
        rate = 1.0 / (step * factor)
        if not low <= rate <= high:
            continue
        if n_rows is not None and not 10.0 <= n_rows / rate <= MAX_RECORD_S:
            continue
        fits.append(unit)
    if not fits:
        return None
    return min(fits, key=lambda u: abs(math.log10(step * TIME_UNITS_TO_S[u] / 0.01)))


#: What a path is when it is not a regular file, by its ``stat`` type.
FILE_KINDS = {stat.S_IFDIR: "a folder", stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
              stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket"}
#: What :func:`regular_file` says of a missing recording.
RECORDING_MISSING = "file not found; check the run's csv path in the manifest (relative to the manifest's folder)"


def regular_file(path: str | Path, what: str | None = "a recording", *, folder_ok: bool = False,
                 missing: str = RECORDING_MISSING, fix: str | None = None) -> Path:
    """``path`` when it is a regular file (or, with ``folder_ok``, a folder), else one line, before anything opens it.

    A FIFO or a device is never opened (opening a FIFO blocks until a writer comes, for ever).

    Parameters
    ----------
    what : str or None
        What the file should be ("a Parquet file"): "is a folder, not a Parquet file"; None says only what it is.
    missing : str
        The message (after the path) when nothing is there.
    fix : str, optional
        What to do when it is a folder, a FIFO or a device (default: the file inside the folder, or a regular copy).
    """
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ImucharError(f"{path}: {missing}") from None
    except OSError as exc:
        raise ImucharError(f"{path}: cannot be read ({exc.strerror or exc}); check the path") from None
    if stat.S_ISREG(mode) or (folder_ok and stat.S_ISDIR(mode)):
        return path
    kind = FILE_KINDS.get(stat.S_IFMT(mode), "not a regular file")
    if fix is None:
        fix = "point the run at the file inside it" if stat.S_ISDIR(mode) else "copy the recording into a regular file"
    raise ImucharError(f"{path}: is {kind}" + (f", not {what}" if what else "") + f"; {fix}")


def table_rows(path: Path, fmt: str, seen: int) -> float | None:
    """About how many rows a table (``fmt`` "csv", "parquet" or "lvm") has, for :func:`guess_time_unit`'s span;
    None when it cannot be told cheaply.

    ``seen`` is how many rows were read (all of them for an LVM file or a small CSV).
    """
    try:
        if fmt == "parquet":
            import pyarrow.parquet as pq

            return float(pq.ParquetFile(path).metadata.num_rows)
        if fmt == "csv" and path.suffix != ".gz":
            with open(path, "rb") as handle:
                head = handle.read(1 << 20)
            lines = head.count(b"\n")
            return (float(max(lines, seen)) if len(head) < (1 << 20)
                    else path.stat().st_size * lines / len(head) if lines else None)
    except Exception:  # noqa: BLE001 - only an estimate: without it the span rule is left out
        return None
    return float(seen) if fmt == "lvm" else None
