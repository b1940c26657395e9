"""Chapter 1 (static bias and noise): the parts ``notebooks/01_static_bias.ipynb`` shows, each from the run's data.

Keeps the notebook thin: each function computes one section's results with
:mod:`imuchar_helpers.analysis` (timing, quality, statistics) and returns what
the notebook writes and displays, or draws the section's figures with
:mod:`imuchar_helpers.plotting.static` and displays them
(:func:`imuchar_helpers.plotting.common.show`). The sentences are
:mod:`imuchar_helpers.chapters.narrative`'s.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import pandas as pd

from imuchar_helpers.analysis.quality import spike_table
from imuchar_helpers.analysis.statistics import bias_std_metrics, bias_std_table, side_by_side
from imuchar_helpers.analysis.timing import ClockComparison, TimingDiagnostics, clock_comparison, clock_table
from imuchar_helpers.chapters.narrative import clock_sentence, timing_part, timing_sentence
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.records import RunParts
from imuchar_helpers.plotting.common import show
from imuchar_helpers.plotting.static import plot_raw_and_debiased


@dataclass(frozen=True)
class TimingPart:
    """The timing of one clock of a run: its devices, diagnostics, table and sentence."""

    devices: tuple[str, ...]
    timing: TimingDiagnostics
    table: pd.DataFrame
    sentence: str
    sample_rate_hz: float
    rate_source: str


def timing_parts(run: RunData | RunParts) -> tuple[TimingPart, ...]:
    """The timing section per clock of the run (one for a run on one clock; one per topic of a bag whose devices
    are on several), each from its own stamps (:func:`~imuchar_helpers.chapters.narrative.timing_part`).
    """
    return tuple(TimingPart(part.devices, *timing_part(part.time_s), float(part.sample_rate_hz), part.rate_source)
                 for part in run.parts)


def timing_metrics(parts: Sequence[TimingPart]) -> dict:
    """``timing`` and ``sample_rate_hz`` of the first clock, and on several clocks every clock's under
    ``clock_parts`` (devices, rate, its source and timing).
    """
    first = parts[0]
    out = {"timing": first.timing.to_dict(), "sample_rate_hz": first.sample_rate_hz}
    if len(parts) > 1:
        out["clock_parts"] = [{"devices": list(p.devices), "sample_rate_hz": p.sample_rate_hz,
                               "rate_source": p.rate_source, "timing": p.timing.to_dict()} for p in parts]
    return out


def timing_summary(parts: Sequence[TimingPart]) -> str:
    """The timing sentence of the summary: the one clock's, or each clock's after its devices."""
    if len(parts) == 1:
        return timing_sentence(parts[0].timing)
    return "\n".join(f"- **{', '.join(p.devices)}**: {timing_sentence(p.timing)}" for p in parts)


def clock_parts(run: RunData | RunParts) -> Iterator[tuple[str, ClockComparison, pd.DataFrame, str]]:
    """Per second clock of the run (a bag's receive time beside its header stamps), in the run's order:
    ``(name, comparison, its table, its sentence)``, each comparison made when it is reached; on a run of several
    clocks, per clock of each part, named (and its sentence led) by the part's devices.
    """
    several = len(run.parts) > 1
    for part in run.parts:
        label = ", ".join(part.devices)
        for name, other in part.clocks.items():
            clocks = clock_comparison(part.time_s, other, clock=part.time_source, other=name)
            sentence = clock_sentence(clocks)
            yield ((f"{name} ({label})", clocks, clock_table(clocks), f"**{label}**: {sentence}") if several
                   else (name, clocks, clock_table(clocks), sentence))


def _frames(channels) -> list[pd.DataFrame]:
    """A channels frame as it is, or a run's, one per clock."""
    return [channels] if isinstance(channels, pd.DataFrame) else [part.channels for part in channels.parts]


def spike_part(channels: pd.DataFrame | RunData | RunParts) -> tuple[pd.DataFrame, dict]:
    """The spikes per channel (:func:`imuchar_helpers.analysis.quality.spike_table`) and their metrics entry.

    ``channels`` is a (device, sensor, axis) frame, or a run (each clock's channels in turn).

    Returns
    -------
    table : pandas.DataFrame
        One row per channel, with its ``spikes`` count.
    counts : dict
        ``{"total": spikes in all channels, "channels_with_spikes": channels with one or more}``.
    """
    frames = _frames(channels)
    spikes = spike_table(frames[0]) if len(frames) == 1 else pd.concat([spike_table(f) for f in frames])
    counts = {"total": int(spikes["spikes"].sum()), "channels_with_spikes": int((spikes["spikes"] > 0).sum())}
    return spikes, counts


def bias_std_part(channels: pd.DataFrame | RunData | RunParts) -> tuple[pd.DataFrame, dict, pd.DataFrame]:
    """The bias and standard deviation of every channel of the still part: a (device, sensor, axis) frame, or a run
    (each clock's own samples in turn, the devices then side by side).

    Returns
    -------
    table : pandas.DataFrame
        :func:`imuchar_helpers.analysis.statistics.bias_std_table` (indexed by device, sensor, axis).
    devices : dict
        Its metrics entry (:func:`~imuchar_helpers.analysis.statistics.bias_std_metrics`).
    shown : pandas.DataFrame
        The devices side by side, as the notebook displays them.
    """
    frames = _frames(channels)
    table = bias_std_table(frames[0]) if len(frames) == 1 else pd.concat([bias_std_table(f) for f in frames])
    return table, bias_std_metrics(table), side_by_side(table)


def show_raw_and_debiased(run: RunData | RunParts, table: pd.DataFrame, *, devices: Sequence[str], run_id: str,
                          excluded_s: Sequence[tuple[float, float]] = (),
                          excluded_for: Callable[[str], Sequence[tuple[float, float]]] | None = None) -> None:
    """Per device and sensor, the raw and bias-removed series of every axis (the biases of ``table``), each device on
    its own clock; ``excluded_for(device)`` (else ``excluded_s``) the spans to shade.
    """
    for device in devices:
        own = run.data_for(device)
        shaded = excluded_for(device) if excluded_for is not None else excluded_s
        for sensor in own.sensors(device):
            axes = list(own.axes(device, sensor))
            biases = [table.loc[(device, sensor, a), "bias"] for a in axes]
            show(plot_raw_and_debiased(own.time_s, own.channels[device][sensor][axes], device=device, sensor=sensor,
                                       unit=own.unit(sensor), title=f"{device} {sensor}, run {run_id}",
                                       excluded_s=shaded, biases=biases))
