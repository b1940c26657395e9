"""Reading a run's CSV through its layout into one tidy structure.

The fast path is pyarrow's multithreaded CSV reader. When it refuses a file, a
slow, exact pass over the text finds the first offending line and column so the
error can say where and what to fix. Input files are only ever opened for reading.

Decisions on imperfect files (tested in ``tests/test_reading.py``):

* errors: a missing or empty file, a folder, FIFO or device named as the CSV, a symbolic
  link loop, gzip data named ``.csv``, a truncated or corrupt ``.gz``, UTF-16 or Latin-1
  text, NUL bytes (a power cut), a header without data rows, a header row of numbers
  with ``header = true``, a missing column, a column mapped twice, a non-numeric cell,
  empty cells, NaN or inf in a used column, a value that overflows or is beyond any
  sensor after unit scaling, time that goes backwards (a wrapping counter is named),
  a file that changes while it is read, and every error of
  :mod:`imuchar_helpers.io.validation`, which every reader shares (a time unit that
  gives no IMU's rate, naming the likely unit; jumps that move the rate; a rate that
  changes; a rate override more than 10 % from the time column);
* repaired or flagged with a warning: a truncated last line (dropped), repeated
  timestamps (kept and counted by the timing diagnostics), a rate override 1-10 % from
  the time column, a jump that leaves the rate within 10 %;
* simply work: a UTF-8 byte-order mark and Windows line endings.

The sha256 in :attr:`RunData.sha256` is of the bytes the table was parsed from.
"""

from __future__ import annotations

import csv
import gzip
import hashlib
import io
import math
import os
import stat
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv

from imuchar_helpers.io.config import suggest
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import Column, Layout
from imuchar_helpers.io.validation import PLAUSIBLE_LIMIT, RATE_ERROR, RATE_WARNING, check_time, limit_message, mapped_twice, quoted  # noqa: F401
from imuchar_helpers.units import AXES, SI_UNITS, TIME_UNITS_TO_S  # noqa: F401  (AXES: chapters.allan imports it from here)



@dataclass(frozen=True)
class RunData:
    """One run's samples, in deg/s (gyros) and m/s² (accelerometers).

    Attributes
    ----------
    source : Path
        The CSV it was read from.
    time_s : numpy.ndarray
        Sample times, s, from the start of the file's clock (not shifted to zero).
    channels : pandas.DataFrame
        One column per (device, sensor, axis), a three-level column index, holding
        only the axes the layout maps (one to three per sensor, in x, y, z order).
        Gyros in deg/s, accelerometers in m/s².
    sample_rate_hz : float
        The layout's override if given, else 1 / mean time step.
    rate_source : str
        "layout override" or "mean time step".
    warnings : tuple of str
        Repairs made while reading (one line each).
    sha256 : str or None
        Hex SHA-256 of the file's bytes, hashed while they were parsed.
    time_source : str
        Which clock ``time_s`` is ("time column", "header stamp", "receive time", ...).
    clocks : dict of str to numpy.ndarray
        Other clocks of the same samples, s, in the same order (a bag's receive time
        beside its header stamps), for the timing diagnostics; empty for a CSV.
    """

    source: Path
    time_s: np.ndarray
    channels: pd.DataFrame
    sample_rate_hz: float
    rate_source: str
    warnings: tuple[str, ...] = field(default=())
    sha256: str | None = None
    time_source: str = "time column"
    clocks: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def devices(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.channels.columns.get_level_values(0)))

    def sensors(self, device: str) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.channels[device].columns.get_level_values(0)))

    def axes(self, device: str, sensor: str) -> tuple[str, ...]:
        """The axes of ``device``'s ``sensor`` that the run carries, x, y, z first (e.g. ``("x", "y", "z")`` or ``("z",)``).

        The columns are in that order whatever the layout's (:func:`imuchar_helpers.io.layout.load_layout` sorts them).
        """
        return tuple(self.channels[device][sensor].columns)

    def values(self, device: str, sensor: str) -> np.ndarray:
        """An (n, k) array of ``device``'s ``sensor``, one column per axis of :meth:`axes` (x, y, z order), in deg/s or m/s²."""
        return self.channels[device][sensor].to_numpy()

    @staticmethod
    def unit(sensor: str) -> str:
        return SI_UNITS[sensor]

    def __len__(self) -> int:
        return self.time_s.size


#: The rate source of a run whose layout states its rate (``[layout] sample_rate_hz``).
RATE_OVERRIDE = "layout override"

