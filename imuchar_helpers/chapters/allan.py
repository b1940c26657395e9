"""The Allan chapter's computation: one analysis per device and sensor, then tables and sentences as views of it.

Keeps ``notebooks/02_allan_variance.ipynb`` thin: the notebook calls
:func:`analyse_run` once and shows the tables and sentences these functions
build from the frozen :class:`SensorAllan` results.

What is published: per axis the **selected noise model**
(:func:`imuchar_helpers.analysis.noise_model.fit_selected_model`), converted
to IEEE 952 report units under the legacy metrics keys (``arw_deg_rt_hr``,
``bias_instability_deg_hr``, ...). The slope-line method stays as IEEE 952's
graphical cross-check under ``slope``; where the two disagree beyond their
bounds a sentence says so (:func:`disagreements`). Every function iterates
over the axes present in the data, so one- and two-axis sensors work as
three-axis ones do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.allan import AllanResult, allan_deviation, uniform_rate
from imuchar_helpers.analysis.noise_limits import BAND_TOLERANCE
from imuchar_helpers.analysis.noise_model import detect_resolution, fit_selected_model, overbound, residuals_on
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.analysis.noise_terms import (FitTerms, NoiseTerm, NoiseTerms, SlopeTerms, fit_noise_model, slope_method,
                                                  verdict)
from imuchar_helpers.analysis.quality import OutlierReport, detect_outliers, replace_outliers
from imuchar_helpers.analysis.windowed import block_mean_std
from imuchar_helpers.chapters.cleaning import CleanedRun, clean_run  # noqa: F401  (clean_run: the notebook's entry)
from imuchar_helpers.chapters.exports import export_resolution, kalibr_imu_yaml, terms_beyond_params, matlab_accelparams, matlab_gyroparams, matlab_params_script
from imuchar_helpers.chapters.filter_exports import device_filter_exports
from imuchar_helpers.chapters.short_record import is_short, length_text, short_record_terms
from imuchar_helpers.io.published import published, replica_white_arw_deg_rt_hr
from imuchar_helpers.io.reading import RATE_OVERRIDE, RunData
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2

UNITS = {"gyro": "gyro_deg_s", "accel": "accel_m_s2"}
RATE_UNIT = {"gyro": "deg/s", "accel": "m/s^2"}
PLOT_UNIT = {"gyro": "deg/s", "accel": "m/s²"}
#: The report terms of each sensor, in table order: (metrics key, IEEE symbol, label).
TERMS = {
    "gyro": (("quantization_deg", "Q", "quantization [deg]"), ("arw_deg_rt_hr", "N", "ARW [deg/√h]"),
             ("bias_instability_deg_hr", "B", "bias instability [deg/h]"), ("rrw_deg_hr_rt_hr", "K", "RRW [deg/h/√h]"),
             ("rate_ramp_deg_hr2", "R", "rate ramp [deg/h²]")),
    "accel": (("quantization_m_s", "Q", "quantization [m/s]"), ("vrw_m_s_rt_hr", "N", "VRW [m/s/√h]"),
              ("bias_instability_m_s2", "B", "bias instability [m/s²]"), ("bias_instability_mg", "B", "bias instability [mg]"),
              ("accel_random_walk_m_s2_rt_hr", "K", "acceleration RW [m/s²/√h]"), ("accel_ramp_m_s3", "R", "ramp [m/s³]")),
}
#: Terms every table shows; Q and R only where some axis resolves them.
_ALWAYS = {"N", "B", "K"}
#: Sensor words for prose.
SENSOR_WORD = {"gyro": "gyro", "accel": "accelerometer"}
_TERM_WORD = {"Q": "quantization Q", "N": "white noise N", "B": "bias instability B", "K": "random walk K", "R": "ramp R"}
#: Gauss-Markov σ of a gyro (deg/s) and an accelerometer (m/s²) in report units.
_GM_REPORT = {"gyro": (3600.0, "deg/h"), "accel": (1.0 / 9.80665e-3, "mg")}


@dataclass(frozen=True)
class SelectedTerms(NoiseTerms):
    """The selected noise model's IEEE 952 terms, in the :class:`NoiseTerms` form the exports and tables read."""


@dataclass(frozen=True)
class OverboundTerms(NoiseTerms):
    """The overbounding model's terms (value = lower = upper: a chosen bound, not an estimate)."""


@dataclass(frozen=True)
class SensorAllan:
    """One device's sensor: its Allan deviation per axis, the selected model, its cross-checks and what was done to the data.

    Every per-axis field is a tuple in the order of ``axes``.
    """

    device: str
    sensor: str
    axes: tuple[str, ...]
    result: AllanResult
    slope: tuple[SlopeTerms, ...]
    fit: tuple[FitTerms, ...]
    model: tuple  # NoiseModel per axis
    selected: tuple[SelectedTerms, ...]
    bound: tuple  # Overbound per axis
    overbound_terms: tuple[OverboundTerms, ...]
    resolution: tuple  # Resolution per axis
    fs_hz: float
    sampling: str
    spikes: tuple[OutlierReport, ...]  # the outliers of each axis (isolated ones replaced when ``despiked``)
    despiked: bool
    publish: str = "model"
    fit_tau_s: tuple | None = None

    def axis(self, i: int) -> AllanResult:
        """The 1-D Allan result of axis ``i``."""
        return self.result.channel(i) if self.result.adev.ndim == 2 else self.result

    def resolved(self, i: int) -> set[str]:
        """The IEEE 952 symbols published as resolved on axis ``i``."""
        return {symbol for symbol in "QNBKR" if self.selected[i].raw(symbol).resolved}

    @property
    def adequate(self) -> tuple[bool, ...]:
        return tuple(bool(m.fit_quality.adequate) for m in self.model)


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


