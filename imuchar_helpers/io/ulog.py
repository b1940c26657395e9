"""PX4 ULog (``.ulg``) files through a layout, read with ``pyulog``.

A layout with ``format = "ulog"``::

    [layout]
    format = "ulog"
    topic = "sensor_combined"    # the default; or sensor_gyro, sensor_accel, vehicle_imu ...
    instance = 0                 # needed when the log holds several instances of the topic

    [devices.px4.gyro]
    columns = ["gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"]
    unit = "rad/s"
    [devices.px4.accel]
    columns = ["accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]"]
    unit = "m/s^2"

Time is the topic's ``timestamp`` field in µs since boot (``[time] column =
"timestamp_sample"`` picks another field). ``sensor_gyro`` and ``sensor_accel``
are separate topics with their own timestamps, one instance per IMU (fields
``x``, ``y``, ``z``): a device may name its own ``topic`` and ``instance``::

    [devices.gyro1]
    topic = "sensor_gyro"
    instance = 1
    [devices.gyro1.gyro]
    columns = ["x", "y", "z"]
    unit = "rad/s"

and each (topic, instance) is read on its own clock, never resampled
(:func:`imuchar_helpers.io.recording.read_parts` gives one
:class:`~imuchar_helpers.io.records.RunParts` of them; :func:`read_ulog` reads
the devices of one).

Decisions: samples out of timestamp order are sorted and counted (a warning),
repeated timestamps kept and counted; the logger's own dropout records inside
the topic's time span are reported as a warning (their samples are missing and
show as gaps in the timing diagnostics); several instances of the topic and no
``instance`` is an error listing them with their counts and rates. A log that
pyulog flags as corrupt (``file_corruption``: damaged messages it skipped) and a
log cut short (its last message incomplete: an interrupted copy) are warnings;
then every sample passes :mod:`imuchar_helpers.io.validation` (a time unit
declared wrong, such as µs stamps read as ms, is an error naming the unit).

References
----------
.. [1] PX4 Autopilot, "ULog File Format" (message types F, A, D and O; timestamps in µs).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import suggest
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.records import assemble, chosen_devices, wanted_columns
from imuchar_helpers.io.validation import quoted, regular_file

#: Topics that carry IMU samples in PX4 logs, in the order a guess prefers them.
IMU_TOPICS = ("sensor_combined", "vehicle_imu", "sensor_gyro", "sensor_accel")


@dataclass(frozen=True)
class UlogTopic:
    """One topic instance of a ULog: its sample count, rate (Hz, from ``timestamp``) and fields."""

    name: str
    instance: int
    count: int
    rate_hz: float
    fields: tuple[str, ...]

    def describe(self) -> str:
        """One line for a listing: the message name, its instance, count and rate."""
        rate = f"{self.rate_hz:.4g} Hz" if np.isfinite(self.rate_hz) else "rate unknown"
        return f"{self.name} instance {self.instance} ({self.count} samples, {rate})"


class _WatchedFile:
    """A read-only file that remembers whether a read came back short of what was asked (a file cut mid-message)."""

    def __init__(self, handle):
        self.handle = handle
        self.short = False

    def read(self, size=-1):
        data = self.handle.read(size)
        if size is not None and size > 0:
            self.short = 0 < len(data) < size
        return data

    def __getattr__(self, name):
        return getattr(self.handle, name)


def _load(path: Path, topics: Sequence[str] | None = None):
    from pyulog import ULog

    regular_file(path, "a PX4 ULog (.ulg) file")
    try:
        with open(path, "rb") as handle:
            watched = _WatchedFile(handle)
            log = ULog(watched, message_name_filter_list=list(topics) if topics else None)
    except Exception as exc:  # pyulog raises many types on damaged input; the user needs one line
        raise ImucharError(f"{path}: cannot be read as a PX4 ULog ({type(exc).__name__}: {quoted(exc, 120)}); "
                           "check that the file is a complete .ulg") from None
    log.imuchar_cut = watched.short
    return log


def _topic(data) -> UlogTopic:
    stamps = np.asarray(data.data["timestamp"], dtype=np.float64)
    span = (stamps[-1] - stamps[0]) * 1e-6 if stamps.size > 1 else 0.0
    return UlogTopic(data.name, int(data.multi_id), int(stamps.size),
                     (stamps.size - 1) / span if span > 0 else float("nan"),
                     tuple(data.data))


def ulog_topics(path: str | Path) -> list[UlogTopic]:
    """Every topic instance of the log at ``path`` with its count, rate and fields."""
    return [_topic(data) for data in _load(Path(path)).data_list]


def run_clock(path: Path, layout: Layout, devices: Sequence[str]) -> tuple[str, int | None]:
    """The (topic, instance) ``devices`` are read from (:meth:`Layout.clock_of`: one for all of them)."""
    clocks = {layout.clock_of(device) for device in devices}
    if len(clocks) > 1:
        listed = ", ".join(f"{d} on {layout.clock_name(d)}" for d in devices)
        raise ImucharError(f"{path}: the devices of one record are on different topic instances ({listed}), each "
                           "with its own clock; read them one at a time (imuchar_helpers.io.recording.read_parts, as "
                           "the chapters do), or give each its own run (devices = [\"...\"] in the manifest)")
    return clocks.pop() if clocks else (layout.topic or "sensor_combined", layout.instance)


def _table(layout: Layout, devices: Sequence[str], own: dict) -> str:
    """Where the group's topic (``own = layout.device_topics``) or instance is set: a device's table, else [layout]."""
    named = [device for device in devices if device in own]
    return f"[devices.{named[0]}]" if named else "[layout]"


def _instance_data(path: Path, log, topic: str, instance: int | None, *, where: str, table: str,
                   instance_table: str):
    """The data of ``topic``'s ``instance`` (None: its only one) in ``log``; else an error naming those present."""
    instances = sorted((data for data in log.data_list if data.name == topic), key=lambda data: data.multi_id)
    if not instances:
        every = ulog_topics(path)
        imu = [t.describe() for t in every if t.name in IMU_TOPICS]
        hint = suggest(topic, sorted({t.name for t in every}), otherwise="")
        listed = "; ".join(imu) if imu else ", ".join(sorted({t.name for t in every})) or "no topics"
        raise ImucharError(f"{path}: the log has no topic {topic!r} ({where}){'; ' + hint if hint else ''}; "
                           f"its IMU topics are {listed}; set topic = \"...\" in {table}")
    if instance is None:
        if len(instances) > 1:
            listed = "; ".join(_topic(data).describe() for data in instances)
            raise ImucharError(f"{path}: the log has {len(instances)} instances of {topic}: {listed}; set instance "
                               f"= {instances[0].multi_id} (or another of them) in {instance_table} ({where})")
        return instances[0]
    match = [data for data in instances if data.multi_id == instance]
    if not match:
        listed = "; ".join(_topic(data).describe() for data in instances)
        raise ImucharError(f"{path}: {topic} has no instance {instance} ({where}); it has {listed}; fix "
                           f"instance in {instance_table}")
    return match[0]


