"""Confidence of the Allan deviation: Greenhall's EDF per τ and the χ² bounds (NIST SP 1065 sec. 5.3, eq. 45)."""

from __future__ import annotations

import math

import allantools
import numpy as np
import scipy.stats

from imuchar_helpers.errors import ImucharError

__all__ = ["NOISE_ALPHA", "chi2_bounds", "edf_per_estimate", "resolve_alpha"]

#: Greenhall noise exponents α (S_y(f) ∝ f**α) accepted by ``noise_model``.
NOISE_ALPHA = {
    "white_pm": 2,  # quantization (σ ∝ 1/τ)
    "flicker_pm": 1,
    "white": 0,  # white rate noise: angle / velocity random walk (σ ∝ τ^-½)
    "flicker": -1,  # bias instability (flat σ)
    "random_walk": -2,  # rate random walk (σ ∝ τ^+½)
}


def resolve_alpha(noise_model) -> int | None:
    """Greenhall α for a fixed noise model, or None for "auto"."""
    if isinstance(noise_model, str):
        if noise_model == "auto":
            return None
        if noise_model in NOISE_ALPHA:
            return NOISE_ALPHA[noise_model]
    elif isinstance(noise_model, (int, np.integer)) and not isinstance(noise_model, bool):
        if -2 <= int(noise_model) <= 2:
            return int(noise_model)
    raise ImucharError(
        f"noise_model={noise_model!r} is not known; use one of {sorted(NOISE_ALPHA)}, 'auto' or an int α in -2..2"
    )


def _auto_alpha(tau_s: np.ndarray, adev: np.ndarray) -> np.ndarray:
    """Noise exponent α per τ from the local log-log slope μ/2 of σ(τ): α = −μ − 1.

    The slope is the least-squares slope over ±0.35 decade of τ (at least the
    neighbours), which tames the scatter of single points. It tells white
    rate noise (α = 0), flicker (−1) and random walk (−2) apart. Steeper
    slopes (quantization, σ ∝ 1/τ) are taken as white rate noise too: the
    Allan slope cannot tell white from flicker phase noise (NIST SP 1065
    sec. 5.2.2), and α = 0 gives them fewer degrees of freedom than they have,
    i.e. wider, conservative bounds. Slopes above +½ (rate ramp) are taken as
    random walk, the steepest type the Allan EDF covers.
    """
    alpha = np.zeros(adev.shape, dtype=int)
    if tau_s.size < 2:
        return alpha
    log_tau = np.log10(tau_s)
    log_adev = np.log10(np.maximum(adev, np.finfo(float).tiny))
    n = tau_s.size
    for i in range(n):
        inside = np.flatnonzero(np.abs(log_tau - log_tau[i]) <= 0.35)
        lo, hi = min(inside[0], max(i - 1, 0)), max(inside[-1], min(i + 1, n - 1))
        x = log_tau[lo : hi + 1] - log_tau[lo : hi + 1].mean()
        y = log_adev[lo : hi + 1]
        slope = (x @ (y - y.mean(axis=0))) / (x @ x)
        mu = np.clip(np.round(2.0 * slope), -1, 1).astype(int)
        alpha[i] = -mu - 1
    return alpha


def _edf(alpha: int, m: int, n_phase: int, overlapping: bool) -> float:
    try:
        return float(allantools.edf_greenhall(alpha=alpha, d=2, m=int(m), N=int(n_phase), overlapping=overlapping))
    except NotImplementedError:
        # allantools lacks Greenhall's white-PM case for the last few τ (r ≤ 2); NIST SP 1065
        # Table 5's simple formula (Stein 1985) covers it, floored at one degree of freedom.
        simple = float(allantools.edf_simple(int(n_phase), int(m), alpha))
        return max(simple, 1.0) if math.isfinite(simple) else 1.0


def chi2_bounds(adev, edf, confidence: float):
    """χ² confidence bounds on a deviation (NIST SP 1065 eq. 45; as ``allantools.confidence_interval``).

    Parameters
    ----------
    adev : array_like
        Deviations σ, any unit.
    edf : array_like
        Equivalent degrees of freedom, broadcastable against ``adev``.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    (lower, upper) : tuple of numpy.ndarray
        Bounds in the unit of ``adev``: σ·√(edf/χ²_{1−p/2}) and σ·√(edf/χ²_{p/2}).
    """
    adev = np.asarray(adev, dtype=float)
    edf = np.asarray(edf, dtype=float)
    tail = min(abs(confidence), abs(confidence - 1.0)) / 2.0
    chi2_low = scipy.stats.chi2.ppf(tail, edf)
    chi2_high = scipy.stats.chi2.ppf(1.0 - tail, edf)
    return adev * np.sqrt(edf / chi2_high), adev * np.sqrt(edf / chi2_low)


def edf_per_estimate(ms: np.ndarray, n_phase: int, overlapping: bool, alpha_fixed: int | None, noise_model,
                     tau_s: np.ndarray, adev: np.ndarray) -> tuple[np.ndarray, str]:
    """Greenhall's EDF of every (τ, channel) estimate of ``adev`` (n_tau, n_channels), and the noise model's name.

    ``alpha_fixed`` is :func:`resolve_alpha` of ``noise_model``. With a fixed model the EDF depends only on
    (m, N), so it is computed once per τ for all channels; with ``"auto"`` (``alpha_fixed`` None) once per
    (m, α) met, α per τ and channel from :func:`_auto_alpha`.
    """
    n_channels = adev.shape[1]
    if alpha_fixed is not None:
        edf_per_tau = np.array([_edf(alpha_fixed, m, n_phase, overlapping) for m in ms])
        edf = np.repeat(edf_per_tau[:, None], n_channels, axis=1)
        model_name = noise_model if isinstance(noise_model, str) else f"alpha={alpha_fixed}"
    else:
        alphas = _auto_alpha(tau_s, adev)
        cache: dict[tuple[int, int], float] = {}
        edf = np.empty_like(adev)
        for (j, column), alpha in np.ndenumerate(alphas):
            key = (int(ms[j]), int(alpha))
            if key not in cache:
                cache[key] = _edf(key[1], key[0], n_phase, overlapping)
            edf[j, column] = cache[key]
        model_name = "auto"
    return edf, model_name
