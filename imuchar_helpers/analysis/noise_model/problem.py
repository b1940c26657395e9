"""One channel's fit: the fitted τ points, the candidate fit for a fixed covariance and its log-scale GLS refinement.

``docs/methods/noise-model.md`` describes the estimator (points, fit, model discrepancy).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.special

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_model.covariance import (
    Covariance,
    Spectral,
    edf_for_alpha,
    for_alpha,
    greenhall_edf_table,
    log_bias_table,
    model_alpha,
    record_length,
    whitener,
)
from imuchar_helpers.analysis.noise_shapes import gm_dshape_dlog_tc, gm_shape, line_shape
from imuchar_helpers.analysis.noise_terms import SHAPES, TERM_NAMES, subset

#: Correlation-time grid of the GM profile, points per decade.
_GM_GRID_PER_DECADE = 5

#: Largest GM correlation time as a share of the record's length: a third of it (beyond, the process is a
#: random walk over the whole record; near it, K and the GM compete and the penalty prefers K).
GM_TAU_C_MAX_SHARE = 1.0 / 3.0

#: Smallest GM correlation time as a share of the sample interval τ0: the sampled AR(1) form holds below τ0,
#: where the process is the output chain's filtered white noise (φ = e⁻⁵ at this edge: white to 0.7 %).
GM_TAU_C_MIN_SHARE = 0.2

#: Two GM processes must have correlation times at least this factor apart (else they are one).
_GM_SEPARATION = 3.0

#: Points fitted have at least this many equivalent degrees of freedom. Below two, the χ² density of σ̂² is
#: unbounded at zero and ln σ̂² has a long lower tail that the GLS's normal approximation of ln χ²_ν badly
#: understates (a single low last point whitened to |r| > 10); such points keep their residual, outside the fit.
MIN_FIT_EDF = 2.0

#: The fit uses at most this many τ points per decade (adjacent dense points are nearly redundant).
FIT_POINTS_PER_DECADE = 5


def thin_indices(tau: np.ndarray) -> np.ndarray:
    """Indices of τ at least 1/``FIT_POINTS_PER_DECADE`` decade apart, first and last kept."""
    step = 1.0 / FIT_POINTS_PER_DECADE
    keep, last = [0], math.log10(tau[0])
    for i in range(1, tau.size - 1):
        if math.log10(tau[i]) - last >= step * 0.999:
            keep.append(i)
            last = math.log10(tau[i])
    if tau.size > 1:
        if math.log10(tau[-1]) - last < 0.5 * step and len(keep) > 1:
            keep[-1] = tau.size - 1
        else:
            keep.append(tau.size - 1)
    return np.array(keep)


@dataclass
class Fit:
    """One candidate's fit: its terms, their variance coefficients, its Gauss-Markov (s², τc) pairs and χ².

    ``lines`` holds the power of each of the problem's periodic lines (the same in every candidate).
    """

    terms: tuple
    coefficients: dict  # variance coefficients (Q², N², ...)
    gms: list  # [(variance s², τc)]
    chi2: float
    at_floor: set = field(default_factory=set)
    lines: list = field(default_factory=list)  # [power P] of each periodic line, in the problem's order


class Problem:
    """One channel's fit data: τ, measured AVAR, EDF tables, spectral grid, the periodic lines' frequencies.

    Each periodic line (``lines``, Hz: :mod:`imuchar_helpers.analysis.periodic_lines`) is a column of known shape
    and free power in every candidate: it is found in the spectrum, so the selection does not test it.
    """

    def __init__(self, one: AllanResult, fs: float, *, spectral: bool = True, edf_table=None, lines=()):
        self.tau = one.tau_s.astype(float)
        self.avar = one.avar.astype(float)
        self.n_terms = one.n_terms
        self.edf_data = one.edf.astype(float)
        self.n_phase = record_length(one)
        self.m = one.m
        self.overlapping = one.overlapping
        self.edf_table = greenhall_edf_table(one.m, self.n_phase, one.overlapping) if edf_table is None else edf_table
        self.spectral = Spectral(self.tau, fs, one.n_terms) if spectral else None
        self.columns = {name: SHAPES[name](self.tau) for name in TERM_NAMES}
        self.tau0 = 1.0 / fs
        self.line_freqs = tuple(float(f) for f in lines)
        self.line_columns = [line_shape(self.tau, f, self.tau0) for f in self.line_freqs]
        record_s = self.n_phase / fs
        grid_lo, grid_hi = GM_TAU_C_MIN_SHARE * self.tau0, record_s * GM_TAU_C_MAX_SHARE
        if grid_hi > grid_lo:
            count = max(int(_GM_GRID_PER_DECADE * math.log10(grid_hi / grid_lo)) + 1, 2)
            self.tc_grid = np.geomspace(grid_lo, grid_hi, count)
        else:
            self.tc_grid = np.array([])
        self.tc_bounds = (grid_lo, grid_hi)
        #: Model discrepancy: a variance ε² of ln σ² per fitted point, added to the sampling covariance (0: none).
        self.discrepancy = 0.0

    @functools.cached_property
    def bias_table(self) -> np.ndarray:
        """E[ln σ̂² − ln σ²] per α row and τ.

        Built on the first covariance: a residuals-only problem never needs it.
        """
        return log_bias_table(self.m, self.n_phase, self.overlapping, self.edf_table)

    def parts(self, fit: Fit) -> dict[str, np.ndarray]:
        """The Allan variance of each term of ``fit`` at every τ (Gauss-Markov processes as ``GM1``, ``GM2``, ...)."""
        parts = {name: fit.coefficients[name] * self.columns[name] for name in fit.terms}
        for k, (variance, tau_c) in enumerate(fit.gms):
            parts[f"GM{k + 1}"] = variance * gm_shape(self.tau, tau_c, self.tau0)
        for k, power in enumerate(fit.lines):
            parts[f"SIN{k + 1}"] = power * self.line_columns[k]
        return parts

    def covariance(self, fit: Fit):
        """Covariances of the Allan variance at ``fit``: (linear Cholesky, log Cholesky, log bias, model, EDF).

        Linear: Σ_ij = ρ_ij·(2/ν_i)^½(2/ν_j)^½·σ²_i σ²_j. Log: ln σ̂²_i − ln σ²_i has mean
        ψ(ν/2) − ln(ν/2) and variance ψ'(ν/2) (ln of χ²_ν/ν), with the same correlations.
        """
        parts = self.parts(fit)
        model = np.maximum(sum(parts.values()), np.finfo(float).tiny)
        alpha = model_alpha(parts, self.tau)
        edf = edf_for_alpha(self.edf_table, alpha)
        psd = self.spectral.psd(fit.coefficients, fit.gms)
        rho = self.spectral.correlation(psd)
        sd = model * np.sqrt(2.0 / edf)
        eps2 = self.discrepancy
        chol = whitener(rho * np.outer(sd, sd) + np.diag(eps2 * model**2))
        sd_log = np.sqrt(scipy.special.polygamma(1, edf / 2.0))
        log_cov = rho * np.outer(sd_log, sd_log)
        chol_log = whitener(log_cov + eps2 * np.eye(log_cov.shape[0]))
        bias_log = for_alpha(self.bias_table, alpha)
        return Covariance(chol, chol_log, bias_log, model, edf, log_cov)

    def log_residual(self, fit: Fit, cov: "Covariance") -> np.ndarray:
        """Ln σ̂² − E[ln σ̂²] under ``fit`` at the fitted points (unwhitened)."""
        model = np.maximum(sum(self.parts(fit).values()), np.finfo(float).tiny)
        return np.log(self.avar) - cov.bias_log - np.log(model)

    def start_point(self, start: Fit) -> tuple[list, list, list]:
        """θ at ``start`` and its bounds: ln of each variance (terms, GM s², lines' P) within 1e-10..1e3 of the
        largest the curve allows alone, and ln τc within the GM range.
        """
        terms, n_l = start.terms, len(self.line_columns)
        ceiling = {t: float(np.min(self.avar / self.columns[t])) for t in terms}
        theta0, lower, upper = [], [], []
        for t in terms:
            c = start.coefficients.get(t, 0.0)
            cap = ceiling[t]
            theta0.append(math.log(max(c, 1e-3 * cap)))
            lower.append(math.log(1e-10 * cap))
            upper.append(math.log(1e3 * cap))
        for variance, tau_c in start.gms:
            cap = float(np.min(self.avar / np.maximum(gm_shape(self.tau, tau_c, self.tau0), 1e-300)))
            theta0.append(math.log(max(variance, 1e-3 * cap)))
            lower.append(math.log(1e-10 * cap))
            upper.append(math.log(1e3 * cap))
        lo_tc, hi_tc = math.log(self.tc_bounds[0]), math.log(self.tc_bounds[1])
        for _, tau_c in start.gms:
            theta0.append(min(max(math.log(tau_c), lo_tc), hi_tc))
            lower.append(lo_tc)
            upper.append(hi_tc)
        start_lines = list(start.lines) + [0.0] * (n_l - len(start.lines))
        for power, column in zip(start_lines, self.line_columns):
            cap = float(np.min(self.avar / np.maximum(column, 1e-300)))
            theta0.append(math.log(max(power, 1e-3 * cap)))
            lower.append(math.log(1e-10 * cap))
            upper.append(math.log(1e3 * cap))
        return theta0, lower, upper

    def refine(self, start: Fit, cov: "Covariance") -> tuple[Fit, np.ndarray, np.ndarray]:
        """GLS on ln σ² from ``start``: (fit with χ² on the log scale, Jacobian of the whitened residual, θ)."""
        terms, n_t, n_g, n_l = start.terms, len(start.terms), len(start.gms), len(self.line_columns)
        theta0, lower, upper = self.start_point(start)
        theta0 = np.clip(theta0, np.array(lower) + 1e-9, np.array(upper) - 1e-9)
        y = np.log(self.avar) - cov.bias_log
        solve = lambda v: cov.chol_log @ v  # noqa: E731

        def pieces(theta):
            c = np.exp(theta[:n_t])
            gv = np.exp(theta[n_t:n_t + n_g])
            gt = np.exp(theta[n_t + n_g:n_t + 2 * n_g])
            lp = np.exp(theta[n_t + 2 * n_g:])
            cols = [c[k] * self.columns[t] for k, t in enumerate(terms)]
            gshape = [gm_shape(self.tau, tc, self.tau0) for tc in gt]
            cols += [gv[g] * gshape[g] for g in range(n_g)]
            cols += [lp[k] * self.line_columns[k] for k in range(n_l)]
            model = np.maximum(np.sum(cols, axis=0), np.finfo(float).tiny)
            return cols, gv, gt, model

        def residual(theta):
            return solve(y - np.log(pieces(theta)[3]))

        def jacobian(theta):
            cols, gv, gt, model = pieces(theta)
            d = [col / model for col in cols[:n_t + n_g]]
            d += [gv[g] * gm_dshape_dlog_tc(self.tau, gt[g], self.tau0) / model for g in range(n_g)]
            d += [col / model for col in cols[n_t + n_g:]]
            return -solve(np.column_stack(d))

        result = scipy.optimize.least_squares(residual, theta0, jac=jacobian, bounds=(lower, upper), method="trf",
                                              x_scale=1.0, max_nfev=200)
        theta = result.x
        c = np.exp(theta[:n_t])
        gms = [(float(np.exp(theta[n_t + g])), float(np.exp(theta[n_t + n_g + g]))) for g in range(n_g)]
        lines = [float(np.exp(theta[n_t + 2 * n_g + k])) for k in range(n_l)]
        chi2 = float(result.fun @ result.fun)
        fit = Fit(terms, dict(zip(terms, map(float, c))), gms, chi2, lines=lines)
        # Terms at their lower bound are absent (their contribution is negligible everywhere).
        fit.at_floor = {t for k, t in enumerate(terms) if theta[k] <= lower[k] + 1e-6}
        fit.at_floor |= {f"GM{g}" for g in range(n_g) if theta[n_t + g] <= lower[n_t + g] + 1e-6}
        fit.at_floor |= {f"SIN{k}" for k in range(n_l) if theta[n_t + 2 * n_g + k] <= lower[n_t + 2 * n_g + k] + 1e-6}
        return fit, jacobian(theta), theta

    def fit(self, terms: tuple, n_gm: int, chol) -> Fit:
        """Best fit of a candidate for a fixed covariance (Cholesky factor ``chol``)."""
        y = chol @ self.avar
        n_t, n_l = len(terms), len(self.line_columns)
        base = [chol @ self.columns[name] for name in terms] + [chol @ column for column in self.line_columns]
        if n_gm == 0:
            c, chi2 = nnls(np.column_stack(base), y)
            return Fit(terms, dict(zip(terms, c[:n_t])), [], chi2, lines=[float(p) for p in c[n_t:]])
        if self.tc_grid.size == 0:
            return Fit(terms, {name: 0.0 for name in terms}, [], math.inf, lines=[0.0] * n_l)
        gm_cols = {tc: chol @ gm_shape(self.tau, tc, self.tau0) for tc in self.tc_grid}

        def objective(tcs):
            cols = base + [gm_cols[tc] if tc in gm_cols else
                           chol @ gm_shape(self.tau, tc, self.tau0) for tc in tcs]
            return nnls(np.column_stack(cols), y)

        best = (math.inf, None)
        grid = self.tc_grid if n_gm == 1 else self.tc_grid[::2] if n_gm == 2 else self.tc_grid[::3]
        for tcs in itertools.combinations(grid, n_gm):
            if n_gm > 1 and any(b / a < _GM_SEPARATION for a, b in zip(tcs, tcs[1:])):
                continue
            _, chi2 = objective(tcs)
            if chi2 < best[0]:
                best = (chi2, tcs)
        if best[1] is None:
            return Fit(terms, {name: 0.0 for name in terms}, [], math.inf, lines=[0.0] * n_l)
        tcs = list(best[1])  # the log-scale GLS (refine) then frees every τc
        c, chi2 = objective(tcs)
        coefficients = dict(zip(terms, c[:n_t]))
        gms = [(float(v), float(tc)) for v, tc in zip(c[n_t + n_l:], tcs)]
        return Fit(terms, coefficients, gms, chi2, lines=[float(p) for p in c[n_t:n_t + n_l]])


def nnls(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Non-negative least squares of ``y`` on the columns of ``a`` (scaled to unit norm): the coefficients and χ²."""
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0] = 1.0
    c, residual = scipy.optimize.nnls(a / norms, y, maxiter=50 * a.shape[1])
    return c / norms, float(residual**2)


