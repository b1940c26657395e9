"""A large CSV streamed into a cache entry in chunks (pyarrow's streaming reader, :data:`CHUNK_BYTES` at a time),
with the checks of :func:`imuchar_helpers.io.reading.read_run`; the whole file never sits in memory.
"""

from __future__ import annotations

import gzip
import io
import shutil
import time
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.cache.arrays import NPY_HEADER_BYTES, GrowingNpy, npy_header
from imuchar_helpers.io.cache.notices import say
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading import sample_rate
from imuchar_helpers.io.reading.checks import check_scaled, numeric_column
from imuchar_helpers.io.reading.diagnosis import diagnose
from imuchar_helpers.io.reading.table import ColumnMap, map_columns
from imuchar_helpers.io.validation import check_time

#: Bytes of text per chunk of the streaming conversion.
CHUNK_BYTES = 16 << 20


def last_line_start(path: Path) -> int:
    """Offset in the (decompressed) text where its last line starts."""
    last_end = previous_end = 0  # offsets just after the last two newlines seen
    position = 0
    with (gzip.open(path, "rb") if path.suffix == ".gz" else path.open("rb")) as handle:
        while chunk := handle.read(16 << 20):
            i = chunk.rfind(b"\n")
            if i >= 0:
                j = chunk.rfind(b"\n", 0, i)
                previous_end = position + j + 1 if j >= 0 else last_end
                last_end = position + i + 1
            position += len(chunk)
    # a final newline ends the last line; it starts after the newline before it
    return previous_end if last_end == position else last_end


class Head(io.RawIOBase):
    """The first ``limit`` bytes of a (decompressed) file, as a readable stream."""

    def __init__(self, path: Path, limit: int):
        self.handle = gzip.open(path, "rb") if path.suffix == ".gz" else path.open("rb")
        self.left = limit

    def readable(self) -> bool:
        """True: the stream can be read."""
        return True

    def readinto(self, buffer) -> int:
        """Read into ``buffer`` up to the bytes left of the limit; the number of bytes read (0 at the end)."""
        if self.left <= 0:
            return 0
        data = self.handle.read(min(len(buffer), self.left))
        buffer[: len(data)] = data
        self.left -= len(data)
        return len(data)

    def close(self) -> None:
        """Close the file and the stream."""
        self.handle.close()
        super().close()


class _TimeSteps:
    """The time column across chunks: never going backwards (the line named), and its first and last stamps."""

    def __init__(self, path: Path, index: int):
        self.path = path
        self.index = index
        self.first_s: float | None = None
        self.last_s: float | None = None

    def add(self, t: np.ndarray, line0: int) -> None:
        """The next chunk's times, s, its first row at line ``line0``."""
        joined = t if self.last_s is None else np.concatenate([[self.last_s], t])
        offset = line0 if self.last_s is None else line0 - 1
        steps = np.diff(joined)
        if (steps < 0).any():
            first = int(np.argmax(steps < 0)) + 1
            raise ImucharError(
                f"{self.path} line {offset + first}, column {self.index + 1} (time): time goes backwards "
                f"({joined[first - 1]:.6g} s then {joined[first]:.6g} s); sort the rows by time or split the file into "
                "runs")
        if self.first_s is None and t.size:
            self.first_s = float(t[0])
        if t.size:
            self.last_s = float(t[-1])


def convert_in_chunks(path: Path, layout: Layout, devices, folder: Path, limit: int | None = None):
    """Stream a large CSV into ``folder`` with read_run's checks; returns (n, columns, rate, rate_source, repairs).

    ``limit`` reads only the first ``limit`` bytes of the (decompressed) text: the file without its truncated last line.
    """
    columns = map_columns(path, layout, devices)
    first_line = columns.skipped + (1 if layout.header else 0) + 1
    time_file = GrowingNpy(folder / "time.npy")
    channel_files = [GrowingNpy(folder / f".channel{i}.raw") for i in range(len(columns.wanted))]
    steps = _TimeSteps(path, columns.time_index) if columns.time_index is not None else None
    truncated = False
    try:
        n = _stream(path, layout, columns, first_line, limit, time_file, channel_files, steps)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        message, drop_line = diagnose(path, layout, columns.skipped, columns.used, columns.n_columns)
        if drop_line is None or limit is not None:
            raise ImucharError(message) from None
        truncated = True
    finally:
        time_file.close()
        for out in channel_files:
            out.close()
    if truncated:
        # The one repair read_run makes: a truncated last line (a recording cut off mid-write) is dropped.
        for out in channel_files:
            out.path.unlink(missing_ok=True)
        result = convert_in_chunks(path, layout, devices, folder, limit=last_line_start(path))
        repair = f"{path} line {drop_line}: truncated last line dropped (it had fewer columns than the rest)"
        warnings.warn(repair, ImucharWarning, stacklevel=2)
        return result[:4] + ([repair] + list(result[4]),)
    if n == 0:
        raise ImucharError(f"{path}: the file has a header but no data rows; record data or point the manifest at the "
                           "right file")
    rate, rate_source, repairs = _check_time_base(path, layout, folder, n, first_line, steps)
    _join_channels(folder / "channels.npy", channel_files, n)
    return n, [(device, sensor, axis) for device, sensor, axis, *_ in columns.wanted], rate, rate_source, repairs


