"""The runs and quiet stretches of a vibration record, found from the accelerometer on the vibrated axis.

:func:`segment_record` searches that accelerometer (in g) with
:func:`imuchar_helpers.analysis.segmentation.find_segments`, names the runs from the
manifest's ``levels`` and applies its ``segments`` overrides; every other device with an
accelerometer on that axis is searched the same way as a cross-check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.segmentation import Segment, SegmentationResult, find_segments
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import AXES, STANDARD_GRAVITY_M_S2

QUIESCENT_LABEL = "quiescent"


@dataclass(frozen=True, eq=False)
class RecordSegmentation:
    """The runs and quiet stretches of one vibration record, and how they were found.

    Attributes
    ----------
    device : str
        The device whose accelerometer defined the segments.
    axis : str
        The vibrated axis (``"x"``, ``"y"`` or ``"z"``).
    result : SegmentationResult
        The segmentation used everywhere after (accelerometer in g).
    by_device : dict of str to SegmentationResult or str
        The same search on every device with an accelerometer, as a
        cross-check; a string where it failed (the reason).
    levels_grms : dict of str to float
        Commanded excitation of each run, g_rms, by run label (empty when the
        manifest gives no ``levels_grms``).
    accel_g : numpy.ndarray
        The accelerometer trace that was segmented, g.
    """

    device: str
    axis: str
    result: SegmentationResult
    by_device: dict
    levels_grms: dict
    accel_g: np.ndarray

    @property
    def excitation(self) -> tuple[Segment, ...]:
        """The excitation runs the search found."""
        return self.result.excitation

    @property
    def quiescent(self) -> tuple[Segment, ...]:
        """The quiescent segments the search found."""
        return self.result.quiescent


def accelerometer_devices(data, axis: str | None = None) -> tuple[str, ...]:
    """The devices of ``data`` (a RunData) with an accelerometer (on ``axis``, when given), in layout order."""
    return tuple(d for d in data.devices
                 if "accel" in data.sensors(d) and (axis is None or axis in data.axes(d, "accel")))


def _levels_by_label(run, excitation: Sequence[Segment]) -> dict[str, float]:
    """g_rms of each run: by name where the label is a manifest level, else by position."""
    if not run.levels_grms:
        return {}
    named = dict(zip(run.levels or (), run.levels_grms))
    out = {}
    for i, segment in enumerate(excitation):
        if segment.label in named:
            out[segment.label] = float(named[segment.label])
        elif len(excitation) == len(run.levels_grms):
            out[segment.label] = float(run.levels_grms[i])
    return out


def segment_record(
    data,
    run,
    *,
    device: str = "",
    window_s: float = 2.0,
    min_duration_s: float = 30.0,
    guard_s: float = 10.0,
) -> RecordSegmentation:
    """Find the excitation runs and the quiet stretches of a vibration record.

    The accelerometer on ``run.vibration_axis`` (in g) of ``device`` (default:
    the first device with an accelerometer) is searched by
    :func:`imuchar_helpers.analysis.segmentation.find_segments`; the runs are named from
    ``run.levels`` and ``run.segments`` overrides replace what was found. Every
    other device with an accelerometer is searched the same way as a
    cross-check (:func:`device_agreement_table`).

    Parameters
    ----------
    data : RunData
        The run (accelerometers in m/s²).
    run : Run
        Its manifest entry (``levels``, ``levels_grms``, ``vibration_axis``, ``segments``).
    device : str, optional
        The device whose accelerometer defines the segments; ``""`` picks the first with one.
    window_s, min_duration_s, guard_s : float
        Options of :func:`~imuchar_helpers.analysis.segmentation.find_segments`, s.

    Returns
    -------
    RecordSegmentation
    """
    where = "segment_record"
    axis = str(run.vibration_axis or "x")
    if axis not in AXES:
        raise ImucharError(f"{where}: vibration_axis={axis!r}; set it to 'x', 'y' or 'z' in the run manifest")
    candidates = accelerometer_devices(data, axis)
    if not candidates:
        have = "; ".join(f"{d} accel ({', '.join(data.axes(d, 'accel'))})"
                         for d in accelerometer_devices(data)) or "none"
        raise ImucharError(
            f"{where}: no device of {data.source} has an accelerometer on the vibrated axis {axis} "
            f"(accelerometers: {have}); "
            "the runs are found from the accelerometer on the vibrated axis, so map that axis in the layout or set "
            "the run's vibration_axis to one that is mapped"
        )
    device = device or candidates[0]
    if device not in candidates:
        raise ImucharError(
            f"{where}: segmentation_device={device!r} has no accelerometer in this run; choose one of "
            f"{list(candidates)} "
            "or leave it empty"
        )
    levels = list(run.levels) if run.levels else None
    options = dict(window_s=window_s, min_duration_s=min_duration_s, guard_s=guard_s, levels=levels,
                   overrides=list(run.segments))
    by_device: dict = {}
    traces = {}
    for name in candidates:
        traces[name] = data.channels[(name, "accel", axis)].to_numpy(float) / STANDARD_GRAVITY_M_S2
        try:
            by_device[name] = find_segments(traces[name], data.time_s, **options)
        except ImucharError as exc:
            if name == device:
                raise
            by_device[name] = str(exc)
    result = by_device[device]
    return RecordSegmentation(
        device=device, axis=axis, result=result, by_device=by_device,
        levels_grms=_levels_by_label(run, result.excitation), accel_g=traces[device],
    )

