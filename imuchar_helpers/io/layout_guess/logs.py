"""Guessing a bag's and a PX4 log's layout from their topics (the IMU topics, their fields in REP 145's units);
one device per IMU topic of a bag, per raw IMU topic instance of a log.
"""

from __future__ import annotations

import re
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import comment_text
from imuchar_helpers.io.layout_guess.text import LayoutGuess, name_line, quote, sensor_table
from imuchar_helpers.io.rosbag import bag_location, bag_topics
from imuchar_helpers.io.ulog import IMU_TOPICS, ulog_topics
from imuchar_helpers.units import AXES


def guess_rosbag(path: Path) -> LayoutGuess:
    """The layout of a ROS bag: its sensor_msgs/Imu topics (one device each when there are several)."""
    location = bag_location(path)
    topics = bag_topics(path)
    imu = sorted((t for t in topics if t.is_imu), key=lambda t: -t.count)
    out = (
        [
            f"# Layout guessed by imuchar from the bag {comment_text(path.name)}. Lines marked GUESS rest on the "
            "evidence beside them.",
            "# Its topics:",
        ]
        + [f"#   {comment_text(t.describe())}" for t in topics]
        + ["", "[layout]", name_line(location), 'format = "rosbag"']
    )
    notes = [f"topics: {'; '.join(t.describe() for t in topics) or 'none'}"]
    if not imu:
        out += [
            'topic = "..."  # the bag has no sensor_msgs/Imu topic: name the topic that carries the IMU and map '
            "its fields"
        ]
        notes.append("no sensor_msgs/Imu topic: the topic and the field paths must be filled in")
        out += sensor_table("imu", "gyro", ['"x"', '"y"', '"z"'], list(AXES), "rad/s", "nothing: CHECK")
        return LayoutGuess(path=path, format="rosbag", toml="\n".join(out) + "\n", notes=tuple(notes))
    rep = "sensor_msgs/Imu carries rad/s and m/s^2 (REP 145)"
    names = _topic_devices([t.topic for t in imu])
    if len(imu) == 1:
        chosen, device = imu[0], names[0]
        why = "the only sensor_msgs/Imu topic"
        out.append(f"topic = {quote(chosen.topic)}  # GUESS: {comment_text(why)}")
        notes.append(f"topic {chosen.topic}: {why} (GUESS)")
    out += [
        "",
        "[time]",
        'source = "header"  # the header stamp; "receive" takes the time the bag recorded each message',
    ]
    for info, device in zip(imu, names):
        if len(imu) > 1:  # one device per IMU topic, each on its own clock (make quick builds them in one run)
            out += [
                "",
                f"[devices.{device}]",
                f"topic = {quote(info.topic)}  # GUESS: one of {len(imu)} sensor_msgs/Imu topics",
            ]
            notes.append(f"{device}: topic {info.topic}, one of {len(imu)} sensor_msgs/Imu topics (GUESS)")
        out += sensor_table(device, "gyro", [quote(f"angular_velocity.{a}") for a in AXES], list(AXES), "rad/s", rep)
        out += sensor_table(
            device, "accel", [quote(f"linear_acceleration.{a}") for a in AXES], list(AXES), "m/s^2", rep
        )
        notes.append(
            f"{device}: angular_velocity and linear_acceleration of {info.topic}, in rad/s and m/s^2 by REP 145"
        )
    return LayoutGuess(
        path=path,
        format="rosbag",
        toml="\n".join(out) + "\n",
        notes=tuple(notes),
        device_topics=tuple((d, t.topic) for d, t in zip(names, imu)) if len(imu) > 1 else (),
    )


def _topic_devices(topics: list[str]) -> list[str]:
    """A device name per topic: its first name part ("/imu/data" -> "imu"), the whole topic where two would share
    one.
    """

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


#: PX4's raw IMU topics, one instance per sensor (``multi_id``), fields x, y, z: (topic, sensor, unit).
RAW_IMU_TOPICS = (("sensor_gyro", "gyro", "rad/s"), ("sensor_accel", "accel", "m/s^2"))


