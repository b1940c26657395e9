"""What every chapter notebook does first: find its run, read it, say what it is.

A notebook's first code cell after its parameters is::

    ctx = open_chapter(manifest, run_id, out_dir, "01_static_bias")
    ctx.banner()

so each chapter reads its run the same way, writes to the same place, and shows
the same header (with the SYNTHETIC label where it applies).

A plug-in's parts of a chapter (:mod:`imuchar_helpers.plugins`: a published reference that a run turns on in
its manifest) go through one guard, ``if ctx.plugin_part(name, "key"):``, which shows the plug-in's text of that
key for the chapter and returns True on a run that turns the plug-in on, and shows and computes nothing on any
other run.
"""

from __future__ import annotations

import functools
import html
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.quality import check_not_constant, saturation_warnings, unit_warnings
from imuchar_helpers.analysis.stillness import StillThresholds
from imuchar_helpers.chapters.still import (
    ONE_SPAN_CHAPTERS,
    StillSelection,
    cut,
    select_still,
    selection_markdown,
    still_warnings,
)
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.cache import CACHE_ENV, cached_run, default_root
from imuchar_helpers.io.layout import Layout, load_layout
from imuchar_helpers.io.manifest import Run, find_run, load_manifest
from imuchar_helpers.io.outputs import ChapterOutputs
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.recording import read_parts, read_recording
from imuchar_helpers.io.records import RunParts
from imuchar_helpers.plugins import chapter_note, synthetic_note
from imuchar_helpers.units import AXES

SENSOR_NAMES = {"gyro": "gyro", "accel": "accelerometer"}

#: The shortest record each chapter can analyse, s, and why.
MIN_DURATION_S = {
    "01_static_bias": (1.0, "a bias and a standard deviation need more than a moment of data"),
    "02_allan_variance": (30.0, "the white-noise level needs τ up to a few seconds with hundreds of averages (under 10 "
                                "min only N is resolved; hours to see bias instability)"),
    "03_sine_sweep": (60.0, "the vibration runs and the quiet stretches between them must each last tens of seconds"),
    "04_random_vibration": (60.0, "the vibration runs and the quiet stretches between them must each last tens of "
                                  "seconds"),
    "05_gyro_model": (600.0, "the model is compared with the run's Allan deviation"),
}

SYNTHETIC_NOTE = (
    "**SYNTHETIC DATA.** This run was generated, not measured: its numbers exercise the method, "
    "they say nothing about a real IMU."
)

_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+\-.!|~:])")


def md_text(value) -> str:
    """``value`` as literal text inside Markdown: HTML and Markdown syntax escaped, on one line.

    Every string from a user (titles, notes, ids, device and column names, paths) goes
    through this before it is part of a Markdown output, so a title holding ``<script>``
    shows as text and a name holding ``*`` or ``[`` stays as written.
    """
    text = html.escape(" ".join(str(value).split()), quote=False)
    return _MARKDOWN_SPECIAL.sub(r"\\\1", text)


def axes_in(channels, device: str, sensor: str) -> tuple[str, ...]:
    """The axes of ``device``'s ``sensor`` in a (device, sensor, axis) frame (one to three), x, y, z first;
    () if absent.
    """
    if (device, sensor) not in {c[:2] for c in channels.columns}:
        return ()
    present = list(channels[device][sensor].columns)
    return tuple(a for a in AXES if a in present) + tuple(a for a in present if a not in AXES)


def formatted(frame, fmt=None):
    """A table for display: ``fmt`` a format string ("{:.4f}"), a precision (int), a per-column dict,
    a callable that styles the frame, or None (the frame as it is); NaN shows as "–".
    """
    if fmt is None:
        return frame
    if callable(fmt) and not isinstance(fmt, str):
        return fmt(frame)
    if isinstance(fmt, int):
        return frame.style.format(precision=fmt, na_rep="–")
    return frame.style.format(fmt, na_rep="–")


