"""The vibration chapter's computation: from a run's data to its segmentation, tests, statistics and fits.

A sine sweep (chapter ``03_sine_sweep``) and random vibration (``04_random_vibration``)
are the same analysis on different records, so one notebook (``notebooks/03_vibration.ipynb``)
builds both: it opens the run as the chapter its kind builds (:func:`open_vibration`) and
calls :func:`analyse_vibration`, which returns a frozen :class:`VibrationAnalysis`; the
tables and sentences are views of it in :mod:`imuchar_helpers.chapters.vibration_views`,
the figures are :mod:`~imuchar_helpers.chapters.vibration.figures`, and what only a
plug-in's run shows is the plug-in's (:mod:`imuchar_helpers.plugins`). The steps:

1. :func:`segment_record` finds the runs and the quiet stretches from the
   accelerometer on the vibrated axis (:mod:`~imuchar_helpers.chapters.vibration.segments`);
2. :func:`split_tests` cuts the record into one :class:`VibrationTest` per run
   plus the quiescent stitch (:mod:`~imuchar_helpers.chapters.vibration.measures`);
3. :func:`statistics_by_test` gives mean, std, effective sample size, the
   integrated angle and (accelerometers) g_rms per test, device, sensor and
   axis, with units and uncertainties;
4. running std, integrated angle, Welch PSDs and the vibration sensitivity
   (:mod:`~imuchar_helpers.chapters.vibration.sensitivity`) build on those;
5. :func:`chapter_metrics` assembles the metrics JSON (:mod:`~imuchar_helpers.chapters.vibration.chapter`).

A device may carry a gyro, an accelerometer or both, each with one to three
axes: every step works on the channels present. Units: gyros in deg/s,
accelerometer mean and std in m/s² (as :class:`~imuchar_helpers.io.reading.RunData`
holds them), accelerometer spectra and g_rms in g (1 g = 9.80665 m/s²), times in
s on the file's own clock.
"""

from imuchar_helpers.chapters.vibration.chapter import (
                                                        CHAPTER_BY_KIND,
                                                        DEFAULT_BAND_HZ,
                                                        VibrationAnalysis,
                                                        analyse_vibration,
                                                        chapter_metrics,
                                                        excitation_band,
                                                        open_vibration,
                                                        vibration_chapter,
                                                        vibration_metrics,
)
from imuchar_helpers.chapters.vibration.figures import (
                                                        show_angles,
                                                        show_raw_rates,
                                                        show_running_std,
                                                        show_segments,
                                                        show_sensitivity,
                                                        show_spectra,
)
from imuchar_helpers.chapters.vibration.measures import (
                                                        STAT_COLUMNS,
                                                        VibrationTest,
                                                        accel_psd_g,
                                                        angle_curves,
                                                        gyro_axis,
                                                        psd_by_test,
                                                        raw_by_test,
                                                        running_std_by_test,
                                                        sensor_axes,
                                                        split_tests,
                                                        statistics_by_test,
)
from imuchar_helpers.chapters.vibration.segments import (
                                                        QUIESCENT_LABEL,
                                                        RecordSegmentation,
                                                        accelerometer_devices,
                                                        segment_record,
)
from imuchar_helpers.chapters.vibration.sensitivity import sensitivity, sensitivity_metrics, sensitivity_points

__all__ = [
    "CHAPTER_BY_KIND", "DEFAULT_BAND_HZ", "QUIESCENT_LABEL", "STAT_COLUMNS",
    "RecordSegmentation", "VibrationAnalysis", "VibrationTest",
    "accel_psd_g", "accelerometer_devices", "analyse_vibration", "angle_curves", "chapter_metrics", "excitation_band",
    "gyro_axis", "open_vibration", "psd_by_test", "raw_by_test", "running_std_by_test", "segment_record",
    "sensitivity", "sensitivity_metrics", "sensitivity_points", "sensor_axes", "show_angles", "show_raw_rates",
    "show_running_std", "show_segments", "show_sensitivity", "show_spectra", "split_tests", "statistics_by_test",
    "vibration_chapter", "vibration_metrics",
]
