"""How well the selected model fits: χ², p-value, the normalised residual per τ and the misfit τ ranges.

Per τ, the normalised residual Φ⁻¹(F_χ²ν(ν σ̂²/σ²_model)) is exact for each point's marginal χ² law; runs of
|residual| > ``MISFIT_Z`` are the misfit ranges (``docs/methods/noise-model.md``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.stats

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_model.covariance import edf_for_alpha, model_alpha
from imuchar_helpers.analysis.noise_model.problem import Fit, Problem
from imuchar_helpers.analysis.noise_model.results import FitQuality, NoiseModel
from imuchar_helpers.analysis.noise_terms import one_channel

#: A fit is called adequate when its χ² p-value is at least this.
ADEQUATE_P_VALUE = 0.01

#: |normalised residual| above this, on consecutive points, marks a misfit τ range.
MISFIT_Z = 2.0


def p_value(final) -> float:
    """The χ² test's p-value of a final fit (``intervals.FinalFit``) on its own covariance."""
    return float(scipy.stats.chi2.sf(final.chi2, final.dof))


#: The selected model is rescored on every candidate's own covariance where its χ² p-value is under this
#: (``selection.own_scores``): at the 1 % adequacy level, one record in a hundred that the model describes would
#: be rescored by chance (on the independent-sample families a slow Gauss-Markov process then took the long end
#: from K in 2 of 100); a misspecified winner fails far beyond it (p = 10⁻⁵ on the real accelerometer that needed it).
RESCORE_P_VALUE = 1e-3


def fails_clearly(final) -> bool:
    """Whether a final fit fails its own χ² test of fit beyond chance (p < ``RESCORE_P_VALUE``)."""
    return p_value(final) < RESCORE_P_VALUE


def measure_fit_quality(full: AllanResult, one: AllanResult, model: np.ndarray, edf: np.ndarray, chi2: float,
                        dof: int) -> FitQuality:
    """χ², dof, p-value and adequacy, the normalised residuals on ``full``'s τ and the misfit τ ranges."""
    z_fit = scipy.stats.norm.ppf(np.clip(scipy.stats.chi2.cdf(edf * one.avar / model, edf), 1e-12, 1 - 1e-12))
    residuals = np.full(full.tau_s.size, np.nan)
    index = np.searchsorted(full.tau_s, one.tau_s)
    residuals[index] = z_fit
    ranges = []
    bad = np.abs(z_fit) > MISFIT_Z
    start = None
    for i, flag in enumerate(np.append(bad, False)):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            ranges.append((float(one.tau_s[start]), float(one.tau_s[i - 1])))
            start = None
    p_value = float(scipy.stats.chi2.sf(chi2, dof))
    residuals.setflags(write=False)
    return FitQuality(float(chi2), int(dof), p_value, p_value >= ADEQUATE_P_VALUE, tuple(ranges), residuals)


def quality_on_range(full: AllanResult, one: AllanResult, every: Problem, fit: Fit, chi2: float,
                     dof: int) -> FitQuality:
    """The fit quality with normalised residuals on every τ of the range (the fit used a thinned grid)."""
    parts_all = every.parts(fit)
    model_all = np.maximum(sum(parts_all.values()), np.finfo(float).tiny)
    edf_all = edf_for_alpha(every.edf_table, model_alpha(parts_all, every.tau))
    quality = measure_fit_quality(full, one, model_all, edf_all, chi2, dof)
    return quality


def residuals_on(model: NoiseModel, result: AllanResult) -> NoiseModel:
    """``model`` with its normalised residuals evaluated on another grid's curve (``result``, one channel).

    The model is fitted on the dense grid; a report that shows an octave or a user's grid gets the residuals of
    the same model at its own τ (each point's χ² law from its own EDF), so that its panel matches its curve.
    """
    full, _ = one_channel(result, None)
    low, high = model.tau_range_s
    inside = (full.tau_s >= low * (1 - 1e-9)) & (full.tau_s <= high * (1 + 1e-9))
    residuals = np.full(full.tau_s.size, np.nan)
    if inside.any():
        avar_model = np.maximum(model.adev(full.tau_s[inside]) ** 2, np.finfo(float).tiny)
        edf = full.edf[inside]
        residuals[inside] = scipy.stats.norm.ppf(
            np.clip(scipy.stats.chi2.cdf(edf * full.avar[inside] / avar_model, edf), 1e-12, 1 - 1e-12))
    residuals.setflags(write=False)
    return dataclasses.replace(model,
                               fit_quality=dataclasses.replace(model.fit_quality, normalised_residuals=residuals))
