"""The candidates and the choice between them: penalties, the default set, the pilot's covariance and the scores.

Every candidate is scored on one covariance (that of the fullest power-law model) by χ² plus a penalty per
parameter, a likelihood-ratio test at the 5 % level per term (1 % for the ramp). Where the winner fails its own
test of fit, every candidate is refitted on its own covariance and scored by its Gaussian deviance there, χ² plus
the log-determinant of that covariance (:func:`own_scores`); ``docs/methods/noise-model.md``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.stats

from imuchar_helpers.analysis.noise_model.covariance import Covariance
from imuchar_helpers.analysis.noise_model.intervals import FinalFit, final_fit
from imuchar_helpers.analysis.noise_model.problem import Fit, Problem, discrepancy_variance, nnls, nonzero_fit
from imuchar_helpers.analysis.noise_model.quality import fails_clearly, p_value
from imuchar_helpers.analysis.noise_terms import TERM_NAMES
from imuchar_helpers.errors import ImucharError

#: Criterion penalty of a variance parameter (Q², N², B², K², R², a GM's s²): the 90 % point of χ²₁, the 5 %
#: critical value of the likelihood-ratio test of a variance at zero, whose null law is ½χ²₀ + ½χ²₁ because the
#: parameter sits on the edge of its space (Chernoff 1954; Self and Liang 1987).
VARIANCE_PENALTY = float(scipy.stats.chi2.ppf(0.90, 1))
#: Penalty of the rate ramp R²: the 1 % test of a variance at zero (98 % point of χ²₁). At the long end R and K
#: are nearly collinear, and a spurious ramp takes K with it (a filter then trusts the gyro too much), where a
#: missed ramp only lifts K (conservative); the ramp is held to the stricter test.
RAMP_PENALTY = float(scipy.stats.chi2.ppf(0.98, 1))
#: Penalty of a GM correlation time (an interior parameter, absent under the null): the 95 % point of χ²₁.
TAU_C_PENALTY = float(scipy.stats.chi2.ppf(0.95, 1))


#: The model discrepancy is estimated on the fitted points with at least this many equivalent degrees of freedom.
DISCREPANCY_MIN_EDF = 10.0


def penalty(terms: tuple, n_gm: int) -> float:
    """The criterion's penalty of a candidate: one per variance (the ramp's stricter), one per correlation time."""
    variances = sum(RAMP_PENALTY if t == "R" else VARIANCE_PENALTY for t in terms) + n_gm * VARIANCE_PENALTY
    return variances + n_gm * TAU_C_PENALTY


def candidate_name(terms: tuple, n_gm: int) -> str:
    """A candidate's name: its terms and Gauss-Markov processes joined by ``+`` (e.g. ``"N+B+K+GM1"``)."""
    return "+".join(list(terms) + [f"GM{k + 1}" for k in range(n_gm)])


def parse_candidates(candidates, max_gauss_markov: int) -> list[tuple[tuple, int]]:
    """The candidates as (terms, Gauss-Markov count) pairs: the default set for None, else ``candidates`` parsed."""
    if candidates is None:
        extras = ("Q", "B", "K", "R")
        out = []
        for n_gm in range(max_gauss_markov + 1):
            for r in range(len(extras) + 1):
                for subset in itertools.combinations(extras, r):
                    if "R" in subset and "K" not in subset:
                        continue  # marginality: the τ² term only with the τ term beneath it
                    terms = tuple(t for t in TERM_NAMES if t == "N" or t in subset)
                    out.append((terms, n_gm))
        return out
    out = []
    for spec in candidates:
        parts = spec.split("+") if isinstance(spec, str) else list(spec)
        parts = [str(p).strip() for p in parts if str(p).strip()]
        n_gm = sum(1 for p in parts if p.upper().startswith("GM"))
        terms = tuple(t for t in TERM_NAMES if t in parts)
        unknown = [p for p in parts if p not in TERM_NAMES and not p.upper().startswith("GM")]
        if unknown or (not terms and n_gm == 0):
            raise ImucharError(
                f"candidate {spec!r}: use terms from {TERM_NAMES} and 'GM' (e.g. 'N+B+K' or 'N+K+GM')"
            )
        if n_gm > max_gauss_markov:
            raise ImucharError(
                f"candidate {spec!r} has {n_gm} Gauss-Markov terms; max_gauss_markov is {max_gauss_markov}")
        out.append((terms, n_gm))
    if not out:
        raise ImucharError("candidates is empty; pass None for the default set or e.g. ['N+B+K', 'N+K+GM']")
    return out