def _stream(path: Path, layout: Layout, columns: ColumnMap, first_line: int, limit: int | None, time_file: GrowingNpy,
            channel_files: list[GrowingNpy], steps: _TimeSteps | None) -> int:
    """Every chunk's channels (checked, in deg/s and m/s²) and times appended to their files; returns the rows read."""
    used = columns.used
    read_options = pacsv.ReadOptions(skip_rows=columns.skipped + (1 if layout.header else 0),
                                     column_names=[f"c{i}" for i in range(columns.n_columns)], block_size=CHUNK_BYTES)
    convert_options = pacsv.ConvertOptions(include_columns=[f"c{i}" for i in sorted(used)],
                                           column_types={f"c{i}": pa.float64() for i in used})
    parse_options = pacsv.ParseOptions(delimiter=layout.delimiter)
    n = 0
    next_report = time.perf_counter() + 10.0
    source = path if limit is None else pa.PythonFile(Head(path, limit), mode="r")
    # The system allocator, not arrow's pooled one: each chunk's buffers go back to the operating system when
    # it is written, so the launcher does not keep the conversion's high-water mark for the rest of its life.
    reader = pacsv.open_csv(source, read_options=read_options, parse_options=parse_options,
                            convert_options=convert_options, memory_pool=pa.system_memory_pool())
    for batch in reader:
        line0 = first_line + n
        for (device, sensor, axis, index, to_si, unit), out in zip(columns.wanted, channel_files):
            raw = numeric_column(batch, index, path, line0, used[index])
            values = raw * to_si
            check_scaled(values, raw, path, line0, index, used[index], sensor, unit)
            out.append(values)
        if steps is not None:
            t = numeric_column(batch, columns.time_index, path, line0, "time") * layout.time_unit_to_s
            steps.add(t, line0)
            time_file.append(t)
        n += batch.num_rows
        if time.perf_counter() > next_report:
            say(f"cache  {path.name}: {n:,} rows converted ...")
            next_report = time.perf_counter() + 10.0
    return n


def _check_time_base(path: Path, layout: Layout, folder: Path, n: int, first_line: int,
                     steps: _TimeSteps | None) -> tuple[float, str, list[str]]:
    """The rate, its source and the warnings of every reader's time checks, on the memory-mapped time base."""
    if steps is None:
        t = np.arange(n) / layout.sample_rate_hz
        np.save(folder / "time.npy", t)
        first_s, last_s = float(t[0]), float(t[-1])
    else:
        first_s, last_s = steps.first_s, steps.last_s
    rate, rate_source = sample_rate(layout, n, first_s, last_s, source=path)
    # The same checks as every reader's (validation.check_time), on the memory-mapped time base; repeated stamps
    # among them.
    repairs = check_time(
        path,
        layout,
        np.load(folder / "time.npy", mmap_mode="r"),
        rate_hz=rate,
        rate_source=rate_source,
        stamped=steps is not None,
        unit=layout.time_unit,
        locate=lambda row: f"line {first_line + row}",
    )
    for message in repairs:
        warnings.warn(message, ImucharWarning, stacklevel=3)
    return rate, rate_source, repairs


def _join_channels(path: Path, channel_files: list[GrowingNpy], n: int) -> None:
    """The channels side by side, one row each: the header, then each channel's raw bytes in turn."""
    with open(path, "wb") as handle:
        handle.write(npy_header({"descr": "<f8", "fortran_order": False, "shape": (len(channel_files), n)}))
        for out in channel_files:
            with open(out.path, "rb") as part:
                part.seek(NPY_HEADER_BYTES)
                shutil.copyfileobj(part, handle, 16 << 20)
            out.path.unlink()
