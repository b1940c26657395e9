"""Find vibration runs and quiescent stretches from the data, not from row numbers.

Hard-coded row ranges, a common way of cutting vibration files into runs,
fit one file only. Here the runs are found from the energy of the
accelerometer on the vibrated axis:

1. **Running RMS.** For every sample, the RMS about the local mean of the
   samples within ``±window_s/2`` (a running standard deviation on the real,
   jittered time axis). Removing the window mean rather than the record mean
   keeps slow drifts and DC shifts (a re-seated fixture, gravity leaking into
   the axis) from registering as excitation.
2. **Threshold from the quiet level.** The record is cut into blocks of
   ``min_duration_s`` (at least two windows); the quietest fifth of them (lowest median running
   RMS, at least one block) stand for the quiet state. With ``m`` their median
   running RMS and ``s = 1.4826·MAD`` its robust spread, the threshold is
   ``m + k_mad·s`` (default k_mad = 5), but at least ``1.2·m`` so that a
   quantized, nearly constant quiet signal does not put it at the noise floor.
3. **Runs.** Stretches above the threshold closer than ``merge_gap_s`` are
   joined (a sweep can dip through a notch of the sensor's response); those
   shorter than ``min_duration_s`` are not runs but *bursts* (start-up knocks).
4. **Edges.** Each run edge is refined to the sample where a two-variance
   Gaussian change-point model fits best within ±5 windows of the threshold
   crossing (maximum likelihood split; Hinkley 1970), instead of up to half a
   window early. On 20 Hz data with a run std 3× the quiet std, edges land
   within 0.75 s of the truth (median 0.2 s); at 2× the worst case is ~1.5 s,
   the statistical limit of so little contrast.
5. **Quiescent stretches.** Everything else, minus a guard band of
   ``guard_s`` on both sides of every run and burst (settling, ramps), in
   pieces of at least ``min_quiet_s``.

All steps work on time differences, so shifting ``time_s`` by a constant
shifts every boundary by the same amount.

References
----------
.. [1] D. V. Hinkley, "Inference about the change-point in a sequence of
   random variables", Biometrika 57(1), 1970, pp. 1-17.
.. [2] P. J. Rousseeuw and C. Croux, "Alternatives to the median absolute
   deviation", J. Am. Stat. Assoc. 88(424), 1993 (MAD scale factor 1.4826).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.windowed import group_medians
from imuchar_helpers.errors import ImucharError

EXCITATION = "excitation"
QUIESCENT = "quiescent"
_MAD_TO_SIGMA = 1.4826
_QUIET_BLOCK_FRACTION = 0.2
_MIN_THRESHOLD_RATIO = 1.2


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


# --------------------------------------------------------------------------- validation


def _signal_and_time(accel, time_s, where: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        x = np.asarray(accel, dtype=float)
        t = np.asarray(time_s, dtype=float)
    except (TypeError, ValueError):
        raise ImucharError(f"{where}: accel and time_s must be numeric 1-D arrays") from None
    if x.ndim != 1 or t.ndim != 1:
        raise ImucharError(f"{where}: accel and time_s must be 1-D (got {x.ndim}-D and {t.ndim}-D); pass one axis")
    if x.size != t.size:
        raise ImucharError(f"{where}: accel has {x.size} samples but time_s has {t.size}; pass matching arrays")
    if x.size < 3:
        raise ImucharError(f"{where}: the record holds {x.size} samples; segmentation needs more")
    if not np.all(np.isfinite(t)):
        raise ImucharError(f"{where}: time_s contains NaN or infinite values; repair the time column")
    bad = ~np.isfinite(x)
    if bad.any():
        raise ImucharError(f"{where}: accel is NaN or infinite at t = {t[bad][0]:.6g} s; drop or fill those samples")
    steps = np.diff(t)
    if np.any(steps <= 0):
        at = t[1:][steps <= 0][0]
        raise ImucharError(
            f"{where}: time_s does not increase at t = {at:.6g} s; sort the samples and drop duplicate times"
        )
    return x, t


def _time_mask(time_s: np.ndarray, segments) -> np.ndarray:
    mask = np.zeros(time_s.size, dtype=bool)
    for segment in segments:
        mask |= (time_s >= segment.start_s) & (time_s <= segment.end_s)
    return mask


# --------------------------------------------------------------------------- the steps


def running_rms(accel, time_s, *, window_s: float = 2.0) -> np.ndarray:
    """RMS about the local mean within ``±window_s/2`` of each sample, in the unit of ``accel``.

    Works on the real time axis (jittered steps are fine); windows at the
    record ends are one-sided.
    """
    x, t = _signal_and_time(accel, time_s, "running_rms")
    return _running_rms(x, t, _window(window_s, t, "running_rms"))


def _window(window_s, t: np.ndarray, where: str) -> float:
    window_s = float(window_s)
    step = float(np.median(np.diff(t)))
    if not np.isfinite(window_s) or window_s < 2 * step:
        raise ImucharError(
            f"{where}: window_s={window_s} s holds fewer than 2 samples at the median step {step:.4g} s; lengthen it"
        )
    return window_s


def _running_rms(x: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    # Relative slack so that a step landing exactly on the window edge is
    # counted the same way whatever the time origin's rounding.
    half = 0.5 * window_s * (1.0 + 1e-9)
    dev = x - np.median(x)  # reduces cancellation in the running sums
    s1 = np.concatenate([[0.0], np.cumsum(dev)])
    s2 = np.concatenate([[0.0], np.cumsum(dev * dev)])
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right")
    count = hi - lo
    mean = (s1[hi] - s1[lo]) / count
    variance = (s2[hi] - s2[lo]) / count - mean * mean
    return np.sqrt(np.maximum(variance, 0.0))


def _quiet_level(rms: np.ndarray, t: np.ndarray, block_s: float) -> tuple[float, float]:
    block = np.floor((t - t[0]) / block_s).astype(int)
    n_blocks = int(block[-1]) + 1
    # t increases, so the block labels are sorted: one slice per block (O(N log N)), not one full mask per block (O(N²)).
    medians = group_medians(rms, block, n_blocks)
    n_quiet = max(1, int(np.ceil(_QUIET_BLOCK_FRACTION * np.isfinite(medians).sum())))
    quietest = np.argsort(medians, kind="stable")[:n_quiet]
    reference = rms[np.isin(block, quietest)]
    level = float(np.median(reference))
    spread = float(_MAD_TO_SIGMA * np.median(np.abs(reference - level)))
    return level, spread


def _runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample of each run of True."""
    padded = np.concatenate([[False], mask, [False]])
    change = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(change[::2], change[1::2])]


