"""``make quick FILE=path/to/recording``: guess the layout, write a manifest, build the static chapters.

It prints the guessed layout and every guess with its evidence, reads the
recording through that layout to learn its length and where it lies still, and
writes under the quick folder (default ``reports/quick``):

* ``<run>.layout.toml``, the layout, to copy and edit for the next run;
* ``runs.toml``, the manifest: this recording's run beside the earlier quick runs whose files
  remain, so the front page keeps them. A bag with several IMU topics is one run with one device
  per topic, side by side, each read on its own clock (:class:`~imuchar_helpers.io.records.RunParts`); so is a PX4 log
  with several IMUs' raw topics, one device per topic instance (``gyro0``, ``gyro1``, ``accel0``, ...).
  Its ``chapters`` are the static chapters the still part's length allows (on every clock:
  :data:`imuchar_helpers.chapters.context.MIN_DURATION_S`); a robot's log (a bag or a ULog) gets
  ``still = "auto"``: the chapters use its still spans, each clock's own.

``make quick`` then builds it with the report build on ``RUNS=<quick>/runs.toml OUT=<quick>``
(without the SYNTHETIC replica, which a user's file does not need). A table without a time
column stops here, asking for its rate (``RATE=...``), which is never assumed.

Every name written is quoted (:func:`imuchar_helpers.io.config.toml_string`): a file name holding a
newline or a quote stays one value and cannot add a key; a run id is made from any file name
(:func:`run_id_for`).
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
import unicodedata
import warnings
from pathlib import Path

from imuchar_helpers.analysis.stillness import StillThresholds, spans_text
from imuchar_helpers.chapters.context import GYRO_CHAPTERS, MIN_DURATION_S, carries_gyro
from imuchar_helpers.chapters.still import ONE_SPAN_CHAPTERS, select_still
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.config import comment_text, toml_string
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.layout_guess import LayoutGuess, guess
from imuchar_helpers.io.manifest import CHAPTERS_BY_KIND, LOTS_FOLDER, RESERVED_IDS, check_run_id
from imuchar_helpers.io.out_folder import check_out, mark_out
from imuchar_helpers.io.outputs import atomic_write_text
from imuchar_helpers.io.recording import read_parts

#: A run id made from a file name is at most this long (room for a "-<device>" suffix within the 100 allowed).
RUN_ID_LENGTH = 60
#: Formats that are a robot's log, which make quick cuts to its still part (``still = "auto"``).
LOG_FORMATS = ("rosbag", "ulog")


def _toml_string(text: str) -> str:
    return toml_string(text)


def run_id_for(path: Path) -> str:
    """A plain folder name for the recording, valid for any file name.

    Its name without suffixes, accents folded to ASCII (``Ü`` → ``U``), other characters replaced by ``_``,
    leading punctuation dropped (``_imu.csv`` → ``imu``), at most ``RUN_ID_LENGTH`` characters, and a name the
    report folder uses itself (``index``) suffixed ``-run``.
    """
    name = path.name
    for suffix in (".gz", ".csv", ".txt", ".tsv", ".dat", ".parquet", ".pq", ".lvm", ".ulg", ".bag", ".mcap", ".db3"):
        if name.lower().endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
    name = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode("ascii")
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    name = re.sub(r"^[^A-Za-z0-9]+", "", name)[:RUN_ID_LENGTH].rstrip("._-") or "recording"
    if name.lower() in RESERVED_IDS or name.lower() == LOTS_FOLDER:
        name = f"{name}-run"
    return check_run_id(name, source="make quick")


def recording_path(path: Path) -> Path:
    """What the manifest should name: a ROS 2 bag folder with one storage file is named by that file
    (so a rebuild sees it change).
    """
    if path.is_dir():
        storage = sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
        if len(storage) == 1:
            return storage[0]
    return path


def chapters_for(duration_s: float, *, has_gyro: bool, longest_s: float | None = None) -> list[str]:
    """The static chapters a record can carry: chapter 1 on ``duration_s`` of still record, chapters 2 and 5 on its
    longest still span ``longest_s`` (default the same); the gyro-model chapter needs a gyro.
    """
    longest_s = duration_s if longest_s is None else longest_s
    chosen = []
    for chapter in CHAPTERS_BY_KIND["static"]:
        need, _ = MIN_DURATION_S.get(chapter, (0.0, ""))
        length = longest_s if chapter in ONE_SPAN_CHAPTERS else duration_s
        if length >= need and (has_gyro or chapter not in GYRO_CHAPTERS):
            chosen.append(chapter)
    return chosen


def allowed_by_every_clock(plans: list[list[str]], gyros: list[bool]) -> list[str]:
    """The chapters of a run of several clocks, from each clock's ``plans`` (:func:`chapters_for`): those every clock
    allows, and the gyro-model chapter where every clock that carries a gyro (``gyros``) allows it (it analyses
    those clocks alone).
    """
    order = [c for c in CHAPTERS_BY_KIND["static"] if any(c in plan for plan in plans)]
    chosen = []
    for chapter in order:
        judges = [plan for plan, gyro in zip(plans, gyros) if gyro] if chapter in GYRO_CHAPTERS else plans
        if judges and all(chapter in plan for plan in judges):
            chosen.append(chapter)
    return chosen


def _value(value) -> str | None:
    """A manifest value as TOML (the kinds a quick manifest holds), or None for another kind."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list):
        items = [_value(v) for v in value]
        return None if any(i is None for i in items) else f"[{', '.join(items)}]"
    return None


