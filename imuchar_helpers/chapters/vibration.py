"""The vibration chapters' computation: from a run's data to its segmentation, tests, statistics and fits.

Chapters 03 (sine sweep) and 04 (random vibration) do the same analysis on
different records, so both notebooks (one set of cells, see
``tests/chapters/test_vibration_chapters.py``) call :func:`analyse_vibration`,
which returns a frozen :class:`VibrationAnalysis`; the tables and sentences are
views of it in :mod:`imuchar_helpers.chapters.vibration_views`, and what only a
plug-in's run shows is the plug-in's (:mod:`imuchar_helpers.plugins`). The steps:

1. :func:`segment_record` finds the runs and the quiet stretches from the
   accelerometer on the vibrated axis (:mod:`imuchar_helpers.analysis.segmentation`);
2. :func:`split_tests` cuts the record into one :class:`VibrationTest` per run
   plus the quiescent stitch;
3. :func:`statistics_by_test` gives mean, std, effective sample size, the
   integrated angle and (accelerometers) g_rms per test, device, sensor and
   axis, with units and uncertainties;
4. running std, integrated angle, Welch PSDs and the vibration sensitivity
   build on those;
5. :func:`chapter_metrics` assembles the metrics JSON.

A device may carry a gyro, an accelerometer or both, each with one to three
axes: every step works on the channels present. Units: gyros in deg/s,
accelerometer mean and std in m/s² (as :class:`~imuchar_helpers.io.reading.RunData`
holds them), accelerometer spectra and g_rms in g (1 g = 9.80665 m/s²), times in
s on the file's own clock.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from imuchar_helpers.chapters.context import axes_in
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import AXES, STANDARD_GRAVITY_M_S2
from imuchar_helpers.analysis.segmentation import EXCITATION, QUIESCENT, Segment, SegmentationResult, find_segments, stitch
from imuchar_helpers.analysis.spectra import PsdResult, grms, nyquist_hz, welch_psd
from imuchar_helpers.analysis.vibration import (
    SensitivityResult,
    cumulative_angle,
    cumulative_angle_constant_dt,
    running_std,
    segment_statistics,
    vibration_sensitivity,
)

QUIESCENT_LABEL = "quiescent"


# --------------------------------------------------------------------------- segmentation


@dataclass(frozen=True, eq=False)
class RecordSegmentation:
    """The runs and quiet stretches of one vibration record, and how they were found.

    Attributes
    ----------
    device : str
        The device whose accelerometer defined the segments.
    axis : str
        The vibrated axis (``"x"``, ``"y"`` or ``"z"``).
    result : SegmentationResult
        The segmentation used everywhere after (accelerometer in g).
    by_device : dict of str to SegmentationResult or str
        The same search on every device with an accelerometer, as a
        cross-check; a string where it failed (the reason).
    levels_grms : dict of str to float
        Commanded excitation of each run, g_rms, by run label (empty when the
        manifest gives no ``levels_grms``).
    accel_g : numpy.ndarray
        The accelerometer trace that was segmented, g.
    """

    device: str
    axis: str
    result: SegmentationResult
    by_device: dict
    levels_grms: dict
    accel_g: np.ndarray

    @property
    def excitation(self) -> tuple[Segment, ...]:
        return self.result.excitation

    @property
    def quiescent(self) -> tuple[Segment, ...]:
        return self.result.quiescent


def accelerometer_devices(data, axis: str | None = None) -> tuple[str, ...]:
    """The devices of ``data`` (a RunData) with an accelerometer (on ``axis``, when given), in layout order."""
    return tuple(d for d in data.devices if "accel" in data.sensors(d) and (axis is None or axis in data.axes(d, "accel")))


def _levels_by_label(run, excitation: Sequence[Segment]) -> dict[str, float]:
    """g_rms of each run: by name where the label is a manifest level, else by position."""
    if not run.levels_grms:
        return {}
    named = dict(zip(run.levels or (), run.levels_grms))
    out = {}
    for i, segment in enumerate(excitation):
        if segment.label in named:
            out[segment.label] = float(named[segment.label])
        elif len(excitation) == len(run.levels_grms):
            out[segment.label] = float(run.levels_grms[i])
    return out


def segment_record(
    data,
    run,
    *,
    device: str = "",
    window_s: float = 2.0,
    min_duration_s: float = 30.0,
    guard_s: float = 10.0,
) -> RecordSegmentation:
    """Find the excitation runs and the quiet stretches of a vibration record.

    The accelerometer on ``run.vibration_axis`` (in g) of ``device`` (default:
    the first device with an accelerometer) is searched by
    :func:`imuchar_helpers.analysis.segmentation.find_segments`; the runs are named from
    ``run.levels`` and ``run.segments`` overrides replace what was found. Every
    other device with an accelerometer is searched the same way as a
    cross-check (:func:`device_agreement_table`).

    Parameters
    ----------
    data : RunData
        The run (accelerometers in m/s²).
    run : Run
        Its manifest entry (``levels``, ``levels_grms``, ``vibration_axis``, ``segments``).
    device : str, optional
        The device whose accelerometer defines the segments; ``""`` picks the first with one.
    window_s, min_duration_s, guard_s : float
        Options of :func:`~imuchar_helpers.analysis.segmentation.find_segments`, s.

    Returns
    -------
    RecordSegmentation
    """
    where = "segment_record"
    axis = str(run.vibration_axis or "x")
    if axis not in AXES:
        raise ImucharError(f"{where}: vibration_axis={axis!r}; set it to 'x', 'y' or 'z' in the run manifest")
    candidates = accelerometer_devices(data, axis)
    if not candidates:
        have = "; ".join(f"{d} accel ({', '.join(data.axes(d, 'accel'))})" for d in accelerometer_devices(data)) or "none"
        raise ImucharError(
            f"{where}: no device of {data.source} has an accelerometer on the vibrated axis {axis} (accelerometers: {have}); "
            "the runs are found from the accelerometer on the vibrated axis, so map that axis in the layout or set "
            "the run's vibration_axis to one that is mapped"
        )
    device = device or candidates[0]
    if device not in candidates:
        raise ImucharError(
            f"{where}: segmentation_device={device!r} has no accelerometer in this run; choose one of {list(candidates)} "
            "or leave it empty"
        )
    levels = list(run.levels) if run.levels else None
    options = dict(window_s=window_s, min_duration_s=min_duration_s, guard_s=guard_s, levels=levels,
                   overrides=list(run.segments))
    by_device: dict = {}
    traces = {}
    for name in candidates:
        traces[name] = data.channels[(name, "accel", axis)].to_numpy(float) / STANDARD_GRAVITY_M_S2
        try:
            by_device[name] = find_segments(traces[name], data.time_s, **options)
        except ImucharError as exc:
            if name == device:
                raise
            by_device[name] = str(exc)
    result = by_device[device]
    return RecordSegmentation(
        device=device, axis=axis, result=result, by_device=by_device,
        levels_grms=_levels_by_label(run, result.excitation), accel_g=traces[device],
    )


# --------------------------------------------------------------------------- tests


@dataclass(frozen=True, eq=False)
class VibrationTest:
    """The samples of one test: a run, or the quiescent stitch.

    Attributes
    ----------
    label : str
        ``"1/8 g_rms"``..., or ``"quiescent"``.
    kind : str
        ``"excitation"`` or ``"quiescent"``.
    level_grms : float
        Commanded excitation, g_rms (0 for the quiescent stitch, NaN when unknown).
    time_s : numpy.ndarray
        Sample times, s; for the stitch a continuous axis (pieces joined one
        median step apart, see :func:`imuchar_helpers.analysis.segmentation.stitch`).
    source_time_s : numpy.ndarray
        The samples' times on the file clock, s.
    channels : pandas.DataFrame
        The samples, (device, sensor, axis) columns, gyros deg/s, accelerometers m/s².
    pieces : int
        Number of segments joined (1 for a run).
    """

    label: str
    kind: str
    level_grms: float
    time_s: np.ndarray
    source_time_s: np.ndarray
    channels: pd.DataFrame
    pieces: int = 1

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    def values(self, device: str, sensor: str) -> pd.DataFrame:
        """The axis columns (those present, x, y, z order) of one device's sensor (gyro deg/s, accel m/s²)."""
        return self.channels[device][sensor][list(axes_in(self.channels, device, sensor))]