def _repairs(path: Path, log, time_s: np.ndarray, layout: Layout, time_field: str, label: str) -> list[str]:
    """The warnings of a log read: corrupt, cut short, the logger's dropouts while the topic was logged."""
    repairs = []
    if log.file_corruption:
        repairs.append(f"{path}: the log is corrupt (pyulog found damaged messages and skipped them); samples around "
                       "them are missing and show as gaps in the timing diagnostics: copy the log again from the "
                       "logger's card if you can")
    if getattr(log, "imuchar_cut", False):
        repairs.append(f"{path}: the log is cut short (its last message is incomplete: an interrupted copy or a power "
                       "cut); the samples before it are used: copy the log again from the logger's card if you can")
    start, stop = time_s.min() / layout.time_unit_to_s, time_s.max() / layout.time_unit_to_s
    dropouts = ([d.duration for d in log.dropouts if d.duration > 0 and start <= d.timestamp <= stop]
                if time_field == "timestamp" else [])
    if dropouts:
        repairs.append(f"{path}: the logger recorded {len(dropouts)} dropout(s) while {label} was logged, "
                       f"{sum(dropouts)} ms in all (largest {max(dropouts)} ms); their samples are missing and show as "
                       "gaps in the timing diagnostics")
    return repairs


def read_ulog(path: str | Path, layout: Layout, *, devices: Sequence[str] | None = None) -> RunData:
    """Read a PX4 ULog through ``layout`` into a :class:`RunData` in deg/s and m/s².

    ``devices`` (default: all the layout's) must share one (topic, instance): a layout whose devices name topic
    instances of their own is read one clock at a time by :func:`imuchar_helpers.io.recording.read_parts`.

    Raises
    ------
    ImucharError
        One line naming the file, the key (topic, instance, column) and the fix.
    """
    path = Path(path)
    chosen = chosen_devices(path, layout, devices)
    wanted = wanted_columns(layout, chosen)
    where = f"layout {layout.path.name}"
    topic, instance = run_clock(path, layout, chosen)
    log = _load(path, [topic])
    table = _table(layout, chosen, layout.device_topics)
    own_instance = any(device in layout.device_instances for device in chosen)
    data = _instance_data(path, log, topic, instance, where=where, table=table,
                          instance_table=_table(layout, chosen, layout.device_instances) if own_instance else table)
    label = f"{topic} instance {instance}" if own_instance else topic
    fields = data.data
    time_field = layout.time_column or "timestamp"
    for column in [time_field] + [column for *_, column, _ in wanted]:
        if column not in fields:
            hint = suggest(column, list(fields), otherwise=f"its fields are {', '.join(list(fields)[:16])}"
                                                           f"{' ...' if len(fields) > 16 else ''}")
            what = "[time] column" if column == time_field else "column"
            raise ImucharError(f"{path}: {what} {column!r} ({where}) is not a field of {label}; {hint}")
    time_s = np.asarray(fields[time_field], dtype=np.float64) * layout.time_unit_to_s
    if time_s.size < 2:
        raise ImucharError(f"{path}: {label} holds {time_s.size} sample(s); a run needs at least two samples")
    repairs = _repairs(path, log, time_s, layout, time_field, label)
    columns = {(device, sensor, axis): np.asarray(fields[column], dtype=np.float64) * to_si for device, sensor, axis,
               column, to_si in wanted}
    names = {(device, sensor, axis): f"field {column!r} of {label}" for device, sensor, axis, column, _ in wanted}
    return assemble(path, layout, time_s, columns, names=names, time_source=f"{label} {time_field}",
                    step_name=f"mean {time_field} step", repairs=repairs, unit=layout.time_unit,
                    time_name=f"field {time_field!r} of {label}", stamps=f"{time_field} field")