_KIND = {stat.S_IFDIR: "a folder", stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
         stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket"}


def check_source(path: str | Path, *, content: bool = True) -> Path:
    """``path`` when it is a non-empty regular file that can be read, else one line saying what it is instead.

    Cheap (a stat and, with ``content``, the first bytes, which must look like CSV text),
    so the build can call it before it starts a kernel.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if path.is_symlink():
            raise ImucharError(f"{path}: a symbolic link to {os.readlink(path)}, which does not exist; point the manifest at the real file") from None
        raise ImucharError(f"{path}: file not found; check the run's csv path in the manifest (relative to the manifest's folder)") from None
    except OSError as exc:
        raise ImucharError(f"{path}: {_os_reason(exc)}") from None
    kind = _KIND.get(stat.S_IFMT(st.st_mode))
    if kind is not None:
        fix = "point the manifest at the CSV file inside it" if kind == "a folder" else "copy the recording into a regular file"
        raise ImucharError(f"{path}: is {kind}, not a CSV file; {fix}")
    if st.st_size == 0:
        raise ImucharError(f"{path}: the file is empty; point the manifest at a CSV with data rows")
    if not content:
        return path
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096)
    except OSError as exc:
        raise ImucharError(f"{path}: {_os_reason(exc)}") from None
    _check_magic(path, head)
    return path


def _os_reason(exc: OSError) -> str:
    import errno

    reasons = {
        errno.ELOOP: "a symbolic link loop (the link points back to itself); point the manifest at the real file",
        errno.EACCES: "permission denied; make the file readable (chmod a+r) or copy it somewhere you can read",
        errno.ENAMETOOLONG: "the path is too long; move the file to a shorter path",
        errno.ENOTDIR: "a part of the path is a file, not a folder; check the csv path in the manifest",
        errno.EIO: "the disk reported an input/output error; copy the file from a good source",
    }
    return reasons.get(exc.errno, f"cannot be read ({exc.strerror or exc}); check the file")


def _check_magic(path: Path, head: bytes) -> None:
    """Name what a file is when its first bytes say it is not CSV text."""
    gz = path.suffix == ".gz"
    if head[:2] == b"\x1f\x8b" and not gz:
        raise ImucharError(f"{path}: is gzip-compressed data named {path.suffix or 'without .gz'}; rename it to {path.name}.gz")
    if gz and head[:2] != b"\x1f\x8b":
        raise ImucharError(f"{path}: is named .gz but is not gzip data; rename it without .gz if it is plain text, or copy it again")
    if gz:
        return
    if head[:4] == b"PK\x03\x04":
        raise ImucharError(f"{path}: is a ZIP archive (or an Excel workbook), not CSV text; unzip it, or export the sheet as CSV")
    if head[:4] == b"PAR1":
        raise ImucharError(f"{path}: is a Parquet file, not CSV text; set format = \"parquet\" in the layout's [layout]")
    for magic, what, fmt in ((b"#ROSBAG", "a ROS 1 bag", "rosbag"), (b"\x89MCAP", "an MCAP (ROS 2) bag", "rosbag"),
                             (b"SQLite format 3\x00", "an SQLite file (a ROS 2 .db3 bag?)", "rosbag"), (b"ULog", "a PX4 ULog", "ulog")):
        if head.startswith(magic):
            raise ImucharError(f"{path}: is {what}, not CSV text; set format = \"{fmt}\" in the layout's [layout] "
                               "(make new-layout FILE=... writes one)")
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ImucharError(f"{path}: is UTF-16 text; save it as UTF-8 (in a spreadsheet: CSV UTF-8)")
    sample = head[:512]
    if len(sample) >= 8 and (sample[1::2].count(0) > 0.4 * len(sample[1::2]) or sample[0::2].count(0) > 0.4 * len(sample[0::2])) \
            and sample.count(0) < 0.9 * len(sample):
        raise ImucharError(f"{path}: looks like UTF-16 text without a byte-order mark (every other byte is zero); save it as UTF-8")
    if head.lstrip(b"\xef\xbb\xbf").startswith(b"LabVIEW Measurement"):
        raise ImucharError(f"{path}: is a LabVIEW measurement (.lvm) file, not a plain CSV; set format = \"lvm\" "
                           "in the layout's [layout] (its columns are the channel names)")


def _open_text(path: Path) -> io.TextIOBase:
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8-sig", newline="")
    return path.open("r", encoding="utf-8-sig", newline="")


def _raw_bytes(path: Path) -> bytes:
    """The file's text bytes (decompressed), for the slow exact pass on a file that failed; one line on a bad gzip."""
    try:
        data = path.read_bytes()
        return gzip.decompress(data) if path.suffix == ".gz" else data
    except (OSError, EOFError, zlib.error) as exc:
        raise ImucharError(_gzip_reason(path, exc)) from None


def _gzip_reason(path: Path, exc: BaseException) -> str:
    text = str(exc)
    if isinstance(exc, EOFError) or "end-of-stream" in text:
        return f"{path}: the gzip data is truncated (it ends before its end marker: an interrupted copy or download); copy the file again"
    if "Not a gzipped file" in text:
        return f"{path}: has bytes after the end of its gzip data (trailing garbage); copy the file again or recompress it (gunzip -c | gzip)"
    if "CRC" in text or "length" in text or isinstance(exc, zlib.error) or "Error -3" in text:
        return f"{path}: the gzip data is corrupt ({text}); copy the file again"
    return f"{path}: {_os_reason(exc)}" if isinstance(exc, OSError) and exc.errno else f"{path}: cannot be read ({text}); check the file"


def _bytes_fault(path: Path) -> str | None:
    """What is wrong with the file's bytes as UTF-8 CSV text (bad UTF-8, NUL bytes), with the line; None if nothing."""
    data = _raw_bytes(path)
    nul = data.find(b"\0")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        tail = len(data) - nul
        if not data[nul:].strip(b"\0\r\n\t "):
            return (f"{path} line {line}: the file ends in {tail} NUL bytes (what a power cut leaves behind a recording); "
                    f"keep the lines before it, e.g. head -n {line - 1} (or cut the gzip's text the same way)")
        return f"{path} line {line}: holds NUL bytes (binary data inside the text); repair or delete the line"
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        byte = data[exc.start]
        return (f"{path} line {line}: byte 0x{byte:02X} is not UTF-8 (the file looks Latin-1 or Windows-1252 encoded, "
                "e.g. a '°' or 'µ' from a spreadsheet); save it as UTF-8")
    return None


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _preamble(path: Path, layout: Layout) -> tuple[int, list[str] | None, int]:
    """Count the leading comment lines, read the header, count the columns of the first data row."""
    skipped = 0
    header = None
    try:
        with _open_text(path) as handle:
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
                    if all(cell and _is_number(cell) for cell in header):
                        raise ImucharError(
                            f"{path} line {reader.line_num}: the header row is all numbers ({quoted(', '.join(header[:4]))}"
                            f"{' ...' if len(header) > 4 else ''}), so the file has no header; set header = false in "
                            f"[layout] of {layout.path.name} and give the columns as 1-based indices"
                        )
                    continue
                return skipped, header, len(row)
    except (UnicodeDecodeError, csv.Error) as exc:
        fault = _bytes_fault(path)
        if fault:
            raise ImucharError(fault) from None
        raise ImucharError(f"{path}: line {skipped + 1} is not CSV ({quoted(exc)}); check the layout's delimiter") from None
    except (OSError, EOFError, zlib.error) as exc:
        raise ImucharError(_gzip_reason(path, exc)) from None
    if layout.header and header is None:
        raise ImucharError(f"{path}: the file is empty; it needs a header row and data rows")
    if header is not None:
        raise ImucharError(f"{path}: the file has a header but no data rows; record data or point the manifest at the right file")
    raise ImucharError(f"{path}: the file is empty; point the manifest at a CSV with data rows")


def _column_index(column: Column, header: list[str] | None, n_columns: int, *, path: Path, layout: Layout, what: str) -> int:
    """0-based index of a layout column (a header name or a 1-based index)."""
    if isinstance(column, int):
        if column > n_columns:
            raise ImucharError(
                f"{path}: the layout {layout.path.name} puts {what} in column {column}, but the file has "
                f"{n_columns} columns; check the delimiter ({layout.delimiter!r}) or the layout's column numbers"
            )
        return column - 1
    if header is None:
        raise ImucharError(f"{layout.path}: {what} is given by name ('{column}') but the layout says header = false; use a 1-based column index")
    if column not in header:
        names = set(_layout_names(layout))
        if not set(header) & names:
            line = layout.delimiter.join(header)
            other = next((d for d in (",", ";", "\t", "|", " ") if d != layout.delimiter and set(c.strip() for c in line.split(d)) & names), None)
            if other is not None:
                raise ImucharError(f"{path}: column '{column}' ({what}) is not in the header (only one column was found: check the "
                                   f"layout's delimiter; the header is separated by {other!r}, the layout {layout.path.name} says "
                                   f"{layout.delimiter!r})")
            # Nothing of the layout is in this first line: it may not be a recording at all, so none of it is quoted.
            raise ImucharError(f"{path}: none of the columns of the layout {layout.path.name} (such as '{column}') is in the file's "
                               "first line, so it is not the header this layout describes; point the run at the recording, or "
                               "fix the layout's column names or delimiter")
        hint = suggest(column, header, cutoff=0.6,
                       otherwise=f"the header has {quoted(', '.join(header[:12]))}{' ...' if len(header) > 12 else ''}")
        delim = " (only one column was found: check the layout's delimiter)" if len(header) == 1 else ""
        raise ImucharError(f"{path}: column '{column}' ({what}) is not in the header{delim}; {hint}; fix the layout {layout.path.name}")
    return header.index(column)


def _layout_names(layout: Layout) -> list[str]:
    """Every column name the layout maps (time included)."""
    names = [layout.time_column] if isinstance(layout.time_column, str) else []
    return names + [c for device in layout.devices.values() for spec in device.values() for c in spec.columns if isinstance(c, str)]


def _diagnose(path: Path, layout: Layout, skipped: int, used: dict[int, str], n_columns: int) -> tuple[str, int | None]:
    """Find the first bad line exactly. Returns (message, line to drop or None)."""
    fault = _bytes_fault(path)
    if fault:
        return fault, None
    first_data_line = _first_data_line(path, layout, skipped)
    bad: tuple[int, str] | None = None
    last_line = 0
    text = _raw_bytes(path).decode("utf-8-sig")
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=layout.delimiter)
    try:
        for row in reader:
            line = reader.line_num
            last_line = line
            if line < first_data_line or not row:
                continue
            if bad is not None:
                return bad[1], None  # a bad line that is not the last one: a real error
            if len(row) < n_columns:
                bad = (line, f"{path} line {line}: {len(row)} columns where the file has {n_columns}; repair or delete the line")
                continue
            if len(row) > n_columns:
                return (f"{path} line {line}: {len(row)} columns where the file has {n_columns}; repair or delete the line "
                        f"(or check the layout's delimiter {layout.delimiter!r})", None)
            if line == first_data_line and not layout.header and not any(_is_number(c.strip()) for c in row if c.strip()):
                return (f"{path} line {line}: the first row is all names ({', '.join(c.strip() for c in row[:4])}"
                        f"{' ...' if len(row) > 4 else ''}), a header, but the layout {layout.path.name} says header = false; "
                        "set header = true", None)
            for index, what in used.items():
                cell = row[index].strip()
                if cell and not _is_number(cell):
                    if line == first_data_line:  # no row read yet: perhaps not a recording, so its text is not quoted
                        return (f"{path} line {line}, column {index + 1} ({what}): the first data row is not numbers; "
                                "point the run at the recording, or check the layout's header and column map", None)
                    return (
                        f"{path} line {line}, column {index + 1} ({what}): {quoted(cell)} is not a number; "
                        "fix the cell or check the layout's column map",
                        None,
                    )
    except csv.Error as exc:
        return f"{path} line {reader.line_num}: is not CSV ({exc}); check the layout's delimiter and quoting", None
    if bad is not None and bad[0] == last_line:
        return bad[1], last_line
    return f"{path}: could not be parsed as CSV with delimiter {layout.delimiter!r}; check the layout", None


