"""The law of an overlapping Allan variance estimate where it has few degrees of freedom.

The overlapping estimate at τ = m·τ0 from N + 1 phase points is a quadratic form in Gaussian data,

    σ̂²(τ) = 1 / (2 τ² (N − 2m + 1)) · Σᵢ dᵢ²,     dᵢ = x_{i+2m} − 2 x_{i+m} + x_i,

so σ̂²/σ² is distributed as Σ λₖ zₖ², a weighted sum of independent χ²₁ variables whose weights λₖ are
the eigenvalues of the (normalised) covariance matrix of the dᵢ. The usual χ²_ν law with Greenhall's EDF ν
(Greenhall and Riley 2003; NIST SP 1065 §5.3) matches its mean and variance but not its logarithm's mean:
for random-walk rate noise at τ ≈ T/3 (ν ≈ 1.4) the true E[ln σ̂²/σ²] is −0.66 where ψ(ν/2) − ln(ν/2) says
−0.86, so a fit on ln σ̂² corrected by the χ² value lifts those points by about 20 %.

:func:`log_bias` computes E[ln σ̂²/σ²] from the weights themselves:

    E[ln Q] = ∫₀^∞ (e^{−t} − Πₖ (1 + 2tλₖ)^{−½}) dt / t      (Σλₖ = 1),

the Frullani representation of ln q taken in expectation (the product is the Laplace transform of Q). The
covariance of the dᵢ comes from the generalized covariance of the phase (an intrinsic random function
annihilated by the second difference): −|h| for white rate noise, h² ln|h| for flicker, |h|³ for random walk
(Matheron 1973; the structure functions of NIST SP 1065 Table 5). The sum over i is taken on every s-th i, with
s ≤ m/8, so that the matrix stays small: the dᵢ are smooth over s, and the estimate is the same average.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.linalg
import scipy.special

#: Noise exponents α (rate PSD ∝ f^α) with a law here: white, flicker, random-walk rate noise.
LAW_ALPHAS = (0, -1, -2)

#: At most this many summands after sub-sampling (the eigenproblem's size).
MAX_TERMS = 320
#: At least this many sub-samples per m (the Riemann sum's resolution of dᵢ's correlation).
PER_M = 8

#: Decimals kept of E[ln σ̂²/σ²] (thread-count independent; see :func:`log_bias`).
BIAS_DECIMALS = 9

_U = np.linspace(-25.0, 35.0, 1501)  # ln t grid for the Frullani integral
_T = np.exp(_U)


def _generalized_covariance(alpha: int, h: np.ndarray) -> np.ndarray:
    a = np.abs(h.astype(float))
    if alpha == 0:
        return -a
    if alpha == -1:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(a > 0, a * a * np.log(np.where(a > 0, a, 1.0)), 0.0)
    if alpha == -2:
        return a**3
    raise ValueError(f"no law for α = {alpha}")


def _second_difference_covariance(alpha: int, lags: np.ndarray, m: int) -> np.ndarray:
    """Cov(dᵢ, d_{i+h}) at lags h (samples) for noise α, up to a constant factor."""
    out = np.zeros(lags.size)
    c = (1.0, -2.0, 1.0)
    for a in range(3):
        for b in range(3):
            out += c[a] * c[b] * _generalized_covariance(alpha, lags + (a - b) * m)
    return out


def weights(alpha: int, m: int, n_phase: int) -> np.ndarray:
    """The χ²₁ weights λₖ (summing to one) of σ̂²(m τ0)/σ² for noise α from ``n_phase`` phase points."""
    n_terms = n_phase - 2 * m
    if n_terms < 1:
        raise ValueError(f"m = {m} leaves no second difference in {n_phase} phase points")
    step = max(1, min(m // PER_M, math.ceil(n_terms / MAX_TERMS))) if m >= PER_M else 1
    count = (n_terms - 1) // step + 1
    if count > MAX_TERMS * 2:
        raise ValueError(f"m = {m} of {n_phase} points has too many degrees of freedom for the exact law")
    column = _second_difference_covariance(alpha, np.arange(count) * step, m)
    column /= column[0]
    lam = scipy.linalg.eigvalsh(scipy.linalg.toeplitz(column))
    lam = np.clip(lam, 0.0, None)
    return lam / lam.sum()


def log_mean(lam: np.ndarray) -> float:
    """E[ln Σ λₖ zₖ²] for weights summing to one (the Frullani integral on a ln t grid)."""
    lam = lam[lam > 1e-14 * lam.max()]
    log_m = -0.5 * np.log1p(2.0 * _T[:, None] * lam[None, :]).sum(axis=1)
    integrand = np.exp(-_T) - np.exp(log_m)
    return float(np.trapezoid(integrand, _U))


def edf(lam: np.ndarray) -> float:
    """Satterthwaite's degrees of freedom (Σλ)²/Σλ² of the weights."""
    return float(lam.sum() ** 2 / np.sum(lam**2))


@functools.lru_cache(maxsize=4096)
def log_bias(alpha: int, m: int, n_phase: int) -> float:
    """E[ln σ̂²(m τ0) − ln σ²(m τ0)] for pure noise α, exact to the sub-sampling.

    White rate noise at τ = T/3 (ν = 2.67): the χ²_ν law would give −0.42.

    >>> round(log_bias(0, 1000, 3001), 3)
    -0.325
    >>> round(float(chi2_log_bias(edf(weights(0, 1000, 3001)))), 3)
    -0.419
    """
    # Rounded: the eigenvalues' last bits depend on the BLAS thread count, and a build gives the same bytes on any
    # machine; 1e-9 is far below anything the fit resolves.
    return round(log_mean(weights(alpha, m, n_phase)), BIAS_DECIMALS)


def chi2_log_bias(nu) -> np.ndarray:
    """ψ(ν/2) − ln(ν/2): E[ln χ²_ν/ν], the χ²_ν law's value."""
    nu = np.asarray(nu, dtype=float)
    return scipy.special.digamma(nu / 2.0) - np.log(nu / 2.0)
