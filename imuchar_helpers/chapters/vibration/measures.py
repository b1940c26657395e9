"""The tests of a vibration record (each run, and the quiescent stitch) and what is measured on each.

:func:`split_tests` cuts the record into one :class:`VibrationTest` per run plus the
quiescent stitch; :func:`statistics_by_test` gives mean, std, effective sample size,
the integrated angle and (accelerometers) g_rms per test, device, sensor and axis,
with units and uncertainties; the running std, the integrated angle curves and the
Welch PSDs are per test too. Gyros in deg/s, accelerometer mean and std in m/s²,
accelerometer spectra and g_rms in g (1 g = 9.80665 m/s²).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.segmentation import EXCITATION, QUIESCENT, Segment, stitch
from imuchar_helpers.analysis.spectra import PsdResult, grms, welch_psd
from imuchar_helpers.analysis.vibration import (
    cumulative_angle,
    cumulative_angle_constant_dt,
    running_std,
    segment_statistics,
)
from imuchar_helpers.chapters.context import axes_in
from imuchar_helpers.chapters.vibration.segments import QUIESCENT_LABEL, RecordSegmentation
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import AXES, STANDARD_GRAVITY_M_S2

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
        """The test's length, s, first sample to last."""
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

    Windows of ``window`` samples every ``step`` samples (50 and 20, say),
    on each test's own time axis; the unit is the sensor's (deg/s for gyros).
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



def gyro_axis(stats: pd.DataFrame, axis: str) -> str | None:
    """The gyro axis the chapter's sentences speak of: ``axis`` when a gyro carries it, else the first there is, else
    None.
    """
    axes = list(dict.fromkeys(stats.loc[stats["sensor"] == "gyro", "axis"]))
    if not axes:
        return None
    return axis if axis in axes else next((a for a in AXES if a in axes), axes[0])


def sensor_axes(data, sensor: str) -> tuple[str, ...]:
    """Every axis any device of ``data`` (a RunData or a VibrationTest) carries for ``sensor``, x, y, z first."""
    present = {c[2] for c in data.channels.columns if c[1] == sensor}
    return tuple(a for a in AXES if a in present) + tuple(sorted(present - set(AXES)))


