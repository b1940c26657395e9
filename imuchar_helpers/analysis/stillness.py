"""Which parts of a record lie still: one detector from the gyro and the accelerometer, in physical units.

A record is cut into short windows (``window_s``, 0.5 s by default, at least 16 samples). A window
**moves** when any of these holds for any device:

* the gyro's window mean is further than ``gyro_rate_deg_s`` from the still bias (any axis): a turn;
* the gyro's spread beyond its white noise exceeds ``gyro_spread_deg_s`` (any axis): a hand's wobble;
* the mean magnitude of specific force is further than ``accel_deviation_m_s2`` from local gravity
  (``gravity_m_s2``): a vehicle accelerating, or free fall;
* the accelerometer's spread beyond its white noise exceeds ``accel_spread_m_s2`` (any axis): a translation;
* the accelerometer's standard deviation exceeds ``accel_vibration_m_s2`` (any axis): vibration at any frequency.

"Spread beyond white noise" is √max(var(x) − (1 + 5/√w)·var(Δx)/2, 0) in a window of w samples: the white part
of a sensor's noise has var(Δx) = 2 var(x) and cancels (the 5/√w takes off five standard errors of that difference), so
the test holds for a noisy part at a high rate as for a quiet one,
while motion (slow next to the sample rate) has var(Δx) ≪ var(x) and stays. The still bias is the median
window mean over the windows that pass the spread and gravity tests (of all windows when none does). The
thresholds are absolute, so a record that moves all the time is not measured against itself; their
defaults are :data:`imuchar_helpers.units.STILLNESS_DEFAULTS`.

Still spans are the runs of still windows, each shortened by one window at an end that meets motion (a
window only partly in motion may pass), and kept when at least ``min_still_s`` long. So a span's ends are
within two windows (1 s by default) of where the motion stopped and started.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import STILLNESS_DEFAULTS

#: A window holds at least this many samples.
MIN_WINDOW_SAMPLES = 16
#: A static run warns when at least this share of its windows moves (and at least two of them do).
MOTION_SHARE = 0.01
#: The spread beyond white noise is taken net of this many of its own standard errors: for white noise of
#: variance σ², var(x) − var(Δx)/2 over w samples scatters by σ²/√w (measured), so a noisy part does not pass for
#: motion.
EXCESS_Z = 5.0
#: Windows processed at once (bounds the temporaries on a long record).
_CHUNK_WINDOWS = 1 << 12


@dataclass(frozen=True)
class StillThresholds:
    """The still detector's thresholds (see the module); every field in the unit its name says."""

    window_s: float = STILLNESS_DEFAULTS["window_s"]
    gyro_rate_deg_s: float = STILLNESS_DEFAULTS["gyro_rate_deg_s"]
    gyro_spread_deg_s: float = STILLNESS_DEFAULTS["gyro_spread_deg_s"]
    accel_deviation_m_s2: float = STILLNESS_DEFAULTS["accel_deviation_m_s2"]
    accel_spread_m_s2: float = STILLNESS_DEFAULTS["accel_spread_m_s2"]
    accel_vibration_m_s2: float = STILLNESS_DEFAULTS["accel_vibration_m_s2"]
    gravity_m_s2: float = STILLNESS_DEFAULTS["gravity_m_s2"]
    min_still_s: float = STILLNESS_DEFAULTS["min_still_s"]

    @classmethod
    def from_overrides(cls, *tables: dict) -> "StillThresholds":
        """The defaults with each of ``tables`` applied in turn (a layout's, then a manifest's: the last wins)."""
        values = dict(STILLNESS_DEFAULTS)
        for table in tables:
            values.update(table or {})
        unknown = set(values) - set(STILLNESS_DEFAULTS)
        if unknown:
            raise ImucharError(f"unknown stillness threshold(s) {', '.join(sorted(unknown))}; "
                               f"valid keys are {', '.join(STILLNESS_DEFAULTS)}")
        return cls(**{k: float(v) for k, v in values.items()})


