"""Values and intervals of the selected model: the final fit, the parameter covariance and each term's interval.

ln θ̂ is about normal and unbiased: the published value is its median times exp(−s²/2) (mean-unbiased), the
68 % interval median·exp(±z·sd) from the GLS covariance; ``docs/methods/noise-model.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.stats

from imuchar_helpers.analysis.noise_model.covariance import Covariance, whitener
from imuchar_helpers.analysis.noise_model.problem import Fit, Problem, nonzero_fit
from imuchar_helpers.analysis.noise_model.results import LineTerm
from imuchar_helpers.analysis.noise_shapes import ar1_white_level
from imuchar_helpers.terms import Term

#: IRLS rounds: covariance from the model, refit.
_ROUNDS = 3

#: The log-normal mean correction is applied up to this standard deviation of ln(value) (a factor e).
MEAN_CORRECTION_MAX_SD = 1.0


def mean_factor(sd_log: float) -> float:
    """exp(−s²/2): turns the median exp(ln θ̂) of a log-normal estimate into one whose mean is unbiased.

    The GLS on ln σ² gives ln θ̂ about normal and unbiased, so θ̂ = exp(ln θ̂) is median-unbiased and its mean
    is θ·exp(s²/2) (Finney 1941): +3.7 % for a rate random walk known to 27 %. The published value divides it
    out; beyond ``MEAN_CORRECTION_MAX_SD`` the normal law of ln θ̂ is not to be trusted and the factor stops there.
    The interval (median·exp(∓z s)) is left as it is.
    """
    s = min(float(sd_log), MEAN_CORRECTION_MAX_SD) if math.isfinite(sd_log) else MEAN_CORRECTION_MAX_SD
    return math.exp(-0.5 * s * s)


def exp_or_inf(x: float) -> float:
    """exp(x), infinite (an unbounded interval, written as null) where it would overflow a float."""
    return math.exp(x) if x < 700.0 else math.inf


@dataclass(frozen=True)
class FinalFit:
    """The selected candidate refitted on its own covariance: fit, covariance, χ², dof and the log parameters' sd."""

    fit: Fit
    cov: Covariance
    chi2: float
    dof: int
    param_cov: np.ndarray
    sd: np.ndarray
    z: float


def final_fit(problem: Problem, fit: Fit, terms: tuple, n_gm: int, confidence: float) -> FinalFit:
    """Final rounds with the selected model's own covariance, then the covariance of its log parameters."""
    n = problem.tau.size
    # Final rounds with the selected model's own covariance.
    for _ in range(_ROUNDS):
        cov = problem.covariance(nonzero_fit(fit))
        fit, jac, theta = problem.refine(fit, cov)
    chi2 = fit.chi2
    n_par = len(terms) + 2 * n_gm + len(problem.line_freqs)
    dof = max(n - n_par, 1)
    # Parameter covariance on θ = (ln Q², ln N², ..., ln s², ln τc): (J'J)⁻¹ of the whitened log residual.
    # Quasi-likelihood scale (McCullagh & Nelder 1989 sec. 9.2): a χ² above its dof widens the intervals.
    param_cov = np.linalg.pinv(jac.T @ jac) * max(1.0, chi2 / dof)
    sd = np.sqrt(np.maximum(np.diag(param_cov), 0.0))
    z = float(scipy.stats.norm.ppf(0.5 + confidence / 2.0))
    if problem.discrepancy > 0:
        # The test of fit is against the sampling error alone: the discrepancy widened the intervals, it does not
        # make a model that misses the curve pass.
        whitened = whitener(cov.log_cov) @ problem.log_residual(fit, cov)
        chi2 = float(whitened @ whitened)
    return FinalFit(fit, cov, chi2, dof, param_cov, sd, z)


def power_law_terms(final: FinalFit, terms: tuple, units: dict) -> dict[str, Term]:
    """The selected IEEE 952 coefficients (those not at their floor) with their intervals, by symbol."""
    fit, sd, z = final.fit, final.sd, final.z
    model_terms = {}
    for j, name in enumerate(terms):
        if name in fit.at_floor:
            continue
        median = math.sqrt(fit.coefficients[name])
        half = 0.5 * z * sd[j]
        model_terms[name] = Term(median * mean_factor(0.5 * sd[j]), median * exp_or_inf(-half),
                                 median * exp_or_inf(half), units[name])
    return model_terms


