"""Chapter 2 on a short record: what it can tell (white noise) and what it cannot (the longer-τ terms).

Under :data:`SHORT_RECORD_S` (10 min) the Allan curve stops at a few seconds to a minute of τ: the white-noise
level N is well defined (after a minute at 200 Hz its 68 % interval is a few per cent wide), but bias
instability B, random walk K and ramp R, read at τ of minutes to hours, are not. The chapter is still built:
the curve with its bands, N with its interval, and every longer-τ term published as *not resolved*, with
its upper bound and the record length that would resolve it (:func:`needed_record_s`): the longest of the Whittle
Cramér-Rao bound's length (:func:`imuchar_helpers.analysis.noise_model.precision_limit`: the shortest record on which
any unbiased estimator's relative spread of that term, beside the measured N, falls to ``PRECISION``), nine times the
τ where the term meets the white-noise line (so the curve reaches it with a few averages), and ``SHORT_RECORD_S``.

The model published **and drawn** on a short record is the one the curve supports (:func:`short_record_model`): white
noise N alone, fitted where the curve follows −½ inside its 68 % band at every point
(:func:`imuchar_helpers.analysis.noise_model.fit_white_noise`), not the full selection, whose longer-τ terms the
record does not resolve and whose curve need not stay in the band; the τ below and above that span are not drawn
through, and the chapter says what lies there.

The bound is evaluated on the spectrum below ``fs_eval`` = min(fs, ``MAX_BINS`` / T) Hz: the bins above it are
white-noise dominated and carry almost no information on the low-frequency terms, so the length found is that
of the full-rate record to within a few per cent, at a fixed cost.
"""

from __future__ import annotations

import dataclasses
import math

from imuchar_helpers.analysis.noise_model import fit_white_noise, precision_limit
from imuchar_helpers.terms import Term, TermSet

#: Below this length, s, the record is a short one: only N is published as resolved.
SHORT_RECORD_S = 600.0
#: The terms read at long τ, which a short record does not resolve.
LONG_TERMS = ("B", "K", "R")
#: The relative spread (of ln value, about ±50 %) a term must reach to count as resolved.
PRECISION = 0.5
#: Fourier bins the bound is evaluated on (see the module).
MAX_BINS = 1 << 17
#: A term shows on the Allan curve once the record spans this many times the τ where it meets the white noise.
AVERAGES = 9.0
#: The longest record searched for, s (30 days).
MAX_RECORD_S = 30 * 86400.0
_WORDS = {"B": "bias instability B", "K": "random walk K", "R": "ramp R"}


def is_short(duration_s: float) -> bool:
    """Whether a record of ``duration_s`` is shorter than ``SHORT_RECORD_S``."""
    return duration_s < SHORT_RECORD_S


def record_to_resolve_s(symbol: str, value: float, *, N: float, fs: float, duration_s: float) -> float | None:
    """The shortest record, s, on which a term ``symbol`` of ``value`` beside white noise ``N``
    is resolved to ``PRECISION``.

    None when even ``MAX_RECORD_S`` does not (or the term is zero).

    >>> t = record_to_resolve_s("K", 1e-4, N=0.005, fs=200.0, duration_s=60.0)
    >>> round(t / 60)  # the Whittle bound at 600 s is ±50 %
    10
    """
    if not value or not N or not math.isfinite(value):
        return None

    def spread(T: float) -> float:
        f_eval = min(fs, MAX_BINS / T)
        n = max(int(T * f_eval), 8)
        return precision_limit(n, f_eval, N=N, **{symbol: value})[symbol]

    low, high = max(duration_s, 1.0), max(duration_s, 1.0)
    while spread(high) > PRECISION:
        low, high = high, high * 2.0
        if high > MAX_RECORD_S:
            return None
    for _ in range(12):  # bisection on log T to about 3 %
        mid = math.sqrt(low * high)
        low, high = (mid, high) if spread(mid) > PRECISION else (low, mid)
    return high


def length_text(seconds: float) -> str:
    """A duration in hours (from 2 h), minutes (from 2 min) or seconds, to 3 significant digits."""
    return (f"{seconds / 3600:.3g} h" if seconds >= 7200
            else f"{seconds / 60:.3g} min" if seconds >= 120 else f"{seconds:.3g} s")


def crossing_tau_s(symbol: str, value: float, N: float) -> float:
    """τ, s, where term ``symbol`` of ``value`` meets the white-noise line N in the Allan variance (IEEE 952 shapes)."""
    if symbol == "B":
        return N**2 / ((2 * math.log(2) / math.pi) * value**2)
    if symbol == "K":
        return math.sqrt(3.0) * N / value
    return (2.0 * N**2 / value**2) ** (1.0 / 3.0)  # R


