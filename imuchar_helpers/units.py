"""Units, axes and physical constants, defined once for every layer.

Readers convert every gyro to deg/s and every accelerometer to m/s² (``SI_UNITS``);
the factors below take each accepted unit there.
"""

from __future__ import annotations

import math

#: The axis names of a three-axis sensor, in column order.
AXES = ("x", "y", "z")
#: The sensors a device may carry.
SENSORS = ("gyro", "accel")

#: Standard gravity, m/s² (CGPM 1901), for accelerometers reporting in g (1 mg = 9.80665e-3 m/s²).
STANDARD_GRAVITY_M_S2 = 9.80665

#: Factor from each accepted gyro unit to deg/s.
GYRO_UNITS_TO_DEG_S = {"deg/s": 1.0, "rad/s": 180.0 / math.pi, "deg/h": 1.0 / 3600.0}
#: Factor from each accepted accelerometer unit to m/s².
ACCEL_UNITS_TO_M_S2 = {"m/s^2": 1.0, "g": STANDARD_GRAVITY_M_S2, "mg": STANDARD_GRAVITY_M_S2 / 1000.0}
#: Factor from each accepted time unit to s.
TIME_UNITS_TO_S = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}

SENSOR_UNITS = {"gyro": GYRO_UNITS_TO_DEG_S, "accel": ACCEL_UNITS_TO_M_S2}
#: The unit every reader returns, per sensor.
SI_UNITS = {"gyro": "deg/s", "accel": "m/s^2"}

#: deg/s·√s (the K line's value at τ = 3 s) to deg/h/√h: 3600 · 60.
DEG_S_RT_S_TO_DEG_H_RT_H = 216000.0

#: Plausible gyro white-noise levels (angle random walk), deg/√h: from navigation-grade FOG to the noisiest MEMS.
PLAUSIBLE_ARW_DEG_RT_HR = (0.01, 20.0)
#: The largest plausible |bias| of a gyro at rest, deg/s (consumer MEMS parts reach a few deg/s).
PLAUSIBLE_GYRO_BIAS_DEG_S = 20.0


def white_noise_std(values):
    """Per-sample white-noise standard deviation of each column, from its first differences.

    ``1.4826 · MAD(Δx) / √2``: the difference of two samples carries twice the white-noise
    variance and cancels a constant or slowly varying signal, so the estimate holds while
    the sensor moves slowly, and the median keeps it from the spikes. A quantized channel
    whose steps are mostly zero falls back to the standard deviation of the differences.
    """
    import numpy as np

    x = np.asarray(values, dtype=float)
    x = x.reshape(x.shape[0], -1)
    d = np.diff(x, axis=0)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    robust = 1.4826 * mad / math.sqrt(2.0)
    fallback = d.std(axis=0) / math.sqrt(2.0)
    return np.where(mad > 0, robust, fallback)


def gyro_unit_plausibility(noise_std: float, bias: float, sample_rate_hz: float) -> dict:
    """How plausible each gyro unit makes a static record: ``{unit: (arw_deg_rt_h, bias_deg_s, plausible)}``.

    ``noise_std`` is the per-sample white-noise standard deviation and ``bias`` the
    largest |mean| over the axes, both as the numbers stand in the file. Under each
    candidate unit the white-noise level (angle random walk, 60·σ/√fs deg/√h) must fall
    in ``PLAUSIBLE_ARW_DEG_RT_HR`` and the bias under ``PLAUSIBLE_GYRO_BIAS_DEG_S`` for the
    unit to be plausible. rad/s and deg/s differ by 57.3×, deg/s and deg/h by 3600×, so a
    unit read wrongly moves the noise well out of the band in most cases.
    """
    low, high = PLAUSIBLE_ARW_DEG_RT_HR
    out = {}
    for unit, factor in GYRO_UNITS_TO_DEG_S.items():
        arw = 60.0 * noise_std * factor / math.sqrt(sample_rate_hz)
        out[unit] = (arw, bias * factor, bool(low <= arw <= high and bias * factor <= PLAUSIBLE_GYRO_BIAS_DEG_S))
    return out


def gyro_unit_evidence(values, sample_rate_hz: float) -> dict:
    """:func:`gyro_unit_plausibility` of the raw numbers ``values`` (n × axes, as in the file).

    σ is :func:`white_noise_std`, the median over the axes; the bias the largest |mean|.
    """
    import numpy as np

    x = np.asarray(values, dtype=float)
    x = x.reshape(x.shape[0], -1)
    return gyro_unit_plausibility(float(np.median(white_noise_std(x))), float(np.max(np.abs(x.mean(axis=0)))),
                                  sample_rate_hz)

#: The still detector's thresholds, in physical units (:mod:`imuchar_helpers.analysis.stillness`); a layout's
#: ``[stillness]`` table or a run's ``stillness = {...}`` in the manifest overrides any of them.
STILLNESS_DEFAULTS = {
    "window_s": 0.5,              # the short window, s (at least 16 samples)
    "gyro_rate_deg_s": 1.0,       # a window's gyro mean further than this from the still bias (any axis) moves
    "gyro_spread_deg_s": 0.5,     # a window's gyro spread beyond its white noise (any axis) above this moves
    "accel_deviation_m_s2": 0.5,  # a window's mean |specific force| further than this from local gravity moves
    "accel_spread_m_s2": 0.05,    # a window's accelerometer spread beyond its white noise (any axis) above this moves
    # a window's accelerometer standard deviation (any axis, any frequency) above this moves
    "accel_vibration_m_s2": 1.0,
    "gravity_m_s2": STANDARD_GRAVITY_M_S2,  # local gravity
    "min_still_s": 0.5,           # a still span shorter than this is not used
}