def _first_data_line(path: Path, layout: Layout, skipped: int) -> int:
    """The physical line number of the first data row (after comments, blank lines and the header)."""
    wanted = skipped + (1 if layout.header else 0)
    with _open_text(path) as handle:
        reader = csv.reader(handle, delimiter=layout.delimiter)
        for number, _ in enumerate(reader):
            if number == wanted:
                return reader.line_num
    return wanted + 1


def _row_lines(path: Path, first_data_line: int, rows) -> list[int]:
    """Physical line numbers of data rows ``rows`` (0-based), skipping the empty lines the table reader skips."""
    wanted = sorted(set(int(r) for r in rows))
    found: dict[int, int] = {}
    row = -1
    with _open_text(path) as handle:
        for number, line in enumerate(handle, start=1):
            if number < first_data_line or not line.strip("\r\n"):
                continue
            row += 1
            if row in wanted:
                found[row] = number
                if len(found) == len(wanted):
                    break
    return [found.get(int(r), first_data_line + int(r)) for r in rows]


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
    chosen = devices if devices is not None else tuple(layout.devices)
    for device in chosen:
        if device not in layout.devices:
            raise ImucharError(f"{path}: device '{device}' is not in the layout {layout.path.name}; its devices are {', '.join(layout.devices)}")

    skipped, header, n_columns = _preamble(path, layout)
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

    table, repairs, digest = _read_table(path, layout, skipped, used, n_columns)
    after = os.stat(path)
    if (before.st_ino, before.st_size, before.st_mtime_ns) != (after.st_ino, after.st_size, after.st_mtime_ns):
        raise ImucharError(f"{path}: the file changed while it was being read (it is still being written or copied); "
                           "wait until it is complete and build again")
    n = table.num_rows
    first_data_line = _first_data_line(path, layout, skipped)
    columns: dict[tuple[str, str, str], np.ndarray] = {}
    for device, sensor, axis, index, to_si, unit in wanted:
        raw = _column(table, index, path, first_data_line, used[index])
        values = raw * to_si
        _check_scaled(values, raw, path, first_data_line, index, used[index], sensor, unit)
        columns[(device, sensor, axis)] = values
    frame = pd.DataFrame(columns)
    frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["device", "sensor", "axis"])

    if time_index is not None:
        raw_time = _column(table, time_index, path, first_data_line, "time")
        time_s = raw_time * layout.time_unit_to_s
        _check_scaled(time_s, raw_time, path, first_data_line, time_index, "time", "time", layout.time_unit)
        _check_time(time_s, raw_time, path, first_data_line, time_index, layout.time_unit)
    else:
        time_s = np.arange(n) / layout.sample_rate_hz
    rate, rate_source = sample_rate(layout, n, *time_s[[0, -1]] if n else (0.0, 0.0), source=path)
    repairs += check_time(path, layout, time_s, rate_hz=rate, rate_source=rate_source, stamped=time_index is not None,
                          unit=layout.time_unit, locate=csv_locator(path, first_data_line))
    for message in repairs:
        warnings.warn(message, ImucharWarning, stacklevel=2)
    return RunData(source=path, time_s=np.ascontiguousarray(time_s, dtype=float), channels=frame,
                   sample_rate_hz=float(rate), rate_source=rate_source, warnings=tuple(repairs), sha256=digest)


