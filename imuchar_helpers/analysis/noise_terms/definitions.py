"""The IEEE 952 terms: names, lines and shapes, unit systems, the term and term-set types, and their checks.

See the package docstring (:mod:`imuchar_helpers.analysis.noise_terms`) for the model and its table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult, chi2_bounds
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import plain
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

# units key -> (kind, rate unit, factor to degrees (gyro) or 1 (accel), raw units of Q, N, B, K, R)
UNIT_SYSTEMS = {
    "gyro_deg_s": ("gyro", "deg/s", 1.0, ("deg", "deg/√s", "deg/s", "deg/s/√s", "deg/s²")),
    "gyro_rad_s": ("gyro", "rad/s", _RAD_TO_DEG, ("rad", "rad/√s", "rad/s", "rad/s/√s", "rad/s²")),
    "accel_m_s2": ("accel", "m/s²", 1.0, ("m/s", "m/s/√s", "m/s²", "m/s²/√s", "m/s³")),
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


@dataclass(frozen=True)
class NoiseTerm:
    """One noise coefficient with its confidence bounds.

    Attributes
    ----------
    value : float or None
        The estimate, in ``unit``; None when the term is not resolved.
    lower, upper : float or None
        Confidence bounds in ``unit`` (at the ADEV result's confidence level).
        An unresolved term may still carry an ``upper`` bound.
    unit : str
        Unit of ``value``, ``lower`` and ``upper``.
    method : str
        How the number was obtained (estimator, τ of the point used, slope).
    reason : str or None
        Why the term is not resolved; None when it is.
    tau_s : float or None
        τ (s) of the ADEV point the value was read from (slope method), if any.
    """

    value: float | None
    lower: float | None
    upper: float | None
    unit: str
    method: str
    reason: str | None = None
    tau_s: float | None = None

    @property
    def resolved(self) -> bool:
        """True when the term has a value."""
        return self.value is not None

    def scaled(self, factor: float, unit: str) -> "NoiseTerm":
        """The same term in another unit (value and bounds × ``factor``)."""

        def scale(x):
            return None if x is None else float(x) * factor

        return NoiseTerm(scale(self.value), scale(self.lower), scale(self.upper), unit, self.method, self.reason,
                         self.tau_s)

    def to_dict(self) -> dict:
        """The metrics.json object (:class:`imuchar_helpers.terms.Term`): value, bounds, unit, method, reason."""
        return {
            "value": plain(self.value),
            "lower": plain(self.lower),
            "upper": plain(self.upper),
            "method": str(self.method),
            "reason": None if self.reason is None else str(self.reason),
            "unit": str(self.unit),
        }


@dataclass(frozen=True)
class NoiseTerms:
    """IEEE 952 coefficients of one channel, raw and in report units.

    The raw coefficients ``Q``, ``N``, ``B``, ``K``, ``R`` (IEEE 952 symbols)
    are in the input's rate unit U: Q in U·s, N in U·√s, B in U, K in U/√s,
    R in U/s (deg, deg/√s, deg/s, deg/s/√s, deg/s² for a gyro in deg/s).

    The report values are attributes named with their units, computed from the
    raw ones:

    * gyro (``units="gyro_deg_s"`` or ``"gyro_rad_s"``): ``quantization_deg``,
      ``arw_deg_rt_hr`` (60·N), ``bias_instability_deg_hr`` (3600·B),
      ``rrw_deg_hr_rt_hr`` (216000·K), ``rate_ramp_deg_hr2`` (3600²·R);
    * accelerometer (``units="accel_m_s2"``): ``quantization_m_s``,
      ``vrw_m_s_rt_hr`` (60·N), ``bias_instability_m_s2`` (B),
      ``bias_instability_mg`` (B / 9.80665e-3), ``accel_random_walk_m_s2_rt_hr``
      (60·K), ``accel_ramp_m_s3`` (R).
    """

    units: str
    rate_unit: str
    channel: int | None
    method: str
    Q: NoiseTerm
    N: NoiseTerm
    B: NoiseTerm
    K: NoiseTerm
    R: NoiseTerm
    tau_range_s: tuple = (float("nan"), float("nan"))

    @property
    def kind(self) -> str:
        """"gyro" or "accel"."""
        return UNIT_SYSTEMS[self.units][0]

    def raw(self, symbol: str) -> NoiseTerm:
        """Raw coefficient by IEEE symbol ("Q", "N", "B", "K", "R")."""
        if symbol not in TERM_NAMES:
            raise ImucharError(f"unknown noise term {symbol!r}; use one of {TERM_NAMES}")
        return getattr(self, symbol)

    def report(self) -> dict[str, NoiseTerm]:
        """Report-unit terms keyed by unit-carrying names (see the class docstring)."""
        kind, _, to_deg, _ = UNIT_SYSTEMS[self.units]
        table = _GYRO_REPORT if kind == "gyro" else _ACCEL_REPORT
        return {name: self.raw(symbol).scaled(scale * to_deg, unit) for name, (symbol, scale, unit) in table.items()}

    def report_for(self, symbol: str) -> tuple[str, NoiseTerm]:
        """The first report-unit entry of an IEEE symbol, e.g. ("arw_deg_rt_hr", term) for "N"."""
        kind = UNIT_SYSTEMS[self.units][0]
        table = _GYRO_REPORT if kind == "gyro" else _ACCEL_REPORT
        name = next(name for name, (sym, _, _) in table.items() if sym == symbol)
        return name, self.report()[name]

    def __getattr__(self, name: str):
        # Report values read like fields (terms.arw_deg_rt_hr); only reached when normal lookup fails.
        if name.startswith("_") or name in {f.name for f in fields(NoiseTerms)}:
            raise AttributeError(name)
        report = self.report()
        if name in report:
            return report[name]
        raise AttributeError(f"{type(self).__name__} ({self.units}) has no term {name!r}; available: {sorted(report)}")

    def to_dict(self) -> dict:
        """``{report_name: {"value", "lower", "upper", "method", "reason"}}``, JSON-able."""
        return {name: term.to_dict() for name, term in self.report().items()}


@dataclass(frozen=True)
class SlopeTerms(NoiseTerms):
    """Noise terms from the slope-line method (see :func:`slope_method`)."""


@dataclass(frozen=True)
class FitTerms(NoiseTerms):
    """Noise terms from the weighted least-squares model fit (see :func:`fit_noise_model`).

    ``fitted`` holds every fitted raw coefficient (0.0 for terms fitted to
    zero or left out), including those reported as not resolved, so the model
    curve ``σ²(τ) = Σ coefficient²·shape(τ)`` can be redrawn (:func:`model_adev`).
    """

    fitted: dict = field(default_factory=dict)


def check_units(units: str) -> tuple:
    """The unit system ``units`` names: (kind, rate unit, factor to degrees, raw units of Q, N, B, K, R)."""
    if units not in UNIT_SYSTEMS:
        raise ImucharError(f"units={units!r} is not known; use one of {sorted(UNIT_SYSTEMS)}")
    return UNIT_SYSTEMS[units]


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
