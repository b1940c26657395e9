"""Chapter 5's computation: the gyro model of every device against its datasheet and its measurements.

The notebook ``05_gyro_model`` stays thin by calling :func:`analyse_model`, which
returns a frozen :class:`ModelAnalysis`; its tables and sentences are views in
:mod:`imuchar_helpers.chapters.model_views`, and the thesis's Simulink run (thesis
runs only) is in :mod:`imuchar_helpers.chapters.thesis_model`. The functions here
build the two parameter sets of each device (datasheet, measured), simulate
them, run the same Allan helpers on the simulations as on the data, and judge
every noise term recovered against the term put in.

Conventions used throughout
---------------------------
* Allan deviations: overlapping, octave τ grid, Greenhall EDF with the noise
  type picked per τ (``noise_model="auto"``), bounds at :data:`CONFIDENCE`
  (95 %, two-sided). A measured record with jittered time steps is first put
  on a uniform grid with :func:`imuchar_helpers.analysis.allan.uniform_rate` (its
  default, ``"resample"``); a uniformly sampled one is used as it is (see
  :func:`measured_adev`).
* The measured set is the model the Allan chapter published (its metrics):
  every IEEE 952 term of :data:`MODEL_TERMS` and the Gauss-Markov processes of
  ``noise_model.gauss_markov``, the LSB its exports write
  (:func:`~imuchar_helpers.chapters.exports.export_resolution`) and, where that
  chapter was robust, the series it cleaned. Its ``gyroparams`` are written by
  the export's own function (:func:`measured_gyroparams`); a term left out is
  named with its reason (``DeviceModel.left_out``), and the simulated curve is
  checked against the published model's (:func:`published_agreement`).
* The round trip judges the three terms MATLAB's ``gyroparams`` carries: ARW
  (deg/√h), bias instability (deg/h) and rate random walk (deg/h/√h), in the
  metrics convention of the Allan chapter:
  ``{axis: {term: {"value", "lower", "upper", "method", "reason"}}}``.
* Round trip: a term passes when the value expected in the simulated record
  lies inside the recovered term's bounds. The expected ARW includes the white
  noise the output quantizer adds (see :func:`quantizer_arw_deg_rt_hr`); an
  absent term (0) passes when it is not detected. A term that is present but
  not resolved passes when the estimator's upper bound covers it, and is
  labelled as not resolved.

References
----------
IEEE Std 952-1997 Annex C; NIST SP 1065 sec. 5.3; B. Widrow and I. Kollár,
*Quantization Noise*, Cambridge University Press, 2008, ch. 4 and 5 (the
quantization error of a signal whose noise spans more than about one LSB is
white and uniform, variance LSB²/12).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from imuchar_helpers.chapters.allan import on_stated_rate, stated_rate
from imuchar_helpers.chapters.cleaning import clean_run
from imuchar_helpers.chapters.exports import export_resolution, matlab_gyroparams
from imuchar_helpers.chapters.measured_params import gyro_params_from_metrics
from imuchar_helpers.units import AXES
from imuchar_helpers.analysis.allan import AllanResult, uniform_rate
from imuchar_helpers.analysis.windowed import BLOCK, block_starts
from imuchar_helpers.io.datasheets import Datasheet, load_datasheet
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.metrics import RunMetrics, TermMetric, read_metrics
from imuchar_helpers.analysis.gyro_model import GyroParams
from imuchar_helpers.analysis.noise_terms import NoiseTerm, NoiseTerms, slope_method
from imuchar_helpers.chapters.model_simulation import (  # noqa: F401  (re-exported: the chapter's one namespace)
    ADEV_NOISE_MODEL,
    ADEV_TAUS,
    CONFIDENCE,
    ESTIMATORS,
    TERMS,
    Simulation,
    _adev,
    derived_seed,
    expected_terms,
    judge,
    published_agreement,
    quantizer_arw_deg_rt_hr,
    round_trip_metrics,
    round_trip_table,
    simulate_and_recover,
    simulate_sources,
)
from imuchar_helpers.chapters.model_simulation import __all__ as _simulation_names

__all__ = [  # and every name of model_simulation, re-exported
    "SOURCES",
    "ChapterSettings",
    "chapter_settings",
    "measured_metrics",
    "measure_gyro_terms",
    "measured_adev",
    "DeviceModel",
    "device_models",
    "ModelAnalysis",
    "analyse_model",
    "gyroparams_equivalent",
    "measured_gyroparams",
    "MODEL_TERMS",
    *_simulation_names,
]

SOURCES = ("datasheet", "measured")
ALLAN_METRICS = "02_allan_variance.json"
#: Every IEEE 952 term of the published model the measured set carries: metrics key -> (symbol, name, unit,
#: factor from the raw coefficient in deg/s units). The round trip judges the three of :data:`TERMS`.
MODEL_TERMS = {
    "quantization_deg": ("Q", "angle quantization", "deg", 1.0),
    "arw_deg_rt_hr": ("N", "ARW", "deg/√h", 60.0),
    "bias_instability_deg_hr": ("B", "bias instability", "deg/h", 3600.0),
    "rrw_deg_hr_rt_hr": ("K", "RRW", "deg/h/√h", 216000.0),
    "rate_ramp_deg_hr2": ("R", "rate ramp", "deg/h²", 3600.0**2),
}


# --------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class ChapterSettings:
    """The chapter's parameters, resolved against the run.

    Attributes
    ----------
    devices : tuple of str
        Devices to simulate.
    duration_s : float
        Length of each simulated record, s.
    fs_hz : float
        Sampling rate of the simulations, Hz.
    seed : int
        Master seed; each simulation's own seed is :func:`derived_seed`.
    estimator : str
        Noise-term estimator of the round trip ("fit" or "slope").
    run_duration_s, run_fs_hz : float
        The run's length (samples / rate, s) and rate (Hz), for comparison.
    """

    devices: tuple
    duration_s: float
    fs_hz: float
    seed: int
    estimator: str
    run_duration_s: float
    run_fs_hz: float

    def sentence(self) -> str:
        """One Markdown sentence naming what will be simulated."""
        same = (
            "the run's own length and rate, so simulated and measured curves have the same τ range and the same confidence"
            if math.isclose(self.duration_s, self.run_duration_s, rel_tol=1e-9) and math.isclose(self.fs_hz, self.run_fs_hz, rel_tol=1e-9)
            else f"not the run's own {self.run_duration_s / 3600:.3g} h at {self.run_fs_hz:.4g} Hz, so the simulated curves "
            f"span a different τ range and carry different bounds than the measured ones"
        )
        return (
            f"Simulating {', '.join(f'**{d}**' for d in self.devices)}: {self.duration_s / 3600:.3g} h records "
            f"({int(round(self.duration_s * self.fs_hz)):,} samples per axis) at {self.fs_hz:.4g} Hz, {same}. "
            f"Master seed {self.seed}; noise terms recovered with the **{self.estimator}** estimator; every bound "
            f"is two-sided at {100 * CONFIDENCE:.0f} %."
        )


def chapter_settings(data, devices: str, duration_s: float, fs_hz: float, seed: int, estimator: str) -> ChapterSettings:
    """Resolve the notebook's parameters against the run.

    Parameters
    ----------
    data : imuchar_helpers.io.reading.RunData
        The run.
    devices : str
        ``"all"`` or comma-separated device names of the run.
    duration_s : float
        Simulated length, s; 0 means the run's length (samples / rate).
    fs_hz : float
        Simulation rate, Hz; 0 means the run's rate.
    seed : int
        Non-negative master seed.
    estimator : {"fit", "slope"}
        Round-trip estimator.
    """
    available = tuple(d for d in data.devices if "gyro" in data.sensors(d))
    if not available:
        raise ImucharError(
            f"{data.source}: the run has no gyro (its devices carry accelerometers only), and chapter 05 simulates gyros; "
            "leave it out with the run's manifest key chapters = [\"01_static_bias\", \"02_allan_variance\"]"
        )
    if devices.strip().lower() == "all":
        chosen = available
    else:
        chosen = tuple(d.strip() for d in devices.split(",") if d.strip())
        unknown = [d for d in chosen if d not in available]
        if unknown or not chosen:
            raise ImucharError(
                f"devices={devices!r}: {', '.join(unknown) or 'no device named'} not among the run's gyros "
                f"({', '.join(available)}); pass 'all' or some of those names"
            )
    if estimator not in ESTIMATORS:
        raise ImucharError(f"estimator={estimator!r} is not known; use one of {', '.join(ESTIMATORS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ImucharError(f"seed={seed!r} must be a non-negative integer, e.g. 2015")
    run_fs = float(data.sample_rate_hz)
    run_duration = len(data) / run_fs
    if not (math.isfinite(duration_s) and duration_s >= 0) or not (math.isfinite(fs_hz) and fs_hz >= 0):
        raise ImucharError(f"duration_s={duration_s!r} and fs_hz={fs_hz!r} must be ≥ 0 (0 = the run's own value)")
    fs = float(fs_hz) if fs_hz > 0 else run_fs
    duration = float(duration_s) if duration_s > 0 else run_duration
    if duration * fs < 1000:
        raise ImucharError(
            f"duration_s={duration:g} s at {fs:g} Hz gives {duration * fs:.0f} samples; simulate at least 1000 for an Allan curve"
        )
    return ChapterSettings(chosen, duration, fs, int(seed), estimator, run_duration, run_fs)


# --------------------------------------------------------------------------- measured values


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
            raise ImucharError(f"metrics/{ALLAN_METRICS}: allan.sampling={sampling!r} is not 'index' or 'resample'; rebuild chapter 02")
        uniform, fs_uniform = uniform_rate(on_stated_rate(time_s, stated, sampling), rate_deg_s, method=sampling, fs=fs)
        how = ("the samples are treated as equally spaced at the mean rate" if sampling == "index"
               else "the record is put on a uniform grid (angle-conserving resampling), which pulls the first few τ points down")
        return _adev(uniform, fs_uniform), f"its time steps vary by {100 * jitter:.3g} % of their mean and, as in the Allan chapter, {how}"
    if jitter < UNIFORM_JITTER:
        uniform, fs_uniform = uniform_rate(time_s, rate_deg_s, method="index", fs=fs)
        note = f"its time steps are uniform (they vary by less than {100 * UNIFORM_JITTER:g} % of their mean), so the samples are used as they are"
    else:
        uniform, fs_uniform = uniform_rate(on_stated_rate(time_s, stated, "resample"), rate_deg_s, fs=fs)
        note = (f"its time steps vary by {100 * jitter:.3g} % of their mean, so it was put on a uniform grid first "
                f"(angle-conserving resampling), which averages neighbouring samples and pulls the first few τ points "
                f"of its Allan curve down: compare the curves from τ ≈ 1 s up")
    return _adev(uniform, fs_uniform), note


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
        report = slope_method(adev, channel=index, units="gyro_deg_s").to_dict()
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
        ``{axis: {metrics key: TermMetric}}`` for every key of :data:`MODEL_TERMS` the Allan chapter wrote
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
        axes = data.axes(device, "gyro")
        # a view of the memory-mapped cache (the channels' frame wraps it without a copy), never a second copy
        rate = data.channels[device]["gyro"][list(axes)].to_numpy(float)
        adev, grid_note = measured_adev(data.time_s, rate, data.sample_rate_hz, sampling=sampling,
                                        rate_stated=stated_rate(data) is not None)
        chapter_terms = (metrics.axes_of(device, "gyro") or None) if metrics is not None else None
        if chapter_terms is not None:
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
            origin = f"the Allan chapter's metrics (metrics/{ALLAN_METRICS})"
        else:
            terms = measure_gyro_terms(adev, axes)
            origin = (
                "this chapter (the Allan chapter's values are not available): slope method on the run's "
                f"overlapping Allan deviation at {data.sample_rate_hz:.4g} Hz, octave τ, {100 * CONFIDENCE:.0f} % bounds"
            )
            published, noise_models, lsbs = {}, {}, None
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
        resolution_note = "the datasheet's range and LSB" if base is not None else "no datasheet: no range, no quantizer"
        if lsbs is not None:  # the LSB every export writes (the same rule, the same number)
            lsb, where = export_resolution("gyro", sheet, lsbs)
            base = replace(base or GyroParams(), resolution_deg_s=0.0 if lsb is None else lsb)
            resolution_note = f"LSB {0.0 if lsb is None else lsb:.4g} deg/s: {where}, as in the exports"
        measured = gyro_params_from_metrics(entry, device, base=base)
        notes = (f"noise terms from {origin}", "constant bias: the run's mean per axis", f"resolution: {resolution_note}")
        if len(axes) < 3:
            notes += (f"the run carries gyro {', '.join(axes)} only: the three-axis model repeats {axes[0]} on "
                      f"{', '.join(a for a in AXES if a not in axes)}, which no table, curve or metric reports",)
        params["measured"] = replace(measured, notes=measured.notes + notes)
        fit_tau = {axis: tuple(model.tau_range_s) for axis, model in noise_models.items()
                   if model.tau_range_s and None not in model.tau_range_s}
        models.append(DeviceModel(device, params, origin, terms, bias, adev, sheet, grid_note, tuple(axes), published, fit_tau,
                                  _left_out(axes, published, noise_models), resolution_note))
    return models


def _left_out(axes, published: Mapping, noise_models: Mapping) -> tuple:
    """Sentences naming each term of the selected model, or of the export, that the measured simulation does not carry."""
    out = []
    for axis in axes:
        selected = set(noise_models[axis].terms) if axis in noise_models else set()
        for key, (symbol, name, unit, _) in MODEL_TERMS.items():
            term = published.get(axis, {}).get(key)
            if term is None or term.value is not None:
                continue
            if symbol in selected:
                out.append(f"{axis} {name} ({symbol}): in the selected model but not published ({term.reason or 'no reason given'}); "
                           f"left out of the simulation, as of metrics.json and the exports")
            elif symbol == "K" and term.upper is not None:
                out.append(f"{axis} {name} (K): not in the selected model; the exports write its upper bound "
                           f"{term.upper:.4g} {unit} as a conservative RandomWalk (shown in the gyroparams table), "
                           f"the simulation leaves it out because the published model has none")
    return tuple(out)


def _noise_terms(published: Mapping, axis: str) -> NoiseTerms:
    """The published terms of one axis as :class:`NoiseTerms` in deg/s units (raw coefficients), for the export's function."""
    raw = {}
    for key, (symbol, _, unit, factor) in MODEL_TERMS.items():
        term = published.get(key) or TermMetric(None)

        def plain(value):
            return None if value is None else float(value) / factor

        raw[symbol] = NoiseTerm(plain(term.value), plain(term.lower), plain(term.upper), "deg/s",
                                term.method or "published", term.reason)
    return NoiseTerms(units="gyro_deg_s", rate_unit="deg/s", channel=None, method="published", **raw)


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
    return matlab_gyroparams(terms, constant_bias_deg_s=np.asarray(p.constant_bias_deg_s), resolution_deg_s=p.resolution_deg_s,
                             range_deg_s=p.range_deg_s)


