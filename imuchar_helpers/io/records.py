"""What every non-CSV reader shares: devices chosen, field paths, time put in order, a RunData assembled; and
:class:`RunParts`, a run whose devices are on several clocks (a bag's IMU topics, a log's topic instances), one
:class:`RunData` per clock.

The CSV reader (:mod:`imuchar_helpers.io.reading`) finds its lines itself;
the bag, ULog, LVM and Parquet readers hand their columns here, and every
reader's samples then pass the same checks (:mod:`imuchar_helpers.io.validation`):

* errors: a NaN or inf value in a used field (naming the field and the first
  sample), fewer than two samples with distinct times, and every error of
  :mod:`~imuchar_helpers.io.validation` (a field mapped twice, values beyond any
  sensor, an implausible time unit, jumps, a changing rate, a wrong rate override);
* repaired with a warning: samples out of time order (a bag's messages arrive
  out of header-stamp order; they are sorted and counted), repeated timestamps
  (kept and counted by the timing diagnostics), as the CSV reader does.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading import RunData, sample_rate
from imuchar_helpers.io.validation import check_mapping, check_time, check_values

_FIELD_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def chosen_devices(path: Path, layout: Layout, devices: Sequence[str] | None) -> tuple[str, ...]:
    """``devices`` (default: all of the layout's), each checked to be in the layout."""
    chosen = tuple(devices) if devices is not None else tuple(layout.devices)
    for device in chosen:
        if device not in layout.devices:
            raise ImucharError(f"{path}: device '{device}' is not in the layout {layout.path.name}; its devices are "
                               f"{', '.join(layout.devices)}")
    return chosen


def wanted_columns(layout: Layout, devices: Sequence[str]) -> list[tuple[str, str, str, object, float]]:
    """(device, sensor, axis, column as written in the layout, factor to deg/s or m/s²) for every mapped axis."""
    return [(device, sensor, axis, column, spec.to_si)
            for device in devices
            for sensor, spec in layout.devices[device].items()
            for axis, column in zip(spec.axes, spec.columns)]


def field_path(path: str, *, source: Path, layout: Layout) -> tuple[str | int, ...]:
    """``"angular_velocity.x"`` → ``("angular_velocity", "x")``; ``"gyro_rad[0]"`` → ``("gyro_rad", 0)``."""
    tokens: list[str | int] = []
    position = 0
    text = path.strip()
    while position < len(text):
        if text[position] == "." and tokens and position + 1 < len(text):
            position += 1
        match = _FIELD_TOKEN.match(text, position)
        if not match:
            raise ImucharError(f"{layout.path}: column {path!r} is not a field path; write fields such as "
                               f"\"angular_velocity.x\" or \"gyro_rad[0]\" (reading {source.name})")
        tokens.append(match.group(1) if match.group(1) is not None else int(match.group(2)))
        position = match.end()
    if not tokens:
        raise ImucharError(f"{layout.path}: an empty column name; write a field path such as \"angular_velocity.x\"")
    return tuple(tokens)


def get_field(message, tokens: tuple[str | int, ...]):
    """The value at ``tokens`` (from :func:`field_path`) in a deserialised message."""
    value = message
    for token in tokens:
        value = value[token] if isinstance(token, int) else getattr(value, token)
    return value


def put_in_time_order(time_s: np.ndarray, *, source: Path, what: str) -> tuple[np.ndarray, list[str]]:
    """A stable ordering of the samples by ``time_s`` and the warnings it makes.

    Returns the permutation (identity when already ordered) and one warning line
    for samples out of order and one for repeated times.
    """
    messages = []
    steps = np.diff(time_s)
    backwards = int((steps < 0).sum())
    if backwards:
        first = int(np.argmax(steps < 0)) + 1
        order = np.argsort(time_s, kind="stable")
        messages.append(f"{source}: {backwards} {what}(s) out of time order (the first is sample {first}, "
                        f"{time_s[first]:.9g} s after {time_s[first - 1]:.9g} s); sorted by time, and counted in the "
                        "timing diagnostics")
    else:
        order = np.arange(time_s.size)
    return order, messages  # repeated times are counted by validation.check_time


def assemble(source: Path, layout: Layout, time_s: np.ndarray, columns: Mapping[tuple[str, str, str], np.ndarray], *,
             names: Mapping[tuple[str, str, str], str], time_source: str, step_name: str,
             clocks: Mapping[str, np.ndarray] | None = None, repairs: Sequence[str] = (), what: str = "sample",
             order_by_time: bool = True, stamped: bool = True, unit: str | None = None, unit_fixed: str | None = None,
             time_name: str | None = None, stamp_rate_hz: float | None = None, stamps: str = "time column") -> RunData:
    """A :class:`RunData` from a reader's columns (already in deg/s or m/s²), in time order.

    Parameters
    ----------
    columns : mapping
        ``{(device, sensor, axis): values}``, all the length of ``time_s``.
    names : mapping
        The field or column each came from, for error messages.
    step_name : str
        How the rate is described when it comes from the time steps ("mean header-stamp step").
    clocks : mapping, optional
        Other clocks of the same samples (see :attr:`RunData.clocks`), reordered with them.
    order_by_time : bool
        Sort out-of-order samples with a warning (bags, logs); when False, a backwards step is an error
        (tables, which the CSV reader treats so too).
    stamped, unit, unit_fixed, stamp_rate_hz, stamps : optional
        For :func:`imuchar_helpers.io.validation.check_time`: whether ``time_s`` are the recording's stamps,
        the unit the layout declared, the fix when the format fixes the unit, the stamps' rate when ``time_s``
        was remade from an override, and what the stamps are called.
    time_name : str, optional
        The time's column or field, checked not to be mapped as a channel too.
    """
    check_mapping(layout.path, names, time_name)
    time_s = np.asarray(time_s, dtype=float)
    n = time_s.size
    bad = ~np.isfinite(time_s)
    if bad.any():
        raise ImucharError(f"{source}: the time ({time_source}) is NaN or inf at sample {int(np.argmax(bad)) + 1}; "
                           "repair the recording")
    for key, values in columns.items():
        bad = ~np.isfinite(values)
        if bad.any():
            raise ImucharError(
                f"{source}: {names[key]} ({' '.join(key)}) has {int(bad.sum())} NaN/inf value(s), the first at sample "
                f"{int(np.argmax(bad)) + 1}; remove those samples before analysis or map another field in "
                f"{layout.path.name}")
    repairs = list(repairs)
    if order_by_time:
        order, messages = put_in_time_order(time_s, source=source, what=what)
        repairs += messages
    else:
        steps = np.diff(time_s)
        if (steps < 0).any():
            first = int(np.argmax(steps < 0)) + 1
            raise ImucharError(f"{source}: time goes backwards at sample {first + 1} ({time_s[first - 1]:.6g} s then "
                               f"{time_s[first]:.6g} s); sort the rows by time or split the file into runs")
        order = np.arange(n)
    frame = pd.DataFrame({key: np.asarray(values, dtype=float)[order] for key, values in columns.items()})
    frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["device", "sensor", "axis"])
    time_s = np.ascontiguousarray(time_s[order])
    rate, rate_source = sample_rate(layout, n, *time_s[[0, -1]] if n else (0.0, 0.0), source=source,
                                    step_name=step_name)
    locate = lambda i: f"{what} {i + 1}"  # noqa: E731
    check_values(source, {key: frame[key].to_numpy() for key in columns}, names, locate=locate)
    repairs += check_time(source, layout, time_s, rate_hz=rate, rate_source=rate_source, stamped=stamped, unit=unit,
                          unit_fixed=unit_fixed, locate=locate, stamp_rate_hz=stamp_rate_hz, what=stamps)
    for message in repairs:
        warnings.warn(message, ImucharWarning, stacklevel=3)
    return RunData(source=source, time_s=time_s, channels=frame, sample_rate_hz=float(rate), rate_source=rate_source,
                   warnings=tuple(repairs), time_source=time_source,
                   clocks={name: np.ascontiguousarray(np.asarray(clock, dtype=float)[order]) for name,
                           clock in (clocks or {}).items()})