@dataclass(frozen=True)
class Stillness:
    """Where a record lies still.

    Attributes
    ----------
    window_samples : int
        Samples per window.
    moving : numpy.ndarray
        Per window, whether any device moved in it.
    window_start_s, window_end_s : numpy.ndarray
        Each window's first and last sample time, s from the record's first sample.
    window_duration_s : numpy.ndarray
        Each window's samples over the rate, s.
    spans_s : tuple of (float, float)
        The still spans, s from the record's first sample (see the module).
    duration_s : float
        The record's length, s.
    largest_rate_deg_s : float
        The largest |window mean − still bias| of any gyro axis, deg/s (0 without a gyro).
    largest_accel_deviation_m_s2 : float
        The largest | mean |f| − gravity | of any window, m/s² (0 without a three-axis accelerometer).
    largest_accel_spread_m_s2 : float
        The largest window standard deviation of any accelerometer axis, m/s².
    reasons : dict
        How many windows each test flagged (``{"gyro rate": n, ...}``).
    thresholds : StillThresholds
    """

    window_samples: int
    moving: np.ndarray
    window_start_s: np.ndarray
    window_end_s: np.ndarray
    window_duration_s: np.ndarray
    spans_s: tuple[tuple[float, float], ...]
    duration_s: float
    largest_rate_deg_s: float
    largest_accel_deviation_m_s2: float
    largest_accel_spread_m_s2: float
    reasons: dict = field(default_factory=dict)
    thresholds: StillThresholds = StillThresholds()

    @property
    def window_s(self) -> float:
        """The length of one window, s (0 without windows)."""
        return float(self.window_duration_s[0]) if self.moving.size else 0.0

    @property
    def moving_s(self) -> float:
        """Seconds of the record in moving windows."""
        return float(np.sum(self.window_duration_s[self.moving])) if self.moving.size else 0.0

    @property
    def still_s(self) -> float:
        """Seconds in the still spans."""
        return float(sum(b - a for a, b in self.spans_s))

    @property
    def moves(self) -> bool:
        """Whether the record moves enough to warn about (two windows and ``MOTION_SHARE`` of them at least)."""
        count = int(self.moving.sum())
        return count >= 2 and count >= MOTION_SHARE * self.moving.size

    @property
    def longest_span_s(self) -> tuple[float, float] | None:
        """The longest still span (start, end), s, or None without one."""
        return max(self.spans_s, key=lambda s: s[1] - s[0]) if self.spans_s else None

    def moving_spans_s(self) -> list[tuple[float, float]]:
        """The runs of moving windows, s from the record's first sample."""
        return _runs(self.moving, self.window_start_s, self.window_end_s)

    def to_dict(self) -> dict:
        """The stillness result as plain JSON types."""
        return {"moving_s": self.moving_s, "still_s": self.still_s, "duration_s": self.duration_s,
                "still_spans_s": [[a, b] for a, b in self.spans_s],
                "largest_rate_deg_s": self.largest_rate_deg_s,
                "largest_accel_deviation_m_s2": self.largest_accel_deviation_m_s2,
                "largest_accel_spread_m_s2": self.largest_accel_spread_m_s2,
                "windows_flagged": dict(self.reasons), "window_s": self.window_s,
                "thresholds": dict(vars(self.thresholds))}


