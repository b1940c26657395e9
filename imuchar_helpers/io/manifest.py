"""Run manifests: which CSVs to analyse, through which layout, as which kind of test.

A manifest is a TOML file (the default is ``data/runs.toml``)::

    [[runs]]
    id = "my-static"                  # folder name under reports/: letters, digits, . _ - (RUN_ID_RULE)
    title = "Bench IMU, 2 h static"   # optional
    csv = "bench/static.csv"          # relative to this manifest's folder
    layout = "layouts/my_imu.toml"    # relative to this manifest's folder
    kind = "static"                   # static, sine or random
    devices = ["imu"]                 # optional: a subset of the layout's devices
    synthetic = false                 # optional: label the report SYNTHETIC
    thesis = false                    # optional: a plug-in's key (imuchar_helpers/plugins.py) turns it on
    datasheets = { imu = "datasheets/my_imu.toml" }   # optional
    levels = ["1/8 g_rms", "1/4 g_rms", "1/2 g_rms"]  # vibration runs: names of the runs in time order
    levels_grms = [0.125, 0.25, 0.5]                  # vibration runs: their excitation, g_rms
    vibration_axis = "x"                              # vibration runs: the shaken axis
    segments = [{ label = "1/8 g_rms", start_s = 180.0, end_s = 588.0 }]  # optional boundary overrides
    chapters = ["01_static_bias", "02_allan_variance"]  # optional: a subset of the kind's chapters
    lot = "BMI088 batch 3"                            # optional (static runs): the lot this unit belongs to (see
    lots())
    still = "auto"                                    # optional (static runs): "all" (default), "auto" (the still spans
                                                      #   found from gyro and accelerometer) or [[start_s, end_s], ...]
    stillness = { gyro_spread_deg_s = 1.0 }           # optional (static runs): the still detector's thresholds
    [runs.allan]                                      # optional chapter options (see io/chapter_options.py):
    taus = "octave"                                   #   [runs.allan], [runs.vibration], [runs.model]
"""

from __future__ import annotations

import math
import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.chapter_options import OPTION_TABLES, chapter_options
from imuchar_helpers.io.config import check_keys, load_toml, require, stillness_table, suggest
from imuchar_helpers.units import AXES

KINDS = ("static", "sine", "random")

#: The chapters that run for each kind of test, in chapter order.
CHAPTERS_BY_KIND = {
    "static": ("01_static_bias", "02_allan_variance", "05_gyro_model"),
    "sine": ("03_sine_sweep",),
    "random": ("04_random_vibration",),
}

#: The notebook (``notebooks/<name>.ipynb``) that builds a chapter, where it is not the chapter's own name:
#: one vibration notebook builds the chapter of every sine and random run, its content decided by the run's kind.
NOTEBOOK_OF = {"03_sine_sweep": "03_vibration", "04_random_vibration": "03_vibration"}


def notebook_of(chapter: str) -> str:
    """The name of the notebook that builds ``chapter`` (:data:`NOTEBOOK_OF`, else the chapter's own name)."""
    return NOTEBOOK_OF.get(chapter, chapter)

_RUN_KEYS = (
    "id", "title", "csv", "layout", "kind", "devices", "synthetic", "thesis", "datasheets",
    "levels", "levels_grms", "vibration_axis", "segments", "notes", "chapters", "lot", "still", "stillness",
    *OPTION_TABLES,
)
#: Keys that only some kinds of run use: on another kind they are an error naming them, never dropped.
KIND_KEYS = {
    "levels": ("sine", "random"), "levels_grms": ("sine", "random"), "vibration_axis": ("sine", "random"),
    "segments": ("sine", "random"), "lot": ("static",), "still": ("static",), "stillness": ("static",),
}
#: The values of ``still`` besides a list of spans.
STILL_MODES = ("all", "auto")
#: The report folder that holds the lots' fleet chapters (OUT/lots/<slug>/), so no run may take it as its id.
LOTS_FOLDER = "lots"


@dataclass(frozen=True)
class Run:
    """One entry of a manifest, with its paths resolved against the manifest's folder."""

    id: str
    title: str
    csv: Path
    layout: Path
    kind: str
    devices: tuple[str, ...] | None
    synthetic: bool
    thesis: bool
    datasheets: dict[str, Path]
    levels: tuple[str, ...] = ()
    levels_grms: tuple[float, ...] = ()
    vibration_axis: str = "x"
    segments: tuple[dict[str, Any], ...] = ()
    notes: str = ""
    only_chapters: tuple[str, ...] | None = None
    lot: str | None = None
    manifest: Path = field(default=Path("."))
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    still: str | tuple[tuple[float, float], ...] = "all"
    stillness: dict[str, float] = field(default_factory=dict)

    @property
    def chapters(self) -> tuple[str, ...]:
        """The chapters built for this run: its kind's, or the manifest's ``chapters`` subset of them."""
        every = CHAPTERS_BY_KIND[self.kind]
        return every if self.only_chapters is None else tuple(c for c in every if c in self.only_chapters)