@dataclass(frozen=True, eq=False)
class RunParts:
    """A run whose devices are on several clocks: one :class:`RunData` per clock, each with its own stamps.

    A bag whose devices are on different topics (``topic`` in ``[devices.<name>]``), or a PX4 log whose devices are
    on different topic instances (``topic``, ``instance``), is read one clock at a time
    (:func:`imuchar_helpers.io.recording.read_parts`); the devices of one clock share its part. The
    samples are never resampled onto a common time base (that would change the noise the Allan deviation
    measures): whatever is computed per device reads :meth:`data_for` that device, and whatever needs one time base
    (timing, stillness, cutting, cleaning) runs once per part. It offers the device accessors of :class:`RunData`
    (``devices``, ``sensors``, ``axes``, ``values``, ``unit``, ``parts``, ``data_for``), and no ``time_s``,
    ``channels`` or ``sample_rate_hz``: code that needs one time base fails loudly rather than mixing clocks.
    """

    parts: tuple[RunData, ...]

    def __post_init__(self):
        if len(self.parts) < 2:
            raise ValueError("RunParts holds two or more clocks; a run on one clock is its RunData")

    @property
    def devices(self) -> tuple[str, ...]:
        """Every part's devices, in part order (the layout's order within each)."""
        return tuple(device for part in self.parts for device in part.devices)

    def data_for(self, device: str) -> RunData:
        """The part holding ``device``: its samples on its own clock."""
        for part in self.parts:
            if device in part.devices:
                return part
        raise KeyError(device)

    def sensors(self, device: str) -> tuple[str, ...]:
        """The sensors of ``device`` (see :meth:`RunData.sensors`)."""
        return self.data_for(device).sensors(device)

    def axes(self, device: str, sensor: str) -> tuple[str, ...]:
        """The axes of ``device``'s ``sensor`` (see :meth:`RunData.axes`)."""
        return self.data_for(device).axes(device, sensor)

    def values(self, device: str, sensor: str) -> np.ndarray:
        """``device``'s ``sensor`` on its own clock (see :meth:`RunData.values`)."""
        return self.data_for(device).values(device, sensor)

    @staticmethod
    def unit(sensor: str) -> str:
        """The SI unit of ``sensor``'s channels."""
        return RunData.unit(sensor)

    @property
    def source(self) -> Path:
        """The recording."""
        return self.parts[0].source

    @property
    def sha256(self) -> str | None:
        """The recording's digest (every part reads the same bytes)."""
        return self.parts[0].sha256

    @property
    def warnings(self) -> tuple[str, ...]:
        """Every part's repairs."""
        return tuple(w for part in self.parts for w in part.warnings)

    def replace_parts(self, parts) -> RunParts:
        """The same run with each part replaced (cut, cleaned), in the same order."""
        return RunParts(tuple(parts))
