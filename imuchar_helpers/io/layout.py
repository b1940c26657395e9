"""Layouts: which column (or message field) holds what, in which unit.

A layout is a TOML file (see ``data/layouts/``)::

    [layout]
    name = "samsung_s5"
    format = "csv"             # csv (default), rosbag, ulog, lvm or parquet
    header = true              # the CSV has a header row (default true)
    comment = "#"              # lines starting with this are skipped (optional)
    delimiter = ","            # optional, default ","
    sample_rate_hz = 10.0      # optional: overrides the rate derived from time

    [time]                     # optional when sample_rate_hz is given
    column = "t_s"             # a header name, or a 1-based column index
    unit = "s"                 # s, ms, us or ns

    [devices.phone.gyro]
    columns = ["gyro_x", "gyro_y", "gyro_z"]   # one to three: names or 1-based indices
    unit = "rad/s"             # deg/s, rad/s or deg/h
    [devices.phone.accel]
    columns = [2, 3, 4]
    unit = "m/s^2"             # m/s^2 or g or mg

    [devices.fog.gyro]         # a single-axis gyro
    columns = ["rate"]
    axes = ["z"]               # optional: default by count, ["x"], ["x", "y"], ["x", "y", "z"]
    unit = "deg/h"

A sensor maps one to three columns; ``axes`` names the axis of each (default by
count). A device carries a gyro, an accelerometer or both. Readers convert every
gyro to deg/s and every accelerometer to m/s².

Other formats use the same tables (the readers are in :mod:`imuchar_helpers.io.recording`):

* ``format = "rosbag"`` (ROS 1 ``.bag``; ROS 2 bag folder, ``.db3`` or ``.mcap``): ``topic = "/imu/data"``
  (optional when the bag has one ``sensor_msgs/Imu`` topic); columns are field paths,
  ``["angular_velocity.x", "angular_velocity.y", "angular_velocity.z"]``; time is the header stamp,
  or the bag's receive time with ``[time] source = "receive"``. Several IMUs in one bag: ``topic`` in
  ``[devices.<name>]`` gives a device its own topic (the layout's ``topic`` is the others'); each topic is read on
  its own clock (:meth:`Layout.clock_groups`), and one run holds them all
  (:class:`~imuchar_helpers.io.records.RunParts`).
* ``format = "ulog"`` (PX4 ``.ulg``): ``topic = "sensor_combined"`` (the default), ``instance = 0``
  for multi-instance topics; columns ``["gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"]``; time is the
  ``timestamp`` field in µs (``[time] column = "timestamp_sample"`` picks another field). Several IMUs in one log:
  ``topic = "sensor_gyro"`` and/or ``instance = 1`` in ``[devices.<name>]`` give a device its own topic instance
  (what it leaves out is the layout's); each (topic, instance) is read on its own clock, all in one run, as a bag's
  topics are.
* any format: ``ros_topic = "/imu0"`` names the ROS topic the exports give (Kalibr's ``rostopic``; a bag's
  own topic otherwise); a ``[stillness]`` table overrides the still detector's thresholds
  (:data:`imuchar_helpers.units.STILLNESS_DEFAULTS`, e.g. ``gyro_spread_deg_s = 1.0``).
* ``format = "lvm"`` (LabVIEW): columns are channel names; the rate is the time column's step
  (``sample_rate_hz`` overrides it), checked against the header Δt.
* ``format = "parquet"``: like CSV (column names or 1-based indices, ``[time]`` or ``sample_rate_hz``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import check_keys, load_toml, require, stillness_table, suggest
from imuchar_helpers.units import AXES, SENSOR_UNITS, SENSORS, TIME_UNITS_TO_S

_UNIT_ALIASES = {"m/s2": "m/s^2", "m/s²": "m/s^2", "mps2": "m/s^2", "dps": "deg/s", "rad/sec": "rad/s",
                 "deg/sec": "deg/s", "µs": "us"}

_LAYOUT_KEYS = ("name", "description", "format", "topic", "instance", "header", "comment", "delimiter",
                "sample_rate_hz", "reconstructed", "ros_topic")
_TOP_KEYS = ("layout", "time", "devices", "columns", "stillness")
_TIME_KEYS = ("column", "unit", "source")
#: The recording formats a layout can name.
FORMATS = ("csv", "rosbag", "ulog", "lvm", "parquet")
#: The clocks of a bag message: its header stamp (default) or the time the bag recorded it.
TIME_SOURCES = ("header", "receive")
_SENSOR_KEYS = ("columns", "axes", "unit", "note")

Column = str | int


@dataclass(frozen=True)
class SensorColumns:
    """One sensor's axis columns (one to three), their axis names, and the factor to deg/s or m/s².

    ``axes[i]`` is the axis that ``columns[i]`` holds: a subset of x, y, z, kept in that order
    whatever order the layout file lists them in.
    """

    columns: tuple[Column, ...]
    unit: str
    to_si: float
    axes: tuple[str, ...] = AXES


@dataclass(frozen=True)
class Layout:
    """A parsed layout file.

    Attributes
    ----------
    devices : dict
        ``{device: {sensor: SensorColumns}}`` with sensor in ``("gyro", "accel")``.
    time_column, time_unit_to_s
        Where the time is and its factor to seconds (``None`` when the rate is given instead).
    sample_rate_hz
        Optional override of the sampling rate, Hz.
    """

    path: Path
    name: str
    description: str
    header: bool
    comment: str | None
    delimiter: str
    sample_rate_hz: float | None
    time_column: Column | None
    time_unit: str | None
    devices: dict[str, dict[str, SensorColumns]]
    column_notes: dict[str, str]
    reconstructed: bool
    format: str = "csv"
    topic: str | None = None
    instance: int | None = None
    time_source: str | None = None
    stillness: dict | None = None
    ros_topic: str | None = None
    #: A rosbag or ulog layout's per-device topics (``topic`` in ``[devices.<name>]``): several IMUs in one bag or log.
    device_topics: dict = field(default_factory=dict)
    #: A ulog layout's per-device topic instances (``instance`` in ``[devices.<name>]``).
    device_instances: dict = field(default_factory=dict)

    def clock_of(self, device: str):
        """The clock ``device`` is read on: a bag's topic (the device's own, else the layout's); a log's (topic,
        instance), each the device's own, else the layout's (topic default ``sensor_combined``; instance None: the
        topic's only one); None in every other layout.
        """
        if self.format == "ulog":
            return (self.device_topics.get(device, self.topic or "sensor_combined"),
                    self.device_instances.get(device, self.instance))
        return self.device_topics.get(device, self.topic)

    def clock_name(self, device: str) -> str:
        """:meth:`clock_of` in words: ``"/imu/data"``, ``"sensor_gyro instance 1"`` (``""`` when not known)."""
        clock = self.clock_of(device)
        return _clock_text(*clock) if isinstance(clock, tuple) else clock or ""

    def clock_groups(self, devices=None) -> tuple[tuple[str, ...], ...]:
        """``devices`` (default: all) grouped by clock (:meth:`clock_of`): one group per topic a bag's devices are
        read from, per (topic, instance) of a log's, in the order they first appear; one group in every other layout.
        """
        chosen = tuple(devices) if devices is not None else tuple(self.devices)
        groups: dict = {}
        for device in chosen:
            groups.setdefault(self.clock_of(device), []).append(device)
        return tuple(tuple(group) for group in groups.values()) if len(groups) > 1 else (chosen,)

    @property
    def time_unit_to_s(self) -> float | None:
        """The factor from the time column's unit to s, or None when the unit is not known."""
        return None if self.time_unit is None else TIME_UNITS_TO_S[self.time_unit]


def _clock_text(topic: str, instance: int | None) -> str:
    """A log's (topic, instance) in words."""
    return topic if instance is None else f"{topic} instance {instance}"


def _normalise_unit(unit: str) -> str:
    unit = unit.strip()
    return _UNIT_ALIASES.get(unit, unit)


def _column(value, *, source, where) -> Column:
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise ImucharError(f"{source}: {where} must be a column name or a 1-based index, not {value!r}")
    if isinstance(value, int) and value < 1:
        raise ImucharError(f"{source}: {where} is {value}; column indices are 1-based (the first column is 1)")
    return value


#: A device name is a label in pages and tables: letters, digits, space and . _ + - ( ), at most 40 characters.
_DEVICE = re.compile(r"[A-Za-z0-9][A-Za-z0-9 ._+()-]{0,39}")


def _delimiter(meta: dict, *, source: Path) -> str:
    value = meta.get("delimiter", ",")
    if value == "\\t" or (isinstance(value, str) and value.lower() == "tab"):
        raise ImucharError(f"{source}: delimiter = '{value}' in [layout] is not a tab but {len(value)} characters; "
                           'write delimiter = "\\t" (in double quotes, which TOML reads as a tab)')
    if not isinstance(value, str) or len(value) != 1:
        raise ImucharError(f"{source}: delimiter in [layout] must be one character such as \",\", \";\" or \"\\t\", "
                           f"not {value!r}")
    if value in "\"\r\n" or value.isalnum() or value in ".-+":
        raise ImucharError(f"{source}: delimiter {value!r} in [layout] cannot separate numbers; use \",\", \";\", "
                           "\"|\", \" \" or \"\\t\"")
    return value


def _check_unique(time_column, devices: dict, *, source: Path, device_topics: dict | None = None,
                  of_clock: bool = False) -> None:
    """A column mapped twice (by the same name or index) is an error; the reader also checks names against indices.

    ``device_topics``: the clock of each device that names its own (a bag's topic, a log's topic instance, which the
    message names when ``of_clock``).
    """
    seen: dict = {}
    places = [("time", time_column)] if time_column is not None else []
    topics = device_topics or {}
    places += [(f"{device} {sensor} {axis}", column if device not in topics else (topics[device], column))
               for device, sensors in devices.items()
               for sensor, spec in sensors.items() for axis, column in zip(spec.axes, spec.columns)]
    for what, column in places:  # a bag's field is one quantity per topic
        if column in seen:
            shown = f"{column[1]!r} of {column[0]}" if of_clock and isinstance(column, tuple) else repr(column)
            raise ImucharError(f"{source}: column {shown} is mapped twice, as {seen[column]} and as {what}; "
                               "each column holds one quantity: fix the layout's column map")
        seen[column] = what


def _axes(spec: dict, columns: list, *, source, where) -> tuple[str, ...]:
    """The axis name of each column: the layout's ``axes``, or x, y, z by count."""
    if not 1 <= len(columns) <= len(AXES):
        raise ImucharError(f"{source}: {where} columns must list one to three columns (one per axis), not "
                           f"{len(columns)}")
    if "axes" not in spec:
        return AXES[: len(columns)]
    axes = spec["axes"]
    if not isinstance(axes, list) or not all(isinstance(a, str) for a in axes):
        raise ImucharError(f"{source}: {where} axes must be a list of axis names such as [\"x\", \"y\", \"z\"], not "
                           f"{axes!r}")
    if len(axes) != len(columns):
        raise ImucharError(f"{source}: {where} lists {len(columns)} column(s) but {len(axes)} axes; give one axis name "
                           "per column")
    for axis in axes:
        if axis not in AXES:
            raise ImucharError(f"{source}: {where} axis {axis!r} is not an axis name; use x, y or z")
    if len(set(axes)) != len(axes):
        raise ImucharError(f"{source}: {where} names an axis twice in {axes}; each axis has one column")
    return tuple(axes)


def load_layout(path: str | Path) -> Layout:
    """Read and validate a layout TOML file.

    Raises
    ------
    ImucharError
        On a missing file, bad TOML, an unknown or misspelt key, a unit that is not
        accepted, or a sensor whose columns are not one to three distinct columns with
        as many distinct axis names.
    """
    path = Path(path)
    doc = load_toml(path, "layout")
    check_keys(doc, _TOP_KEYS, source=path, where="the layout's top level")
    for table in ("layout", "time", "devices", "columns"):
        if table in doc and not isinstance(doc[table], dict):
            raise ImucharError(f"{path}: '{table}' must be a [{table}] table, not {doc[table]!r}")
    meta = doc.get("layout", {})
    header, rate, delimiter, comment = _layout_table(meta, source=path)
    fmt, topic, instance = _format_keys(meta, source=path)
    time_column, time_unit, time_source = _time_table(doc, fmt, rate, source=path)
    devices, device_topics, device_instances = _devices(doc.get("devices"), fmt, source=path)  # [layout] as written
    notes = doc.get("columns", {})
    if not isinstance(notes, dict):
        raise ImucharError(f"{path}: [columns] must be a table of column notes like gyro_x = \"rad/s, x axis\", not "
                           f"{notes!r}")
    layout = Layout(
        path=path,
        name=str(meta.get("name", path.stem)),
        description=str(meta.get("description", "")),
        header=header,
        comment=comment,
        delimiter=delimiter,
        sample_rate_hz=float(rate) if rate is not None else None,
        time_column=time_column,
        time_unit=time_unit,
        devices=devices,
        column_notes={str(k): str(v) for k, v in notes.items()},
        reconstructed=bool(meta.get("reconstructed", False)),
        format=fmt,
        topic=topic,
        instance=instance,
        time_source=time_source,
        stillness=stillness_table(doc.get("stillness", {}), source=path, where="[stillness]"),
        ros_topic=_ros_topic(meta.get("ros_topic"), source=path),
        device_topics=device_topics,
        device_instances=device_instances,
    )
    own = {device: layout.clock_name(device) for device in (*device_topics, *device_instances)}
    _check_unique(time_column, devices, source=path, device_topics=own, of_clock=fmt == "ulog")
    return layout


def _layout_table(meta: dict, *, source: Path) -> tuple[bool, float | None, str, str | None]:
    """[layout]'s header, sample_rate_hz, delimiter and comment, checked."""
    path = source
    check_keys(meta, _LAYOUT_KEYS, source=path, where="[layout]")
    for key in ("header", "reconstructed"):
        if key in meta and not isinstance(meta[key], bool):
            raise ImucharError(f"{path}: '{key}' in [layout] must be true or false (without quotes), not {meta[key]!r}")
    header = meta.get("header", True)
    for key in ("name", "description"):
        if key in meta and not isinstance(meta[key], str):
            raise ImucharError(f"{path}: '{key}' in [layout] must be a string in quotes, not {meta[key]!r}")
    rate = meta.get("sample_rate_hz")
    if rate is not None and (isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate)
                             or rate <= 0):
        raise ImucharError(f"{path}: 'sample_rate_hz' in [layout] must be a positive finite number of Hz, not {rate!r}")
    delimiter = _delimiter(meta, source=path)
    comment = meta.get("comment")
    if comment is not None and (not isinstance(comment, str) or not comment.strip() or comment == delimiter):
        raise ImucharError(f"{path}: 'comment' in [layout] must be the characters that start a comment line, such as "
                           f"\"#\", not {comment!r}")
    return header, rate, delimiter, comment


