"""The metrics contract: what a run's ``metrics.json`` holds, versioned, typed and checked against a JSON Schema.

Every chapter writes plain JSON through :class:`~imuchar_helpers.io.outputs.ChapterOutputs`
(``metrics/<chapter>.json``, stamped with :data:`FORMAT_VERSION`); the build merges
them into ``metrics.json`` (:func:`imuchar_helpers.pipeline.report.merge_metrics`).
Every reader goes through this module: :func:`read_metrics` or :meth:`RunMetrics.from_json`
check the format version, validate the document against
``imuchar_helpers/data/metrics.schema.json`` and return frozen records, so no
module walks the nested dicts by hand.

Layout of the document (optional parts in brackets)::

    format_version, run_id, title, kind, synthetic, source, chapters, provenance
    [timing] [sample_rate_hz] [input_warnings] [spikes]
    [devices.<device>.<sensor: gyro|accel>.<axis: x|y|z>]   one to three axes
        bias_deg_s | bias_m_s2, std_deg_s | std_m_s2, spikes,
        <term key>: Term ...                  (the published noise terms, imuchar_helpers.terms)
        [fit.<term key>] [slope.<term key>]   (the other estimators' terms)
        [noise_model] [resolution] [overbound] (the selected noise model, issue 10)
        [disagreements]                       (where the estimators disagree, in words)
    [allan] [segments] [segmentation] [nyquist_hz] [vibration] [sensitivity]
    [model] [thesis_replication] [clocks] [still]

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
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError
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


@lru_cache(maxsize=1)
def schema() -> dict:
    """The metrics JSON Schema (draft 2020-12), parsed once."""
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


@lru_cache(maxsize=2)
def _validator(partial: bool):
    import jsonschema

    document = copy.deepcopy(schema())
    if partial:  # a chapter's own file, or a reader's excerpt: the merge adds the run's identity
        document["required"] = ["format_version"]
        document["properties"]["source"].pop("required", None)  # a chapter may note only the sha256 it read
    return jsonschema.Draft202012Validator(document)


def validate(document: Any, *, where: str = "metrics.json", partial: bool = False) -> None:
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

    Raises
    ------
    ImucharError
        On a missing or different ``format_version`` or any key or value the schema rejects.

    Examples
    --------
    >>> validate({"format_version": FORMAT_VERSION, "devices": {"imu": {"gyro": {"x": {"bias_deg_s": 0.1}}}}}, partial=True)
    >>> validate({"format_version": FORMAT_VERSION, "devices": {"imu": {"gyro": {"w": {}}}}}, partial=True)
    Traceback (most recent call last):
    ...
    imuchar_helpers.errors.ImucharError: metrics.json: at ['devices']['imu']['gyro']: 'w' does not match '^[xyz]$'; rebuild the run (make report); a new key is described in imuchar_helpers/data/metrics.schema.json
    """
    version = document.get("format_version") if isinstance(document, Mapping) else None
    if version != FORMAT_VERSION:
        found = "no format_version" if version is None else f"format_version {version!r}"
        raise ImucharError(f"{where}: {found}, but this imuchar reads format {FORMAT_VERSION}; rebuild the run (make report)")
    import jsonschema

    error = jsonschema.exceptions.best_match(_validator(partial).iter_errors(document))
    if error is not None:
        raise ImucharError(f"{where}: at {_subscripts(error.absolute_path)}: {error.message}; {_FIX}")
    bad = _non_finite(document)
    if bad is not None:
        raise ImucharError(f"{where}: at {_subscripts(bad)}: a NaN or infinite number; write null for a missing value")


def _subscripts(path) -> str:
    """``['devices']['epson']['gyro']`` (unambiguous with keys such as "1/8 g_rms"), or "the top level"."""
    return "".join(f"[{p!r}]" for p in path) or "the top level"


def _non_finite(value, path=()):
    """The path of the first NaN or infinity in a parsed document, or None."""
    if isinstance(value, float):
        return None if math.isfinite(value) else path
    items = value.items() if isinstance(value, Mapping) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = _non_finite(item, (*path, key))
        if found is not None:
            return found
    return None


