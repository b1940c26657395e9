"""The record every reader returns (:class:`RunData`) and the one rule for its rate (:func:`sample_rate`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.units import SI_UNITS


@dataclass(frozen=True)
class RunData:
    """One run's samples, in deg/s (gyros) and m/s² (accelerometers).

    Attributes
    ----------
    source : Path
        The CSV it was read from.
    time_s : numpy.ndarray
        Sample times, s, from the start of the file's clock (not shifted to zero).
    channels : pandas.DataFrame
        One column per (device, sensor, axis), a three-level column index, holding
        only the axes the layout maps (one to three per sensor, in x, y, z order).
        Gyros in deg/s, accelerometers in m/s².
    sample_rate_hz : float
        The layout's override if given, else 1 / mean time step.
    rate_source : str
        "layout override" or "mean time step".
    warnings : tuple of str
        Repairs made while reading (one line each).
    sha256 : str or None
        Hex SHA-256 of the file's bytes, hashed while they were parsed.
    time_source : str
        Which clock ``time_s`` is ("time column", "header stamp", "receive time", ...).
    clocks : dict of str to numpy.ndarray
        Other clocks of the same samples, s, in the same order (a bag's receive time
        beside its header stamps), for the timing diagnostics; empty for a CSV.
    """

    source: Path
    time_s: np.ndarray
    channels: pd.DataFrame
    sample_rate_hz: float
    rate_source: str
    warnings: tuple[str, ...] = field(default=())
    sha256: str | None = None
    time_source: str = "time column"
    clocks: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def devices(self) -> tuple[str, ...]:
        """The run's devices, in column order."""
        return tuple(dict.fromkeys(self.channels.columns.get_level_values(0)))

    def sensors(self, device: str) -> tuple[str, ...]:
        """The sensors of ``device`` that the run carries, in column order."""
        return tuple(dict.fromkeys(self.channels[device].columns.get_level_values(0)))

    def axes(self, device: str, sensor: str) -> tuple[str, ...]:
        """The axes of ``device``'s ``sensor`` that the run carries, x, y, z first (e.g. ``("x", "y", "z")`` or
        ``("z",)``).

        The columns are in that order whatever the layout's (:func:`imuchar_helpers.io.layout.load_layout` sorts them).
        """
        return tuple(self.channels[device][sensor].columns)

    def values(self, device: str, sensor: str) -> np.ndarray:
        """An (n, k) array of ``device``'s ``sensor``, one column per axis of :meth:`axes` (x, y, z order), in deg/s
        or m/s².
        """
        return self.channels[device][sensor].to_numpy()

    @staticmethod
    def unit(sensor: str) -> str:
        """The SI unit of ``sensor``'s channels."""
        return SI_UNITS[sensor]

    @property
    def parts(self) -> tuple[RunData, ...]:
        """The run's clocks, one record each: ``(self,)``, every device on this one time base (a run whose devices
        are on several clocks is a :class:`imuchar_helpers.io.records.RunParts`).
        """
        return (self,)

    def data_for(self, device: str) -> RunData:
        """The record on ``device``'s own clock: this one (see :attr:`parts`)."""
        return self

    def __len__(self) -> int:
        return self.time_s.size


#: The rate source of a run whose layout states its rate (``[layout] sample_rate_hz``).
RATE_OVERRIDE = "layout override"



def sample_rate(
    layout: Layout, n: int, first_s: float, last_s: float, *, source, step_name: str = "mean time step"
) -> tuple[float, str]:
    """A run's rate and its source: the layout's ``sample_rate_hz`` (:data:`RATE_OVERRIDE`), else (n − 1)/span of
    its times.

    Every reader (CSV, cache, bags, logs, tables) sets :attr:`RunData.sample_rate_hz` through this.

    Parameters
    ----------
    n : int
        The number of samples.
    first_s, last_s : float
        The first and last sample times, s.
    step_name : str
        The rate's source when it comes from the times ("mean time step", "mean header-stamp step").

    Raises
    ------
    ImucharError
        No override, and fewer than two samples with distinct times.
    """
    if layout.sample_rate_hz is not None:
        return float(layout.sample_rate_hz), RATE_OVERRIDE
    span = float(last_s - first_s) if n > 1 else 0.0
    if span <= 0:
        raise ImucharError(f"{source}: only {n} sample(s) with distinct times; a run needs at least two samples")
    return (n - 1) / span, step_name
