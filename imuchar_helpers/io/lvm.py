"""Reader for LabVIEW measurement (``.lvm``) text files.

An LVM file is a text table preceded by two header blocks, each closed by a
``***End_of_Header***`` line: the file header (``Separator``,
``Decimal_Separator``, ``X_Columns``...) and the channel header, whose rows
(``Channels``, ``Samples``, ``Delta_X``, ``X0``...) hold one value per
channel. Then come a line of column names and the data. With
``X_Columns,No`` the first column (``X_Value``) is empty.

The shaker recordings in ``shared/data/shaker_hrshm7`` show why the sampling
rate must be chosen and reported rather than read blindly: their ``time``
column steps by 0.000605 s (1653 Hz), the header gives Δt = 0.000606 s for
the two commanded-excitation channels and 0.000586 s (1706 Hz) for the three
acquired channels, and the channels do not even hold the same number of
samples. The default here is the time column's step; a user-supplied rate
wins; :attr:`LvmRecord.fs_source` says which was used, and a disagreement of
more than 1 % between the rate used and a channel's header Δt raises an
:class:`~imuchar_helpers.errors.ImucharWarning`.

A file that ends without a line end was cut mid-line (an interrupted copy or
a power cut): its last line is dropped with a warning, never read as a number
cut short.

Only single-segment files with ``X_Columns`` ``No`` are read (what LabVIEW's
"Write To Measurement File" writes by default); others raise
:class:`~imuchar_helpers.errors.ImucharError`.

References
----------
.. [1] National Instruments, "The LabVIEW Measurement File Format" (LVM
   specification, Writer_Version 2).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from imuchar_helpers.errors import ImucharError, ImucharWarning, positive_number
from imuchar_helpers.io.validation import regular_file

END_OF_HEADER = "***End_of_Header***"
_RATE_DISAGREEMENT = 0.01


@dataclass(frozen=True, eq=False)
class LvmRecord:
    """One LVM recording.

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times, s. The file's time column when the rate comes from it;
        ``t0 + k/fs_hz`` when the rate is overridden or comes from the header,
        so that times and rate always agree.
    data : pandas.DataFrame
        One column per channel (time excluded), in the file's units (LVM
        files often leave them undocumented). Only rows where every channel
        has a value are kept: a ragged tail is dropped.
    fs_hz : float
        Sampling rate used, Hz.
    fs_source : str
        ``"user override"``, ``"time column step"`` or ``"header Delta_X"``.
    header_delta_x : dict of str to float
        Each channel's header Δt, s (the time channel's entry is kept as written).
    header_samples : dict of str to int
        Each channel's header sample count.
    time_column_step_s : float or None
        Step of the time column, s (None without one).
    path : str
        The file read.
    """

    time_s: np.ndarray
    data: pd.DataFrame
    fs_hz: float
    fs_source: str
    header_delta_x: dict
    header_samples: dict
    time_column_step_s: float | None
    path: str

    def to_dict(self) -> dict:
        """Provenance of the rate choice, JSON-able."""
        return {
            "path": self.path,
            "fs_hz": float(self.fs_hz),
            "fs_source": self.fs_source,
            "n_samples": int(self.time_s.size),
            "duration_s": float(self.time_s[-1] - self.time_s[0]) if self.time_s.size else 0.0,
            "channels": [str(c) for c in self.data.columns],
            "header_delta_x": {k: float(v) for k, v in self.header_delta_x.items()},
            "header_samples": {k: int(v) for k, v in self.header_samples.items()},
            "time_column_step_s": None if self.time_column_step_s is None else float(self.time_column_step_s),
        }


def _read_lines(path: Path) -> list[str]:
    regular_file(path, "a LabVIEW measurement (.lvm) file")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ImucharError(f"{path}: file not found; check the path") from None
    except OSError as exc:
        raise ImucharError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")  # LabVIEW on Windows writes the ANSI code page
    lines = text.splitlines()
    if raw and not raw.endswith((b"\n", b"\r")) and lines:
        warnings.warn(f"{path.name} line {len(lines)}: the file ends mid-line (no line end: cut off while it was "
                      "written or copied); that last line is dropped, copy the file again if you can", ImucharWarning,
                      stacklevel=3)
        lines = lines[:-1]
    return lines


def _number(cell: str, decimal: str, path: Path, line_no: int, column: str) -> float:
    text = cell.strip()
    if not text:
        return np.nan
    if decimal != ".":
        text = text.replace(decimal, ".")
    try:
        return float(text)
    except ValueError:
        raise ImucharError(
            f"{path} line {line_no}: column {column!r} is not a number ({cell.strip()!r}); check the file"
        ) from None


def read_lvm(path, *, fs_hz: float | None = None) -> LvmRecord:
    """Read a single-segment LabVIEW measurement file.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.lvm`` file.
    fs_hz : float, optional
        Sampling rate, Hz, overriding the file's. Default: from the ``time``
        column (its mean step when the steps are regular to 5 %, which is not
        hurt by the 1 µs rounding of the written times; else its median
        step), or, without a time column, from the header ``Delta_X`` when
        all channels agree.

    Returns
    -------
    LvmRecord

    Raises
    ------
    ImucharError
        Naming the file and line, for anything that is not a readable
        single-segment LVM table, or when no rate can be chosen.

    Warns
    -----
    ImucharWarning
        When the rate taken from the time column disagrees by more than 1 %
        with a channel's header Δt.
    """
    path = Path(path)
    lines = _read_lines(path)
    markers = _header_markers(path, lines)
    separator, decimal = _file_header(path, lines[: markers[0]])
    channel_header = {cells[0].strip(): (i + 1, cells[1:]) for i in range(markers[0] + 1, markers[1])
                      if (cells := lines[i].split(separator)) and cells[0].strip()}
    names_line = markers[1] + 1
    channels = _channel_names(path, lines, names_line, separator, channel_header)

    def per_channel(key: str, convert) -> dict:
        return _per_channel(path, channel_header, key, channels, decimal, convert)

    header_delta_x = per_channel("Delta_X", float)
    header_samples = per_channel("Samples", lambda text: int(float(text)))
    line_numbers, table = _data_table(path, lines, names_line, separator, decimal, channels)

    time_name = next((name for name in channels if name.lower() in ("time", "time_s", "t")), None)
    data_names = [name for name in channels if name != time_name]
    data = pd.DataFrame(table[:, [channels.index(n) for n in data_names]], columns=data_names)
    if time_name is not None:
        column = table[:, channels.index(time_name)]
        time_step = _time_column_step(path, column, time_name, line_numbers)
        origin = float(column[0])
    else:
        column, time_step = None, None
        origin = float(per_channel("X0", float).get(data_names[0], 0.0)) if data_names else 0.0
    data_delta = {name: header_delta_x[name] for name in data_names if name in header_delta_x}
    fs, source, time_s = _choose_rate(path, fs_hz, column, time_step, origin, data_delta, len(table))
    return LvmRecord(
        time_s=np.asarray(time_s, dtype=float),
        data=data,
        fs_hz=float(fs),
        fs_source=source,
        header_delta_x=header_delta_x,
        header_samples=header_samples,
        time_column_step_s=time_step,
        path=str(path),
    )


def _header_markers(path: Path, lines: list[str]) -> list[int]:
    """The indices of the two ``***End_of_Header***`` lines, after checking the file says it is an LVM file."""
    if not lines or not lines[0].startswith("LabVIEW Measurement"):
        # What it starts with is not quoted: a file that is not an LVM file may hold anything.
        raise ImucharError(f"{path} line 1: not a LabVIEW measurement file (it does not start with 'LabVIEW "
                           "Measurement'); point the run at the .lvm file, or fix the layout's format")
    markers = [i for i, line in enumerate(lines) if line.split(",")[0].split("\t")[0].strip() == END_OF_HEADER]
    if len(markers) < 2:
        raise ImucharError(f"{path} line {len(lines)}: expected two '{END_OF_HEADER}' lines, found {len(markers)}")
    if len(markers) > 2:
        raise ImucharError(
            f"{path} line {markers[2] + 1}: a second data segment starts here; only single-segment LVM files are read"
        )
    return markers


def _file_header(path: Path, header: list[str]) -> tuple[str, str]:
    """(column separator, decimal separator) from the file header; only ``X_Columns No`` files are accepted."""
    # The Separator line itself is written with the separator it names.
    separator_line = next((line for line in header if line.startswith("Separator")), "Separator\tTab")
    separator_name = separator_line[len("Separator") + 1 :].strip(",\t ")
    separator = {"comma": ",", "tab": "\t"}.get(separator_name.lower())
    if separator is None:
        raise ImucharError(f"{path}: unknown Separator {separator_name!r}; expected Comma or Tab")
    file_header: dict[str, str] = {}
    for line in header:
        cells = line.split(separator)
        if len(cells) >= 2 and cells[0].strip() and cells[0].strip() not in file_header:
            file_header[cells[0].strip()] = cells[1].strip()
    if file_header.get("X_Columns", "No").lower() != "no":
        raise ImucharError(
            f"{path}: X_Columns is {file_header.get('X_Columns')!r}; only files written with X_Columns No are read"
        )
    return separator, file_header.get("Decimal_Separator", ".") or "."


def _channel_names(path: Path, lines: list[str], names_line: int, separator: str, channel_header: dict) -> list[str]:
    """The channel names of the column-name line, as many as the channel header's ``Channels`` count."""
    if names_line >= len(lines):
        raise ImucharError(f"{path} line {names_line + 1}: the column-name line is missing after the header")
    names = [cell.strip() for cell in lines[names_line].split(separator)]
    if "Channels" in channel_header:
        line_no, cells = channel_header["Channels"]
        try:
            n_channels = int(cells[0])
        except (ValueError, IndexError):
            raise ImucharError(f"{path} line {line_no}: 'Channels' is not a count ({cells[:1]})") from None
    else:
        n_channels = len([n for n in names[1:] if n and n != "Comment"])
    channels = names[1 : 1 + n_channels]
    if len(channels) != n_channels or not all(channels):
        raise ImucharError(
            f"{path} line {names_line + 1}: expected {n_channels} channel names after the X_Value column, "
            f"found {channels}"
        )
    if len(set(channels)) != n_channels:
        raise ImucharError(f"{path} line {names_line + 1}: channel names repeat ({channels}); rename them")
    return channels


