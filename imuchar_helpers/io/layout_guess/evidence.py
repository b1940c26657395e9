"""Units from a recording's values: a time column's from its steps (or epoch magnitudes), an accelerometer's from
gravity at rest, a gyro's from its noise and bias sizes.
"""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.io.validation import guess_time_unit
from imuchar_helpers.units import PLAUSIBLE_ARW_DEG_RT_HR, STANDARD_GRAVITY_M_S2, gyro_unit_evidence

#: Sample rates an IMU is usually logged at lie around this, Hz (the guess of a time unit prefers it).
_TYPICAL_RATE_HZ = 200.0
_TYPICAL_ARW_DEG_RT_HR = math.sqrt(PLAUSIBLE_ARW_DEG_RT_HR[0] * PLAUSIBLE_ARW_DEG_RT_HR[1])


def time_unit_from_values(column: np.ndarray, n_rows: float | None = None) -> tuple[str, str]:
    """A time column's unit from its values: epoch magnitudes first, then the rules of
    :func:`imuchar_helpers.io.validation.guess_time_unit` (a plausible rate, and a plausible span of ``n_rows``).
    """
    first = float(np.nanmedian(column[: min(column.size, 50)]))
    for unit, epoch in (("s", 1e9), ("ms", 1e12), ("us", 1e15), ("ns", 1e18)):
        if 0.8 * epoch < abs(first) < 4 * epoch:
            return unit, f"values near {first:.3g} are Unix epoch {unit}"
    steps = np.diff(column)
    step = float(np.median(steps[steps > 0])) if (steps > 0).any() else 0.0
    if step <= 0:
        return "s", "nothing (the column does not increase): CHECK"
    factors = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
    unit = guess_time_unit(step, n_rows) or guess_time_unit(step)
    if unit is None:
        unit = min(factors, key=lambda u: abs(math.log(1.0 / (step * factors[u]) / _TYPICAL_RATE_HZ)))
        return (
            unit,
            f"a median step of {step:g}, {1.0 / (step * factors[unit]):.4g} Hz if in {unit}, though no unit gives an "
            "IMU's rate: CHECK",
        )
    span = f", {n_rows * step * factors[unit]:.4g} s in all" if n_rows else ""
    return unit, f"a median step of {step:g}, {1.0 / (step * factors[unit]):.4g} Hz if in {unit}{span}"


def accel_unit(block: np.ndarray) -> tuple[str, str]:
    """An accelerometer's unit from its magnitude at rest (|mean| of the mapped axes)."""
    magnitude = float(np.linalg.norm(np.nanmean(block, axis=0)))
    axes = block.shape[1]
    rest = "(assumes the record starts at rest)"
    if abs(magnitude - STANDARD_GRAVITY_M_S2) < 2:
        return "m/s^2", f"|mean| = {magnitude:.4g}, gravity in m/s^2 {rest}"
    if abs(magnitude - 1) < 0.2:
        return "g", f"|mean| = {magnitude:.4g}, gravity in g {rest}"
    if abs(magnitude - 1000) < 200:
        return "mg", f"|mean| = {magnitude:.4g}, gravity in mg {rest}"
    if axes < 3:
        return "m/s^2", (f"nothing: {axes} axis/axes cannot show |g| (|mean| = {magnitude:.4g}); default m/s^2, CHECK")
    return "m/s^2", f"nothing (|mean| = {magnitude:.4g} is not gravity in any unit): default m/s^2, CHECK"


def gyro_unit(block: np.ndarray, rate_hz: float | None) -> tuple[str, str]:
    """A gyro's unit from its noise and bias sizes (see :func:`imuchar_helpers.units.gyro_unit_evidence`)."""
    fs = rate_hz or 100.0
    assumed = "" if rate_hz else " at an assumed 100 Hz (no rate known)"
    evidence = gyro_unit_evidence(block, fs)
    plausible = [u for u, (_, _, ok) in evidence.items() if ok]
    pool = plausible or list(evidence)
    unit = min(pool, key=lambda u: abs(math.log(max(evidence[u][0], 1e-300) / _TYPICAL_ARW_DEG_RT_HR)))
    arw, bias, _ = evidence[unit]
    told = f"noise {arw:.3g} deg/√h and |bias| {bias:.3g} deg/s if in {unit}{assumed}"
    others = "; ".join(f"{u}: {evidence[u][0]:.3g} deg/√h, {evidence[u][1]:.3g} deg/s" for u in evidence if u != unit)
    if len(plausible) == 1:
        return unit, f"{told}, the only plausible unit ({others})"
    if plausible:
        return unit, f"{told}, closest to a typical MEMS of the plausible units ({others}); CHECK"
    return unit, f"{told}; no unit is plausible (a moving record?) ({others}); CHECK"