def selected_terms(model, fallback: NoiseTerms, *, resolved=None) -> SelectedTerms:
    """The selected model as IEEE 952 :class:`NoiseTerms` (raw coefficients in the rate unit).

    A term the model estimates (and, if ``resolved`` is given, one of those
    symbols) carries its value and interval; a term it keeps but that is not
    resolved carries the model's upper bound; a term it leaves out carries the
    model-free upper bound of ``fallback`` (the slope method's envelope), so
    that every export can stay conservative.
    """
    method = f"selected model {model_name(model)} over τ = {model.tau_range_s[0]:.4g}–{model.tau_range_s[1]:.4g} s"
    terms = {}
    for symbol in ("Q", "N", "B", "K", "R"):
        base = fallback.raw(symbol)
        term = _model_term(model, symbol)
        if term is not None and term.value is not None and resolved is not None and symbol not in resolved:
            terms[symbol] = NoiseTerm(None, None, _plain(term.upper), base.unit, method + "; kept by the selection, never dominant",
                                      f"{_TERM_WORD[symbol]} is in the selected model but is never its largest term on the "
                                      f"fitted τ: not constrained by the data on its own; value ≤ upper bound")
        elif term is not None and term.value is not None:
            terms[symbol] = NoiseTerm(float(term.value), _plain(term.lower), _plain(term.upper), base.unit, method)
        elif term is not None:
            terms[symbol] = NoiseTerm(None, None, _plain(term.upper), base.unit, method + "; bounded, not resolved",
                                      f"{_TERM_WORD[symbol]} is in the model but not resolved; value ≤ upper bound")
        else:
            limits = model.trust.limits if getattr(model, "trust", None) is not None else {}
            upper = _plain(limits[symbol]) if symbol in limits else base.upper  # the fitted grid's, not the display's
            terms[symbol] = NoiseTerm(None, None, upper, base.unit, method + "; model-free upper bound",
                                      f"{_TERM_WORD[symbol]} is not in the selected model; value ≤ the curve's upper bound")
    return SelectedTerms(units=fallback.units, rate_unit=fallback.rate_unit, channel=fallback.channel, method="selected model",
                         tau_range_s=tuple(model.tau_range_s), **terms)


def slope_published(model, slope: NoiseTerms, *, why: str) -> SelectedTerms:
    """The slope method's readings published in place of a model (``why``: the manifest chose it, or no model fits).

    Each term keeps the slope method's value and bounds, clipped to the curve's model-free limits over the fitted
    range where the model computed them, and its method says that it is the slope method's and why.
    """
    limits = model.trust.limits if getattr(model, "trust", None) is not None else {}
    terms = {}
    for symbol in ("Q", "N", "B", "K", "R"):
        base = slope.raw(symbol)
        method = f"slope method, published because {why}"
        value, lower, upper = base.value, base.lower, base.upper
        limit = limits.get(symbol)
        if limit is not None and math.isfinite(limit):
            upper = limit if upper is None or not math.isfinite(upper) else min(upper, limit)
            if value is not None:
                value = min(value, limit)
                lower = None if lower is None else min(lower, value)
        terms[symbol] = NoiseTerm(value, lower, upper, base.unit, method, base.reason)
    return SelectedTerms(units=slope.units, rate_unit=slope.rate_unit, channel=slope.channel, method="slope method",
                         tau_range_s=tuple(model.tau_range_s), **terms)


def publish_reason(model, publish: str) -> str | None:
    """Why the slope method is published instead of the model on this axis (None: the model is published)."""
    if publish == "slope":
        return 'the manifest sets publish = "slope"'
    trust = getattr(model, "trust", None)
    if trust is not None and trust.distrusted:
        return (f"no candidate model follows the curve (its ADEV leaves the measured band by {100 * trust.band_misfit:.0f} % "
                f"at τ = {trust.band_misfit_tau_s:.3g} s, beyond the {100 * BAND_TOLERANCE:.0f} % allowed)")
    return None


def overbound_terms(bound, published: NoiseTerms) -> OverboundTerms:
    """The overbounding model's N and K (and any other term it has) as :class:`NoiseTerms`.

    A random walk K the overbound does not need is taken from ``published``
    (its value, or its upper bound), so that a filter is never given zero.
    """
    terms = {}
    for symbol in ("Q", "N", "B", "K", "R"):
        base = published.raw(symbol)
        term = bound.terms.get(symbol)
        if term is not None and term.value is not None:
            value = float(term.value)
            factor = bound.inflation.get(symbol)
            how = f"overbound: best fit {inflation_text(factor)}" if factor is not None else "overbound"
            terms[symbol] = NoiseTerm(value, value, value, base.unit, how)
        elif symbol == "K":
            upper = base.value if base.resolved else base.upper
            terms[symbol] = NoiseTerm(None, None, upper, base.unit, "published K (the overbound needs none)",
                                      "the overbound needs no random walk here; the published K or its upper bound is given")
        else:
            terms[symbol] = NoiseTerm(None, None, None, base.unit, "overbound", f"{_TERM_WORD[symbol]} not in the overbound")
    return OverboundTerms(units=published.units, rate_unit=published.rate_unit, channel=published.channel, method="overbound",
                          **terms)


def _plain(x):
    return None if x is None or not math.isfinite(float(x)) else float(x)


def stated_rate(data: RunData) -> float | None:
    """The rate the run's layout states (``[layout] sample_rate_hz``, rate source "layout override"), else None.

    Where a layout states the rate, that rate is the run's (chapter 1 reports it): the
    Allan deviation and its noise model use it rather than a rate recomputed from a time
    column that may be on a wrong scale (a logger's clock a few % off, a wrong unit).
    """
    return float(data.sample_rate_hz) if data.rate_source == RATE_OVERRIDE else None


def on_stated_rate(time_s: np.ndarray, fs_hz: float | None, sampling: str = "resample") -> np.ndarray:
    """``time_s`` rescaled about its first sample so that its mean rate is ``fs_hz`` (unchanged when None).

    The steps keep their relative jitter, so the ``"resample"`` treatment still places each
    sample where its clock says, on the stated rate's time scale. The ``"index"`` treatment
    reads only the order of the times, so they are returned as they are (a long memory-mapped
    record is not copied).
    """
    times = np.asarray(time_s, dtype=float)
    if fs_hz is None or sampling != "resample" or times.size < 2 or times[-1] <= times[0]:
        return times
    mean_rate = (times.size - 1) / float(times[-1] - times[0])
    if abs(mean_rate - fs_hz) <= 1e-12 * fs_hz:
        return times
    return times[0] + (times - times[0]) * (mean_rate / fs_hz)