def _time_table(doc: dict, fmt: str, rate, *, source: Path) -> tuple[Column | None, str | None, str | None]:
    """[time] for the layout's format: (column, unit, bag clock), each None where the format does not use it."""
    path = source
    time_column = time_unit = time_source = None
    time = doc.get("time", {})
    if "time" in doc:
        check_keys(time, _TIME_KEYS, source=path, where="[time]")
    if fmt in ("csv", "parquet"):
        if "source" in time:
            raise ImucharError(f"{path}: [time] source is for rosbag layouts; a {fmt} layout names its time column and "
                               "unit")
        if "time" in doc:
            time_column = _column(require(time, "column", (str, int), source=path, where="[time]"), source=path,
                                  where="[time] column")
            time_unit = _time_unit(require(time, "unit", str, source=path, where="[time]"), source=path)
        elif rate is None:
            raise ImucharError(f"{path}: the layout has neither a [time] column nor [layout] sample_rate_hz; add one "
                               "of them")
    elif fmt == "rosbag":
        extra = [key for key in ("column", "unit") if key in time]
        if extra:
            raise ImucharError(f"{path}: [time] {extra[0]} is not used by a rosbag layout: its time is the header "
                               f"stamp, or the receive time with [time] source = \"receive\"; remove '{extra[0]}'")
        time_source = time.get("source", "header")
        if time_source not in TIME_SOURCES:
            hint = suggest(str(time_source), TIME_SOURCES, otherwise="use \"header\" or \"receive\"")
            raise ImucharError(f"{path}: [time] source {time_source!r} is not a bag clock; {hint}")
    elif fmt == "ulog":
        if "source" in time:
            raise ImucharError(f"{path}: [time] source is for rosbag layouts; a ulog layout's time is a field ([time] "
                               "column = \"timestamp\")")
        time_column = time.get("column", "timestamp")
        if not isinstance(time_column, str):
            raise ImucharError(f"{path}: [time] column of a ulog layout is a field name such as \"timestamp\", not "
                               f"{time_column!r}")
        time_unit = _time_unit(time.get("unit", "us"), source=path)
    elif time:  # lvm
        raise ImucharError(f"{path}: an lvm layout takes its time from the file (its time column or header Delta_X); "
                           "remove [time] and set [layout] sample_rate_hz to override the rate")
    return time_column, time_unit, time_source


