"""The metrics contract: what a run's ``metrics.json`` holds, versioned, typed and checked against a JSON Schema.

Every chapter writes plain JSON through :class:`~imuchar_helpers.io.outputs.ChapterOutputs`
(``metrics/<chapter>.json``, stamped with :data:`FORMAT_VERSION`); the build merges
them into ``metrics.json`` (:func:`imuchar_helpers.pipeline.report.merge_metrics`).
Both writes are checked first (:func:`check_written`): a key or value the schema
does not allow is one ImucharError line naming the file and the key, and nothing is
written. Every reader goes through this module: :func:`read_metrics` or
:meth:`RunMetrics.from_json` check the format version, validate the document against
``imuchar_helpers/data/metrics.schema.json`` and return frozen records (the smaller
ones in :mod:`imuchar_helpers.metric_records`), parsed once, so no module walks the
nested dicts by hand. The one check (:func:`~imuchar_helpers.json_contract.check_against`) also serves fleet.json's
contract (:mod:`imuchar_helpers.fleet_metrics`).

Layout of the document (optional parts in brackets)::

    format_version, run_id, title, kind, synthetic, source, chapters, provenance
    [timing] [sample_rate_hz] [input_warnings] [spikes]
    [devices.<device>.<sensor: gyro|accel>.<axis: x|y|z>]   one to three axes
        bias_deg_s | bias_m_s2, std_deg_s | std_m_s2, spikes,
        <term key>: Term ...                  (the published noise terms, imuchar_helpers.terms)
        [fit.<term key>] [slope.<term key>]   (the other estimators' terms)
        [noise_model] [resolution] [overbound] (the selected noise model, issue 10: NoiseModelMetric,
                                              ResolutionMetric, OverboundMetric)
        [disagreements]                       (where the estimators disagree, in words)
    [allan] [segments] [segmentation] [nyquist_hz] [vibration] [sensitivity]
    [model] [clocks] [clock_parts] [still] [a plug-in's keys]

A new key is added in three places: the writer, the schema and, when a reader
needs it, a field here; ``tests/test_metrics.py`` validates every built
``metrics.json`` and fails on a key the schema does not describe.

Examples
--------
>>> term = Term.from_json({"value": 0.157, "lower": 0.156, "upper": 0.158,
...                        "unit": "deg/√h", "method": "slope", "reason": None})
>>> term.resolved, term.to_json()["unit"]
(True, 'deg/√h')
>>> Term.from_json({"value": None, "upper": 17.4, "reason": "no +½ region"}).resolved
False
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.json_contract import check_against, skip_iri_grammar
from imuchar_helpers.metric_records import (
    AllanSettings,
    CandidateMetric,
    FitQuality,
    GaussMarkovMetric,
    JsonRecord,
    PeriodicLineMetric,
    PublishedMetric,
    ResolutionMetric,
    Segment,
    Sensitivity,
    TrustMetric,
    VibrationStat,
    records_of,
)
from imuchar_helpers.plugins import metrics_schemas
from imuchar_helpers.terms import Term, TermSet

#: The version of the metrics format, written into every metrics file. Raise it when a
#: key changes meaning or shape (adding an optional key does not need a new version).
FORMAT_VERSION = 2
#: The JSON Schema every metrics file validates against (package data).
SCHEMA_PATH = Path(__file__).resolve().parent / "data" / "metrics.schema.json"
#: The per-axis bias and std keys of each sensor (the readers' units: deg/s and m/s²).
BIAS_KEYS = {"gyro": "bias_deg_s", "accel": "bias_m_s2"}
STD_KEYS = {"gyro": "std_deg_s", "accel": "std_m_s2"}
#: Per-axis keys that are not noise terms; every other object on an axis is a :class:`~imuchar_helpers.terms.Term`.
_AXIS_FIELDS = ("spikes", "disagreements", "fit", "slope", "noise_model", "resolution", "overbound")
_FIX = "rebuild the run (make report); a new key is described in imuchar_helpers/data/metrics.schema.json"
#: The fix a writer's failed check names: the writer's key or value is not in the contract.
WRITE_FIX = ("not written: describe the key in imuchar_helpers/data/metrics.schema.json (and in metrics.py if it is "
             "read), or fix the chapter's writer")


@lru_cache(maxsize=1)
def schema() -> dict:
    """The metrics JSON Schema (draft 2020-12), parsed once, with the keys the plug-ins declare (plugins.py)."""
    document = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    document["properties"].update(metrics_schemas())
    return document


@lru_cache(maxsize=2)
def _validator(partial: bool):
    skip_iri_grammar()
    import jsonschema

    document = copy.deepcopy(schema())
    if partial:  # a chapter's own file, or a reader's excerpt: the merge adds the run's identity
        document["required"] = ["format_version"]
        document["properties"]["source"].pop("required", None)  # a chapter may note only the sha256 it read
    return jsonschema.Draft202012Validator(document)


def validate(document: Any, *, where: str = "metrics.json", partial: bool = False, fix: str = _FIX) -> None:
    """Check ``document`` against the schema; raise one ImucharError line naming the first bad key.

    Parameters
    ----------
    document : object
        A parsed metrics file.
    where : str
        What to call the document in the message (usually its path).
    partial : bool
        True for a chapter's own file (``metrics/<chapter>.json``): the run's
        identity (``run_id``, ``source``, ...) is added only by the merge.
    fix : str
        What the message tells the reader to do (a writer's check says :data:`WRITE_FIX`).

    Raises
    ------
    ImucharError
        On a missing or different ``format_version`` or any key or value the schema rejects.

    Examples
    --------
    >>> validate({"format_version": FORMAT_VERSION, "devices": {"imu": {"gyro": {"x": {"bias_deg_s": 0.1}}}}},
    ...          partial=True)
    >>> validate({"format_version": FORMAT_VERSION, "devices": {"imu": {"gyro": {"w": {}}}}},
    ...          partial=True)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    imuchar_helpers.errors.ImucharError: metrics.json: at ['devices']['imu']['gyro']: 'w' does not match ...; rebuild...
    """
    version = document.get("format_version") if isinstance(document, Mapping) else None
    if version != FORMAT_VERSION:
        found = "no format_version" if version is None else f"format_version {version!r}"
        raise ImucharError(f"{where}: {found}, but this imuchar reads format {FORMAT_VERSION}; rebuild the run (make "
                           "report)")
    check_against(document, _validator(partial), where=where, fix=fix)


def check_written(document: Any, *, where: str, partial: bool = False) -> None:
    """:func:`validate` a metrics document about to be written (a chapter's file, or the merged ``metrics.json``).

    A key or value the schema does not allow is the writer's mistake, never the data's: the one line names the
    file, the key and :data:`WRITE_FIX`, and nothing is written.
    """
    validate(document, where=where, partial=partial, fix=WRITE_FIX)


def load_json(path: str | Path, *, fix: str = _FIX) -> Any:
    """A report file's parsed JSON (NaN refused); one ImucharError line naming the file when it cannot be read or
    parsed (``fix`` says what to do about a file that is not JSON).
    """
    path = Path(path)

    def no_nan(constant):
        raise ValueError(f"{constant} is not JSON")

    try:
        return json.loads(path.read_text(encoding="utf-8"), parse_constant=no_nan)
    except OSError as exc:
        raise ImucharError(f"{path}: cannot be read ({exc.strerror or exc}); check the report folder's "
                           "permissions") from None
    except ValueError as exc:  # also UnicodeDecodeError and json.JSONDecodeError
        raise ImucharError(f"{path}: not valid JSON ({exc}); {fix}") from None


def read_metrics(path: str | Path, *, partial: bool = False) -> RunMetrics:
    """Read, check and type a metrics file (``metrics.json``, or with ``partial`` a chapter's
    ``metrics/<chapter>.json``).
    """
    return RunMetrics.from_json(load_json(path), where=str(Path(path)), partial=partial)


# --------------------------------------------------------------------------- records


def _known(cls, obj: Mapping) -> dict:
    """The entries of ``obj`` that are fields of ``cls`` (the schema has already checked their types)."""
    names = {f.name for f in fields(cls)}
    return {k: v for k, v in obj.items() if k in names}


def _dropping_none(obj: Mapping) -> dict:
    return {k: v for k, v in obj.items() if v is not None}


def _terms(obj: Mapping | None) -> TermSet:
    return TermSet.from_json(obj)


@dataclass(frozen=True)
class NoiseModelMetric(JsonRecord):
    """The selected noise model of one axis (issue 10): its terms, Gauss-Markov processes, fit quality and the choice.

    ``terms`` are keyed by IEEE 952 symbol (Q, N, B, K, R); ``output_filter`` holds the Gauss-Markov terms
    folded into N (at or below the fitted range's first τ); ``tau_range_s`` is the fitted range, s; ``distrust``
    the terms not to trust when the model does not fit (the chapter's words).
    """

    terms: Mapping[str, Term] = field(default_factory=dict)
    gauss_markov: tuple[GaussMarkovMetric, ...] = ()
    output_filter: tuple[GaussMarkovMetric, ...] = ()
    periodic_lines: tuple[PeriodicLineMetric, ...] = ()
    fit_quality: FitQuality | None = None
    candidates: tuple[CandidateMetric, ...] = ()
    selected_by: str | None = None
    tau_range_s: tuple | None = None
    trust: TrustMetric | None = None
    published: PublishedMetric | None = None
    distrust: tuple[str, ...] = ()
    _parsers = {"terms": _terms, "gauss_markov": records_of(GaussMarkovMetric),
                "output_filter": records_of(GaussMarkovMetric), "periodic_lines": records_of(PeriodicLineMetric),
                "fit_quality": FitQuality.from_json,
                "candidates": records_of(CandidateMetric), "trust": TrustMetric.from_json,
                "published": PublishedMetric.from_json}

    @property
    def adequate(self) -> bool | None:
        """Whether the model fits the measured curve (None when no fit quality was written)."""
        return None if self.fit_quality is None else self.fit_quality.adequate

    @property
    def trust_level(self) -> str | None:
        """"fits", "approximate" or "misfit" (how far the model follows the curve); None in older files."""
        return None if self.trust is None else self.trust.level

    @property
    def published_source(self) -> str:
        """"model" or "slope": what the axis's legacy keys publish ("model" in older files)."""
        return (None if self.published is None else self.published.source) or "model"

    @property
    def distrusted(self) -> bool:
        """True where no candidate follows the curve: read the published terms as the slope method's, no verdict."""
        return self.trust_level == "misfit"


@dataclass(frozen=True)
class OverboundMetric(JsonRecord):
    """A conservative model whose ADEV bounds the measured curve: its terms, inflation factors and tightness."""

    terms: Mapping[str, Term] = field(default_factory=dict)
    gauss_markov: tuple[GaussMarkovMetric, ...] = ()
    inflation: Mapping[str, float | None] = field(default_factory=dict)
    tightness: float | None = None
    tau_range_s: tuple | None = None
    confidence: float | None = None
    _parsers = {"terms": _terms, "gauss_markov": records_of(GaussMarkovMetric)}


@dataclass(frozen=True)
class AxisMetrics:
    """Everything measured on one axis of one sensor.

    ``bias`` and ``std`` are in the readers' unit of the sensor (deg/s for a
    gyro, m/s² for an accelerometer; keys ``bias_deg_s``/``bias_m_s2``);
    ``terms`` are the published noise terms by metrics key, ``fit`` and
    ``slope`` the other estimators' terms.
    """

    sensor: str
    bias: float | None = None
    std: float | None = None
    terms: Mapping[str, Term] = field(default_factory=dict)
    fit: Mapping[str, Term] = field(default_factory=dict)
    slope: Mapping[str, Term] = field(default_factory=dict)
    spikes: int | None = None
    disagreements: tuple[str, ...] | None = None
    noise_model: NoiseModelMetric | None = None
    resolution: ResolutionMetric | None = None
    overbound: OverboundMetric | None = None

    def term(self, key: str) -> Term | None:
        """The published term ``key`` (e.g. ``"arw_deg_rt_hr"``), or None when no chapter wrote it."""
        return self.terms.get(key)

    @classmethod
    def from_json(cls, sensor: str, obj: Mapping) -> AxisMetrics:
        """The metrics of one axis of ``sensor`` from its JSON object."""
        skip = {BIAS_KEYS[sensor], STD_KEYS[sensor], *_AXIS_FIELDS}
        model, resolution, bound = obj.get("noise_model"), obj.get("resolution"), obj.get("overbound")
        return cls(sensor=sensor, bias=obj.get(BIAS_KEYS[sensor]), std=obj.get(STD_KEYS[sensor]),
                   terms=_terms({k: v for k, v in obj.items() if k not in skip}), fit=_terms(obj.get("fit")),
                   slope=_terms(obj.get("slope")), spikes=obj.get("spikes"),
                   disagreements=None if "disagreements" not in obj else tuple(obj["disagreements"]),
                   noise_model=None if model is None else NoiseModelMetric.from_json(model),
                   resolution=None if resolution is None else ResolutionMetric.from_json(resolution),
                   overbound=None if bound is None else OverboundMetric.from_json(bound))

    def to_json(self) -> dict:
        """The JSON object of the axis metrics, unset entries left out."""
        out = {BIAS_KEYS[self.sensor]: self.bias, STD_KEYS[self.sensor]: self.std, "spikes": self.spikes,
               "disagreements": None if self.disagreements is None else list(self.disagreements)}
        for name in ("noise_model", "resolution", "overbound"):
            out[name] = None if getattr(self, name) is None else getattr(self, name).to_json()
        for name in ("fit", "slope"):
            if getattr(self, name):
                out[name] = {k: t.to_json() for k, t in getattr(self, name).items()}
        return _dropping_none(out) | {k: t.to_json() for k, t in self.terms.items()}


#: ``{device: {sensor: {axis: AxisMetrics}}}``
Devices = Mapping[str, Mapping[str, Mapping[str, AxisMetrics]]]


@dataclass(frozen=True)
class RunMetrics:
    """A run's metrics, typed. Build one with :meth:`from_json` or :func:`read_metrics`.

    Identity and provenance (``run_id``, ``title``, ``kind``, ``synthetic``,
    ``source``, ``chapters``, ``provenance``) are None in a chapter's own file.
    Chapter payloads whose inner shape is the chapter's own business
    (``segmentation``, ``model``, ``spikes``, and the plug-ins' keys in ``plugin_metrics``) are kept
    as the plain JSON the chapter wrote; the Allan chapter's settings are
    :class:`~imuchar_helpers.metric_records.AllanSettings`.
    """

    format_version: int
    run_id: str | None = None
    title: str | None = None
    kind: str | None = None
    synthetic: bool | None = None
    source: Mapping | None = None
    chapters: Mapping[str, str] = field(default_factory=dict)
    provenance: Mapping | None = None
    timing: Mapping | None = None
    sample_rate_hz: float | None = None
    input_warnings: tuple[str, ...] = ()
    spikes: Mapping | None = None
    devices: Devices = field(default_factory=dict)
    allan: AllanSettings | None = None
    segments: tuple[Segment, ...] = ()
    segmentation: Mapping | None = None
    nyquist_hz: float | None = None
    vibration: Mapping[str, Mapping[str, Mapping[str, Mapping[str, VibrationStat]]]] = field(default_factory=dict)
    sensitivity: Mapping[str, Mapping[str, Sensitivity]] = field(default_factory=dict)
    model: Mapping | None = None
    clocks: Mapping | None = None
    #: A run whose devices are on several clocks: per clock, its devices, rate and timing (chapter 1).
    clock_parts: tuple | list | None = None
    #: A static run's still part: its mode, the spans used and the still detector's evidence (chapters/still.py).
    still: Mapping | None = None
    #: Per chapter, the options it ran with and those the manifest set (``{"values": ..., "from_manifest": [...]}``).
    options: Mapping | None = None
    #: The top-level keys a plug-in declares (:func:`imuchar_helpers.plugins.metrics_schemas`), as written.
    plugin_metrics: Mapping[str, Any] = field(default_factory=dict)
    #: The top-level keys the document had (so :meth:`to_json` gives back an empty ``sensitivity`` it read).
    present: frozenset = field(default=frozenset(), repr=False, compare=False)

    @classmethod
    def from_json(cls, document: Any, *, where: str = "metrics.json", partial: bool = False) -> RunMetrics:
        """Validate ``document`` (see :func:`validate`) and type it."""
        validate(document, where=where, partial=partial)
        own = metrics_schemas()
        typed = ("devices", "segments", "vibration", "sensitivity", "input_warnings", "allan")
        plain = {k: v for k, v in document.items() if k not in typed and k not in own}
        devices = {device: {sensor: {axis: AxisMetrics.from_json(sensor, entry) for axis, entry in axes.items()}
                            for sensor, axes in sensors.items()}
                   for device, sensors in document.get("devices", {}).items()}
        vibration = {level: {device: {sensor: {axis: VibrationStat(**_known(VibrationStat, stat)) for axis,
                                               stat in axes.items()}
                                      for sensor, axes in sensors.items()} for device, sensors in by_device.items()}
                     for level, by_device in document.get("vibration", {}).items()}
        sensitivity = {device: {axis: Sensitivity(**_tuples(_known(Sensitivity, entry))) for axis,
                                entry in axes.items()}
                       for device, axes in document.get("sensitivity", {}).items()}
        allan = document.get("allan")
        return cls(**plain, devices=devices, vibration=vibration, sensitivity=sensitivity,
                   allan=None if allan is None else AllanSettings.from_json(allan),
                   segments=tuple(Segment(**s) for s in document.get("segments", ())),
                   input_warnings=tuple(document.get("input_warnings", ())), present=frozenset(document),
                   plugin_metrics={k: v for k, v in document.items() if k in own})

    @classmethod
    def empty(cls) -> RunMetrics:
        """The metrics of a run nothing has been measured for yet (not built)."""
        return cls(format_version=FORMAT_VERSION)

    @classmethod
    def excerpt(cls, document: Mapping, *, where: str = "metrics") -> RunMetrics:
        """Type a dict this process built (e.g. one device's terms):
        validated like a chapter's file, no version needed.
        """
        if isinstance(document, Mapping) and "format_version" not in document:
            document = {"format_version": FORMAT_VERSION, **document}
        return cls.from_json(document, where=where, partial=True)

    def to_json(self) -> dict:
        """The plain JSON document (what :meth:`from_json` read, for every key the schema describes)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("present", "plugin_metrics")}
        out |= self.plugin_metrics
        out["devices"] = {device: {sensor: {axis: a.to_json() for axis, a in axes.items()} for sensor,
                                   axes in sensors.items()}
                          for device, sensors in self.devices.items()}
        out["segments"] = [_record_json(s) for s in self.segments]
        out["vibration"] = {level: {device: {sensor: {axis: _record_json(s) for axis, s in axes.items()}
                                             for sensor, axes in sensors.items()}
                                    for device, sensors in by_device.items()}
                            for level, by_device in self.vibration.items()}
        out["sensitivity"] = {device: {axis: _record_json(s) for axis, s in axes.items()} for device,
                              axes in self.sensitivity.items()}
        out["input_warnings"] = list(self.input_warnings)
        out["allan"] = None if self.allan is None else self.allan.to_json()
        return {k: v for k, v in out.items() if k in self.present or (v is not None and v != [] and v != {})}

    @property
    def source_sha256(self) -> str | None:
        """The sha256 of the bytes the chapters analysed (``source.sha256``), None when not written."""
        return self.source.get("sha256") if isinstance(self.source, Mapping) else None

    def chapter_status(self, chapter: str) -> str | None:
        """The merged status of ``chapter`` ("ok", "stale", "failed", ...), None when the run does not list it."""
        return self.chapters.get(chapter)

    def axis(self, device: str, sensor: str, axis: str) -> AxisMetrics | None:
        """The record of one axis, or None when no chapter measured it."""
        return self.devices.get(device, {}).get(sensor, {}).get(axis)

    def axes_of(self, device: str, sensor: str) -> Mapping[str, AxisMetrics]:
        """``{axis: AxisMetrics}`` of one sensor, empty when no chapter measured it."""
        return self.devices.get(device, {}).get(sensor, {})

    def vibration_stats(self, level: str, device: str, sensor: str) -> Mapping[str, VibrationStat]:
        """``{axis: VibrationStat}`` of one sensor over one level (or ``"quiescent"``), empty when not measured."""
        return self.vibration.get(level, {}).get(device, {}).get(sensor, {})

    def vibration_stat(self, level: str, device: str, sensor: str, axis: str) -> VibrationStat | None:
        """One channel's statistics over one level (or ``"quiescent"``), or None when not measured."""
        return self.vibration_stats(level, device, sensor).get(axis)

    def sensor(self, device: str, sensor: str, *, where: str = "metrics") -> Mapping[str, AxisMetrics]:
        """``{axis: AxisMetrics}`` of one sensor; an ImucharError naming what is there when it is absent."""
        try:
            return self.devices[device][sensor]
        except KeyError:
            present = ", ".join(self.devices) or "none"
            raise ImucharError(f"{where}: no devices.{device}.{sensor}; devices present: {present}") from None


def _tuples(obj: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in obj.items()}


def _record_json(record) -> dict:
    out = {}
    for f in fields(record):
        value = getattr(record, f.name)
        if value is not None and value != ():
            out[f.name] = list(value) if isinstance(value, tuple) else value
    return out
