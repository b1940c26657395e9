"""The noise model's results: its terms, Gauss-Markov processes, fit quality, candidates, the model and its overbound.

See ``docs/methods/noise-model.md`` for the estimator behind them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from imuchar_helpers.analysis.noise_shapes import gm_shape, line_shape
from imuchar_helpers.analysis.noise_terms import SHAPES, TERM_NAMES, UNIT_SYSTEMS
from imuchar_helpers.terms import Term, TermSet, plain


def gm_avar(term: Term, tau_s) -> np.ndarray:
    """A Gauss-Markov term's Allan variance at ``tau_s`` (the sampled AR(1) form where ``tau0_s`` is set)."""
    return float(term.value) ** 2 * gm_shape(np.asarray(tau_s, dtype=float), float(term.tau_c_s), term.tau0_s)


@dataclass(frozen=True)
class LineTerm:
    """A periodic line of the model: its frequency (Hz) and amplitude (the rate's unit) with the amplitude's interval.

    Found in the spectrum (:mod:`imuchar_helpers.analysis.periodic_lines`), its power fitted with the noise terms.
    It is a disturbance of the record's environment or of the part's own electronics, not a noise a navigation
    filter models, so no export carries it; it is drawn and listed so that the terms beside it are read without it.
    """

    freq_hz: float
    value: float  # amplitude A of the sinusoid of the same power (power A²/2)
    lower: float
    upper: float
    unit: str
    tau0_s: float

    def avar(self, tau_s) -> np.ndarray:
        """The line's Allan variance at ``tau_s`` (the sampled form, :func:`~.noise_shapes.line_shape`)."""
        return 0.5 * self.value**2 * line_shape(np.asarray(tau_s, dtype=float), self.freq_hz, self.tau0_s)

    def to_json(self) -> dict:
        """The line as plain JSON types (``amplitude``, ``lower``, ``upper`` in ``unit``)."""
        return {"freq_hz": plain(self.freq_hz), "amplitude": plain(self.value), "lower": plain(self.lower),
                "upper": plain(self.upper), "unit": self.unit}


@dataclass(frozen=True)
class FitQuality:
    """Goodness of fit of the selected model against the measured curve.

    ``normalised_residuals`` has one value per τ of the result (NaN outside
    the fitted range), for a residual panel with a ±1 band.
    """

    chi2: float
    dof: int
    p_value: float
    adequate: bool
    misfit_tau_s: tuple
    normalised_residuals: np.ndarray

    def to_dict(self) -> dict:
        """The fit quality as plain JSON types (the normalised residuals left out)."""
        return {
            "chi2": plain(self.chi2),
            "dof": int(self.dof),
            "p_value": plain(self.p_value),
            "adequate": bool(self.adequate),
            "misfit_tau_s": [[plain(a), plain(b)] for a, b in self.misfit_tau_s],
        }


