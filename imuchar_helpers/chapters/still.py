"""A static run's still part: the detector's spans, the run's ``still`` choice, and the record cut to them.

The manifest's ``still`` (:mod:`imuchar_helpers.io.manifest`) says which part of a static record the chapters use:

* ``"all"`` (the default): the whole record; a record that moves is warned about;
* ``"auto"``: the still spans that :func:`imuchar_helpers.analysis.stillness.detect_stillness` finds from the gyro
  and the accelerometer (none found: the whole record, with a warning that says so);
* ``[[start_s, end_s], ...]``: those spans, s from the record's first sample.

Chapter 1 takes the bias and standard deviation over every chosen span together (a mean and a variance
pool exactly over samples from several spans). The Allan deviation and the gyro model need one unbroken
record (a gap between spans would be read as a jump of the integrated angle), so chapters 2 and 5 use
the longest span alone.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.stillness import Stillness, StillThresholds, detect_stillness, motion_message, spans_text
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.reading import RunData

#: The chapters that need one unbroken still span (the longest), not the spans pooled.
ONE_SPAN_CHAPTERS = ("02_allan_variance", "05_gyro_model")


@dataclass(frozen=True)
class StillSelection:
    """Which part of a static record the chapters use, and why.

    ``spans_s`` are s from the record's first sample; ``mode`` is the run's ``still``
    ("all", "auto" or "spans"); ``stillness`` the detector's result.
    """

    mode: str
    spans_s: tuple[tuple[float, float], ...]
    duration_s: float
    stillness: Stillness
    why: str

    @property
    def whole(self) -> bool:
        """Whether the chapters use the whole record."""
        return len(self.spans_s) == 1 and self.spans_s[0][0] <= 0 and self.spans_s[0][1] >= self.duration_s

    @property
    def longest_s(self) -> tuple[float, float]:
        """The longest span, s from the record's first sample."""
        return max(self.spans_s, key=lambda s: s[1] - s[0])

    @property
    def excluded_s(self) -> tuple[tuple[float, float], ...]:
        """The spans left out, s from the record's first sample."""
        out, start = [], 0.0
        for a, b in self.spans_s:
            if a > start:
                out.append((start, a))
            start = max(start, b)
        if start < self.duration_s:
            out.append((start, self.duration_s))
        return tuple(out)

    @property
    def used_s(self) -> float:
        """The seconds the spans cover."""
        return float(sum(b - a for a, b in self.spans_s))

    def to_dict(self) -> dict:
        """The selection for the metrics: mode, spans, seconds used, duration and the detector's result."""
        return {"mode": self.mode, "spans_s": [[a, b] for a, b in self.spans_s], "used_s": self.used_s,
                "duration_s": self.duration_s, "detector": self.stillness.to_dict()}


def _device_axes(data: RunData) -> dict:
    return {device: {sensor: [data.channels[device][sensor][axis].to_numpy() for axis in data.axes(device, sensor)]
                     for sensor in data.sensors(device)} for device in data.devices}


def _sensors_words(data: RunData) -> str:
    """Which sensors the detector watched, in words: "neither the gyro nor the accelerometer moved" for a record
    that carries both, "the gyro did not move" for one that carries only a gyro.
    """
    carried = {sensor for device in data.devices for sensor in data.sensors(device)}
    if carried >= {"gyro", "accel"}:
        return "neither the gyro nor the accelerometer moved"
    return f"the {'gyro' if 'gyro' in carried else 'accelerometer'} did not move"


def select_still(data: RunData, *, still, thresholds: StillThresholds, source: str) -> StillSelection:
    """The part of ``data`` a static run's chapters use (see the module), with the reason in words."""
    stillness = detect_stillness(data.time_s, _device_axes(data), data.sample_rate_hz, thresholds=thresholds)
    duration = stillness.duration_s
    if still == "auto":
        if stillness.spans_s:
            spans = stillness.spans_s
            why = (f"still = \"auto\": the {len(spans)} still span(s) the detector found, {spans_text(spans)} "
                   f"({sum(b - a for a, b in spans):.1f} of {duration:.1f} s), where {_sensors_words(data)} "
                   "beyond the thresholds")
        else:
            spans = ((0.0, duration),)
            why = (f"still = \"auto\", but the detector found no still span of at least {thresholds.min_still_s:g} s: "
                   "the whole record is used, and every number below includes its motion")
        mode = "auto"
    elif isinstance(still, (tuple, list)):
        spans = []
        for number, (a, b) in enumerate(still, start=1):
            if a >= duration:
                raise ImucharError(f"{source}: span {number} of the run's 'still', [{a:g}, {b:g}] s, starts after the "
                                   f"record ends ({duration:.1f} s from its first sample); "
                                   "give spans inside the record")
            spans.append((float(a), float(min(b, duration))))
        spans = tuple(spans)
        why = (f"still = [...] in the manifest: the spans {spans_text(spans)} "
               f"({sum(b - a for a, b in spans):.1f} of {duration:.1f} s)")
        mode = "spans"
    else:
        spans = ((0.0, duration),)
        why = "still = \"all\" (the default): the whole record"
        mode = "all"
    return StillSelection(mode=mode, spans_s=spans, duration_s=duration, stillness=stillness, why=why)


def still_warnings(selection: StillSelection, *, source: str) -> list[str]:
    """The input warnings of a static run's motion and of what the run does about it."""
    if selection.mode == "all":
        hint = ('set still = "auto" in the run to analyse only the still spans, or still = [[start_s, end_s], ...]')
    elif selection.whole:
        hint = "the whole record is used (no still span found); its bias, std and noise terms include the motion"
    else:
        hint = f"the chapters use {spans_text(selection.spans_s)} only ({selection.mode})"
    message = motion_message(selection.stillness, source=source, hint=hint)
    return [message] if message else []


def _rows(data: RunData, spans) -> np.ndarray:
    elapsed = data.time_s - data.time_s[0]
    keep = np.zeros(len(data), dtype=bool)
    for a, b in spans:
        keep |= (elapsed >= a) & (elapsed <= b)
    return keep


def cut(data: RunData, spans) -> RunData:
    """``data`` restricted to ``spans`` (s from its first sample): one span is a contiguous slice,
    several are pooled.
    """
    if len(spans) == 1:
        elapsed = data.time_s - data.time_s[0]
        a, b = spans[0]
        lo, hi = int(np.searchsorted(elapsed, a, side="left")), int(np.searchsorted(elapsed, b, side="right"))
        index = slice(lo, hi)
    else:
        index = np.flatnonzero(_rows(data, spans))
    return dataclasses.replace(data, time_s=data.time_s[index], channels=data.channels.iloc[index],
                               clocks={k: v[index] for k, v in data.clocks.items()})


def selection_markdown(selection: StillSelection, chapter: str) -> str:
    """One paragraph for a chapter's header: which part of the record it uses, and why."""
    if selection.mode == "all" and not selection.stillness.moves:
        return ""
    if chapter in ONE_SPAN_CHAPTERS and not selection.whole:
        a, b = selection.longest_s
        return (f"**Still part.** {selection.why}. This chapter needs one unbroken record, so it uses the longest "
                f"span, {a:.1f}–{b:.1f} s ({b - a:.1f} s).")
    return f"**Still part.** {selection.why}."
