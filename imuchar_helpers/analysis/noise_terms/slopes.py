"""Local log-log slopes of an ADEV curve with their standard errors, and the reliable points they allow."""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_terms.definitions import one_channel

#: A slope region exists where the local log-log slope of σ is within this of the target.
SLOPE_TOLERANCE = 0.15

#: Only points whose local slope is known to this standard error take part: it keeps the
#: scatter of the few-term long-τ tail from faking a +½ or flat region. Neighbouring
#: regimes differ in slope by ½, so a point of a neighbouring regime reaches the
#: tolerance only by a (0.5 − 0.15)/0.1 = 3.5σ excursion.
SLOPE_SE_MAX = 0.1

#: A fitted term counts as resolved only if it is this many (inflated) standard deviations
#: above zero: on 60 one-hour white-noise records no B, K, Q or R passed, while K of a
#: Half-width, in decades of τ, of the window in which the local slope is fitted
#: (a factor of ≈ 2.2 either side; always at least the two neighbours).
SLOPE_WINDOW_DECADES = 0.35


def local_slopes(result: AllanResult, *, channel=None) -> tuple[np.ndarray, np.ndarray]:
    """Local log-log slope d log σ / d log τ of an ADEV curve, with its standard error.

    The slope at each τ is the least-squares slope of log σ over the points
    within ±``SLOPE_WINDOW_DECADES`` decades (at least the two neighbours). Its
    standard error is taken from the window's two end points, each with
    var(ln σ) ≈ 1/(2·EDF) (σ² ~ χ²_EDF/EDF): adjacent overlapping estimates are
    strongly correlated, so the end points, roughly independent, are the
    honest measure of how well the slope is known.

    Parameters
    ----------
    result : AllanResult
        The Allan deviation; its equivalent degrees of freedom set the standard errors.
    channel : int, optional
        Which column of a multi-channel result (required then).

    Returns
    -------
    (slope, slope_se) : tuple of numpy.ndarray
        Dimensionless, one per τ.
    """
    one, _ = one_channel(result, channel)
    return slopes_of(one.tau_s, one.adev, one.edf)


def slopes_of(tau_s, adev, edf):
    """``(slope, slope_se)`` of σ(τ) given as arrays (see :func:`local_slopes`)."""
    log_tau = np.log10(tau_s)
    log_adev = np.log10(adev)
    var_log = 1.0 / (2.0 * np.maximum(edf, 1e-12) * math.log(10.0) ** 2)
    n = tau_s.size
    slope = np.empty(n)
    slope_se = np.empty(n)
    for i in range(n):
        inside = np.flatnonzero(np.abs(log_tau - log_tau[i]) <= SLOPE_WINDOW_DECADES)
        lo = min(inside[0], max(i - 1, 0))
        hi = max(inside[-1], min(i + 1, n - 1))
        x = log_tau[lo : hi + 1]
        y = log_adev[lo : hi + 1]
        x_centred = x - x.mean()
        slope[i] = float(np.dot(x_centred, y - y.mean()) / np.dot(x_centred, x_centred))
        slope_se[i] = math.sqrt(var_log[lo] + var_log[hi]) / (log_tau[hi] - log_tau[lo])
    return slope, slope_se


def reliable_count(slope_se: np.ndarray) -> int:
    """Length of the leading run of points whose slope is known to ``SLOPE_SE_MAX`` (EDF falls with τ)."""
    unreliable = np.flatnonzero(slope_se > SLOPE_SE_MAX)
    return int(unreliable[0]) if unreliable.size else slope_se.size

