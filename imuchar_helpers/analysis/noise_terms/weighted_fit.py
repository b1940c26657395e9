"""IEEE 952 terms by EDF-weighted non-negative least squares of the model to the Allan variance, and its curves."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.stats

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_terms.definitions import (
    SHAPES,
    TERM_NAMES,
    envelope_upper,
    one_channel,
    term_label,
    unit_system,
)
from imuchar_helpers.analysis.noise_terms.ranges import analysis_range
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import Term, TermSet

#: random walk crossing the flicker floor at 200 s in 4 h records passed in half of 30.
FIT_SIGNIFICANCE_SIGMA = 2.0

#: Empirical factor on the fit's standard deviations: on 30 synthetic white + flicker +
#: random-walk records the scatter of N and B about the truth was 1.4–1.5 times the
#: covariance-based (and one-point-floored) value, the overlapping estimates at
#: different τ being correlated in ways the weighted fit does not model.
FIT_SD_INFLATION = 1.5


def model_adev(terms: TermSet, tau_s, *, symbols=TERM_NAMES) -> np.ndarray:
    """σ(τ) of the IEEE 952 model with the terms' raw coefficients (rate unit).

    For a fit (a set with ``fitted`` coefficients) the fitted coefficients are
    used (also those not resolved), for other sets the resolved values;
    missing terms count as 0.
    """
    tau_s = np.asarray(tau_s, dtype=float)
    total = np.zeros_like(tau_s)
    for symbol in symbols:
        coefficient = _coefficient(terms, symbol)
        total += coefficient**2 * SHAPES[symbol](tau_s)
    return np.sqrt(total)


def term_adev(terms: TermSet, symbol: str, tau_s) -> np.ndarray:
    """σ(τ) of one term alone (rate unit): the −1, −½, 0, +½, +1 lines of the plot."""
    return model_adev(terms, tau_s, symbols=(symbol,))


def _coefficient(terms: TermSet, symbol: str) -> float:
    """The raw coefficient drawn: the fitted one for a fit, else the resolved value (0 if none)."""
    if terms.fitted is not None and symbol in terms.fitted:
        return float(terms.fitted[symbol])
    term = terms.get(symbol)
    return 0.0 if term is None or term.value is None else float(term.value)


def fit_noise_model(
    result: AllanResult,
    *,
    rate_unit: str = "deg/s",
    channel=None,
    terms=TERM_NAMES,
    tau_range_s="auto",
    reweight_iterations: int = 3,
) -> TermSet:
    """IEEE 952 terms by weighted non-negative least squares on the Allan variance.

    Fits σ²(τ_i) = Σ_j c_j·f_j(τ_i), c = (Q², N², B², K², R²) ≥ 0 with
    f = (3/τ², 1/τ, 2 ln 2/π, τ/3, τ²/2), by :func:`scipy.optimize.nnls`.

    Weights: an Allan variance estimate with EDF ν has relative standard
    deviation √(2/ν), so each row is divided by √(2/ν_i)·σ²_model(τ_i). This is
    nmayorov/allan-variance's 1/AVAR weighting, plus the EDF so that the
    few-term long-τ tail counts for what it is worth. The first pass uses the
    measured σ², later passes (``reweight_iterations``) the model's, which
    removes the downward bias of weighting by noisy measurements.

    Uncertainty: covariance of the active coefficients from the weighted
    normal equations, scaled by the reduced χ² when the model misfits (> 1),
    and inflated by √(points / octaves spanned) because overlapping estimates
    less than an octave apart are strongly correlated (a heuristic: one
    independent point per octave). It is floored at the precision of the
    single most informative point (a coefficient carrying the fraction f of
    σ²(τ_i) is known there to √(2/EDF_i)/f): even octave-spaced overlapping
    estimates are correlated, and on white noise the covariance alone comes
    out about 1.5 times too small. The bounds on c_j at the result's
    confidence level (normal quantile) map to √c_j.

    A term is not resolved (value None) when it is fitted to zero, when its
    contribution is never the largest on the measured τ range (the data do
    not constrain it), or when it is within ``FIT_SIGNIFICANCE_SIGMA`` (2, on the inflated standard deviation)
    standard deviations of zero; it then carries the smaller of its fit upper
    bound and the model-free upper bound.

    Parameters
    ----------
    result : AllanResult
        Allan deviation of rate data.
    rate_unit : {"deg/s", "rad/s", "m/s²"}, default "deg/s"
        The unit of the input rate; sets the terms' units (and the report units, :func:`report_terms`).
    channel : int, optional
        Column of a multi-channel result (required then).
    terms : sequence of {"Q", "N", "B", "K", "R"}
        Terms in the model; the others are reported as not resolved.
    tau_range_s : "auto", None or (low, high)
        τ range fitted, see :func:`analysis_range` ("auto" drops a leading
        filter hump, which the model cannot represent).
    reweight_iterations : int, default 3
        Passes with model-based weights after the first.

    Returns
    -------
    TermSet
        The raw coefficients ``Q N B K R`` in the rate unit system (method "fit"), and ``fitted`` (all raw
        coefficients, for the model curve); :func:`report_terms` gives them in report units.

    References
    ----------
    IEEE Std 952-1997 Annex C eq. (C.2); N. Mayorov, allan-variance
    (github.com/nmayorov/allan-variance), ``params_from_avar``.
    """
    _, rate_unit, _, raw_units = unit_system(rate_unit)
    full, _ = one_channel(result, channel)
    one, range_note = analysis_range(full, tau_range_s=tau_range_s)
    chosen = tuple(dict.fromkeys(terms))
    if not chosen or any(symbol not in TERM_NAMES for symbol in chosen):
        raise ImucharError(f"terms={terms!r}: pick one or more of {TERM_NAMES}")
    tau, avar, edf = one.tau_s, one.avar, one.edf
    design = np.column_stack([SHAPES[symbol](tau) for symbol in chosen])
    rel_sd = np.sqrt(2.0 / np.maximum(edf, 1e-12))
    coefficients, weights_avar = _weighted_nnls(design, avar, rel_sd, reweight_iterations)
    variance = _coefficient_variance(design, tau, avar, rel_sd, coefficients, weights_avar)
    z = float(scipy.stats.norm.ppf(0.5 + one.confidence / 2.0))
    dominant = np.argmax(design * coefficients[None, :], axis=1)
    tau_text = f"τ = {tau[0]:.4g}–{tau[-1]:.4g} s"
    method = f"fit: EDF-weighted NNLS of the IEEE 952 model to AVAR over {tau_text}"
    if range_note:
        method += f" ({range_note})"
    fitted_model = _FittedModel(one, chosen, coefficients, variance, z, dominant, tau_text, method)
    result_terms: dict[str, Term] = {}
    fitted: dict[str, float] = {}
    for symbol, raw_unit in zip(TERM_NAMES, raw_units):
        fitted[symbol], result_terms[symbol] = fitted_model.term(symbol, raw_unit)
    return TermSet(result_terms, "fit", rate_unit, (float(tau[0]), float(tau[-1])), fitted=fitted)


def _weighted_nnls(design: np.ndarray, avar: np.ndarray, rel_sd: np.ndarray,
                   reweight_iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """``(coefficients, weights_avar)``: NNLS weighted by the measured σ², then by the model's (reweighting passes)."""
    weights_avar = avar
    for _ in range(1 + max(0, int(reweight_iterations))):
        scale = 1.0 / (rel_sd * weights_avar)
        coefficients, _ = scipy.optimize.nnls(design * scale[:, None], avar * scale, maxiter=50 * design.shape[1])
        model = design @ coefficients
        if not np.all(model > 0):
            break
        weights_avar = model
    return coefficients, weights_avar


