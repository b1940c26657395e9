"""The arrays the vibration statistics accept: finite floats, and a time axis that does not go backwards."""

from __future__ import annotations

import numpy as np

from imuchar_helpers.errors import ImucharError

__all__ = ["float_array", "time_axis"]


def float_array(values, name: str, where: str, *, ndim=(1,)) -> np.ndarray:
    """``values`` as a finite float array of one of the dimensions ``ndim``, or an ImucharError naming ``name``."""
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ImucharError(f"{where}: {name} is not numeric; pass an array of numbers") from None
    if array.ndim not in ndim:
        raise ImucharError(f"{where}: {name} has {array.ndim} dimensions; expected {' or '.join(map(str, ndim))}")
    if not np.all(np.isfinite(array)):
        raise ImucharError(f"{where}: {name} contains NaN or infinite values; drop or fill them first")
    return array


def time_axis(time_s, n: int, where: str) -> np.ndarray:
    """``time_s`` as a finite float array of ``n`` samples that never goes backwards, or an ImucharError."""
    time_s = float_array(time_s, "time_s", where)
    if time_s.size != n:
        raise ImucharError(f"{where}: time_s has {time_s.size} samples but the data has {n}; pass matching arrays")
    steps = np.diff(time_s)
    if np.any(steps < 0):
        bad = time_s[1:][steps < 0][0]
        raise ImucharError(f"{where}: time_s goes backwards at t = {bad:.6g} s; sort the samples by time")
    return time_s
