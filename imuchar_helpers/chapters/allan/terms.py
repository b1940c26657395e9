"""The Allan chapter's published terms: the selected model (or the slope method) and the overbound as IEEE 952
:class:`~imuchar_helpers.terms.TermSet`, and their metrics.json entries (:func:`sensor_metrics`).
"""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_limits import BAND_TOLERANCE
from imuchar_helpers.analysis.noise_terms import report_json
from imuchar_helpers.chapters.allan.checks import disagreements, distrust
from imuchar_helpers.chapters.allan.names import TERM_WORD, TERMS
from imuchar_helpers.terms import Term, TermSet, plain


def _model_term(model, symbol: str):
    return model.terms.get(symbol)


def dominant_symbols(model, one: AllanResult) -> set[str]:
    """The model's IEEE 952 terms that are its largest component at one or more fitted τ of ``one``.

    A term the selection keeps but that never dominates the model anywhere on
    the fitted curve is not constrained by the data on its own (its share is
    everywhere below another term's); it is reported as not resolved, with
    the model's upper bound, and not drawn.
    """
    low, high = model.tau_range_s
    tau = one.tau_s[(one.tau_s >= low * (1 - 1e-9)) & (one.tau_s <= high * (1 + 1e-9))]
    parts = model.components(tau) if tau.size else {}
    if not parts:
        return set()
    names = list(parts)
    winners = np.argmax(np.vstack([parts[n] for n in names]), axis=0)
    # The output filter's band-limited white ("LP1", ...) is part of N, whose published level it joins.
    return {"N" if names[k].startswith("LP") else names[k] for k in set(winners.tolist())} & set("QNBKR")


def selected_terms(model, fallback: TermSet, *, resolved=None) -> TermSet:
    """The selected model as IEEE 952 terms, all five (raw coefficients in the rate unit; method "selected model").

    A term the model estimates (and, if ``resolved`` is given, one of those
    symbols) carries its value and interval; a term it keeps but that is not
    resolved carries the model's upper bound; a term it leaves out carries the
    model-free upper bound of ``fallback`` (the slope method's envelope), so
    that every export can stay conservative.
    """
    method = f"selected model {model_name(model)} over τ = {model.tau_range_s[0]:.4g}–{model.tau_range_s[1]:.4g} s"
    terms = {}
    for symbol in ("Q", "N", "B", "K", "R"):
        base = fallback[symbol]
        term = _model_term(model, symbol)
        if term is not None and term.value is not None and resolved is not None and symbol not in resolved:
            terms[symbol] = Term(None, None, plain(term.upper), base.unit, method + "; kept by the selection, never "
                                                                                    "dominant",
                                      f"{TERM_WORD[symbol]} is in the selected model but is never its largest term on "
                                      f"the fitted τ: not constrained by the data on its own; value ≤ upper bound")
        elif term is not None and term.value is not None:
            terms[symbol] = Term(float(term.value), plain(term.lower), plain(term.upper), base.unit, method)
        elif term is not None:
            terms[symbol] = Term(None, None, plain(term.upper), base.unit, method + "; bounded, not resolved",
                                      f"{TERM_WORD[symbol]} is in the model but not resolved; value ≤ upper bound")
        else:
            limits = model.trust.limits if getattr(model, "trust", None) is not None else {}
            upper = plain(limits[symbol]) if symbol in limits else base.upper  # the fitted grid's, not the display's
            terms[symbol] = Term(None, None, upper, base.unit, method + "; model-free upper bound",
                                      f"{TERM_WORD[symbol]} is not in the selected model; value ≤ the curve's upper "
                                      "bound")
    return TermSet(terms, "selected model", fallback.rate_unit, tuple(model.tau_range_s), model_name(model))


def slope_published(model, slope: TermSet, *, why: str) -> TermSet:
    """The slope method's readings published in place of a model (``why``: the manifest chose it, or no model fits).

    Each term keeps the slope method's value and bounds, clipped to the curve's model-free limits over the fitted
    range where the model computed them, and its method says that it is the slope method's and why.
    """
    limits = model.trust.limits if getattr(model, "trust", None) is not None else {}
    terms = {}
    for symbol in ("Q", "N", "B", "K", "R"):
        base = slope[symbol]
        method = f"slope method, published because {why}"
        value, lower, upper = base.value, base.lower, base.upper
        limit = limits.get(symbol)
        if limit is not None and math.isfinite(limit):
            upper = limit if upper is None or not math.isfinite(upper) else min(upper, limit)
            if value is not None:
                value = min(value, limit)
                lower = None if lower is None else min(lower, value)
        terms[symbol] = Term(value, lower, upper, base.unit, method, base.reason)
    return TermSet(terms, "slope method", slope.rate_unit, tuple(model.tau_range_s))