def analyse_sensor(time_s: np.ndarray, values: np.ndarray, *, device: str, sensor: str, axes=None, sampling: str = "index",
                   taus="dense", robust: bool = False, fs_hz: float | None = None, publish: str = "model",
                   fit_tau_s=None, outliers: tuple[OutlierReport, ...] | None = None) -> SensorAllan:
    """Allan deviation, selected noise model, overbound and cross-checks of one sensor's axes.

    Parameters
    ----------
    time_s : numpy.ndarray
        Sample times, s (jittered is fine: see ``sampling``).
    values : numpy.ndarray
        (n, n_axes) or (n,) rates: deg/s for a gyro, m/s² for an accelerometer.
    axes : sequence of str, optional
        Axis names, one per column (default x, y, z, ... as many as there are).
    sampling : {"resample", "index"}
        How the non-uniform steps are treated (:func:`imuchar_helpers.analysis.allan.uniform_rate`).
    robust : bool
        Replace every isolated outlier (:func:`imuchar_helpers.analysis.quality.detect_outliers`: beyond
        10 robust σ of the running median, in runs of at most 3 samples) by interpolation before anything
        else, so a bad sample cannot dominate the curve, the model or the resolution.
    outliers : tuple of OutlierReport, optional
        The outliers of each axis as :func:`~imuchar_helpers.chapters.cleaning.clean_run` found them; ``values``
        are then taken as already cleaned where ``robust`` (the chapter cleans the run once, for every table).
    fs_hz : float, optional
        The run's stated rate, Hz (:func:`stated_rate`): τ, the noise model and the exports'
        rate follow it instead of the time column's mean rate (the times are rescaled to it,
        :func:`on_stated_rate`). Default: the time column's mean rate.
    publish : {"model", "slope"}
        What the legacy keys publish: the selected model (the slope method's readings where no model follows the
        curve), or always the slope method's readings.
    fit_tau_s : (float, float), optional
        The τ range the model is fitted on, s (default: found from the data, :func:`analysis_range`).

    The model is fitted on the dense grid whatever ``taus`` is (``taus`` sets the curve shown and exported), so
    that the published terms do not depend on the grid chosen for display.
    """
    if publish not in ("model", "slope"):
        raise ImucharError(f'analyse_sensor: publish = {publish!r}; use "model" or "slope"')
    fit_range = "auto" if fit_tau_s is None else _fit_range(fit_tau_s)
    values = np.asarray(values, dtype=float)
    values = values[:, None] if values.ndim == 1 else values
    axes = tuple(axes) if axes is not None else ("x", "y", "z")[: values.shape[1]] if values.shape[1] <= 3 else \
        tuple(str(i) for i in range(values.shape[1]))
    if outliers is None:
        spikes = tuple(detect_outliers(values[:, i], channel=f"{device} {sensor} {axis}") for i, axis in enumerate(axes))
        if robust and any(r.count for r in spikes):
            values = np.column_stack([replace_outliers(values[:, i], spikes[i].indices) for i in range(len(axes))])
    else:
        spikes = tuple(outliers)
        if len(spikes) != len(axes):
            raise ImucharError(f"{device} {sensor}: {len(spikes)} outlier reports for {len(axes)} axes; pass one per axis")
    resolution = tuple(detect_resolution(values[:, i], unit=RATE_UNIT[sensor]) for i in range(len(axes)))
    rate, fs = uniform_rate(on_stated_rate(time_s, fs_hz, sampling), values, method=sampling, fs=fs_hz)
    result = allan_deviation(rate, fs, taus=taus, noise_model="auto")
    dense = result if isinstance(taus, str) and taus == "dense" else allan_deviation(rate, fs, taus="dense", noise_model="auto")
    units = UNITS[sensor]
    n_axes = len(axes)

    def channels(r):
        return [r.channel(i) if r.adev.ndim == 2 else r for i in range(n_axes)]

    one, fit_one = channels(result), channels(dense)
    slope = tuple(slope_method(r, units=units) for r in one)
    fit = tuple(fit_noise_model(r, units=units) for r in one)
    model = tuple(fit_selected_model(r, fs=fs, rate_unit=RATE_UNIT[sensor], tau_range_s=fit_range) for r in fit_one)
    if dense is not result:
        model = tuple(residuals_on(m, r) for m, r in zip(model, one))
    bound = tuple(overbound(r, m) for r, m in zip(fit_one, model))
    selected = []
    for m, s, r in zip(model, slope, fit_one):
        why = publish_reason(m, publish)
        selected.append(slope_published(m, s, why=why) if why else selected_terms(m, s, resolved=dominant_symbols(m, r)))
    selected = tuple(selected)
    # A short record publishes N alone; B, K and R are bounds, with the record that would resolve them.
    selected = tuple(short_record_terms(t, duration_s=rate.shape[0] / fs, fs=fs) for t in selected)
    return SensorAllan(device, sensor, axes, result, slope, fit, model, selected, bound,
                       tuple(overbound_terms(b, t) for b, t in zip(bound, selected)), resolution, fs, sampling, spikes, robust,
                       publish, None if fit_tau_s is None else tuple(float(x) for x in fit_tau_s))


def _fit_range(fit_tau_s) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in fit_tau_s)
    except (TypeError, ValueError):
        raise ImucharError(f"fit_tau_s = {fit_tau_s!r}: give [low, high] in seconds, low < high") from None
    if not (0 < low < high and math.isfinite(high)):
        raise ImucharError(f"fit_tau_s = {fit_tau_s!r}: give [low, high] in seconds with 0 < low < high")
    return low, high


def analyse_run(data: RunData, *, sampling: str = "index", taus="dense", robust: bool = False,
                cleaned: CleanedRun | None = None, publish: str = "model", fit_tau_s=None) -> dict[tuple[str, str], SensorAllan]:
    """:func:`analyse_sensor` for every device and sensor of a run, at the layout's stated rate where it states one.

    With ``cleaned`` (:func:`~imuchar_helpers.chapters.cleaning.clean_run`, what the chapter's other tables read)
    its series and outlier reports are used and ``data`` and ``robust`` are ignored; without it the run is
    cleaned here when ``robust``.
    """
    cleaned = cleaned if cleaned is not None else clean_run(data, robust=robust)
    data, fs_hz = cleaned.data, stated_rate(cleaned.data)
    return {(device, sensor): analyse_sensor(data.time_s, data.values(device, sensor), device=device, sensor=sensor,
                                             axes=data.axes(device, sensor), sampling=sampling, taus=taus, robust=cleaned.robust,
                                             fs_hz=fs_hz, publish=publish, fit_tau_s=fit_tau_s,
                                             outliers=cleaned.sensor_reports(device, sensor))
            for device in data.devices for sensor in data.sensors(device)}


# --------------------------------------------------------------------------- cells and tables


def _cell(term: NoiseTerm) -> str:
    if term.value is None:
        bound = f" (< {term.upper:.3g})" if term.upper is not None and math.isfinite(term.upper) else ""
        return f"not resolved{bound}"
    if term.lower is not None and term.upper is not None:
        return f"{term.value:.3g} [{term.lower:.3g}, {term.upper:.3g}]"
    return f"{term.value:.3g}"


