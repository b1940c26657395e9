"""The slope-line method of IEEE 952 Annex C: each term read off the curve where its slope holds."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_terms.definitions import (
    BIAS_INSTABILITY_FACTOR,
    LINES,
    SHAPES,
    TERM_NAMES,
    envelope_upper,
    one_channel,
    term_label,
    unit_system,
)
from imuchar_helpers.analysis.noise_terms.ranges import analysis_range
from imuchar_helpers.analysis.noise_terms.slopes import SLOPE_SE_MAX, SLOPE_TOLERANCE, reliable_count, slopes_of
from imuchar_helpers.terms import Term, TermSet


def slope_method(result: AllanResult, *, rate_unit: str = "deg/s", channel=None, tau_range_s="auto") -> TermSet:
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
    rate_unit : {"deg/s", "rad/s", "m/s²"}, default "deg/s"
        The unit of the rate the ADEV was computed from; sets the terms' units (and the report units,
        :func:`report_terms`).
    channel : int, optional
        Column of a multi-channel result (required then).
    tau_range_s : "auto", None or (low, high)
        τ range analysed, see :func:`analysis_range` ("auto" drops a leading
        filter hump).

    Returns
    -------
    TermSet
        The raw coefficients ``Q N B K R`` in the rate unit system (method "slope"); :func:`report_terms` gives
        them in report units (``arw_deg_rt_hr``, ...).

    References
    ----------
    IEEE Std 952-1997 Annex C, sec. C.1, Fig. C.2 and Table C.1; MathWorks,
    "Inertial Sensor Noise Analysis Using Allan Variance" (Navigation Toolbox example).
    """
    _, rate_unit, _, raw_units = unit_system(rate_unit)
    full, _ = one_channel(result, channel)
    one, range_note = analysis_range(full, tau_range_s=tau_range_s)
    reading = _reading(one, range_note, raw_units)
    reliable = np.arange(reliable_count(reading.slope_se))
    if reliable.size == 0:
        why = f"no τ with a local slope known to ±{SLOPE_SE_MAX} (record too short)"
        terms = {symbol: reading.unresolved(symbol, why) for symbol in TERM_NAMES}
    else:
        terms = _read_terms(reading, reliable)
    return TermSet({k: terms[k] for k in TERM_NAMES}, "slope", rate_unit, (float(one.tau_s[0]), float(one.tau_s[-1])))


@dataclass(frozen=True)
class _Reading:
    """The curve the slope method reads: its points and local slopes, the terms' units and the method's wording."""

    one: AllanResult
    slope: np.ndarray
    slope_se: np.ndarray
    units_of: dict
    suffix: str
    unresolved_method: str

    def unresolved(self, symbol: str, why: str) -> Term:
        """``symbol`` not resolved, for the reason ``why``, with its model-free upper bound."""
        return Term(
            None, None, envelope_upper(self.one, symbol), self.units_of[symbol], self.unresolved_method,
            f"{why}; {term_label(symbol)} not resolved, value ≤ upper bound",
        )

    def line_term(self, symbol: str, candidates: np.ndarray, where: str) -> Term:
        """The line of ``symbol`` through the candidate whose local slope is closest to its own (or unresolved)."""
        tau, adev, lower, upper, slope = self.one.tau_s, self.one.adev, self.one.lower, self.one.upper, self.slope
        target, tau_read = LINES[symbol]
        if candidates.size == 0:
            return self.unresolved(symbol, f"no reliable τ {where}")
        i = int(candidates[np.argmin(np.abs(slope[candidates] - target))])
        if abs(slope[i] - target) >= SLOPE_TOLERANCE:
            return self.unresolved(
                symbol,
                f"no reliable τ {where} with a local slope within {SLOPE_TOLERANCE} of {target:+g} "
                f"(closest {slope[i]:+.2f} at τ = {tau[i]:.4g} s)",
            )
        scale = (tau_read / tau[i]) ** target
        return Term(
            float(adev[i] * scale), float(lower[i] * scale), float(upper[i] * scale), self.units_of[symbol],
            f"slope: {target:+g} line through τ = {tau[i]:.4g} s (local slope {slope[i]:+.2f}), read at "
            f"τ = {tau_read:.4g} s{self.suffix}",
            None, float(tau[i]),
        )

    def bias_term(self, terms: dict, reliable: np.ndarray, i_min: int) -> Term:
        """B from the flat minimum at ``i_min``, unless it is at an end, sloped, or explained by the N and K lines."""
        tau, adev, lower, upper, slope = self.one.tau_s, self.one.adev, self.one.lower, self.one.upper, self.slope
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
            return self.unresolved(
                "B", f"the ADEV minimum (τ = {tau[i_min]:.4g} s) {why}: no flat bias-instability region")
        return Term(
            float(adev[i_min] / BIAS_INSTABILITY_FACTOR),
            float(lower[i_min] / BIAS_INSTABILITY_FACTOR),
            float(upper[i_min] / BIAS_INSTABILITY_FACTOR),
            self.units_of["B"],
            f"slope: flat minimum σ = {adev[i_min]:.4g} at τ = {tau[i_min]:.4g} s (local slope "
            f"{slope[i_min]:+.2f}) / 0.6643{self.suffix}",
            None,
            float(tau[i_min]),
        )


def _reading(one: AllanResult, range_note: str | None, raw_units: tuple) -> _Reading:
    """The slope method's view of ``one``: local slopes, units, and the wording of its unresolved terms."""
    slope, slope_se = slopes_of(one.tau_s, one.adev, one.edf)
    conf = f"{100 * one.confidence:.1f}%"
    suffix = f" ({range_note})" if range_note else ""
    unresolved_method = (
        f"slope: upper bound, min over τ of the term's line through the ADEV upper bound ({conf} jointly){suffix}"
    )
    return _Reading(one, slope, slope_se, dict(zip(TERM_NAMES, raw_units)), suffix, unresolved_method)


def _read_terms(reading: _Reading, reliable: np.ndarray) -> dict[str, Term]:
    """The five terms in the order they dominate with growing τ (N, Q, K, R, then B), bounds widened for overlap."""
    tau, adev = reading.one.tau_s, reading.one.adev
    terms: dict[str, Term] = {}
    terms["N"] = reading.line_term("N", reliable, "")
    i_n = int(np.argmin(np.abs(tau - terms["N"].tau_s))) if terms["N"].resolved else 0
    after_n = reliable[reliable >= i_n]
    i_min = int(after_n[np.argmin(adev[after_n])])
    terms["Q"] = reading.line_term("Q", reliable[reliable < i_n], "before the −½ point") if terms["N"].resolved else \
        reading.line_term("Q", reliable[reliable < i_min], "before the ADEV minimum")
    terms["K"] = reading.line_term("K", reliable[reliable > i_min], "after the ADEV minimum")
    i_k = int(np.argmin(np.abs(tau - terms["K"].tau_s))) if terms["K"].resolved else i_min
    terms["R"] = reading.line_term("R", reliable[reliable > i_k],
                                   "after the +½ point" if terms["K"].resolved else "after the ADEV minimum")
    terms["B"] = reading.bias_term(terms, reliable, i_min)
    return _widen_for_overlap(terms, tau, adev, reading.one.lower)


def _line_value(term: Term, symbol: str, tau_s: float) -> float:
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
            widened[symbol] = Term(
                term.value, corrected, term.upper, term.unit,
                term.method + "; lower bound widened for the neighbouring terms' share at that τ",
                None, term.tau_s,
            )
    return widened