def _devices(devices_doc, fmt: str, *, source: Path
             ) -> tuple[dict[str, dict[str, SensorColumns]], dict[str, str], dict[str, int]]:
    """[devices.*]: each device's sensors, and the topics and instances of the devices that name their own (rosbag
    and ulog layouts).
    """
    path = source
    if not isinstance(devices_doc, dict) or not devices_doc:
        raise ImucharError(f"{path}: the layout lists no devices; add a [devices.<name>.gyro] table with columns and "
                           "unit")
    devices: dict[str, dict[str, SensorColumns]] = {}
    device_topics: dict[str, str] = {}
    device_instances: dict[str, int] = {}
    own = ("topic", "instance") if fmt == "ulog" else ("topic",)
    for device, sensors in devices_doc.items():
        if not _DEVICE.fullmatch(device):
            raise ImucharError(f"{path}: device name {device!r} is not allowed; use letters, digits, space and . _ + - "
                               "( ), starting with a letter or digit, at most 40 characters")
        if not isinstance(sensors, dict) or not set(sensors) - {"topic", "instance"}:
            raise ImucharError(f"{path}: [devices.{device}] must hold a gyro and/or accel table with columns and unit")
        if "instance" in sensors and fmt != "ulog":
            raise ImucharError(f"{path}: instance in [devices.{device}] is for ulog layouts (a PX4 log with several "
                               f"instances of a topic), not format = \"{fmt}\"; remove it")
        check_keys(sensors, (*SENSORS, *own), source=path, where=f"[devices.{device}]")
        if "topic" in sensors:
            device_topics[device] = _device_topic(sensors["topic"], device, fmt, source=path)
        if "instance" in sensors:
            device_instances[device] = _device_instance(sensors["instance"], device, source=path)
        devices[device] = {sensor: _sensor(spec, sensor, fmt, source=path, where=f"[devices.{device}.{sensor}]")
                           for sensor, spec in sensors.items() if sensor not in own}
    return devices, device_topics, device_instances


