"""``make quick FILE=path/to/recording``: guess the layout, write a one-run manifest, build the static chapters.

It prints the guessed layout and every guess with its evidence, reads the
recording through that layout to learn its length, and writes under the quick
folder (default ``reports/quick``):

* ``<run>.layout.toml``, the layout, to copy and edit for the next run;
* ``runs.toml``, a one-run manifest whose ``chapters`` are the static chapters the
  record's length allows (:data:`imuchar_helpers.chapters.context.MIN_DURATION_S`).

``make quick`` then builds it with ``make report RUNS=<quick>/runs.toml OUT=<quick>``.
A table without a time column stops here, asking for its rate (``RATE=...``),
which is never assumed.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from pathlib import Path

from imuchar_helpers.chapters.context import MIN_DURATION_S
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.layout_guess import LayoutGuess, guess
from imuchar_helpers.io.manifest import CHAPTERS_BY_KIND
from imuchar_helpers.io.out_folder import check_out, mark_out
from imuchar_helpers.io.outputs import atomic_write_text
from imuchar_helpers.io.recording import read_recording


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's)."""
    return json.dumps(str(text))


def run_id_for(path: Path) -> str:
    """A plain folder name for the recording: its name without suffixes, unsafe characters replaced."""
    name = path.name
    for suffix in (".gz", ".csv", ".txt", ".tsv", ".dat", ".parquet", ".pq", ".lvm", ".ulg", ".bag", ".mcap", ".db3"):
        if name.lower().endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name).lstrip(".") or "recording"


def recording_path(path: Path) -> Path:
    """What the manifest should name: a ROS 2 bag folder with one storage file is named by that file (so a rebuild sees it change)."""
    if path.is_dir():
        storage = sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
        if len(storage) == 1:
            return storage[0]
    return path


def chapters_for(duration_s: float, *, has_gyro: bool) -> list[str]:
    """The static chapters a record of ``duration_s`` can carry (the gyro-model chapter needs a gyro)."""
    chosen = []
    for chapter in CHAPTERS_BY_KIND["static"]:
        need, _ = MIN_DURATION_S.get(chapter, (0.0, ""))
        if duration_s >= need and (has_gyro or chapter != "05_gyro_model"):
            chosen.append(chapter)
    return chosen


def prepare(path: str | Path, out: str | Path, *, rate_hz: float | None = None, echo=print) -> Path:
    """Guess, check and write the quick run for ``path``; returns the manifest written.

    Raises
    ------
    ImucharError
        When the recording cannot be guessed or read through the guess, has no time
        column and no rate was given, or is too short for any chapter.
    """
    path, out = Path(path), Path(out)
    result: LayoutGuess = guess(path, rate_hz=rate_hz)
    run_id = run_id_for(path if not path.is_dir() else Path(path.name))
    echo(f"# ---- the layout guessed for {path} ----")
    echo(result.toml.rstrip("\n"))
    echo("# ---- each guess and its evidence ----")
    for note in result.notes:
        echo(f"guess: {note}")
    if result.needs_rate:
        raise ImucharError(f"{path}: the file has no time column, and its rate cannot be read from the numbers; "
                           f"give the rate it was recorded at: make quick FILE=... RATE=<Hz>")
    mark_out(check_out(out))
    layout_path = out / f"{run_id}.layout.toml"
    atomic_write_text(layout_path, result.toml)
    layout = load_layout(layout_path)
    source = recording_path(path).resolve()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        data = read_recording(source, layout)
    for warning in caught:
        if issubclass(warning.category, ImucharWarning):
            echo(f"check: {warning.message}")
    duration = float(data.time_s[-1] - data.time_s[0])
    has_gyro = any("gyro" in data.sensors(device) for device in data.devices)
    chapters = chapters_for(duration, has_gyro=has_gyro)
    if not chapters:
        need = MIN_DURATION_S["01_static_bias"][0]
        raise ImucharError(f"{path}: the record lasts {duration:.3g} s; the static chapters need at least {need:g} s; record a longer run")
    skipped = [c for c in CHAPTERS_BY_KIND["static"] if c not in chapters]
    echo(f"# ---- {len(data):,} samples over {duration:.1f} s at {data.sample_rate_hz:.4g} Hz ({data.rate_source}); "
         f"chapters {', '.join(chapters)}" + (f"; not {', '.join(skipped)} (" + "; ".join(
             f"{c} needs {MIN_DURATION_S[c][0]:g} s" if duration < MIN_DURATION_S[c][0] else f"{c} needs a gyro" for c in skipped) + ")"
             if skipped else ""))
    manifest = out / "runs.toml"
    atomic_write_text(manifest, "\n".join([
        "# Written by make quick: one run, the static chapters its length allows. Edit and rebuild with",
        f"#   make report RUNS={manifest} OUT={out}",
        "[[runs]]",
        f"id = {_toml_string(run_id)}",
        f"title = {_toml_string(f'{path.name} (make quick)')}",
        f"csv = {_toml_string(source.as_posix())}",
        f"layout = {_toml_string(layout_path.name)}",
        'kind = "static"',
        f"chapters = [{', '.join(_toml_string(c) for c in chapters)}]",
        "",
    ]))
    echo(f"# ---- wrote {layout_path} (save and edit it for the next run) and {manifest} ----")
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.chapters.quick",
                                     description="Guess a recording's layout and write a one-run manifest of its static chapters.")
    parser.add_argument("recording", type=Path)
    parser.add_argument("--out", type=Path, default=Path("reports/quick"))
    parser.add_argument("--rate", default="", help="sampling rate, Hz, for a table without a time column")
    args = parser.parse_args(argv)
    try:
        rate = None
        if args.rate.strip():
            try:
                rate = float(args.rate)
            except ValueError:
                raise ImucharError(f"RATE={args.rate!r} is not a number of Hz; give e.g. RATE=100") from None
        prepare(args.recording, args.out, rate_hz=rate)
    except ImucharError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
