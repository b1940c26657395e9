"""A vibration chapter's run and whole analysis: which chapter a run's kind builds, and the metrics it writes.

One notebook (``notebooks/03_vibration.ipynb``) builds the chapter of every vibration
run; the run's kind decides which: a sine run's is ``03_sine_sweep``, a random run's
``04_random_vibration`` (:data:`CHAPTER_BY_KIND`), each with its own page, metrics file
and tables. :func:`open_vibration` opens the run as that chapter, :func:`excitation_band`
gives the shaker's band the kind assumes when the manifest sets none, and
:func:`analyse_vibration` computes everything the chapter shows.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from imuchar_helpers.analysis.spectra import nyquist_hz
from imuchar_helpers.chapters.context import ChapterContext, open_chapter
from imuchar_helpers.chapters.vibration.measures import (
    VibrationTest,
    gyro_axis,
    sensor_axes,
    split_tests,
    statistics_by_test,
)
from imuchar_helpers.chapters.vibration.segments import RecordSegmentation, segment_record
from imuchar_helpers.chapters.vibration.sensitivity import sensitivity, sensitivity_metrics
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.manifest import CHAPTERS_BY_KIND, find_run, load_manifest

#: The chapter each kind of vibration run builds (its page, metrics and tables), as
#: ``io.manifest.CHAPTERS_BY_KIND`` lists it.
CHAPTER_BY_KIND = {kind: CHAPTERS_BY_KIND[kind][0] for kind in ("sine", "random")}

#: The shaker's band each kind assumes when the manifest's ``[runs.vibration]`` sets none, Hz
#: (a sine sweep's 2 Hz–2 kHz; for random vibration the usual specification, 20 Hz–2 kHz).
DEFAULT_BAND_HZ = {"sine": (2.0, 2000.0), "random": (20.0, 2000.0)}


def vibration_chapter(manifest: str | Path, run_id: str) -> str:
    """The chapter run ``run_id`` of ``manifest`` builds: its kind's (``03_sine_sweep`` or ``04_random_vibration``).

    Raises
    ------
    ImucharError
        When the run is not a vibration run (its kind is neither sine nor random).
    """
    run = find_run(load_manifest(manifest), run_id, source=manifest)
    if run.kind not in CHAPTER_BY_KIND:
        raise ImucharError(f"{manifest}: run '{run_id}' is a {run.kind} run; the vibration chapter analyses a sine or "
                           "random run (set the run's kind, or open the chapter of its own kind)")
    return CHAPTER_BY_KIND[run.kind]


def open_vibration(manifest: str | Path, run_id: str, out_dir: str | Path) -> ChapterContext:
    """Open run ``run_id`` as the vibration chapter its kind builds (:func:`vibration_chapter`), writing to
    ``out_dir``.
    """
    return open_chapter(manifest, run_id, out_dir, vibration_chapter(manifest, run_id))


def excitation_band(kind: str, low_hz: float = 0.0, high_hz: float = 0.0) -> tuple[float, float]:
    """The shaker's band, Hz: ``low_hz`` and ``high_hz`` where given (non-zero), else the kind's
    (:data:`DEFAULT_BAND_HZ`).
    """
    low, high = DEFAULT_BAND_HZ[kind]
    return (low_hz or low, high_hz or high)


def vibration_metrics(stats: pd.DataFrame) -> dict:
    """``{test: {device: {sensor: {axis: {mean, std, sem, n_eff, unit, g_rms | final_angle_deg, ...}}}}}``.

    ``g_rms`` (g) is given for accelerometers only, ``final_angle_deg`` and
    ``final_angle_rest_bias_deg`` (deg) for gyros only; ``mean``/``std``/``sem``
    in ``unit``.
    """
    out: dict = {}
    for row in stats.itertuples(index=False):
        entry = {"mean": row.mean, "std": row.std, "sem": row.sem, "n_eff": row.n_eff, "n": int(row.n),
                 "unit": row.unit}
        if row.sensor == "accel":
            entry["g_rms"] = row.g_rms
        if row.sensor == "gyro":
            entry["final_angle_deg"] = row.final_angle_deg
            entry["final_angle_rest_bias_deg"] = row.final_angle_rest_bias_deg
        out.setdefault(row.test, {}).setdefault(row.device, {}).setdefault(row.sensor, {})[row.axis] = entry
    return out


def chapter_metrics(segmentation: RecordSegmentation, stats: pd.DataFrame, sens: Mapping, *, fs: float) -> dict:
    """The chapter's metrics: ``segments``, ``segmentation``, ``vibration``, ``sensitivity``, ``sample_rate_hz``,
    ``nyquist_hz``.
    """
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
    segmentation = segment_record(data, run, device=device, window_s=window_s, min_duration_s=min_duration_s,
                                  guard_s=guard_s)
    tests = split_tests(data, segmentation)
    stats = statistics_by_test(tests, data.sample_rate_hz)
    return VibrationAnalysis(segmentation, tests, stats, sensitivity(stats), float(data.sample_rate_hz),
                             sensor_axes(data, "gyro"), gyro_axis(stats, segmentation.axis))