def _device_topic(topic, device: str, fmt: str, *, source: Path) -> str:
    """``topic`` in ``[devices.<device>]``, checked: a bag's or a log's topic name."""
    if fmt not in ("rosbag", "ulog"):
        raise ImucharError(f"{source}: topic in [devices.{device}] is for rosbag and ulog layouts (several IMUs in "
                           f"one bag or log), not format = \"{fmt}\"; remove it")
    if not isinstance(topic, str) or not topic:
        example = "/imu/data" if fmt == "rosbag" else "sensor_gyro"
        raise ImucharError(f"{source}: topic in [devices.{device}] must be a topic name such as \"{example}\", "
                           f"not {topic!r}")
    return topic


def _device_instance(instance, device: str, *, source: Path) -> int:
    """``instance`` in ``[devices.<device>]`` of a ulog layout, checked: a topic instance number."""
    if isinstance(instance, bool) or not isinstance(instance, int) or instance < 0:
        raise ImucharError(f"{source}: instance in [devices.{device}] must be a topic instance number (0, 1, ...) "
                           f"without quotes, not {instance!r}; fix it or remove it (the layout's instance is used)")
    return instance


def _sensor(spec, sensor: str, fmt: str, *, source: Path, where: str) -> SensorColumns:
    """One [devices.<name>.<sensor>] table: its columns (x, y, z order), axes and unit."""
    path = source
    if not isinstance(spec, dict):
        raise ImucharError(f"{path}: {where} must be a table with columns and unit, not {spec!r}")
    check_keys(spec, _SENSOR_KEYS, source=path, where=where)
    columns = require(spec, "columns", list, source=path, where=where)
    axes = _axes(spec, columns, source=path, where=where)
    unit = _normalise_unit(require(spec, "unit", str, source=path, where=where))
    factors = SENSOR_UNITS[sensor]
    if unit not in factors:
        raise ImucharError(f"{path}: unit '{unit}' in {where} is not a {sensor} unit; use one of {', '.join(factors)}")
    cols = tuple(_column(c, source=path, where=f"{where} column {c!r}") for c in columns)
    if fmt in ("rosbag", "ulog") and not all(isinstance(c, str) for c in cols):
        example = '"angular_velocity.x"' if fmt == "rosbag" else '"gyro_rad[0]"'
        raise ImucharError(f"{path}: {where} columns of a {fmt} layout are message field paths such as {example}, not "
                           f"{columns}")
    pairs = sorted(zip(axes, cols), key=lambda pair: AXES.index(pair[0]))  # x before y before z
    return SensorColumns(tuple(c for _, c in pairs), unit, factors[unit], tuple(a for a, _ in pairs))


