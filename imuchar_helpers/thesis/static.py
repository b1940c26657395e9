"""The thesis's part of chapter 1 (static bias and standard deviation): its Table 1 beside a run's values."""

from __future__ import annotations

import pandas as pd

from imuchar_helpers.thesis.published import published
from imuchar_helpers.units import AXES


def table1_comparison(measured: pd.DataFrame) -> pd.DataFrame:
    """Thesis Table 1 beside a run's bias and std.

    Parameters
    ----------
    measured : pandas.DataFrame
        :func:`imuchar_helpers.analysis.statistics.bias_std_table` output, index (device, sensor, axis).

    Returns
    -------
    pandas.DataFrame
        One row per device/sensor/axis present in both, with the published and
        measured mean and std and their differences (same units as the table).
    """
    table1 = published()["table1"]
    rows = []
    for (device, sensor, axis), row in measured.iterrows():
        if device not in table1 or sensor not in table1[device]:
            continue
        i = AXES.index(axis)
        pub = table1[device][sensor]
        rows.append(
            {
                "device": device, "sensor": sensor, "axis": axis, "unit": row["unit"],
                "thesis mean": pub["mean"][i], "this run mean": row["bias"],
                "Δ mean": row["bias"] - pub["mean"][i],
                "thesis std": pub["std"][i], "this run std": row["std"],
                "std ratio": row["std"] / pub["std"][i],
            }
        )
    return pd.DataFrame(rows).set_index(["device", "sensor", "axis"]) if rows else pd.DataFrame()
