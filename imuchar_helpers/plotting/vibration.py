"""Figures for the vibration chapters, with units, for any axes the devices carry.

Every function returns a :class:`matplotlib.figure.Figure` and draws nothing
on screen (Agg backend, set by :mod:`imuchar_helpers.plotting.common`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.plotting.common import device_color, envelope, use_report_style
from imuchar_helpers.units import AXES

_RUN_COLORS = ["#ff7f0e", "#e377c2", "#8c564b", "#bcbd22", "#17becf", "#7f7f7f"]
_QUIET_COLOR = "#2ca02c"
_DASHES = ["-", "--", ":", "-."]


def require_items(mapping, name: str, where: str) -> None:
    """Raise unless ``mapping`` is a non-empty mapping (``name`` and ``where`` name it in the message)."""
    if not isinstance(mapping, Mapping) or not mapping:
        raise ImucharError(f"{where}: {name} must be a non-empty mapping of label to data")


def _curve_styles(names: Sequence[str]) -> list[tuple[str, str]]:
    """(colour, line style) per curve: the device colour from the first word of
    the name, lighter and with another dash for each further curve of that device.
    """
    seen: dict[str, int] = {}
    styles = []
    for name in names:
        device = str(name).split()[0] if str(name).split() else str(name)
        repeat = seen.get(device, 0)
        seen[device] = repeat + 1
        base = np.array(mcolors.to_rgb(device_color(device, len(seen) - 1)))
        shade = base + (1.0 - base) * min(0.55, 0.28 * repeat)
        styles.append((mcolors.to_hex(shade), _DASHES[repeat % len(_DASHES)]))
    return styles


def _draw_envelope(ax, time_s, values, color, label, max_points=4000, linewidth=0.6):
    t, lo, hi = envelope(np.asarray(time_s, float), np.asarray(values, float), max_points)
    if lo is hi:
        ax.plot(t, lo, color=color, lw=linewidth, label=label)
    else:
        ax.fill_between(t, lo, hi, color=color, alpha=0.55, lw=0, label=label)


def plot_segments(time_s, accel, segmentation, *, unit: str, title: str | None = None):
    """The whole record with runs and quiescent stretches shaded.

    Parameters
    ----------
    time_s : array_like
        Sample times, s.
    accel : array_like
        Accelerometer on the vibrated axis, in ``unit``.
    segmentation : SegmentationResult
        From :func:`imuchar_helpers.analysis.segmentation.find_segments` on the same data.
    unit : str
        Accelerometer unit for the axis labels (``"m/s²"``, ``"g"``).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Top: the signal (min/max envelope) with runs (coloured, labelled) and
        quiescent stretches (green) shaded, bursts hatched in red. Bottom: the
        running RMS and the threshold, log scale.
    """
    use_report_style()
    time_s = np.asarray(time_s, float)
    accel = np.asarray(accel, float)
    fig, (ax_signal, ax_rms) = plt.subplots(
        2, 1, sharex=True, figsize=(11, 6.5), gridspec_kw={"height_ratios": [3, 2]}
    )
    _draw_envelope(ax_signal, time_s, accel, "#404040", "accelerometer")
    _draw_envelope(ax_rms, segmentation.time_s, segmentation.running_rms, "#1f77b4", "running RMS")
    for i, segment in enumerate(segmentation.excitation):
        color = _RUN_COLORS[i % len(_RUN_COLORS)]
        for ax in (ax_signal, ax_rms):
            ax.axvspan(segment.start_s, segment.end_s, color=color, alpha=0.18, lw=0)
        ax_signal.text(
            0.5 * (segment.start_s + segment.end_s), 1.01, f"{segment.label}\n{segment.duration_s:.0f} s",
            transform=ax_signal.get_xaxis_transform(), ha="center", va="bottom", fontsize=9, color=color,
            fontweight="bold",
        )
    for segment in segmentation.quiescent:
        for ax in (ax_signal, ax_rms):
            ax.axvspan(segment.start_s, segment.end_s, color=_QUIET_COLOR, alpha=0.12, lw=0)
    for start, end in segmentation.bursts:
        ax_signal.axvspan(start, end, facecolor="none", edgecolor="#d62728", hatch="///", lw=0.5)
    quiet_total = sum(s.duration_s for s in segmentation.quiescent)
    handles = [
        plt.Rectangle((0, 0), 1, 1, color=_RUN_COLORS[0], alpha=0.3, label="excitation run"),
        plt.Rectangle((0, 0), 1, 1, color=_QUIET_COLOR, alpha=0.25,
                      label=f"quiescent ({len(segmentation.quiescent)} pieces, {quiet_total:.0f} s)"),
    ]
    if segmentation.bursts:
        handles.append(plt.Rectangle((0, 0), 1, 1, facecolor="none", edgecolor="#d62728", hatch="///",
                                     label="short burst (not a run)"))
    ax_signal.legend(handles=handles, loc="upper left", framealpha=0.9)
    ax_signal.set_ylabel(f"acceleration ({unit})")
    positive = segmentation.running_rms[segmentation.running_rms > 0]
    if positive.size:
        ax_rms.set_yscale("log")
    ax_rms.axhline(segmentation.threshold, color="#d62728", ls="--", lw=1.2,
                   label=f"threshold {segmentation.threshold:.3g} {unit}")
    ax_rms.axhline(segmentation.quiet_level, color=_QUIET_COLOR, ls=":", lw=1.2,
                   label=f"quiet level {segmentation.quiet_level:.3g} {unit}")
    ax_rms.legend(loc="best", framealpha=0.9)
    ax_rms.set_ylabel(f"running RMS, {segmentation.window_s:g} s window ({unit})")
    ax_rms.set_xlabel("time (s, file clock)")
    ax_rms.set_xlim(time_s[0], time_s[-1])
    if title:
        fig.suptitle(title)
    return fig


def plot_raw_by_test(
    runs: Mapping[str, Mapping[str, tuple]],
    *,
    unit: str,
    axes: Sequence[str] | None = None,
    quiescent: Mapping[str, tuple] | None = None,
    max_points: int = 3000,
    title: str | None = None,
):
    """Raw rates per axis and test, devices overlaid, quiescent alongside (cf. Figs. 40 and 46).

    Parameters
    ----------
    runs : mapping
        Test label -> device name -> ``(time_s, frame)``, where ``frame`` is a
        DataFrame (or mapping) with one column per axis named as in ``axes``,
        in ``unit``; times in s.
    unit : str
        Unit of the values (``"deg/s"``).
    axes : sequence of str, optional
        Column names to plot, one row each (default: every axis any device
        has, x, y, z first). A device without one of them is left out of that row.
    quiescent : mapping, optional
        Device name -> ``(time_s, frame)`` of the quiescent stitch, drawn as
        a last column.
    max_points : int
        Points per curve before min/max decimation.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        Rows are axes, columns are tests; time runs from each test's start.
    """
    where = "plot_raw_by_test"
    require_items(runs, "runs", where)
    use_report_style()
    columns = dict(runs)
    if quiescent:
        columns["quiescent"] = quiescent
    if axes is None:
        present = {str(c) for devices in columns.values() for _, frame in devices.values() for c in frame}
        axes = [a for a in AXES if a in present] + sorted(present - set(AXES))
    for axis in axes:
        if not any(axis in frame for devices in columns.values() for _, frame in devices.values()):
            raise ImucharError(f"{where}: no device has a column {axis!r}; name the columns as the axes {list(axes)}")
    fig, grid = plt.subplots(
        len(axes), len(columns), sharey="row", squeeze=False,
        figsize=(3.6 * len(columns) + 1.2, 2.3 * len(axes) + 0.8),
    )
    for j, (label, devices) in enumerate(columns.items()):
        for d, (device, (time_s, frame)) in enumerate(devices.items()):
            time_s = np.asarray(time_s, float)
            for i, axis in enumerate(axes):
                if axis not in frame:
                    continue  # this device does not carry that axis
                values = np.asarray(frame[axis], float)
                _draw_envelope(grid[i, j], time_s - time_s[0], values, device_color(device, d),
                               device if (i == 0 and j == 0) else None, max_points)
        grid[0, j].set_title(label)
        grid[-1, j].set_xlabel("time since start (s)")
    for i, axis in enumerate(axes):
        grid[i, 0].set_ylabel(f"{axis} ({unit})")
    fig.legend(loc="outside upper right", ncols=max(1, len(next(iter(columns.values())))))
    if title:
        fig.suptitle(title)
    return fig


def plot_cumulative_angle(
    angles: Mapping[str, Mapping[str, tuple]],
    *,
    dashed: Sequence[str] = (),
    title: str | None = None,
):
    """Integrated, bias-removed rate per test (cf. Figs. 42 and 48), in deg.

    Parameters
    ----------
    angles : mapping
        Test label -> curve name (``"imu x"``) -> ``(time_s, angle_deg)``.
        The first word of a curve name picks the device colour.
    dashed : sequence of str
        Curve names drawn dashed, e.g. an assumed constant-step version.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        One panel per test; each curve's legend entry gives its final angle.
    """
    where = "plot_cumulative_angle"
    require_items(angles, "angles", where)
    use_report_style()
    fig, panels = plt.subplots(len(angles), 1, sharex=False, squeeze=False, figsize=(10, 2.1 * len(angles) + 1.0))
    for i, (label, curves) in enumerate(angles.items()):
        ax = panels[i, 0]
        for (name, (time_s, angle)), (color, dash) in zip(curves.items(), _curve_styles(list(curves))):
            time_s = np.asarray(time_s, float)
            angle = np.asarray(angle, float)
            ax.plot(time_s - time_s[0], angle, color=color, ls="--" if name in dashed else dash,
                    lw=1.6 if name in dashed else 1.0, label=f"{name}: final {angle[-1]:+.2g}°")
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_ylabel("angle (deg)")
        ax.set_title(label, loc="left")
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    panels[-1, 0].set_xlabel("time since start (s)")
    fig.suptitle(title or "Integrated bias-removed rate (trapezoid on the real time steps)")
    return fig


def level_color(label: str, index: int) -> str:
    """Runs take the run colours in order; the quiescent stitch is always green."""
    return _QUIET_COLOR if str(label).startswith("quiescent") else _RUN_COLORS[index % len(_RUN_COLORS)]


def plot_row_ranges(time_s, accel, segmentation, spans: Mapping[str, tuple[float, float]], *, unit: str,
                    title: str | None = None, spans_label: str = "row ranges on this file"):
    """The record with the runs found from the data shaded and fixed row ranges drawn as bars above it.

    Parameters
    ----------
    time_s, accel : array_like
        Sample times, s, and the accelerometer on the vibrated axis, in ``unit``.
    segmentation : SegmentationResult
        The runs found from the data.
    spans : mapping
        Name (``"rows 3623–10855"``) -> (start_s, end_s) where a row range falls.
    unit : str
        Accelerometer unit.
    title : str, optional
    spans_label : str, optional
        The legend of the bars (whose row ranges they are).

    Returns
    -------
    matplotlib.figure.Figure
    """
    use_report_style()
    time_s = np.asarray(time_s, float)
    fig, ax = plt.subplots(figsize=(11, 3.6))
    _draw_envelope(ax, time_s, np.asarray(accel, float), "#404040", "accelerometer")
    for i, segment in enumerate(segmentation.excitation):
        ax.axvspan(segment.start_s, segment.end_s, color=_RUN_COLORS[i % len(_RUN_COLORS)], alpha=0.18, lw=0,
                   label="runs found from the data" if i == 0 else None)
    low, high = ax.get_ylim()
    level = high + 0.08 * (high - low)
    for name, (start, end) in spans.items():
        ax.plot([start, end], [level, level], color="#1f3b73", lw=5, solid_capstyle="butt",
                label=spans_label if name == next(iter(spans)) else None)
        ax.text(0.5 * (start + end), level, f"{name}\n", ha="center", va="bottom", fontsize=8, color="#1f3b73")
    ax.set_ylim(low, high + 0.3 * (high - low))
    ax.set_xlim(time_s[0], time_s[-1])
    ax.set_xlabel("time (s, file clock)")
    ax.set_ylabel(f"acceleration ({unit})")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    if title:
        ax.set_title(title)
    return fig


def plot_raw_rates(runs, *, unit: str, quiescent=None, axes: Sequence[str] | None = None, width_in: float = 11.5,
                   title: str | None = None):
    """:func:`plot_raw_by_test` at a page's width (``width_in`` inches), so its labels stay legible in the report.

    Parameters are those of :func:`plot_raw_by_test`; a figure narrower than
    ``width_in`` keeps its size.
    """
    fig = plot_raw_by_test(runs, unit=unit, quiescent=quiescent, axes=axes, title=title)
    width, height = fig.get_size_inches()
    if width > width_in:
        fig.set_size_inches(width_in, height * max(0.8, width_in / width))
    return fig


def plot_running_std_grid(running_by_axis: Mapping[str, Mapping[str, Mapping[str, object]]], *, unit: str,
                          title: str | None = None):
    """Running standard deviation of every axis in one figure: rows are tests, columns are axes
    (cf. Figs. 41, 47, C1-C4).

    Parameters
    ----------
    running_by_axis : mapping
        Axis -> test label -> device (curve) name ->
        :class:`~imuchar_helpers.analysis.vibration.RunningStd` (1-D), as
        :func:`imuchar_helpers.chapters.vibration.running_std_by_test` gives per axis.
    unit : str
        Unit of the data (``"deg/s"``).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        All panels share one std scale, so tests and axes compare at a glance;
        each panel's legend gives the curves' medians.
    """
    where = "plot_running_std_grid"
    require_items(running_by_axis, "running_by_axis", where)
    use_report_style()
    axes = list(running_by_axis)
    tests = list(next(iter(running_by_axis.values())))
    fig, grid = plt.subplots(len(tests), len(axes), sharey=True, sharex="col", squeeze=False,
                             figsize=(3.7 * len(axes) + 0.8, 1.85 * len(tests) + 1.0))
    example = None
    for j, axis in enumerate(axes):
        for i, label in enumerate(tests):
            ax = grid[i, j]
            curves = running_by_axis[axis].get(label, {})
            for (name, result), (color, dash) in zip(curves.items(), _curve_styles(list(curves))):
                std = np.asarray(result.std, float)
                if std.ndim != 1:
                    raise ImucharError(f"{where}: {axis!r}/{label!r}/{name!r} holds {std.ndim}-D std; pass one channel")
                x = ((result.time_s - result.time_s[0]) if result.time_s is not None
                     else np.arange(std.size) * result.step)
                ax.plot(x, std, color=color, ls=dash, lw=0.8, label=f"{name} {np.median(std):.3g}")
                example = result
            ax.legend(loc="upper right", fontsize=7, title="median", title_fontsize=7, framealpha=0.85)
            if j == 0:
                ax.set_ylabel(f"{label}\nstd ({unit})")
            if i == 0:
                ax.set_title(f"{axis} axis")
        grid[-1, j].set_xlabel("window centre, time since start (s)")
    if title is None and example is not None:
        title = f"Running standard deviation ({example.window}-sample window, {example.step}-sample step)"
    if title:
        fig.suptitle(title)
    return fig
