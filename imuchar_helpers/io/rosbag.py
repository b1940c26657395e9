"""ROS 1 and ROS 2 bags through a layout, read with the pure-Python ``rosbags`` library (no ROS install).

A layout with ``format = "rosbag"`` reads a ROS 1 ``.bag`` file or a ROS 2 bag
(its folder, or the ``.db3``/``.mcap`` file inside it beside ``metadata.yaml``)::

    [layout]
    format = "rosbag"
    topic = "/imu/data"          # optional when the bag has exactly one sensor_msgs/Imu topic

    [time]
    source = "header"            # the default; "receive" takes the time the bag recorded each message

    [devices.imu.gyro]
    columns = ["angular_velocity.x", "angular_velocity.y", "angular_velocity.z"]
    unit = "rad/s"
    [devices.imu.accel]
    columns = ["linear_acceleration.x", "linear_acceleration.y", "linear_acceleration.z"]
    unit = "m/s^2"

Columns are field paths into the message, so any message type with numeric
fields works (``sensor_msgs/Imu`` is what the topic listing looks for).

Decisions (tested in ``tests/io/test_rosbag.py``):

* time is the header stamp; the receive time is kept beside it
  (:attr:`RunData.clocks`) for the timing diagnostics, which compare the two;
* messages whose header stamps are out of order are sorted by stamp and counted
  (a warning); repeated stamps are kept and counted;
* no header stamps at all (every stamp zero, or a message without a header):
  the receive time is used, with a warning; some stamps zero and others not is
  an error that asks for ``[time] source = "receive"``;
* several Imu topics and no ``topic``: an error listing them with their counts
  and rates; the reader never picks one silently;
* devices on different topics (``topic`` in ``[devices.<name>]``) are read one topic
  at a time, each on its own clock (:func:`imuchar_helpers.io.recording.read_parts`);
  this reader reads the devices of one topic and refuses devices on several;
* several publishers on the topic (ROS 1 connections from different nodes,
  distinct ``header.frame_id``, or header stamps that go back in more than
  :data:`MAX_INTERLEAVED` of the messages as received: two stamp sequences
  interleaved) are refused with one line, never merged into one faster stream;
* a bag whose index counts another number of messages on the topic than it
  holds is a warning; a FIFO or device given as the bag or inside a ROS 2 bag's
  folder is refused before anything opens it; then every sample passes
  :mod:`imuchar_helpers.io.validation`.

References
----------
.. [1] ROS Enhancement Proposal 145, "Conventions for IMU Sensor Drivers"
   (angular velocity in rad/s, linear acceleration in m/s², header stamp at the
   time of measurement).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import suggest
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.records import assemble, chosen_devices, field_path, get_field, wanted_columns
from imuchar_helpers.io.validation import quoted, regular_file

#: The message types listed as IMU topics (ROS 2 spelling and ROS 1 spelling).
IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
#: The suffixes of bag files (a ROS 2 bag may also be named by its folder).
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
#: Header stamps going back in more than this share of the messages (as received) are two publishers interleaved.
MAX_INTERLEAVED = 0.05
#: A bag's stamps are nanoseconds: the fix when their rate is implausible.
_STAMP_FIX = ("a bag's header stamps are nanoseconds, so the publisher stamped them wrong: set [time] source = "
              "\"receive\" in the layout to use the bag's receive time")


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: its message type, count and receive-time rate (Hz; NaN under two messages).

    An Imu topic's rate spans its own first and last message; another topic's, the whole bag.
    """

    topic: str
    msgtype: str
    count: int
    rate_hz: float
    duration_s: float

    @property
    def is_imu(self) -> bool:
        """True for an IMU message type."""
        return self.msgtype in IMU_TYPES

    def describe(self) -> str:
        """One line for a listing: the topic, its message type, count and rate."""
        rate = f"{self.rate_hz:.4g} Hz" if np.isfinite(self.rate_hz) else "rate unknown"
        return f"{self.topic} ({self.msgtype}, {self.count} messages, {rate})"


