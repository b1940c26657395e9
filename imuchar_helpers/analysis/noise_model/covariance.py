"""Covariance of the overlapping Allan-variance estimates under a model: Greenhall EDF, log bias, spectral correlation.

A point's variance is 2σ⁴/ν with ν Greenhall's EDF at the model's local noise exponent; the correlation between two
τ comes from the model spectrum (the long-record covariance of quadratic forms); ``docs/methods/noise-model.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import allantools
import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from imuchar_helpers.analysis import avar_law
from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.errors import ImucharError

#: Frequency points per octave of the correlation integral.
_FREQ_PER_OCTAVE = 32

#: Above f·τ = this, the Allan transfer function is replaced by its average over an oscillation.
_OSC_LIMIT = 6.0

#: Greenhall noise exponents α tabulated for the EDF (white PM 2 … random walk −2), interpolated between.
_ALPHAS = (2, 1, 0, -1, -2)

def record_length(one: AllanResult) -> int:
    """Number of phase points N + 1 behind the result (from the overlapping term counts)."""
    if one.overlapping:
        return int(one.n_terms[0] + 2 * one.m[0])
    return int((one.n_terms[0] + 1) * one.m[0] + 1)


def greenhall_edf_table(ms: np.ndarray, n_phase: int, overlapping: bool) -> np.ndarray:
    """Greenhall EDF for α = 2, 1, 0, −1, −2 (rows) at each m (columns)."""
    table = np.empty((len(_ALPHAS), ms.size))
    for a, alpha in enumerate(_ALPHAS):
        for j, m in enumerate(ms):
            try:
                value = allantools.edf_greenhall(alpha=alpha, d=2, m=int(m), N=int(n_phase), overlapping=overlapping)
            except NotImplementedError:
                value = allantools.edf_simple(int(n_phase), int(m), alpha)
            table[a, j] = max(float(value), 1.0) if math.isfinite(float(value)) else 1.0
    return table


#: Points with N/m at most this (EDF under about 40) take the exact law of ln σ̂² (:mod:`avar_law`); beyond it the
#: χ²_ν law's ψ(ν/2) − ln(ν/2) is within 0.002 of it.
EXACT_LAW_MAX_RATIO = 40.0


def log_bias_table(ms: np.ndarray, n_phase: int, overlapping: bool, edf_table: np.ndarray) -> np.ndarray:
    """E[ln σ̂² − ln σ²] for α = 2, 1, 0, −1, −2 (rows) at each m: exact for the few-EDF points, else χ²_ν's."""
    table = avar_law.chi2_log_bias(edf_table)
    if not overlapping:
        return table
    for j, m in enumerate(ms):
        if (n_phase - 1) / m > EXACT_LAW_MAX_RATIO:
            continue
        for a, alpha in enumerate(_ALPHAS):
            if alpha in avar_law.LAW_ALPHAS:
                table[a, j] = avar_law.log_bias(int(alpha), int(m), int(n_phase))
    return table


def model_alpha(parts: dict[str, np.ndarray], tau: np.ndarray) -> np.ndarray:
    """Continuous noise exponent α per τ from the model's local variance slope s = d ln σ²/d ln τ.

    Periodic lines (``SIN1``, ...) are left out: they are deterministic, and their ripple would make the slope
    swing between its limits.
    """
    stochastic = [part for name, part in parts.items() if not name.startswith("SIN")]
    total = sum(stochastic) if stochastic else sum(parts.values())
    log_tau = np.log(tau)
    if tau.size > 1:
        s = np.gradient(np.log(total), log_tau)
    else:
        s = np.zeros_like(tau)
    # white rate (s = −1) → α = 0, flicker (0) → −1, random walk (+1) → −2; σ ∝ 1/τ (s = −2) → α = 2 (white PM).
    alpha = np.where(s >= -1.0, -s - 1.0, -2.0 * (s + 1.0))
    return np.clip(alpha, -2.0, 2.0)