def _coefficient_variance(design: np.ndarray, tau: np.ndarray, avar: np.ndarray, rel_sd: np.ndarray,
                          coefficients: np.ndarray, weights_avar: np.ndarray) -> np.ndarray:
    """Variance of each fitted coefficient: the inflated covariance, floored at the single best point's precision."""
    scale = 1.0 / (rel_sd * weights_avar)
    weighted = design * scale[:, None]
    residual = (design @ coefficients - avar) * scale
    active = coefficients > 0
    dof = max(tau.size - int(active.sum()), 1)
    reduced_chi2 = float(residual @ residual) / dof
    octaves = max(math.log2(tau[-1] / tau[0]), 1.0)
    inflation = max(tau.size / (octaves + 1.0), 1.0)
    variance = np.zeros(design.shape[1])
    if active.any():
        normal = weighted[:, active].T @ weighted[:, active]
        covariance = np.linalg.pinv(normal) * max(reduced_chi2, 1.0) * inflation
        variance[active] = np.diag(covariance)
    contributions = design * coefficients[None, :]
    # Never claim more precision than the single most informative point gives: a coefficient
    # carrying the fraction f of σ²(τ_i) is known to √(2/EDF_i)/f there, and neighbouring
    # overlapping estimates are too correlated to add much (the covariance alone is ~1.5× too small).
    model = design @ coefficients
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = contributions / model[:, None]
        one_point_sd = np.where(fraction > 0, coefficients[None, :] * rel_sd[:, None] / fraction, np.inf).min(axis=0)
    variance = np.maximum(variance, np.where(np.isfinite(one_point_sd), one_point_sd, 0.0) ** 2)
    variance *= FIT_SD_INFLATION**2
    return variance