def split_tests(data, segmentation: RecordSegmentation) -> dict[str, VibrationTest]:
    """One :class:`VibrationTest` per run, in time order, then the quiescent stitch (label ``"quiescent"``).

    Raises
    ------
    ImucharError
        When no quiet stretch was found (there is no reference to compare with).
    """
    t = np.asarray(data.time_s, float)
    tests: dict[str, VibrationTest] = {}
    for segment in segmentation.excitation:
        inside = (t >= segment.start_s) & (t <= segment.end_s)
        tests[segment.label] = VibrationTest(
            label=segment.label, kind=EXCITATION, level_grms=segmentation.levels_grms.get(segment.label, np.nan),
            time_s=t[inside], source_time_s=t[inside], channels=data.channels.loc[inside].reset_index(drop=True),
        )
    if not segmentation.quiescent:
        raise ImucharError(
            "split_tests: no quiet stretch of at least the minimum length was found between or around the runs, "
            "so there is no quiescent reference; record still time before and after the runs, or shorten guard_s"
        )
    stitched = stitch(data.channels, t, segmentation.quiescent)
    tests[QUIESCENT_LABEL] = VibrationTest(
        label=QUIESCENT_LABEL, kind=QUIESCENT, level_grms=0.0, time_s=stitched.time_s,
        source_time_s=stitched.source_time_s, channels=stitched.values, pieces=len(segmentation.quiescent),
    )
    return tests


