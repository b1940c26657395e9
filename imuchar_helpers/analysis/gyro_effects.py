"""Sensor effects of the gyro model: quantization, saturation and the second-order dynamics H(s).

The elementwise output stages and the sensor dynamics of the simulator in
:mod:`imuchar_helpers.analysis.gyro_model` (whose docstring explains the chain
and the choice of discretisation), which re-exports every public name here.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from imuchar_helpers.errors import ImucharError, positive_number

__all__ = ["DISCRETIZATIONS", "quantize", "saturate", "dynamics_transfer_function", "discretize_dynamics"]

#: The discretisations of H(s) that :func:`discretize_dynamics` knows.
DISCRETIZATIONS = ("zoh", "foh", "bilinear")


# --------------------------------------------------------------------------- quantization, saturation, dynamics


def quantize(rate_deg_s, resolution_deg_s: float) -> np.ndarray:
    """Round a rate to the nearest multiple of the LSB.

    Parameters
    ----------
    rate_deg_s : array_like
        Rate, deg/s.
    resolution_deg_s : float
        LSB, deg/s; 0 returns the input unchanged (no quantizer).

    Returns
    -------
    numpy.ndarray
        ``LSB · round(rate/LSB)``, deg/s; the error is at most LSB/2 and is
        unbiased for a smooth input (unlike truncation, which biases by −LSB/2).
    """
    rate = np.asarray(rate_deg_s, dtype=float)
    if resolution_deg_s < 0 or not math.isfinite(resolution_deg_s):
        raise ImucharError(f"resolution_deg_s must be zero or positive, got {resolution_deg_s!r}")
    if resolution_deg_s == 0:
        return rate.copy()
    return np.round(rate / resolution_deg_s) * resolution_deg_s


def saturate(rate_deg_s, range_deg_s: float | None, *, resolution_deg_s: float = 0.0) -> np.ndarray:
    """Clip a rate to the measurement range.

    Parameters
    ----------
    rate_deg_s : array_like
        Rate, deg/s.
    range_deg_s : float or None
        Range, ±deg/s; ``None`` means no saturation.
    resolution_deg_s : float, optional
        LSB, deg/s. With an LSB the limit is the largest multiple of it not
        beyond the range (the largest code), so a clipped sample stays on the
        LSB grid; for the default 16-bit LSB (2·range/2¹⁶) that is the range itself.

    Returns
    -------
    numpy.ndarray
        The clipped rate, deg/s, never beyond ±range.
    """
    rate = np.asarray(rate_deg_s, dtype=float)
    if range_deg_s is None:
        return rate.copy()
    limit = float(range_deg_s)
    if resolution_deg_s > 0:
        # the 1e-9 keeps an exact multiple (range/LSB = 32768) from flooring one code low
        limit = math.floor(limit / resolution_deg_s + 1e-9) * resolution_deg_s
        limit = min(limit, float(range_deg_s))
    return np.clip(rate, -limit, limit)


def dynamics_transfer_function(natural_frequency_hz: float, damping: float) -> signal.TransferFunction:
    """The continuous sensor dynamics H(s) = ωn²/(s² + 2ζωn s + ωn²), unit DC gain.

    Parameters
    ----------
    natural_frequency_hz : float
        Natural frequency fn, Hz (ωn = 2π·fn rad/s).
    damping : float
        Damping ratio ζ.

    Returns
    -------
    scipy.signal.TransferFunction
        Continuous-time H(s), s in rad/s.
    """
    wn = 2.0 * math.pi * positive_number(natural_frequency_hz, "natural_frequency_hz")
    zeta = positive_number(damping, "damping")
    return signal.TransferFunction([wn**2], [1.0, 2.0 * zeta * wn, wn**2])


def discretize_dynamics(natural_frequency_hz: float, damping: float, fs: float, *, method: str = "zoh"):
    """Discrete-time coefficients of the sensor dynamics H(s) at sampling rate ``fs``.

    Parameters
    ----------
    natural_frequency_hz : float
        Natural frequency, Hz.
    damping : float
        Damping ratio.
    fs : float
        Sampling rate, Hz.
    method : {"zoh", "foh", "bilinear"}
        ``"zoh"``: zero-order hold, exact for a rate held over each sample
        (default; see the :mod:`~imuchar_helpers.analysis.gyro_model` docstring). ``"foh"``: triangle hold, exact for
        a piecewise-linear rate. ``"bilinear"``: Tustin map prewarped so the
        response at ωn is exact; needs ωn below Nyquist.

    Returns
    -------
    (b, a) : tuple of numpy.ndarray
        Numerator and denominator in z⁻¹ for :func:`scipy.signal.lfilter`;
        dimensionless (deg/s in, deg/s out), with ``sum(b)/sum(a) = 1``.
    """
    fs = positive_number(fs, "fs")
    tf = dynamics_transfer_function(natural_frequency_hz, damping)
    num, den = tf.num, tf.den
    if method in ("zoh", "foh"):
        b, a, _ = signal.cont2discrete((num, den), 1.0 / fs, method=method)
        b, a = np.ravel(b), np.ravel(a)
    elif method == "bilinear":
        wn = 2.0 * math.pi * natural_frequency_hz
        if wn >= math.pi * fs:
            raise ImucharError(
                f"bilinear discretisation needs the natural frequency ({natural_frequency_hz:.4g} Hz) below Nyquist "
                f"({fs / 2:.4g} Hz); use method='zoh' or sample faster"
            )
        # Tustin with the substitution constant chosen so H(e^{jωn T}) = H(jωn)
        b, a = signal.bilinear(num, den, fs=wn / (2.0 * math.tan(wn / (2.0 * fs))))
    else:
        raise ImucharError(f"unknown discretisation method {method!r}; use one of {', '.join(DISCRETIZATIONS)}")
    # cont2discrete leaves round-off in a leading numerator zero and the DC gain; fix both exactly
    b = np.where(np.abs(b) < 1e-14 * np.max(np.abs(b)), 0.0, b)
    b = b * (np.sum(a) / np.sum(b))
    return b, a
