"""Guessing a bag's and a PX4 log's layout from their topics (the IMU topics, their fields in REP 145's units)."""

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


def guess_ulog(path: Path) -> LayoutGuess:
    """The layout of a PX4 ULog: sensor_combined, else sensor_gyro."""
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
    gyros = sorted((t for t in imu if t.name == "sensor_gyro"), key=lambda t: t.instance)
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
    elif gyros:
        chosen = gyros[0]
        out.append(
            'topic = "sensor_gyro"  # no sensor_combined; sensor_accel has its own clock: read it through a '
            "layout of its own"
        )
        if len(gyros) > 1:
            out.append(f"instance = {chosen.instance}  # GUESS: the first of {len(gyros)} instances; CHECK")
        out += sensor_table(
            "px4", "gyro", ['"x"', '"y"', '"z"'], list(AXES), "rad/s", "PX4's sensor_gyro, which is in rad/s"
        )
        notes.append("sensor_gyro: x, y, z in rad/s (PX4's convention)")
    else:
        raise ImucharError(
            f"{path}: the log has no sensor_combined or sensor_gyro topic (its topics are "
            f"{', '.join(sorted({t.name for t in topics}))}); write the layout by hand (format = "
            '"ulog", topic, columns)'
        )
    return LayoutGuess(path=path, format="ulog", toml="\n".join(out) + "\n", notes=tuple(notes))
