"""Vibration-test statistics: running std, integrated angle, per-segment tables, sensitivity.

A vibration run is compared with a quiescent stitch through a
running standard deviation (50-sample window, 20-sample step), an
"integrated cumulative sum" of the bias-removed gyro rate, and tables of mean
and std per run (its Tables 3 and 4). This module does the same with three
corrections:

* the angle is integrated with the real, jittered time steps (trapezoid),
  not a constant 0.05 s;
* every mean carries an honest standard error, std/√n_eff, with an effective
  sample size that accounts for correlated samples;
* whether vibration changes the gyro bias is answered by a regression on the
  excitation level with a standard error and a 95 % interval, not by eye.
"""

from imuchar_helpers.analysis.vibration.sensitivity import LineFit, SensitivityResult, vibration_sensitivity
from imuchar_helpers.analysis.vibration.series import (
    RunningStd,
    cumulative_angle,
    cumulative_angle_constant_dt,
    running_std,
)
from imuchar_helpers.analysis.vibration.tables import STAT_COLUMNS, effective_sample_size, segment_statistics

__all__ = [
    "RunningStd",
    "running_std",
    "cumulative_angle",
    "cumulative_angle_constant_dt",
    "effective_sample_size",
    "STAT_COLUMNS",
    "segment_statistics",
    "LineFit",
    "SensitivityResult",
    "vibration_sensitivity",
]