@dataclass(frozen=True)
class _FittedModel:
    """The weighted fit's coefficients and their variances, to turn into terms one symbol at a time."""

    one: AllanResult
    chosen: tuple
    coefficients: np.ndarray
    variance: np.ndarray
    z: float
    dominant: np.ndarray
    tau_text: str
    method: str

    def term(self, symbol: str, raw_unit: str) -> tuple[float, Term]:
        """``(fitted coefficient, term)`` of ``symbol``: resolved, or not with the reason and an upper bound."""
        one, chosen, method, tau_text, tau, dominant = \
            self.one, self.chosen, self.method, self.tau_text, self.one.tau_s, self.dominant
        bound = envelope_upper(one, symbol)
        if symbol not in chosen:
            return 0.0, Term(
                None, None, bound, raw_unit, method,
                f"{term_label(symbol)} left out of the fitted model; value ≤ upper bound")
        j = chosen.index(symbol)
        c = float(self.coefficients[j])
        sd = math.sqrt(max(self.variance[j], 0.0))
        fit_upper = math.sqrt(c + self.z * sd) if c > 0 else None
        if c <= 0:
            return math.sqrt(c), Term(
                None, None, bound, raw_unit, method, f"{term_label(symbol)} fitted to zero; value ≤ upper bound")
        if not np.any(dominant == j):
            return math.sqrt(c), Term(
                None, None, bound, raw_unit, method,
                f"{term_label(symbol)} never dominates on {tau_text}: not constrained by the data; value ≤ upper bound",
            )
        where = tau[dominant == j]
        if c <= FIT_SIGNIFICANCE_SIGMA * sd:
            return math.sqrt(c), Term(
                None, None, bound, raw_unit, method,
                f"{term_label(symbol)} dominates on τ = {where[0]:.4g}–{where[-1]:.4g} s but is within "
                f"{FIT_SIGNIFICANCE_SIGMA:g} standard deviations of zero; value ≤ upper bound",
            )
        return math.sqrt(c), Term(
            math.sqrt(c),
            math.sqrt(max(c - self.z * sd, 0.0)),
            fit_upper,
            raw_unit,
            f"{method}; dominant on τ = {where[0]:.4g}–{where[-1]:.4g} s",
        )