def _shown_terms(analyses: dict, sensor: str) -> tuple:
    """The report terms a table shows: N, B, K always, Q and R where some axis of some device resolves them."""
    resolved = {symbol for (d, s), a in analyses.items() if s == sensor for t in a.selected
                for symbol in ("Q", "R") if t.raw(symbol).resolved}
    return tuple(entry for entry in TERMS[sensor] if entry[1] in _ALWAYS | resolved)


def _gm_cells(model, sensor: str) -> str:
    scale, unit = _GM_REPORT[sensor]
    parts = [f"σ {gm.sigma * scale:.3g} [{gm.sigma_lower * scale:.3g}, {gm.sigma_upper * scale:.3g}] {unit}, "
             f"τc {gm.tau_c_s:.3g} [{gm.tau_c_lower_s:.3g}, {gm.tau_c_upper_s:.3g}] s" for gm in model.gauss_markov]
    return "; ".join(parts) if parts else "none selected"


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
    return f"does not fit (χ² = {q.chi2:.3g} on {q.dof} dof, p = {q.p_value:.2g}" + (f"; misfit at τ = {ranges})" if ranges else ")")


def _axis_frame(analyses: dict, sensor: str, make_row) -> pd.DataFrame:
    """One row per device and axis of ``sensor``: ``make_row(analysis, i)`` after the device and axis, indexed by both."""
    rows = [{"device": device, "axis": axis} | make_row(analysis, i)
            for (device, s), analysis in analyses.items() if s == sensor for i, axis in enumerate(analysis.axes)]
    return pd.DataFrame(rows).set_index(["device", "axis"]) if rows else pd.DataFrame()


def model_table(analyses: dict, sensor: str) -> pd.DataFrame:
    """The published model per device and axis: each term's value [lower, upper] (68 %), the Gauss-Markov terms and the fit."""
    shown = _shown_terms(analyses, sensor)

    def row(analysis, i):
        report = analysis.selected[i].report()
        return {label: _cell(report[key]) for key, _, label in shown} | {
            "Gauss-Markov": _gm_cells(analysis.model[i], sensor), "fit": fit_words(analysis.model[i])}

    return _axis_frame(analyses, sensor, row)


def slope_table(analyses: dict, sensor: str) -> pd.DataFrame:
    """The slope method (IEEE 952's graphical cross-check) per device and axis, beside whether it agrees with the model."""
    found = disagreements(analyses)
    shown = [(key, label) for key, symbol, label in TERMS[sensor] if symbol in _ALWAYS and key != "bias_instability_m_s2"]

    def row(analysis, i):
        slope = analysis.slope[i].report()
        axis = analysis.axes[i]
        terms = [d["term"] for d in found if (d["device"], d["sensor"], d["axis"]) == (analysis.device, sensor, axis)]
        return {f"{label} slope": _cell(slope[key]) for key, label in shown} | {
            "against the model": "; ".join(terms) + " disagree" if terms else "agrees within bounds"}

    return _axis_frame(analyses, sensor, row)


def terms_table(analyses: dict, sensor: str) -> pd.DataFrame:
    """Both views side by side: the published (selected-model) terms and the slope method's."""
    model, slope = model_table(analyses, sensor), slope_table(analyses, sensor)
    return model.join(slope) if not model.empty else model


