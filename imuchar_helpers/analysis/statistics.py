"""Bias and standard deviation per device, sensor and axis (a static run's first table)."""

from __future__ import annotations

import numpy as np
import pandas as pd

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.windowed import block_mean_std
from imuchar_helpers.units import SI_UNITS

#: metrics.json key suffix per sensor: gyros in deg/s, accelerometers in m/s².
METRIC_SUFFIX = {"gyro": "deg_s", "accel": "m_s2"}


def bias_std_table(channels: pd.DataFrame) -> pd.DataFrame:
    """Mean (bias) and sample standard deviation of every channel.

    Parameters
    ----------
    channels : pandas.DataFrame
        Columns indexed by (device, sensor, axis), as :attr:`RunData.channels`:
        gyros in deg/s, accelerometers in m/s².

    Returns
    -------
    pandas.DataFrame
        Index (device, sensor, axis); columns ``bias``, ``std`` (ddof = 1, as
        MATLAB's ``std``), ``n`` and ``unit``.

    Examples
    --------
    >>> columns = pd.MultiIndex.from_tuples([("imu", "gyro", "x")], names=["device", "sensor", "axis"])
    >>> table = bias_std_table(pd.DataFrame([[1.0], [2.0], [3.0]], columns=columns))
    >>> row = table.loc[("imu", "gyro", "x")]
    >>> float(row["bias"]), float(row["std"]), row["unit"]
    (2.0, 1.0, 'deg/s')
    """
    # Two-pass (mean, then deviations) keeps full precision on channels with a large offset, like accel z ≈ 9.8 m/s²;
    # each pass reads the channel in blocks, so a memory-mapped record is never copied whole.
    with progress.step("bias and standard deviation", samples=channels.size):
        moments = np.array([block_mean_std(channels.iloc[:, j].to_numpy(dtype=float))
                            for j in range(channels.shape[1])])
    mean, std = moments[:, 0], moments[:, 1]
    table = pd.DataFrame({"bias": mean, "std": std, "n": channels.shape[0]}, index=channels.columns)
    table["unit"] = [SI_UNITS[sensor] for sensor in channels.columns.get_level_values("sensor")]
    return table


def bias_std_metrics(table: pd.DataFrame) -> dict:
    """The table as metrics.json entries: ``{device: {sensor: {axis: {bias_deg_s, std_deg_s}}}}``."""
    out: dict = {}
    for (device, sensor, axis), row in table.iterrows():
        suffix = METRIC_SUFFIX[sensor]
        out.setdefault(device, {}).setdefault(sensor, {})[axis] = {
            f"bias_{suffix}": float(row["bias"]),
            f"std_{suffix}": float(row["std"]),
        }
    return out


def side_by_side(table: pd.DataFrame, *, digits: int = 5) -> pd.DataFrame:
    """Table 1 layout: rows sensor/axis, columns device × (bias, std), formatted as ``mean ± std``; "—" where a
    device does not carry the row's sensor or axis.
    """
    cells = {}
    for (device, sensor, axis), row in table.iterrows():
        cells.setdefault(device, {})[(sensor, axis,
                                      row["unit"])] = f"{row['bias']:.{digits}f} ± {row['std']:.{digits}f}"
    frame = pd.DataFrame(cells).fillna("—")
    frame.index = pd.MultiIndex.from_tuples(frame.index, names=["sensor", "axis", "unit"])
    return frame