def csv_locator(path: Path, first_data_line: int):
    """``locate`` for :mod:`imuchar_helpers.io.validation`: a data row's index as "line N" of the file."""
    return lambda row: f"line {_row_lines(path, first_data_line, [row])[0]}"


def sample_rate(layout: Layout, n: int, first_s: float, last_s: float, *, source, step_name: str = "mean time step") -> tuple[float, str]:
    """A run's rate and its source: the layout's ``sample_rate_hz`` (:data:`RATE_OVERRIDE`), else (n − 1)/span of its times.

    Every reader (CSV, cache, bags, logs, tables) sets :attr:`RunData.sample_rate_hz` through this.

    Parameters
    ----------
    n : int
        The number of samples.
    first_s, last_s : float
        The first and last sample times, s.
    step_name : str
        The rate's source when it comes from the times ("mean time step", "mean header-stamp step").

    Raises
    ------
    ImucharError
        No override, and fewer than two samples with distinct times.
    """
    if layout.sample_rate_hz is not None:
        return float(layout.sample_rate_hz), RATE_OVERRIDE
    span = float(last_s - first_s) if n > 1 else 0.0
    if span <= 0:
        raise ImucharError(f"{source}: only {n} sample(s) with distinct times; a run needs at least two samples")
    return (n - 1) / span, step_name