@dataclass
class ChapterContext:
    """A chapter's run: its manifest entry, layout, data and output writer.

    ``data`` is one :class:`RunData`, or for a run whose devices are on several clocks (a bag's IMU topics) a
    :class:`RunParts`, one record per clock; ``data.data_for(device)`` is a device's own record either way.
    ``still`` is a one-clock static run's still part, ``stills`` a several-clock run's, one per part.
    """

    chapter: str
    run: Run
    layout: Layout
    data: RunData | RunParts
    out: ChapterOutputs
    read_warnings: tuple[str, ...]
    still: StillSelection | None = None
    stills: tuple[StillSelection | None, ...] = ()

    def still_for(self, device: str) -> StillSelection | None:
        """The still part of ``device``'s clock."""
        if not self.stills:
            return self.still
        return next(selection for part, selection in zip(self.data.parts, self.stills) if device in part.devices)

    def data_for(self, device: str) -> RunData:
        """``device``'s own record, on its own clock (the run's one record when it has one clock)."""
        return self.data.data_for(device)

    @property
    def still_data(self) -> RunData | RunParts:
        """The part of the record the statistics use: the still spans of a static run's ``still`` (else all of it),
        per clock.
        """
        if self.stills:
            return self.data.replace_parts(_still_part(part, selection, self.chapter)
                                           for part, selection in zip(self.data.parts, self.stills))
        return _still_part(self.data, self.still, self.chapter)

    @property
    def excluded_s(self) -> tuple[tuple[float, float], ...]:
        """The spans of the record left out of the statistics (to shade in figures), s from its first sample
        (of a one-clock run; :meth:`excluded_for` gives any device's).
        """
        return _excluded(self.still, self.chapter)

    def excluded_for(self, device: str) -> tuple[tuple[float, float], ...]:
        """:attr:`excluded_s` of ``device``'s clock, s from its first sample."""
        return _excluded(self.still_for(device), self.chapter)

    @property
    def devices(self) -> tuple[str, ...]:
        """The run's devices, in layout order (clock by clock on a run of several clocks)."""
        return self.data.devices

    def ros_topic(self, device: str | None = None) -> str | None:
        """The ROS topic the exports name: the layout's ``ros_topic``, else a bag's topic (the device's own where the
        layout gives one), else None (Kalibr's default ``/imu0``).
        """
        if self.layout.ros_topic:
            return self.layout.ros_topic
        if self.layout.format != "rosbag":
            return None
        topic = self.layout.device_topics.get(device) if device is not None else None
        if topic or self.layout.topic:
            return topic or self.layout.topic
        from imuchar_helpers.io.rosbag import bag_topics

        imu = [info.topic for info in bag_topics(self.run.csv) if info.is_imu]
        return imu[0] if len(imu) == 1 else None

    @property
    def nominal_rate_hz(self) -> float:
        """The record's nominal rate (the layout's stated rate, else the round number the median step gives) of a
        one-clock run (:meth:`nominal_rate_for` gives any device's).
        """
        return _nominal_rate(self.data)

    def nominal_rate_for(self, device: str) -> float:
        """:attr:`nominal_rate_hz` of ``device``'s own record."""
        return _nominal_rate(self.data.data_for(device))

    def plugin_part(self, name: str, key: str) -> bool:
        """On a run that turns plug-in ``name`` on, show its text ``key`` of this chapter and return True; on any other
        run, nothing and False.

        The texts are the plug-in's (:mod:`imuchar_helpers.plugins`); a notebook writes
        ``if ctx.plugin_part(name, "comparison"):`` above the plug-in's computation, so
        that neither its prose nor its work reaches another run's report.
        """
        text = chapter_note(self.run, name, self.chapter, key)
        if text is None:
            return False
        if text:
            from IPython.display import Markdown, display

            display(Markdown(text))
        return True

    def options(self, **values) -> dict:
        """The chapter's options as used, for its metrics: ``{chapter: {"values": {...}, "from_manifest": [keys]}}``.

        ``values`` are the notebook's parameters after papermill; ``from_manifest``
        names those the run's manifest table (``[runs.allan]``, ``[runs.vibration]``,
        ``[runs.model]``) set, the rest being the notebook's defaults.
        """
        from imuchar_helpers.io.chapter_options import chapter_parameters

        return {self.chapter: {"values": dict(values), "from_manifest": sorted(chapter_parameters(self.run.options,
                                                                                                  self.chapter))}}

    def show_table(self, name: str, frame, fmt=None) -> None:
        """Save ``frame`` as ``tables/<chapter>_<name>.csv`` and display it formatted (see :func:`formatted`)."""
        from IPython.display import display

        self.out.table(name, frame)
        display(formatted(frame, fmt))

    def sensor_description(self) -> str:
        """What the run's devices carry, e.g. "imu: gyro (x, y, z), accelerometer (z)"."""
        parts = []
        for device in self.devices:
            sensors = [f"{SENSOR_NAMES.get(s, s)} ({', '.join(md_text(a) for a in self.data.axes(device, s))})"
                       for s in self.data.sensors(device)]
            parts.append(f"{md_text(device)}: {', '.join(sensors)}")
        return "; ".join(parts)

    def banner(self):
        """A Markdown header naming the run, its source, layout and any repairs."""
        from IPython.display import Markdown

        about = "a reconstruction in part" if self.layout.reconstructed else self.layout.description.strip()
        rates = [f"{part.sample_rate_hz:.4g} Hz ({md_text(part.rate_source)})" for part in self.data.parts]
        rate = (f"sampling rate {rates[0]}" if len(rates) == 1 else "each on its own clock: " + "; ".join(
            f"{md_text(', '.join(part.devices))} at {text}" for part, text in zip(self.data.parts, rates)))
        lines = [f"**Run** {md_text(self.run.id)}: {md_text(self.run.title)}  ",
                 f"**Data** {md_text(self.run.csv.name)} through layout {md_text(self.layout.name)}"
                 f"{f' ({md_text(about)})' if about else ''}  ",
                 f"**Devices** {self.sensor_description()}; {rate}"]
        if self.run.synthetic:
            lines.insert(0, f"> {synthetic_note(self.run) or SYNTHETIC_NOTE}\n")
        if self.run.notes:
            lines.append(f"\n{md_text(self.run.notes)}")
        for part, selection in zip(self.data.parts, self.stills or (self.still,)):
            if selection is not None and (text := selection_markdown(selection, self.chapter)):
                label = f"{', '.join(part.devices)}: " if self.stills else ""
                lines.append(f"\n{md_text_keep_bold(text.replace('**Still part.** ', f'**Still part.** {label}'))}")
        for warning in self.read_warnings:
            lines.append(f"\n> **Check the input:** {md_text(warning)}")
        return Markdown("\n".join(lines))


