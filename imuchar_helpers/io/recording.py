"""One entry point for every recording format: ``read_recording(path, layout, *, devices)``.

The layout's ``format`` picks the reader: ``"csv"`` (:func:`imuchar_helpers.io.reading.read_run`),
``"rosbag"`` (:mod:`imuchar_helpers.io.rosbag`), ``"ulog"`` (:mod:`imuchar_helpers.io.ulog`),
``"lvm"`` (:func:`imuchar_helpers.io.lvm.read_lvm`, below) and ``"parquet"``
(:mod:`imuchar_helpers.io.parquet`). Every reader returns the same
:class:`~imuchar_helpers.io.reading.RunData`: gyros in deg/s, accelerometers in m/s²,
only the axes the layout maps. A run whose devices are on several clocks (a bag's devices on their own topics, a
PX4 log's on their own topic instances) is read one clock at a time by :func:`read_parts` into a
:class:`~imuchar_helpers.io.records.RunParts`.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Sequence

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.config import suggest
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.lvm import read_lvm
from imuchar_helpers.io.parquet import read_parquet
from imuchar_helpers.io.reading import RunData, read_run
from imuchar_helpers.io.records import RunParts, assemble, chosen_devices, wanted_columns
from imuchar_helpers.io.rosbag import read_rosbag
from imuchar_helpers.io.ulog import read_ulog


def read_recording(path: str | Path, layout: Layout, *, devices: Sequence[str] | None = None) -> RunData:
    """Read ``path`` through ``layout`` with the reader its ``format`` names.

    Parameters
    ----------
    path : str or Path
        The recording (a CSV, a bag file or ROS 2 bag folder, a ``.ulg``, ``.lvm`` or ``.parquet`` file).
        Never modified.
    layout : Layout
        Where each value is and its unit (see :mod:`imuchar_helpers.io.layout`).
    devices : sequence of str, optional
        Only these of the layout's devices.

    Raises
    ------
    ImucharError
        One line naming the file, the key and the fix.
    """
    path = Path(path)
    devices = tuple(devices) if devices is not None else None
    if layout.format == "csv":
        if path.is_dir():
            raise ImucharError(f"{path}: a folder, but the layout {layout.path.name} reads a CSV file; "
                               "point the run at the file, or set [layout] format = \"rosbag\" for a ROS 2 bag folder")
        run = read_run(path, layout, devices=devices)
        source = "time column" if layout.time_column is not None else "sample_rate_hz (no time column)"
        return dataclasses.replace(run, time_source=source)
    if layout.format == "rosbag":
        return read_rosbag(path, layout, devices=devices)
    if layout.format == "ulog":
        return read_ulog(path, layout, devices=devices)
    if layout.format == "parquet":
        return read_parquet(path, layout, devices=devices)
    if layout.format == "lvm":
        return read_lvm_run(path, layout, devices=devices)
    raise ImucharError(f"{layout.path}: format {layout.format!r} has no reader")  # load_layout allows only FORMATS


def read_parts(path: str | Path, layout: Layout, *, devices: Sequence[str] | None = None,
               read=None) -> RunData | RunParts:
    """``devices`` (default: all the layout's) read one clock at a time (:meth:`Layout.clock_groups`).

    One clock (every format but a bag or log whose devices name topics, or instances, of their own): the
    :class:`RunData` that :func:`read_recording` gives for ``devices``, unchanged. Several: a :class:`RunParts` of
    one record per clock, each read on its own stamps through ``read(path, layout, devices=group)`` (default
    :func:`read_recording`; the chapters pass the cache's reader, which keeps one entry per group).
    """
    read = read or read_recording
    groups = layout.clock_groups(devices)
    if len(groups) == 1:
        return read(path, layout, devices=devices)
    return RunParts(tuple(read(path, layout, devices=list(group)) for group in groups))


def read_lvm_run(path: str | Path, layout: Layout, *, devices: Sequence[str] | None = None) -> RunData:
    """A LabVIEW ``.lvm`` file through a ``format = "lvm"`` layout (columns are channel names).

    The rate is the LVM reader's choice (the time column's step, or the header Δt)
    unless ``sample_rate_hz`` overrides it; its disagreement check with the header Δt
    (more than 1 %) becomes one of the run's warnings.
    """
    path = Path(path)
    chosen = chosen_devices(path, layout, devices)
    wanted = wanted_columns(layout, chosen)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        record = read_lvm(path, fs_hz=layout.sample_rate_hz)
    repairs = [f"{path}: {w.message}".replace(f"{path}: {path.name}: ", f"{path}: ").replace(
                   "pass fs_hz to choose otherwise", f"set [layout] sample_rate_hz in {layout.path.name} to choose "
                                                     "otherwise")
               for w in caught if issubclass(w.category, ImucharWarning)]
    channels = list(record.data.columns)
    columns, names = {}, {}
    for device, sensor, axis, column, to_si in wanted:
        if isinstance(column, int):
            if column > len(channels):
                raise ImucharError(f"{path}: the layout {layout.path.name} puts {device} {sensor} {axis} in channel "
                                   f"{column}, but the file has {len(channels)} data channels ({', '.join(channels)}); "
                                   "use a channel name")
            name = channels[column - 1]
        elif column in channels:
            name = column
        else:
            hint = suggest(column, channels, cutoff=0.6, otherwise=f"its channels are {', '.join(channels)}")
            raise ImucharError(f"{path}: channel '{column}' ({device} {sensor} {axis}) is not in the file; {hint}; fix "
                               f"the layout {layout.path.name}")
        columns[(device, sensor, axis)] = record.data[name].to_numpy(dtype=float) * to_si
        names[(device, sensor, axis)] = f"channel '{name}'"
    stamp_rate = (1.0 / record.time_column_step_s if layout.sample_rate_hz is not None and record.time_column_step_s
                  else None)
    run = assemble(path, layout, record.time_s, columns, names=names, time_source=f"LVM {record.fs_source}",
                   step_name=f"LVM {record.fs_source}", repairs=repairs, order_by_time=False, stamp_rate_hz=stamp_rate,
                   unit_fixed="an LVM file's time is in s: check the file's time column, or set [layout] "
                              "sample_rate_hz")
    if layout.sample_rate_hz is None:  # the LVM reader's rate (mean or median step, or header Δt), not a recomputation
        run = dataclasses.replace(run, sample_rate_hz=float(record.fs_hz))
    return run


__all__ = ["read_recording", "read_parts", "read_lvm_run", "RunData", "RunParts"]