def _named(header: list[str] | None, index: int) -> str:
    return f" ('{header[index]}')" if header and index < len(header) else ""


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


def _read_table(path: Path, layout: Layout, skipped: int, used: dict[int, str], n_columns: int) -> tuple[pa.Table, list[str], str]:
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
            source = gzip.GzipFile(fileobj=io.BufferedReader(hashed, 1 << 20), mode="rb") if path.suffix == ".gz" \
                else io.BufferedReader(hashed, 1 << 20)
            table = pacsv.read_csv(source, read_options=read_options, parse_options=parse_options, convert_options=convert_options)
            if path.suffix == ".gz":
                source.read()  # to the end of the gzip data: a truncated or trailing-garbage file fails here
            return table, [], hashed.finish()
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        message, drop_line = _diagnose(path, layout, skipped, used, n_columns)
        if drop_line is None:
            raise ImucharError(message) from None
    except (OSError, EOFError, zlib.error) as exc:
        fault = _gzip_reason(path, exc)
        raise ImucharError(fault) from None
    # The only problem is a truncated last line (a recording cut off mid-write): drop it and say so.
    raw = path.read_bytes()
    digest = hashlib.sha256(raw).hexdigest()
    text = (gzip.decompress(raw) if path.suffix == ".gz" else raw).decode("utf-8-sig")
    text = "".join(line for number, line in enumerate(text.splitlines(keepends=True), start=1) if number != drop_line)
    table = pacsv.read_csv(io.BytesIO(text.encode()), read_options=read_options, parse_options=parse_options,
                           convert_options=convert_options)
    return table, [f"{path} line {drop_line}: truncated last line dropped (it had fewer columns than the rest)"], digest


