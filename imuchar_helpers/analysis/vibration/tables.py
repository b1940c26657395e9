"""Per-segment statistics of a vibration record, with the effective sample size behind each standard error."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.vibration.checks import float_array, time_axis
from imuchar_helpers.analysis.vibration.series import cumulative_angle
from imuchar_helpers.errors import ImucharError

__all__ = ["STAT_COLUMNS", "effective_sample_size", "segment_statistics"]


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
    data = float_array(x, "x", where)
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
    time_s = time_axis(time_s, len(frame), where)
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