def _interval(term: NoiseTerm) -> tuple[float, float] | None:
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
    """Whether two positive estimates with 68 % intervals ``ia``, ``ib`` differ (``DISAGREE_Z``, ``DISAGREE_MIN_RELATIVE``).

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
            model, slope = analysis.selected[i].report(), analysis.slope[i].report()
            for key, symbol, label in TERMS[sensor]:
                if key == "bias_instability_m_s2" or symbol in ("Q", "R"):
                    continue
                a, b = model[key], slope[key]
                ia, ib = _interval(a), _interval(b)
                if ia and ib:
                    if not values_differ(a.value, ia, b.value, ib):
                        continue
                    why = ("the slope line is read at one point, where the neighbouring terms still add to the curve, which biases it up"
                           if b.value > a.value else "the slope line is read at a point the model puts below the curve's trend")
                    text = (f"{device} {SENSOR_WORD[sensor]} {axis}: the slope method's {label} {_cell(b)} and the published "
                            f"model's {_cell(a)} disagree beyond their bounds; {why}. The model's value is published.")
                elif ia and b.upper is not None and a.value > b.upper * 1.0001:
                    text = (f"{device} {SENSOR_WORD[sensor]} {axis}: the model's {label} {_cell(a)} lies above the slope "
                            f"method's upper bound {b.upper:.3g}; check the figure before trusting it.")
                elif ib and a.upper is not None and b.value > a.upper * 1.0001:
                    text = (f"{device} {SENSOR_WORD[sensor]} {axis}: the slope method reads {label} {_cell(b)}, above the "
                            f"model's bound {a.upper:.3g}; the model attributes that part of the curve to other terms.")
                else:
                    continue
                out.append({"device": device, "sensor": sensor, "axis": axis, "term": label, "model": a.to_dict(),
                            "slope": b.to_dict(), "text": text})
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
    for start, end in model.fit_quality.misfit_tau_s:
        names += [n for n in _dominant_terms(model, start, end) if n not in names]
    return names


def adequacy_notes(analyses: dict) -> list[str]:
    """One sentence per axis whose selected model does not fit: where, and which terms not to trust and why."""
    notes = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            model = analysis.model[i]
            if model.fit_quality.adequate:
                continue
            names = distrust(model)
            ranges = tau_ranges_text(model.fit_quality.misfit_tau_s) or "no single range"
            words = ", ".join(_TERM_WORD.get(n, f"Gauss-Markov {n}") for n in names) or "every term"
            notes.append(f"{device} {SENSOR_WORD[sensor]} {axis}: the model does not fit "
                         f"(p = {model.fit_quality.p_value:.2g}); the curve leaves its band at τ = {ranges}. Do not trust "
                         f"{words}: {'it dominates' if len(names) == 1 else 'they dominate'} the model there, so "
                         f"{'its value absorbs' if len(names) == 1 else 'their values absorb'} a feature no term of the model makes.")
    return notes


def resolution_table(analyses: dict) -> pd.DataFrame:
    """Quantization found in the data per device, sensor and axis: LSB, distinct levels, noise in LSB, warning."""
    rows = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            r = analysis.resolution[i]
            rows.append({"device": device, "sensor": sensor, "axis": axis, "LSB": r.lsb, "unit": r.unit, "levels": r.levels,
                         "noise [LSB]": r.noise_to_lsb, "warning": r.warning or ""})
    return pd.DataFrame(rows)


def overbound_table(analyses: dict) -> pd.DataFrame:
    """The overbounding model per device, sensor and axis: each term and its inflation over the best fit."""
    rows = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            report = analysis.overbound_terms[i].report()
            row = {"device": device, "sensor": sensor, "axis": axis}
            for key, symbol, label in TERMS[sensor]:
                if report[key].value is None or key == "bias_instability_m_s2":
                    continue
                row[label] = f"{report[key].value:.3g}"
                factor = analysis.bound[i].inflation.get(symbol)
                if factor is not None:
                    row[f"{symbol} inflation"] = inflation_text(factor)
            for name, factor in analysis.bound[i].inflation.items():
                if name.startswith("GM"):
                    row[f"{name} inflation"] = inflation_text(factor)
            rows.append(row)
    return pd.DataFrame(rows).fillna("—")


def inflation_text(factor) -> str:
    """"×1.8", or "added" where the best fit has no such term and the overbound adds one."""
    return "added (not in the best fit)" if factor is None or not math.isfinite(factor) else f"×{factor:.3g}"


def unresolved_reasons(analyses: dict) -> pd.DataFrame:
    """Why each published (selected-model) N, B or K is not a number."""
    rows = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            report = analysis.selected[i].report()
            for key, symbol, label in TERMS[sensor]:
                term = report[key]
                if symbol in _ALWAYS and term.value is None and key != "bias_instability_mg":
                    rows.append({"device": device, "sensor": sensor, "axis": axis, "term": label, "reason": term.reason})
    return pd.DataFrame(rows)


#: (sensor, metrics key, datasheet attribute) compared with the datasheets.
DATASHEET_FIELDS = (
    ("gyro", "arw_deg_rt_hr", "gyro_arw_deg_rt_hr"),
    ("gyro", "bias_instability_deg_hr", "gyro_bias_instability_deg_hr"),
    ("gyro", "rrw_deg_hr_rt_hr", "gyro_rrw_deg_hr_rt_hr"),
    ("accel", "vrw_m_s_rt_hr", "accel_vrw_m_s_rt_hr"),
    ("accel", "bias_instability_mg", "accel_bias_instability_mg"),
)


def datasheet_table(analyses: dict, datasheets: dict) -> pd.DataFrame:
    """The published gyro and accelerometer terms against each device's datasheet: ratio and verdict.

    The datasheet column is IEEE 952's B whatever the file's convention; the
    ``as written`` column says what the datasheet printed (an ADI/ST/Bosch
    in-run bias stability is the Allan floor, 0.6643·B).
    """
    rows = []
    for (device, sensor), analysis in analyses.items():
        sheet = datasheets.get(device)
        if sheet is None:
            continue
        for i, axis in enumerate(analysis.axes):
            report = analysis.selected[i].report()
            for s, key, field in DATASHEET_FIELDS:
                datasheet = getattr(sheet, field, None)
                if s != sensor or datasheet is None:
                    continue
                term = report[key]
                rows.append({"device": device, "sensor": sensor, "axis": axis, "term": key, "measured": term.value,
                             "lower": term.lower, "upper": term.upper, "datasheet": datasheet,
                             "ratio": term.value / datasheet if term.value is not None and datasheet else None,
                             "verdict": verdict(term.to_dict(), datasheet), "as written": sheet.written(field) or ""})
    return pd.DataFrame(rows)


def std_arw_check(analyses: dict, data: RunData) -> pd.DataFrame:
    """The consistency check the thesis missed: for white rate noise sampled at fs, σ ≈ N·√fs.

    Returns per device and gyro axis the ARW implied by the sample std
    (60·σ/√fs, deg/√h) beside the published ARW (selected model); a ratio well
    above 1 means the std holds more than white rate noise (high-frequency
    noise such as quantization or white angle noise, or slow drift).
    """
    rows = []
    for (device, sensor), analysis in analyses.items():
        if sensor != "gyro":
            continue
        gyro = data.values(device, "gyro")
        std = [block_mean_std(gyro[:, i])[1] for i in range(gyro.shape[1])]  # in blocks: no full-length temporary
        for i, axis in enumerate(analysis.axes):
            arw = analysis.selected[i].report()["arw_deg_rt_hr"].value
            implied = 60.0 * std[i] / math.sqrt(data.sample_rate_hz)
            rows.append({"device": device, "axis": axis, "std [deg/s]": std[i], "ARW implied by std [deg/√h]": implied,
                         "ARW from Allan [deg/√h]": arw, "implied / Allan": implied / arw if arw else None})
    return pd.DataFrame(rows)


def thesis_table2(analyses: dict) -> pd.DataFrame:
    """The thesis's Table 2 beside the published gyro ARW and bias instability (and the slope method's), with notes."""
    table2 = published()["table2"]
    truth = replica_white_arw_deg_rt_hr()
    rows = []
    for device in ("epson", "sbg"):
        analysis = analyses.get((device, "gyro"))
        if analysis is None:
            continue
        for i, axis in enumerate(analysis.axes):
            if axis not in ("x", "y", "z"):
                continue
            k = ("x", "y", "z").index(axis)
            report, slope = analysis.selected[i].report(), analysis.slope[i].report()
            arw_note = "thesis formula A2 (√(τ·60)) is garbled; here ARW = 60·N"
            if device == "epson" and axis == "z":
                arw_note = "thesis value ~10× its x and y with the same std: a reading error"
            rows.append({"device": device, "axis": axis,
                         "thesis ARW [deg/√h]": table2[device]["arw_deg_rt_hr"][k], "ARW [deg/√h]": report["arw_deg_rt_hr"].value,
                         "slope ARW [deg/√h]": slope["arw_deg_rt_hr"].value, "replica's own ARW [deg/√h]": truth.get(device),
                         "thesis BI [deg/h]": table2[device]["bias_instability_deg_hr"][k],
                         "BI [deg/h]": report["bias_instability_deg_hr"].value, "note": arw_note})
    return pd.DataFrame(rows)


def thesis_arw_sentence(analyses: dict) -> str:
    """What the selected model gives for the replica's devices whose white noise the generator sets, against the slope method."""
    out = []
    for device, truth in replica_white_arw_deg_rt_hr().items():
        analysis = analyses.get((device, "gyro"))
        if analysis is None:
            continue
        model = [t.report()["arw_deg_rt_hr"].value for t in analysis.selected]
        slope = [t.report()["arw_deg_rt_hr"].value for t in analysis.slope]
        model = [v for v in model if v is not None]
        slope = [v for v in slope if v is not None]
        if not model:
            continue
        within = all(abs(v / truth - 1) < 0.05 for v in model)
        text = (f"**{device} white noise.** The replica gives the {device} a white rate noise of {truth:g} deg/√h, with white "
                f"angle noise (an ADEV slope of −1) on top. The published model gives ARW {min(model):.3g}–{max(model):.3g} deg/√h "
                f"on its {len(model)} axes, " + ("the replica's own value within 5 %" if within else f"against the replica's {truth:g}"))
        if slope:
            text += (f"; the slope method reads {min(slope):.3g}–{max(slope):.3g}, because its −½ line goes through a point "
                     f"where the −1 term still adds to the curve")
        thesis = published()["table2"].get(device, {}).get("arw_deg_rt_hr")
        if thesis:
            text += f". The thesis's Table 2 gives {min(thesis):.3g}–{max(thesis):.3g} deg/√h for the {device}"
        out.append(text + ".")
    return "\n\n".join(out)