def _column(table: pa.Table, index: int, path: Path, first_data_line: int, what: str) -> np.ndarray:
    """A float column; empty cells, NaN and inf written in the file are errors naming the first line."""
    column = table.column(f"c{index}")
    values = column.to_numpy(zero_copy_only=False).astype(float, copy=False)
    empty = column.is_null().to_numpy(zero_copy_only=False) if column.null_count else None
    if empty is not None:
        first = int(np.argmax(empty))
        line = _row_lines(path, first_data_line, [first])[0]
        raise ImucharError(f"{path} line {line}, column {index + 1} ({what}): {int(empty.sum())} empty cell(s) starting here; "
                           "fill them or remove those rows before analysis")
    bad = ~np.isfinite(values)
    if bad.any():
        first = int(np.argmax(bad))
        line = _row_lines(path, first_data_line, [first])[0]
        nans = int(np.isnan(values).sum())
        infs = int(bad.sum()) - nans
        kinds = " and ".join(k for k in (f"{nans} NaN" if nans else "", f"{infs} infinite" if infs else "") if k)
        raise ImucharError(f"{path} line {line}, column {index + 1} ({what}): {kinds} value(s) starting here; "
                           "remove or fill those rows before analysis")
    return values


def _check_scaled(values: np.ndarray, raw: np.ndarray, path: Path, first_data_line: int, index: int, what: str, sensor: str, unit: str) -> None:
    """After unit scaling: finite, and within what any sensor of that kind can read."""
    bad = ~np.isfinite(values)
    limit = PLAUSIBLE_LIMIT.get(sensor)
    if not bad.any() and limit is not None:
        bad = np.abs(values) > limit
        if not bad.any():
            return
        first = int(np.argmax(bad))
        line = _row_lines(path, first_data_line, [first])[0]
        raise ImucharError(f"{path} line {line}, column {index + 1} ({what}): " + limit_message(sensor, float(values[first]), f"{raw[first]:.6g} {unit}"))
    if bad.any():
        first = int(np.argmax(bad))
        line = _row_lines(path, first_data_line, [first])[0]
        raise ImucharError(
            f"{path} line {line}, column {index + 1} ({what}): {raw[first]:.6g} overflows to infinity when converted from "
            f"'{unit}'; it is not a reading: check the cell, the unit and the column map"
        )


def _check_time(time_s: np.ndarray, raw: np.ndarray, path: Path, first_data_line: int, index: int, unit: str | None) -> None:
    steps = np.diff(time_s)
    backwards = steps < 0
    if backwards.any():
        first = int(np.argmax(backwards)) + 1
        line = _row_lines(path, first_data_line, [first])[0]
        before, after = raw[first - 1], raw[first]
        wrap = next((bits for bits in (16, 24, 32, 64) if 0.5 * 2.0**bits <= before < 2.0**bits and after < 0.5 * 2.0**bits
                     and before - after > 0.5 * 2.0**bits), None)
        if wrap is not None:
            raise ImucharError(
                f"{path} line {line}, column {index + 1} (time): the time counter wraps around ({before:.10g} then {after:.10g} "
                f"{unit}: an unsigned {wrap}-bit counter restarting at 0); unwrap it (add 2^{wrap} after each wrap) "
                "or split the file at the wrap"
            )
        raise ImucharError(
            f"{path} line {line}, column {index + 1} (time): time goes backwards "
            f"({time_s[first - 1]:.6g} s then {time_s[first]:.6g} s); sort the rows by time or split the file into runs"
        )
