"""The Allan chapter's checks of one analysis: a term's cell, the model's fit in words, where the slope method and
the selected model disagree, and which terms not to trust where the model does not fit.
"""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.analysis.noise_terms import report_terms
from imuchar_helpers.chapters.allan.names import SENSOR_WORD, TERMS
from imuchar_helpers.terms import Term


def cell_text(term: Term) -> str:
    """A term in a table cell: "0.157 [0.156, 0.158]", "0.2", or "not resolved (< 0.3)"."""
    if term.value is None:
        bound = f" (< {term.upper:.3g})" if term.upper is not None and math.isfinite(term.upper) else ""
        return f"not resolved{bound}"
    if term.lower is not None and term.upper is not None:
        return f"{term.value:.3g} [{term.lower:.3g}, {term.upper:.3g}]"
    return f"{term.value:.3g}"


def tau_ranges_text(ranges, *, sep: str = "–") -> str:
    """Misfit τ ranges in words: "3–40 s, 2.4e+03–1.1e+04 s" (a one-point range as "7 s")."""
    parts = []
    for start, end in ranges:
        a, b = f"{start:.3g}", f"{end:.3g}"
        parts.append(f"{a} s" if a == b else f"{a}{sep}{b} s")
    return ", ".join(parts)


def fit_words(model) -> str:
    """"fits (p = 0.42)" or "does not fit (p = 0.001; misfit at τ = 3–40 s)"."""
    q = model.fit_quality
    if q.adequate:
        return f"fits (χ² = {q.chi2:.3g} on {q.dof} dof, p = {q.p_value:.2g})"
    ranges = tau_ranges_text(q.misfit_tau_s)
    return (f"does not fit (χ² = {q.chi2:.3g} on {q.dof} dof, p = {q.p_value:.2g}"
            + (f"; misfit at τ = {ranges})" if ranges else ")"))


def _interval(term: Term) -> tuple[float, float] | None:
    if term.value is None:
        return None
    return (term.value if term.lower is None else term.lower, term.value if term.upper is None else term.upper)


#: Two resolved values disagree when their log difference exceeds this many standard errors of it (the half-widths
#: of their 68 % intervals in quadrature) ...
DISAGREE_Z = 2.0
#: ... and this relative difference: the slope line is read at one point by design and sits a few per cent above the
#: model where neighbouring terms add (IEEE 952 Annex C), so a smaller difference is the method's known bias.
DISAGREE_MIN_RELATIVE = 0.05


def values_differ(a: float, ia: tuple[float, float], b: float, ib: tuple[float, float]) -> bool:
    """Whether two positive estimates with 68 % intervals ``ia``, ``ib`` differ
    (``DISAGREE_Z``, ``DISAGREE_MIN_RELATIVE``).

    >>> values_differ(0.157, (0.156, 0.157), 0.155, (0.155, 0.156))  # 1.3 %: intervals apart, but within the floor
    False
    >>> values_differ(0.20, (0.19, 0.21), 0.15, (0.14, 0.16))
    True
    """
    if not (a > 0 and b > 0 and min(ia) > 0 and min(ib) > 0):
        return not (ia[1] >= ib[0] and ib[1] >= ia[0])
    sa, sb = (math.log(ia[1]) - math.log(ia[0])) / 2.0, (math.log(ib[1]) - math.log(ib[0])) / 2.0
    return abs(math.log(a / b)) > max(DISAGREE_Z * math.hypot(sa, sb), math.log1p(DISAGREE_MIN_RELATIVE))


def disagreements(analyses: dict) -> list[dict]:
    """Per device, sensor, axis and term: where the slope method and the selected model disagree beyond their bounds.

    Each entry holds both terms and a sentence. Two resolved values disagree
    when :func:`values_differ` (their difference beyond twice its standard error
    from the intervals, and beyond 5 %); a term one method resolves and the
    other bounds disagrees when the value lies above the other's upper bound.
    """
    out = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            model, slope = report_terms(analysis.selected[i]), report_terms(analysis.slope[i])
            for key, symbol, label in TERMS[sensor]:
                if key == "bias_instability_m_s2" or symbol in ("Q", "R"):
                    continue
                a, b = model[key], slope[key]
                ia, ib = _interval(a), _interval(b)
                if ia and ib:
                    if not values_differ(a.value, ia, b.value, ib):
                        continue
                    why = ("the slope line is read at one point, where the neighbouring terms still add to the curve, "
                           "which biases it up"
                           if b.value > a.value else "the slope line is read at a point the model puts below the "
                                                     "curve's trend")
                    text = (f"{device} {SENSOR_WORD[sensor]} {axis}: the slope method's {label} {cell_text(b)} and the "
                            f"published model's {cell_text(a)} disagree beyond their bounds; {why}. The model's value "
                            "is published.")
                elif ia and b.upper is not None and a.value > b.upper * 1.0001:
                    text = (f"{device} {SENSOR_WORD[sensor]} {axis}: the model's {label} {cell_text(a)} lies above the "
                            f"slope method's upper bound {b.upper:.3g}; check the figure before trusting it.")
                elif ib and a.upper is not None and b.value > a.upper * 1.0001:
                    text = (f"{device} {SENSOR_WORD[sensor]} {axis}: the slope method reads {label} {cell_text(b)}, "
                            f"above the model's bound {a.upper:.3g}; the model attributes that part of the curve to "
                            "other terms.")
                else:
                    continue
                out.append({"device": device, "sensor": sensor, "axis": axis, "term": label, "model": a.to_json(),
                            "slope": b.to_json(), "text": text})
    return out


def _dominant_terms(model, start: float, end: float) -> list[str]:
    tau = np.geomspace(start, max(end, start * 1.0001), 9)
    parts = model.components(tau)
    if not parts:
        return []
    names = list(parts)
    stack = np.vstack([parts[n] for n in names])
    return sorted({names[k] for k in np.argmax(stack, axis=0)})


def distrust(model) -> list[str]:
    """The terms not to trust when the model does not fit: those that dominate the curve where the data leave it."""
    if model.fit_quality.adequate:
        return []
    names: list[str] = []
    for start, end in model.fit_quality.misfit_tau_s:  # a periodic line is no term a filter or export carries
        names += [n for n in _dominant_terms(model, start, end) if n not in names and not n.startswith("SIN")]
    return names
