"""The rate records the Allan functions accept: a float64 (n_samples, n_channels) matrix with no NaN/inf."""

from __future__ import annotations

import numpy as np

from imuchar_helpers.errors import ImucharError

__all__ = ["CHECK_BLOCK", "as_rate_matrix", "raise_nonfinite"]

#: Samples per block of the validation and resampling passes (8 MiB of float64).
CHECK_BLOCK = 1 << 20


def raise_nonfinite(values: np.ndarray, where: str) -> None:
    """Raise an ImucharError naming the first channel of ``values`` (n_samples, n_channels) with NaN/inf, if any."""
    # Channel by channel in blocks (no full-length boolean array); only a bad channel is looked at whole.
    bad_channel = next((j for j in range(values.shape[1]) for s in range(0, values.shape[0], CHECK_BLOCK)
                        if not np.isfinite(values[s:s + CHECK_BLOCK, j]).all()), None)
    if bad_channel is None:
        return
    bad = np.flatnonzero(~np.isfinite(values[:, bad_channel]))
    raise ImucharError(
        f"{where}: channel {bad_channel} has {bad.size} NaN/inf values (first at sample {int(bad[0])}); "
        f"remove or fill gaps before Allan analysis"
    )


def as_rate_matrix(rate, where: str, *, check_finite: bool = True) -> tuple[np.ndarray, bool]:
    """The rate as a float64 (n_samples, n_channels) array, and whether the input was 1-D."""
    try:
        values = np.asarray(rate, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ImucharError(f"{where}: rate is not numeric ({exc}); pass a 1-D or 2-D array of rates") from None
    if values.ndim == 1:
        one_d = True
        values = values[:, None]
    elif values.ndim == 2:
        one_d = False
        if values.shape[1] > values.shape[0]:
            raise ImucharError(
                f"{where}: rate has shape {values.shape}, more channels than samples; channels must be columns "
                f"(n_samples × n_channels), pass rate.T"
            )
    else:
        raise ImucharError(
            f"{where}: rate has {values.ndim} dimensions (shape {values.shape}); pass a 1-D channel or a 2-D "
            f"(n_samples × n_channels) array"
        )
    if values.shape[1] == 0:
        raise ImucharError(f"{where}: rate has no channels (shape {values.shape})")
    if check_finite:
        raise_nonfinite(values, where)
    return values, one_d
