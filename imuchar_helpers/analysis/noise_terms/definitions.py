"""The IEEE 952 terms: names, lines and shapes, unit systems, the report-unit view of a term set, and the checks.

See the package docstring (:mod:`imuchar_helpers.analysis.noise_terms`) for the model and its table.
"""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult, chi2_bounds
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import Term, TermSet
from imuchar_helpers.units import DEG_S_RT_S_TO_DEG_H_RT_H, STANDARD_GRAVITY_M_S2

#: What a table shows where there is no value at all.
NO_VALUE = "—"

#: √(2 ln 2 / π): the flat Allan floor of bias instability is this × B (IEEE 952 Table C.1).
BIAS_INSTABILITY_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)  # 0.66435...


TERM_NAMES = ("Q", "N", "B", "K", "R")

#: target σ slope, read-off τ (s) of each term; B is read at the minimum instead.
LINES = {"Q": (-1.0, math.sqrt(3.0)), "N": (-0.5, 1.0), "K": (0.5, 3.0), "R": (1.0, math.sqrt(2.0))}

#: Per-term σ(τ) shapes of the model: term σ² = coefficient² × shape(τ).
SHAPES = {
    "Q": lambda tau: 3.0 / tau**2,
    "N": lambda tau: 1.0 / tau,
    "B": lambda tau: np.full_like(tau, 2.0 * math.log(2.0) / math.pi),
    "K": lambda tau: tau / 3.0,
    "R": lambda tau: tau**2 / 2.0,
}

_RAD_TO_DEG = 180.0 / math.pi

#: rate unit -> (kind, rate unit, factor to degrees (gyro) or 1 (accel), raw units of Q, N, B, K, R)
UNIT_SYSTEMS = {
    "deg/s": ("gyro", "deg/s", 1.0, ("deg", "deg/√s", "deg/s", "deg/s/√s", "deg/s²")),
    "rad/s": ("gyro", "rad/s", _RAD_TO_DEG, ("rad", "rad/√s", "rad/s", "rad/s/√s", "rad/s²")),
    "m/s²": ("accel", "m/s²", 1.0, ("m/s", "m/s/√s", "m/s²", "m/s²/√s", "m/s³")),
}

# report name -> (IEEE symbol, scale from the raw value in the unit system's base unit, unit)
_GYRO_REPORT = {
    "quantization_deg": ("Q", 1.0, "deg"),
    "arw_deg_rt_hr": ("N", 60.0, "deg/√h"),
    "bias_instability_deg_hr": ("B", 3600.0, "deg/h"),
    "rrw_deg_hr_rt_hr": ("K", DEG_S_RT_S_TO_DEG_H_RT_H, "deg/h/√h"),
    "rate_ramp_deg_hr2": ("R", 3600.0**2, "deg/h²"),
}
_ACCEL_REPORT = {
    "quantization_m_s": ("Q", 1.0, "m/s"),
    "vrw_m_s_rt_hr": ("N", 60.0, "m/s/√h"),
    "bias_instability_m_s2": ("B", 1.0, "m/s²"),
    "bias_instability_mg": ("B", 1.0 / (STANDARD_GRAVITY_M_S2 * 1e-3), "mg"),
    "accel_random_walk_m_s2_rt_hr": ("K", 60.0, "m/s²/√h"),
    "accel_ramp_m_s3": ("R", 1.0, "m/s³"),
}


def unit_system(rate_unit: str) -> tuple:
    """The unit system of ``rate_unit``: (kind, rate unit, factor to degrees, raw units of Q, N, B, K, R)."""
    if rate_unit not in UNIT_SYSTEMS:
        raise ImucharError(f"rate_unit={rate_unit!r} is not known; use one of {sorted(UNIT_SYSTEMS)}")
    return UNIT_SYSTEMS[rate_unit]


def sensor_kind(terms: TermSet) -> str:
    """"gyro" or "accel": the sensor whose rate unit ``terms`` are in."""
    return unit_system(terms.rate_unit)[0]


def report_terms(terms: TermSet) -> dict[str, Term]:
    """The IEEE 952 terms ``terms`` (raw, in its rate unit) in report units, keyed by unit-carrying names.

    The raw coefficients ``Q``, ``N``, ``B``, ``K``, ``R`` are in the rate unit U: Q in U·s, N in U·√s, B in U,
    K in U/√s, R in U/s (deg, deg/√s, deg/s, deg/s/√s, deg/s² for a gyro in deg/s). The report names:

    * gyro (``rate_unit`` "deg/s" or "rad/s"): ``quantization_deg``, ``arw_deg_rt_hr`` (60·N),
      ``bias_instability_deg_hr`` (3600·B), ``rrw_deg_hr_rt_hr`` (216000·K), ``rate_ramp_deg_hr2`` (3600²·R);
    * accelerometer (``rate_unit`` "m/s²"): ``quantization_m_s``, ``vrw_m_s_rt_hr`` (60·N),
      ``bias_instability_m_s2`` (B), ``bias_instability_mg`` (B / 9.80665e-3), ``accel_random_walk_m_s2_rt_hr``
      (60·K), ``accel_ramp_m_s3`` (R).
    """
    kind, _, to_deg, _ = unit_system(terms.rate_unit)
    table = _GYRO_REPORT if kind == "gyro" else _ACCEL_REPORT
    return {name: terms[symbol].scaled(scale * to_deg, unit) for name, (symbol, scale, unit) in table.items()}