def read_metrics(path: str | Path, *, partial: bool = False) -> RunMetrics:
    """Read, check and type a metrics file (``metrics.json``, or with ``partial`` a chapter's ``metrics/<chapter>.json``)."""
    path = Path(path)

    def no_nan(constant):
        raise ValueError(f"{constant} is not JSON")

    try:
        document = json.loads(path.read_text(encoding="utf-8"), parse_constant=no_nan)
    except OSError as exc:
        raise ImucharError(f"{path}: cannot be read ({exc.strerror or exc}); check the report folder's permissions") from None
    except ValueError as exc:  # also UnicodeDecodeError and json.JSONDecodeError
        raise ImucharError(f"{path}: not valid JSON ({exc}); {_FIX}") from None
    return RunMetrics.from_json(document, where=str(path), partial=partial)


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
class NoiseModelMetric:
    """The selected noise model of one axis (issue 10): its terms, Gauss-Markov processes, fit quality and the choice.

    ``terms`` are keyed by IEEE 952 symbol (Q, N, B, K, R); ``gauss_markov``,
    ``fit_quality`` and ``candidates`` are kept as written (see the schema).
    """

    terms: Mapping[str, Term]
    gauss_markov: tuple = ()
    fit_quality: Mapping | None = None
    candidates: tuple = ()
    selected_by: str | None = None
    extra: Mapping = field(default_factory=dict)

    @property
    def adequate(self) -> bool | None:
        """Whether the model fits the measured curve (None when no fit quality was written)."""
        return None if self.fit_quality is None else self.fit_quality.get("adequate")

    @property
    def distrust(self) -> tuple[str, ...]:
        """The terms not to trust when the model does not fit (the chapter's words)."""
        return tuple(self.extra.get("distrust") or ())

    @property
    def trust_level(self) -> str | None:
        """"fits", "approximate" or "misfit" (how far the model follows the curve); None in older files."""
        return (self.extra.get("trust") or {}).get("level")

    @property
    def published_source(self) -> str:
        """"model" or "slope": what the axis's legacy keys publish ("model" in older files)."""
        return (self.extra.get("published") or {}).get("source") or "model"

    @property
    def distrusted(self) -> bool:
        """True where no candidate follows the curve: read the published terms as the slope method's, give no verdict."""
        return self.trust_level == "misfit"

    @classmethod
    def from_json(cls, obj: Mapping) -> NoiseModelMetric:
        known = {"terms", "gauss_markov", "fit_quality", "candidates", "selected_by"}
        return cls(terms=_terms(obj.get("terms")), gauss_markov=tuple(obj.get("gauss_markov", ())),
                   fit_quality=obj.get("fit_quality"), candidates=tuple(obj.get("candidates", ())),
                   selected_by=obj.get("selected_by"), extra={k: v for k, v in obj.items() if k not in known})

    def to_json(self) -> dict:
        out = {"terms": {k: t.to_json() for k, t in self.terms.items()}, "gauss_markov": list(self.gauss_markov),
               "candidates": list(self.candidates), "fit_quality": self.fit_quality, "selected_by": self.selected_by}
        return _dropping_none(out) | dict(self.extra)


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
    resolution: Mapping | None = None
    overbound: Mapping | None = None

    def term(self, key: str) -> Term | None:
        """The published term ``key`` (e.g. ``"arw_deg_rt_hr"``), or None when no chapter wrote it."""
        return self.terms.get(key)

    @classmethod
    def from_json(cls, sensor: str, obj: Mapping) -> AxisMetrics:
        skip = {BIAS_KEYS[sensor], STD_KEYS[sensor], *_AXIS_FIELDS}
        model = obj.get("noise_model")
        return cls(sensor=sensor, bias=obj.get(BIAS_KEYS[sensor]), std=obj.get(STD_KEYS[sensor]),
                   terms=_terms({k: v for k, v in obj.items() if k not in skip}), fit=_terms(obj.get("fit")),
                   slope=_terms(obj.get("slope")), spikes=obj.get("spikes"),
                   disagreements=None if "disagreements" not in obj else tuple(obj["disagreements"]),
                   noise_model=None if model is None else NoiseModelMetric.from_json(model),
                   resolution=obj.get("resolution"), overbound=obj.get("overbound"))

    def to_json(self) -> dict:
        out = {BIAS_KEYS[self.sensor]: self.bias, STD_KEYS[self.sensor]: self.std, "spikes": self.spikes,
               "disagreements": None if self.disagreements is None else list(self.disagreements),
               "resolution": self.resolution, "overbound": self.overbound,
               "noise_model": None if self.noise_model is None else self.noise_model.to_json()}
        for name in ("fit", "slope"):
            if getattr(self, name):
                out[name] = {k: t.to_json() for k, t in getattr(self, name).items()}
        return _dropping_none(out) | {k: t.to_json() for k, t in self.terms.items()}


#: ``{device: {sensor: {axis: AxisMetrics}}}``
Devices = Mapping[str, Mapping[str, Mapping[str, AxisMetrics]]]


@dataclass(frozen=True)
class Segment:
    """A stretch of a vibration record: an excitation run or a quiescent gap (times on the file's clock)."""

    label: str
    kind: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class VibrationStat:
    """One channel's statistics over one segment group (``vibration.<level>.<device>.<sensor>.<axis>``)."""

    mean: float | None = None
    std: float | None = None
    n: int | None = None
    n_eff: float | None = None
    sem: float | None = None
    unit: str | None = None
    g_rms: float | None = None
    final_angle_deg: float | None = None
    final_angle_rest_bias_deg: float | None = None