def _per_channel(path: Path, channel_header: dict, key: str, channels: list[str], decimal: str, convert) -> dict:
    """``{channel: value}`` of one channel-header row (``Delta_X``, ``Samples``, ``X0``); {} when the row is absent."""
    if key not in channel_header:
        return {}
    line_no, cells = channel_header[key]
    values = {}
    for name, cell in zip(channels, cells):
        if cell.strip():
            try:
                values[name] = convert(cell.strip().replace(decimal, ".") if decimal != "." else cell.strip())
            except ValueError:
                raise ImucharError(
                    f"{path} line {line_no}: {key} of channel {name!r} is not a number ({cell.strip()!r})"
                ) from None
    return values


def _data_table(path: Path, lines: list[str], names_line: int, separator: str, decimal: str,
                channels: list[str]) -> tuple[list[int], np.ndarray]:
    """(the 1-based line of each complete row, those rows as an (n, channels) array); a ragged tail is dropped."""
    rows = []
    first_data_line = names_line + 2  # 1-based line number of the first data row
    for offset, line in enumerate(lines[names_line + 1 :]):
        if not line.strip():
            continue
        cells = line.split(separator)
        line_no = first_data_line + offset
        values = [
            _number(cells[1 + j] if 1 + j < len(cells) else "", decimal, path, line_no, name)
            for j, name in enumerate(channels)
        ]
        rows.append((line_no, values))
    if not rows:
        raise ImucharError(f"{path} line {names_line + 2}: no data rows after the column names")
    table = np.array([values for _, values in rows], dtype=float)
    complete = np.all(np.isfinite(table), axis=1)
    if not complete[0]:
        raise ImucharError(f"{path} line {rows[0][0]}: the first data row has empty cells; the file is damaged")
    n_complete = int(np.argmin(complete)) if not complete.all() else complete.size
    if complete[n_complete:].any():
        later = rows[n_complete + int(np.argmax(complete[n_complete:]))][0]
        gap = rows[n_complete][0]
        raise ImucharError(
            f"{path} line {gap}: empty cells in the middle of the data (full rows resume at line {later}); "
            "only a ragged tail is tolerated"
        )
    return [line_no for line_no, _ in rows[:n_complete]], table[:n_complete]


