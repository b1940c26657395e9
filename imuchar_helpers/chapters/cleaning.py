"""The Allan chapter's robust option: one cleaned copy of the run that every table of the chapter reads.

With ``robust = true`` every isolated sample beyond :data:`~imuchar_helpers.analysis.quality.OUTLIER_THRESHOLD`
robust σ of its channel's running median is replaced by interpolation
(:func:`~imuchar_helpers.analysis.quality.detect_outliers`, :func:`~imuchar_helpers.analysis.quality.replace_outliers`);
:func:`clean_run` does it once, and the chapter hands the cleaned :class:`RunData` to the sampling table, the Allan
analysis, the std-against-ARW check and the exports' constant bias, so no table reads the raw series. Without
it the same samples are counted and left in. The gyro-model chapter, which simulates the model this chapter
publishes, reads ``allan.robust`` and cleans its measured record the same way.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import pandas as pd

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.quality import (
    NEIGHBOUR_SHARE,
    OUTLIER_CENTRE_BLOCK,
    OUTLIER_MAX_RUN,
    OUTLIER_THRESHOLD,
    OutlierReport,
    detect_outliers,
    replace_outliers,
)
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.records import RunParts

__all__ = ["CleanedRun", "clean_run", "ROBUST_RULE"]

#: The rule in words (the chapter's text and the metrics carry it).
ROBUST_RULE = (f"a sample is an outlier when it lies more than {OUTLIER_THRESHOLD:g} robust σ from its channel's "
               f"running median (the medians of consecutive {OUTLIER_CENTRE_BLOCK}-sample blocks, interpolated; robust "
               f"σ = 1.4826 × the median absolute residual); runs of at most {OUTLIER_MAX_RUN} such samples between "
               f"two ordinary neighbours (within {NEIGHBOUR_SHARE * OUTLIER_THRESHOLD:g} σ) are isolated, and `robust "
               "= true` replaces them by the straight line between their neighbours; longer runs are excursions of "
               f"the level (a bump, the lag of the running median at a step, motion), counted and left in")


@dataclass(frozen=True, eq=False)
class CleanedRun:
    """The run the chapter's tables read, and what was found in each channel.

    Attributes
    ----------
    data : RunData or RunParts
        The run with every isolated outlier replaced (``robust``), or the run as read.
    reports : mapping
        ``(device, sensor, axis)`` -> :class:`~imuchar_helpers.analysis.quality.OutlierReport`.
    robust : bool
        Whether the outliers were replaced.
    """

    data: RunData
    reports: Mapping
    robust: bool

    def sensor_reports(self, device: str, sensor: str) -> tuple[OutlierReport, ...]:
        """The reports of one sensor's axes, in the run's axis order."""
        return tuple(self.reports[(device, sensor, axis)] for axis in self.data.axes(device, sensor))

    @property
    def replaced(self) -> int:
        """Samples replaced over every channel (0 without ``robust``)."""
        return sum(r.count for r in self.reports.values()) if self.robust else 0

    @property
    def beyond(self) -> int:
        """Samples beyond the threshold over every channel."""
        return sum(r.beyond for r in self.reports.values())

    @property
    def isolated(self) -> int:
        """Isolated outliers over every channel (replaced or not)."""
        return sum(r.count for r in self.reports.values())

    def table(self) -> pd.DataFrame:
        """One row per channel: samples beyond the threshold, isolated ones (replaced or not), left in, robust σ."""
        rows = []
        for (device, sensor, axis), r in self.reports.items():
            rows.append({"device": device, "sensor": sensor, "axis": axis, f"beyond {r.threshold:g} σ": r.beyond,
                         "isolated": r.count, "replaced": r.count if self.robust else 0,
                         "left in (excursions)": r.left_in, "excursions": r.excursions, "robust σ": r.scale,
                         "first isolated at sample": int(r.indices[0]) if r.count else None})
        return pd.DataFrame(rows).set_index(["device", "sensor", "axis"])

    def sentence(self) -> str:
        """The count in words, with what was done."""
        channels = sum(1 for r in self.reports.values() if r.beyond)
        text = (f"Outliers: {self.beyond:,} samples beyond {OUTLIER_THRESHOLD:g} robust σ in {channels} of "
                f"{len(self.reports)} channels, {self.isolated:,} of them isolated")
        if self.robust:
            text += (f"; **{self.replaced:,} replaced** before every table of this chapter (the sampling table, the "
                     "Allan curves and model, the resolution, the std check and the exports all read the cleaned "
                     "series)")
        else:
            text += " (left in; set `robust = true` to replace the isolated ones before every table of this chapter)"
        left = self.beyond - self.isolated
        if left:
            text += f"; {left:,} lie in excursions longer than {OUTLIER_MAX_RUN} samples and are always left in"
        return text + ". The rule: " + ROBUST_RULE + "."

    def metrics(self) -> dict:
        """The ``allan.outliers`` object of the metrics: the rule's constants, the totals and each channel's counts."""
        return {"threshold_sigma": OUTLIER_THRESHOLD, "centre_block": OUTLIER_CENTRE_BLOCK, "max_run": OUTLIER_MAX_RUN,
                "beyond": int(self.beyond), "isolated": int(self.isolated), "replaced": int(self.replaced),
                "channels": {" ".join(key): {"beyond": int(r.beyond), "isolated": r.count, "left_in": r.left_in,
                                             "robust_sigma": float(r.scale)} for key, r in self.reports.items()}}


def clean_run(data: RunData | RunParts, *, robust: bool) -> CleanedRun:
    """Find the outliers of every channel and, with ``robust``, the run with the isolated ones replaced.

    Without ``robust``, or when no channel has an isolated outlier, ``data`` is returned as it is (not copied).
    A run on several clocks is cleaned one clock at a time.
    """
    if len(data.parts) > 1:
        cleaned = [clean_run(part, robust=robust) for part in data.parts]
        return CleanedRun(data.replace_parts(c.data for c in cleaned),
                          {key: r for c in cleaned for key, r in c.reports.items()}, bool(robust))
    reports = {}
    for column in data.channels.columns:
        with progress.step(f"outliers of {' '.join(column)}", samples=len(data)):
            reports[column] = detect_outliers(data.channels[column].to_numpy(), channel=" ".join(column))
    if not robust or not any(r.count for r in reports.values()):
        return CleanedRun(data, reports, bool(robust))
    channels = data.channels.copy()
    for column, r in reports.items():
        if r.count:
            channels[column] = replace_outliers(data.channels[column].to_numpy(), r.indices)
    return CleanedRun(replace(data, channels=channels), reports, True)