def _runs(flags: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> list[tuple[float, float]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(np.int8), [0]])))
    return [(float(starts[a]), float(ends[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def _window_stats(x: np.ndarray, w: int, n: int):
    """Per window of ``w`` samples (the last takes the remainder): mean, std and spread beyond white noise."""
    means, stds, excess = np.empty(n), np.empty(n), np.empty(n)
    full = n - 1
    for s in range(0, full, _CHUNK_WINDOWS):
        e = min(s + _CHUNK_WINDOWS, full)
        block = np.asarray(x[s * w:e * w], dtype=float).reshape(e - s, w)
        means[s:e] = block.mean(axis=1)
        var = block.var(axis=1)
        noise = np.diff(block, axis=1).var(axis=1) / 2.0
        stds[s:e] = np.sqrt(var)
        excess[s:e] = np.sqrt(np.maximum(var - noise * (1.0 + EXCESS_Z / np.sqrt(w)), 0.0))
    tail = np.asarray(x[full * w:], dtype=float)
    means[-1], stds[-1] = tail.mean(), tail.std()
    noise = np.diff(tail).var() / 2.0 if tail.size > 2 else 0.0
    excess[-1] = np.sqrt(max(tail.var() - noise * (1.0 + EXCESS_Z / np.sqrt(max(tail.size, 1))), 0.0))
    return means, stds, excess


def detect_stillness(time_s: np.ndarray, devices: dict, sample_rate_hz: float, *,
                     thresholds: StillThresholds = StillThresholds()) -> Stillness:
    """Find where a record lies still (see the module).

    Parameters
    ----------
    time_s : numpy.ndarray
        Sample times, s.
    devices : dict
        ``{device: {"gyro": [axis arrays, deg/s], "accel": [axis arrays, m/s²]}}``; either sensor may be absent.
    sample_rate_hz : float
    thresholds : StillThresholds

    >>> fs = 100.0; t = np.arange(6000) / fs; rng = np.random.default_rng(1)
    >>> gz = 0.05 * rng.standard_normal(t.size) + 30.0 * ((t >= 20) & (t < 30))
    >>> s = detect_stillness(t, {"imu": {"gyro": [gz]}}, fs)
    >>> s.spans_s, s.moving_s, s.moves, round(s.largest_rate_deg_s)
    (((0.0, 19.49), (30.5, 59.99)), 10.0, True, 30)
    """
    th = thresholds
    n_samples = int(np.asarray(time_s).size)
    w = max(int(round(th.window_s * sample_rate_hz)), MIN_WINDOW_SAMPLES)
    n = max(n_samples // w, 1)
    t = np.asarray(time_s, dtype=float)
    t0 = float(t[0]) if n_samples else 0.0
    starts = t[np.arange(n) * w] - t0
    ends = np.append(t[np.arange(1, n) * w - 1], t[-1]) - t0
    moving = np.zeros(n, dtype=bool)
    reasons = {"gyro rate": 0, "gyro spread": 0, "gravity": 0, "accel spread": 0, "accel vibration": 0}
    largest_rate = largest_dev = largest_spread = 0.0
    for sensors in devices.values():
        flags, rate, dev, spread = _device_flags(sensors, w, n, n_samples, th)
        if spread is not None:
            largest_spread = max(largest_spread, spread)
        if dev is not None:
            largest_dev = max(largest_dev, dev)
        if rate is not None:
            largest_rate = max(largest_rate, rate)
        for name, flag in flags.items():
            reasons[name] += int(flag.sum())
            moving |= flag
    spans = _still_spans(~moving, starts, ends, th.min_still_s)
    durations = np.full(n, w / sample_rate_hz)
    durations[-1] = (n_samples - (n - 1) * w) / sample_rate_hz
    return Stillness(window_samples=w, moving=moving, window_start_s=starts, window_end_s=ends,
                     window_duration_s=durations, spans_s=tuple(spans),
                     duration_s=float(t[-1] - t0) if n_samples else 0.0, largest_rate_deg_s=largest_rate,
                     largest_accel_deviation_m_s2=largest_dev, largest_accel_spread_m_s2=largest_spread,
                     reasons={k: v for k, v in reasons.items() if v}, thresholds=th)


def _device_flags(sensors: dict, w: int, n: int, n_samples: int, th: StillThresholds):
    """One device's moving windows per test, and its largest rate, gravity deviation and accelerometer spread.

    The three largest values are None where the device lacks the sensor (the gravity deviation also without
    a three-axis accelerometer).
    """
    flags = {}
    largest_rate = largest_dev = largest_spread = None
    gyro = [_window_stats(x, w, n) for x in sensors.get("gyro", [])]
    accel = [_window_stats(x, w, n) for x in sensors.get("accel", [])]
    quiet = np.ones(n, dtype=bool)
    if gyro:
        flags["gyro spread"] = np.any([e > th.gyro_spread_deg_s for _, _, e in gyro], axis=0)
        quiet &= ~flags["gyro spread"]
    if accel:
        flags["accel spread"] = np.any([e > th.accel_spread_m_s2 for _, _, e in accel], axis=0)
        flags["accel vibration"] = np.any([s > th.accel_vibration_m_s2 for _, s, _ in accel], axis=0)
        largest_spread = float(max(s.max() for _, s, _ in accel))
        if len(accel) == 3:
            deviation = np.abs(_mean_magnitude(sensors["accel"], w, n, n_samples) - th.gravity_m_s2)
            flags["gravity"] = deviation > th.accel_deviation_m_s2
            largest_dev = float(deviation.max())
        quiet &= ~flags["accel spread"] & ~flags["accel vibration"] & ~flags.get("gravity", np.zeros(n, dtype=bool))
    if gyro:
        means = np.column_stack([m for m, _, _ in gyro])
        bias = np.median(means[quiet] if quiet.any() else means, axis=0)
        rate = np.abs(means - bias)
        flags["gyro rate"] = np.any(rate > th.gyro_rate_deg_s, axis=1)
        largest_rate = float(rate.max())
    return flags, largest_rate, largest_dev, largest_spread


def _mean_magnitude(axes: list, w: int, n: int, n_samples: int) -> np.ndarray:
    """The mean magnitude of the specific force |f| per window, from the samples of the three axes."""
    magnitude = np.empty(n)
    for s in range(0, n, _CHUNK_WINDOWS):
        e = min(s + _CHUNK_WINDOWS, n)
        lo, hi = s * w, (e * w if e < n else n_samples)
        norm = np.sqrt(sum(np.asarray(x[lo:hi], dtype=float) ** 2 for x in axes))
        edges = np.arange(s, e) * w - lo
        magnitude[s:e] = np.add.reduceat(norm, edges) / np.diff(np.append(edges, norm.size))
    return magnitude


def _still_spans(still: np.ndarray, starts: np.ndarray, ends: np.ndarray, min_still_s: float) -> list:
    """The runs of still windows, less one guard window where they meet motion, at least ``min_still_s`` long."""
    n = still.size
    spans = []
    for a, b in _runs(still, np.arange(n), np.arange(n)):
        a, b = int(a), int(b)
        if a > 0:
            a += 1  # one window of guard where the span meets motion
        if b < n - 1:
            b -= 1
        if b >= a:
            start, end = float(starts[a]), float(ends[b])
            if end - start >= min_still_s:
                spans.append((start, end))
    return spans


def spans_text(spans) -> str:
    """``"0.0–20.0 s, 30.0–60.0 s"``."""
    return ", ".join(f"{a:.1f}–{b:.1f} s" for a, b in spans) or "none"


def motion_message(still: Stillness, *, source: str, hint: str = "") -> str | None:
    """The warning of a static run that moves, with its evidence; None when it does not move.

    ``hint`` ends the line (what the run does about it); by default, how to cut the record.
    """
    if not still.moves:
        return None
    th = still.thresholds
    why = ", ".join(f"{name} in {count}" for name, count in still.reasons.items())
    moving = still.moving_spans_s()
    evidence = [f"largest rate {still.largest_rate_deg_s:.3g} deg/s from the still bias"]
    if "gravity" in th_keys(still):
        evidence.append(f"largest |specific force| deviation {still.largest_accel_deviation_m_s2:.3g} m/s^2 "
                        f"from gravity ({th.gravity_m_s2:g} m/s^2)")
    if still.largest_accel_spread_m_s2:
        evidence.append(f"largest accelerometer spread {still.largest_accel_spread_m_s2:.3g} m/s^2")
    hint = hint or 'set still = "auto" in the run to analyse only the still spans, or still = [[start_s, end_s], ...]'
    return (f"{source}: the record moves in {still.moving_s:.1f} of {still.duration_s:.1f} s "
            f"({still.moving_s / max(still.duration_s, 1e-12):.0%}; the first from {moving[0][0]:.1f} s) of this "
            f"static run: {', '.join(evidence)} (windows of {still.window_s:.2g} s flagged by {why}; thresholds "
            f"{th.gyro_rate_deg_s:g} deg/s rate, {th.gyro_spread_deg_s:g} deg/s gyro spread, "
            f"{th.accel_deviation_m_s2:g} m/s^2 from gravity, {th.accel_spread_m_s2:g} m/s^2 accelerometer spread, "
            f"{th.accel_vibration_m_s2:g} m/s^2 vibration); still spans: {spans_text(still.spans_s)}; {hint}")


def th_keys(still: Stillness) -> set[str]:
    """The tests the record's sensors allowed (``"gravity"`` needs a three-axis accelerometer)."""
    return set(still.reasons) | ({"gravity"} if still.largest_accel_deviation_m_s2 else set())