@dataclass(frozen=True)
class CandidateFit:
    """One model tried: its terms, number of Gauss-Markov processes, parameters, χ² and selection criterion."""

    name: str
    terms: tuple
    n_gauss_markov: int
    n_parameters: int
    chi2: float
    criterion: float
    selected: bool = False

    def to_dict(self) -> dict:
        """The candidate as plain JSON types."""
        return {
            "name": self.name,
            "terms": list(self.terms),
            "n_gauss_markov": int(self.n_gauss_markov),
            "n_parameters": int(self.n_parameters),
            "chi2": plain(self.chi2),
            "criterion": plain(self.criterion),
            "selected": bool(self.selected),
        }


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """The selected noise model of one channel (see the module docstring).

    Attributes
    ----------
    terms : TermSet
        The selected model's IEEE 952 coefficients (:class:`~imuchar_helpers.terms.Term`, by symbol; the set's
        ``name`` is the selected candidate's), keyed "Q", "N", "B", "K",
        "R" (only those in it), in the ADEV's unit system (Q in U·s, N in U·√s,
        B in U, K in U/√s, R in U/s for a rate unit U).
    gauss_markov : tuple of Term
        Its Gauss-Markov processes (terms with a correlation time ``tau_c_s``), by increasing τc.
    fit_quality : FitQuality
    candidates : tuple of CandidateFit
        Every model tried, with its χ² and selection criterion.
    selected_by : str
        Which criterion chose the model and why it won.
    tau_range_s : (float, float)
        τ range fitted, s.
    """

    terms: TermSet
    gauss_markov: tuple
    fit_quality: FitQuality
    candidates: tuple
    selected_by: str
    tau_range_s: tuple
    rate_unit: str = "deg/s"
    output_filter: tuple = ()
    white_fitted: float | None = None
    trust: object = None  # a noise_limits.Trust once the model-free limits are applied
    lines: tuple = ()  # LineTerm: the periodic lines fitted beside the noise terms

    def components(self, tau) -> dict[str, np.ndarray]:
        """Each term's own Allan deviation at ``tau`` (s): "Q".."R", "GM1", "GM2", ... and "LP1", ...

        With an output filter (``output_filter``: Gauss-Markov terms whose τc is at or below the fitted range's
        first τ, the sensor's band-limited white noise), "N" is the plain white part (``white_fitted``) and
        "LP1", ... the filtered part, so that the components add up; ``terms["N"]`` is their sum's white level.
        """
        tau = np.asarray(tau, dtype=float)
        out = {name: np.sqrt(term.value**2 * SHAPES[name](tau)) for name, term in self.terms.items()}
        if getattr(self, "output_filter", ()) and "N" in out:
            out["N"] = np.sqrt((self.white_fitted or 0.0) ** 2 * SHAPES["N"](tau))
        for k, gm in enumerate(self.gauss_markov, start=1):
            out[f"GM{k}"] = np.sqrt(gm_avar(gm, tau))
        for k, gm in enumerate(getattr(self, "output_filter", ()), start=1):
            out[f"LP{k}"] = np.sqrt(gm_avar(gm, tau))
        for k, line in enumerate(getattr(self, "lines", ()), start=1):
            out[f"SIN{k}"] = np.sqrt(line.avar(tau))
        return out

    def adev(self, tau) -> np.ndarray:
        """The model's Allan deviation at ``tau`` (s), in the rate unit."""
        tau = np.asarray(tau, dtype=float)
        return np.sqrt(sum((c**2 for c in self.components(tau).values()), np.zeros_like(tau)))

    def to_metrics(self) -> dict:
        """The ``noise_model`` object of metrics.json (plain JSON types)."""
        return {
            "terms": self.terms.to_json(),
            "gauss_markov": [gm.to_json() for gm in self.gauss_markov],
            "fit_quality": self.fit_quality.to_dict(),
            "candidates": [c.to_dict() for c in self.candidates],
            "selected_by": self.selected_by,
            "tau_range_s": [plain(self.tau_range_s[0]), plain(self.tau_range_s[1])],
            "output_filter": [gm.to_json() for gm in self.output_filter],
            **({"trust": self.trust.to_dict()} if self.trust is not None else {}),
            **({"periodic_lines": [line.to_json() for line in self.lines]} if self.lines else {}),
        }


@dataclass(frozen=True, eq=False)
class Overbound:
    """A conservative model whose ADEV is at or above the measured upper bound at every fitted τ.

    Attributes
    ----------
    terms : TermSet
        "N" and "K" of the overbound (``value`` = ``lower`` = ``upper``).
    gauss_markov : tuple of Term
        The selected GM processes with inflated σ (same τc).
    inflation : Mapping[str, float]
        Overbound / best-fit coefficient per term ("N", "K", "GM1", ...): ≥ 1;
        ``inf`` where the best fit has no such term and the overbound adds one.
    tau_range_s : (float, float)
        τ range over which it bounds the curve, s.
    confidence : float
        Level of the upper bound it lies above (the ADEV result's).
    """

    terms: TermSet
    gauss_markov: tuple
    inflation: Mapping[str, float]
    tau_range_s: tuple
    confidence: float
    rate_unit: str = "deg/s"
    tightness: float | None = None  # the largest ratio of its ADEV to the measured upper bound over the range
    lines: tuple = ()  # the model's periodic lines, kept as they are (no filter state models them)

    def components(self, tau) -> dict[str, np.ndarray]:
        """Each overbound term's own Allan deviation at ``tau`` (s)."""
        return NoiseModel.components(self, tau)  # same shapes, same fields

    def adev(self, tau) -> np.ndarray:
        """The overbound's Allan deviation at ``tau`` (s)."""
        return NoiseModel.adev(self, tau)

    def to_metrics(self) -> dict:
        """``{"terms", "gauss_markov", "inflation", "tau_range_s", "confidence"}`` (plain JSON types)."""
        return {
            "terms": self.terms.to_json(),
            "gauss_markov": [gm.to_json() for gm in self.gauss_markov],
            "inflation": {name: plain(v) if math.isfinite(v) else None for name, v in self.inflation.items()},
            "tau_range_s": [plain(self.tau_range_s[0]), plain(self.tau_range_s[1])],
            "confidence": float(self.confidence),
            "tightness": plain(self.tightness),
        }


def term_units(rate_unit: str) -> dict[str, str]:
    """The unit of each term's value (Q, N, B, K, R) for rates in ``rate_unit``."""
    for _, unit, _, raw in UNIT_SYSTEMS.values():
        if unit == rate_unit or (rate_unit == "m/s^2" and unit == "m/s²"):
            return dict(zip(TERM_NAMES, raw))
    return {"Q": f"{rate_unit}·s", "N": f"{rate_unit}·√s", "B": rate_unit, "K": f"{rate_unit}/√s",
            "R": f"{rate_unit}/s"}