def _entry_lines(entry: dict) -> list[str]:
    lines = ["[[runs]]"]
    for key, value in entry.items():
        text = _value(value)
        if text is not None and re.fullmatch(r"[A-Za-z0-9_]+", key):
            lines.append(f"{key} = {text}")
    return lines + [""]


def earlier_runs(manifest: Path, *, replacing: set[str], echo=print, recording: tuple[str, str] | None = None
                 ) -> list[dict]:
    """The runs of an earlier quick manifest to keep: those not being replaced whose recording and layout remain.

    ``recording`` (its ``csv`` and ``layout``) replaces every earlier run of the same recording through the same
    layout too, whatever its id (an earlier make quick wrote one run per device of a bag with several IMU topics).
    """
    if not manifest.is_file():
        return []
    try:
        entries = tomllib.loads(manifest.read_text(encoding="utf-8")).get("runs", [])
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as exc:
        echo(f"note: {comment_text(str(manifest))} could not be read ({type(exc).__name__}); it is written afresh")
        return []
    kept = []
    for entry in entries if isinstance(entries, list) else []:
        if not isinstance(entry, dict) or entry.get("id") in replacing:
            continue
        if recording is not None and (entry.get("csv"), entry.get("layout")) == recording:
            continue
        csv, layout = entry.get("csv"), entry.get("layout")
        if (isinstance(csv, str) and isinstance(layout, str) and Path(csv).exists()
                and (manifest.parent / layout).is_file()):
            kept.append(entry)
    return kept


def _read(source: Path, layout, devices, echo):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        data = read_parts(source, layout, devices=devices)
    for warning in caught:
        if issubclass(warning.category, ImucharWarning):
            echo(f"check: {warning.message}")
    return data


def _plan(path: Path, data, layout, *, still: str, echo) -> list[str]:
    """The chapters of one run, from its still part's length; echoes the still spans found."""
    duration = float(data.time_s[-1] - data.time_s[0])
    used, longest = duration, duration
    if still == "auto" and len(data) >= 2:
        selection = select_still(data, still="auto", thresholds=StillThresholds.from_overrides(layout.stillness or {}),
                                 source=str(path))
        used, (a, b) = selection.used_s, selection.longest_s
        longest = b - a if selection.stillness.spans_s else 0.0  # no still span: chapter 1 alone, warned
        moving = selection.stillness
        echo(f"# ---- still: {spans_text(moving.spans_s)} ({used:.1f} of {duration:.1f} s; moving "
             f"{moving.moving_s:.1f} s, largest rate {moving.largest_rate_deg_s:.3g} deg/s); the run uses still = "
             "\"auto\"")
    chapters = chapters_for(used, has_gyro=carries_gyro(data), longest_s=longest)
    if not chapters:
        need = MIN_DURATION_S["01_static_bias"][0]
        raise ImucharError(f"{path}: the record lasts {duration:.3g} s; the static chapters need at least {need:g} s; "
                           "record a longer run")
    skipped = [c for c in CHAPTERS_BY_KIND["static"] if c not in chapters]

    def why(chapter: str) -> str:
        length = longest if chapter in ONE_SPAN_CHAPTERS else used
        need = MIN_DURATION_S[chapter][0]
        return (f"{chapter} needs {need:g} s{' of still record' if still == 'auto' else ''}" if length < need
                else f"{chapter} needs a gyro")

    echo(f"# ---- {len(data):,} samples over {duration:.1f} s at {data.sample_rate_hz:.4g} Hz ({data.rate_source}); "
         f"chapters {', '.join(chapters)}" + (f"; not {', '.join(skipped)} (" + "; ".join(why(c) for c in skipped) + ")"
                                                if skipped else ""))
    return chapters


