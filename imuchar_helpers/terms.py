"""The vocabulary of noise terms: one :class:`Term`, one :class:`TermSet`, and their JSON form.

A term is an estimate with its interval, unit, method and, when the data do not resolve it, the reason (its value
is then None, and it may still carry an upper bound). A Gauss-Markov process is a term too: its value is the
stationary σ, and it carries its correlation time ``tau_c_s`` with that time's interval. A set is terms by name
(IEEE 952 symbols or metrics keys), with the method, rate unit, τ range and, for a selected model, its name
(for a fit, its coefficients).

:meth:`Term.to_json` and :meth:`Term.from_json` are the one JSON form of a term, read by
:mod:`imuchar_helpers.metrics` and written by the estimators; :func:`plain` makes a number JSON-safe.

Examples
--------
>>> term = Term.from_json({"value": 0.157, "lower": 0.156, "upper": 0.158,
...                        "unit": "deg/√h", "method": "slope", "reason": None})
>>> term.resolved, term.to_json()["unit"]
(True, 'deg/√h')
>>> Term(0.2, 0.1, 0.3, "deg/s").to_json()
{'value': 0.2, 'lower': 0.1, 'upper': 0.3, 'unit': 'deg/s'}
>>> gm = Term(0.01, 0.008, 0.012, "deg/s", tau_c_s=20.0, tau_c_lower_s=15.0, tau_c_upper_s=30.0)
>>> Term.from_json(gm.to_json()) == gm, gm.value
(True, 0.01)
>>> TermSet.from_json({"N": {"value": 0.1, "unit": "deg/√s"}})["N"].resolved
True
>>> plain(0.5), plain(float("inf")), plain(None)
(0.5, None, None)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

#: The JSON keys of an estimator's term (the slope method's, the weighted fit's), in the order written.
ESTIMATE_KEYS = ("value", "lower", "upper", "method", "reason", "unit")
#: The JSON keys of a model's coefficient (a term without a method: the selected model's, the overbound's).
COEFFICIENT_KEYS = ("value", "lower", "upper", "unit")


def plain(x) -> float | None:
    """``x`` as a JSON-safe float: None where it is None, infinite or NaN."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _text(x) -> str | None:
    return None if x is None else str(x)


