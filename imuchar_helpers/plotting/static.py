"""Figures of the static chapter: the raw and bias-removed series of every axis."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from imuchar_helpers.analysis.windowed import window_means
from imuchar_helpers.plotting.common import envelope, use_report_style
from imuchar_helpers.units import AXES

RAW_COLOR = "#1f77b4"
DEBIASED_COLOR = "#d62728"
CLIPPED_COLOR = "0.85"
#: The spans a static run leaves out of its statistics (motion).
EXCLUDED_COLOR = "#9467bd"


@dataclass(frozen=True)
class StaticLimits:
    """y-limits of a series from its quiet part, where motion would otherwise set them.

    Attributes
    ----------
    low, high : float
        The limits, in the series' unit.
    clipped : numpy.ndarray
        Per envelope point, whether it reaches beyond the limits (motion, drawn clipped).
    full_low, full_high : float
        The whole series' range, which the limits leave out.
    """

    low: float
    high: float
    clipped: np.ndarray
    full_low: float
    full_high: float


def static_limits(lo: np.ndarray, hi: np.ndarray, *, spread: float = 3.0, ratio: float = 3.0, pad: float = 0.15,
                  chunks: int = 200, min_run: int = 3) -> StaticLimits | None:
    """y-limits from the quiet stretches of a min/max envelope, or None when no motion dominates the range.

    The envelope points are taken in about ``chunks`` groups; a group whose range
    (max − min) is at most ``spread`` times the median group's range is quiet (the
    static record's noise; a record is static for most of its length). When the whole
    series spans more than ``ratio`` times the quiet groups' range, motion (a handling
    or a shake at the start) would set the y-limits and flatten the static part, so
    the limits are the quiet range widened by ``pad`` of it on each side, and the
    points beyond them are marked as clipped. Only sustained motion is clipped: unless
    ``min_run`` consecutive points reach beyond the limits, the loud points are isolated
    spikes, which the figure keeps in view (None).

    Parameters
    ----------
    lo, hi : numpy.ndarray
        The envelope's minimum and maximum per point (:func:`imuchar_helpers.plotting.common.envelope`);
        the same array twice for a series drawn sample by sample.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo.size < 2 * 8:
        return None
    group = max(8 if lo is hi or np.array_equal(lo, hi) else 1, lo.size // chunks)
    starts = np.arange(0, lo.size, group)
    group_lo, group_hi = np.minimum.reduceat(lo, starts), np.maximum.reduceat(hi, starts)
    width = group_hi - group_lo
    quiet = width <= spread * float(np.median(width))
    quiet_lo, quiet_hi = float(group_lo[quiet].min()), float(group_hi[quiet].max())
    full_lo, full_hi = float(lo.min()), float(hi.max())
    quiet_range = quiet_hi - quiet_lo
    if full_hi - full_lo <= ratio * quiet_range or quiet_range <= 0:
        return None
    low, high = quiet_lo - pad * quiet_range, quiet_hi + pad * quiet_range
    beyond = (hi > high) | (lo < low)
    if _longest_run(beyond) < min_run:  # isolated spikes, not motion: they stay in view
        return None
    return StaticLimits(low, high, beyond, full_lo, full_hi)


def _longest_run(mask: np.ndarray) -> int:
    """The length of the longest run of True in ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((ends - starts).max()) if starts.size else 0


class _Elapsed:
    """Time since the start in the unit of the axis, evaluated only at the indices drawn (no full-length copy)."""

    def __init__(self, time_s: np.ndarray):
        self.time_s = time_s
        span = float(time_s[-1] - time_s[0])
        self.scale, self.label = ((3600.0, "time since start [h]") if span > 2 * 3600 else
                                  (60.0, "time since start [min]") if span > 600 else (1.0, "time since start [s]"))

    def __getitem__(self, index):
        elapsed = np.asarray(self.time_s[index], dtype=float) - float(self.time_s[0])
        return elapsed / self.scale if self.scale != 1.0 else elapsed

    def __array__(self, dtype=None, copy=None):
        return self[:] if dtype is None else self[:].astype(dtype)


def plot_raw_and_debiased(time_s: np.ndarray, values, *, device: str, sensor: str, unit: str,
                          axes: Sequence[str] | None = None, smooth_s: float = 60.0, max_points: int = 4000,
                          title: str = "", excluded_s: Sequence[tuple[float, float]] = (),
                          biases: Sequence[float] | None = None) -> Figure:
    """Raw and bias-removed series per axis, as min/max envelopes, with a running mean.

    Parameters
    ----------
    time_s : numpy.ndarray
        Sample times, s.
    values : numpy.ndarray or pandas.DataFrame
        (n, k) samples of the sensor's k axes (one to three), in ``unit``; a
        frame's column names are the axis names.
    axes : sequence of str, optional
        The axis names (default: the frame's columns, else x, y, z in order).
    smooth_s : float
        Window of the running mean drawn over the bias-removed series, s: it shows
        drift that the sample-to-sample noise hides.
    excluded_s : sequence of (start, end)
        Spans left out of the statistics (a static run's motion), s from the first sample: shaded and labelled.
    biases : sequence of float, optional
        The bias of each axis as the chapter measured it (of the still part); default the mean of the whole series.

    Returns
    -------
    matplotlib.figure.Figure
        Two columns (raw, bias removed) by one row per axis. Where motion (a handling at
        the start of a short log) would set an axis's y-limits, they come from its static
        part (:func:`static_limits`), the clipped motion is shaded grey and the title
        gives the whole range.
    """
    use_report_style()
    if hasattr(values, "columns"):  # a frame: one column per axis, read one at a time (no copy of the whole block)
        axes = [str(c) for c in values.columns] if axes is None else list(axes)
        columns = [np.asarray(values.iloc[:, i], dtype=float) for i in range(values.shape[1])]
    else:
        values = np.asarray(values, dtype=float).reshape(len(time_s), -1)
        axes = list(AXES[: values.shape[1]]) if axes is None else list(axes)
        columns = [values[:, i] for i in range(values.shape[1])]
    if len(columns) != len(axes):
        raise ValueError(f"plot_raw_and_debiased: {len(columns)} columns but {len(axes)} axis names")
    unit = unit.replace("^2", "²")  # labels read m/s², not m/s^2
    time_s = np.asarray(time_s)
    t = _Elapsed(time_s)
    fig = Figure(figsize=(11, 1.5 + 2.0 * len(axes)), layout="constrained")
    panels = fig.subplots(len(axes), 2, sharex=True, squeeze=False)
    fs = (len(time_s) - 1) / (time_s[-1] - time_s[0])
    smooth_s = min(smooth_s, float(time_s[-1] - time_s[0]) / 10.0)  # a short log's running mean spans a tenth of it
    window = max(1, int(round(smooth_s * fs)))
    for row, (axis, series) in enumerate(zip(axes, columns)):
        bias = float(series.mean()) if biases is None else float(biases[row])
        # The envelope of series − bias is the envelope of series, shifted: subtraction keeps the order.
        tc, raw_lo, raw_hi = envelope(t, series, max_points=max_points)
        limits = static_limits(raw_lo, raw_hi)  # where motion would set the y-limits, the static part's instead
        for col, (color, label) in enumerate(((RAW_COLOR, "raw"), (DEBIASED_COLOR, "bias removed"))):
            ax = panels[row, col]
            lo, hi = (raw_lo, raw_hi) if col == 0 else (raw_lo - bias, raw_hi - bias)
            if raw_lo is raw_hi:
                ax.plot(tc, lo, color=color, lw=0.6, label=label)
            else:
                ax.fill_between(tc, lo, hi, color=color, alpha=0.35, lw=0, label=f"{label} (min/max envelope)")
            if col == 1 and window > 1 and series.size > window:
                # The running mean at the drawn points only, from prefix sums: O(N), not the O(N·window) of a
                # convolution.
                size = series.size - window + 1
                step = max(1, size // max_points)
                starts = np.arange(0, size, step)
                running = window_means(series, starts, window, offset=bias)
                ax.plot(t[starts + window // 2], running, color="black", lw=1.0, label=f"{smooth_s:.3g} s running mean")
            ax.axhline(bias if col == 0 else 0.0, color="black", lw=0.6, ls="--")
            for number, (start, end) in enumerate(excluded_s):
                ax.axvspan(start / t.scale, end / t.scale, color=EXCLUDED_COLOR, alpha=0.2, lw=0, zorder=0,
                           label="left out (moving)" if number == 0 else None)
            ax.set_ylabel(f"{sensor} {axis} [{unit}]")
            note = ""
            if limits is not None:
                shift = 0.0 if col == 0 else bias
                ax.set_ylim(limits.low - shift, limits.high - shift)
                ax.fill_between(tc, 0, 1, where=limits.clipped, transform=ax.get_xaxis_transform(), color=CLIPPED_COLOR,
                                lw=0, zorder=0, step="mid", label="motion beyond the limits (clipped)")
                note = f" (static part; all {limits.full_low - shift:.3g} … {limits.full_high - shift:.3g})"
            if col == 1:
                ax.set_title(f"{axis}: bias {bias:+.5g} {unit} removed{note}")
            else:
                ax.set_title(f"{axis}: raw{note}")
            ax.legend(loc="upper right", fontsize=7)
    for ax in panels[-1]:
        ax.set_xlabel(t.label)
    fig.suptitle(title or f"{device} {sensor}: static record")
    return fig