def publish_reason(model, publish: str) -> str | None:
    """Why the slope method is published instead of the model on this axis (None: the model is published)."""
    if publish == "slope":
        return 'the manifest sets publish = "slope"'
    trust = getattr(model, "trust", None)
    if trust is not None and trust.distrusted:
        return ("no candidate model follows the curve (its ADEV leaves the measured band by "
                f"{100 * trust.band_misfit:.0f} % at τ = {trust.band_misfit_tau_s:.3g} s, beyond the "
                f"{100 * BAND_TOLERANCE:.0f} % allowed)")
    return None


def overbound_terms(bound, published: TermSet) -> TermSet:
    """The overbounding model's N and K (and any other term it has) as IEEE 952 terms, all five (method "overbound";
    value = lower = upper: a chosen bound, not an estimate).

    A random walk K the overbound does not need is taken from ``published``
    (its value, or its upper bound), so that a filter is never given zero.
    """
    terms = {}
    for symbol in ("Q", "N", "B", "K", "R"):
        base = published[symbol]
        term = bound.terms.get(symbol)
        if term is not None and term.value is not None:
            value = float(term.value)
            factor = bound.inflation.get(symbol)
            how = f"overbound: best fit {inflation_text(factor)}" if factor is not None else "overbound"
            terms[symbol] = Term(value, value, value, base.unit, how)
        elif symbol == "K":
            upper = base.value if base.resolved else base.upper
            terms[symbol] = Term(None, None, upper, base.unit, "published K (the overbound needs none)",
                                      "the overbound needs no random walk here; the published K or its upper bound is "
                                      "given")
        else:
            terms[symbol] = Term(None, None, None, base.unit, "overbound", f"{TERM_WORD[symbol]} not in the overbound")
    return TermSet(terms, "overbound", published.rate_unit)


def inflation_text(factor) -> str:
    """"×1.8", or "added" where the best fit has no such term and the overbound adds one."""
    return "added (not in the best fit)" if factor is None or not math.isfinite(factor) else f"×{factor:.3g}"


def model_name(model) -> str:
    """The selected candidate's name ("N+B+K+GM"): the name of the model's terms."""
    return model.terms.name


def sensor_metrics(analyses: dict) -> dict:
    """metrics.json entries per device/sensor/axis.

    The legacy keys hold the selected model's terms (``{value, lower, upper,
    method, reason}``); ``slope`` the slope method's, ``fit`` the plain
    weighted fit's; ``noise_model``, ``resolution`` and ``overbound`` as
    issue 10 specifies; ``disagreements`` the sentences of :func:`disagreements`.
    """
    out: dict = {}
    notes: dict = {}
    for d in disagreements(analyses):
        notes.setdefault((d["device"], d["sensor"], d["axis"]), []).append(d["text"])
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            selected, slope, fit = (report_json(t[i]) for t in (analysis.selected, analysis.slope, analysis.fit))
            keys = [key for key, _, _ in TERMS[sensor]]
            entry = {key: selected[key] for key in keys}
            entry["slope"] = {key: slope[key] for key in keys}
            entry["fit"] = {key: fit[key] for key in keys}
            entry["noise_model"] = analysis.model[i].to_metrics()
            entry["noise_model"]["distrust"] = distrust(analysis.model[i])
            why = publish_reason(analysis.model[i], analysis.publish)
            entry["noise_model"]["published"] = {
                "source": "slope" if why else "model", "reason": why, "publish": analysis.publish,
                "fit_tau_s": None if analysis.fit_tau_s is None else list(analysis.fit_tau_s)}
            region = analysis.white_region(i)
            if region is not None:  # a short record: the white model's span, and what lies either side
                entry["noise_model"]["short_record"] = region.to_dict()
            r = analysis.resolution[i]
            entry["resolution"] = {"lsb": plain(r.lsb) if r.lsb is not None else None, "unit": r.unit,
                                   "levels": int(r.levels),
                                   "noise_to_lsb": None if r.noise_to_lsb is None else plain(r.noise_to_lsb),
                                   "warning": r.warning}
            entry["overbound"] = analysis.bound[i].to_metrics()
            entry["disagreements"] = notes.get((device, sensor, axis), [])
            entry["spikes"] = analysis.spikes[i].count
            out.setdefault(device, {}).setdefault(sensor, {})[axis] = entry
    return {"devices": out}
