"""The vibration sensitivity of every gyro axis: bias and noise fitted against the commanded level."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.segmentation import EXCITATION
from imuchar_helpers.analysis.vibration import SensitivityResult, vibration_sensitivity
from imuchar_helpers.chapters.vibration.segments import QUIESCENT_LABEL
from imuchar_helpers.units import AXES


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
    """Per device, axis and test: the level, the bias and std change from the quiescent, and their standard errors,
    deg/s.

    Columns ``device, axis, test, level_grms, d_mean, d_mean_se, d_std, d_std_se,
    base_mean, base_std`` (for :func:`imuchar_helpers.plotting.vibration_spectra.plot_sensitivity`). The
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
    """``{device: {axis: {bias_slope_deg_s_per_grms, bias_slope_se, std_slope_deg_s_per_grms, std_slope_se, ...}}}``.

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

