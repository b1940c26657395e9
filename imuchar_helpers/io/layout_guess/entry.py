"""The guess of any recording (:func:`guess`), by the format its name says, and its command line (:func:`main`)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout_guess.logs import guess_rosbag, guess_ulog
from imuchar_helpers.io.layout_guess.tables import guess_csv, guess_lvm, guess_parquet
from imuchar_helpers.io.layout_guess.text import LayoutGuess
from imuchar_helpers.io.validation import regular_file


def recording_format(path: str | Path) -> str:
    """The format a recording's name (or, for a folder, its ``metadata.yaml``) says it is."""
    path = Path(path)
    if path.is_dir() or path.suffix in (".bag", ".db3", ".mcap"):
        return "rosbag"
    suffix = path.suffix.lower()
    if suffix == ".ulg":
        return "ulog"
    if suffix == ".lvm":
        return "lvm"
    if suffix in (".parquet", ".pq"):
        return "parquet"
    return "csv"


def guess(path: str | Path, *, rows: int = 2000, rate_hz: float | None = None) -> LayoutGuess:
    """Guess the layout of the recording at ``path`` (any format; see the module docstring).

    Parameters
    ----------
    path : str or Path
        The recording: a CSV (optionally ``.gz``), ``.parquet``, ``.lvm``, ``.ulg``, ``.bag``, or a ROS 2 bag.
    rows : int
        How many rows of a table to look at.
    rate_hz : float, optional
        The sampling rate, Hz, for a table without a time column (written as ``sample_rate_hz``).

    Raises
    ------
    ImucharError
        When the file is missing or cannot be read as its format.
    """
    path = Path(path)
    if not path.exists():
        raise ImucharError(f"{path}: file not found; give the recording to guess a layout from")
    regular_file(path, "a recording", folder_ok=True)  # a FIFO or device is refused before anything opens it
    if rate_hz is not None and not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ImucharError(f"the rate {rate_hz!r} is not a positive number of Hz; give RATE=100 for 100 Hz")
    fmt = recording_format(path)
    if fmt == "rosbag":
        return guess_rosbag(path)
    if fmt == "ulog":
        return guess_ulog(path)
    if path.is_dir():
        raise ImucharError(f"{path}: a folder; give a recording file (or a ROS 2 bag folder with its metadata.yaml)")
    if fmt == "lvm":
        return guess_lvm(path, rate_hz)
    if fmt == "parquet":
        return guess_parquet(path, rows, rate_hz)
    return guess_csv(path, rows, rate_hz)


def guess_layout(path: str | Path, *, rows: int = 2000, rate_hz: float | None = None) -> str:
    """The guessed layout's TOML text for ``path`` (see :func:`guess`)."""
    return guess(path, rows=rows, rate_hz=rate_hz).toml


def main(argv: list[str] | None = None) -> int:
    """The command line: print the guessed layout, its notes on stderr; 2 on an error."""
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.io.layout_guess",
                                     description="Print a starting layout for a recording (CSV, Parquet, LVM, ULog, "
                                                 "ROS bag).")
    parser.add_argument("recording", type=Path)
    parser.add_argument("--rate", type=float, default=None, help="sampling rate, Hz, for a table without a time column")
    args = parser.parse_args(argv)
    try:
        result = guess(args.recording, rate_hz=args.rate)
    except ImucharError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(result.toml)
    for note in result.notes:
        print(f"guess: {note}", file=sys.stderr)
    if result.needs_rate:
        print("the file has no time column: set sample_rate_hz in the layout (or pass RATE=...)", file=sys.stderr)
    return 0
