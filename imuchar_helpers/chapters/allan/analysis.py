"""The Allan chapter's computation: one analysis per device and sensor (:class:`SensorAllan`), at the run's rate.

Per axis: the Allan deviation, the selected noise model
(:func:`imuchar_helpers.analysis.noise_model.fit_selected_model`) and its published terms
(:mod:`imuchar_helpers.chapters.allan.terms`), the overbound, the slope-method and weighted-fit cross-checks, the
resolution and the outliers. Every function iterates over the axes present in the data, so one- and two-axis
sensors work as three-axis ones do.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.allan import AllanResult, allan_deviation, uniform_rate
from imuchar_helpers.analysis.noise_model import detect_resolution, fit_selected_model, overbound, residuals_on
from imuchar_helpers.analysis.noise_terms import fit_noise_model, slope_method
from imuchar_helpers.analysis.periodic_lines import find_periodic_lines
from imuchar_helpers.analysis.quality import OutlierReport, detect_outliers, replace_outliers
from imuchar_helpers.chapters.allan.names import RATE_UNIT, UNITS
from imuchar_helpers.chapters.allan.terms import (
    dominant_symbols,
    overbound_terms,
    publish_reason,
    selected_terms,
    slope_published,
)
from imuchar_helpers.chapters.cleaning import CleanedRun, clean_run
from imuchar_helpers.chapters.short_record import short_record_model, short_record_terms
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.reading import RATE_OVERRIDE, RunData
from imuchar_helpers.terms import TermSet


@dataclass(frozen=True)
class SensorAllan:
    """One device's sensor: its Allan deviation per axis, the selected model, its cross-checks
    and what was done to the data.

    Every per-axis field is a tuple in the order of ``axes``.
    """

    device: str
    sensor: str
    axes: tuple[str, ...]
    result: AllanResult
    slope: tuple[TermSet, ...]
    fit: tuple[TermSet, ...]
    model: tuple  # NoiseModel per axis
    selected: tuple[TermSet, ...]
    bound: tuple  # Overbound per axis
    overbound_terms: tuple[TermSet, ...]
    resolution: tuple  # Resolution per axis
    fs_hz: float
    sampling: str
    spikes: tuple[OutlierReport, ...]  # the outliers of each axis (isolated ones replaced when ``despiked``)
    despiked: bool
    publish: str = "model"
    fit_tau_s: tuple | None = None
    white: tuple = ()  # per axis on a short record: the WhiteRegion its published white model holds on, or None

    def white_region(self, i: int):
        """Axis ``i``'s :class:`~imuchar_helpers.analysis.noise_model.WhiteRegion` (short records), else None."""
        return self.white[i] if i < len(self.white) else None

    def axis(self, i: int) -> AllanResult:
        """The 1-D Allan result of axis ``i``."""
        return self.result.channel(i) if self.result.adev.ndim == 2 else self.result

    def resolved(self, i: int) -> set[str]:
        """The IEEE 952 symbols published as resolved on axis ``i``."""
        return {symbol for symbol in "QNBKR" if self.selected[i][symbol].resolved}

    @property
    def adequate(self) -> tuple[bool, ...]:
        """Whether the selected model fits each axis's Allan deviation (its fit quality's verdict), in axis order."""
        return tuple(bool(m.fit_quality.adequate) for m in self.model)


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