def bag_location(path: str | Path) -> Path:
    """The path ``rosbags`` opens for ``path``: a ``.bag`` file, or a ROS 2 bag's folder.

    Raises
    ------
    ImucharError
        When ``path`` is neither a ``.bag`` file, a folder with ``metadata.yaml``,
        nor a ``.db3``/``.mcap`` file beside one.
    """
    path = Path(path)
    regular_file(path, "a ROS bag", folder_ok=True)
    if path.is_dir():
        if not (path / "metadata.yaml").exists():
            raise ImucharError(f"{path}: a folder but not a ROS 2 bag (no metadata.yaml in it); point the run at the "
                               "bag's folder or its .bag file")
        _regular_inside(path)
        return path
    if path.suffix == ".bag":
        return path
    if path.suffix in (".db3", ".mcap"):
        if (path.parent / "metadata.yaml").exists():
            _regular_inside(path.parent)
        if not (path.parent / "metadata.yaml").is_file():
            raise ImucharError(f"{path}: a ROS 2 {path.suffix} file needs its bag's metadata.yaml beside it; "
                               "keep the bag folder whole (or re-record with ros2 bag record) and point the run at the "
                               "folder")
        return path.parent
    raise ImucharError(f"{path}: not a ROS bag (a .bag file, or a ROS 2 bag folder, .db3 or .mcap); check the path or "
                       "the layout's format")


def _regular_inside(folder: Path) -> None:
    """Every file of a ROS 2 bag's folder (metadata.yaml, the storage files) regular: a FIFO inside is never opened."""
    for entry in sorted(folder.iterdir()):
        if entry.name == "metadata.yaml" or entry.suffix in (".db3", ".mcap", ".zstd", ".db3-shm", ".db3-wal"):
            regular_file(entry, f"a file of the ROS 2 bag {folder.name}")


@contextmanager
def _opened(path: Path):
    """The open ``AnyReader`` of the bag at ``path``, closed after; whatever ``rosbags`` raises on a damaged bag
    becomes one line naming the file (an ImucharError passes through).
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    location = bag_location(path)
    reader = None
    try:
        reader = AnyReader([location], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
        yield reader
    except ImucharError:
        raise
    except Exception as exc:  # rosbags raises many types on damaged input; the user needs one line
        raise ImucharError(f"{path}: cannot be read as a ROS bag ({type(exc).__name__}: {quoted(exc, 120)}); check "
                           "that the recording is complete") from None
    finally:
        if reader is not None and reader.stack is not None:
            reader.close()


def bag_topics(path: str | Path) -> list[TopicInfo]:
    """Every topic of the bag at ``path`` with its type, count and receive-time rate (see :class:`TopicInfo`)."""
    path = Path(path)
    topics = []
    with _opened(path) as reader:
        by_topic: dict[str, list] = {}
        for connection in reader.connections:
            by_topic.setdefault(connection.topic, []).append(connection)
        bag_span = (reader.end_time - reader.start_time) / 1e9 if reader.message_count > 1 else 0.0
        for topic, connections in by_topic.items():
            msgtype = connections[0].msgtype
            if msgtype in IMU_TYPES:  # its own first and last receive times (Imu messages are small to read)
                stamps = np.fromiter((t for _, t, _ in reader.messages(connections=connections)), dtype=np.int64)
                count, duration = int(stamps.size), (stamps[-1] - stamps[0]) / 1e9 if stamps.size > 1 else 0.0
            else:  # the index's count over the bag's span: no need to read (possibly large) messages
                count, duration = int(sum(c.msgcount for c in connections)), bag_span
            rate = (count - 1) / duration if duration > 0 and count > 1 else float("nan")
            topics.append(TopicInfo(topic, msgtype, count, float(rate), float(duration)))
    return topics


def choose_topic(path: Path, topics: Sequence[TopicInfo], topic: str | None, *, where: str) -> TopicInfo:
    """The layout's topic, or the bag's only Imu topic; else an error listing the choices."""
    if topic is not None:
        for info in topics:
            if info.topic == topic:
                return info
        listed = "; ".join(info.describe() for info in topics) or "no topics"
        hint = suggest(topic, [info.topic for info in topics], otherwise=f"its topics are {listed}")
        raise ImucharError(f"{path}: topic {topic!r} ({where}) is not in the bag; {hint}")
    imu = [info for info in topics if info.is_imu]
    if len(imu) == 1:
        return imu[0]
    if not imu:
        listed = "; ".join(info.describe() for info in topics) or "no topics"
        raise ImucharError(f"{path}: the bag has no sensor_msgs/Imu topic ({listed}); set topic = \"...\" in [layout] "
                           f"({where}) to the topic that carries the IMU and map its fields")
    listed = "; ".join(info.describe() for info in imu)
    raise ImucharError(f"{path}: the bag has {len(imu)} sensor_msgs/Imu topics: {listed}; set topic = "
                       f"\"{imu[0].topic}\" (or another of them) in [layout] ({where})")


def run_topic(path: Path, layout: Layout, devices: Sequence[str]) -> str | None:
    """The topic ``devices`` are read from: their own ``topic`` (one for all of them), else the layout's."""
    topics = {layout.device_topics.get(device, layout.topic) for device in devices}
    if len(topics) > 1:
        listed = ", ".join(f"{d} on {layout.device_topics.get(d, layout.topic)}" for d in devices)
        raise ImucharError(f"{path}: the devices of one record are on different topics ({listed}), each with its "
                           "own clock; read them one topic at a time (imuchar_helpers.io.recording.read_parts, as the "
                           "chapters do), or give each its own run (devices = [\"...\"] in the manifest)")
    return topics.pop() if topics else layout.topic


