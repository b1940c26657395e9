"""The typed records of metrics.json's smaller objects: a noise model's fit quality, its Gauss-Markov processes and
candidates, its trust and what it publishes, an axis's resolution, the Allan settings, the vibration statistics.

Part of the metrics contract (:mod:`imuchar_helpers.metrics`, which parses a document into these records once, in
``RunMetrics.from_json``); none of them holds a noise term. Each is frozen and gives back, through ``to_json``, the
object it was read from: the keys the schema leaves open are kept in ``extra``.

Examples
--------
>>> quality = FitQuality.from_json({"chi2": 41.2, "dof": 38, "p_value": 0.33, "adequate": True,
...                                 "misfit_tau_s": [[300.0, 900.0]]})
>>> quality.adequate, quality.p_value, quality.misfit_tau_s
(True, 0.33, ((300.0, 900.0),))
>>> quality.to_json()["misfit_tau_s"]
[[300.0, 900.0]]
>>> GaussMarkovMetric.from_json({"sigma": 0.001, "tau_c_s": 400.0, "lower": {"sigma": 0.0008, "tau_c_s": 250.0},
...                              "upper": 0.0013}).tau_c_lower_s
250.0
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

__all__ = ["JsonRecord", "FitQuality", "GaussMarkovMetric", "PeriodicLineMetric", "CandidateMetric", "TrustMetric",
           "PublishedMetric", "ResolutionMetric", "AllanSettings", "Segment", "VibrationStat", "Sensitivity",
           "frozen_json", "plain_json", "records_of"]


def frozen_json(value: Any) -> Any:
    """A parsed JSON value with its arrays as tuples (so a frozen record holds no list)."""
    if isinstance(value, list):
        return tuple(frozen_json(v) for v in value)
    return value


def plain_json(value: Any) -> Any:
    """The JSON form of a record's field: records through their ``to_json``, tuples back to lists."""
    if hasattr(value, "to_json"):
        return value.to_json()
    if isinstance(value, tuple):
        return [plain_json(v) for v in value]
    if isinstance(value, Mapping):
        return {k: plain_json(v) for k, v in value.items()}
    return value


@dataclass(frozen=True, kw_only=True)
class JsonRecord:
    """Base of the records read from a JSON object: its open keys in ``extra``, its keys in ``keys``.

    A subclass names a field's parser in ``_parsers`` (a nested record, a tuple of records); every other field
    takes the JSON value with its arrays as tuples. :meth:`to_json` writes the keys the object had, so a record
    read and written back is the object it came from; a record built in code writes its fields that are set.
    """

    extra: Mapping = field(default_factory=dict, repr=False)
    keys: tuple = field(default=(), repr=False, compare=False)
    _parsers: ClassVar[Mapping] = {}

    @classmethod
    def from_json(cls, obj: Mapping):
        """The record of a JSON object: its fields parsed, its other keys in ``extra``."""
        names = {f.name for f in fields(cls)} - {"extra", "keys"}
        values = {k: cls._parsers.get(k, frozen_json)(v) for k, v in obj.items() if k in names}
        return cls(**values, extra={k: v for k, v in obj.items() if k not in names}, keys=tuple(obj))

    def to_json(self) -> dict:
        """The JSON object of the record: the keys it was read with, else its fields that are set."""
        names = self.keys or tuple(f.name for f in fields(self) if f.name not in ("extra", "keys")
                                   and getattr(self, f.name) is not None) + tuple(self.extra)
        return {k: self.extra[k] if k in self.extra else plain_json(getattr(self, k)) for k in names}


def records_of(cls):
    """A parser of an array of ``cls`` objects (a ``_parsers`` entry)."""
    return lambda items: tuple(cls.from_json(item) for item in items)


@dataclass(frozen=True)
class PeriodicLineMetric(JsonRecord):
    """A periodic line of a noise model: its frequency, Hz, and the amplitude of the sinusoid of the same power."""

    freq_hz: float | None = None
    amplitude: float | None = None
    lower: float | None = None
    upper: float | None = None
    unit: str | None = None


@dataclass(frozen=True)
class FitQuality(JsonRecord):
    """How the selected noise model fits the measured curve (``noise_model.fit_quality``).

    ``adequate`` is the χ² test's verdict at its ``p_value``; ``misfit_tau_s`` the (start, end) τ ranges, s,
    where the curve leaves the model's band.
    """

    adequate: bool | None = None
    chi2: float | None = None
    dof: int | None = None
    p_value: float | None = None
    misfit_tau_s: tuple = ()


@dataclass(frozen=True)
class GaussMarkovMetric(JsonRecord):
    """A first-order Gauss-Markov process of a noise model: σ (``unit``) and correlation time τc, s, with bounds.

    A bound (``lower``, ``upper``) is either a bound on σ or an object of σ and τc bounds; read them as
    :attr:`sigma_lower`, :attr:`tau_c_lower_s`, ...
    """

    sigma: float | None = None
    tau_c_s: float | None = None
    unit: str | None = None
    lower: Any = None
    upper: Any = None

    def _bound(self, bound, name: str) -> float | None:
        if isinstance(bound, Mapping):
            return bound.get(name)
        return bound if name == "sigma" else None

    @property
    def sigma_lower(self) -> float | None:
        """The lower bound of σ, or None."""
        return self._bound(self.lower, "sigma")

    @property
    def sigma_upper(self) -> float | None:
        """The upper bound of σ, or None."""
        return self._bound(self.upper, "sigma")

    @property
    def tau_c_lower_s(self) -> float | None:
        """The lower bound of τc, s, or None."""
        return self._bound(self.lower, "tau_c_s")

    @property
    def tau_c_upper_s(self) -> float | None:
        """The upper bound of τc, s, or None."""
        return self._bound(self.upper, "tau_c_s")


@dataclass(frozen=True)
class CandidateMetric(JsonRecord):
    """One candidate model the selection tried: its IEEE 952 terms, Gauss-Markov processes, χ² and criterion."""

    name: str | None = None
    terms: tuple = ()
    n_gauss_markov: int | None = None
    n_parameters: int | None = None
    chi2: float | None = None
    criterion: float | None = None
    selected: bool = False


@dataclass(frozen=True)
class TrustMetric(JsonRecord):
    """How far the model follows the curve (``level``: fits, approximate, misfit) and the curve's model-free limits."""

    level: str | None = None
    band_misfit: float | None = None
    band_misfit_tau_s: float | None = None
    band_tolerance: float | None = None
    discrepancy: float | None = None
    limits: Mapping = field(default_factory=dict)
    clipped: tuple = ()


@dataclass(frozen=True)
class PublishedMetric(JsonRecord):
    """What an axis's legacy keys publish (``source``: model or slope), why, and the options that chose it."""

    source: str | None = None
    reason: str | None = None
    publish: str | None = None
    fit_tau_s: tuple | None = None


@dataclass(frozen=True)
class ResolutionMetric(JsonRecord):
    """The quantization found in the data: the LSB (``unit``), the levels seen, the noise in LSBs and any warning."""

    lsb: float | None = None
    unit: str | None = None
    levels: int | None = None
    noise_to_lsb: float | None = None
    warning: str | None = None


@dataclass(frozen=True)
class AllanSettings(JsonRecord):
    """How the Allan chapter ran (``allan``): the timestamps' treatment, the robust option, what it publishes."""

    sampling: str | None = None
    robust: bool | None = None
    publish: str | None = None
    fit_tau_s: tuple | None = None
    fs_hz: float | None = None
    filter_rate_hz: float | None = None


# --------------------------------------------------------------------------- vibration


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
