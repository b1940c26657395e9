"""Finding the runs and quiet stretches of a record: the steps of the package docstring, and :func:`find_segments`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.segmentation.segments import EXCITATION, QUIESCENT, Segment, SegmentationResult
from imuchar_helpers.analysis.windowed import group_medians
from imuchar_helpers.errors import ImucharError

__all__ = ["find_segments", "running_rms"]

_MAD_TO_SIGMA = 1.4826
_QUIET_BLOCK_FRACTION = 0.2
_MIN_THRESHOLD_RATIO = 1.2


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
    # t increases, so the block labels are sorted: one slice per block (O(N log N)), not one full mask per block
    # (O(N²)).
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
    level, source = _threshold_level(rms, quiet_level, quiet_spread, threshold, k_mad, where)

    above = _merge(_runs_of(rms > level), t, float(merge_gap_s))
    long_enough = [(a, b) for a, b in above if t[b] - t[a] >= float(min_duration_s)]
    bursts = [(float(t[a]), float(t[b])) for a, b in above if t[b] - t[a] < float(min_duration_s)]
    runs = _refine(x, t, long_enough, window_s)
    detected = [(float(t[a]), float(t[b])) for a, b in runs]

    override_segments = _parse_overrides(overrides or [], t, where)
    excitation = _label_runs(detected, override_segments, levels, where)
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


def _threshold_level(rms: np.ndarray, quiet_level: float, quiet_spread: float, threshold, k_mad,
                     where: str) -> tuple[float, str]:
    """The running-RMS level that separates quiet from excitation, and how it was set (step 2 of the module)."""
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
    return level, source


def _label_runs(detected: list[tuple[float, float]], override_segments: list[Segment], levels,
                where: str) -> tuple[Segment, ...]:
    """The runs found, each replaced by the overrides it overlaps, in time order and named by ``levels``."""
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
    return tuple(
        Segment(a, b, label if label is not None else (levels[i] if levels is not None else f"run {i + 1}"), EXCITATION)
        for i, (a, b, label) in enumerate(final)
    )