def read_rosbag(path: str | Path, layout: Layout, *, devices: Sequence[str] | None = None) -> RunData:
    """Read a ROS 1 or ROS 2 bag through ``layout`` into a :class:`RunData` in deg/s and m/s².

    Parameters
    ----------
    path : str or Path
        A ``.bag`` file, a ROS 2 bag folder, or its ``.db3``/``.mcap`` file. Never modified.
    layout : Layout
        A ``format = "rosbag"`` layout (see the module docstring).
    devices : sequence of str, optional
        Only these of the layout's devices.

    Raises
    ------
    ImucharError
        One line naming the file, the key (topic, column) and the fix.
    """
    path = Path(path)
    chosen = chosen_devices(path, layout, devices)
    wanted = wanted_columns(layout, chosen)
    where = f"layout {layout.path.name}"
    paths = {column: field_path(column, source=path, layout=layout) for _, _, _, column, _ in wanted}
    with _opened(path) as reader:
        connections = {}
        for connection in reader.connections:
            connections.setdefault(connection.topic, []).append(connection)
        topic = run_topic(path, layout, chosen)
        if topic is None:
            info = choose_topic(path, bag_topics(path), None, where=where)
        elif topic in connections:
            info = TopicInfo(topic, connections[topic][0].msgtype, 0, float("nan"), 0.0)
        else:
            info = choose_topic(path, bag_topics(path), topic, where=where)
        on_topic = connections[info.topic]
        _one_node(path, info.topic, on_topic)
        messages = _read_messages(reader, on_topic, paths, path=path, topic=info.topic, where=where)
    repairs = _check_messages(path, info.topic, on_topic, messages)
    time_s, time_source, step_name, clocks = _time_base(path, layout, info.topic, messages, repairs, where=where)
    columns = {(device, sensor, axis): np.asarray(messages.values[column]) * to_si
               for device, sensor, axis, column, to_si in wanted}
    names = {(device, sensor, axis): f"field {column!r} of {info.topic}" for device, sensor, axis, column, _ in wanted}
    return assemble(path, layout, time_s, columns, names=names, time_source=time_source, step_name=step_name,
                    clocks=clocks, repairs=repairs, what="message", unit_fixed=_STAMP_FIX if time_source == "header "
                                                                                                            "stamp" else
                    "the bag's receive times are nanoseconds: check the recording", stamps=time_source)


