"""Chapter options in the run manifest: ``[runs.allan]``, ``[runs.vibration]``, ``[runs.model]``.

A chapter's notebook parameters (beyond the run and its folders) can be set per
run in the manifest, so that ``make report`` reaches them::

    [[runs]]
    id = "bench"
    ...
    [runs.allan]                 # chapter 02_allan_variance
    taus = "octave"              # "octave", "decade", "dense" or a list of τ in s, e.g. [1, 2, 4, 8]
    robust = true                # replace isolated spikes before the Allan deviation
    publish = "slope"            # publish the slope method's readings ("model", the default: the selected model)
    fit_tau_s = [0.1, 1000.0]    # the τ range the model is fitted on, s (default: found from the data)
    sampling = "resample"        # "index" or "resample"
    filter_rate_hz = 200.0       # the rate the filter exports assume (0: the sensor's)

    [runs.vibration]             # chapters 03_sine_sweep and 04_random_vibration
    guard_s = 5.0
    excitation_low_hz = 20.0

    [runs.model]                 # chapter 05_gyro_model
    estimator = "slope"
    seed = 7

Every key is checked like the rest of the manifest: an unknown or misspelt key
is an error naming the closest valid one, a value of the wrong type or out of
range is an error naming the key and what it takes, and a table for a chapter
the run's kind does not build is an error. The build passes the values to
papermill (:func:`chapter_parameters`) and each chapter records them in its
metrics (``options``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import check_keys


@dataclass(frozen=True)
class Option:
    """One chapter option: its default (the notebook's), what it takes, and a check."""

    default: Any
    takes: str
    check: Any  # callable(value) -> normalised value, or raises ValueError


def _choice(*allowed):
    def check(value):
        if not isinstance(value, str) or value not in allowed:
            raise ValueError
        return value
    return check


def _number(low: float, *, strict: bool):
    def check(value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError
        value = float(value)
        if not math.isfinite(value) or value < low or (strict and value == low):
            raise ValueError
        return value
    return check


def _integer(low: int):
    def check(value):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError
        return int(value)
    return check


def _boolean(value):
    if not isinstance(value, bool):
        raise ValueError
    return value


def _string(value):
    if not isinstance(value, str):
        raise ValueError
    return value


def _taus(value):
    if isinstance(value, str):
        return _choice("octave", "decade", "dense")(value)
    if isinstance(value, list) and value:
        taus = [_number(0.0, strict=True)(v) for v in value]
        if any(b <= a for a, b in zip(taus, taus[1:])):
            raise ValueError
        return taus
    raise ValueError


def _tau_pair(value):
    if isinstance(value, list) and len(value) == 2:
        low, high = (_number(0.0, strict=True)(v) for v in value)
        if low < high:
            return [low, high]
    raise ValueError


def _devices(value):
    if isinstance(value, str) and value.strip():
        return value
    if isinstance(value, list) and value and all(isinstance(v, str) and v.strip() for v in value):
        return ",".join(value)  # the notebook takes names separated by commas
    raise ValueError


#: Manifest table -> (the chapters it feeds, {option: Option}). Defaults are the notebooks' parameters.
TABLES: dict[str, tuple[tuple[str, ...], dict[str, Option]]] = {
    "allan": (("02_allan_variance",), {
        "taus": Option("dense", '"octave", "decade", "dense" or an increasing list of τ in s', _taus),
        "robust": Option(False, "true or false", _boolean),
        "sampling": Option("index", '"index" or "resample"', _choice("index", "resample")),
        "filter_rate_hz": Option(0.0, "a rate in Hz ≥ 0 (0: the sensor's own rate)", _number(0.0, strict=False)),
        "publish": Option("model", '"model" or "slope"', _choice("model", "slope")),
        "fit_tau_s": Option(None, "a pair [low, high] of τ in s, 0 < low < high", _tau_pair),
    }),
    "vibration": (("03_sine_sweep", "04_random_vibration"), {
        "segmentation_device": Option("", "a device name (\"\" for the first with an accelerometer)", _string),
        "segmentation_window_s": Option(2.0, "a positive number of seconds", _number(0.0, strict=True)),
        "min_run_s": Option(30.0, "a positive number of seconds", _number(0.0, strict=True)),
        "guard_s": Option(10.0, "a number of seconds ≥ 0", _number(0.0, strict=False)),
        "running_std_window": Option(50, "an integer ≥ 2 (samples)", _integer(2)),
        "running_std_step": Option(20, "an integer ≥ 1 (samples)", _integer(1)),
        "excitation_low_hz": Option(None, "a positive frequency in Hz", _number(0.0, strict=True)),
        "excitation_high_hz": Option(None, "a positive frequency in Hz", _number(0.0, strict=True)),
    }),
    "model": (("05_gyro_model",), {
        "devices": Option("all", '"all", or device names (a list, or one string separated by commas)', _devices),
        "duration_s": Option(0.0, "a number of seconds ≥ 0 (0: the run's own length)", _number(0.0, strict=False)),
        "fs_hz": Option(0.0, "a rate in Hz ≥ 0 (0: the run's own rate)", _number(0.0, strict=False)),
        "seed": Option(2015, "an integer ≥ 0", _integer(0)),
        "estimator": Option("fit", '"fit" or "slope"', _choice("fit", "slope")),
    }),
}

#: The manifest keys of a run that hold chapter options.
OPTION_TABLES = tuple(TABLES)


def chapter_options(entry: Mapping[str, Any], chapters: tuple[str, ...], *, source: str | Path,
                    where: str) -> dict[str, dict[str, Any]]:
    """Validate a run's option tables; returns ``{table: {key: value}}`` with only the keys the manifest sets.

    Parameters
    ----------
    entry : mapping
        The run's manifest entry.
    chapters : tuple of str
        The chapters of the run's kind (a table for none of them is an error).
    source, where : str
        The manifest and the run, for the messages.
    """
    out: dict[str, dict[str, Any]] = {}
    for table, (feeds, options) in TABLES.items():
        if table not in entry:
            continue
        values = entry[table]
        if not isinstance(values, Mapping):
            raise ImucharError(f"{source}: '{table}' in {where} must be a table ([runs.{table}] under the run's "
                               "[[runs]])")
        if not any(chapter in chapters for chapter in feeds):
            raise ImucharError(
                f"{source}: {where} has a [runs.{table}] table, but its kind builds {', '.join(chapters)}, not "
                f"{' or '.join(feeds)}; remove the table or change the run's kind"
            )
        check_keys(values, options, source=source, where=f"[runs.{table}] of {where}")
        checked = {}
        for key, value in values.items():
            try:
                checked[key] = options[key].check(value)
            except ValueError:
                raise ImucharError(f"{source}: [runs.{table}] {key} = {value!r} in {where}; it takes "
                                   f"{options[key].takes}") from None
        low, high = checked.get("excitation_low_hz"), checked.get("excitation_high_hz")
        if low is not None and high is not None and low >= high:
            raise ImucharError(f"{source}: [runs.{table}] of {where} has excitation_low_hz {low:g} ≥ "
                               f"excitation_high_hz {high:g}; the low edge of the band comes first")
        out[table] = checked
    return out


def chapter_parameters(options: Mapping[str, Mapping[str, Any]], chapter: str) -> dict[str, Any]:
    """The papermill parameters ``chapter`` gets from a run's validated options (only those the manifest sets)."""
    params: dict[str, Any] = {}
    for table, (feeds, _) in TABLES.items():
        if chapter in feeds:
            params.update(options.get(table, {}))
    return params