def _time_column_step(path: Path, column: np.ndarray, name: str, line_numbers: list[int]) -> float:
    """The time column's step, s: the mean step when the steps are regular to 5 % (robust to the 1 µs rounding
    of the written times), else the median step.
    """
    steps = np.diff(column)
    if steps.size == 0:
        raise ImucharError(f"{path} line {line_numbers[0]}: a single complete row; a rate cannot be estimated")
    if np.any(steps < 0):  # the same message as every reader's (io/validation.py); repeated times are counted there
        i = 1 + int(np.argmax(steps < 0))
        raise ImucharError(f"{path} line {line_numbers[i]}: time goes backwards ({column[i - 1]:.6g} s then "
                           f"{column[i]:.6g} s); sort the rows by time or split the file into runs")
    if not np.any(steps > 0):
        raise ImucharError(f"{path} line {line_numbers[0]}: the {name!r} column never increases; check the file")
    median_step = float(np.median(steps[steps > 0]))
    regular = np.max(np.abs(steps - median_step)) <= 0.05 * median_step
    return float((column[-1] - column[0]) / (column.size - 1)) if regular else median_step


def _choose_rate(path: Path, fs_hz, column, time_step, origin: float, data_delta: dict, n: int):
    """(rate in Hz, where it came from, sample times): a user's rate, else the time column's, else the header's."""
    if fs_hz is not None:
        fs = positive_number(fs_hz, "read_lvm: fs_hz [Hz]")
        return fs, "user override", origin + np.arange(n) / fs
    if time_step is not None:
        fs = 1.0 / time_step
        disagreeing = {
            name: dx for name, dx in data_delta.items() if abs(dx - time_step) > _RATE_DISAGREEMENT * time_step
        }
        if disagreeing:
            listed = ", ".join(f"{name} {dx:g} s" for name, dx in disagreeing.items())
            warnings.warn(
                f"{path.name}: the time column steps {time_step:.6g} s ({fs:.1f} Hz) but the header Delta_X is "
                f"{listed}; using the time column, pass fs_hz to choose otherwise",
                ImucharWarning,
                stacklevel=3,  # the caller of read_lvm
            )
        return fs, "time column step", column
    distinct = sorted(set(data_delta.values()))
    if not distinct:
        raise ImucharError(f"{path}: no time column and no header Delta_X; pass fs_hz")
    if distinct[-1] - distinct[0] > 1e-9 * distinct[-1]:
        raise ImucharError(
            f"{path}: no time column and the channels' header Delta_X disagree ({data_delta}); pass fs_hz"
        )
    fs = 1.0 / distinct[0]
    return fs, "header Delta_X", origin + np.arange(n) / fs
