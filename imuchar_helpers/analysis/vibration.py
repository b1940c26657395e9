"""Vibration-test statistics: running std, integrated angle, per-segment tables, sensitivity.

A vibration run is compared with a quiescent stitch through a
running standard deviation (50-sample window, 20-sample step), an
"integrated cumulative sum" of the bias-removed gyro rate, and tables of mean
and std per run (its Tables 3 and 4). This module does the same with three
corrections:

* the angle is integrated with the real, jittered time steps (trapezoid),
  not a constant 0.05 s;
* every mean carries an honest standard error, std/√n_eff, with an effective
  sample size that accounts for correlated samples;
* whether vibration changes the gyro bias is answered by a regression on the
  excitation level with a standard error and a 95 % interval, not by eye.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from imuchar_helpers.analysis.windowed import BLOCK
from imuchar_helpers.errors import ImucharError


def _float_array(values, name: str, where: str, *, ndim=(1,)) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ImucharError(f"{where}: {name} is not numeric; pass an array of numbers") from None
    if array.ndim not in ndim:
        raise ImucharError(f"{where}: {name} has {array.ndim} dimensions; expected {' or '.join(map(str, ndim))}")
    if not np.all(np.isfinite(array)):
        raise ImucharError(f"{where}: {name} contains NaN or infinite values; drop or fill them first")
    return array


def _time_axis(time_s, n: int, where: str) -> np.ndarray:
    time_s = _float_array(time_s, "time_s", where)
    if time_s.size != n:
        raise ImucharError(f"{where}: time_s has {time_s.size} samples but the data has {n}; pass matching arrays")
    steps = np.diff(time_s)
    if np.any(steps < 0):
        bad = time_s[1:][steps < 0][0]
        raise ImucharError(f"{where}: time_s goes backwards at t = {bad:.6g} s; sort the samples by time")
    return time_s


# --------------------------------------------------------------------------- running std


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
    data = _float_array(x, "x", where, ndim=(1, 2))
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
        time_s = _time_axis(time_s, n, where)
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
    rate = _float_array(rate_deg_s, "rate_deg_s", where, ndim=(1, 2))
    time_s = _time_axis(time_s, rate.shape[0], where)
    if rate.shape[0] == 0:
        return rate.copy()
    bias = rate.mean(axis=0) if bias_deg_s is None else _float_array(bias_deg_s, "bias_deg_s", where, ndim=(0, 1))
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
    rate = _float_array(rate_deg_s, "rate_deg_s", "cumulative_angle_constant_dt", ndim=(1, 2))
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ImucharError(f"cumulative_angle_constant_dt: dt={dt} s must be positive")
    if rate.shape[0] == 0:
        return rate.copy()
    return np.cumsum((rate - rate.mean(axis=0)) * dt, axis=0)


# --------------------------------------------------------------------------- effective sample size


def effective_sample_size(x, *, method: str = "min", n_batches: int = 20) -> float:
    """Number of independent samples the mean of ``x`` is worth.

    Successive IMU samples are correlated (internal filters, bias
    instability), so std/√n understates the uncertainty of a mean. Two
    estimates are offered:

    * ``"ar1"``: the first-order autoregressive approximation
      ``n_eff = n·(1 - ρ1)/(1 + ρ1)`` with ρ1 the lag-1 autocorrelation [1]_;
      a negative ρ1 is taken as 0 (no credit for anti-correlation).
    * ``"batch"``: batch means [2]_: the record is cut into ``n_batches``
      equal blocks and ``n_eff = n_batches·var(x)/var(block means)``; it also
      sees correlation longer than one lag, up to about a block.
    * ``"min"`` (default): the smaller of the two, the conservative choice.

    The result is clipped to ``[1, n]``.

    Parameters
    ----------
    x : array_like
        1-D samples in any unit.
    method : {"min", "ar1", "batch"}
        Which estimate.
    n_batches : int, default 20
        Blocks for the batch-means estimate (fewer for short records: each
        block holds at least 5 samples).

    Returns
    -------
    float
        Effective sample size (dimensionless).

    References
    ----------
    .. [1] H. von Storch and F. W. Zwiers, *Statistical Analysis in Climate
       Research*, Cambridge University Press, 1999, section 6.6.
    .. [2] G. S. Fishman, *Monte Carlo: Concepts, Algorithms, and
       Applications*, Springer, 1996, section 6.6 (batch means).
    """
    where = "effective_sample_size"
    data = _float_array(x, "x", where)
    if method not in ("min", "ar1", "batch"):
        raise ImucharError(f"{where}: method={method!r}; choose 'min', 'ar1' or 'batch'")
    n = data.size
    if n < 3:
        return float(n)
    centred = data - data.mean()
    variance = float(np.mean(centred**2))
    if variance == 0.0:
        return float(n)
    estimates = []
    if method in ("min", "ar1"):
        rho = float(np.sum(centred[1:] * centred[:-1]) / (n * variance))
        rho = min(max(rho, 0.0), 1.0 - 1e-12)
        estimates.append(n * (1.0 - rho) / (1.0 + rho))
    if method in ("min", "batch"):
        batches = min(int(n_batches), n // 5)
        if batches >= 2:
            length = n // batches
            means = centred[: batches * length].reshape(batches, length).mean(axis=1)
            spread = float(np.var(means, ddof=1))
            estimates.append(n if spread == 0.0 else batches * variance / spread)
        elif method == "batch":
            estimates.append(float(n))
    return float(np.clip(min(estimates), 1.0, n))


# --------------------------------------------------------------------------- per-segment table

STAT_COLUMNS = (
    "segment", "kind", "channel", "start_s", "end_s", "duration_s", "n",
    "mean", "std", "rms", "n_eff", "sem", "final_angle_deg",
)


def segment_statistics(
    values: pd.DataFrame, time_s, segments, *, angle_columns: Sequence[str] | None = None
) -> pd.DataFrame:
    """Mean, std and integrated angle of every channel in every segment.

    Parameters
    ----------
    values : pandas.DataFrame
        One column per channel, in its own unit (gyro columns in deg/s).
    time_s : array_like
        Sample times, s.
    segments : sequence of Segment
        Segments (from :mod:`imuchar_helpers.analysis.segmentation`): anything with
        ``label``, ``kind``, ``start_s``, ``end_s`` and ``duration_s``. A sample
        belongs to a segment when ``start_s <= t <= end_s``.
    angle_columns : sequence of str, optional
        Gyro columns (deg/s) whose cumulative angle is reported; default every
        column whose name contains ``"gyro"``.

    Returns
    -------
    pandas.DataFrame
        One row per segment and channel, columns :data:`STAT_COLUMNS`:
        ``mean``, ``std`` (ddof = 1, as MATLAB's ``std``), ``rms``
        (√mean(x²), raw) in the channel unit; ``n`` samples; ``n_eff`` from
        :func:`effective_sample_size`; ``sem = std/√n_eff``;
        ``final_angle_deg`` the last value of :func:`cumulative_angle` (NaN for
        non-gyro channels); times in s.
    """
    where = "segment_statistics"
    if not isinstance(values, pd.DataFrame):
        raise ImucharError(f"{where}: values must be a pandas DataFrame with one column per channel")
    frame = values.apply(pd.to_numeric, errors="coerce")
    if frame.isna().to_numpy().any():
        bad = frame.columns[frame.isna().any()].tolist()
        raise ImucharError(f"{where}: columns {bad} hold missing or non-numeric values; clean them first")
    time_s = _time_axis(time_s, len(frame), where)
    if angle_columns is None:
        angle_columns = [c for c in frame.columns if "gyro" in str(c).lower()]
    missing = [c for c in angle_columns if c not in frame.columns]
    if missing:
        raise ImucharError(f"{where}: angle_columns {missing} are not columns of values {list(frame.columns)}")
    rows = []
    for segment in segments:
        inside = (time_s >= segment.start_s) & (time_s <= segment.end_s)
        n = int(inside.sum())
        if n < 2:
            raise ImucharError(
                f"{where}: segment {segment.label!r} ({segment.start_s:.3f}-{segment.end_s:.3f} s) holds {n} "
                "sample(s); it needs at least 2; check its boundaries against time_s"
            )
        segment_time = time_s[inside]
        for column in frame.columns:
            x = frame[column].to_numpy(dtype=float)[inside]
            final_angle = float(cumulative_angle(x, segment_time)[-1]) if column in angle_columns else np.nan
            std = float(np.std(x, ddof=1))
            n_eff = effective_sample_size(x)
            rows.append(
                {
                    "segment": segment.label,
                    "kind": segment.kind,
                    "channel": str(column),
                    "start_s": float(segment.start_s),
                    "end_s": float(segment.end_s),
                    "duration_s": float(segment.duration_s),
                    "n": n,
                    "mean": float(np.mean(x)),
                    "std": std,
                    "rms": float(np.sqrt(np.mean(x**2))),
                    "n_eff": n_eff,
                    "sem": std / np.sqrt(n_eff),
                    "final_angle_deg": final_angle,
                }
            )
    return pd.DataFrame(rows, columns=list(STAT_COLUMNS))


# --------------------------------------------------------------------------- sensitivity


@dataclass(frozen=True)
class LineFit:
    """A weighted straight-line fit ``y = intercept + slope·level``.

    Attributes
    ----------
    slope : float
        Per g_rms, in the unit of y (deg/s per g_rms for a gyro bias).
    slope_se : float
        Standard error of the slope, same unit.
    slope_ci95 : tuple of float
        95 % interval (low, high).
    intercept : float
        Value at 0 g_rms, unit of y.
    chi2 : float
        Weighted residual sum of squares.
    dof : int
        Points minus 2.
    scale : float
        Birge ratio applied to the propagated errors, ``max(1, √(chi2/dof))``.
    verdict : str
        ``"distinguishable from zero"`` when the 95 % interval excludes zero,
        else ``"not distinguishable from zero"``.
    """

    slope: float
    slope_se: float
    slope_ci95: tuple[float, float]
    intercept: float
    chi2: float
    dof: int
    scale: float
    verdict: str

    def to_dict(self) -> dict:
        return {
            "slope": self.slope,
            "slope_se": self.slope_se,
            "slope_ci95": list(self.slope_ci95),
            "intercept": self.intercept,
            "chi2": self.chi2,
            "dof": self.dof,
            "scale": self.scale,
            "verdict": self.verdict,
        }


def _weighted_line(level, y, se, where: str) -> LineFit:
    if np.any(se <= 0):
        bad = level[se <= 0][0]
        raise ImucharError(
            f"{where}: the point at {bad:g} g_rms has zero uncertainty (std = 0 or n_eff = 0); check its data"
        )
    weight = 1.0 / se**2
    design = np.column_stack([np.ones_like(level), level])
    normal = design.T @ (design * weight[:, None])
    covariance = np.linalg.inv(normal)
    intercept, slope = covariance @ (design.T @ (weight * y))
    residual = y - (intercept + slope * level)
    chi2 = float(np.sum(weight * residual**2))
    dof = int(level.size - 2)
    scale = max(1.0, float(np.sqrt(chi2 / dof))) if dof > 0 else 1.0
    slope_se = float(np.sqrt(covariance[1, 1]) * scale)
    # Known errors give a normal interval; once the scatter has inflated them,
    # the error is itself estimated from dof points, hence Student's t.
    quantile = float(stats.t.ppf(0.975, dof)) if scale > 1.0 else float(stats.norm.ppf(0.975))
    low, high = float(slope - quantile * slope_se), float(slope + quantile * slope_se)
    # The verdict follows the interval: with few points and inflated errors,
    # "|slope| > 2 se" would call a slope significant whose 95 % interval
    # (Student's t, dof = points - 2) still contains zero.
    verdict = "distinguishable from zero" if (low > 0.0 or high < 0.0) else "not distinguishable from zero"
    return LineFit(
        slope=float(slope),
        slope_se=slope_se,
        slope_ci95=(low, high),
        intercept=float(intercept),
        chi2=chi2,
        dof=dof,
        scale=scale,
        verdict=verdict,
    )


@dataclass(frozen=True)
class SensitivityResult:
    """How the gyro bias and noise change with vibration level.

    Attributes
    ----------
    levels_grms : tuple of float
        Excitation level of each point, g_rms (0 for the baseline if given).
    bias : LineFit
        Mean rate vs level: ``bias.slope`` is the vibration sensitivity in
        deg/s per g_rms (unit of the means per g_rms).
    noise : LineFit
        Std vs level, deg/s per g_rms.
    bias_change_deg_s : tuple of float or None
        Each run's mean minus the baseline mean, deg/s (None without a baseline).
    bias_change_se_deg_s : tuple of float or None
        Their standard errors, √(sem_run² + sem_baseline²), deg/s.
    includes_baseline : bool
        Whether the baseline entered the fit as a point at 0 g_rms.
    """

    levels_grms: tuple[float, ...]
    bias: LineFit
    noise: LineFit
    bias_change_deg_s: tuple[float, ...] | None
    bias_change_se_deg_s: tuple[float, ...] | None
    includes_baseline: bool

    @property
    def slope_deg_s_per_grms(self) -> float:
        """Bias sensitivity, deg/s per g_rms."""
        return self.bias.slope

    @property
    def slope_se_deg_s_per_grms(self) -> float:
        """Its standard error, deg/s per g_rms."""
        return self.bias.slope_se

    @property
    def verdict(self) -> str:
        """The bias verdict: distinguishable from zero or not."""
        return self.bias.verdict

    def to_dict(self) -> dict:
        return {
            "levels_grms": [float(v) for v in self.levels_grms],
            "bias_slope_deg_s_per_grms": self.bias.slope,
            "bias_slope_se_deg_s_per_grms": self.bias.slope_se,
            "bias_slope_ci95_deg_s_per_grms": list(self.bias.slope_ci95),
            "bias_intercept_deg_s": self.bias.intercept,
            "bias_verdict": self.bias.verdict,
            "bias_fit": self.bias.to_dict(),
            "noise_slope_deg_s_per_grms": self.noise.slope,
            "noise_slope_se_deg_s_per_grms": self.noise.slope_se,
            "noise_slope_ci95_deg_s_per_grms": list(self.noise.slope_ci95),
            "noise_verdict": self.noise.verdict,
            "noise_fit": self.noise.to_dict(),
            "bias_change_deg_s": None if self.bias_change_deg_s is None else [float(v) for v in self.bias_change_deg_s],
            "bias_change_se_deg_s": None
            if self.bias_change_se_deg_s is None
            else [float(v) for v in self.bias_change_se_deg_s],
            "includes_baseline": self.includes_baseline,
        }


def _baseline_triplet(baseline, where: str) -> tuple[float, float, float]:
    if isinstance(baseline, Mapping):
        try:
            triplet = (baseline["mean"], baseline["std"], baseline["n_eff"])
        except KeyError as exc:
            raise ImucharError(f"{where}: baseline lacks key {exc}; give 'mean', 'std' and 'n_eff'") from None
    else:
        triplet = tuple(baseline)
        if len(triplet) != 3:
            raise ImucharError(f"{where}: baseline has {len(triplet)} values; give (mean, std, n_eff)")
    values = _float_array(triplet, "baseline", where)
    return float(values[0]), float(values[1]), float(values[2])


def vibration_sensitivity(levels_grms, means, stds, n_eff, *, baseline=None) -> SensitivityResult:
    """Linear sensitivity of the gyro bias (and noise) to the vibration level.

    Each run contributes its mean rate with standard error ``std/√n_eff``
    (samples are correlated, see :func:`effective_sample_size`) and its std
    with standard error ``std/√(2(n_eff - 1))`` (normal approximation). A
    weighted least-squares line is fitted against the level in g_rms. When the
    points scatter more than their errors allow (χ²/dof > 1) the errors are
    scaled by the Birge ratio √(χ²/dof) and the 95 % interval uses Student's t
    with dof = points - 2; otherwise the normal quantile 1.96 is used. The
    slope is called distinguishable from zero when that interval excludes
    zero (with unscaled errors, ``|slope| > 1.96·se``).

    Parameters
    ----------
    levels_grms : array_like
        Excitation level of each run, g_rms.
    means : array_like
        Mean rate of each run, deg/s (or any unit; the slope is that unit per g_rms).
    stds : array_like
        Standard deviation of each run, same unit.
    n_eff : array_like
        Effective sample size of each run.
    baseline : mapping or (mean, std, n_eff), optional
        The quiescent reference, added as a point at 0 g_rms; run bias changes
        are reported relative to it.

    Returns
    -------
    SensitivityResult
    """
    where = "vibration_sensitivity"
    level = _float_array(levels_grms, "levels_grms", where)
    mean = _float_array(means, "means", where)
    std = _float_array(stds, "stds", where)
    neff = _float_array(n_eff, "n_eff", where)
    sizes = {level.size, mean.size, std.size, neff.size}
    if len(sizes) != 1:
        raise ImucharError(
            f"{where}: levels_grms, means, stds and n_eff have {level.size}, {mean.size}, {std.size} and "
            f"{neff.size} values; give one per run"
        )
    if np.any(std < 0) or np.any(neff < 1):
        raise ImucharError(f"{where}: stds must be >= 0 and n_eff >= 1; check the per-run statistics")
    sem = std / np.sqrt(neff)
    change = change_se = None
    if baseline is not None:
        base_mean, base_std, base_neff = _baseline_triplet(baseline, where)
        if base_std < 0 or base_neff < 1:
            raise ImucharError(f"{where}: baseline std must be >= 0 and n_eff >= 1")
        base_sem = base_std / np.sqrt(base_neff)
        change = tuple(float(v) for v in mean - base_mean)
        change_se = tuple(float(v) for v in np.sqrt(sem**2 + base_sem**2))
        level = np.concatenate([[0.0], level])
        mean = np.concatenate([[base_mean], mean])
        std = np.concatenate([[base_std], std])
        neff = np.concatenate([[base_neff], neff])
        sem = np.concatenate([[base_sem], sem])
    if level.size < 2 or np.unique(level).size < 2:
        raise ImucharError(
            f"{where}: a slope needs at least two distinct levels; got {sorted(set(level.tolist()))} g_rms "
            "(add runs or the quiescent baseline)"
        )
    std_se = std / np.sqrt(2.0 * np.maximum(neff - 1.0, 1.0))
    return SensitivityResult(
        levels_grms=tuple(float(v) for v in level),
        bias=_weighted_line(level, mean, sem, where),
        noise=_weighted_line(level, std, std_se, where),
        bias_change_deg_s=change,
        bias_change_se_deg_s=change_se,
        includes_baseline=baseline is not None,
    )