def prepare(path: str | Path, out: str | Path, *, rate_hz: float | None = None, echo=print) -> Path:
    """Guess, check and write the quick run(s) for ``path``; returns the manifest written.

    Raises
    ------
    ImucharError
        When the recording cannot be guessed or read through the guess, has no time
        column and no rate was given, or is too short for any chapter.
    """
    path, out = Path(path), Path(out)
    result: LayoutGuess = guess(path, rate_hz=rate_hz)
    run_id = run_id_for(path if not path.is_dir() else Path(path.name))
    echo(f"# ---- the layout guessed for {comment_text(str(path))} ----")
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
    still = "auto" if layout.format in LOG_FORMATS else "all"
    data = _read(source, layout, None, echo)
    plans = []
    for part in data.parts:  # each clock on its own (a bag's IMU topics): its own still spans and length
        if len(data.parts) > 1:
            topics = ", ".join(comment_text(layout.clock_name(d)) for d in part.devices)
            echo(f"# ---- device {', '.join(part.devices)} (topic {topics}, its own clock) ----")
        plans.append(_plan(path, part, layout, still=still, echo=echo))
    chapters = allowed_by_every_clock(plans, [carries_gyro(part) for part in data.parts])
    if len(plans) > 1:
        echo(f"# ---- one run, devices {', '.join(data.devices)} side by side; chapters {', '.join(chapters)} "
             "(those every device's record allows; the gyro model, those of every gyro's)")
    entry = {"id": run_id, "title": f"{path.name} (make quick)", "csv": source.as_posix(),
             "layout": layout_path.name, "kind": "static"}
    if still != "all":
        entry["still"] = still
    entry["chapters"] = chapters
    entries = [entry]
    manifest = out / "runs.toml"
    kept = earlier_runs(manifest, replacing={e["id"] for e in entries}, echo=echo,
                        recording=(source.as_posix(), layout_path.name))
    lines = ["# Written by make quick: each recording's run(s), the static chapters their still part allows. Edit and "
             "rebuild with",
             f"#   make report RUNS={comment_text(str(manifest))} OUT={comment_text(str(out))}", ""]
    for entry in kept + entries:
        lines += _entry_lines(entry)
    atomic_write_text(manifest, "\n".join(lines))
    if kept:
        echo(f"# ---- kept {len(kept)} earlier quick run(s) in {comment_text(str(manifest))}: "
             f"{', '.join(e['id'] for e in kept)}")
    echo(f"# ---- wrote {comment_text(str(layout_path))} (save and edit it for the next run) and "
         f"{comment_text(str(manifest))} ----")
    return manifest


def main(argv: list[str] | None = None) -> int:
    """Command line of ``make quick``: write a recording's manifest; 0, or 2 after a one-line error on stderr."""
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.chapters.quick",
                                     description="Guess a recording's layout and write a manifest of its static "
                                                 "chapters.")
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
        print(f"error: {comment_text(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # a name too long for the disk, a folder that cannot be written: one line, not a traceback
        print(f"error: {comment_text(str(exc.filename or args.recording))}: {exc.strerror or exc}; "
              "shorten the name or choose another folder (--out)", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
