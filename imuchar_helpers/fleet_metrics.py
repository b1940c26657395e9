"""The fleet.json contract: a lot's statistics and verdict, versioned, typed and checked against a JSON Schema.

The fleet chapter (``notebooks/06_fleet``, :func:`imuchar_helpers.chapters.fleet.write_fleet`) writes
``OUT/lots/<slug>/fleet.json`` through the checked writer of :mod:`imuchar_helpers.io.outputs`, stamped with
:data:`FLEET_FORMAT_VERSION` (fleet.json's own version, apart from the metrics format); the front page
(:func:`imuchar_helpers.pipeline.fleet.lots_section`) reads it back through :func:`read_fleet`. Both check it
against ``imuchar_helpers/data/fleet.schema.json`` with the metrics contract's one check
(:func:`imuchar_helpers.json_contract.check_against`).

Layout of the document::

    format_version, lot, slug, units, missing, coverage, confidence, alpha
    verdict: code, sentence, outliers, worse_than_datasheet
    devices.<device>.<sensor: gyro|accel>.<axis: x|y|z>.<term key>: LotTermMetric

A file without a ``format_version`` was written before fleet.json had one: it is stale
(:class:`StaleFleetError`), and the next build rebuilds the lot's chapter.

Examples
--------
>>> try:
...     validate_fleet({"lot": "A"}, where="fleet.json")
... except StaleFleetError as exc:
...     print(str(exc).split("; ")[0])
fleet.json: no format_version: written by an older imuchar
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.json_contract import check_against, schema_validator
from imuchar_helpers.metric_records import JsonRecord
from imuchar_helpers.metrics import load_json

__all__ = ["FLEET_FORMAT_VERSION", "FLEET_SCHEMA_PATH", "FLEET_WRITE_FIX", "StaleFleetError", "ToleranceMetric",
           "LotTermMetric", "FleetVerdict", "FleetMetrics", "validate_fleet", "check_fleet_written", "read_fleet"]

#: The version of fleet.json's format (its own, apart from the metrics format). Raise it when a key changes
#: meaning or shape.
FLEET_FORMAT_VERSION = 1
#: The JSON Schema every fleet.json validates against (package data).
FLEET_SCHEMA_PATH = Path(__file__).resolve().parent / "data" / "fleet.schema.json"
_READ_FIX = "run make report again: it rebuilds the lot's chapter"
#: The fix a writer's failed check names.
FLEET_WRITE_FIX = ("not written: describe the key in imuchar_helpers/data/fleet.schema.json, or fix the fleet "
                   "chapter's writer")


class StaleFleetError(ImucharError):
    """A fleet.json of another format (an older build's): not shown, rebuilt by the next build."""


def validate_fleet(document: Any, *, where: str = "fleet.json", fix: str = _READ_FIX) -> None:
    """Check ``document`` against the fleet schema; one ImucharError line naming the first bad key.

    Raises
    ------
    StaleFleetError
        On a missing or different ``format_version``.
    ImucharError
        On any key or value the schema rejects (``fix`` says what to do).
    """
    version = document.get("format_version") if isinstance(document, Mapping) else None
    if version is None:
        raise StaleFleetError(f"{where}: no format_version: written by an older imuchar; the next make report "
                              "rebuilds the lot's chapter")
    if version != FLEET_FORMAT_VERSION:
        raise StaleFleetError(f"{where}: format_version {version!r}, but this imuchar reads fleet format "
                              f"{FLEET_FORMAT_VERSION}; {_READ_FIX}")
    check_against(document, schema_validator(FLEET_SCHEMA_PATH), where=where, fix=fix)


def check_fleet_written(document: Any, *, where: str) -> None:
    """:func:`validate_fleet` a fleet.json about to be written: a bad key is the writer's, and nothing is written."""
    validate_fleet(document, where=where, fix=FLEET_WRITE_FIX)


def _optional(cls):
    return lambda obj: None if obj is None else cls.from_json(obj)


@dataclass(frozen=True)
class ToleranceMetric(JsonRecord):
    """A term's two-sided tolerance interval across the lot: its limits, factor k, units used and k's method."""

    lower: float | None = None
    upper: float | None = None
    k_factor: float | None = None
    n: int | None = None
    method: str | None = None


@dataclass(frozen=True)
class LotTermMetric(JsonRecord):
    """One term of one sensor axis across the lot (:class:`imuchar_helpers.analysis.fleet.LotTerm` as written).

    ``values`` maps every unit to its value (None where it has none); ``outliers`` are the units the screen
    named, ``outside_tolerance`` those outside :attr:`tolerance_interval` (None with too few units).
    """

    values: Mapping[str, float | None] = field(default_factory=dict)
    median: float | None = None
    robust_sd: float | None = None
    robust_sd_log: float | None = None
    scale: str | None = None
    screen_threshold: float | None = None
    outliers: tuple[str, ...] = ()
    outside_tolerance: tuple[str, ...] = ()
    tolerance_interval: ToleranceMetric | None = None
    _parsers = {"tolerance_interval": _optional(ToleranceMetric)}


@dataclass(frozen=True)
class FleetVerdict(JsonRecord):
    """The lot's verdict: its code (fail, review, not shown, pass, ...), the sentence, the units it names."""

    code: str | None = None
    sentence: str = ""
    outliers: tuple[str, ...] = ()
    worse_than_datasheet: tuple[str, ...] = ()


def _devices(obj: Mapping) -> dict:
    return {device: {sensor: {axis: {key: LotTermMetric.from_json(term) for key, term in terms.items()}
                              for axis, terms in axes.items()} for sensor, axes in sensors.items()}
            for device, sensors in obj.items()}


@dataclass(frozen=True)
class FleetMetrics(JsonRecord):
    """A lot's fleet.json, typed. Build one with :func:`read_fleet` or :meth:`from_document`."""

    format_version: int = FLEET_FORMAT_VERSION
    lot: str = ""
    slug: str = ""
    units: tuple[str, ...] = ()
    missing: tuple[str, ...] = ()
    coverage: float | None = None
    confidence: float | None = None
    alpha: float | None = None
    verdict: FleetVerdict = field(default_factory=FleetVerdict)
    #: ``{device: {sensor: {axis: {term key: LotTermMetric}}}}``
    devices: Mapping = field(default_factory=dict)
    _parsers = {"verdict": FleetVerdict.from_json, "devices": _devices}

    @classmethod
    def from_document(cls, document: Any, *, where: str = "fleet.json") -> FleetMetrics:
        """Validate ``document`` (see :func:`validate_fleet`) and type it."""
        validate_fleet(document, where=where)
        return cls.from_json(document)

    def term(self, device: str, sensor: str, axis: str, key: str) -> LotTermMetric | None:
        """One term across the lot, or None when the lot has no such term."""
        return self.devices.get(device, {}).get(sensor, {}).get(axis, {}).get(key)


def read_fleet(path: str | Path) -> FleetMetrics:
    """Read, check and type a lot's fleet.json.

    Raises
    ------
    StaleFleetError
        When it was written in another format (an older build's).
    ImucharError
        When it cannot be read, is not JSON or breaks the schema: one line naming the file.
    """
    return FleetMetrics.from_document(load_json(path, fix=_READ_FIX), where=str(Path(path)))