def guess_ulog(path: Path) -> LayoutGuess:
    """The layout of a PX4 ULog: sensor_combined, unless the log holds several IMUs' raw topics (several instances of
    sensor_gyro or sensor_accel) or no sensor_combined: then one device per raw topic instance, each on its own clock.
    """
    topics = ulog_topics(path)
    imu = [t for t in topics if t.name in IMU_TOPICS]
    out = (
        [
            f"# Layout guessed by imuchar from the PX4 log {comment_text(path.name)}. Lines marked GUESS rest on the "
            "evidence beside them.",
            "# Its IMU topics:",
        ]
        + [f"#   {comment_text(t.describe())}" for t in imu]
        + ["", "[layout]", name_line(path), 'format = "ulog"']
    )
    notes = [f"IMU topics: {'; '.join(t.describe() for t in imu) or 'none'}"]
    combined = sorted((t for t in imu if t.name == "sensor_combined"), key=lambda t: t.instance)
    names = [name for name, *_ in RAW_IMU_TOPICS]
    raw = [t for t in imu if t.name in names and set(AXES) <= set(t.fields)]
    several = any(sum(t.name == name for t in raw) > 1 for name in names)
    if raw and (several or not combined):
        devices = _raw_devices(raw, out, notes, combined=bool(combined))
        return LayoutGuess(path=path, format="ulog", toml="\n".join(out) + "\n", notes=tuple(notes),
                           device_topics=devices)
    if combined:
        chosen = combined[0]
        out.append('topic = "sensor_combined"  # the gyro and accelerometer on one clock')
        if len(combined) > 1:
            out.append(f"instance = {chosen.instance}  # GUESS: the first of {len(combined)} instances; CHECK")
        gyro = [quote(f"gyro_rad[{i}]") for i in range(3)]
        accel = [quote(f"accelerometer_m_s2[{i}]") for i in range(3)]
        out += sensor_table("px4", "gyro", gyro, list(AXES), "rad/s", "the field name gyro_rad")
        out += sensor_table("px4", "accel", accel, list(AXES), "m/s^2", "the field name accelerometer_m_s2")
        notes.append(
            "sensor_combined: gyro_rad[0..2] in rad/s and accelerometer_m_s2[0..2] in m/s^2, by their field names"
        )
        return LayoutGuess(path=path, format="ulog", toml="\n".join(out) + "\n", notes=tuple(notes))
    raise ImucharError(
        f"{path}: the log has no sensor_combined, sensor_gyro or sensor_accel topic with fields x, y, z (its topics "
        f"are {', '.join(sorted({t.name for t in topics}))}); write the layout by hand (format = "
        '"ulog", topic, columns)'
    )


def _raw_devices(raw: list, out: list[str], notes: list[str], *, combined: bool) -> tuple[tuple[str, str], ...]:
    """One device per raw topic instance (``gyro0``, ``gyro1``, ..., ``accel0``, ...), appended to ``out`` and
    ``notes``; returns (device, "topic instance N") of each.

    A gyro and an accelerometer of one IMU are separate topics with separate timestamps, and a device is read on one
    clock: so each is a device of its own (gyro-only, accelerometer-only), never resampled onto the other's stamps.
    """
    kinds = {name: (sensor, unit) for name, sensor, unit in RAW_IMU_TOPICS}
    counts = {name: sum(t.name == name for t in raw) for name in kinds}
    found = ", ".join(f"{counts[name]} instance(s) of {name}" for name in kinds if counts[name])
    left_out = ("; sensor_combined left out (the samples of the one IMU PX4 selects again, averaged over its "
                "integration interval)" if combined else "")
    notes.append(f"raw IMU topics: {found}, one per IMU: one device per topic instance, each on its own clock"
                 f"{left_out} (GUESS)")
    out.append(f"# GUESS: one device per raw IMU topic instance ({found}), each on its own clock{left_out}")
    devices = []
    ordered = sorted(raw, key=lambda t: (list(kinds).index(t.name), t.instance))
    for info in ordered:
        sensor, unit = kinds[info.name]
        device = f"{sensor}{info.instance}"
        out += ["", f"[devices.{device}]",
                f"topic = {quote(info.name)}  # GUESS: {comment_text(info.describe())}",
                f"instance = {info.instance}"]
        out += sensor_table(device, sensor, ['"x"', '"y"', '"z"'], list(AXES), unit,
                            f"PX4's {info.name}, which is in {unit}")
        notes.append(f"{device}: x, y, z of {info.describe()}, in {unit} (PX4's convention)")
        devices.append((device, f"{info.name} instance {info.instance}"))
    return tuple(devices)