def _merge(intervals: list[tuple[int, int]], t: np.ndarray, gap_s: float) -> list[tuple[int, int]]:
    merged: list[tuple[int, int]] = []
    for first, last in intervals:
        if merged and t[first] - t[merged[-1][1]] <= gap_s:
            merged[-1] = (merged[-1][0], last)
        else:
            merged.append((first, last))
    return merged


def _change_point(x: np.ndarray, lo: int, hi: int, min_side: int = 3) -> int | None:
    """Index k in (lo, hi) that best splits x[lo:hi] into two Gaussians of different variance."""
    piece = x[lo:hi]
    m = piece.size
    if m < 2 * min_side + 1:
        return None
    c1 = np.concatenate([[0.0], np.cumsum(piece)])
    c2 = np.concatenate([[0.0], np.cumsum(piece * piece)])
    k = np.arange(min_side, m - min_side + 1)
    left_var = c2[k] / k - (c1[k] / k) ** 2
    right_n = m - k
    right_var = (c2[m] - c2[k]) / right_n - ((c1[m] - c1[k]) / right_n) ** 2
    floor = 1e-12 * max(float(np.var(piece)), 1e-300)
    cost = k * np.log(np.maximum(left_var, floor)) + right_n * np.log(np.maximum(right_var, floor))
    return lo + int(k[np.argmin(cost)])