def raw_by_test(tests: Mapping[str, VibrationTest], sensor: str = "gyro", *, remove_rest_mean: bool = False
                ) -> tuple[dict, dict]:
    """(runs, quiescent) for :func:`imuchar_helpers.plotting.vibration.plot_raw_by_test`.

    ``runs`` maps run label -> device -> (time_s, frame with x, y, z columns);
    ``quiescent`` maps device -> the same for the stitch. Gyros in deg/s,
    accelerometers converted to g. With ``remove_rest_mean`` each device's
    quiescent mean is subtracted (so an axis carrying gravity and one near 0 g
    share a scale). Devices are ordered noisiest first (largest quiescent std),
    so the quieter device is drawn on top and stays visible.
    """
    scale = 1.0 / STANDARD_GRAVITY_M_S2 if sensor == "accel" else 1.0
    rest = tests[QUIESCENT_LABEL]
    devices = list(dict.fromkeys(c[0] for c in rest.channels.columns if c[1] == sensor))
    devices.sort(key=lambda d: -float(rest.values(d, sensor).std().mean()))
    runs: dict = {}
    quiet: dict = {}
    for label, test in tests.items():
        frames = {}
        for device in devices:
            values = test.values(device, sensor) * scale
            if remove_rest_mean:
                values = values - rest.values(device, sensor).mean() * scale
            frames[device] = (test.time_s, values)
        if test.kind == QUIESCENT:
            quiet = frames
        else:
            runs[label] = frames
    return runs, quiet


# --------------------------------------------------------------------------- statistics


STAT_COLUMNS = ("test", "kind", "level_grms", "device", "sensor", "axis", "unit", "n", "duration_s", "mean", "std",
                "n_eff", "sem", "final_angle_deg", "final_angle_rest_bias_deg", "g_rms")


def accel_psd_g(values_m_s2, fs: float) -> PsdResult:
    """Welch PSD of accelerometer columns given in m/s², converted to g first: density in g²/Hz."""
    return welch_psd(np.asarray(values_m_s2, float) / STANDARD_GRAVITY_M_S2, fs, unit="g")