def _still_part(data: RunData, selection: StillSelection | None, chapter: str) -> RunData:
    """``data`` cut to ``selection``'s spans (as it is where the whole record is used, or the chapter is already cut
    to the longest span).
    """
    if selection is None or selection.whole or chapter in ONE_SPAN_CHAPTERS:
        return data  # chapters 2 and 5 are already cut to the longest span
    return cut(data, selection.spans_s)


def _excluded(selection: StillSelection | None, chapter: str) -> tuple[tuple[float, float], ...]:
    if selection is None or selection.whole or chapter in ONE_SPAN_CHAPTERS:
        return ()
    return selection.excluded_s


def _nominal_rate(data: RunData) -> float:
    from imuchar_helpers.analysis.timing import nominal_rate_hz
    from imuchar_helpers.io.reading import RATE_OVERRIDE

    if data.rate_source == RATE_OVERRIDE:
        return float(data.sample_rate_hz)
    return nominal_rate_hz(data.time_s)


def md_text_keep_bold(text: str) -> str:
    """``text`` through :func:`md_text`, with a leading ``**Label.**`` kept bold."""
    if text.startswith("**") and "**" in text[2:]:
        end = text.index("**", 2)
        rest = md_text(text[end + 2:])
        return f"**{md_text(text[2:end])}**" + (f" {rest}" if rest else "")
    return md_text(text)