def _refine(x: np.ndarray, t: np.ndarray, runs: list[tuple[int, int]], window_s: float) -> list[tuple[int, int]]:
    # ±5 windows: enough data on each side to tell two variances apart, and
    # runs are far longer than that
    reach = 5.0 * window_s
    dev = x - np.median(x)
    refined = []
    for i, (first, last) in enumerate(runs):
        prev_last = runs[i - 1][1] if i else -1
        next_first = runs[i + 1][0] if i + 1 < len(runs) else t.size
        middle = (first + last) // 2
        # start edge: search from halfway back to the previous run up to the run's middle
        lo = max(np.searchsorted(t, t[first] - reach), (prev_last + first) // 2 + 1)
        hi = min(np.searchsorted(t, t[first] + reach, side="right"), middle)
        start = _change_point(dev, int(lo), int(hi))
        lo = max(np.searchsorted(t, t[last] - reach), middle)
        hi = min(np.searchsorted(t, t[last] + reach, side="right"), (last + next_first) // 2 + 1)
        end = _change_point(dev, int(lo), int(hi))
        new_first = first if start is None else start
        new_last = last if end is None else end - 1
        refined.append((new_first, new_last) if new_last > new_first else (first, last))
    return refined


def _parse_overrides(overrides, t: np.ndarray, where: str) -> list[Segment]:
    parsed = []
    for position, item in enumerate(overrides):
        if not isinstance(item, Mapping):
            raise ImucharError(f"{where}: override #{position + 1} is not a mapping; give {{label, start_s, end_s}}")
        missing = [key for key in ("label", "start_s", "end_s") if key not in item]
        if missing:
            raise ImucharError(f"{where}: override #{position + 1} lacks {missing}; give label, start_s and end_s")
        label = str(item["label"])
        try:
            start, end = float(item["start_s"]), float(item["end_s"])
        except (TypeError, ValueError):
            raise ImucharError(f"{where}: override {label!r} has non-numeric start_s/end_s; give seconds") from None
        if not (np.isfinite(start) and np.isfinite(end)) or start >= end:
            raise ImucharError(f"{where}: override {label!r} has start_s={start} >= end_s={end}; swap or fix them")
        if end < t[0] or start > t[-1]:
            raise ImucharError(
                f"{where}: override {label!r} ({start}-{end} s) lies outside the record ({t[0]:.6g}-{t[-1]:.6g} s); "
                "check the time origin of the manifest"
            )
        parsed.append(Segment(max(start, float(t[0])), min(end, float(t[-1])), label, EXCITATION))
    parsed.sort(key=lambda s: s.start_s)
    for a, b in zip(parsed, parsed[1:]):
        if b.start_s <= a.end_s:
            raise ImucharError(f"{where}: overrides {a.label!r} and {b.label!r} overlap; fix their boundaries")
    return parsed


def _quiet_segments(t: np.ndarray, busy: list[tuple[float, float]], guard_s: float, min_quiet_s: float):
    blocked = np.zeros(t.size, dtype=bool)
    for start, end in busy:
        blocked |= (t >= start - guard_s) & (t <= end + guard_s)
    quiet = []
    for first, last in _runs_of(~blocked):
        if t[last] - t[first] >= min_quiet_s:
            quiet.append((float(t[first]), float(t[last])))
    return [Segment(a, b, f"quiescent {i + 1}", QUIESCENT) for i, (a, b) in enumerate(quiet)]


def find_segments(
    accel,
    time_s,
    *,
    window_s: float = 2.0,
    threshold: float | None = None,
    min_duration_s: float = 30.0,
    levels: Sequence[str] | None = None,
    overrides: Sequence[Mapping] | None = None,
    k_mad: float = 5.0,
    merge_gap_s: float = 10.0,
    guard_s: float = 10.0,
    min_quiet_s: float = 10.0,
) -> SegmentationResult:
    """Excitation runs and quiescent stretches of a vibration record.

    See the module docstring for the method.

    Parameters
    ----------
    accel : array_like
        Accelerometer on the vibrated axis (any unit: m/s², g), 1-D.
    time_s : array_like
        Sample times, s, strictly increasing (jitter is fine).
    window_s : float, default 2.0
        Running-RMS window, s.
    threshold : float, optional
        Running-RMS level separating quiet from excitation, unit of ``accel``;
        default from the quiet level (module docstring, step 2).
    min_duration_s : float, default 30
        Shortest run, s; also the block length for the quiet-level estimate.
    levels : sequence of str, optional
        Names of the runs in time order (e.g. ``["1/8 g_rms", "1/4 g_rms",
        "1/2 g_rms"]``); their number must match the runs found. Default
        ``"run 1"``, ``"run 2"``...
    overrides : sequence of mapping, optional
        ``{"label", "start_s", "end_s"}`` runs, s, from the run manifest. Each
        replaces every detected run it overlaps in time (or is added if it
        overlaps none) and keeps its own label; the other runs keep theirs.
    k_mad : float, default 5
        Threshold in robust standard deviations above the quiet level.
    merge_gap_s : float, default 10
        Above-threshold stretches closer than this are one run, s.
    guard_s : float, default 10
        Band dropped from the quiescent stretches on both sides of every run
        and burst, s.
    min_quiet_s : float, default 10
        Shortest quiescent stretch kept, s.

    Returns
    -------
    SegmentationResult

    Raises
    ------
    ImucharError
        For bad input, bad overrides, or when ``levels`` and the runs found
        differ in number.
    """
    where = "find_segments"
    x, t = _signal_and_time(accel, time_s, where)
    window_s = _window(window_s, t, where)
    for name, value in (("min_duration_s", min_duration_s), ("merge_gap_s", merge_gap_s),
                        ("guard_s", guard_s), ("min_quiet_s", min_quiet_s), ("k_mad", k_mad)):
        if not np.isfinite(float(value)) or float(value) < 0:
            raise ImucharError(f"{where}: {name}={value} must be a non-negative number")
    with progress.step("segmentation: running RMS and quiet level", samples=x.size):
        rms = _running_rms(x, t, window_s)
        quiet_level, quiet_spread = _quiet_level(rms, t, max(float(min_duration_s), 2.0 * window_s))
    if threshold is None:
        level = max(quiet_level + float(k_mad) * quiet_spread, _MIN_THRESHOLD_RATIO * quiet_level)
        if level <= 0.0:
            # a perfectly constant quiet signal: anything that moves is excitation
            positive = rms[rms > 0]
            level = 0.5 * float(positive.min()) if positive.size else np.inf
        source = f"quiet level + {float(k_mad):g}·(1.4826·MAD), at least {_MIN_THRESHOLD_RATIO:g}× the quiet level"
    else:
        level = float(threshold)
        if not np.isfinite(level) or level <= 0:
            raise ImucharError(f"{where}: threshold={threshold} must be a positive running-RMS level")
        source = "user"

    above = _merge(_runs_of(rms > level), t, float(merge_gap_s))
    long_enough = [(a, b) for a, b in above if t[b] - t[a] >= float(min_duration_s)]
    bursts = [(float(t[a]), float(t[b])) for a, b in above if t[b] - t[a] < float(min_duration_s)]
    runs = _refine(x, t, long_enough, window_s)
    detected = [(float(t[a]), float(t[b])) for a, b in runs]

    override_segments = _parse_overrides(overrides or [], t, where)
    kept = [
        (a, b) for a, b in detected
        if not any(o.start_s <= b and a <= o.end_s for o in override_segments)
    ]
    final: list[tuple[float, float, str | None]] = [(a, b, None) for a, b in kept]
    final += [(o.start_s, o.end_s, o.label) for o in override_segments]
    final.sort(key=lambda item: item[0])

    if levels is not None:
        levels = [str(name) for name in levels]
        if len(levels) != len(final):
            raise ImucharError(
                f"{where}: found {len(final)} excitation runs but levels names {len(levels)} ({levels}); "
                "set `levels` to match, or give boundary overrides in the run manifest"
            )
    excitation = tuple(
        Segment(a, b, label if label is not None else (levels[i] if levels is not None else f"run {i + 1}"), EXCITATION)
        for i, (a, b, label) in enumerate(final)
    )
    busy = [(float(t[a]), float(t[b])) for a, b in above] + [(s.start_s, s.end_s) for s in excitation]
    quiescent = tuple(_quiet_segments(t, busy, float(guard_s), float(min_quiet_s)))
    return SegmentationResult(
        excitation=excitation,
        quiescent=quiescent,
        time_s=t,
        running_rms=rms,
        threshold=float(level),
        threshold_source=source,
        quiet_level=quiet_level,
        quiet_spread=quiet_spread,
        bursts=tuple(bursts),
        overridden=tuple(o.label for o in override_segments),
        window_s=window_s,
        guard_s=float(guard_s),
        min_duration_s=float(min_duration_s),
    )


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
