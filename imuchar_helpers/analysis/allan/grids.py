"""The τ grids of the Allan deviation: integer averaging factors m (τ = m/fs) for a record's length."""

from __future__ import annotations

import math
import warnings

import numpy as np

from imuchar_helpers.errors import ImucharError, ImucharWarning

__all__ = ["DENSE_PER_DECADE", "averaging_factors", "max_averaging_factor"]

#: Points per decade of ``taus="dense"``.
DENSE_PER_DECADE = 20


def max_averaging_factor(n_samples: int) -> int:
    """Largest m with ``n_samples − 2m ≥ 1`` (at least two second differences), as allantools keeps."""
    return (int(n_samples) - 1) // 2


def averaging_factors(n_samples: int, fs: float, taus="octave", *, overlapping: bool = True) -> np.ndarray:
    """Integer averaging factors m (τ = m/fs) for a record of ``n_samples`` rate samples.

    Parameters
    ----------
    n_samples : int
        Number of rate samples N.
    fs : float
        Sampling rate, Hz.
    taus : {"octave", "decade", "dense"} or int or array_like
        * ``"octave"``: m = 1, 2, 4, 8, ... (allantools "octave").
        * ``"decade"``: m = 1, 2, 4, 10, 20, 40, 100, ... (1, 2, 4 × 10^k, the
          Stable32-like spacing of allantools "decade").
        * ``"dense"``: ``DENSE_PER_DECADE`` (20) log-spaced points per decade;
          an int k gives k per decade. Rounded to unique integers, so short τ
          has fewer points (m = 1, 2, 3, ...), and the last point is m_max.
        * array_like: explicit τ in seconds, rounded to the nearest integer m
          (half to even, like allantools); duplicates are removed and τ outside
          [1/fs, m_max/fs] is dropped with an :class:`ImucharWarning`.

        In all cases m ≤ m_max = ⌊(N − 1)/2⌋ (N − 2m ≥ 1, at least two
        overlapping second differences).
    overlapping : bool, default True
        For the non-overlapping estimator, m is further limited to
        ⌊N/m⌋ − 1 ≥ 2 (at least two non-overlapping second differences), the
        range allantools.adev keeps.

    Returns
    -------
    numpy.ndarray
        Sorted unique int64 averaging factors.
    """
    m_max = max_averaging_factor(n_samples)
    if m_max < 1:
        raise ImucharError(
            f"record too short for Allan deviation: {n_samples} samples, need at least 3 (N − 2m ≥ 1 at m = 1)"
        )
    if isinstance(taus, str):
        kind = taus.lower()
        if kind == "octave":
            m = 2 ** np.arange(int(math.floor(math.log2(m_max))) + 1)
        elif kind == "decade":
            decades = 10 ** np.arange(int(math.floor(math.log10(m_max))) + 1)
            m = np.outer(decades, [1, 2, 4]).ravel()
        elif kind == "dense":
            m = _log_spaced(m_max, DENSE_PER_DECADE)
        else:
            raise ImucharError(
                f"taus={taus!r} is not a known grid; use 'octave', 'decade', 'dense', a per-decade count or "
                f"an array of τ in seconds"
            )
    elif isinstance(taus, (int, np.integer)) and not isinstance(taus, bool):
        if taus < 1:
            raise ImucharError(f"taus={taus}: a per-decade point count must be ≥ 1")
        m = _log_spaced(m_max, int(taus))
    else:
        try:
            tau_values = np.atleast_1d(np.asarray(taus, dtype=np.float64))
        except (TypeError, ValueError):
            raise ImucharError(f"taus={taus!r} is not a grid name or an array of τ in seconds") from None
        if tau_values.ndim != 1 or tau_values.size == 0:
            raise ImucharError(f"taus must be a non-empty 1-D array of τ in seconds, got shape {tau_values.shape}")
        with np.errstate(invalid="ignore"):
            m_float = np.round(tau_values * fs)
        keep = np.isfinite(m_float) & (m_float >= 1) & (m_float <= m_max)
        if not keep.all():
            warnings.warn(
                f"allan_deviation: dropped {int((~keep).sum())} of {tau_values.size} τ outside the usable range "
                f"{1 / fs:g}–{m_max / fs:g} s (m = 1..{m_max} for {n_samples} samples at {fs:g} Hz)",
                ImucharWarning,
                stacklevel=3,
            )
        if not keep.any():
            raise ImucharError(
                f"no τ in {tau_values.tolist()[:5]} fits a record of {n_samples} samples at {fs:g} Hz; "
                f"usable τ is {1 / fs:g}–{m_max / fs:g} s"
            )
        m = m_float[keep]
    m = np.unique(np.asarray(m, dtype=np.int64))
    m = m[(m >= 1) & (m <= m_max)]
    if not overlapping:
        m = m[n_samples // m - 1 >= 2]
        if m.size == 0:
            raise ImucharError(
                f"record too short for non-overlapping Allan deviation: {n_samples} samples, need at least 3"
            )
    return m


def _log_spaced(m_max: int, per_decade: int) -> np.ndarray:
    if m_max == 1:
        return np.array([1])
    count = int(math.ceil(per_decade * math.log10(m_max))) + 1
    return np.unique(np.round(np.logspace(0.0, math.log10(m_max), count)).astype(np.int64))