def statistics_by_test(tests: Mapping[str, VibrationTest], fs: float) -> pd.DataFrame:
    """Mean, std, uncertainty, integrated angle and g_rms of every axis in every test.

    Parameters
    ----------
    tests : mapping
        From :func:`split_tests`; must include ``"quiescent"``.
    fs : float
        Sampling rate for the spectra, Hz (the run's mean rate).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`STAT_COLUMNS`, one row per test, device, sensor and axis:
        ``mean``/``std`` (ddof 1) in ``unit`` (deg/s or m/s²); ``n_eff`` and
        ``sem = std/√n_eff`` from :func:`imuchar_helpers.analysis.vibration.effective_sample_size`;
        for gyros ``final_angle_deg``, the last value of the test's own-mean-removed
        rate integrated on the real time steps, and ``final_angle_rest_bias_deg``,
        the same with the *quiescent* mean removed (the angle a bias calibrated
        at rest would accumulate over the test); for accelerometers ``g_rms``,
        √(Σ PSD·Δf) of the Welch PSD in g from 0 to Nyquist (the fluctuation
        about the mean: each Welch segment is detrended).
    """
    if QUIESCENT_LABEL not in tests:
        raise ImucharError("statistics_by_test: tests lack the quiescent stitch; build them with split_tests")
    rest = tests[QUIESCENT_LABEL]
    rows = []
    for label, test in tests.items():
        columns = [c for c in test.channels.columns]
        frame = test.channels.copy()
        frame.columns = ["/".join(c) for c in columns]
        whole = Segment(float(test.time_s[0]), float(test.time_s[-1]), label, test.kind)
        table = segment_statistics(frame, test.time_s, [whole],
                                   angle_columns=[n for n, c in zip(frame.columns, columns) if c[1] == "gyro"])
        accel_rms = {}
        for device in dict.fromkeys(c[0] for c in columns):
            if axes_in(test.channels, device, "accel"):
                values = test.values(device, "accel")
                accel_rms[device] = dict(zip(values.columns, np.atleast_1d(grms(accel_psd_g(values, fs)))))
        for (device, sensor, axis), stat in zip(columns, table.itertuples(index=False)):
            row = {"test": label, "kind": test.kind, "level_grms": test.level_grms, "device": device,
                   "sensor": sensor, "axis": axis, "unit": "deg/s" if sensor == "gyro" else "m/s^2", "n": stat.n,
                   "duration_s": test.duration_s, "mean": stat.mean, "std": stat.std, "n_eff": stat.n_eff,
                   "sem": stat.sem, "final_angle_deg": np.nan, "final_angle_rest_bias_deg": np.nan, "g_rms": np.nan}
            if sensor == "gyro":
                row["final_angle_deg"] = stat.final_angle_deg
                rest_bias = float(rest.channels[(device, sensor, axis)].mean())
                rate = test.channels[(device, sensor, axis)].to_numpy(float)
                row["final_angle_rest_bias_deg"] = float(cumulative_angle(rate, test.time_s, bias_deg_s=rest_bias)[-1])
            elif sensor == "accel":
                row["g_rms"] = float(accel_rms[device][axis])
            rows.append(row)
    return pd.DataFrame(rows, columns=list(STAT_COLUMNS))


# --------------------------------------------------------------------------- running std and angle


def running_std_by_test(
    tests: Mapping[str, VibrationTest], *, axis: str, sensor: str = "gyro", window: int = 50, step: int = 20
) -> dict:
    """Running std of one axis: test label -> device -> :class:`~imuchar_helpers.analysis.vibration.RunningStd`.

    Windows of ``window`` samples every ``step`` samples (50
    and 20, say), on each test's own time axis; the unit is the sensor's (deg/s for gyros).
    """
    out = {}
    for label, test in tests.items():
        devices = dict.fromkeys(c[0] for c in test.channels.columns if c[1] == sensor and c[2] == axis)
        out[label] = {device: running_std(test.channels[(device, sensor, axis)].to_numpy(float), window=window,
                                          step=step, time_s=test.time_s) for device in devices}
    return out