@dataclass(frozen=True)
class Term:
    """One noise term: the estimate with its interval, or the reason there is none.

    Attributes
    ----------
    value : float or None
        The estimate in ``unit``; None when the data do not resolve the term. A Gauss-Markov term's σ.
    lower, upper : float or None
        The interval (at the result's confidence); an unresolved term may still carry an ``upper`` bound.
    unit : str or None
        The unit of ``value``, ``lower`` and ``upper``.
    method : str or None
        How the term was estimated (slope line, weighted fit); None for a model's coefficient.
    reason : str or None
        Why ``value`` is None (or a caveat on it).
    tau_s : float or None
        τ (s) of the ADEV point the value was read from (the slope method), if any.
    tau_c_s, tau_c_lower_s, tau_c_upper_s : float or None
        A Gauss-Markov term's correlation time and its interval, s (None for the other terms).
    tau0_s : float or None
        The sample interval of a Gauss-Markov term's sampled (AR(1)) form; None: continuous time.
    keys : tuple or None
        The JSON keys :meth:`to_json` writes back when the term was read (:meth:`from_json`); None: those of
        its kind (``ESTIMATE_KEYS`` with a method, else ``COEFFICIENT_KEYS``).
    """

    value: float | None
    lower: float | None = None
    upper: float | None = None
    unit: str | None = None
    method: str | None = None
    reason: str | None = None
    tau_s: float | None = None
    tau_c_s: float | None = None
    tau_c_lower_s: float | None = None
    tau_c_upper_s: float | None = None
    tau0_s: float | None = None
    keys: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def resolved(self) -> bool:
        """True when the term has a value."""
        return self.value is not None

    @property
    def gauss_markov(self) -> bool:
        """True for a Gauss-Markov process (a term with a correlation time)."""
        return self.tau_c_s is not None

    def scaled(self, factor: float, unit: str) -> Term:
        """The same term in another unit (value and bounds × ``factor``)."""

        def scale(x):
            return None if x is None else float(x) * factor

        return Term(scale(self.value), scale(self.lower), scale(self.upper), unit, self.method, self.reason, self.tau_s)

    def to_json(self) -> dict:
        """The metrics.json object: ``{value, lower, upper[, method, reason], unit}``, or a Gauss-Markov term's
        ``{sigma, tau_c_s, unit, lower: {sigma, tau_c_s}, upper: {sigma, tau_c_s}}``; a term read back as read.
        """
        if self.keys is not None:
            return {key: getattr(self, key) for key in self.keys}
        if self.gauss_markov:
            return {
                "sigma": plain(self.value),
                "tau_c_s": plain(self.tau_c_s),
                "unit": self.unit,
                "lower": {"sigma": plain(self.lower), "tau_c_s": plain(self.tau_c_lower_s)},
                "upper": {"sigma": plain(self.upper), "tau_c_s": plain(self.tau_c_upper_s)},
            }
        if self.method is None:
            return {"value": plain(self.value), "lower": plain(self.lower), "upper": plain(self.upper),
                    "unit": self.unit}
        return {"value": plain(self.value), "lower": plain(self.lower), "upper": plain(self.upper),
                "method": str(self.method), "reason": _text(self.reason), "unit": str(self.unit)}

    @classmethod
    def from_json(cls, obj: Mapping) -> Term:
        """The term of a metrics.json object (either form :meth:`to_json` writes)."""
        if "sigma" in obj:
            lower, upper = obj.get("lower") or {}, obj.get("upper") or {}
            return cls(obj.get("sigma"), lower.get("sigma"), upper.get("sigma"), obj.get("unit"),
                       tau_c_s=obj.get("tau_c_s"), tau_c_lower_s=lower.get("tau_c_s"),
                       tau_c_upper_s=upper.get("tau_c_s"))
        names = {f.name for f in fields(cls)} - {"keys"}
        return cls(**{k: v for k, v in obj.items() if k in names}, keys=tuple(obj))


@dataclass(frozen=True)
class TermSet(Mapping):
    """Terms by name (IEEE 952 symbols, or metrics keys), with how they were obtained; reads as a mapping.

    Attributes
    ----------
    terms : Mapping[str, Term]
        The terms, in the order given.
    method : str or None
        The estimator ("slope", "fit", "selected model", "overbound").
    rate_unit : str or None
        The rate unit the terms' units derive from.
    tau_range_s : (float, float) or None
        The τ range the terms were estimated on, s.
    name : str or None
        A selected model's name (its terms joined by "+", e.g. "N+B+K+GM1").
    fitted : Mapping[str, float] or None
        A fit's coefficients by name, also those of terms it does not resolve (0.0 for a term fitted to zero or left
        out), so that its model curve can be redrawn; None: the curve is that of the resolved values.
    """

    terms: Mapping[str, Term] = field(default_factory=dict)
    method: str | None = None
    rate_unit: str | None = None
    tau_range_s: tuple | None = None
    name: str | None = None
    fitted: Mapping[str, float] | None = None

    def __getitem__(self, key: str) -> Term:
        return self.terms[key]

    def __iter__(self):
        return iter(self.terms)

    def __len__(self) -> int:
        return len(self.terms)

    def to_json(self) -> dict:
        """``{name: term.to_json()}``."""
        return {name: term.to_json() for name, term in self.terms.items()}

    @classmethod
    def from_json(cls, obj: Mapping | None, **attributes) -> TermSet:
        """The set of a metrics.json ``{name: term}`` object (None: empty), with ``attributes`` (method, ...)."""
        return cls({name: Term.from_json(value) for name, value in (obj or {}).items()}, **attributes)