#: The model discrepancy ε (sd of ln σ² per point) is estimated only where χ²/dof exceeds this.
DISCREPANCY_CHI2_RATIO = 2.0


def discrepancy_variance(residual: np.ndarray, log_cov: np.ndarray, dof: int) -> float:
    """ε² ≥ 0 with r'(C + ε²I)⁻¹r = dof (0 where χ² ≤ ``DISCREPANCY_CHI2_RATIO`` × dof already)."""
    dof = max(int(dof), 1)
    lam, q = np.linalg.eigh(log_cov)
    lam = np.maximum(lam, 1e-300)
    w = (q.T @ residual) ** 2

    def chi2(e2):
        return float(np.sum(w / (lam + e2)))

    if chi2(0.0) <= DISCREPANCY_CHI2_RATIO * dof:
        return 0.0
    lo, hi = 1e-12, max(float(np.sum(w)) / dof, 1e-10) * 4.0
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if chi2(mid) > dof else (lo, mid)
    return hi


def nonzero_fit(fit: Fit) -> Fit:
    """The fit without terms at zero or at their floor (for the covariance); N kept at least tiny."""
    terms = tuple(t for t in fit.terms if fit.coefficients.get(t, 0.0) > 0 and t not in fit.at_floor)
    coefficients = {t: fit.coefficients[t] for t in terms}
    gms = [(v, tc) for g, (v, tc) in enumerate(fit.gms) if v > 0 and f"GM{g}" not in fit.at_floor]
    if not terms and not gms:
        terms, coefficients = ("N",), {"N": 1e-300}
    return Fit(terms, coefficients, gms, fit.chi2, lines=list(fit.lines))


def fit_problems(one: AllanResult, fs: float, lines=()) -> tuple[Problem, Problem]:
    """``(problem, every)``: the thinned τ fitted, and every τ of the range (for the residuals only).

    Fitted: the thinned τ whose EDF is at least ``MIN_FIT_EDF`` (at least three points). Every τ of the range gets
    a residual, with Greenhall's EDF interpolated (in log τ) from the thinned points.
    """
    thin = thin_indices(one.tau_s)
    table = greenhall_edf_table(one.m[thin], record_length(one), one.overlapping)
    fitted = (one.edf[thin] >= MIN_FIT_EDF) | (np.arange(thin.size) < 3)
    problem = Problem(subset(one, thin[fitted]), fs, edf_table=table[:, fitted], lines=lines)
    log_tau = np.log(one.tau_s)
    every_table = np.exp(np.array([np.interp(log_tau, log_tau[thin], np.log(row)) for row in table]))
    every = Problem(one, fs, spectral=False, edf_table=every_table, lines=lines)
    return problem, every