def angle_curves(tests: Mapping[str, VibrationTest], *, axes: Sequence[str] | None = None,
                 constant_dt_s: float | None = None) -> dict:
    """Integrated, own-mean-removed gyro rate: test -> ``"<device> <axis>"`` -> (time_s, angle_deg).

    ``axes`` defaults to every gyro axis each device has. With ``constant_dt_s``
    the curve is ``cumsum((r − mean)·dt)`` drawn on its own assumed time axis
    (sample k at k·dt), named ``"<device> <axis>, dt = <dt> s"``; otherwise the
    trapezoid on the real time steps (:func:`imuchar_helpers.analysis.vibration.cumulative_angle`).
    """
    out = {}
    for label, test in tests.items():
        curves = {}
        for device in dict.fromkeys(c[0] for c in test.channels.columns if c[1] == "gyro"):
            for axis in (axes if axes is not None else axes_in(test.channels, device, "gyro")):
                if (device, "gyro", axis) not in test.channels.columns:
                    continue
                rate = test.channels[(device, "gyro", axis)].to_numpy(float)
                if constant_dt_s is not None:
                    curves[f"{device} {axis}, dt = {constant_dt_s:g} s"] = (
                        np.arange(rate.size) * constant_dt_s, cumulative_angle_constant_dt(rate, constant_dt_s))
                else:
                    curves[f"{device} {axis}"] = (test.time_s, cumulative_angle(rate, test.time_s))
        out[label] = curves
    return out


# --------------------------------------------------------------------------- spectra


def psd_by_test(tests: Mapping[str, VibrationTest], fs: float, *, sensor: str, axis: str) -> dict:
    """Welch PSDs of one axis: device -> test -> PsdResult.

    Gyros in (deg/s)²/Hz; accelerometers converted to g first, in g²/Hz.
    One-sided densities from 0 to Nyquist (:func:`imuchar_helpers.analysis.spectra.welch_psd`).
    """
    out: dict = {}
    for label, test in tests.items():
        for device in dict.fromkeys(c[0] for c in test.channels.columns if c[1] == sensor and c[2] == axis):
            x = test.channels[(device, sensor, axis)].to_numpy(float)
            psd = accel_psd_g(x, fs) if sensor == "accel" else welch_psd(x, fs, unit="deg/s")
            out.setdefault(device, {})[label] = psd
    return out


# --------------------------------------------------------------------------- sensitivity


def sensitivity(stats: pd.DataFrame) -> dict:
    """Vibration sensitivity of every gyro axis: device -> axis -> SensitivityResult.

    Each run's mean and std (with their standard errors from ``n_eff``) are
    fitted against the commanded level in g_rms, with the quiescent stitch as
    a point at 0 g_rms (:func:`imuchar_helpers.analysis.vibration.vibration_sensitivity`).
    Runs without a known level are left out. Empty when no run has a level.
    """
    gyro = stats[stats["sensor"] == "gyro"]
    runs = gyro[(gyro["kind"] == EXCITATION) & np.isfinite(gyro["level_grms"].astype(float))]
    if runs.empty:
        return {}
    out: dict = {}
    for device in dict.fromkeys(gyro["device"]):
        for axis in AXES:
            mine = runs[(runs["device"] == device) & (runs["axis"] == axis)]
            base = gyro[(gyro["device"] == device) & (gyro["axis"] == axis) & (gyro["test"] == QUIESCENT_LABEL)]
            if mine.empty or base.empty:
                continue
            b = base.iloc[0]
            out.setdefault(device, {})[axis] = vibration_sensitivity(
                mine["level_grms"].to_numpy(float), mine["mean"].to_numpy(float), mine["std"].to_numpy(float),
                mine["n_eff"].to_numpy(float), baseline=(b["mean"], b["std"], b["n_eff"]))
    return out


