"""Chapter 5's inputs: each device's two parameter sets (datasheet, measured) and its measured Allan deviation.

The measured set is the model the Allan chapter published (its metrics), or, without them, the slope method's
terms measured here; :func:`device_models` builds both sets of every chosen device.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult, uniform_rate
from imuchar_helpers.analysis.gyro_model import GyroParams
from imuchar_helpers.analysis.noise_terms import report_json, slope_method
from imuchar_helpers.analysis.windowed import BLOCK, block_starts
from imuchar_helpers.chapters.allan import on_stated_rate, stated_rate
from imuchar_helpers.chapters.cleaning import clean_run
from imuchar_helpers.chapters.exports import export_resolution, matlab_gyroparams
from imuchar_helpers.chapters.measured_params import gyro_params_from_metrics
from imuchar_helpers.chapters.model.settings import (
    ALLAN_METRICS,
    CONFIDENCE,
    MODEL_TERMS,
    SOURCES,
    TERMS,
    ChapterSettings,
    adev_of,
)
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.datasheets import Datasheet, load_datasheet
from imuchar_helpers.metrics import RunMetrics, read_metrics
from imuchar_helpers.terms import Term, TermSet
from imuchar_helpers.units import AXES


def measured_metrics(report_dir) -> RunMetrics | None:
    """The Allan chapter's metrics of this run, or None when it has not written them.

    Parameters
    ----------
    report_dir : str or os.PathLike
        The run's report folder; the file read is ``metrics/02_allan_variance.json``.

    Returns
    -------
    RunMetrics or None
        The file, checked against the metrics contract (:func:`imuchar_helpers.metrics.read_metrics`).

    Raises
    ------
    ImucharError
        If the file exists but is not valid JSON, has another format version or breaks the schema.
    """
    path = Path(report_dir) / "metrics" / ALLAN_METRICS
    return read_metrics(path, partial=True) if path.is_file() else None


#: Step jitter (std/mean of the time steps) below which a record counts as uniformly sampled.
UNIFORM_JITTER = 0.01


def _step_mean_std(time_s) -> tuple[float, float]:
    """Mean and std (ddof 0) of the time steps, in blocks of steps (no full-length difference array).

    The same blocks and sums as ``block_mean_std(np.diff(time_s), ddof=0)``, so the same numbers.
    """
    times = np.asarray(time_s)
    n = times.size - 1
    if n < 1:
        return float("nan"), float("nan")
    total = 0.0
    for s in block_starts(n):
        total += float(np.sum(np.diff(times[s:s + BLOCK + 1]), dtype=np.float64))
    mean = total / n
    squares = 0.0
    for s in block_starts(n):
        d = np.diff(times[s:s + BLOCK + 1]) - mean
        squares += float(np.dot(d, d)) if d.size < 64 else float(np.einsum("i,i->", d, d))
    return mean, float(np.sqrt(squares / max(n, 1)))


def measured_adev(time_s, rate_deg_s, fs: float, *, sampling: str | None = None,
                  rate_stated: bool = False) -> tuple[AllanResult, str]:
    """Allan deviation of a measured (n, 3) gyro record at ``fs`` Hz, and how the record was gridded.

    With ``sampling`` ("index" or "resample", the Allan chapter's choice,
    metrics ``allan.sampling``) the record is treated that way. Without it, a
    record whose steps vary by less than :data:`UNIFORM_JITTER` of their mean
    is used as it is (``uniform_rate(method="index")``), and a jittered one is
    put on a uniform grid with ``uniform_rate``'s default (``"resample"``),
    which conserves the integrated angle but averages neighbouring samples, so
    the first few τ points of its Allan curve come out low.

    With ``rate_stated`` (``fs`` is the layout's stated rate), the times are
    rescaled to ``fs`` where the record is resampled, as in the Allan chapter;
    the time column then only places the samples relative to each other.

    Returns
    -------
    (AllanResult, str)
        The result (deg/s) and one sentence on the gridding.
    """
    step_mean, step_std = _step_mean_std(time_s)
    stated = fs if rate_stated else None
    jitter = float(step_std / step_mean) if len(time_s) > 1 else 0.0
    if sampling is not None:
        if sampling not in ("index", "resample"):
            raise ImucharError(f"metrics/{ALLAN_METRICS}: allan.sampling={sampling!r} is not 'index' or 'resample'; "
                               "rebuild chapter 02")
        uniform, fs_uniform = uniform_rate(on_stated_rate(time_s, stated, sampling), rate_deg_s, method=sampling, fs=fs)
        how = ("the samples are treated as equally spaced at the mean rate" if sampling == "index"
               else "the record is put on a uniform grid (angle-conserving resampling), which pulls the first few τ "
                    "points down")
        note = f"its time steps vary by {100 * jitter:.3g} % of their mean and, as in the Allan chapter, {how}"
        return adev_of(uniform, fs_uniform), note
    if jitter < UNIFORM_JITTER:
        uniform, fs_uniform = uniform_rate(time_s, rate_deg_s, method="index", fs=fs)
        note = (f"its time steps are uniform (they vary by less than {100 * UNIFORM_JITTER:g} % of their mean), so the "
                f"samples are used as they are")
    else:
        uniform, fs_uniform = uniform_rate(on_stated_rate(time_s, stated, "resample"), rate_deg_s, fs=fs)
        note = (f"its time steps vary by {100 * jitter:.3g} % of their mean, so it was put on a uniform grid first "
                f"(angle-conserving resampling), which averages neighbouring samples and pulls the first few τ points "
                f"of its Allan curve down: compare the curves from τ ≈ 1 s up")
    return adev_of(uniform, fs_uniform), note


def measure_gyro_terms(adev: AllanResult, axes: Sequence[str] = AXES) -> dict:
    """Slope-method terms of each axis, in the Allan chapter's metrics convention.

    Used when the Allan chapter's metrics are not available.

    Parameters
    ----------
    adev : AllanResult
        Allan deviation of the gyro, one channel per axis of ``axes``, deg/s.
    axes : sequence of str
        The channels' axes (the device's gyro axes).

    Returns
    -------
    dict
        ``{axis: {"arw_deg_rt_hr": {...}, "bias_instability_deg_hr": {...}, "rrw_deg_hr_rt_hr": {...}}}``.
    """
    out = {}
    for index, axis in enumerate(axes):
        report = report_json(slope_method(adev, rate_unit="deg/s", channel=index))
        out[axis] = {key: report[key] for key in TERMS}
    return out


@dataclass(frozen=True, eq=False)
class DeviceModel:
    """One device's model inputs and its measured Allan deviation.

    Attributes
    ----------
    device : str
        Device id.
    params : mapping of str to GyroParams
        ``"datasheet"`` (only when the run names a datasheet) and ``"measured"``.
    measured_from : str
        Where the measured terms came from (the Allan chapter's file, or this chapter).
    measured_terms : dict
        ``{axis: {term: {"value", "lower", "upper", "method", "reason"}}}``.
    bias_deg_s : (3,) numpy.ndarray
        The run's mean gyro reading per axis, deg/s (becomes the measured constant bias).
    adev : AllanResult
        Measured Allan deviation (3 channels, deg/s).
    datasheet : Datasheet or None
        The datasheet read, if any.
    grid_note : str
        How the measured record was put on a uniform grid for the Allan analysis.
    axes : tuple of str
        The gyro axes the run carries (one to three). The model is three-axis;
        an axis the run lacks repeats the first present axis's measured terms
        and is left out of every table, curve and metric.
    published : dict
        ``{axis: {metrics key: Term}}`` for every key of :data:`MODEL_TERMS` the Allan chapter wrote
        (empty when the terms were measured here).
    fit_tau_s : dict
        ``{axis: (lo, hi)}``: the τ range the Allan chapter fitted its model over (empty when measured here).
    left_out : tuple of str
        One sentence per term of the published model (or of the export) the measured simulation leaves out, and why.
    resolution_note : str
        Where the measured set's LSB comes from (the rule every export follows).
    """

    device: str
    params: Mapping
    measured_from: str
    measured_terms: dict
    bias_deg_s: np.ndarray
    adev: AllanResult
    datasheet: Datasheet | None = None
    grid_note: str = ""
    axes: tuple = AXES
    published: Mapping = None
    fit_tau_s: Mapping = None
    left_out: tuple = ()
    resolution_note: str = ""

    @property
    def sources(self) -> tuple:
        """The parameter sets present (``"datasheet"``, ``"measured"``), in that order."""
        return tuple(s for s in SOURCES if s in self.params)


def device_models(ctx, settings: ChapterSettings, metrics: RunMetrics | Mapping | None) -> list[DeviceModel]:
    """Both parameter sets of every chosen device, and the measured Allan deviation.

    The measured set takes every published term (Q, N, B, K, R and the
    Gauss-Markov processes) from the Allan chapter's ``metrics`` (or, when those
    are None or lack the device, N, B and K from the slope method applied here),
    the constant bias from the run's mean (of the cleaned series where that
    chapter's ``allan.robust`` is true), range and dynamics from the datasheet
    set when there is one, and the LSB by the exports' rule (the datasheet's,
    else the one measured in the data). A term the Allan analysis did not
    resolve is off in the measured set (see :func:`gyro_params_from_metrics`) and
    named in ``left_out``.
    The measured Allan curve treats the timestamps as the Allan chapter did
    (``metrics["allan"]["sampling"]``), or by :func:`measured_adev`'s rule.

    Parameters
    ----------
    ctx : imuchar_helpers.chapters.context.ChapterContext
        The chapter's run.
    settings : ChapterSettings
        Resolved parameters (devices).
    metrics : RunMetrics, mapping or None
        From :func:`measured_metrics` (a dict in the metrics format is checked and typed).
    """
    data = ctx.data
    models = []
    if metrics is not None and not isinstance(metrics, RunMetrics):
        metrics = RunMetrics.excerpt(metrics, where=f"metrics/{ALLAN_METRICS}")
    sampling = metrics.allan.sampling if metrics is not None and metrics.allan else None
    if metrics is not None and metrics.allan and metrics.allan.robust:
        data = clean_run(data, robust=True).data  # the series the Allan chapter fitted its model to
    for device in settings.devices:
        own = data.data_for(device)  # the device's own clock (a bag's devices on their own topics each have one)
        axes = own.axes(device, "gyro")
        # a view of the memory-mapped cache (the channels' frame wraps it without a copy), never a second copy
        rate = own.channels[device]["gyro"][list(axes)].to_numpy(float)
        adev, grid_note = measured_adev(own.time_s, rate, own.sample_rate_hz, sampling=sampling,
                                        rate_stated=stated_rate(own) is not None)
        terms, published, noise_models, lsbs, origin = _device_terms(metrics, device, axes, adev, own.sample_rate_hz)
        bias = rate.mean(axis=0)  # per column of the mapped cache: no full-length temporary
        del rate
        params = {}
        sheet = None
        path = ctx.run.datasheets.get(device)
        if path is not None:
            sheet = load_datasheet(path)
            params["datasheet"] = GyroParams.from_datasheet(sheet)
        # the model is three-axis: an axis the run lacks repeats the first present axis (and is reported nowhere)
        same = {axis: axis if axis in axes else axes[0] for axis in AXES}

        def axis_entry(axis):
            own = same[axis]
            out = {"bias_deg_s": float(bias[axes.index(own)]), **terms[own],
                   **{key: term.to_json() for key, term in published.get(own, {}).items()}}
            return out | ({"noise_model": noise_models[own].to_json()} if own in noise_models else {})

        entry = {"devices": {device: {"gyro": {axis: axis_entry(axis) for axis in AXES}}}}
        base = params.get("datasheet")
        resolution_note = ("the datasheet's range and LSB" if base is not None
                           else "no datasheet: no range, no quantizer")
        if lsbs is not None:  # the LSB every export writes (the same rule, the same number)
            lsb, where = export_resolution("gyro", sheet, lsbs)
            base = replace(base or GyroParams(), resolution_deg_s=0.0 if lsb is None else lsb)
            resolution_note = f"LSB {0.0 if lsb is None else lsb:.4g} deg/s: {where}, as in the exports"
        measured = gyro_params_from_metrics(entry, device, base=base)
        notes = (f"noise terms from {origin}", "constant bias: the run's mean per axis",
                 f"resolution: {resolution_note}")
        if len(axes) < 3:
            notes += (f"the run carries gyro {', '.join(axes)} only: the three-axis model repeats {axes[0]} on "
                      f"{', '.join(a for a in AXES if a not in axes)}, which no table, curve or metric reports",)
        params["measured"] = replace(measured, notes=measured.notes + notes)
        fit_tau = {axis: tuple(model.tau_range_s) for axis, model in noise_models.items()
                   if model.tau_range_s and None not in model.tau_range_s}
        models.append(DeviceModel(device, params, origin, terms, bias, adev, sheet, grid_note, tuple(axes), published,
                                  fit_tau,
                                  _left_out(axes, published, noise_models), resolution_note))
    return models


def _device_terms(metrics: RunMetrics | None, device: str, axes, adev: AllanResult, fs: float) -> tuple:
    """(terms, published, noise_models, lsbs, origin) of one device's measured set, for :func:`device_models`.

    From the Allan chapter's ``metrics`` where they hold the device's gyro (every axis must carry the three terms
    of :data:`TERMS`), else N, B and K by the slope method on ``adev`` measured here (no published model, no LSB).
    """
    chapter_terms = (metrics.axes_of(device, "gyro") or None) if metrics is not None else None
    if chapter_terms is None:
        origin = (
            "this chapter (the Allan chapter's values are not available): slope method on the run's "
            f"overlapping Allan deviation at {fs:.4g} Hz, octave τ, {100 * CONFIDENCE:.0f} % bounds"
        )
        return measure_gyro_terms(adev, axes), {}, {}, None, origin
    for axis in axes:
        missing = [key for key in TERMS if axis not in chapter_terms or chapter_terms[axis].term(key) is None]
        if missing:
            raise ImucharError(
                f"metrics/{ALLAN_METRICS}: devices.{device}.gyro.{axis} has no {', '.join(missing)} "
                f"(each a {{value, lower, upper, method, reason}} object); rebuild chapter 02 of this run"
            )
    terms = {axis: {key: chapter_terms[axis].term(key).to_json() for key in TERMS} for axis in axes}
    published = {axis: {key: chapter_terms[axis].term(key) for key in MODEL_TERMS
                        if chapter_terms[axis].term(key) is not None} for axis in axes}
    noise_models = {axis: chapter_terms[axis].noise_model for axis in axes
                    if chapter_terms[axis].noise_model is not None}
    lsbs = [chapter_terms[axis].resolution.lsb if chapter_terms[axis].resolution else None for axis in axes]
    return terms, published, noise_models, lsbs, f"the Allan chapter's metrics (metrics/{ALLAN_METRICS})"


def _left_out(axes, published: Mapping, noise_models: Mapping) -> tuple:
    """Sentences naming each term of the selected model, or of the export, that the measured simulation does not
    carry.
    """
    out = []
    for axis in axes:
        selected = set(noise_models[axis].terms) if axis in noise_models else set()
        for key, (symbol, name, unit, _) in MODEL_TERMS.items():
            term = published.get(axis, {}).get(key)
            if term is None or term.value is not None:
                continue
            if symbol in selected:
                out.append(f"{axis} {name} ({symbol}): in the selected model but not published "
                           f"({term.reason or 'no reason given'}); "
                           f"left out of the simulation, as of metrics.json and the exports")
            elif symbol == "K" and term.upper is not None:
                out.append(f"{axis} {name} (K): not in the selected model; the exports write its upper bound "
                           f"{term.upper:.4g} {unit} as a conservative RandomWalk (shown in the gyroparams table), "
                           f"the simulation leaves it out because the published model has none")
        for line in (noise_models[axis].periodic_lines if axis in noise_models else ()):
            out.append(f"{axis} periodic line at {line.freq_hz:.4g} Hz (amplitude {line.amplitude:.3g} "
                       f"{line.unit or ''}): in chapter 2's model, left out of the simulation and of the exports "
                       "(a line is the bench's disturbance, not the gyro's noise)")
    return tuple(out)


def _noise_terms(published: Mapping, axis: str) -> TermSet:
    """The published terms of one axis as a :class:`~imuchar_helpers.terms.TermSet` in deg/s units (raw
    coefficients), for the export's function.
    """
    raw = {}
    for key, (symbol, _, unit, factor) in MODEL_TERMS.items():
        term = published.get(key) or Term(None)

        def plain(value):
            return None if value is None else float(value) / factor

        raw[symbol] = Term(plain(term.value), plain(term.lower), plain(term.upper), "deg/s",
                                term.method or "published", term.reason)
    return TermSet(raw, "published", "deg/s")


def measured_gyroparams(model: DeviceModel) -> dict | None:
    """The measured set's MATLAB ``gyroparams``, written by the very function of the Allan chapter's export.

    :func:`~imuchar_helpers.chapters.exports.matlab_gyroparams` on the published terms (an unresolved K as its
    upper bound, an unresolved B as 0), the run's mean as ``ConstantBias``, the LSB and range of the measured
    set (the exports' rule), so the chapter's table and ``<device>_gyroparams.m`` carry the same numbers.
    None where the terms were measured here (no published model to export).
    """
    if not model.published:
        return None
    p = model.params["measured"]
    terms = [_noise_terms(model.published[axis if axis in model.axes else model.axes[0]], axis) for axis in AXES]
    return matlab_gyroparams(terms, constant_bias_deg_s=np.asarray(p.constant_bias_deg_s),
                             resolution_deg_s=p.resolution_deg_s,
                             range_deg_s=p.range_deg_s)

