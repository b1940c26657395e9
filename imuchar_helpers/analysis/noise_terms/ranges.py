"""The part of an ADEV curve the IEEE 952 model is applied to: a leading filter hump or output-chain edge left out."""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_terms.definitions import one_channel, subset
from imuchar_helpers.analysis.noise_terms.slopes import SLOPE_TOLERANCE, reliable_count, slopes_of
from imuchar_helpers.errors import ImucharError

#: The output chain's lower edge: the local slope must be within this of −½ (or within two of its standard errors).
OUTPUT_CHAIN_SLOPE_TOLERANCE = 0.05

#: ... over at least this span of τ, decades, for the white-noise line to hold there.
OUTPUT_CHAIN_SPAN_DECADES = 0.25


def output_chain_edge(tau, slope, slope_se, n_reliable: int) -> int | None:
    """Index of the first τ of a −½ stretch after a start that lies below the white line (None: no such start).

    A sensor that low-pass filters and decimates its output (a MEMS part's output chain) makes successive samples
    correlated: σ(τ) at the first τ lies below the white-noise line and falls slower than τ^−½ (local slope above
    −½), then joins the line. The edge is the first reliable τ from which the slope stays within
    ``OUTPUT_CHAIN_SLOPE_TOLERANCE`` (or two standard errors) of −½ over ``OUTPUT_CHAIN_SPAN_DECADES``. A curve
    that starts at or below −½ (independent samples, angle quantization) has no such edge.
    """
    if n_reliable < 3 or slope[0] <= -0.5 + OUTPUT_CHAIN_SLOPE_TOLERANCE:
        return None
    return white_line_start(tau, slope, slope_se, n_reliable, 1)


def white_line_start(tau, slope, slope_se, n_reliable: int, start: int) -> int | None:
    """The first reliable index from ``start`` on where the slope stays within ``OUTPUT_CHAIN_SLOPE_TOLERANCE`` (or
    two standard errors) of −½ over ``OUTPUT_CHAIN_SPAN_DECADES`` (None: nowhere).
    """
    log_tau = np.log10(tau)
    near = np.abs(slope + 0.5) <= np.maximum(OUTPUT_CHAIN_SLOPE_TOLERANCE, 2.0 * slope_se)
    for i in range(start, n_reliable):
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
        or a Kalman filter's output), not an IEEE 952 term. The points before
        the first reliable one past the maximum from which the slope stays
        within ``OUTPUT_CHAIN_SLOPE_TOLERANCE`` of −½ for a quarter decade are
        left out (where no such stretch exists, those before the first within
        ``SLOPE_TOLERANCE``). A curve whose first τ lie below the white line
        and fall slower than −½ (:func:`output_chain_edge`) is cut by the same
        rule. A curve that falls from the start, or only rises (random walk),
        is kept whole.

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
        slope, slope_se = slopes_of(tau, one.adev, one.edf)
        n_reliable = reliable_count(slope_se)
        peak = int(np.argmax(one.adev[:n_reliable])) if n_reliable else 0
        edge = output_chain_edge(tau, slope, slope_se, n_reliable) if peak == 0 else None
        if edge is not None and edge > 0:
            keep = np.arange(tau.size) >= edge
            if keep.sum() >= 3:
                below = 1.0 - one.adev[0] * math.sqrt(tau[0]) / (one.adev[edge] * math.sqrt(tau[edge]))
                note = (
                    f"τ < {tau[edge]:.4g} s left out: there σ lies below the white-noise line through "
                    f"τ = {tau[edge]:.4g} s ({100 * below:.0f} % at τ = {tau[0]:.3g} s) and falls slower than τ^−½, "
                    f"the mark of the sensor's own low-pass filter and decimation (correlated samples), which no "
                    f"IEEE 952 term produces; from there the −½ slope holds to within "
                    f"{OUTPUT_CHAIN_SLOPE_TOLERANCE:g} for a quarter decade"
                )
                return subset(one, keep), note
        falls_at_once = slope[0] <= -0.5 + SLOPE_TOLERANCE
        # A hump: the curve does not fall at first, peaks, then falls along −½ (all on reliable points). The range
        # starts where the −½ slope holds as the output chain's edge asks (a 2nd-order IIR low-pass makes such a
        # hump; its slope is −0.36 one sample past the peak, where the filter still bends the curve).
        if falls_at_once or peak == 0:
            return one, None
        first = white_line_start(tau, slope, slope_se, n_reliable, peak + 1)
        if first is None:  # no quarter decade on the line: the first point past the peak near −½, as before
            falling = np.flatnonzero((np.arange(n_reliable) > peak)
                                     & (np.abs(slope[:n_reliable] + 0.5) <= SLOPE_TOLERANCE))
            if falling.size == 0:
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
            raise ImucharError(
                f"tau_range_s={tau_range_s!r}: use 'auto', None or a (low, high) pair in seconds") from None
        low = -math.inf if low is None else float(low)
        high = math.inf if high is None else float(high)
        keep = (tau >= low) & (tau <= high)
        note = f"analysed τ = {low:g}–{high:g} s (set by the caller)"
    if keep.sum() < 3:
        raise ImucharError(
            f"only {int(keep.sum())} τ points left in the analysed range ({note}); widen tau_range_s or use a "
            f"denser grid"
        )
    return subset(one, keep), note