#: A run id names a folder and reaches make and the shell: letters, digits, '.', '_' and '-' only.
RUN_ID_RULE = "ASCII letters, digits, '.', '_' and '-', starting with a letter or digit, at most 100 characters"
_RUN_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
#: Names a report folder holds beside the run folders (compared without case, for case-insensitive disks).
RESERVED_IDS = ("index", "index.html", "companion.html", "report.pdf")


def check_run_id(run_id: str, *, source: str | Path) -> str:
    """``run_id`` when it is a safe folder name, else one line naming the id and the rule."""
    if not isinstance(run_id, str) or not _RUN_ID.fullmatch(run_id):
        raise ImucharError(f"{source}: run id {run_id!r} is not allowed; use {RUN_ID_RULE}")
    if run_id.lower() in RESERVED_IDS:
        raise ImucharError(f"{source}: run id {run_id!r} is a name the report folder uses itself; choose another id")
    return run_id


def _path(base: Path, value: str) -> Path:
    path = Path(value)
    return path if path.is_absolute() else base / path


def _file(entry: dict, key: str, *, source: Path, where: str) -> str:
    value = require(entry, key, str, source=source, where=where)
    if not value.strip() or "\0" in value or "\n" in value:
        raise ImucharError(f"{source}: '{key}' in {where} must be a file path, not {value!r}")
    return value


def _flag(entry: dict, key: str, *, source: Path, where: str) -> bool:
    value = entry.get(key, False)
    if not isinstance(value, bool):
        raise ImucharError(f"{source}: '{key}' in {where} must be true or false (without quotes), not {value!r}")
    return value


def _text(entry: dict, key: str, default: str, *, source: Path, where: str) -> str:
    value = entry.get(key, default)
    if not isinstance(value, str):
        raise ImucharError(f"{source}: '{key}' in {where} must be a string in quotes, not {value!r}")
    return value


def _list(entry: dict, key: str, item: type | tuple[type, ...], example: str, *, source: Path, where: str) -> list:
    value = entry.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, item) and not isinstance(v, bool) for v in value):
        raise ImucharError(f"{source}: '{key}' in {where} must be a list such as {example}, not {value!r}")
    return value


def _segments(entry: dict, *, source: Path, where: str) -> tuple[dict[str, Any], ...]:
    example = '[{ label = "1/8 g_rms", start_s = 180.0, end_s = 588.0 }]'
    segments = _list(entry, "segments", dict, example, source=source, where=where)
    for number, seg in enumerate(segments, start=1):
        at = f"segment {number} of {where}"
        check_keys(seg, ("label", "start_s", "end_s"), source=source, where=at)
        for key in ("start_s", "end_s"):
            if key in seg and not _finite(seg[key]):
                raise ImucharError(f"{source}: '{key}' in {at} must be a finite number of seconds, not {seg[key]!r}")
        if "label" in seg and not isinstance(seg["label"], str):
            raise ImucharError(f"{source}: 'label' in {at} must be a string, not {seg['label']!r}")
        if "start_s" in seg and "end_s" in seg and not seg["start_s"] < seg["end_s"]:
            raise ImucharError(f"{source}: {at} starts at {seg['start_s']} s but ends at {seg['end_s']} s; start_s "
                               "must be before end_s")
    return tuple(segments)


def _still(entry: dict, *, source: Path, where: str) -> str | tuple[tuple[float, float], ...]:
    value = entry.get("still", "all")
    example = ('still = "auto", still = "all" or still = [[7.0, 68.0]] (start and end, s from the record\'s '
               "first sample)")
    if isinstance(value, str):
        if value not in STILL_MODES:
            raise ImucharError(f"{source}: 'still' in {where} is {value!r}; use {example}")
        return value
    if not isinstance(value, list) or not value:
        raise ImucharError(f"{source}: 'still' in {where} must be {example}, not {value!r}")
    spans = []
    for number, span in enumerate(value, start=1):
        if not (isinstance(span, list) and len(span) == 2 and all(_finite(v) for v in span)):
            raise ImucharError(f"{source}: span {number} of 'still' in {where} must be [start_s, end_s] in seconds, "
                               f"not {span!r}")
        start, end = float(span[0]), float(span[1])
        if not 0 <= start < end:
            raise ImucharError(f"{source}: span {number} of 'still' in {where} is [{span[0]}, {span[1]}]; "
                               "it must start at 0 s or later and end after it starts")
        spans.append((start, end))
    spans.sort()
    for (a0, b0), (a1, b1) in zip(spans, spans[1:]):
        if a1 < b0:
            raise ImucharError(f"{source}: the 'still' spans [{a0:g}, {b0:g}] and [{a1:g}, {b1:g}] of {where} overlap; "
                               "give each second once")
    return tuple(spans)