def analyse_sensor(time_s: np.ndarray, values: np.ndarray, *, device: str, sensor: str, axes=None,
                   sampling: str = "index", taus="dense", robust: bool = False, fs_hz: float | None = None,
                   publish: str = "model", fit_tau_s=None,
                   outliers: tuple[OutlierReport, ...] | None = None) -> SensorAllan:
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
        spikes = tuple(detect_outliers(values[:, i], channel=f"{device} {sensor} {axis}") for i,
                       axis in enumerate(axes))
        if robust and any(r.count for r in spikes):
            values = np.column_stack([replace_outliers(values[:, i], spikes[i].indices) for i in range(len(axes))])
    else:
        spikes = tuple(outliers)
        if len(spikes) != len(axes):
            raise ImucharError(f"{device} {sensor}: {len(spikes)} outlier reports for {len(axes)} axes; pass one per "
                               "axis")
    resolution = tuple(detect_resolution(values[:, i], unit=RATE_UNIT[sensor]) for i in range(len(axes)))
    rate, fs = uniform_rate(on_stated_rate(time_s, fs_hz, sampling), values, method=sampling, fs=fs_hz)
    result = allan_deviation(rate, fs, taus=taus, noise_model="auto")
    dense = result if isinstance(taus, str) and taus == "dense" else allan_deviation(rate, fs, taus="dense",
                                                                                     noise_model="auto")
    units = UNITS[sensor]
    n_axes = len(axes)

    def channels(r):
        return [r.channel(i) if r.adev.ndim == 2 else r for i in range(n_axes)]

    one, fit_one = channels(result), channels(dense)
    slope = tuple(slope_method(r, rate_unit=units) for r in one)
    fit = tuple(fit_noise_model(r, rate_unit=units) for r in one)
    columns = rate if rate.ndim == 2 else rate[:, None]
    lines = tuple(find_periodic_lines(columns[:, i], fs) for i in range(n_axes))
    model = tuple(fit_selected_model(r, fs=fs, rate_unit=RATE_UNIT[sensor], tau_range_s=fit_range, lines=found)
                  for r, found in zip(fit_one, lines))
    duration_s = rate.shape[0] / fs
    # A short record publishes and draws white noise N alone, where the curve follows −½ (short_record_model).
    white = tuple(short_record_model(m, r, fs=fs, rate_unit=RATE_UNIT[sensor], duration_s=duration_s)
                  for m, r in zip(model, fit_one))
    model, white = tuple(w[0] for w in white), tuple(w[1] for w in white)
    if dense is not result:
        model = tuple(residuals_on(m, r) for m, r in zip(model, one))
    # A short record's overbound bounds the whole fitted curve (the selection's range), not the white span alone:
    # a filter must not be told less than the longer-τ rise the record shows, resolved or not.
    bound = tuple(overbound(r, m if w is None else dataclasses.replace(m, tau_range_s=w.selection_tau_s))
                  for r, m, w in zip(fit_one, model, white))
    selected = []
    for m, s, r in zip(model, slope, fit_one):
        why = publish_reason(m, publish)
        selected.append(slope_published(m, s, why=why) if why
                        else selected_terms(m, s, resolved=dominant_symbols(m, r)))
    selected = tuple(selected)
    # A short record publishes N alone; B, K and R are bounds, with the record that would resolve them.
    selected = tuple(short_record_terms(t, duration_s=duration_s, fs=fs) for t in selected)
    return SensorAllan(device, sensor, axes, result, slope, fit, model, selected, bound,
                       tuple(overbound_terms(b, t) for b,
                             t in zip(bound, selected)), resolution, fs, sampling, spikes, robust,
                       publish, None if fit_tau_s is None else tuple(float(x) for x in fit_tau_s), white)


def _fit_range(fit_tau_s) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in fit_tau_s)
    except (TypeError, ValueError):
        raise ImucharError(f"fit_tau_s = {fit_tau_s!r}: give [low, high] in seconds, low < high") from None
    if not (0 < low < high and math.isfinite(high)):
        raise ImucharError(f"fit_tau_s = {fit_tau_s!r}: give [low, high] in seconds with 0 < low < high")
    return low, high


def analyse_run(data: RunData, *, sampling: str = "index", taus="dense", robust: bool = False,
                cleaned: CleanedRun | None = None, publish: str = "model", fit_tau_s=None) -> dict[tuple[str, str],
                                                                                                   SensorAllan]:
    """:func:`analyse_sensor` for every device and sensor of a run, at the layout's stated rate where it states one.

    With ``cleaned`` (:func:`~imuchar_helpers.chapters.cleaning.clean_run`, what the chapter's other tables read)
    its series and outlier reports are used and ``data`` and ``robust`` are ignored; without it the run is
    cleaned here when ``robust``.
    """
    cleaned = cleaned if cleaned is not None else clean_run(data, robust=robust)
    data = cleaned.data
    out = {}
    for device in data.devices:
        own = data.data_for(device)  # the device's own clock (a bag's devices on their own topics each have one)
        for sensor in own.sensors(device):
            out[(device, sensor)] = analyse_sensor(own.time_s, own.values(device, sensor), device=device,
                                                   sensor=sensor, axes=own.axes(device, sensor), sampling=sampling,
                                                   taus=taus, robust=cleaned.robust, fs_hz=stated_rate(own),
                                                   publish=publish, fit_tau_s=fit_tau_s,
                                                   outliers=cleaned.sensor_reports(device, sensor))
    return out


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


def results_by_device(analyses: dict, sensor: str) -> dict[str, AllanResult]:
    """``{device: AllanResult}``: every device's Allan deviation of ``sensor``."""
    return {device: a.result for (device, s), a in analyses.items() if s == sensor}


def terms_by_device(analyses: dict, sensor: str, method: str = "slope") -> dict:
    """``{device: terms}``: every device's ``method`` attribute (``"slope"`` by default) of its ``sensor`` analysis."""
    return {device: getattr(a, method) for (device, s), a in analyses.items() if s == sensor}


def axes_of(analyses: dict, sensor: str) -> tuple[str, ...]:
    """The axis names of a sensor across devices (the longest list)."""
    return max((a.axes for (d, s), a in analyses.items() if s == sensor), key=len, default=())


def record_s(analysis: SensorAllan) -> float:
    """The length of the record an analysis was made on, s (from its first τ's count of second differences)."""
    result = analysis.result
    m = float(result.tau_s[0]) * result.fs_hz
    return (float(result.n_terms[0]) + 2.0 * m) / result.fs_hz
