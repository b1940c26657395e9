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
from imuchar_helpers.plotting.common import AXES, device_color, envelope, use_report_style

_RUN_COLORS = ["#ff7f0e", "#e377c2", "#8c564b", "#bcbd22", "#17becf", "#7f7f7f"]
_QUIET_COLOR = "#2ca02c"
_DASHES = ["-", "--", ":", "-."]


def _require(mapping, name: str, where: str) -> None:
    if not isinstance(mapping, Mapping) or not mapping:
        raise ImucharError(f"{where}: {name} must be a non-empty mapping of label to data")


def _curve_styles(names: Sequence[str]) -> list[tuple[str, str]]:
    """(colour, line style) per curve: the device colour from the first word of
    the name, lighter and with another dash for each further curve of that device."""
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
    _require(runs, "runs", where)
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
    _require(angles, "angles", where)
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


def _test_color(label: str, index: int) -> str:
    """Runs take the run colours in order; the quiescent stitch is always green."""
    return _QUIET_COLOR if str(label).startswith("quiescent") else _RUN_COLORS[index % len(_RUN_COLORS)]


def plot_psd_by_test(
    psds: Mapping[str, Mapping[str, object]],
    *,
    nyquist_hz: float,
    excitation_band_hz: tuple[float, float] | None = None,
    title: str | None = None,
):
    """Welch PSDs of one axis, one panel per device, one curve per test (cf. Figs. 43-45 and 49-51).

    Parameters
    ----------
    psds : mapping
        Device -> test label -> :class:`~imuchar_helpers.analysis.spectra.PsdResult`
        (1-D), all in one unit (``(deg/s)²/Hz`` or ``g²/Hz``). A label starting
        with ``"quiescent"`` is drawn green.
    nyquist_hz : float
        Nyquist frequency of the data, Hz, drawn as a dashed line.
    excitation_band_hz : (float, float), optional
        The shaker's band, Hz, shaded; where it reaches above Nyquist a note
        says the data cannot resolve it.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        Log-log panels sharing both axes; each legend entry gives the test's
        RMS from the PSD, √(Σ PSD·Δf), in the signal unit.
    """
    from imuchar_helpers.analysis.spectra import grms

    where = "plot_psd_by_test"
    _require(psds, "psds", where)
    nyquist_hz = float(nyquist_hz)
    if not np.isfinite(nyquist_hz) or nyquist_hz <= 0:
        raise ImucharError(f"{where}: nyquist_hz={nyquist_hz} must be a positive frequency in Hz")
    use_report_style()
    fig, panels = plt.subplots(len(psds), 1, sharex=True, squeeze=False, figsize=(10, 3.6 * len(psds) + 0.8))
    fmin, fmax = np.inf, nyquist_hz
    unit = None
    for row, (device, by_test) in enumerate(psds.items()):
        _require(by_test, f"psds[{device!r}]", where)
        ax = panels[row, 0]
        for i, (label, result) in enumerate(by_test.items()):
            psd = np.asarray(result.psd, float)
            if psd.ndim != 1:
                raise ImucharError(f"{where}: {device!r}/{label!r} holds several channels; pass one axis")
            unit = unit or result.unit
            keep = (result.freq_hz > 0) & (psd > 0)
            rms = grms(result)
            ax.loglog(result.freq_hz[keep], psd[keep], lw=1.1, color=_test_color(label, i),
                      label=f"{label}: {rms:.3g} {result.signal_unit} rms")
            if keep.any():
                fmin = min(fmin, float(result.freq_hz[keep][0]))
            fmax = max(fmax, float(result.freq_hz[-1]))
        ax.axvline(nyquist_hz, color="black", ls="--", lw=1.2)
        ax.text(nyquist_hz, 0.97, f" Nyquist {nyquist_hz:.3g} Hz", transform=ax.get_xaxis_transform(), ha="left",
                va="top", fontsize=9, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        if excitation_band_hz is not None:
            low, high = (float(v) for v in excitation_band_hz)
            if not 0 < low < high:
                raise ImucharError(f"{where}: excitation_band_hz={excitation_band_hz} must be (low, high), 0 < low < high")
            ax.axvspan(low, high, color="#ff7f0e", alpha=0.07, lw=0)
            if high > nyquist_hz:
                ax.text(0.985, 0.97,
                        f"shaker band {low:g}–{high:g} Hz\n\nNo IMU data above {nyquist_hz:.3g} Hz:\n"
                        "this part of the band is removed\nby the IMU's low-pass filter or\naliased below Nyquist.",
                        transform=ax.transAxes, ha="right", va="top", fontsize=8.5,
                        bbox={"facecolor": "#fff3e0", "edgecolor": "#ff7f0e", "alpha": 0.95})
            else:
                ax.text(np.sqrt(low * high), 0.03, f"shaker band {low:g}–{high:g} Hz", transform=ax.get_xaxis_transform(),
                        ha="center", va="bottom", fontsize=9, color="#a0522d")
            fmin, fmax = min(fmin, low / 1.3), max(fmax, high * 1.3)
        ax.set_title(device, loc="left")
        ax.set_ylabel(f"PSD ({unit})")
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
        ax.grid(True, which="both", alpha=0.25)
    if np.isfinite(fmin):
        panels[-1, 0].set_xlim(fmin, fmax)
    panels[-1, 0].set_xlabel("frequency (Hz)")
    if title:
        fig.suptitle(title)
    return fig


def plot_sensitivity(points, fits: Mapping[str, Mapping[str, object]] | None = None, *, unit: str = "deg/s",
                     title: str | None = None):
    """Gyro bias and std change against the excitation level, per axis, devices overlaid.

    Parameters
    ----------
    points : pandas.DataFrame
        Columns ``device, axis, test, level_grms, d_mean, d_mean_se, d_std,
        d_std_se, base_mean, base_std`` (from
        :func:`imuchar_helpers.chapters.vibration.sensitivity_points`): each test's
        mean and std minus the quiescent ones (``base_*``), with standard
        errors, in ``unit``; level in g_rms (0 for the quiescent stitch).
    fits : mapping, optional
        Device -> axis -> :class:`~imuchar_helpers.analysis.vibration.SensitivityResult`;
        each fitted line is drawn minus the quiescent value, dashed.
    unit : str
        Unit of the rates.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        Top row: bias change; bottom row: std change; one column per axis.
        Error bars are ±2 standard errors.
    """
    where = "plot_sensitivity"
    needed = {"device", "axis", "level_grms", "d_mean", "d_mean_se", "d_std", "d_std_se", "base_mean", "base_std"}
    if points is None or len(points) == 0 or not needed <= set(points.columns):
        raise ImucharError(f"{where}: points need columns {sorted(needed)}; compute them with sensitivity_points")
    use_report_style()
    axes = list(dict.fromkeys(points["axis"]))
    devices = list(dict.fromkeys(points["device"]))
    fig, grid = plt.subplots(2, len(axes), sharex=True, sharey="row", squeeze=False,
                             figsize=(3.6 * len(axes) + 1.6, 6.4))
    top = float(points["level_grms"].max()) or 1.0
    line_x = np.linspace(0.0, top * 1.05, 50)
    rows = (("d_mean", "d_mean_se", "base_mean", "bias"), ("d_std", "d_std_se", "base_std", "noise"))
    for j, axis in enumerate(axes):
        for d, device in enumerate(devices):
            mine = points[(points["device"] == device) & (points["axis"] == axis)]
            if mine.empty:
                continue
            color = device_color(device, d)
            offset = (d - (len(devices) - 1) / 2) * 0.008 * top  # keeps the devices' error bars apart
            result = (fits or {}).get(device, {}).get(axis)
            for i, (column, se, base, which) in enumerate(rows):
                ax = grid[i, j]
                ax.errorbar(mine["level_grms"] + offset, mine[column], yerr=2.0 * mine[se], fmt="o", ms=4,
                            color=color, capsize=3, lw=1.0, label=None if result is not None else device)
                if result is not None:
                    fit = getattr(result, which)
                    ax.plot(line_x, fit.intercept - float(mine[base].iloc[0]) + fit.slope * line_x, color=color,
                            lw=1.0, ls="--", label=f"{device}: {fit.slope:+.2g} ± {fit.slope_se:.1g}")
        for i in range(2):
            grid[i, j].axhline(0.0, color="black", lw=0.6)
            grid[i, j].legend(loc="best", fontsize=7.5, title=f"slope, {unit} per g_rms" if fits else None,
                              title_fontsize=7.5)
        grid[0, j].set_title(f"{axis} axis")
        grid[1, j].set_xlabel("excitation (g_rms)")
    grid[0, 0].set_ylabel(f"bias change from rest ({unit})")
    grid[1, 0].set_ylabel(f"std change from rest ({unit})")
    fig.suptitle(title or "Gyro bias and noise against vibration level (error bars ±2 standard errors)")
    return fig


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
    """Running standard deviation of every axis in one figure: rows are tests, columns are axes (cf. Figs. 41, 47, C1-C4).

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
    _require(running_by_axis, "running_by_axis", where)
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
                x = (result.time_s - result.time_s[0]) if result.time_s is not None else np.arange(std.size) * result.step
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