def common_covariance(problem: Problem, max_gauss_markov: int) -> Covariance:
    """The covariance every candidate is scored on: that of the pilot, the fullest power-law model with GM terms.

    The pilot starts from a diagonal fit, then takes covariance rounds on the log scale; where its χ² exceeds its
    degrees of freedom, ``problem.discrepancy`` is set (the model discrepancy, :func:`discrepancy_variance`).
    """
    # Pilot: the fullest power-law model, diagonal start, then covariance rounds on the log scale.
    pilot_terms = tuple(t for t in TERM_NAMES if t != "R")
    weights = problem.avar * np.sqrt(2.0 / problem.edf_data)
    c, _ = nnls(np.column_stack([problem.columns[t] / weights for t in pilot_terms]), problem.avar / weights)
    pilot = Fit(pilot_terms, dict(zip(pilot_terms, c)), [], math.inf)
    pilot_gm = min(int(max_gauss_markov), 2) if problem.tc_grid.size else 0
    for _ in range(2):
        cov = problem.covariance(nonzero_fit(pilot))
        pilot, _, _ = problem.refine(problem.fit(pilot_terms, pilot_gm, cov.chol), cov)
    # Model discrepancy (the output chain's shape, a periodic line, a drift: what no candidate is): where the fullest
    # model's χ² exceeds its degrees of freedom, a variance ε² per point that brings χ²/dof to 1 is added (a
    # method-of-moments random effect, DerSimonian and Laird 1986), so that no τ range's sampling precision alone
    # decides the fit; on a record the model describes, ε² = 0 and nothing changes.
    # It is read from the points with at least DISCREPANCY_MIN_EDF degrees of freedom: below, ln σ̂² has a long
    # lower tail that the normal approximation understates, and one low last point is not a model's misfit.
    for _ in range(2):
        cov = problem.covariance(nonzero_fit(pilot))
        precise = cov.edf >= DISCREPANCY_MIN_EDF
        eps2 = discrepancy_variance(problem.log_residual(pilot, cov)[precise], cov.log_cov[np.ix_(precise, precise)],
                                    int(precise.sum()) - len(pilot_terms) - 2 * pilot_gm - len(problem.line_freqs))
        if eps2 <= problem.discrepancy * 1.05:
            break
        problem.discrepancy = eps2
        cov = problem.covariance(nonzero_fit(pilot))
        pilot, _, _ = problem.refine(problem.fit(pilot_terms, pilot_gm, cov.chol), cov)
    return problem.covariance(nonzero_fit(pilot))


def score_candidates(problem: Problem, specs: list, common: Covariance) -> list[tuple]:
    """``(criterion, fit, terms, n_gm, k)`` of every candidate with a degree of freedom left, fitted on ``common``."""
    n = problem.tau.size
    scored = []
    for terms, n_gm in specs:
        k = len(terms) + 2 * n_gm + len(problem.line_freqs)
        if k >= n:  # no degree of freedom left for the test of fit
            continue
        fit, _, _ = problem.refine(problem.fit(terms, n_gm, common.chol), common)
        # A τc at its range's edge is kept (τ0/5: white; a third of the record: a random walk over it); the penalty
        # of its two parameters then prefers N or K, which say the same with one.
        scored.append((fit.chi2 + penalty(terms, n_gm), fit, terms, n_gm, k))
    if not scored:
        raise ImucharError(
            f"fit_selected_model: every candidate has as many parameters as the {n} τ points fitted; "
            f"use a longer record or fewer terms"
        )
    return scored


def log_determinant(problem: Problem, cov: Covariance) -> float:
    """Ln det of a log-scale covariance of the fit (the sampling covariance plus the model discrepancy)."""
    lower = np.linalg.cholesky(cov.log_cov + problem.discrepancy * np.eye(problem.tau.size))
    return float(2.0 * np.sum(np.log(np.diag(lower))))


def own_scores(problem: Problem, scored: list, common: Covariance, confidence: float) -> list[tuple]:
    """``(criterion, final, terms, n_gm, k)``: each candidate refitted on its own covariance and scored there.

    The criterion is the Gaussian deviance of ln σ̂² under the candidate, χ² + ln det Σ(θ̂), less the pilot's
    ln det Σ (a constant, so that it reads on χ²'s scale), plus its penalty.
    A candidate's covariance depends on its terms (the EDF and the correlations follow the model's noise type at
    each τ), so χ² on another model's covariance can misrank two candidates: on a real accelerometer axis whose
    curve flattens between 200 and 800 s before it rises, the pilot's covariance ranked N+B+K above N+B+K with a
    slow Gauss-Markov process (χ² 33 against 28), whose own covariances give 52 against 28, the first model then
    running 1.5–1.9× above the curve for half a decade. The log-determinant is the part of the likelihood a χ²
    on a changing covariance leaves out: without it a model could win by widening its own errors.
    """
    out, reference = [], log_determinant(problem, common)
    for _, fit, terms, n_gm, k in scored:
        final = final_fit(problem, fit, terms, n_gm, confidence)
        deviance = final.fit.chi2 + log_determinant(problem, final.cov) - reference
        out.append((deviance + penalty(terms, n_gm), final, terms, n_gm, k))
    return out


def choose(problem: Problem, specs: list, common: Covariance,
           confidence: float) -> tuple[list, int, FinalFit, tuple | None]:
    """``(scored, best, final, rescored_from)``: every candidate scored, the winner's index and its final fit.

    The candidates are scored on ``common``; where the winner, refitted on its own covariance, fails its test of
    fit beyond chance (``quality.RESCORE_P_VALUE``), all are scored again on their own (:func:`own_scores`), and
    ``rescored_from`` is the first winner's name and p-value (else None).
    """
    scored = score_candidates(problem, specs, common)
    best = int(np.argmin([s[0] for s in scored]))
    _, fit, terms, n_gm, _ = scored[best]
    final = final_fit(problem, fit, terms, n_gm, confidence)
    if not fails_clearly(final):
        return scored, best, final, None
    rescored_from = (candidate_name(terms, n_gm), p_value(final))
    rescored = own_scores(problem, scored, common, confidence)
    best = int(np.argmin([s[0] for s in rescored]))
    final = rescored[best][1]
    return [(crit, f.fit, t, g, k) for crit, f, t, g, k in rescored], best, final, rescored_from