def gauss_markov_terms(final: FinalFit, n_t: int, n_gm: int, units: dict, tau0: float,
                       first_tau: float) -> tuple[list, list, list]:
    """``(gm_terms, filter_terms, short)``: the Gauss-Markov terms, those of the output filter and their indices.

    A correlation time at or below the fitted range's first τ (``first_tau``) is white noise band-limited by the
    output chain: its term goes to ``filter_terms`` (without the mean correction) and its index to ``short``.
    """
    fit, sd, z = final.fit, final.sd, final.z
    gm_terms, filter_terms, short = [], [], []
    for g, (variance, tau_c) in enumerate(fit.gms):
        if f"GM{g}" in fit.at_floor:
            continue
        sigma = math.sqrt(variance)
        half, spread = 0.5 * z * sd[n_t + g], z * sd[n_t + n_gm + g]
        is_filter = tau_c <= first_tau * (1 + 1e-9)
        factor_s, factor_t = ((1.0, 1.0) if is_filter
                              else (mean_factor(0.5 * sd[n_t + g]), mean_factor(sd[n_t + n_gm + g])))
        term = Term(sigma * factor_s, sigma * exp_or_inf(-half), sigma * exp_or_inf(half), units["B"],
                    tau_c_s=tau_c * factor_t, tau_c_lower_s=tau_c * exp_or_inf(-spread),
                    tau_c_upper_s=tau_c * exp_or_inf(spread), tau0_s=tau0)
        (filter_terms if is_filter else gm_terms).append(term)
        if is_filter:
            short.append(g)
    return gm_terms, filter_terms, short


def line_terms(final: FinalFit, n_t: int, n_gm: int, freqs: tuple, unit: str, tau0: float) -> list:
    """The periodic lines of the fit, each as a :class:`~imuchar_helpers.analysis.noise_model.results.LineTerm`.

    The amplitude √(2P) with its interval from the GLS's sd of ln P (the line's θ follows the Gauss-Markov ones).
    """
    fit, sd, z = final.fit, final.sd, final.z
    out = []
    for k, (freq, power) in enumerate(zip(freqs, fit.lines)):
        if f"SIN{k}" in fit.at_floor or power <= 0:
            continue
        amplitude, half = math.sqrt(2.0 * power), 0.5 * z * sd[n_t + 2 * n_gm + k]
        out.append(LineTerm(freq, amplitude, amplitude * exp_or_inf(-half), amplitude * exp_or_inf(half), unit, tau0))
    return out


def white_level(final: FinalFit, terms: tuple, n_gm: int, short: list, units: dict,
                tau0: float) -> tuple[float, Term]:
    """``(white_fitted, N)``: the plain white N and the white level where the −½ slope holds, with its interval.

    The level is the plain white N² plus each band-limited white's s²·τ0(1+φ)/(1−φ); its interval by the delta
    method on the joint covariance of the log parameters.
    """
    fit, sd, z, param_cov = final.fit, final.sd, final.z, final.param_cov
    n_t = len(terms)
    grad = np.zeros(sd.size)
    level = 0.0
    if "N" in terms and "N" not in fit.at_floor:
        j = terms.index("N")
        level += fit.coefficients["N"]
        grad[j] = fit.coefficients["N"]
        white_fitted = math.sqrt(fit.coefficients["N"])
    else:
        white_fitted = 0.0
    for g in short:
        variance, tau_c = fit.gms[g]
        w = ar1_white_level(tau_c, tau0)
        h = 1e-4
        dw = (ar1_white_level(tau_c * math.exp(h), tau0) - ar1_white_level(tau_c * math.exp(-h), tau0)) / (2 * h)
        level += variance * w
        grad[n_t + g] = variance * w
        grad[n_t + n_gm + g] = variance * dw
    grad /= level
    sd_level = math.sqrt(max(float(grad @ param_cov @ grad), 0.0))
    median, half = math.sqrt(level), 0.5 * z * sd_level
    return white_fitted, Term(median * mean_factor(0.5 * sd_level), median * exp_or_inf(-half),
                              median * exp_or_inf(half), units["N"])
