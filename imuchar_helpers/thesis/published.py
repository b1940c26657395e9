"""The thesis's published values, as data.

These are the numbers printed in Young (2015), typed in once in
``imuchar_helpers/thesis/data/published.toml``. They are never inputs to an
analysis; the SYNTHETIC replica generator is calibrated to them, and the
thesis's chapter sections and front-page section compare with them.
"""

from __future__ import annotations

import tomllib
from functools import cache
from pathlib import Path

import numpy as np

PUBLISHED_PATH = Path(__file__).resolve().parent / "data" / "published.toml"
#: The devices of the thesis's tables, in their order.
DEVICES = ("epson", "sbg")
#: Their colours in every figure (:func:`imuchar_helpers.plugins.device_colors`).
DEVICE_COLORS = {"epson": "#1f77b4", "sbg": "#d62728"}


@cache
def published() -> dict:
    """All published values, as parsed from the TOML file."""
    with PUBLISHED_PATH.open("rb") as handle:
        return tomllib.load(handle)


def vibration_table(table: str, device: str, quantity: str) -> np.ndarray:
    """Published Table 3 (``"table3"``, sine) or 4 (``"table4"``, random): a 3 × 4 array, deg/s,
    axes × (runs, quiescent).
    """
    return np.asarray(published()[table][device][quantity], dtype=float)


def replica_white_arw_deg_rt_hr() -> dict[str, float]:
    """The white rate noise (ARW, deg/√h) the SYNTHETIC replica gives a device directly, per device.

    The replica (``imuchar_helpers.thesis.replica``) builds the SBG's white rate
    noise at its Table 2 datasheet ARW and fills the rest of its std with
    white angle noise, so a noise model must give that ARW back; the Epson's
    white noise is scaled to Table 1's std instead and has no such value.
    """
    return {"sbg": float(published()["table2"]["sbg"]["datasheet_arw_deg_rt_hr"])}