def sampling_effect(time_s: np.ndarray, values: np.ndarray, *, taus_s=(0.1, 0.5, 1.0, 10.0, 100.0),
                    fs_hz: float | None = None) -> pd.DataFrame:
    """ADEV with the two treatments of jittered steps, at a few τ: resampled to a uniform grid, and index-based.

    Parameters
    ----------
    values : numpy.ndarray
        (n,) or (n, k) rates; the first column is used.
    fs_hz : float, optional
        The run's stated rate (:func:`stated_rate`), as in :func:`analyse_sensor`.
    """
    x = values[:, 0] if values.ndim == 2 else values
    span = float(time_s[-1] - time_s[0]) if len(time_s) > 1 else 0.0
    taus_s = [tau for tau in taus_s if tau <= span / 2.0] or list(taus_s)[:1]  # a short record: the τ it has
    out = {}
    for method in ("resample", "index"):
        rate, fs = uniform_rate(on_stated_rate(time_s, fs_hz, method), x, method=method, fs=fs_hz)
        result = allan_deviation(rate, fs, taus=np.asarray(taus_s, dtype=float))
        out[method] = pd.Series(result.adev, index=result.tau_s)
    frame = pd.DataFrame(out)
    frame.index.name = "τ [s]"
    frame["index / resample"] = frame["index"] / frame["resample"]
    return frame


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
            selected, slope, fit = analysis.selected[i].report(), analysis.slope[i].report(), analysis.fit[i].report()
            keys = [key for key, _, _ in TERMS[sensor]]
            entry = {key: selected[key].to_dict() for key in keys}
            entry["slope"] = {key: slope[key].to_dict() for key in keys}
            entry["fit"] = {key: fit[key].to_dict() for key in keys}
            entry["noise_model"] = analysis.model[i].to_metrics()
            entry["noise_model"]["distrust"] = distrust(analysis.model[i])
            why = publish_reason(analysis.model[i], analysis.publish)
            entry["noise_model"]["published"] = {"source": "slope" if why else "model", "reason": why,
                                                  "publish": analysis.publish,
                                                  "fit_tau_s": None if analysis.fit_tau_s is None else list(analysis.fit_tau_s)}
            r = analysis.resolution[i]
            entry["resolution"] = {"lsb": _plain(r.lsb) if r.lsb is not None else None, "unit": r.unit, "levels": int(r.levels),
                                   "noise_to_lsb": None if r.noise_to_lsb is None else _plain(r.noise_to_lsb), "warning": r.warning}
            entry["overbound"] = analysis.bound[i].to_metrics()
            entry["disagreements"] = notes.get((device, sensor, axis), [])
            entry["spikes"] = analysis.spikes[i].count
            out.setdefault(device, {}).setdefault(sensor, {})[axis] = entry
    return {"devices": out}


def results_by_device(analyses: dict, sensor: str) -> dict[str, AllanResult]:
    return {device: a.result for (device, s), a in analyses.items() if s == sensor}


def terms_by_device(analyses: dict, sensor: str, method: str = "slope") -> dict:
    return {device: getattr(a, method) for (device, s), a in analyses.items() if s == sensor}


def axes_of(analyses: dict, sensor: str) -> tuple[str, ...]:
    """The axis names of a sensor across devices (the longest list)."""
    return max((a.axes for (d, s), a in analyses.items() if s == sensor), key=len, default=())


def _range_text(values, unit: str) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "not resolved"
    return f"{min(values):.3g}–{max(values):.3g} {unit}" if len(values) > 1 else f"{values[0]:.3g} {unit}"


def summary_markdown(analyses: dict, datasheets: dict) -> str:
    """A few sentences per device and sensor, every number from the analyses: the published terms and whether the model fits."""
    lines = []
    for (device, sensor), analysis in analyses.items():
        reports = [t.report() for t in analysis.selected]
        n_axes = len(analysis.axes)
        parts = []
        for key, symbol, label in TERMS[sensor]:
            if symbol not in _ALWAYS or key == "bias_instability_m_s2":
                continue
            values = [r[key].value for r in reports]
            name, unit = label.split(" [")
            resolved = sum(v is not None for v in values)
            parts.append(f"{name} {_range_text(values, unit.rstrip(']'))}" + (f" ({resolved} of {n_axes} axes)" if resolved < n_axes else ""))
        fits = [m.fit_quality.adequate for m in analysis.model]
        if all(fits):
            fit_text = "the selected model fits the measured curve on every axis"
        else:
            bad = [a for a, ok in zip(analysis.axes, fits) if not ok]
            fit_text = f"the selected model does **not** fit on axis {', '.join(bad)} (see the warnings above)"
        gm = sum(len(m.gauss_markov) for m in analysis.model)
        text = f"- **{device}** {SENSOR_WORD[sensor]}: " + "; ".join(parts) + f". {fit_text[0].upper() + fit_text[1:]}"
        if gm:
            text += f", with {gm} Gauss-Markov term{'s' if gm > 1 else ''} over its axes"
        sheet = datasheets.get(device)
        if sheet is not None:
            verdicts = []
            for s, key, field in DATASHEET_FIELDS:
                datasheet = getattr(sheet, field, None)
                if s == sensor and datasheet is not None:
                    verdicts.append(f"{key.split('_')[0].upper() if key.startswith(('arw', 'vrw', 'rrw')) else 'bias instability'} "
                                    f"{verdict(reports[0][key].to_dict(), datasheet)}")
            if verdicts:
                text += f". Against the datasheet ({analysis.axes[0]} axis): " + ", ".join(verdicts)
        lines.append(text + ".")
    return "\n".join(lines)


# --------------------------------------------------------------------------- exports


