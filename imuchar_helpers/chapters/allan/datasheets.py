"""The run's datasheets, read once for the Allan chapter (its comparison table, summary and exports)."""

from __future__ import annotations

from collections.abc import Mapping
from os import PathLike

from imuchar_helpers.io.datasheets import Datasheet, load_datasheet


def load_datasheets(paths: Mapping[str, str | PathLike]) -> dict[str, Datasheet]:
    """``{device: Datasheet}`` for the manifest's ``datasheets = { device = "path.toml" }`` of a run, in its order.

    Raises
    ------
    ImucharError
        When a datasheet cannot be read (:func:`imuchar_helpers.io.datasheets.load_datasheet`).
    """
    return {device: load_datasheet(path) for device, path in paths.items()}