def load_chapter_run(manifest: str | Path, run_id: str, chapter: str, *,
                     cache_dir: str | Path | None = None) -> tuple[Run, Layout, RunData | RunParts, tuple[str, ...]]:
    """:func:`load_chapter_still` without the still part's selection."""
    return load_chapter_still(manifest, run_id, chapter, cache_dir=cache_dir)[:4]


def load_chapter_still(manifest: str | Path, run_id: str, chapter: str, *, cache_dir: str | Path | None = None
                       ) -> tuple[Run, Layout, RunData | RunParts, tuple[str, ...], StillSelection | tuple | None]:
    """Find, read and check run ``run_id`` for ``chapter``: (run, layout, data, warnings, still part).

    With ``cache_dir`` (or ``$IMUCHAR_CACHE``, which the build sets to ``OUT/.cache``) the run is read
    once into a memory-mapped cache there and opened from it afterwards (:mod:`imuchar_helpers.io.cache`).
    A run whose devices are on several clocks (a bag's devices on their own topics) is read one clock at a
    time (:func:`imuchar_helpers.io.recording.read_parts`: a :class:`RunParts`, one cache entry per clock), and
    everything below is done per clock, on its own stamps.

    A static run's still part is chosen by its ``still`` (:mod:`imuchar_helpers.chapters.still`): the
    motion is warned about in every chapter, and chapters 2 and 5 get the record cut to its longest still span.
    The still part is one :class:`StillSelection` (None for a run of another kind), a tuple of one per clock
    (in the order of ``data.parts``) for a run on several.

    Raises
    ------
    ImucharError
        On any input problem (see :mod:`imuchar_helpers.io.reading` and :mod:`imuchar_helpers.analysis.quality`),
        or a record (or still span) shorter than the chapter needs (``MIN_DURATION_S``).
    """
    runs = load_manifest(manifest)
    run = find_run(runs, run_id, source=manifest)
    layout = load_layout(run.layout)
    groups = layout.clock_groups(run.devices)
    if len(groups) > 1 and run.kind != "static":
        listed = "; ".join(", ".join(group) for group in groups)
        raise ImucharError(f"{manifest}: run '{run.id}' is a {run.kind} run whose devices are on {len(groups)} clocks "
                           f"(topics of their own: {listed}), but its segments are found on one time base; give the "
                           "run the devices of one topic (devices = [\"...\"]), or one run per topic")
    with warnings.catch_warnings(record=True) as caught, progress.step(f"read {run.csv.name}"):
        warnings.simplefilter("always", ImucharWarning)
        root = cache_dir or os.environ.get(CACHE_ENV)
        read = functools.partial(cached_run, root=root) if root else read_recording
        data = read_parts(run.csv, layout, devices=run.devices, read=read)
    repairs = [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]
    data = _clocks_for(data, chapter)
    several = len(data.parts) > 1
    parts, selections = [], []
    for part in data.parts:
        source = f"{run.csv} ({', '.join(part.devices)})" if several else str(run.csv)
        part, selection, found = _checked_part(run, layout, part, chapter, source=source)
        parts.append(part)
        selections.append(selection)
        repairs += found
    data = RunParts(tuple(parts)) if several else parts[0]
    return run, layout, data, tuple(repairs), tuple(selections) if several else selections[0]


#: The chapters about gyros alone: on a run of several clocks, those whose devices carry no gyro are left out.
GYRO_CHAPTERS = ("05_gyro_model",)


def carries_gyro(data: RunData | RunParts) -> bool:
    """Whether any device of ``data`` (a record, or one clock of a run) carries a gyro."""
    return any("gyro" in data.sensors(device) for device in data.devices)


