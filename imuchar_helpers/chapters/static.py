"""Chapter 1 (static bias and noise): the parts ``notebooks/01_static_bias.ipynb`` shows, each from the run's data.

Keeps the notebook thin: each function computes one section's results with
:mod:`imuchar_helpers.analysis` (timing, quality, statistics) and returns what
the notebook writes and displays, or draws the section's figures with
:mod:`imuchar_helpers.plotting.static` and displays them
(:func:`imuchar_helpers.plotting.common.show`). The sentences are
:mod:`imuchar_helpers.chapters.narrative`'s.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import pandas as pd

from imuchar_helpers.analysis.quality import spike_table
from imuchar_helpers.analysis.statistics import bias_std_metrics, bias_std_table, side_by_side
from imuchar_helpers.analysis.timing import ClockComparison, clock_comparison, clock_table
from imuchar_helpers.chapters.narrative import clock_sentence
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.plotting.common import show
from imuchar_helpers.plotting.static import plot_raw_and_debiased


def clock_parts(run: RunData) -> Iterator[tuple[str, ClockComparison, pd.DataFrame, str]]:
    """Per second clock of the run (a bag's receive time beside its header stamps), in the run's order:
    ``(name, comparison, its table, its sentence)``, each comparison made when it is reached.
    """
    for name, other in run.clocks.items():
        clocks = clock_comparison(run.time_s, other, clock=run.time_source, other=name)
        yield name, clocks, clock_table(clocks), clock_sentence(clocks)


def spike_part(channels: pd.DataFrame) -> tuple[pd.DataFrame, dict]:
    """The spikes per channel (:func:`imuchar_helpers.analysis.quality.spike_table`) and their metrics entry.

    Returns
    -------
    table : pandas.DataFrame
        One row per channel, with its ``spikes`` count.
    counts : dict
        ``{"total": spikes in all channels, "channels_with_spikes": channels with one or more}``.
    """
    spikes = spike_table(channels)
    counts = {"total": int(spikes["spikes"].sum()), "channels_with_spikes": int((spikes["spikes"] > 0).sum())}
    return spikes, counts


def bias_std_part(channels: pd.DataFrame) -> tuple[pd.DataFrame, dict, pd.DataFrame]:
    """The bias and standard deviation of every channel of the still part.

    Returns
    -------
    table : pandas.DataFrame
        :func:`imuchar_helpers.analysis.statistics.bias_std_table` (indexed by device, sensor, axis).
    devices : dict
        Its metrics entry (:func:`~imuchar_helpers.analysis.statistics.bias_std_metrics`).
    shown : pandas.DataFrame
        The devices side by side, as the notebook displays them.
    """
    table = bias_std_table(channels)
    return table, bias_std_metrics(table), side_by_side(table)


def show_raw_and_debiased(run: RunData, table: pd.DataFrame, *, devices: Sequence[str], run_id: str,
                          excluded_s: Sequence[tuple[float, float]] = ()) -> None:
    """Per device and sensor, the raw and bias-removed series of every axis (the biases of ``table``)."""
    for device in devices:
        for sensor in run.sensors(device):
            axes = list(run.axes(device, sensor))
            biases = [table.loc[(device, sensor, a), "bias"] for a in axes]
            show(plot_raw_and_debiased(run.time_s, run.channels[device][sensor][axes], device=device, sensor=sensor,
                                       unit=run.unit(sensor), title=f"{device} {sensor}, run {run_id}",
                                       excluded_s=excluded_s, biases=biases))
