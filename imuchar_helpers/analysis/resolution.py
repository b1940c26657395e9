"""The output resolution of a channel (its LSB) found from its values, and what it does to the Allan curve.

Split from :mod:`~imuchar_helpers.analysis.noise_model`, which re-exports :func:`detect_resolution` and
:class:`Resolution`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import plain


@dataclass(frozen=True)
class Resolution:
    """Quantization of a channel: LSB (``unit``; None when the data look continuous), levels, noise in LSB."""

    lsb: float | None
    unit: str
    levels: int
    noise_to_lsb: float | None
    warning: str | None = None

    def to_dict(self) -> dict:
        """The resolution as plain JSON types."""
        return {
            "lsb": plain(self.lsb),
            "unit": self.unit,
            "levels": int(self.levels),
            "noise_to_lsb": plain(self.noise_to_lsb),
            "warning": self.warning,
        }


#: More distinct values than this share of the samples: the data look continuous.
_CONTINUOUS_SHARE = 0.2

#: Noise below this many LSB gets a warning.
NOISE_LSB_WARNING = 2.0


def detect_resolution(x, *, unit: str) -> Resolution:
    """Quantization step (LSB) of a channel, found from its values.

    The distinct values are sorted and merged within a float tolerance
    (2e-7 of the largest magnitude or 1e-9 of the range, whichever is larger,
    so codes scaled to units and stored as decimal text or float32 are not
    split); the LSB is the greatest common step of their
    differences: the smallest difference, or a unit fraction of it (1/2 .. 1/10),
    that every difference is an integer multiple of (to 5 %), refined by
    least squares over all differences. The data look continuous (``lsb``
    None) when more than 20 % of the samples are distinct values or no common
    step exists.

    The noise in LSB is the sample-to-sample noise std(Δx)/√2 (insensitive to
    slow drift) divided by the LSB. Below 2 LSB the quantizer is not a small
    additive noise (Widrow's q²/12 model needs the signal to span several
    levels), and the white-noise term N read from the Allan curve is then
    partly, or mostly, quantization: the ``warning`` says so.

    Parameters
    ----------
    x : array_like
        One channel's samples.
    unit : str
        Unit of ``x`` (names the LSB).

    Returns
    -------
    Resolution
    """
    try:
        values = np.asarray(x, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ImucharError("detect_resolution: x is not numeric; pass one channel's samples") from None
    values = values[np.isfinite(values)]
    if values.size < 3:
        raise ImucharError(f"detect_resolution: need at least 3 finite samples, got {values.size}")
    unique = np.unique(values)
    span = float(unique[-1] - unique[0])
    if span == 0:
        return Resolution(None, unit, 1, None, "the channel is constant: no noise to measure")
    # Float noise: decimal text or float32 storage moves k·LSB by up to ~1e-7 of the magnitude.
    tolerance = max(1e-9 * span, 2e-7 * float(np.max(np.abs(unique))))
    gaps = np.diff(unique)
    keep = np.concatenate([[True], gaps > tolerance])
    levels_values = unique[keep]
    levels = int(levels_values.size)
    noise = float(np.std(np.diff(values)) / math.sqrt(2.0))
    if levels > _CONTINUOUS_SHARE * values.size or levels < 2:
        return Resolution(None, unit, int(unique.size), None, None)  # continuous: every distinct value counts
    diffs = np.diff(levels_values)
    smallest = float(diffs.min())
    lsb = None
    for divisor in range(1, 11):
        step = smallest / divisor
        ratio = diffs / step
        if np.max(np.abs(ratio - np.round(ratio))) < 0.05:
            k = np.round(ratio)
            lsb = float(diffs.sum() / k.sum())
            break
    if lsb is None:
        return Resolution(None, unit, levels, None, None)
    noise_to_lsb = noise / lsb
    warning = None
    if noise_to_lsb < NOISE_LSB_WARNING:
        warning = (
            f"noise is {noise_to_lsb:.2g} LSB (LSB {lsb:.4g} {unit}, {levels} levels): below {NOISE_LSB_WARNING:g} LSB "
            f"quantization is not a small added noise, so the white-noise term N from the Allan curve includes the "
            f"quantizer's own q²/12 per sample (√(1/12) = 0.29 LSB) and, below about 1 LSB, mostly measures the "
            f"quantizer, not the sensor; treat N as an upper estimate of the sensor's"
        )
    return Resolution(lsb, unit, levels, noise_to_lsb, warning)
