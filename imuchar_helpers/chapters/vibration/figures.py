"""The vibration chapter's figures, each drawn from the analysis and shown in the notebook once.

Each ``show_*`` function builds one figure (or one per sensor) of
:mod:`imuchar_helpers.plotting.vibration` from the chapter's results, with the
chapter's titles and units, and displays it (:func:`imuchar_helpers.plotting.common.show`).
"""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd

from imuchar_helpers.chapters.vibration.measures import (
    VibrationTest,
    angle_curves,
    psd_by_test,
    raw_by_test,
    sensor_axes,
)
from imuchar_helpers.chapters.vibration.segments import RecordSegmentation
from imuchar_helpers.chapters.vibration.sensitivity import sensitivity_points
from imuchar_helpers.plotting.common import show
from imuchar_helpers.plotting.vibration import (
    plot_cumulative_angle,
    plot_raw_rates,
    plot_running_std_grid,
    plot_segments,
)
from imuchar_helpers.plotting.vibration_spectra import plot_psd_by_test, plot_sensitivity


def show_segments(segmentation: RecordSegmentation, time_s, run_id: str) -> None:
    """The whole record with the runs and quiet stretches shaded, and the running RMS against the threshold below it."""
    show(plot_segments(time_s, segmentation.accel_g, segmentation.result, unit="g",
                       title=f"{segmentation.device} accelerometer, {segmentation.axis} axis: runs and quiet stretches "
                             f"({run_id})"))


def show_raw_rates(tests: Mapping[str, VibrationTest], run_id: str) -> None:
    """Every gyro axis per test, then the accelerometers (in g, each device's quiescent mean removed)."""
    accel_what = "Accelerations, each device's quiescent mean removed,"
    for sensor, unit, what in (("gyro", "deg/s", "Gyro rates"), ("accel", "g, rest mean removed", accel_what)):
        runs, quiet = raw_by_test(tests, sensor, remove_rest_mean=sensor == "accel")
        if runs:
            show(plot_raw_rates(runs, quiescent=quiet, unit=unit, title=f"{what} per test ({run_id})"))


def show_running_std(running_by_axis: Mapping) -> None:
    """The running std of each test (rows) and gyro axis (columns), devices overlaid, in deg/s."""
    show(plot_running_std_grid(running_by_axis, unit="deg/s"))


def show_angles(tests: Mapping[str, VibrationTest]) -> None:
    """The integrated gyro rate of every axis and device per test, each test's mean removed, on the real time steps."""
    title = "Integrated gyro rate, each test's mean removed (real time steps)"
    show(plot_cumulative_angle(angle_curves(tests), title=title))


def show_spectra(data, tests: Mapping[str, VibrationTest], fs: float, axis: str, band_hz: tuple[float, float]) -> None:
    """The Welch PSD per test of the gyro and the accelerometer on the shaken ``axis`` (those ``data`` carries)."""
    for sensor, what in (("gyro", "Gyro"), ("accel", "Accelerometer")):
        if axis in sensor_axes(data, sensor):
            show(plot_psd_by_test(psd_by_test(tests, fs, sensor=sensor, axis=axis), nyquist_hz=fs / 2,
                                  excitation_band_hz=band_hz,
                                  title=f"{what} {axis} PSD per test (Welch{', g²/Hz' if sensor == 'accel' else ''})"))


def show_sensitivity(stats: pd.DataFrame, sens: Mapping) -> None:
    """Each test's change from rest with ±2 standard errors, and the fitted lines."""
    show(plot_sensitivity(sensitivity_points(stats), sens))