def edf_for_alpha(table: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Ln EDF interpolated linearly between the integer α rows of ``table``."""
    return np.exp(for_alpha(np.log(table), alpha))


def for_alpha(table: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``table`` (rows α = 2..−2) interpolated linearly in α at each column's ``alpha``."""
    grid = np.array(_ALPHAS, dtype=float)[::-1]  # increasing: −2..2
    rows = table[::-1]
    out = np.empty(alpha.size)
    for j, a in enumerate(alpha):
        out[j] = np.interp(a, grid, rows[:, j])
    return out


#: Exponent of the sum-length ratio applied to the spectral correlation (0.5 in asymptotic theory).
N_RATIO_POWER = 0.0


class Spectral:
    """Allan transfer functions on a frequency grid, for the correlation integral."""

    def __init__(self, tau: np.ndarray, fs: float, n_terms=None):
        self.tau = tau
        self.n_terms = n_terms
        self.tau0 = 1.0 / fs
        f_lo, f_hi = 0.01 / tau.max(), 0.5 * fs
        count = max(int(_FREQ_PER_OCTAVE * math.log2(f_hi / f_lo)), 16)
        self.f = np.geomspace(f_lo, f_hi, count)
        weights = np.gradient(np.log(self.f)) * self.f  # df
        x = np.pi * self.f[None, :] * tau[:, None]
        exact = 4.0 * np.sin(x) ** 4 / x**2
        envelope = 4.0 * 0.375 / x**2
        smooth = x > np.pi * _OSC_LIMIT
        self.g = np.where(smooth, envelope, exact)
        # Diagonal: the mean of sin⁸ is 35/128, not (3/8)²; the extra for i = j.
        self.g_diag_extra = np.where(smooth, envelope**2 * (35.0 / 128.0 / 0.140625 - 1.0), 0.0)
        self.df = weights

    def psd(self, coefficients: dict[str, float], gms: list[tuple[float, float]]) -> np.ndarray:
        """Two-sided rate PSD of the model (IEEE 952 Table C.1 convention); the ramp R is deterministic (left out)."""
        f = self.f
        w = 2.0 * np.pi * f
        s = np.zeros_like(f)
        s += coefficients.get("Q", 0.0) * w**2 * self.tau0
        s += coefficients.get("N", 0.0)
        s += coefficients.get("B", 0.0) / w
        s += coefficients.get("K", 0.0) / w**2
        for variance, tau_c in gms:
            s += 2.0 * variance * tau_c / (1.0 + (w * tau_c) ** 2)
        return s

    def correlation(self, psd: np.ndarray) -> np.ndarray:
        """The correlation matrix of the Allan variance estimates across τ for the rate PSD ``psd``."""
        weight = psd**2 * self.df
        m = np.einsum("ik,jk->ij", self.g * weight[None, :], self.g)  # small: no BLAS threads
        m[np.diag_indices_from(m)] += self.g_diag_extra @ weight
        d = np.sqrt(np.diag(m))
        rho = m / np.outer(d, d)
        if self.n_terms is not None and N_RATIO_POWER:
            n = self.n_terms.astype(float)
            rho *= (np.minimum.outer(n, n) / np.maximum.outer(n, n)) ** N_RATIO_POWER
        np.fill_diagonal(rho, 1.0)
        return rho


def whitener(cov: np.ndarray) -> np.ndarray:
    """The whitening matrix L⁻¹ of the Cholesky factor L of ``cov`` (a small diagonal jitter if needed).

    An explicit inverse: whitening is then one matrix product, far cheaper than
    repeated triangular solves on these small (≈100 × 100) systems.
    """
    jitter = 0.0
    scale = float(np.mean(np.diag(cov)))
    for _ in range(8):
        try:
            factor = np.linalg.cholesky(cov + jitter * scale * np.eye(cov.shape[0]))
            inverse, info = scipy.linalg.lapack.dtrtri(factor, lower=1)
            if info == 0:
                return inverse
        except np.linalg.LinAlgError:
            jitter = 1e-10 if jitter == 0.0 else jitter * 100.0
    raise ImucharError("noise model: the Allan-variance covariance is not positive definite; check the Allan result")


@dataclass(frozen=True)
class Covariance:
    """The covariances of the Allan variance at one fit: Cholesky factors (linear, log), log bias, model, EDF."""

    chol: np.ndarray  # linear-scale Cholesky factor
    chol_log: np.ndarray  # log-scale Cholesky factor
    bias_log: np.ndarray  # E[ln σ̂² − ln σ²]
    model: np.ndarray
    edf: np.ndarray
    log_cov: np.ndarray | None = None  # the log-scale covariance without the model discrepancy