def sensitivity_points(stats: pd.DataFrame) -> pd.DataFrame:
    """Per device, axis and test: the level, the bias and std change from the quiescent, and their standard errors, deg/s.

    Columns ``device, axis, test, level_grms, d_mean, d_mean_se, d_std, d_std_se,
    base_mean, base_std`` (for :func:`imuchar_helpers.plotting.vibration.plot_sensitivity`). The
    quiescent point is at level 0 with Δ = 0 and its own standard errors.
    """
    gyro = stats[stats["sensor"] == "gyro"]
    rows = []
    for (device, axis), group in gyro.groupby(["device", "axis"], sort=False):
        base = group[group["test"] == QUIESCENT_LABEL].iloc[0]
        base_std_se = base["std"] / math.sqrt(2.0 * max(base["n_eff"] - 1.0, 1.0))
        for _, row in group.iterrows():
            if not np.isfinite(row["level_grms"]):
                continue
            std_se = row["std"] / math.sqrt(2.0 * max(row["n_eff"] - 1.0, 1.0))
            is_base = row["test"] == QUIESCENT_LABEL
            rows.append({"device": device, "axis": axis, "test": row["test"], "level_grms": row["level_grms"],
                         "d_mean": row["mean"] - base["mean"],
                         "d_mean_se": row["sem"] if is_base else math.hypot(row["sem"], base["sem"]),
                         "d_std": row["std"] - base["std"],
                         "d_std_se": std_se if is_base else math.hypot(std_se, base_std_se),
                         "base_mean": base["mean"], "base_std": base["std"]})
    return pd.DataFrame(rows)


def sensitivity_metrics(sens: Mapping[str, Mapping[str, SensitivityResult]]) -> dict:
    """``{device: {axis: {bias_slope_deg_s_per_grms, bias_slope_se, std_slope_deg_s_per_grms, std_slope_se, verdict, ...}}}``.

    ``verdict`` is the bias verdict; ``std_verdict`` the noise one; slopes and
    standard errors in deg/s per g_rms.
    """
    return {
        device: {
            axis: {
                "bias_slope_deg_s_per_grms": r.bias.slope, "bias_slope_se": r.bias.slope_se,
                "bias_slope_ci95": list(r.bias.slope_ci95), "std_slope_deg_s_per_grms": r.noise.slope,
                "std_slope_se": r.noise.slope_se, "verdict": r.bias.verdict, "std_verdict": r.noise.verdict,
                "levels_grms": list(r.levels_grms),
            }
            for axis, r in by_axis.items()
        }
        for device, by_axis in sens.items()
    }


# --------------------------------------------------------------------------- metrics


def vibration_metrics(stats: pd.DataFrame) -> dict:
    """``{test: {device: {sensor: {axis: {mean, std, sem, n_eff, unit, g_rms | final_angle_deg, ...}}}}}``.

    ``g_rms`` (g) is given for accelerometers only, ``final_angle_deg`` and
    ``final_angle_rest_bias_deg`` (deg) for gyros only; ``mean``/``std``/``sem``
    in ``unit``.
    """
    out: dict = {}
    for row in stats.itertuples(index=False):
        entry = {"mean": row.mean, "std": row.std, "sem": row.sem, "n_eff": row.n_eff, "n": int(row.n), "unit": row.unit}
        if row.sensor == "accel":
            entry["g_rms"] = row.g_rms
        if row.sensor == "gyro":
            entry["final_angle_deg"] = row.final_angle_deg
            entry["final_angle_rest_bias_deg"] = row.final_angle_rest_bias_deg
        out.setdefault(row.test, {}).setdefault(row.device, {}).setdefault(row.sensor, {})[row.axis] = entry
    return out