def _stillness(entry: dict, *, source: Path, where: str) -> dict[str, float]:
    return stillness_table(entry.get("stillness", {}), source=source, where=f"'stillness' in {where}")


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def lot_slug(name: str) -> str:
    """A file-safe folder name for a lot (``"BMI088 batch 3"`` → ``"bmi088-batch-3"``):
    ASCII letters, digits and dashes.
    """
    ascii_name = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode("ascii")
    slug = re.sub(r"[^a-z0-9]+", "-", ascii_name.lower()).strip("-")[:60].strip("-")
    return slug or "lot"


def _check_lot(value, *, path: Path, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ImucharError(f"{path}: 'lot' in {where} must be a non-empty name such as \"BMI088 batch 3\"")
    if len(value) > 120 or any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in value):
        raise ImucharError(f"{path}: 'lot' in {where} must be one line of at most 120 printable characters; shorten it")
    return value.strip()


def lots(runs: list[Run]) -> dict[str, list[Run]]:
    """The manifest's lots in order of first appearance: ``{lot name: [its runs, in manifest order]}``."""
    grouped: dict[str, list[Run]] = {}
    for run in runs:
        if run.lot is not None:
            grouped.setdefault(run.lot, []).append(run)
    return grouped


def _check_lots(runs: list[Run], path: Path) -> None:
    grouped = lots(runs)
    if grouped and LOTS_FOLDER in {run.id.lower() for run in runs}:
        raise ImucharError(f"{path}: run id '{LOTS_FOLDER}' is the folder of the lots' fleet chapters; rename that run")
    by_slug: dict[str, str] = {}
    for name in grouped:
        other = by_slug.setdefault(lot_slug(name), name)
        if other != name:
            raise ImucharError(f"{path}: lots '{other}' and '{name}' would share the report folder "
                               f"'{LOTS_FOLDER}/{lot_slug(name)}'; rename one so they differ in letters or digits")


def load_manifest(path: str | Path) -> list[Run]:
    """Read and validate a run manifest.

    Raises
    ------
    ImucharError
        On a missing file, bad TOML, an unknown or misspelt key, a missing key, a value
        of the wrong type, an unknown kind, an id that breaks :data:`RUN_ID_RULE`, or two
        runs with one id.
    """
    path = Path(path)
    doc = load_toml(path, "manifest")
    check_keys(doc, ("runs",), source=path, where="the manifest's top level")
    entries = doc.get("runs")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise ImucharError(f"{path}: the manifest lists no runs; add a [[runs]] table with id, csv, layout and kind")
    runs: list[Run] = []
    seen: dict[str, int] = {}
    for number, entry in enumerate(entries, start=1):
        run = _run(entry, number, path)
        if run.id.lower() in seen:
            other = seen[run.id.lower()]
            same = ("" if runs[other - 1].id == run.id else
                    f" (as '{runs[other - 1].id}': ids that differ only in case share a folder on some disks)")
            raise ImucharError(f"{path}: run id '{run.id}' is used by runs {other} and {number}{same}; give each run "
                               "its own id")
        seen[run.id.lower()] = number
        runs.append(run)
    _check_lots(runs, path)
    return runs