def _fit_line(analysis: SensorAllan) -> str:
    parts = [f"{axis} {'fits' if m.fit_quality.adequate else 'does NOT fit'} (p = {m.fit_quality.p_value:.2g})"
             for axis, m in zip(analysis.axes, analysis.model)]
    return f"{SENSOR_WORD[analysis.sensor]}: " + ", ".join(parts)


def model_name(model) -> str:
    """The selected candidate's name ("N+B+K+GM"), from the model's candidates."""
    return next((str(getattr(c, "name", c)) for c in model.candidates if getattr(c, "selected", False)), "+".join(model.terms))


def record_s(analysis: SensorAllan) -> float:
    """The length of the record an analysis was made on, s (from its first τ's count of second differences)."""
    result = analysis.result
    m = float(result.tau_s[0]) * result.fs_hz
    return (float(result.n_terms[0]) + 2.0 * m) / result.fs_hz


def export_header(run_id: str, analyses: list[SensorAllan], *, what: str) -> list[str]:
    """Comment lines for an export: the run, the model, whether it fits per axis, and which terms not to trust."""
    per_axis = "; ".join(f"{SENSOR_WORD[a.sensor]} " + ", ".join(f"{axis} {model_name(m)}" for axis, m in zip(a.axes, a.model))
                         for a in analyses)
    n_candidates = max((len(m.candidates) for a in analyses for m in a.model), default=0)
    lines = [f"Run: {run_id}. {what}",
             f"Model: the selected noise model per axis (lowest information criterion among {n_candidates} candidates; "
             f"see the Allan chapter): {per_axis}.",
             "Fit: " + "; ".join(_fit_line(a) for a in analyses) + "."]
    duration = min((record_s(a) for a in analyses), default=None)
    if duration is not None and is_short(duration):
        lines.append(f"SHORT RECORD ({length_text(duration)}): a short-record estimate; only the white noise N is resolved, "
                     "the random-walk fields are upper bounds (see the Allan chapter).")
    for a in analyses:
        for axis, model in zip(a.axes, a.model):
            names = distrust(model)
            if not model.fit_quality.adequate:
                ranges = tau_ranges_text(model.fit_quality.misfit_tau_s, sep="-") or "no single range"
                lines.append(f"DO NOT TRUST {SENSOR_WORD[a.sensor]} {axis}: {', '.join(names) or 'any term'} "
                             f"(the measured curve leaves the model at tau = {ranges}).")
    return lines


def device_exports(run_id: str, device: str, analyses: dict, *, constant_bias: dict, datasheet=None,
                   filter_rate_hz: float = 0.0, rostopic: str | None = None,
                   nominal_rate_hz: float | None = None) -> dict[str, str]:
    """Every export file of one device: ``{relative path: text}``.

    * ``exports/<device>_imu.yaml`` (Kalibr) with the published numbers, and
      ``exports/<device>_imu_overbound.yaml`` with the overbounding model, for
      a device with both sensors;
    * ``exports/<device>_gyroparams.m`` and ``exports/<device>_accelparams.m``
      (MATLAB) for three-axis sensors, with the selected K (or its bound),
      ``Resolution`` and ``MeasurementRange`` from the datasheet or else the
      measured LSB.

    Parameters
    ----------
    constant_bias : dict
        ``{sensor: per-axis mean}`` in deg/s and m/s² (gravity is removed from the accelerometer's here).
    filter_rate_hz : float
        The rate of the filter the exports of :mod:`imuchar_helpers.chapters.filter_exports` assume (0: the sensor's).
    rostopic : str, optional
        Kalibr's ``rostopic``: the bag's topic or the layout's ``ros_topic`` (default Kalibr's ``/imu0``).
    nominal_rate_hz : float, optional
        Kalibr's ``update_rate`` (:func:`imuchar_helpers.analysis.timing.nominal_rate_hz`); the analysis rate is
        written beside it as the measured mean. Default: the analysis rate.
    """
    gyro, accel = analyses.get((device, "gyro")), analyses.get((device, "accel"))
    kalibr = {"rostopic": rostopic or "/imu0", "measured_rate_hz": gyro.fs_hz if gyro else None}
    update_rate = nominal_rate_hz or (gyro.fs_hz if gyro else None)
    out: dict[str, str] = {}
    present = [a for a in (gyro, accel) if a is not None]
    if present:
        inflation = "; ".join(f"{SENSOR_WORD[a.sensor]} {axis}: " + ", ".join(f"{k} {inflation_text(v)}" for k, v in b.inflation.items())
                              for a in present for axis, b in zip(a.axes, a.bound))
        headers = {"best": export_header(run_id, present, what="The published terms (metrics.json), best fit."),
                   "overbound": export_header(run_id, present, what="The OVERBOUNDING model for filters: its Allan deviation "
                                              "is at or above the measured curve's upper confidence bound at every fitted tau.")
                   + [f"Inflation over the best fit: {inflation}."]}
        out.update(device_filter_exports(device, gyro, accel, headers=headers, filter_rate_hz=filter_rate_hz,
                                         datasheet=datasheet))
    if gyro and accel:
        both = [gyro, accel]
        out[f"exports/{device}_imu.yaml"] = kalibr_imu_yaml(
            gyro.selected, accel.selected, update_rate, header=export_header(run_id, both, what="The published terms (metrics.json)."),
            **kalibr)
        factors = "; ".join(f"{SENSOR_WORD[a.sensor]} {axis}: " + ", ".join(f"{k} {inflation_text(v)}" for k, v in b.inflation.items())
                            for a in both for axis, b in zip(a.axes, a.bound))
        gm = [f"{SENSOR_WORD[a.sensor]} {axis} {name}" for a in both for axis, b in zip(a.axes, a.bound)
              for name in b.inflation if name.startswith("GM")]
        header = export_header(run_id, both, what="The OVERBOUNDING model for filters: its Allan deviation is at or above the "
                               "measured curve's upper confidence bound at every fitted tau.")
        header.append(f"Inflation over the best fit: {factors}.")
        if gm:
            header.append(f"Gauss-Markov terms of the overbound ({', '.join(gm)}) have no Kalibr field; model them as extra states.")
        out[f"exports/{device}_imu_overbound.yaml"] = kalibr_imu_yaml(gyro.overbound_terms, accel.overbound_terms, update_rate,
                                                                      header=header, **kalibr)
    skipped = []
    for analysis in (gyro, accel):
        if analysis is None or len(analysis.axes) != 3:
            continue  # MATLAB's gyroparams/accelparams are three-axis objects
        unresolved = [axis for axis, terms in zip(analysis.axes, analysis.selected) if not terms.raw("N").resolved]
        if unresolved:  # NoiseDensity has no upper-bound form in MATLAB's object: say so rather than write a guess
            name = "gyroparams" if analysis.sensor == "gyro" else "accelparams"
            reasons = "; ".join(f"{axis}: {analysis.selected[analysis.axes.index(axis)].raw('N').reason}" for axis in unresolved)
            skipped.append(f"{device}_{name}.m: the white noise N is not resolved on axis {', '.join(unresolved)} ({reasons})")
            continue
        sensor = analysis.sensor
        resolution, where = _resolution_for(analysis, datasheet)
        header = export_header(run_id, [analysis], what=f"Resolution: {where}.")
        beyond = terms_beyond_params(analysis.axes, analysis.selected, [m.gauss_markov for m in analysis.model],
                                     unit=RATE_UNIT[sensor])
        if beyond:
            header.append(f"Not carried by {'gyroparams' if sensor == 'gyro' else 'accelparams'} (no such property): "
                          f"{'; '.join(beyond)}. Model them as extra states; chapter 5 simulates them.")
        bias = np.asarray(constant_bias[sensor], dtype=float)
        if sensor == "gyro":
            rng = None if datasheet is None else datasheet.gyro_range_deg_s
            params = matlab_gyroparams(analysis.selected, constant_bias_deg_s=bias, resolution_deg_s=resolution, range_deg_s=rng)
        else:
            gravity = np.where(np.abs(bias) == np.abs(bias).max(), np.sign(bias) * STANDARD_GRAVITY_M_S2, 0.0)
            rng = None if datasheet is None or datasheet.accel_range_g is None else datasheet.accel_range_g * STANDARD_GRAVITY_M_S2
            params = matlab_accelparams(analysis.selected, constant_bias_m_s2=bias - gravity, resolution_m_s2=resolution,
                                        range_m_s2=rng)
        name = "gyroparams" if sensor == "gyro" else "accelparams"
        out[f"exports/{device}_{name}.m"] = matlab_params_script(params, kind=sensor, header=header)
    if skipped:
        out[f"exports/{device}_not_exported.txt"] = "\n".join(
            [f"Run {run_id}, device {device}: exports not written, and why."] + skipped) + "\n"
    return out


