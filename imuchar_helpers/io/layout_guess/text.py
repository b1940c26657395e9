"""A guessed layout (:class:`LayoutGuess`) and the TOML lines it is written in, every name quoted."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from imuchar_helpers.io.config import comment_text, toml_string
from imuchar_helpers.units import AXES


@dataclass(frozen=True)
class LayoutGuess:
    """A guessed layout: its TOML text (with a comment on every guess) and the guesses with their evidence.

    Attributes
    ----------
    path : Path
        The recording as named (the run's ``csv`` key should name this).
    format : str
        The layout's format.
    toml : str
        The layout, ready to save and edit.
    notes : tuple of str
        Every guess and its evidence, one line each.
    needs_rate : bool
        The recording has no time column and no rate was given: ``sample_rate_hz`` must be filled in.
    device_topics : tuple of (str, str)
        A bag with several IMU topics: (device, topic) of each, one device per topic, all in one run; a log's
        raw IMU topics: (device, "sensor_gyro instance 1") of each.
    """

    path: Path
    format: str
    toml: str
    notes: tuple[str, ...] = field(default=())
    needs_rate: bool = False
    device_topics: tuple[tuple[str, str], ...] = field(default=())


def quote(text: str) -> str:
    """``text`` as a TOML string."""
    return toml_string(text)


def column_ref(name: str, index: int, named: bool) -> str:
    """A column as the layout names it: its quoted name, or its 1-based index in a table without names."""
    return quote(name) if named else str(index + 1)


def sensor_table(device: str, sensor: str, refs: list[str], axes: list[str], unit: str, basis: str,
                 axis_note: str = "") -> list[str]:
    """The lines of a ``[devices.<device>.<sensor>]`` table, each guess with its evidence."""
    lines = ["", f"[devices.{device}.{sensor}]", f"columns = [{', '.join(refs)}]"]
    if tuple(axes) != AXES[: len(axes)] or axis_note:
        lines.append(
            f"axes = [{', '.join(quote(a) for a in axes)}]"
            + (f"  # GUESS: {comment_text(axis_note)}" if axis_note else "")
        )
    lines.append(f"unit = {quote(unit)}  # GUESS: from {comment_text(basis)}")
    return lines


def name_line(path: Path) -> str:
    """The ``name`` line of ``[layout]``: the recording's name without its suffixes."""
    stem = path.name
    for suffix in (".gz", ".csv", ".txt", ".tsv", ".dat", ".parquet", ".pq", ".lvm", ".ulg", ".bag", ".mcap", ".db3"):
        if stem.lower().endswith(suffix) and len(stem) > len(suffix):
            stem = stem[: -len(suffix)]
    return f"name = {quote(re.sub(r'[^A-Za-z0-9_]', '_', stem) or 'recording')}"
