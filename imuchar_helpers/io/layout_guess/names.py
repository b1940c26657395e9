"""What a column's name says: sensor, axis, unit and device (``gyro_x``, ``GyroX [rad/s]``, ``imu.accel_mps2[2]``),
or that it is time.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from imuchar_helpers.units import AXES

_GYRO_WORDS = ("gyro", "gyr", "gyroscope", "omega", "angvel", "angular", "ang", "rate", "rot", "w", "g")
_ACCEL_WORDS = ("acc", "accel", "accelerometer", "acceleration", "linacc", "linear", "a", "f")
#: Unit spellings in names (as token sequences after normalisation), per sensor.
_UNIT_TOKENS = {
    "gyro": {
        ("dps",): "deg/s",
        ("degs",): "deg/s",
        ("deg", "s"): "deg/s",
        ("degps",): "deg/s",
        ("deg", "sec"): "deg/s",
        ("deg",): "deg/s",
        ("rads",): "rad/s",
        ("rad", "s"): "rad/s",
        ("radps",): "rad/s",
        ("rad", "sec"): "rad/s",
        ("rad",): "rad/s",
        ("dph",): "deg/h",
        ("deg", "h"): "deg/h",
        ("degph",): "deg/h",
        ("deg", "hr"): "deg/h",
    },
    "accel": {
        ("mps2",): "m/s^2",
        ("m", "s2"): "m/s^2",
        ("ms2",): "m/s^2",
        ("m", "s", "2"): "m/s^2",
        ("mss",): "m/s^2",
        ("m", "s", "s"): "m/s^2",
        ("g",): "g",
        ("mg",): "mg",
    },
    "time": {
        ("s",): "s",
        ("sec",): "s",
        ("secs",): "s",
        ("seconds",): "s",
        ("ms",): "ms",
        ("msec",): "ms",
        ("us",): "us",
        ("usec",): "us",
        ("micros",): "us",
        ("ns",): "ns",
        ("nsec",): "ns",
    },
}
_TIME_WORDS = ("t", "time", "timestamp", "stamp", "seconds", "secs", "sec", "epoch", "elapsed")
#: Array indices as axes: ``gyro_rad[0]`` is x.
_INDEX_AXES = {"0": "x", "1": "y", "2": "z"}
#: Leading name parts that do not name a device (``field.angular_velocity.x`` from rostopic echo).
_NOISE_PREFIXES = ("field", "msg", "data", "raw", "meas", "measured", "sensor", "value", "values")


def _tokens(name: str) -> list[str]:
    """``"GyroX [rad/s]"`` → ``["gyro", "x", "rad", "s"]``; ``"gyro_rad[0]"`` → ``["gyro", "rad", "0"]``."""
    spaced = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name.strip())
    return [t for t in re.split(r"[^a-z0-9]+", spaced.lower()) if t]


def _strip_unit(tokens: list[str], sensor: str) -> tuple[list[str], str | None]:
    """Remove a trailing unit spelling of ``sensor`` from ``tokens``."""
    for spelling, unit in sorted(_UNIT_TOKENS[sensor].items(), key=lambda item: -len(item[0])):
        k = len(spelling)
        if len(tokens) > k and tuple(tokens[-k:]) == spelling:
            return tokens[:-k], unit
    return tokens, None


@dataclass(frozen=True)
class ColumnName:
    """What a column's name says (:func:`parse_name`)."""

    sensor: str
    axis: str | None
    unit: str | None
    device: str


def parse_name(name: str) -> ColumnName | None:
    """What a column name says: sensor, axis, unit (from a suffix) and device (from a prefix); None if nothing."""
    index = re.search(r"\[([0-2])\]\s*$", name)  # gyro_rad[0]: the index is the axis
    raw = _tokens(name[: index.start()] if index else name)
    if not raw:
        return None
    for sensor, words in (("accel", _ACCEL_WORDS), ("gyro", _GYRO_WORDS)):
        axis = _INDEX_AXES[index.group(1)] if index else None
        tokens = raw
        if axis is None and len(tokens) > 1 and tokens[-1] in AXES:
            axis, tokens = tokens[-1], tokens[:-1]
        tokens, unit = _strip_unit(tokens, sensor)
        if axis is None and tokens:
            if len(tokens) > 1 and tokens[-1] in AXES:
                axis, tokens = tokens[-1], tokens[:-1]
            elif len(tokens[-1]) > 1 and tokens[-1][-1] in AXES:
                axis, tokens = tokens[-1][-1], tokens[:-1] + [tokens[-1][:-1]]
        for i, token in enumerate(tokens):
            single = token in ("w", "g", "a", "f")
            word = next((w for w in words if token == w or (len(w) > 2 and token.startswith(w))), None)
            if word is None or (single and (i != len(tokens) - 1 or axis is None)):
                continue
            if word in ("angular", "ang") and "velocity" not in tokens and "vel" not in tokens and "rate" not in tokens:
                continue
            if word == "linear" and not any(t.startswith("acc") for t in tokens):
                continue
            if word == "rate" and any(t in ("sample", "sampling", "data", "baud", "frame") for t in tokens):
                continue
            prefix = [t for t in tokens[:i] if t not in _NOISE_PREFIXES]
            if axis is None:  # a one-axis sensor: what follows the sensor word names it (accelerometer_base)
                prefix += [
                    t
                    for t in tokens[i + 1 :]
                    if t not in _NOISE_PREFIXES and t not in ("velocity", "vel", "acceleration")
                ]
            device = re.sub(r"[^a-z0-9_]", "_", "_".join(prefix)) or "imu"
            return ColumnName(sensor, axis, unit, device)
    return None


def is_time_name(name: str) -> str | None:
    """The unit a time column's name gives ("" when it names time without a unit), or None when it is not one."""
    tokens = _tokens(name)
    if not tokens:
        return None
    if tuple(tokens) in _UNIT_TOKENS["time"]:  # a column named just "ms" or "s"
        return _UNIT_TOKENS["time"][tuple(tokens)]
    tokens, unit = _strip_unit(tokens, "time")
    if (
        tokens
        and all(
            t in _TIME_WORDS
            or t in ("sys", "system", "log", "recv", "receive", "header", "utc", "unix", "sample", "field")
            for t in tokens
        )
        and any(t in _TIME_WORDS for t in tokens)
    ):
        return unit or ""
    return None
