"""Figures of a vibration run's spectra and of its sensitivity to the excitation level.

Every function returns a :class:`matplotlib.figure.Figure` and draws nothing
on screen (Agg backend, set by :mod:`imuchar_helpers.plotting.common`).
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.plotting.common import device_color, use_report_style
from imuchar_helpers.plotting.vibration import level_color, require_items


def _draw_band(ax, excitation_band_hz, nyquist_hz: float, where: str) -> tuple[float, float]:
    """Shade the shaker's band on one PSD panel, with a note where it runs past Nyquist; its (low, high), Hz."""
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
        ax.text(np.sqrt(low * high), 0.03, f"shaker band {low:g}–{high:g} Hz",
                transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=9, color="#a0522d")
    return low, high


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
    require_items(psds, "psds", where)
    nyquist_hz = float(nyquist_hz)
    if not np.isfinite(nyquist_hz) or nyquist_hz <= 0:
        raise ImucharError(f"{where}: nyquist_hz={nyquist_hz} must be a positive frequency in Hz")
    use_report_style()
    fig, panels = plt.subplots(len(psds), 1, sharex=True, squeeze=False, figsize=(10, 3.6 * len(psds) + 0.8))
    fmin, fmax = np.inf, nyquist_hz
    unit = None
    for row, (device, by_test) in enumerate(psds.items()):
        require_items(by_test, f"psds[{device!r}]", where)
        ax = panels[row, 0]
        for i, (label, result) in enumerate(by_test.items()):
            psd = np.asarray(result.psd, float)
            if psd.ndim != 1:
                raise ImucharError(f"{where}: {device!r}/{label!r} holds several channels; pass one axis")
            unit = unit or result.unit
            keep = (result.freq_hz > 0) & (psd > 0)
            rms = grms(result)
            ax.loglog(result.freq_hz[keep], psd[keep], lw=1.1, color=level_color(label, i),
                      label=f"{label}: {rms:.3g} {result.signal_unit} rms")
            if keep.any():
                fmin = min(fmin, float(result.freq_hz[keep][0]))
            fmax = max(fmax, float(result.freq_hz[-1]))
        ax.axvline(nyquist_hz, color="black", ls="--", lw=1.2)
        ax.text(nyquist_hz, 0.97, f" Nyquist {nyquist_hz:.3g} Hz", transform=ax.get_xaxis_transform(), ha="left",
                va="top", fontsize=9, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        if excitation_band_hz is not None:
            low, high = _draw_band(ax, excitation_band_hz, nyquist_hz, where)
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


