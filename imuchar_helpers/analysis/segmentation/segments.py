"""Segments of a record and their use: :class:`Segment`, :class:`SegmentationResult`, masks and the stitch."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from imuchar_helpers.errors import ImucharError

__all__ = ["EXCITATION", "QUIESCENT", "Segment", "SegmentationResult", "Stitched", "segment_mask", "stitch"]

EXCITATION = "excitation"
QUIESCENT = "quiescent"


@dataclass(frozen=True)
class Segment:
    """A stretch of a record.

    Attributes
    ----------
    start_s, end_s : float
        Times of the first and last sample inside, s (on the record's own axis).
    label : str
        ``"1/8 g_rms"``, ``"run 1"``, ``"quiescent 2"``...
    kind : str
        ``"excitation"`` or ``"quiescent"``.
    """

    start_s: float
    end_s: float
    label: str
    kind: str

    @property
    def duration_s(self) -> float:
        """``end_s - start_s``, s."""
        return float(self.end_s - self.start_s)

    def shifted(self, offset_s: float) -> "Segment":
        """The same segment on a time axis shifted by ``offset_s`` seconds."""
        return Segment(self.start_s + offset_s, self.end_s + offset_s, self.label, self.kind)

    def to_dict(self) -> dict:
        """The segment as plain JSON types, with its duration."""
        return {
            "label": self.label,
            "kind": self.kind,
            "start_s": float(self.start_s),
            "end_s": float(self.end_s),
            "duration_s": self.duration_s,
        }


@dataclass(frozen=True, eq=False)
class SegmentationResult:
    """Runs and quiet stretches found in a record, with the trace that found them.

    Attributes
    ----------
    excitation : tuple of Segment
        The runs, in time order.
    quiescent : tuple of Segment
        The quiet stretches, in time order, guard bands removed.
    time_s : numpy.ndarray
        Sample times, s.
    running_rms : numpy.ndarray
        Running RMS about the local mean at each sample, in the accelerometer unit.
    threshold : float
        The level that separates quiet from excitation, accelerometer unit.
    threshold_source : str
        How it was set (``"user"`` or the quiet-level rule).
    quiet_level : float
        Median running RMS of the quietest blocks, accelerometer unit.
    quiet_spread : float
        1.4826·MAD of the running RMS there, accelerometer unit.
    bursts : tuple of (float, float)
        Start and end, s, of above-threshold stretches too short to be runs.
    overridden : tuple of str
        Labels of runs whose boundaries came from ``overrides``.
    window_s, guard_s, min_duration_s : float
        The options used, s.
    """

    excitation: tuple[Segment, ...]
    quiescent: tuple[Segment, ...]
    time_s: np.ndarray
    running_rms: np.ndarray
    threshold: float
    threshold_source: str
    quiet_level: float
    quiet_spread: float
    bursts: tuple[tuple[float, float], ...]
    overridden: tuple[str, ...]
    window_s: float
    guard_s: float
    min_duration_s: float

    @property
    def segments(self) -> tuple[Segment, ...]:
        """Runs and quiet stretches together, in time order."""
        return tuple(sorted(self.excitation + self.quiescent, key=lambda s: s.start_s))

    def to_dict(self) -> dict:
        """The segmentation as plain JSON types."""
        return {
            "excitation": [s.to_dict() for s in self.excitation],
            "quiescent": [s.to_dict() for s in self.quiescent],
            "threshold": float(self.threshold),
            "threshold_source": self.threshold_source,
            "quiet_level": float(self.quiet_level),
            "quiet_spread": float(self.quiet_spread),
            "bursts": [{"start_s": float(a), "end_s": float(b)} for a, b in self.bursts],
            "overridden": list(self.overridden),
            "window_s": float(self.window_s),
            "guard_s": float(self.guard_s),
            "min_duration_s": float(self.min_duration_s),
            "quiescent_total_s": float(sum(s.duration_s for s in self.quiescent)),
        }


def _time_mask(time_s: np.ndarray, segments) -> np.ndarray:
    mask = np.zeros(time_s.size, dtype=bool)
    for segment in segments:
        mask |= (time_s >= segment.start_s) & (time_s <= segment.end_s)
    return mask


# --------------------------------------------------------------------------- using segments


def segment_mask(time_s, segments: Sequence[Segment]) -> np.ndarray:
    """Boolean mask of the samples inside any of ``segments`` (``start_s <= t <= end_s``).

    Parameters
    ----------
    time_s : array_like
        Sample times, s.
    segments : sequence of Segment

    Returns
    -------
    numpy.ndarray of bool
    """
    try:
        t = np.asarray(time_s, dtype=float)
    except (TypeError, ValueError):
        raise ImucharError("segment_mask: time_s must be numeric") from None
    if t.ndim != 1:
        raise ImucharError(f"segment_mask: time_s must be 1-D, got {t.ndim}-D")
    return _time_mask(t, segments)


@dataclass(frozen=True, eq=False)
class Stitched:
    """The samples of several segments joined end to end (the quiescent stitch).

    Attributes
    ----------
    values : numpy.ndarray or pandas.DataFrame or pandas.Series
        The selected samples, same type as the input (DataFrame index reset).
    time_s : numpy.ndarray
        A continuous time axis, s: each piece is moved so that it starts one
        median step after the previous piece ends, so integrals and spectra
        do not see the minutes-long gaps.
    source_time_s : numpy.ndarray
        The samples' original times, s.
    segment_label : numpy.ndarray of str
        The label of the segment each sample came from.
    """

    values: object
    time_s: np.ndarray
    source_time_s: np.ndarray
    segment_label: np.ndarray


def stitch(values, time_s, segments: Sequence[Segment]) -> Stitched:
    """Join the data of ``segments`` in time order.

    Parameters
    ----------
    values : array_like or pandas.DataFrame or pandas.Series
        Samples (rows aligned with ``time_s``), any unit.
    time_s : array_like
        Sample times, s, increasing.
    segments : sequence of Segment
        Non-overlapping segments, e.g. ``result.quiescent``.

    Returns
    -------
    Stitched
    """
    where = "stitch"
    try:
        t = np.asarray(time_s, dtype=float)
    except (TypeError, ValueError):
        raise ImucharError(f"{where}: time_s must be numeric") from None
    if t.ndim != 1 or t.size < 2:
        raise ImucharError(f"{where}: time_s must be 1-D with at least 2 samples")
    if len(values) != t.size:
        raise ImucharError(f"{where}: values has {len(values)} rows but time_s has {t.size}; pass matching data")
    if np.any(np.diff(t) <= 0):
        raise ImucharError(f"{where}: time_s must increase strictly; sort the samples")
    ordered = sorted(segments, key=lambda s: s.start_s)
    if not ordered:
        raise ImucharError(f"{where}: no segments given; nothing to stitch")
    for a, b in zip(ordered, ordered[1:]):
        if b.start_s <= a.end_s:
            raise ImucharError(f"{where}: segments {a.label!r} and {b.label!r} overlap; a sample would appear twice")
    step = float(np.median(np.diff(t)))
    pieces, times, sources, labels = [], [], [], []
    next_start = None
    for segment in ordered:
        inside = np.flatnonzero((t >= segment.start_s) & (t <= segment.end_s))
        if inside.size == 0:
            continue
        source = t[inside]
        shifted = source if next_start is None else source - source[0] + next_start
        next_start = shifted[-1] + step
        pieces.append(inside)
        times.append(shifted)
        sources.append(source)
        labels.append(np.full(inside.size, segment.label, dtype=object))
    if not pieces:
        raise ImucharError(f"{where}: none of the segments contains a sample of time_s; check their time origin")
    rows = np.concatenate(pieces)
    if isinstance(values, (pd.DataFrame, pd.Series)):
        selected = values.iloc[rows].reset_index(drop=True)
    else:
        selected = np.asarray(values)[rows]
    return Stitched(
        values=selected,
        time_s=np.concatenate(times),
        source_time_s=np.concatenate(sources),
        segment_label=np.concatenate(labels),
    )
