"""Vibration time series: the running standard deviation and the integrated (cumulative) angle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.vibration.checks import float_array, time_axis
from imuchar_helpers.analysis.windowed import BLOCK
from imuchar_helpers.errors import ImucharError

__all__ = ["RunningStd", "cumulative_angle", "cumulative_angle_constant_dt", "running_std"]


@dataclass(frozen=True, eq=False)
class RunningStd:
    """Standard deviation over sliding windows.

    Attributes
    ----------
    std : numpy.ndarray
        Sample standard deviation (ddof = 1, as MATLAB ``std``) of each window,
        in the unit of the data; shape ``(n_windows,)`` or ``(n_windows, n_channels)``.
    time_s : numpy.ndarray or None
        Centre of each window, s: the midpoint of its first and last sample
        times. None when no time was given.
    window : int
        Window length, samples.
    step : int
        Distance between window starts, samples.
    """

    std: np.ndarray
    time_s: np.ndarray | None
    window: int
    step: int


def running_std(x, *, window: int = 50, step: int = 20, time_s=None) -> RunningStd:
    """Running standard deviation over windows of ``window`` samples every ``step`` samples.

    A published reference used a 50-sample window stepped by 20 (about 2.5 s every 1 s at
    20 Hz). Every full window is returned, the first starting at the first
    sample. (That reference's loop stored each value at its window's start index, so
    its array held zeros between the computed points; only the computed
    points are kept here.)

    Parameters
    ----------
    x : array_like
        Samples, 1-D or 2-D (columns), in any unit.
    window : int, default 50
        Window length, samples (at least 2).
    step : int, default 20
        Step between window starts, samples (at least 1).
    time_s : array_like, optional
        Sample times, s; if given, :attr:`RunningStd.time_s` holds the window centres.

    Returns
    -------
    RunningStd
        ``std`` in the unit of ``x``.
    """
    where = "running_std"
    data = float_array(x, "x", where, ndim=(1, 2))
    window, step = int(window), int(step)
    if window < 2:
        raise ImucharError(f"{where}: window={window} samples; a standard deviation needs at least 2")
    if step < 1:
        raise ImucharError(f"{where}: step={step} samples must be at least 1")
    n = data.shape[0]
    if n < window:
        raise ImucharError(f"{where}: the data holds {n} samples, fewer than one window of {window}; shorten window")
    starts = np.arange(0, n - window + 1, step)
    view = np.lib.stride_tricks.sliding_window_view(data, window, axis=0)
    # Windows copied a chunk at a time (each window's std computed exactly as before): memory stays
    # O(BLOCK) instead of window/step times the record.
    chunk = max(1, BLOCK // window)
    std = np.concatenate([view[starts[i:i + chunk]].std(axis=-1, ddof=1) for i in range(0, starts.size, chunk)])
    centres = None
    if time_s is not None:
        time_s = time_axis(time_s, n, where)
        centres = 0.5 * (time_s[starts] + time_s[starts + window - 1])
    return RunningStd(std=std, time_s=centres, window=window, step=step)


# --------------------------------------------------------------------------- cumulative angle


def cumulative_angle(rate_deg_s, time_s, *, bias_deg_s=None) -> np.ndarray:
    """Bias-removed gyro rate integrated with the real time steps, deg.

    ``angle[0] = 0`` and ``angle[k] = Σ_{i<k} ½(r_i + r_{i+1})·(t_{i+1} - t_i)``
    with ``r = rate - bias`` (trapezoid rule). By default the bias is the sample
    mean of the record, as is usual. With jittered steps the final angle
    is then ``T·(time-weighted mean - sample mean)``, not zero: it shows how
    much the sampling irregularity matters. Pass ``bias_deg_s`` (e.g. the
    quiescent mean) to see the angle a bias shift under vibration accumulates.

    Parameters
    ----------
    rate_deg_s : array_like
        Angular rate, deg/s; 1-D, or 2-D with one column per axis.
    time_s : array_like
        Sample times, s, non-decreasing.
    bias_deg_s : float or array_like, optional
        Bias to subtract, deg/s (one per column); default the sample mean.

    Returns
    -------
    numpy.ndarray
        Angle, deg, same shape as ``rate_deg_s``.
    """
    where = "cumulative_angle"
    rate = float_array(rate_deg_s, "rate_deg_s", where, ndim=(1, 2))
    time_s = time_axis(time_s, rate.shape[0], where)
    if rate.shape[0] == 0:
        return rate.copy()
    bias = rate.mean(axis=0) if bias_deg_s is None else float_array(bias_deg_s, "bias_deg_s", where, ndim=(0, 1))
    centred = rate - bias
    dt = np.diff(time_s)
    if centred.ndim == 2:
        dt = dt[:, None]
    increments = 0.5 * (centred[1:] + centred[:-1]) * dt
    return np.concatenate([np.zeros_like(centred[:1]), np.cumsum(increments, axis=0)], axis=0)


def cumulative_angle_constant_dt(rate_deg_s, dt: float = 0.05) -> np.ndarray:
    """The integrated cumulative sum on an assumed constant step: ``cumsum((rate - mean)·dt)``, deg.

    Shown for comparison only. It assumes every step is ``dt`` (0.05 s), while
    the logs were polled at 51 ± 12 ms, and it ends at zero by construction,
    whatever the data.

    Parameters
    ----------
    rate_deg_s : array_like
        Angular rate, deg/s (1-D or columns).
    dt : float, default 0.05
        Assumed constant step, s.

    Returns
    -------
    numpy.ndarray
        Angle, deg, same shape as ``rate_deg_s``; the first value is
        ``(r_0 - mean)·dt``, as MATLAB ``cumsum`` gives.
    """
    rate = float_array(rate_deg_s, "rate_deg_s", "cumulative_angle_constant_dt", ndim=(1, 2))
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ImucharError(f"cumulative_angle_constant_dt: dt={dt} s must be positive")
    if rate.shape[0] == 0:
        return rate.copy()
    return np.cumsum((rate - rate.mean(axis=0)) * dt, axis=0)
