"""IEEE Std 952 noise terms read from an Allan deviation curve.

The model (IEEE Std 952-1997 Annex C, eq. C.2 and Table C.1) adds five
independent processes in variance:

.. math::

    \\sigma^2(\\tau) = \\frac{3Q^2}{\\tau^2} + \\frac{N^2}{\\tau}
        + \\frac{2\\ln 2}{\\pi} B^2 + \\frac{K^2\\tau}{3} + \\frac{R^2\\tau^2}{2}

========  ======================  ==========  ======================  =====================
symbol    process                 σ slope     read off at             raw unit (rate U)
========  ======================  ==========  ======================  =====================
Q         quantization            −1          line value at τ = √3 s  U·s   (deg)
N         angle / velocity RW     −½          line value at τ = 1 s   U·√s  (deg/√s)
B         bias instability        0           flat minimum / 0.6643   U     (deg/s)
K         rate / accel. RW        +½          line value at τ = 3 s   U/√s  (deg/s/√s)
R         rate ramp               +1          line value at τ = √2 s  U/s   (deg/s²)
========  ======================  ==========  ======================  =====================

Two estimators are given, as the field uses both:

* :func:`slope_method` — the slope-line reading of IEEE 952 Annex C and of
  MathWorks' example "Inertial Sensor Noise Analysis Using Allan Variance";
* :func:`fit_noise_model` — weighted non-negative least squares of the model
  to the Allan variance, as nmayorov/allan-variance does.

Both return every term with confidence bounds, and a term the curve does not
show (no region of the right slope, or a fitted contribution that never
dominates) is returned as *not resolved*: ``value`` None, a reason, and where
the data allow it an upper bound. Because the five processes add in variance,
every term's own curve lies below the measured one, so for instance
``K ≤ min_τ σ_upper(τ)·√(3/τ)``; that is the upper bound given for an
unresolved K (and likewise for the other terms), with each point's bound
taken at a Bonferroni-corrected level so that the minimum over τ holds at the
stated confidence.

Both apply the model only where it can hold: by default (``tau_range_s="auto"``)
a leading hump of the curve, the mark of an internal filter (the model curve is
convex in log-log and cannot rise and then fall), is left out and said so in
each term's ``method`` (see :func:`analysis_range`).

Bounds are only as honest as the EDF behind the ADEV bounds: compute the
Allan deviation with ``noise_model="auto"`` so that the long-τ (flicker,
random-walk) region is not given the degrees of freedom of white noise.

Measured behaviour (synthetic records from :mod:`imuchar_helpers.analysis.noise`,
20 Hz): on 60 white-noise-only records no B, K, Q or R was ever reported as
resolved by either method; on 30 four-hour white + flicker + random-walk
records the fit's 68 % intervals held N and B in 63 % and 60 % of cases with
errors of about 1 %, while the slope method's N and B were biased up by 7 %
and 4 % where the regions overlap (its bounds are those of the reading, see
:func:`slope_method`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
import scipy.optimize
import scipy.stats

from imuchar_helpers.analysis.allan import AllanResult, chi2_bounds
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import DEG_S_RT_S_TO_DEG_H_RT_H, STANDARD_GRAVITY_M_S2

#: What a table shows where there is no value at all.
NO_VALUE = "—"

#: √(2 ln 2 / π): the flat Allan floor of bias instability is this × B (IEEE 952 Table C.1).
BIAS_INSTABILITY_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)  # 0.66435...

#: A slope region exists where the local log-log slope of σ is within this of the target.
SLOPE_TOLERANCE = 0.15

#: Only points whose local slope is known to this standard error take part: it keeps the
#: scatter of the few-term long-τ tail from faking a +½ or flat region. Neighbouring
#: regimes differ in slope by ½, so a point of a neighbouring regime reaches the
#: tolerance only by a (0.5 − 0.15)/0.1 = 3.5σ excursion.
SLOPE_SE_MAX = 0.1

#: A fitted term counts as resolved only if it is this many (inflated) standard deviations
#: above zero: on 60 one-hour white-noise records no B, K, Q or R passed, while K of a
#: random walk crossing the flicker floor at 200 s in 4 h records passed in half of 30.
FIT_SIGNIFICANCE_SIGMA = 2.0

#: Empirical factor on the fit's standard deviations: on 30 synthetic white + flicker +
#: random-walk records the scatter of N and B about the truth was 1.4–1.5 times the
#: covariance-based (and one-point-floored) value, the overlapping estimates at
#: different τ being correlated in ways the weighted fit does not model.
FIT_SD_INFLATION = 1.5

#: Half-width, in decades of τ, of the window in which the local slope is fitted
#: (a factor of ≈ 2.2 either side; always at least the two neighbours).
SLOPE_WINDOW_DECADES = 0.35


TERM_NAMES = ("Q", "N", "B", "K", "R")

#: target σ slope, read-off τ (s) of each term; B is read at the minimum instead.
_LINES = {"Q": (-1.0, math.sqrt(3.0)), "N": (-0.5, 1.0), "K": (0.5, 3.0), "R": (1.0, math.sqrt(2.0))}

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

        return NoiseTerm(scale(self.value), scale(self.lower), scale(self.upper), unit, self.method, self.reason, self.tau_s)

    def to_dict(self) -> dict:
        """The metrics.json object (:class:`imuchar_helpers.metrics.TermMetric`): value, bounds, unit, method, reason."""

        def plain(x):
            return None if x is None or not math.isfinite(float(x)) else float(x)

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


# --------------------------------------------------------------------------- helpers


def _check_units(units: str) -> tuple:
    if units not in UNIT_SYSTEMS:
        raise ImucharError(f"units={units!r} is not known; use one of {sorted(UNIT_SYSTEMS)}")
    return UNIT_SYSTEMS[units]


def one_channel(result: AllanResult, channel) -> tuple[AllanResult, int | None]:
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
    return _local_slopes(one.tau_s, one.adev, one.edf)


def _local_slopes(tau_s, adev, edf):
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


def _envelope_upper(one: AllanResult, symbol: str) -> float:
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
    target, tau_read = _LINES[symbol]
    return float(np.min(upper * (tau_read / one.tau_s) ** target))


def _term_label(symbol: str) -> str:
    return {
        "Q": "quantization (−1 slope)",
        "N": "white noise N (−½ slope)",
        "B": "bias instability (flat minimum)",
        "K": "random walk K (+½ slope)",
        "R": "ramp (+1 slope)",
    }[symbol]


# --------------------------------------------------------------------------- slope method


def subset(one: AllanResult, keep: np.ndarray) -> AllanResult:
    return AllanResult(
        tau_s=one.tau_s[keep], adev=one.adev[keep], lower=one.lower[keep], upper=one.upper[keep],
        n_terms=one.n_terms[keep], edf=one.edf[keep], fs_hz=one.fs_hz, confidence=one.confidence,
        overlapping=one.overlapping, noise_model=one.noise_model, m=one.m[keep],
    )


def _reliable_count(slope_se: np.ndarray) -> int:
    """Length of the leading run of points whose slope is known to ``SLOPE_SE_MAX`` (EDF falls with τ)."""
    unreliable = np.flatnonzero(slope_se > SLOPE_SE_MAX)
    return int(unreliable[0]) if unreliable.size else slope_se.size


#: The output chain's lower edge: the local slope must be within this of −½ (or within two of its standard errors).
OUTPUT_CHAIN_SLOPE_TOLERANCE = 0.05

#: ... over at least this span of τ, decades, for the white-noise line to hold there.
OUTPUT_CHAIN_SPAN_DECADES = 0.25


def _output_chain_edge(tau, slope, slope_se, n_reliable: int) -> int | None:
    """Index of the first τ of a −½ stretch after a start that lies below the white line (None: no such start).

    A sensor that low-pass filters and decimates its output (a MEMS part's output chain) makes successive samples
    correlated: σ(τ) at the first τ lies below the white-noise line and falls slower than τ^−½ (local slope above
    −½), then joins the line. The edge is the first reliable τ from which the slope stays within
    ``OUTPUT_CHAIN_SLOPE_TOLERANCE`` (or two standard errors) of −½ over ``OUTPUT_CHAIN_SPAN_DECADES``. A curve
    that starts at or below −½ (independent samples, angle quantization) has no such edge.
    """
    if n_reliable < 3 or slope[0] <= -0.5 + OUTPUT_CHAIN_SLOPE_TOLERANCE:
        return None
    log_tau = np.log10(tau)
    near = np.abs(slope + 0.5) <= np.maximum(OUTPUT_CHAIN_SLOPE_TOLERANCE, 2.0 * slope_se)
    for i in range(1, n_reliable):
        if not near[i]:
            continue
        j = i
        while j + 1 < n_reliable and near[j + 1]:
            j += 1
        if log_tau[j] - log_tau[i] >= OUTPUT_CHAIN_SPAN_DECADES * 0.999:
            return i
    return None


def analysis_range(result: AllanResult, *, channel=None, tau_range_s="auto") -> tuple[AllanResult, str | None]:
    """The part of an ADEV curve the IEEE 952 model is applied to, and a note on what was left out.

    Parameters
    ----------
    result : AllanResult
        The Allan deviation.
    channel : int, optional
        Column of a multi-channel result.
    tau_range_s : "auto", None or (float or None, float or None)
        None: the whole curve. A pair: keep lo ≤ τ ≤ hi, s (None for open).
        "auto": drop a leading hump. Every term of the model adds a power law
        to σ², so the model curve is convex in log-log; a curve that does not
        fall at the shortest τ (local slope above −½ + ``SLOPE_TOLERANCE``),
        rises to a maximum and then falls along −½ (all on reliable points)
        shows correlated samples (an internal low-pass or decimation filter,
        or a Kalman filter's output), not an IEEE 952 term. The points up to
        the first reliable one past the maximum whose local slope is within
        the tolerance of −½ are left out. A curve that falls from the start,
        or only rises (random walk), is kept whole.

    Returns
    -------
    (AllanResult, str or None)
        The 1-D result restricted to the analysed τ, and a note (None if
        nothing was dropped).
    """
    one, _ = one_channel(result, channel)
    tau = one.tau_s
    if tau_range_s is None:
        return one, None
    if isinstance(tau_range_s, str):
        if tau_range_s != "auto":
            raise ImucharError(f"tau_range_s={tau_range_s!r}: use 'auto', None or a (low, high) pair in seconds")
        slope, slope_se = _local_slopes(tau, one.adev, one.edf)
        n_reliable = _reliable_count(slope_se)
        peak = int(np.argmax(one.adev[:n_reliable])) if n_reliable else 0
        edge = _output_chain_edge(tau, slope, slope_se, n_reliable) if peak == 0 else None
        if edge is not None and edge > 0:
            keep = np.arange(tau.size) >= edge
            if keep.sum() >= 3:
                below = 1.0 - one.adev[0] * math.sqrt(tau[0]) / (one.adev[edge] * math.sqrt(tau[edge]))
                note = (
                    f"τ < {tau[edge]:.4g} s left out: there σ lies below the white-noise line through τ = {tau[edge]:.4g} s "
                    f"({100 * below:.0f} % at τ = {tau[0]:.3g} s) and falls slower than τ^−½, the mark of the sensor's own "
                    f"low-pass filter and decimation (correlated samples), which no IEEE 952 term produces; from there the "
                    f"−½ slope holds to within {OUTPUT_CHAIN_SLOPE_TOLERANCE:g} for a quarter decade"
                )
                return subset(one, keep), note
        falls_at_once = slope[0] <= -0.5 + SLOPE_TOLERANCE
        peak = int(np.argmax(one.adev[:n_reliable])) if n_reliable else 0
        # A hump: the curve does not fall at first, peaks, then falls along −½ (all on reliable points).
        falling = np.flatnonzero((np.arange(n_reliable) > peak) & (np.abs(slope[:n_reliable] + 0.5) <= SLOPE_TOLERANCE))
        if falls_at_once or peak == 0 or falling.size == 0:
            return one, None
        first = int(falling[0])
        keep = np.arange(tau.size) >= first
        note = (
            f"τ < {tau[min(first, tau.size - 1)]:.4g} s left out: σ rises to a maximum at τ = {tau[peak]:.4g} s, "
            f"the mark of correlated samples (internal filtering), which no IEEE 952 term produces"
        )
    else:
        try:
            low, high = tau_range_s
        except (TypeError, ValueError):
            raise ImucharError(f"tau_range_s={tau_range_s!r}: use 'auto', None or a (low, high) pair in seconds") from None
        low = -math.inf if low is None else float(low)
        high = math.inf if high is None else float(high)
        keep = (tau >= low) & (tau <= high)
        note = f"analysed τ = {low:g}–{high:g} s (set by the caller)"
    if keep.sum() < 3:
        raise ImucharError(
            f"only {int(keep.sum())} τ points left in the analysed range ({note}); widen tau_range_s or use a denser grid"
        )
    return subset(one, keep), note


def slope_method(result: AllanResult, *, channel=None, units: str, tau_range_s="auto") -> SlopeTerms:
    """IEEE 952 terms by the slope-line method (IEEE 952 Annex C; MathWorks example).

    Only *reliable* points take part: the leading run whose local slope is
    known to ``SLOPE_SE_MAX`` (see :func:`local_slopes`). The terms dominate
    in the order Q, N, B, K, R with growing τ (IEEE 952 Fig. C.2), and the
    search keeps that order, so filter or tail artefacts cannot be read as the
    wrong term:

    1. N: the point whose local slope is closest to −½; if within
       ``SLOPE_TOLERANCE`` (0.15), the −½ line through it, read at τ = 1 s.
    2. B: the minimum of σ at τ ≥ τ_N. Resolved if it is neither the first
       point nor the last reliable one, its local slope is within the
       tolerance of 0, and its lower bound stands above the −½ and +½ lines
       there (else white noise and random walk alone explain it):
       B = σ_min / 0.6643.
    3. K (+½, read at 3 s) and R (+1, at √2 s): points after the minimum.
    4. Q (−1, read at √3 s): points before the N point.

    Bounds: the line value is proportional to σ at the point used, so the ADEV
    confidence bounds there scale to the term's bounds. The other terms can
    only add variance at that point, so the lower bound is moved down to the
    value with the other resolved lines' share removed (:func:`_widen_for_overlap`).
    These are the statistical bounds of the reading, not of the method: when
    regions overlap, the slope-line value is biased up (use
    :func:`fit_noise_model` then).

    A term whose region is not on the curve is returned unresolved with the
    reason and the model-free upper bound (module docstring).

    Parameters
    ----------
    result : AllanResult
        Allan deviation of rate data (see :func:`imuchar_helpers.analysis.allan.allan_deviation`).
    channel : int, optional
        Column of a multi-channel result (required then).
    units : {"gyro_deg_s", "gyro_rad_s", "accel_m_s2"}
        The unit of the rate the ADEV was computed from; sets the report units.
    tau_range_s : "auto", None or (low, high)
        τ range analysed, see :func:`analysis_range` ("auto" drops a leading
        filter hump).

    Returns
    -------
    SlopeTerms
        Raw coefficients ``Q N B K R`` in the rate unit system and report-unit
        attributes (``arw_deg_rt_hr``, ...).

    References
    ----------
    IEEE Std 952-1997 Annex C, sec. C.1, Fig. C.2 and Table C.1; MathWorks,
    "Inertial Sensor Noise Analysis Using Allan Variance" (Navigation Toolbox example).
    """
    _, rate_unit, _, raw_units = _check_units(units)
    full, index = one_channel(result, channel)
    one, range_note = analysis_range(full, tau_range_s=tau_range_s)
    tau, adev, lower, upper = one.tau_s, one.adev, one.lower, one.upper
    slope, slope_se = _local_slopes(tau, adev, one.edf)
    reliable = np.arange(_reliable_count(slope_se))
    conf = f"{100 * one.confidence:.1f}%"
    units_of = dict(zip(TERM_NAMES, raw_units))
    suffix = f" ({range_note})" if range_note else ""
    unresolved_method = (
        f"slope: upper bound, min over τ of the term's line through the ADEV upper bound ({conf} jointly){suffix}"
    )

    def unresolved(symbol: str, why: str) -> NoiseTerm:
        return NoiseTerm(
            None, None, _envelope_upper(one, symbol), units_of[symbol], unresolved_method,
            f"{why}; {_term_label(symbol)} not resolved, value ≤ upper bound",
        )

    def line_term(symbol: str, candidates: np.ndarray, where: str) -> NoiseTerm:
        target, tau_read = _LINES[symbol]
        if candidates.size == 0:
            return unresolved(symbol, f"no reliable τ {where}")
        i = int(candidates[np.argmin(np.abs(slope[candidates] - target))])
        if abs(slope[i] - target) >= SLOPE_TOLERANCE:
            return unresolved(
                symbol,
                f"no reliable τ {where} with a local slope within {SLOPE_TOLERANCE} of {target:+g} "
                f"(closest {slope[i]:+.2f} at τ = {tau[i]:.4g} s)",
            )
        scale = (tau_read / tau[i]) ** target
        return NoiseTerm(
            float(adev[i] * scale), float(lower[i] * scale), float(upper[i] * scale), units_of[symbol],
            f"slope: {target:+g} line through τ = {tau[i]:.4g} s (local slope {slope[i]:+.2f}), read at "
            f"τ = {tau_read:.4g} s{suffix}",
            None, float(tau[i]),
        )

    terms: dict[str, NoiseTerm] = {}
    if reliable.size == 0:
        for symbol in TERM_NAMES:
            terms[symbol] = unresolved(symbol, f"no τ with a local slope known to ±{SLOPE_SE_MAX} (record too short)")
        return SlopeTerms(units=units, rate_unit=rate_unit, channel=index, method="slope",
                          tau_range_s=(float(tau[0]), float(tau[-1])), **terms)

    terms["N"] = line_term("N", reliable, "")
    i_n = int(np.argmin(np.abs(tau - terms["N"].tau_s))) if terms["N"].resolved else 0
    after_n = reliable[reliable >= i_n]
    i_min = int(after_n[np.argmin(adev[after_n])])
    terms["Q"] = line_term("Q", reliable[reliable < i_n], "before the −½ point") if terms["N"].resolved else \
        line_term("Q", reliable[reliable < i_min], "before the ADEV minimum")
    terms["K"] = line_term("K", reliable[reliable > i_min], "after the ADEV minimum")
    i_k = int(np.argmin(np.abs(tau - terms["K"].tau_s))) if terms["K"].resolved else i_min
    terms["R"] = line_term("R", reliable[reliable > i_k], "after the +½ point" if terms["K"].resolved else "after the ADEV minimum")

    at_end = i_min == int(reliable[-1]) or i_min == 0
    # The floor must stand above what the −½ and +½ lines alone give there, else it is not a floor.
    neighbours = math.sqrt(sum(_line_value(terms[s], s, tau[i_min]) ** 2 for s in ("N", "K") if terms[s].resolved))
    if at_end:
        why = "is at the end of the reliable curve"
    elif abs(slope[i_min]) >= SLOPE_TOLERANCE:
        why = f"has a local slope of {slope[i_min]:+.2f}"
    elif lower[i_min] <= neighbours:
        why = "is explained by the −½ and +½ lines within its confidence band"
    else:
        why = None
    if why is not None:
        terms["B"] = unresolved("B", f"the ADEV minimum (τ = {tau[i_min]:.4g} s) {why}: no flat bias-instability region")
    else:
        terms["B"] = NoiseTerm(
            float(adev[i_min] / BIAS_INSTABILITY_FACTOR),
            float(lower[i_min] / BIAS_INSTABILITY_FACTOR),
            float(upper[i_min] / BIAS_INSTABILITY_FACTOR),
            units_of["B"],
            f"slope: flat minimum σ = {adev[i_min]:.4g} at τ = {tau[i_min]:.4g} s (local slope "
            f"{slope[i_min]:+.2f}) / 0.6643{suffix}",
            None,
            float(tau[i_min]),
        )
    terms = _widen_for_overlap(terms, tau, adev, lower)
    return SlopeTerms(units=units, rate_unit=rate_unit, channel=index, method="slope",
                      tau_range_s=(float(tau[0]), float(tau[-1])), **{k: terms[k] for k in TERM_NAMES})


def _line_value(term: NoiseTerm, symbol: str, tau_s: float) -> float:
    """σ of a resolved term's own line at ``tau_s`` (rate unit)."""
    return float(term.value) * math.sqrt(float(SHAPES[symbol](np.array([tau_s]))[0]))


def _widen_for_overlap(terms: dict, tau, adev, lower) -> dict:
    """Lower each resolved slope-line term's ``lower`` to cover the overlap of its neighbours.

    Every other process adds variance at the point read, so the slope-line
    value can only be biased upwards. Subtracting the other resolved terms'
    lines there (as read, so if anything too much) gives the smallest value
    the term can have; the lower bound is moved down to it when it is lower.
    """
    widened = dict(terms)
    for symbol, term in terms.items():
        if not term.resolved or term.tau_s is None:
            continue
        i = int(np.argmin(np.abs(tau - term.tau_s)))
        others = sum(_line_value(terms[s], s, tau[i]) ** 2 for s in TERM_NAMES if s != symbol and terms[s].resolved)
        if others <= 0:
            continue
        own_lower_sq = lower[i] ** 2 - others
        corrected = 0.0 if own_lower_sq <= 0 else float(term.value * math.sqrt(own_lower_sq) / adev[i])
        if corrected < term.lower:
            widened[symbol] = NoiseTerm(
                term.value, corrected, term.upper, term.unit,
                term.method + "; lower bound widened for the neighbouring terms' share at that τ",
                None, term.tau_s,
            )
    return widened



# --------------------------------------------------------------------------- least-squares fit


def model_adev(terms: NoiseTerms, tau_s, *, symbols=TERM_NAMES) -> np.ndarray:
    """σ(τ) of the IEEE 952 model with the terms' raw coefficients (rate unit).

    For :class:`FitTerms` the fitted coefficients are used (also those not
    resolved), for other terms the resolved values; missing terms count as 0.
    """
    tau_s = np.asarray(tau_s, dtype=float)
    total = np.zeros_like(tau_s)
    for symbol in symbols:
        coefficient = _coefficient(terms, symbol)
        total += coefficient**2 * SHAPES[symbol](tau_s)
    return np.sqrt(total)


def term_adev(terms: NoiseTerms, symbol: str, tau_s) -> np.ndarray:
    """σ(τ) of one term alone (rate unit): the −1, −½, 0, +½, +1 lines of the plot."""
    return model_adev(terms, tau_s, symbols=(symbol,))


def _coefficient(terms: NoiseTerms, symbol: str) -> float:
    if isinstance(terms, FitTerms) and symbol in terms.fitted:
        return float(terms.fitted[symbol])
    value = terms.raw(symbol).value
    return 0.0 if value is None else float(value)


def fit_noise_model(
    result: AllanResult,
    *,
    channel=None,
    terms=TERM_NAMES,
    units: str,
    tau_range_s="auto",
    reweight_iterations: int = 3,
) -> FitTerms:
    """IEEE 952 terms by weighted non-negative least squares on the Allan variance.

    Fits σ²(τ_i) = Σ_j c_j·f_j(τ_i), c = (Q², N², B², K², R²) ≥ 0 with
    f = (3/τ², 1/τ, 2 ln 2/π, τ/3, τ²/2), by :func:`scipy.optimize.nnls`.

    Weights: an Allan variance estimate with EDF ν has relative standard
    deviation √(2/ν), so each row is divided by √(2/ν_i)·σ²_model(τ_i). This is
    nmayorov/allan-variance's 1/AVAR weighting, plus the EDF so that the
    few-term long-τ tail counts for what it is worth. The first pass uses the
    measured σ², later passes (``reweight_iterations``) the model's, which
    removes the downward bias of weighting by noisy measurements.

    Uncertainty: covariance of the active coefficients from the weighted
    normal equations, scaled by the reduced χ² when the model misfits (> 1),
    and inflated by √(points / octaves spanned) because overlapping estimates
    less than an octave apart are strongly correlated (a heuristic: one
    independent point per octave). It is floored at the precision of the
    single most informative point (a coefficient carrying the fraction f of
    σ²(τ_i) is known there to √(2/EDF_i)/f): even octave-spaced overlapping
    estimates are correlated, and on white noise the covariance alone comes
    out about 1.5 times too small. The bounds on c_j at the result's
    confidence level (normal quantile) map to √c_j.

    A term is not resolved (value None) when it is fitted to zero, when its
    contribution is never the largest on the measured τ range (the data do
    not constrain it), or when it is within ``FIT_SIGNIFICANCE_SIGMA`` (2, on the inflated standard deviation)
    standard deviations of zero; it then carries the smaller of its fit upper
    bound and the model-free upper bound.

    Parameters
    ----------
    result : AllanResult
        Allan deviation of rate data.
    channel : int, optional
        Column of a multi-channel result (required then).
    terms : sequence of {"Q", "N", "B", "K", "R"}
        Terms in the model; the others are reported as not resolved.
    units : {"gyro_deg_s", "gyro_rad_s", "accel_m_s2"}
        The unit of the input rate; sets the report units.
    tau_range_s : "auto", None or (low, high)
        τ range fitted, see :func:`analysis_range` ("auto" drops a leading
        filter hump, which the model cannot represent).
    reweight_iterations : int, default 3
        Passes with model-based weights after the first.

    Returns
    -------
    FitTerms
        Raw coefficients ``Q N B K R`` in the rate unit system, report-unit
        attributes, and ``fitted`` (all raw coefficients, for the model curve).

    References
    ----------
    IEEE Std 952-1997 Annex C eq. (C.2); N. Mayorov, allan-variance
    (github.com/nmayorov/allan-variance), ``params_from_avar``.
    """
    _, rate_unit, _, raw_units = _check_units(units)
    full, index = one_channel(result, channel)
    one, range_note = analysis_range(full, tau_range_s=tau_range_s)
    chosen = tuple(dict.fromkeys(terms))
    if not chosen or any(symbol not in TERM_NAMES for symbol in chosen):
        raise ImucharError(f"terms={terms!r}: pick one or more of {TERM_NAMES}")
    tau, avar, edf = one.tau_s, one.avar, one.edf
    design = np.column_stack([SHAPES[symbol](tau) for symbol in chosen])
    rel_sd = np.sqrt(2.0 / np.maximum(edf, 1e-12))

    weights_avar = avar
    for _ in range(1 + max(0, int(reweight_iterations))):
        scale = 1.0 / (rel_sd * weights_avar)
        coefficients, _ = scipy.optimize.nnls(design * scale[:, None], avar * scale, maxiter=50 * design.shape[1])
        model = design @ coefficients
        if not np.all(model > 0):
            break
        weights_avar = model

    scale = 1.0 / (rel_sd * weights_avar)
    weighted = design * scale[:, None]
    residual = (design @ coefficients - avar) * scale
    active = coefficients > 0
    dof = max(tau.size - int(active.sum()), 1)
    reduced_chi2 = float(residual @ residual) / dof
    octaves = max(math.log2(tau[-1] / tau[0]), 1.0)
    inflation = max(tau.size / (octaves + 1.0), 1.0)
    variance = np.zeros(len(chosen))
    if active.any():
        normal = weighted[:, active].T @ weighted[:, active]
        covariance = np.linalg.pinv(normal) * max(reduced_chi2, 1.0) * inflation
        variance[active] = np.diag(covariance)
    contributions = design * coefficients[None, :]
    # Never claim more precision than the single most informative point gives: a coefficient
    # carrying the fraction f of σ²(τ_i) is known to √(2/EDF_i)/f there, and neighbouring
    # overlapping estimates are too correlated to add much (the covariance alone is ~1.5× too small).
    model = design @ coefficients
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = contributions / model[:, None]
        one_point_sd = np.where(fraction > 0, coefficients[None, :] * rel_sd[:, None] / fraction, np.inf).min(axis=0)
    variance = np.maximum(variance, np.where(np.isfinite(one_point_sd), one_point_sd, 0.0) ** 2)
    variance *= FIT_SD_INFLATION**2
    z = float(scipy.stats.norm.ppf(0.5 + one.confidence / 2.0))

    dominant = np.argmax(contributions, axis=1)
    tau_text = f"τ = {tau[0]:.4g}–{tau[-1]:.4g} s"
    method = f"fit: EDF-weighted NNLS of the IEEE 952 model to AVAR over {tau_text}"
    if range_note:
        method += f" ({range_note})"

    result_terms: dict[str, NoiseTerm] = {}
    fitted: dict[str, float] = {}
    for symbol, raw_unit in zip(TERM_NAMES, raw_units):
        bound = _envelope_upper(one, symbol)
        if symbol not in chosen:
            fitted[symbol] = 0.0
            result_terms[symbol] = NoiseTerm(
                None, None, bound, raw_unit, method, f"{_term_label(symbol)} left out of the fitted model; value ≤ upper bound"
            )
            continue
        j = chosen.index(symbol)
        c = float(coefficients[j])
        fitted[symbol] = math.sqrt(c)
        sd = math.sqrt(max(variance[j], 0.0))
        fit_upper = math.sqrt(c + z * sd) if c > 0 else None
        if c <= 0:
            result_terms[symbol] = NoiseTerm(
                None, None, bound, raw_unit, method, f"{_term_label(symbol)} fitted to zero; value ≤ upper bound"
            )
        elif not np.any(dominant == j):
            result_terms[symbol] = NoiseTerm(
                None, None, bound, raw_unit, method,
                f"{_term_label(symbol)} never dominates on {tau_text}: not constrained by the data; value ≤ upper bound",
            )
        elif c <= FIT_SIGNIFICANCE_SIGMA * sd:
            where = tau[dominant == j]
            result_terms[symbol] = NoiseTerm(
                None, None, bound, raw_unit, method,
                f"{_term_label(symbol)} dominates on τ = {where[0]:.4g}–{where[-1]:.4g} s but is within "
                f"{FIT_SIGNIFICANCE_SIGMA:g} standard deviations of zero; value ≤ upper bound",
            )
        else:
            where = tau[dominant == j]
            result_terms[symbol] = NoiseTerm(
                math.sqrt(c),
                math.sqrt(max(c - z * sd, 0.0)),
                fit_upper,
                raw_unit,
                f"{method}; dominant on τ = {where[0]:.4g}–{where[-1]:.4g} s",
            )
    return FitTerms(
        units=units,
        rate_unit=rate_unit,
        channel=index,
        method="fit",
        fitted=fitted,
        tau_range_s=(float(tau[0]), float(tau[-1])),
        **result_terms,
    )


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