def _clocks_for(data: RunData | RunParts, chapter: str) -> RunData | RunParts:
    """The clocks of ``data`` that ``chapter`` analyses: for a gyro chapter, those whose devices carry a gyro (a PX4
    log's accelerometer topics are on clocks of their own); every clock otherwise, or when none carries a gyro.
    """
    if chapter not in GYRO_CHAPTERS or len(data.parts) == 1:
        return data
    kept = tuple(part for part in data.parts if carries_gyro(part))
    if not kept or len(kept) == len(data.parts):
        return data
    return kept[0] if len(kept) == 1 else RunParts(kept)


def _checked_part(run: Run, layout: Layout, data: RunData, chapter: str, *, source: str
                  ) -> tuple[RunData, StillSelection | None, list[str]]:
    """One clock of a run: its still part chosen (and cut, for chapters 2 and 5), its length checked against the
    chapter's need, and its input warnings.
    """
    selection, part, repairs = None, "", []
    if run.kind == "static" and len(data) >= 2:
        thresholds = StillThresholds.from_overrides(layout.stillness or {}, run.stillness)
        selection = select_still(data, still=run.still, thresholds=thresholds, source=source)
        if chapter in ONE_SPAN_CHAPTERS and not selection.whole:
            a, b = selection.longest_s
            data = cut(data, ((a, b),))
            part = f" (its longest still span, {a:.1f}–{b:.1f} s)"
    duration = float(data.time_s[-1] - data.time_s[0]) if len(data) else 0.0
    need, why = MIN_DURATION_S.get(chapter, (0.0, ""))
    if duration < need or len(data) < 10:
        raise ImucharError(
            f"{source}: the record{part} lasts {duration:.1f} s ({len(data)} samples) but {chapter} needs at least "
            f"{need:g} s and 10 samples: {why}; record a longer run"
            + ("; or widen the still part (still = [[start_s, end_s]], or the [stillness] thresholds)" if part else "")
        )
    with progress.step("input checks (constant, saturated, units, motion)", samples=data.channels.size):
        check_not_constant(data.channels, source=source)
        repairs += saturation_warnings(data.channels, source=source)
        declared = {(device, sensor): spec.unit for device, sensors in layout.devices.items() for sensor,
                    spec in sensors.items()}
        repairs += unit_warnings(data.channels, data.sample_rate_hz, source=source, static=run.kind == "static",
                                 declared=declared)
        if selection is not None:
            repairs += still_warnings(selection, source=source)
    return data, selection, repairs


def open_chapter(manifest: str | Path, run_id: str, out_dir: str | Path, chapter: str) -> ChapterContext:
    """Load run ``run_id`` of ``manifest`` for ``chapter`` and prepare its outputs in ``out_dir``."""
    run, layout, data, repairs, selection = load_chapter_still(manifest, run_id, chapter,
                                                               cache_dir=default_root(out_dir))
    out = ChapterOutputs(out_dir, chapter)
    # The digest of the bytes this chapter analysed (not of the file as it is when the run's metrics are merged).
    out.metrics({"source": {"sha256": data.sha256}, **({"input_warnings": list(repairs)} if repairs else {})})
    several = isinstance(selection, tuple)
    ctx = ChapterContext(chapter=chapter, run=run, layout=layout, data=data, out=out, read_warnings=repairs,
                         still=None if several else selection, stills=selection if several else ())
    if (still := still_metrics(ctx)) is not None:
        out.metrics({"still": still})
    return ctx


def still_metrics(ctx: ChapterContext) -> dict | None:
    """The ``still`` metrics of a static run that moves or is cut (None otherwise): the selection's; for a run on
    several clocks, the first clock's, with every device's own under ``by_device``.
    """
    selections = ctx.stills or (ctx.still,)
    if not any(s is not None and (s.mode != "all" or s.stillness.moves) for s in selections):
        return None
    first = selections[0].to_dict()
    if not ctx.stills:
        return first
    return first | {"by_device": {device: ctx.still_for(device).to_dict() for device in ctx.devices}}