def chapter_metrics(segmentation: RecordSegmentation, stats: pd.DataFrame, sens: Mapping, *, fs: float) -> dict:
    """The chapter's metrics: ``segments``, ``segmentation``, ``vibration``, ``sensitivity``, ``sample_rate_hz``, ``nyquist_hz``."""
    segmentation_info = segmentation.result.to_dict()
    segmentation_info.update({"device": segmentation.device, "axis": segmentation.axis, "accel_unit": "g",
                              "levels_grms": dict(segmentation.levels_grms)})
    return {
        "segments": [{"label": s.label, "kind": s.kind, "start_s": s.start_s, "end_s": s.end_s}
                     for s in segmentation.result.segments],
        "segmentation": segmentation_info,
        "vibration": vibration_metrics(stats),
        "sensitivity": sensitivity_metrics(sens),
        "sample_rate_hz": float(fs),
        "nyquist_hz": nyquist_hz(fs),
    }


# --------------------------------------------------------------------------- the whole analysis


@dataclass(frozen=True, eq=False)
class VibrationAnalysis:
    """Everything chapters 03 and 04 compute from a run; their tables and sentences are views of it.

    Attributes
    ----------
    segmentation : RecordSegmentation
        The runs and quiet stretches, and how they were found.
    tests : mapping of str to VibrationTest
        One per run in time order, then the quiescent stitch.
    stats : pandas.DataFrame
        :func:`statistics_by_test` (columns :data:`STAT_COLUMNS`).
    sensitivity : mapping
        :func:`sensitivity`: device -> axis -> SensitivityResult (empty without levels).
    fs_hz : float
        The run's mean rate, Hz (spectra, running std windows in seconds).
    gyro_axes : tuple of str
        Every gyro axis the run carries (empty for a run without gyros).
    gyro_axis : str or None
        The gyro axis the sentences speak of (:func:`gyro_axis`).
    """

    segmentation: RecordSegmentation
    tests: Mapping[str, VibrationTest]
    stats: pd.DataFrame
    sensitivity: Mapping
    fs_hz: float
    gyro_axes: tuple
    gyro_axis: str | None

    def metrics(self) -> dict:
        """The chapter's metrics (:func:`chapter_metrics`)."""
        return chapter_metrics(self.segmentation, self.stats, self.sensitivity, fs=self.fs_hz)


def analyse_vibration(data, run, *, device: str = "", window_s: float = 2.0, min_duration_s: float = 30.0,
                      guard_s: float = 10.0) -> VibrationAnalysis:
    """Segment a vibration record, split it into tests, and compute every statistic and fit of chapters 03/04.

    Parameters
    ----------
    data : RunData
        The run (gyros deg/s, accelerometers m/s²; any axes).
    run : Run
        Its manifest entry (``levels``, ``levels_grms``, ``vibration_axis``, ``segments``).
    device, window_s, min_duration_s, guard_s
        Options of :func:`segment_record`.

    Raises
    ------
    ImucharError
        No accelerometer on the vibrated axis, or no quiet stretch to compare with.
    """
    segmentation = segment_record(data, run, device=device, window_s=window_s, min_duration_s=min_duration_s, guard_s=guard_s)
    tests = split_tests(data, segmentation)
    stats = statistics_by_test(tests, data.sample_rate_hz)
    return VibrationAnalysis(segmentation, tests, stats, sensitivity(stats), float(data.sample_rate_hz),
                             sensor_axes(data, "gyro"), gyro_axis(stats, segmentation.axis))


def gyro_axis(stats: pd.DataFrame, axis: str) -> str | None:
    """The gyro axis the chapter's sentences speak of: ``axis`` when a gyro carries it, else the first there is, else None."""
    axes = list(dict.fromkeys(stats.loc[stats["sensor"] == "gyro", "axis"]))
    if not axes:
        return None
    return axis if axis in axes else next((a for a in AXES if a in axes), axes[0])


def sensor_axes(data, sensor: str) -> tuple[str, ...]:
    """Every axis any device of ``data`` (a RunData or a VibrationTest) carries for ``sensor``, x, y, z first."""
    present = {c[2] for c in data.channels.columns if c[1] == sensor}
    return tuple(a for a in AXES if a in present) + tuple(sorted(present - set(AXES)))