def report_term(terms: TermSet, symbol: str) -> tuple[str, Term]:
    """The first report-unit entry of an IEEE symbol, e.g. ("arw_deg_rt_hr", term) for "N"."""
    table = _GYRO_REPORT if sensor_kind(terms) == "gyro" else _ACCEL_REPORT
    name = next(name for name, (sym, _, _) in table.items() if sym == symbol)
    return name, report_terms(terms)[name]


def report_json(terms: TermSet) -> dict:
    """``{report_name: {"value", "lower", "upper", "method", "reason", "unit"}}`` (:func:`report_terms`), JSON-able."""
    return {name: term.to_json() for name, term in report_terms(terms).items()}


def one_channel(result: AllanResult, channel) -> tuple[AllanResult, int | None]:
    """The 1-D result of ``channel`` and its index (None for a 1-D result), checked for at least 3 τ points."""
    if not isinstance(result, AllanResult):
        raise ImucharError(f"expected an AllanResult from allan_deviation, got {type(result).__name__}")
    if result.adev.ndim == 1:
        if channel not in (None, 0):
            raise ImucharError(f"channel={channel!r}: the Allan result has one channel; pass channel=None")
        one, index = result, None
    else:
        if channel is None:
            raise ImucharError(
                f"the Allan result has {result.n_channels} channels; pass channel=0..{result.n_channels - 1}"
            )
        one, index = result.channel(int(channel)), int(channel)
    if one.tau_s.size < 3:
        raise ImucharError(
            f"noise terms need at least 3 τ points, the Allan result has {one.tau_s.size}; use a longer record "
            f"or taus='dense'"
        )
    if not (np.all(one.adev > 0) and np.all(np.isfinite(one.adev))):
        raise ImucharError("the Allan deviation has zero or non-finite points (a constant channel?); check the data")
    return one, index


def subset(one: AllanResult, keep: np.ndarray) -> AllanResult:
    """The 1-D result at the τ ``keep`` selects (indices or a mask)."""
    return AllanResult(
        tau_s=one.tau_s[keep], adev=one.adev[keep], lower=one.lower[keep], upper=one.upper[keep],
        n_terms=one.n_terms[keep], edf=one.edf[keep], fs_hz=one.fs_hz, confidence=one.confidence,
        overlapping=one.overlapping, noise_model=one.noise_model, m=one.m[keep],
    )


def envelope_upper(one: AllanResult, symbol: str) -> float:
    """Model-free upper bound: a term's own σ curve cannot exceed the measured curve anywhere.

    The bound is the minimum over τ of the term's line through each point's
    upper χ² bound. Taking a minimum over n points would make one-point bounds
    too low, so each point's bound is at the Bonferroni level
    1 − (1 − confidence)/n, which makes the minimum hold at ``confidence``.
    """
    level = 1.0 - (1.0 - one.confidence) / one.tau_s.size
    _, upper = chi2_bounds(one.adev, one.edf, level)
    if symbol == "B":
        return float(np.min(upper) / BIAS_INSTABILITY_FACTOR)
    target, tau_read = LINES[symbol]
    return float(np.min(upper * (tau_read / one.tau_s) ** target))


def term_label(symbol: str) -> str:
    """A term's name in a table or legend, with its log-log slope (e.g. "white noise N (−½ slope)")."""
    return {
        "Q": "quantization (−1 slope)",
        "N": "white noise N (−½ slope)",
        "B": "bias instability (flat minimum)",
        "K": "random walk K (+½ slope)",
        "R": "ramp (+1 slope)",
    }[symbol]


def verdict(term: dict | None, datasheet: float | None) -> str:
    """Measured term against its datasheet value, judged with the term's confidence bounds.

    "consistent" when the datasheet value lies within the bounds; "better" or
    "worse" (with the ratio) when the whole interval lies below or above it.
    """
    if not term or term.get("value") is None:
        return "not resolved" if term else NO_VALUE
    if datasheet is None:
        return "no datasheet value"
    value, lower, upper = term["value"], term.get("lower"), term.get("upper")
    lower = value if lower is None else lower
    upper = value if upper is None else upper
    if lower <= datasheet <= upper:
        return "consistent with datasheet"
    ratio = value / datasheet
    return f"better than datasheet ({ratio:.2f}×)" if upper < datasheet else f"worse than datasheet ({ratio:.2f}×)"