# --------------------------------------------------------------------------- tables of the inputs


def gyroparams_equivalent(params: GyroParams) -> dict:
    """The same model in MATLAB ``gyroparams`` properties and units (3-element lists per axis).

    ``NoiseDensity`` (rad/s)/√Hz = N, ``BiasInstability`` rad/s = B,
    ``RandomWalk`` (rad/s)·√Hz = K, ``ConstantBias`` rad/s,
    ``MeasurementRange`` rad/s (Inf: none), ``Resolution`` (rad/s)/LSB,
    ``AxesMisalignment`` % (3×3, 100 on the diagonal for unit gain). The
    Aerospace Blockset block's second-order dynamics and g-sensitive bias have
    no ``gyroparams`` property; ``AccelerationBias`` is the g-sensitivity's
    diagonal in (rad/s)/(m/s²).
    """
    to_rad = math.pi / 180.0
    return {
        "NoiseDensity": [float(v) * to_rad for v in params.noise_density_deg_rt_s],
        "BiasInstability": [float(v) * to_rad for v in params.bias_instability_deg_s],
        "RandomWalk": [float(v) * to_rad for v in params.rrw_deg_s_rt_s],
        "ConstantBias": [float(v) * to_rad for v in params.constant_bias_deg_s],
        "MeasurementRange": math.inf if params.range_deg_s is None else params.range_deg_s * to_rad,
        "Resolution": params.resolution_deg_s * to_rad,
        "AxesMisalignment": (100.0 * np.asarray(params.scale_cross)).tolist(),
        "AccelerationBias": [float(np.asarray(params.g_sensitivity_deg_s_per_m_s2)[i, i]) * to_rad for i in range(3)],
    }