@dataclass
class _Messages:
    """What a topic's messages hold: receive times and header stamps (ns), each field's values, the frame_id counts."""

    receive: list[int] = field(default_factory=list)
    stamps: list[int] = field(default_factory=list)
    values: dict[str, list[float]] = field(default_factory=dict)
    frames: dict[str, int] = field(default_factory=dict)
    has_header: bool = True


def _read_messages(reader, on_topic, paths: dict, *, path: Path, topic: str, where: str) -> _Messages:
    """Every message of ``on_topic``: its receive time, header stamp and frame_id (until one has no header), and the
    value of each field path in ``paths``.
    """
    found = _Messages(values={column: [] for column in paths})
    for connection, timestamp, raw in reader.messages(connections=on_topic):
        message = reader.deserialize(raw, connection.msgtype)
        found.receive.append(timestamp)
        if found.has_header:
            header = getattr(message, "header", None)
            stamp = getattr(header, "stamp", None)
            if stamp is None:
                found.has_header = False
            else:
                found.stamps.append(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))
                frame = str(getattr(header, "frame_id", ""))
                found.frames[frame] = found.frames.get(frame, 0) + 1
        for column, tokens in paths.items():
            try:
                found.values[column].append(float(get_field(message, tokens)))
            except (AttributeError, IndexError, KeyError, TypeError, ValueError):
                fields = ", ".join(getattr(message, "__slots__", ())
                                   or [f for f in vars(message) if not f.startswith("_")])
                raise ImucharError(f"{path}: column {column!r} ({where}) is not a numeric field of {topic} "
                                   f"({connection.msgtype}, fields {fields}); write a field path such as "
                                   "\"angular_velocity.x\"") from None
    return found


def _check_messages(path: Path, topic: str, on_topic, messages: _Messages) -> list[str]:
    """At least two messages, from one sensor (one frame_id); returns the warning when the index counts other
    messages.
    """
    receive, frames = messages.receive, messages.frames
    if len(receive) < 2:
        raise ImucharError(f"{path}: topic {topic} holds {len(receive)} message(s); a run needs at least two samples")
    indexed = sum(int(getattr(c, "msgcount", 0) or 0) for c in on_topic)
    index_note = ([f"{path}: the bag's index counts {indexed} messages on {topic} but {len(receive)} were read (a "
                   "damaged "
                   "or re-indexed bag); the messages read are used: check the recording (rosbag reindex, ros2 bag "
                   "reindex)"]
                  if indexed and indexed != len(receive) else [])
    if len(frames) > 1:
        listed = ", ".join(f"{quoted(frame, 40)} ({count})" for frame, count in sorted(frames.items(),
                                                                                       key=lambda kv: -kv[1])[:4])
        raise ImucharError(f"{path}: topic {topic} carries {len(frames)} sensors (header.frame_id "
                           f"{listed}{' ...' if len(frames) > 4 else ''}); "
                           "several publishers on one topic cannot be one run: record each sensor on its own topic, or "
                           "split the bag by frame_id (rosbag filter / ros2 bag filter) and read each part as its own "
                           "run")
    return index_note


