"""The selected model held to the curve: its fitted range, its terms clipped to the model-free limits, its trust.

The limits and the trust levels are :mod:`~imuchar_helpers.analysis.noise_limits`'; this module applies them to a
fitted model (``docs/methods/noise-model.md``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from imuchar_helpers.analysis import noise_limits
from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_model.problem import MIN_FIT_EDF
from imuchar_helpers.analysis.noise_model.quality import ADEQUATE_P_VALUE
from imuchar_helpers.analysis.noise_model.results import FitQuality, NoiseModel, gm_avar
from imuchar_helpers.analysis.noise_shapes import ar1_white_level, gm_shape
from imuchar_helpers.analysis.noise_terms import subset
from imuchar_helpers.terms import Term


def fitted_range(one: AllanResult) -> AllanResult:
    """The fitted range: from the lower edge to the last point with at least ``MIN_FIT_EDF`` degrees of freedom."""
    in_fit = one.edf >= MIN_FIT_EDF
    in_fit[:3] = True
    return subset(one, np.flatnonzero(in_fit))


def white_level_shape(fitted_one: AllanResult, model_terms: dict, filter_terms: list, white_fitted: float | None,
                tau0: float) -> np.ndarray | None:
    """σ²/N² of the white level with the output filter's band-limited white on ``fitted_one``'s τ (None without)."""
    if filter_terms and model_terms.get("N") is not None and model_terms["N"].value > 0:
        level = math.sqrt(sum(
            [(white_fitted or 0.0) ** 2] + [gm.value**2 * ar1_white_level(gm.tau_c_s, tau0) for gm in filter_terms]))
        return ((white_fitted or 0.0) ** 2 / fitted_one.tau_s
                       + sum(gm_avar(gm, fitted_one.tau_s) for gm in filter_terms)) / level**2
    return None


def clip_to_curve(fitted: AllanResult, model_terms: dict, gm_terms: list,
                  white_shape=None) -> tuple[dict, list, list]:
    """Every term and interval clipped to the curve's model-free limits over the fitted range (:mod:`noise_limits`)."""
    limits = noise_limits.curve_limits(fitted, white_shape=white_shape)
    clipped, out = [], {}
    for name, term in model_terms.items():
        value, lower, upper, hit = noise_limits.clip_term(term.value, term.lower, term.upper, limits[name])
        out[name] = Term(value, lower, upper, term.unit)
        if hit:
            clipped.append(name)
    gms = []
    for k, gm in enumerate(gm_terms, start=1):
        limit = noise_limits.gm_sigma_limit(fitted, gm_shape(fitted.tau_s, gm.tau_c_s, gm.tau0_s))
        value, lower, upper, hit = noise_limits.clip_term(gm.value, gm.lower, gm.upper, limit)
        gms.append(dataclasses.replace(gm, value=value, lower=lower, upper=upper))
        if hit:
            clipped.append(f"GM{k}")
    return out, gms, clipped


def with_trust(draft: NoiseModel, fitted_one: AllanResult, quality: FitQuality, discrepancy: float, clipped: list,
               white_shape=None) -> NoiseModel:
    """``draft`` with its :class:`~imuchar_helpers.analysis.noise_limits.Trust`: how far the model follows the curve."""
    judged = subset(fitted_one, np.flatnonzero((fitted_one.edf >= noise_limits.BAND_MIN_EDF)
                                               | (np.arange(fitted_one.tau_s.size) < 3)))
    misfit, misfit_tau = noise_limits.band_misfit(judged, draft.adev(judged.tau_s))
    trust = noise_limits.Trust(noise_limits.trust_level(quality.p_value, misfit, ADEQUATE_P_VALUE), misfit, misfit_tau,
                               math.sqrt(discrepancy),
                               noise_limits.curve_limits(fitted_one, white_shape=white_shape), tuple(clipped))
    return dataclasses.replace(draft, trust=trust)