def needed_record_s(symbol: str, value: float, *, N: float, fs: float, duration_s: float) -> float | None:
    """The record that would resolve a term ``symbol`` of ``value``: the Whittle bound's length, and at least
    ``AVERAGES`` × the τ where it meets the white noise (so the curve shows it) and ``SHORT_RECORD_S``.
    """
    whittle = record_to_resolve_s(symbol, value, N=N, fs=fs, duration_s=duration_s)
    if whittle is None:
        return None
    return max(whittle, AVERAGES * crossing_tau_s(symbol, value, N), SHORT_RECORD_S)


def short_record_terms(terms: TermSet, *, duration_s: float, fs: float) -> TermSet:
    """``terms`` (IEEE 952 terms, a :class:`~imuchar_helpers.terms.TermSet`) with B, K and R not resolved on a short
    record.

    Each keeps an upper bound (its interval's upper end, or the bound it had) and says, in its reason, the record
    length that would resolve a term of its value (or, unresolved, of its upper bound): :func:`needed_record_s`.
    """
    if not is_short(duration_s):
        return terms
    n_term = terms["N"]
    N = n_term.value if n_term.resolved else n_term.upper
    changes = {}
    for symbol in LONG_TERMS:
        term = terms[symbol]
        upper = term.upper if term.upper is not None else term.value
        size = term.value if term.resolved else upper
        need = needed_record_s(symbol, size, N=N, fs=fs, duration_s=duration_s) if size and N else None
        what = "as large as its estimate here" if term.resolved else "as large as its upper bound"
        if need is None:
            where = "record hours to resolve it"
        elif need <= SHORT_RECORD_S:
            where = (f"a record of {length_text(SHORT_RECORD_S)}, the shortest this chapter reads the longer-τ terms "
                     f"on, would resolve one {what} (the Whittle bound for ±{PRECISION:.0%}); a smaller one needs "
                     "longer")
        else:
            where = (f"about {length_text(need)} would resolve one {what} (the Whittle bound for ±{PRECISION:.0%}, and "
                     f"τ to {AVERAGES:g}× where it meets the white noise); a smaller one needs longer")
        changes[symbol] = Term(None, None, upper, term.unit, f"{term.method}; short record",
                               f"a {length_text(duration_s)} record does not resolve {_WORDS[symbol]}: {where}")
    return dataclasses.replace(terms, terms={**terms.terms, **changes})


def short_record_model(model, one, *, fs: float, rate_unit: str, duration_s: float) -> tuple:
    """(the model a record publishes and draws, the white region it holds on or None).

    On a short record, white noise N alone on the widest span of ``model``'s fitted range where it stays inside the
    curve's band (:func:`~imuchar_helpers.analysis.noise_model.fit_white_noise`), its ``selected_by`` saying so;
    on a long record, or where no such span exists, ``model`` itself and None.
    """
    if not is_short(duration_s):
        return model, None
    found = fit_white_noise(one, model, fs=fs, rate_unit=rate_unit)
    if found is None:
        return model, None
    white, region = found
    why = (f"short record ({length_text(duration_s)}): white noise N alone, by the same GLS on τ = "
           f"{region.low_tau_s:.4g}–{region.high_tau_s:.4g} s, the widest span of the fitted range where N/√τ lies "
           f"inside the curve's 68 % band at every point; the selection over every candidate ({model.selected_by}) "
           f"chose {region.selection} on τ = {region.selection_tau_s[0]:.4g}–{region.selection_tau_s[1]:.4g} s, "
           "whose longer-τ terms the record does not resolve: not published")
    return dataclasses.replace(white, selected_by=why), region


def banner_markdown(duration_s: float, fs: float) -> str:
    """The chapter's note on a short record (empty on a long one)."""
    if not is_short(duration_s):
        return ""
    return (f"**Short record ({length_text(duration_s)}).** Under {length_text(SHORT_RECORD_S)}, the Allan curve "
            f"reaches τ of {length_text(duration_s / 9)} at most with a few averages: this chapter publishes the "
            "white-noise level N (angle or velocity random walk) with its interval, and reports bias instability, "
            "random walk and ramp as *not resolved*, each with its upper bound and the record length that would "
            "resolve it. The model drawn is white noise alone, over the τ where the curve follows −½ inside its "
            "band; what lies either side is said per axis below. The exports are marked as short-record estimates: "
            "their random-walk fields are upper bounds.")