def _run(entry: dict, number: int, path: Path) -> Run:
    """One validated [[runs]] entry."""
    base = path.parent
    where = f"run {number} ([[runs]] entry {number})"
    check_keys(entry, _RUN_KEYS, source=path, where=where)
    run_id = check_run_id(require(entry, "id", str, source=path, where=where), source=path)
    where = f"run '{run_id}'"
    kind = require(entry, "kind", str, source=path, where=where)
    if kind not in KINDS:
        raise ImucharError(f"{path}: {where} has kind '{kind}'; use one of {', '.join(KINDS)}")
    for key, kinds in KIND_KEYS.items():
        if key in entry and kind not in kinds and key != "lot":
            raise ImucharError(f"{path}: {where} is a {kind} run, but '{key}' is a key of {' and '.join(kinds)} runs, "
                               f"which a {kind} run does not use; remove it"
                               + (' (to analyse part of a static record, use still = [[start_s, end_s], ...])'
                                  if key == "segments" else ""))
    devices = _devices(entry, source=path, where=where)
    datasheets = entry.get("datasheets", {})
    if not isinstance(datasheets, dict) or not all(isinstance(v, str) and v.strip() for v in datasheets.values()):
        raise ImucharError(f"{path}: 'datasheets' in {where} must be a table like {{ imu = \"datasheets/imu.toml\" }}, "
                           f"not {datasheets!r}")
    levels, levels_grms, axis = _vibration_keys(entry, source=path, where=where)
    only = _chapters(entry, kind, source=path, where=where)
    lot = _check_lot(entry["lot"], path=path, where=where) if "lot" in entry else None
    if lot is not None and kind != "static":
        raise ImucharError(f"{path}: {where} is a {kind} run but names lot '{lot}'; a lot groups the static runs of "
                           "its units")
    return Run(
        id=run_id,
        title=_text(entry, "title", run_id, source=path, where=where),
        csv=_path(base, _file(entry, "csv", source=path, where=where)),
        layout=_path(base, _file(entry, "layout", source=path, where=where)),
        kind=kind,
        devices=tuple(devices) if devices is not None else None,
        synthetic=_flag(entry, "synthetic", source=path, where=where),
        thesis=_flag(entry, "thesis", source=path, where=where),
        datasheets={str(k): _path(base, v) for k, v in datasheets.items()},
        levels=levels,
        levels_grms=levels_grms,
        vibration_axis=axis,
        segments=_segments(entry, source=path, where=where),
        notes=_text(entry, "notes", "", source=path, where=where),
        only_chapters=tuple(only) if only is not None else None,
        lot=lot,
        manifest=path,
        options=chapter_options(entry, CHAPTERS_BY_KIND[kind], source=path, where=where),
        still=_still(entry, source=path, where=where),
        stillness=_stillness(entry, source=path, where=where),
    )


def _devices(entry: dict, *, source: Path, where: str) -> list[str] | None:
    """A run's ``devices``: a non-empty list of distinct device names, or None for all of the layout's."""
    path = source
    devices = entry.get("devices")
    if devices is not None:
        devices = _list(entry, "devices", str, '["imu"] (device names from the layout)', source=path, where=where)
        if not devices:
            raise ImucharError(f"{path}: 'devices' in {where} is empty; list at least one device of the layout, or "
                               "leave the key out for all of them")
        if len(set(devices)) != len(devices):
            raise ImucharError(f"{path}: 'devices' in {where} names a device twice ({devices}); list each once")
    return devices


def _vibration_keys(entry: dict, *, source: Path, where: str) -> tuple[tuple[str, ...], tuple[float, ...], str]:
    """A run's ``levels``, ``levels_grms`` (one per level) and ``vibration_axis``, checked."""
    path = source
    levels = tuple(_list(entry, "levels", str, '["1/8 g_rms", "1/4 g_rms"]', source=path, where=where))
    levels_grms = tuple(float(v) for v in _list(entry, "levels_grms", (int, float), "[0.125, 0.25, 0.5]",
                                                source=path, where=where))
    if not all(math.isfinite(v) and v > 0 for v in levels_grms):
        raise ImucharError(f"{path}: 'levels_grms' in {where} must be positive finite g_rms values, not "
                           f"{list(levels_grms)}")
    if levels and levels_grms and len(levels) != len(levels_grms):
        raise ImucharError(f"{path}: {where} has {len(levels)} levels but {len(levels_grms)} levels_grms; list one "
                           "g_rms per level")
    axis = _text(entry, "vibration_axis", "x", source=path, where=where)
    if axis not in AXES:
        raise ImucharError(f"{path}: 'vibration_axis' in {where} is {axis!r}; use one of {', '.join(AXES)}")
    return levels, levels_grms, axis


def _chapters(entry: dict, kind: str, *, source: Path, where: str) -> list[str] | None:
    """A run's ``chapters``: a non-empty list of its kind's chapters, or None for all of them."""
    path = source
    only = entry.get("chapters")
    if only is not None:
        valid = CHAPTERS_BY_KIND[kind]
        if not isinstance(only, list) or not only or not all(isinstance(c, str) for c in only):
            raise ImucharError(f"{path}: 'chapters' in {where} must be a list such as {list(valid)}")
        for chapter in only:
            if chapter not in valid:
                hint = suggest(chapter, valid, otherwise=f"a {kind} run has {', '.join(valid)}", cutoff=0.6)
                raise ImucharError(f"{path}: {where} lists chapter '{chapter}'; {hint}")
    return only


def find_run(runs: list[Run], run_id: str, *, source: str | Path = "manifest") -> Run:
    """The run called ``run_id``, or a clear error listing the ids there are."""
    for run in runs:
        if run.id == run_id:
            return run
    raise ImucharError(f"{source}: no run with id '{run_id}'; the runs are {', '.join(r.id for r in runs)}")