def _time_base(path: Path, layout: Layout, topic: str, messages: _Messages, repairs: list[str], *,
               where: str) -> tuple[np.ndarray, str, str, dict[str, np.ndarray]]:
    """(times in s, their clock, the rate's source, the other clock) from the layout's [time] source; a repair
    (no header stamps: the receive time) is added to ``repairs``.
    """
    receive = messages.receive
    receive_s = np.asarray(receive, dtype=np.int64) / 1e9
    clocks: dict[str, np.ndarray] = {}
    stamps_ns = np.asarray(messages.stamps, dtype=np.int64) if messages.has_header else None
    if layout.time_source == "receive":
        if stamps_ns is not None and np.all(stamps_ns != 0):
            clocks["header stamp"] = stamps_ns / 1e9
        return receive_s, "receive time", "mean receive-time step", clocks
    unstamped = int((stamps_ns == 0).sum()) if stamps_ns is not None else len(receive)
    if unstamped == len(receive):
        why = "its messages have no header" if stamps_ns is None else "every header stamp is zero"
        repairs.append(f"{path}: {topic} has no header stamps ({why}); using the bag's receive time "
                       "(set [time] source = \"receive\" in the layout to say so)")
        return receive_s, "receive time", "mean receive-time step", clocks
    if unstamped:
        first = int(np.argmax(stamps_ns == 0)) + 1
        raise ImucharError(f"{path}: {unstamped} of {len(receive)} messages on {topic} have no header stamp (zero; "
                           f"the first is message {first}); set [time] source = \"receive\" in {where} to use the "
                           "bag's receive time")
    clocks["receive time"] = receive_s
    back = int((np.diff(stamps_ns) < 0).sum())
    if back > MAX_INTERLEAVED * (len(receive) - 1):
        raise ImucharError(f"{path}: the header stamps on {topic} go back in {back} of {len(receive)} messages as "
                           "received: "
                           "two stamp sequences interleave (several publishers on one topic, or two clocks); record "
                           "each "
                           "publisher on its own topic, or set [time] source = \"receive\" if one node re-stamps them")
    _one_sequence(path, topic, np.sort(stamps_ns))
    return stamps_ns / 1e9, "header stamp", "mean header-stamp step", clocks


def _one_node(path: Path, topic: str, connections) -> None:
    """ROS 1 connections on ``topic`` from more than one node (``callerid``): refused, they are several publishers."""
    nodes = {}
    for connection in connections:
        caller = getattr(getattr(connection, "ext", None), "callerid", None)
        if caller and int(getattr(connection, "msgcount", 1) or 0):
            nodes[caller] = nodes.get(caller, 0) + int(getattr(connection, "msgcount", 0) or 0)
    if len(nodes) > 1:
        listed = ", ".join(f"{quoted(node, 40)} ({count} messages)" for node, count in sorted(nodes.items())[:4])
        raise ImucharError(f"{path}: topic {topic} has {len(nodes)} publishers ({listed}); several publishers on one "
                           "topic cannot be one run: record each on its own topic, or split the bag by publisher "
                           "(rosbag filter) and read each part as its own run")


def _one_sequence(path: Path, topic: str, stamps_ns: np.ndarray) -> None:
    """Two regular stamp sequences merged in order (steps alternating a, P − a while every second stamp is P apart):
    several publishers on one topic, refused. One stream's jitter leaves the two-step spread at least half the
    one-step's.
    """
    if stamps_ns.size < 50:
        return
    seconds = (stamps_ns - stamps_ns[0]) / 1e9
    one, two = np.diff(seconds), seconds[2:] - seconds[:-2]
    spread_one, spread_two = float(np.std(one) / np.mean(one)), float(np.std(two) / np.mean(two))
    short, long = np.percentile(one, [25, 75])
    # repeated stamps are not two sequences
    if spread_one > 0.2 and spread_two < spread_one / 4 and short > 0.05 * float(np.mean(one)):
        raise ImucharError(f"{path}: the header stamps on {topic} are two interleaved sequences (steps alternate "
                           f"between {1e3 * short:.3g} ms and {1e3 * long:.3g} ms while every second stamp is "
                           f"{1e3 * float(np.median(two)):.3g} ms on): several publishers on one topic cannot be one "
                           "run; record each on its own topic, or split the bag by publisher and read each part as its "
                           "own run")