@dataclass(frozen=True)
class Sensitivity:
    """A gyro axis's vibration sensitivity: bias (and std) slope against g_rms with its standard error and verdict."""

    bias_slope_deg_s_per_grms: float | None = None
    bias_slope_se: float | None = None
    bias_slope_ci95: tuple | None = None
    std_slope_deg_s_per_grms: float | None = None
    std_slope_se: float | None = None
    levels_grms: tuple = ()
    verdict: str | None = None
    std_verdict: str | None = None


@dataclass(frozen=True)
class RunMetrics:
    """A run's metrics, typed. Build one with :meth:`from_json` or :func:`read_metrics`.

    Identity and provenance (``run_id``, ``title``, ``kind``, ``synthetic``,
    ``source``, ``chapters``, ``provenance``) are None in a chapter's own file.
    Chapter payloads whose inner shape is the chapter's own business (``allan``
    settings, ``segmentation``, ``model``, ``thesis_replication``, ``spikes``)
    are kept as the plain JSON the chapter wrote.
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
    allan: Mapping | None = None
    segments: tuple[Segment, ...] = ()
    segmentation: Mapping | None = None
    nyquist_hz: float | None = None
    vibration: Mapping[str, Mapping[str, Mapping[str, Mapping[str, VibrationStat]]]] = field(default_factory=dict)
    sensitivity: Mapping[str, Mapping[str, Sensitivity]] = field(default_factory=dict)
    model: Mapping | None = None
    thesis_replication: Mapping | None = None
    clocks: Mapping | None = None
    #: A static run's still part: its mode, the spans used and the still detector's evidence (chapters/still.py).
    still: Mapping | None = None
    #: Per chapter, the options it ran with and those the manifest set (``{"values": ..., "from_manifest": [...]}``).
    options: Mapping | None = None
    #: The top-level keys the document had (so :meth:`to_json` gives back an empty ``sensitivity`` it read).
    present: frozenset = field(default=frozenset(), repr=False, compare=False)

    @classmethod
    def from_json(cls, document: Any, *, where: str = "metrics.json", partial: bool = False) -> RunMetrics:
        """Validate ``document`` (see :func:`validate`) and type it."""
        validate(document, where=where, partial=partial)
        plain = {k: v for k, v in document.items() if k not in ("devices", "segments", "vibration", "sensitivity", "input_warnings")}
        devices = {device: {sensor: {axis: AxisMetrics.from_json(sensor, entry) for axis, entry in axes.items()}
                            for sensor, axes in sensors.items()} for device, sensors in document.get("devices", {}).items()}
        vibration = {level: {device: {sensor: {axis: VibrationStat(**_known(VibrationStat, stat)) for axis, stat in axes.items()}
                                      for sensor, axes in sensors.items()} for device, sensors in by_device.items()}
                     for level, by_device in document.get("vibration", {}).items()}
        sensitivity = {device: {axis: Sensitivity(**_tuples(_known(Sensitivity, entry))) for axis, entry in axes.items()}
                       for device, axes in document.get("sensitivity", {}).items()}
        return cls(**plain, devices=devices, vibration=vibration, sensitivity=sensitivity,
                   segments=tuple(Segment(**s) for s in document.get("segments", ())),
                   input_warnings=tuple(document.get("input_warnings", ())), present=frozenset(document))

    @classmethod
    def empty(cls) -> RunMetrics:
        """The metrics of a run nothing has been measured for yet (not built)."""
        return cls(format_version=FORMAT_VERSION)

    @classmethod
    def excerpt(cls, document: Mapping, *, where: str = "metrics") -> RunMetrics:
        """Type a dict this process built (e.g. one device's terms): validated like a chapter's file, no version needed."""
        if isinstance(document, Mapping) and "format_version" not in document:
            document = {"format_version": FORMAT_VERSION, **document}
        return cls.from_json(document, where=where, partial=True)

    def to_json(self) -> dict:
        """The plain JSON document (what :meth:`from_json` read, for every key the schema describes)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "present"}
        out["devices"] = {device: {sensor: {axis: a.to_json() for axis, a in axes.items()} for sensor, axes in sensors.items()}
                          for device, sensors in self.devices.items()}
        out["segments"] = [_record_json(s) for s in self.segments]
        out["vibration"] = {level: {device: {sensor: {axis: _record_json(s) for axis, s in axes.items()}
                                             for sensor, axes in sensors.items()} for device, sensors in by_device.items()}
                            for level, by_device in self.vibration.items()}
        out["sensitivity"] = {device: {axis: _record_json(s) for axis, s in axes.items()} for device, axes in self.sensitivity.items()}
        out["input_warnings"] = list(self.input_warnings)
        return {k: v for k, v in out.items() if k in self.present or (v is not None and v != [] and v != {})}

    def axis(self, device: str, sensor: str, axis: str) -> AxisMetrics | None:
        """The record of one axis, or None when no chapter measured it."""
        return self.devices.get(device, {}).get(sensor, {}).get(axis)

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