@dataclass(frozen=True, eq=False)
class ModelAnalysis:
    """Chapter 5's models, simulations and round trips; its tables and sentences are views of it.

    Attributes
    ----------
    settings : ChapterSettings
        The resolved parameters.
    allan_metrics : dict or None
        The Allan chapter's metrics the measured sets came from (None: measured here).
    models : tuple of DeviceModel
        One per simulated device.
    simulations : mapping
        Device -> source -> :class:`Simulation`.
    round_trips : mapping
        Estimator -> :func:`round_trip_table` over every simulation.
    """

    settings: ChapterSettings
    allan_metrics: Mapping | None
    models: tuple
    simulations: Mapping
    round_trips: Mapping

    def metrics(self) -> dict:
        """The ``model`` metrics (:func:`round_trip_metrics` with the chosen estimator), and per device
        ``published_agreement``: the measured simulation against the published model's Allan deviation, per axis."""
        out = round_trip_metrics(self.models, self.simulations, self.settings.estimator)
        for row in published_agreement(self.models, self.simulations):
            entry = {k: v for k, v in row.items() if k not in ("device", "axis")}
            out[row["device"]].setdefault("published_agreement", {})[row["axis"]] = entry
        return {"model": out}


def analyse_model(ctx, settings: ChapterSettings, allan_metrics: Mapping | None) -> ModelAnalysis:
    """Build both parameter sets of every chosen device, simulate them, and recover every term with both estimators."""
    models = tuple(device_models(ctx, settings, allan_metrics))
    simulations = {model.device: simulate_sources(model, settings) for model in models}
    every = [sim for sims in simulations.values() for sim in sims.values()]
    round_trips = {name: round_trip_table(every, estimator=name) for name in ESTIMATORS}
    return ModelAnalysis(settings, allan_metrics, models, simulations, round_trips)