def _ros_topic(value, *, source) -> str | None:
    """[layout] ros_topic: the ROS topic the exports name (Kalibr's rostopic), for a record that came from one."""
    if value is None:
        return None
    if not isinstance(value, str) or not re.fullmatch(r"/?[A-Za-z~_][A-Za-z0-9_/]*", value):
        raise ImucharError(f"{source}: [layout] ros_topic must be a ROS topic name such as \"/imu0\", not {value!r}")
    return value


def _time_unit(unit, *, source) -> str:
    if not isinstance(unit, str):
        raise ImucharError(f"{source}: 'unit' in [time] must be a str such as \"s\", not {unit!r}")
    unit = _normalise_unit(unit)
    if unit not in TIME_UNITS_TO_S:
        raise ImucharError(f"{source}: time unit '{unit}' in [time] is not known; use one of "
                           f"{', '.join(TIME_UNITS_TO_S)}")
    return unit


def _format_keys(meta: dict, *, source) -> tuple[str, str | None, int | None]:
    """[layout] format, topic and instance, checked against each other."""
    fmt = meta.get("format", "csv")
    if fmt not in FORMATS:
        hint = suggest(str(fmt), FORMATS, otherwise=f"use one of {', '.join(FORMATS)}")
        raise ImucharError(f"{source}: [layout] format {fmt!r} is not a recording format; {hint}")
    topic = meta.get("topic")
    if topic is not None:
        if fmt not in ("rosbag", "ulog"):
            raise ImucharError(f"{source}: [layout] topic is for rosbag and ulog layouts, not format = \"{fmt}\"; "
                               "remove it")
        if not isinstance(topic, str) or not topic:
            raise ImucharError(f"{source}: [layout] topic must be a topic name such as \"/imu/data\", not {topic!r}")
    instance = meta.get("instance")
    if instance is not None:
        if fmt != "ulog":
            raise ImucharError(f"{source}: [layout] instance is for ulog layouts (multi-instance topics), not format = "
                               f"\"{fmt}\"; remove it")
        if isinstance(instance, bool) or not isinstance(instance, int) or instance < 0:
            raise ImucharError(f"{source}: [layout] instance must be a topic instance number (0, 1, ...), not "
                               f"{instance!r}")
    return fmt, topic, instance