def _resolution_for(analysis: SensorAllan, datasheet) -> tuple[float | None, str]:
    """(LSB in deg/s or m/s², where it came from): :func:`~imuchar_helpers.chapters.exports.export_resolution`."""
    return export_resolution(analysis.sensor, datasheet, [r.lsb for r in analysis.resolution])


# --------------------------------------------------------------------------- prose (thesis text only for thesis runs)

THESIS_STD_NOTE = (
    "The thesis's Table 1 std of 0.012 deg/s (Epson) and 0.0486 deg/s (SBG) imply about 0.16 and 0.65 deg/√h, "
    "against the 0.071 and 0.33 of its Table 2; it never compared them."
)

THESIS_COMPARISON_NOTE = """For the thesis's replica, its published Table 2 stands beside the recomputed values. The replica is SYNTHETIC and its noise is a documented reconstruction: bias instability at the datasheet values (6 and 8 deg/h) as flicker noise; for the Epson, white rate noise scaled to Table 1's std, so its Allan ARW follows the std-implied value of the check above; for the SBG, its datasheet ARW of 0.16 deg/√h plus white angle noise (an ADEV slope of −1) filling Table 1's std. The recomputed values therefore test the method, not the thesis's IMUs. Where they differ from Table 2, the thesis's own numbers explain why:

- **Formula A2** of the thesis, "ARW = √(τ·60)", is garbled. N is the value of the −½ line at τ = 1 s; with rates in deg/s it is in deg/√s, and the ARW in deg/√h is 60·N.
- **The Epson z ARW of 0.8686 deg/√h** is about ten times its x and y values while its standard deviation matches theirs: almost certainly a misreading of the plot.
- **The std check above** shows the thesis's Table 2 ARW values are too low for its own Table 1 std, by about a factor of two."""

OVERBOUND_NOTE = (
    "A Kalman filter propagates the noise it is told about: if its model is below the sensor's real noise at any "
    "averaging time, the filter grows over-confident there, rejects good measurements and drifts, which is why users "
    "of Kalibr, VINS and OpenVINS are told to inflate best-fit numbers by 10 to 20×. The overbound replaces that guess "
    "with the smallest inflation of the fitted terms whose Allan deviation stays at or above the measured curve's upper "
    "confidence bound at every fitted τ, so the filter is never told the sensor is better than the data show."
)


def publish_notes(analyses: dict) -> list[str]:
    """One sentence per axis whose legacy terms are the slope method's, not the model's, with why; and the fit range."""
    notes = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            why = publish_reason(analysis.model[i], analysis.publish)
            if why:
                notes.append(f"{device} {SENSOR_WORD[sensor]} {axis}: its ARW, bias instability and random walk are the "
                             f"slope method's readings, labelled so in every table and export, because {why}; no "
                             f"datasheet verdict rests on the model there.")
        if analysis.fit_tau_s is not None:
            notes.append(f"{device} {SENSOR_WORD[sensor]}: the model is fitted on τ = {analysis.fit_tau_s[0]:g}–"
                         f"{analysis.fit_tau_s[1]:g} s, as the manifest's fit_tau_s sets.")
    return notes


def warnings_markdown(analyses: dict) -> str:
    """Blockquotes for every axis whose model does not fit and every resolution warning ('' when there are none)."""
    lines = [f"> **The model does not fit.** {note}" for note in adequacy_notes(analyses)]
    lines += [f"> **Published from the slope method.** {note}" for note in publish_notes(analyses)]
    for (device, sensor), analysis in analyses.items():
        for axis, r in zip(analysis.axes, analysis.resolution):
            if r.warning:
                lines.append(f"> **Quantization, {device} {SENSOR_WORD[sensor]} {axis}:** {r.warning}")
    return "\n>\n".join(lines)


def disagreement_markdown(analyses: dict) -> str:
    """The slope method against the published model, in words."""
    found = disagreements(analyses)
    if not found:
        return "The slope method agrees with the published model within their bounds on every term it resolves."
    return "Where the slope method and the published model disagree beyond their bounds:\n\n" + "\n".join(f"- {d['text']}" for d in found)


def coverage_markdown() -> str:
    """The estimator's methods note with its Monte Carlo bias and coverage table (the one ``make validate`` last wrote)."""
    from imuchar_helpers.analysis.noise_model import methods_note

    return methods_note()
