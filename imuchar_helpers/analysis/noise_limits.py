"""What the measured Allan curve allows: model-free limits of every term, and how far a fitted model can be trusted.

Every term of a noise model adds a non-negative Allan variance, so none can exceed the measured curve: at every
fitted τ, B ≤ σ(τ)/0.6643, N ≤ σ(τ)·√τ, K ≤ σ(τ)·√(3/τ), Q ≤ σ(τ)·τ/√3, R ≤ σ(τ)·√2/τ, and a Gauss-Markov
σ ≤ σ(τ)/√(shape(τ)). Each limit is the minimum over the fitted τ of the point's upper confidence bound at the
Bonferroni level 1 − (1 − c)/n (so that the minimum over n points holds at the result's confidence c), on the
fitted range only: below its lower edge the sensor's own filter lowers the curve, and there σ·√τ is not N's limit.

A published value and its interval are clipped to these limits (:func:`clip_term`): a number above them
contradicts the data. How far the model follows the curve is one number, the **band misfit**: the largest
relative distance of the model's ADEV outside the measured curve's band (lower, upper) over the fitted points
with at least ``BAND_MIN_EDF`` degrees of freedom (0: inside everywhere). :class:`Trust` states it in three levels:

* ``"fits"``: the χ² test of fit passes (p ≥ 0.01);
* ``"approximate"``: it does not, but the model stays within ``BAND_TOLERANCE`` (25 %) of the band everywhere: the
  terms are published, their intervals widened by the model discrepancy and χ²/dof;
* ``"misfit"``: beyond it. No candidate describes the curve: the chapter publishes the slope method's readings,
  labelled so, and gives no datasheet verdict from the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult, chi2_bounds
from imuchar_helpers.analysis.noise_terms import BIAS_INSTABILITY_FACTOR
from imuchar_helpers.terms import plain

#: The model's ADEV may lie this far (relative) outside the measured 68 % band and still be published as a model.
BAND_TOLERANCE = 0.25

#: The band misfit is judged on the fitted points with at least this many degrees of freedom: below it the 68 % band
#: of a single point is wider than ±25 % and a third of a correct model's points lie outside it by chance.
BAND_MIN_EDF = 10.0

#: Where each IEEE 952 term's line is read: σ_term(τ) = coefficient × τ^slope × factor.
_LINE = {"Q": (-1.0, math.sqrt(3.0)), "N": (-0.5, 1.0), "K": (0.5, 1.0 / math.sqrt(3.0)),
         "R": (1.0, 1.0 / math.sqrt(2.0))}


@dataclass(frozen=True)
class Trust:
    """How far the selected model can be trusted on its fitted range.

    Attributes
    ----------
    level : str
        "fits", "approximate" or "misfit" (module docstring).
    band_misfit : float
        Largest relative distance of the model's ADEV outside the measured band over the fitted range.
    band_misfit_tau_s : float
        τ of that distance, s.
    discrepancy : float
        Model discrepancy ε (standard deviation of ln σ² per fitted point) that the fit allowed; 0 where the
        sampling error alone explains the residuals.
    limits : dict
        The model-free upper limit of each term ("Q", "N", "B", "K", "R"), in the rate unit system.
    clipped : tuple of str
        Terms whose value or interval reached past its limit and was clipped to it.
    """

    level: str
    band_misfit: float
    band_misfit_tau_s: float
    discrepancy: float
    limits: dict
    clipped: tuple = ()

    @property
    def distrusted(self) -> bool:
        """True where no candidate describes the curve (publish the slope method's readings instead)."""
        return self.level == "misfit"

    def to_dict(self) -> dict:
        """The limits as plain JSON types, with the band tolerance they were judged at."""
        return {
            "level": self.level,
            "band_misfit": plain(self.band_misfit),
            "band_misfit_tau_s": plain(self.band_misfit_tau_s),
            "band_tolerance": BAND_TOLERANCE,
            "discrepancy": plain(self.discrepancy),
            "limits": {k: plain(v) for k, v in self.limits.items()},
            "clipped": list(self.clipped),
        }


def _bonferroni_upper(one: AllanResult) -> np.ndarray:
    level = 1.0 - (1.0 - one.confidence) / max(one.tau_s.size, 1)
    return chi2_bounds(one.adev, one.edf, level)[1]


def curve_limits(one: AllanResult, *, white_shape=None) -> dict[str, float]:
    """Model-free upper limit of Q, N, B, K and R over the τ of ``one`` (the fitted range), in its rate unit.

    ``white_shape`` (per τ, optional) is the white noise's own σ²/N² where the model band-limits it (the output
    filter's 1/τ less its deficit): N's limit is then read against it, since there the curve lies below the
    white line by the filter's own doing, not because N is smaller.
    """
    upper = _bonferroni_upper(one)
    tau = one.tau_s
    out = {"B": float(np.min(upper) / BIAS_INSTABILITY_FACTOR)}
    for name, (slope, factor) in _LINE.items():
        out[name] = float(np.min(upper * tau ** (-slope) / factor))
    if white_shape is not None:
        shape = np.maximum(np.asarray(white_shape, dtype=float), 1e-300)
        out["N"] = float(np.min(upper / np.sqrt(shape)))
    return out


def gm_sigma_limit(one: AllanResult, shape: np.ndarray) -> float:
    """Largest σ of a Gauss-Markov term whose Allan variance σ²·``shape`` stays under the curve's upper bounds."""
    upper = _bonferroni_upper(one)
    with np.errstate(divide="ignore"):
        return float(np.min(upper / np.sqrt(np.maximum(shape, 1e-300))))


def clip_term(value: float, lower: float, upper: float, limit: float) -> tuple[float, float, float, bool]:
    """(value, lower, upper) clipped to ``limit``, and whether anything was clipped."""
    clipped = False
    if not math.isfinite(upper) or upper > limit:
        upper, clipped = limit, True
    if value > limit:
        value, clipped = limit, True
    if lower > value:
        lower = value
    return value, lower, upper, clipped


def band_misfit(one: AllanResult, model_adev: np.ndarray, *, band=None) -> tuple[float, float]:
    """(largest relative distance of ``model_adev`` outside the band, its τ) over the τ of ``one``.

    ``band`` is (lower, upper) per τ; default the result's own confidence band.
    """
    lower, upper = (one.lower, one.upper) if band is None else band
    model = np.maximum(np.asarray(model_adev, dtype=float), 1e-300)
    distance = np.maximum(np.maximum(lower / model - 1.0, model / upper - 1.0), 0.0)
    k = int(np.argmax(distance))
    return float(distance[k]), float(one.tau_s[k])


def trust_level(p_value: float, misfit: float, adequate_p: float) -> str:
    """"fits", "approximate" or "misfit" from the χ² p-value and the band misfit."""
    if misfit > BAND_TOLERANCE:
        return "misfit"
    return "fits" if p_value >= adequate_p else "approximate"
