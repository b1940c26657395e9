"""A jittered rate record on a uniform grid for Allan analysis: :func:`uniform_rate`."""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.analysis.allan.inputs import CHECK_BLOCK, as_rate_matrix
from imuchar_helpers.errors import ImucharError, positive_rate

__all__ = ["uniform_rate"]


def _trapezoid_angle(times: np.ndarray, rate: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out[0] = 0``, ``out[k] = Σ_{i<k} ½(r_i + r_{i+1})(t_{i+1} − t_i)``, a sequential sum computed in blocks.

    Each block's running sum starts from the previous block's last value, so
    the result is bit for bit ``numpy.cumsum`` of all the increments.
    """
    out[0] = 0.0
    carry = 0.0
    for a in range(0, times.size - 1, CHECK_BLOCK):
        b = min(times.size - 1, a + CHECK_BLOCK)
        increments = np.empty(b - a + 1)
        increments[0] = carry
        increments[1:] = 0.5 * (rate[a + 1:b + 1] + rate[a:b]) * (times[a + 1:b + 1] - times[a:b])
        np.cumsum(increments, out=increments)
        out[a + 1:b + 1] = increments[1:]
        carry = float(increments[-1])
    return out


def uniform_rate(time_s, rate, *, method: str = "resample", fs=None):
    """Put a jittered rate record on a uniform grid for Allan analysis.

    Allan variance assumes uniform sampling (τ = m/fs). A logger that polls
    several IMUs in one loop has jittered steps (51 ± 12 ms, say).

    * ``method="resample"`` (default): integrate the rate to an angle with the
      real timestamps (trapezoid rule), interpolate the angle linearly onto the
      uniform grid ``t_0 + k/fs``, and difference it back to a rate
      (``(θ_{k+1} − θ_k)·fs``). The integrated angle is conserved at every grid
      point, so drift over any window is right, and every sample sits at its
      true time. The price is a low-pass at the shortest τ: the trapezoid
      averages neighbouring samples and the interpolation shares input
      intervals between output samples. For white noise sampled at
      51 ± 12 ms, σ(τ) comes out at 0.42, 0.71, 0.91 and 0.99 of the truth at
      τ = 1, 2, 5 and 20 steps, so read noise terms at τ ≥ 1 s (as N is) and
      do not interpret the first few τ points of a resampled record.
    * ``method="index"``: keep the samples and treat them as equally spaced
      at ``fs``. Short-τ statistics of the samples are untouched, but each
      sample is weighted by the mean step instead of its own, so the integrated
      angle is wrong by Σ r_i (Δt_i − Δt̄) (zero mean for a still sensor, a real
      error while the rate is large) and τ is wrong by the accumulated jitter.
      If each sample is the mean rate over its own interval, the white-noise
      level also comes out high by about ½·(std Δt/mean Δt)² (3 % at
      51 ± 12 ms).

    Parameters
    ----------
    time_s : array_like
        Sample times, s, strictly increasing, shape (N,).
    rate : array_like
        Rates in any unit, shape (N,) or (N, n_channels).
    method : {"resample", "index"}
        See above.
    fs : float, optional
        Output rate, Hz. Default: the mean rate (N − 1)/(t_{N−1} − t_0). The
        mean (not the median) step keeps the sample count: the grid spans the
        record with N − 1 intervals, so no information is invented
        (upsampling correlates samples) or discarded (downsampling); with
        polling jitter the median step can differ from the mean by the size of
        the jitter.

    Returns
    -------
    (rate_uniform, fs_hz) : (numpy.ndarray, float)
        Rates on the uniform grid (same unit, same number of columns; N − 1
        samples for ``"resample"`` at the default fs, N for ``"index"``) and
        their sampling rate, Hz. For ``"index"`` the rates are the input
        itself (a view, possibly read-only, never a copy of a long record).
    """
    try:
        times = np.asarray(time_s, dtype=np.float64)
    except (TypeError, ValueError):
        raise ImucharError("uniform_rate: time_s is not numeric; pass sample times in seconds") from None
    if times.ndim != 1:
        raise ImucharError(f"uniform_rate: time_s must be 1-D, got shape {times.shape}")
    values, one_d = as_rate_matrix(rate, "uniform_rate")
    if values.shape[0] != times.size:
        raise ImucharError(
            f"uniform_rate: time_s has {times.size} samples but rate has {values.shape[0]}; pass matching arrays"
        )
    if times.size < 3:
        raise ImucharError(f"uniform_rate: need at least 3 samples, got {times.size}")
    if not np.isfinite(times).all():
        bad = int(np.flatnonzero(~np.isfinite(times))[0])
        raise ImucharError(f"uniform_rate: time_s is NaN/inf at sample {bad}; drop or repair that timestamp")
    for start in range(0, times.size - 1, CHECK_BLOCK):
        steps = np.diff(times[start:start + CHECK_BLOCK + 1])
        if (steps <= 0).any():
            bad = start + int(np.flatnonzero(steps <= 0)[0]) + 1
            raise ImucharError(
                f"uniform_rate: time_s is not strictly increasing at sample {bad} "
                f"(t = {times[bad]!r} s after {times[bad - 1]!r} s); sort or de-duplicate timestamps first"
            )
    span = float(times[-1] - times[0])
    fs_out = (times.size - 1) / span if fs is None else positive_rate(fs, "uniform_rate")

    if method == "index":
        out = values  # the samples themselves (a view: a long record is not copied)
    elif method == "resample":
        # Intervals on the grid; the tiny slack keeps the last point when span·fs is an integer up to rounding.
        n_intervals = int(math.floor(span * fs_out * (1.0 + 1e-12)))
        if n_intervals < 2:
            raise ImucharError(
                f"uniform_rate: fs = {fs_out:g} Hz gives {n_intervals} intervals over {span:g} s; raise fs"
            )
        out = np.empty((n_intervals, values.shape[1]))
        angle = np.empty(times.size)
        for column in range(values.shape[1]):
            _trapezoid_angle(times, values[:, column], angle)
            # The grid a block at a time: the same points and the same interpolation as on the whole grid.
            for a in range(0, n_intervals, CHECK_BLOCK):
                b = min(n_intervals, a + CHECK_BLOCK)
                grid = times[0] + np.arange(a, b + 1) / fs_out
                if b == n_intervals:
                    grid[-1] = min(grid[-1], times[-1])
                out[a:b, column] = np.diff(np.interp(grid, times, angle)) * fs_out
        del angle
    else:
        raise ImucharError(f"uniform_rate: method={method!r} is not known; use 'resample' or 'index'")
    return (out[:, 0] if one_d else out), float(fs_out)
