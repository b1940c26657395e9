"""The Allan chapter's figures, each drawn from the analysis and shown in the notebook once.

Each ``show_*`` function builds the figures of :mod:`imuchar_helpers.plotting.allan`
from the chapter's :class:`~imuchar_helpers.chapters.allan.analysis.SensorAllan`
results, with the chapter's titles and units, and displays them
(:func:`imuchar_helpers.plotting.common.show`).
"""

from __future__ import annotations

from collections.abc import Mapping

from imuchar_helpers.chapters.allan.analysis import SensorAllan, axes_of, results_by_device, terms_by_device
from imuchar_helpers.chapters.allan.names import PLOT_UNIT, SENSOR_WORD
from imuchar_helpers.plotting.allan import plot_allan, plot_noise_model
from imuchar_helpers.plotting.common import show

#: The sensors with a figure of their own, in the chapter's order.
FIGURE_SENSORS = ("gyro", "accel")


def show_allan(analyses: Mapping[tuple[str, str], SensorAllan], run_id: str) -> None:
    """Per sensor (gyro, then accelerometer), the overlapping Allan deviation of every device with its slope lines."""
    for sensor in FIGURE_SENSORS:
        results = results_by_device(analyses, sensor)
        if results:
            show(plot_allan(results, channel_names=axes_of(analyses, sensor),
                            terms_by_device=terms_by_device(analyses, sensor), unit=PLOT_UNIT[sensor],
                            title=f"Overlapping Allan deviation, {sensor}, run {run_id}"))


def show_noise_models(analyses: Mapping[tuple[str, str], SensorAllan], run_id: str) -> None:
    """Per device and sensor, the selected noise model of each axis over its Allan deviation, with its overbound."""
    for (device, sensor), a in analyses.items():
        show(plot_noise_model([a.axis(i) for i in range(len(a.axes))], a.model, a.bound, axes=a.axes, kind=sensor,
                              resolved=[a.resolved(i) for i in range(len(a.axes))],
                              unit=PLOT_UNIT[sensor],
                              title=f"{device} {SENSOR_WORD[sensor]}: selected noise model, run {run_id}"))
