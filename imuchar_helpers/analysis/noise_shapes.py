"""Closed forms of the noise model: the Gauss-Markov Allan variance (continuous and sampled AR(1))
and the Whittle bound.

Beneath :mod:`~imuchar_helpers.analysis.noise_model`, which exports :func:`gauss_markov_avar` and
:func:`precision_limit`; ``docs/methods/noise-model.md`` says how they are used.
"""

from __future__ import annotations

import math

import numpy as np

from imuchar_helpers.errors import ImucharError, positive_number


def gauss_markov_avar(tau_s, sigma: float, tau_c_s: float, tau0_s: float | None = None) -> np.ndarray:
    """Allan variance of a first-order Gauss-Markov process (exact closed form).

    ``σ²_A(τ) = (σ τc/τ)²·(2τ/τc − 3 + 4 e^{−τ/τc} − e^{−2τ/τc})`` for a process
    with autocorrelation ``σ² exp(−|t|/τc)`` (IEEE 952 eq. C.23 with
    q_c² = 2σ²/τc; El-Sheimy et al. 2008 eq. 10). Evaluated with a series for
    τ ≪ τc, where the bracket cancels to (2/3)(τ/τc)³.

    Parameters
    ----------
    tau_s : array_like
        τ, s.
    sigma : float
        Stationary standard deviation (rate unit).
    tau_c_s : float
        Correlation time, s.
    tau0_s : float, optional
        Sample interval, s: the sampled process (an AR(1) sequence, exact at every τ = mτ0 and for τc below
        τ0 too) instead of the continuous-time form.

    Returns
    -------
    numpy.ndarray
        σ²_A(τ), rate unit squared.
    """
    return float(sigma) ** 2 * gm_shape(np.asarray(tau_s, dtype=float), float(tau_c_s), tau0_s)


def precision_limit(n: int, fs: float, *, Q: float = 0.0, N: float = 0.0, B: float = 0.0, K: float = 0.0,
                    R: float = 0.0, gauss_markov=()) -> dict[str, float]:
    """The best relative precision any estimator can reach on a record: the Whittle Cramér-Rao bound.

    For a Gaussian record of ``n`` samples at ``fs`` Hz with the given terms
    (IEEE 952 coefficients in the rate unit: Q in U·s, N in U/√s... as
    :func:`fit_selected_model` reports them; ``gauss_markov`` a sequence of
    ``(sigma, tau_c_s)``), the periodogram ordinates at the Fourier
    frequencies f_j = j·fs/n are asymptotically independent with
    E = S(f_j) and Var(ln) = 1, so the Fisher information of the log
    coefficients is Σ_j ∇ln S(f_j) ∇ln S(f_j)ᵀ (Whittle 1953; Brockwell and
    Davis 1991, sec. 10.8). Its inverse bounds the variance of any unbiased
    estimator. The two-sided rate spectra are N², B²/(2π f), (K/2π)²/f²,
    (2π f)²·Q²/fs, R²/(2π f)³ and 2σ²τc/(1 + (2π f τc)²), which give the
    Allan variances of :data:`~imuchar_helpers.analysis.noise_terms.SHAPES` and :func:`gauss_markov_avar`.

    Returns
    -------
    dict
        Standard deviation of ln(estimate/truth) per term present (``"Q"``,
        ``"N"``, ``"B"``, ``"K"``, ``"R"``, ``"GM1 σ"``, ``"GM1 τc"``, ...): the
        smallest relative spread of that term.

    Examples
    --------
    White noise alone: σ is known to 1/√(2n), whatever its level.

    >>> limit = precision_limit(20_000, 100.0, N=0.01)
    >>> round(limit["N"] * (2 * 20_000) ** 0.5, 3)
    1.0
    """
    n = int(n)
    fs = positive_number(fs, "precision_limit: fs [Hz]")
    if n < 4:
        raise ImucharError(f"precision_limit: n = {n}; give at least 4 samples")
    f = np.arange(1, n // 2 + 1) * (fs / n)
    w = 2.0 * math.pi * f
    parts = {}
    if Q:
        parts["Q"] = w**2 * Q**2 / fs
    if N:
        parts["N"] = np.full_like(f, N**2)
    if B:
        parts["B"] = B**2 / w
    if K:
        parts["K"] = K**2 / w**2
    if R:
        parts["R"] = R**2 / w**3
    tau_parts = {}
    for g, (sigma, tau_c) in enumerate(gauss_markov, start=1):
        x = (w * tau_c) ** 2
        parts[f"GM{g} σ"] = 2.0 * sigma**2 * tau_c / (1.0 + x)
        tau_parts[f"GM{g} τc"] = parts[f"GM{g} σ"] * (1.0 - x) / (1.0 + x)  # ∂S/∂ln τc
    if not parts:
        raise ImucharError("precision_limit: give at least one nonzero term")
    total = sum(parts.values())
    gradients = {name: part / total for name, part in (parts | tau_parts).items()}
    names = list(gradients)
    g = np.array(list(gradients.values()))
    information = g @ g.T
    covariance = np.linalg.pinv(information)
    # θ = ln(coefficient²) for the variances (ln σ = θ/2), θ = ln τc for a correlation time.
    return {name: float(math.sqrt(max(covariance[i, i], 0.0)) * (1.0 if name.endswith("τc") else 0.5))
            for i, name in enumerate(names)}


def gm_shape(tau: np.ndarray, tau_c: float, tau0: float | None = None) -> np.ndarray:
    """σ²_A/σ² of a first-order Gauss-Markov process: continuous-time form, or the sampled AR(1)'s with ``tau0``.

    With a sample interval ``tau0`` the process is the AR(1) sequence x_k = φ x_{k−1} + e_k, φ = exp(−τ0/τc),
    read at τ = mτ0: σ²_A(m) = (4V(m) − V(2m))/(2m²) with V(m) = m(1+φ)/(1−φ) − 2φ(1−φᵐ)/(1−φ)² the variance
    of a sum of m samples (Guerrier et al. 2013, the GMWM's AR(1) wavelet variance ×2). It is exact for every
    τc, below τ0 too (a filtered, decimated white noise: the sensor's own output chain), and within
    (τ0/τc)² of the continuous form for τc ≫ τ0.
    """
    if tau0 is not None and tau_c < _DISCRETE_TC_LIMIT * tau0:
        return _ar1_shape(tau / tau0, tau0 / tau_c)
    x = tau / tau_c
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        bracket = 2.0 * x - 3.0 + 4.0 * np.exp(-x) - np.exp(-2.0 * x)
        series = (2.0 / 3.0) * x**3 - 0.5 * x**4 + (7.0 / 30.0) * x**5
        bracket = np.where(x < 1e-2, series, bracket)
        return bracket / x**2


#: Below τc = this × τ0 the sampled AR(1) form is used (its cancellation costs under 1e-9 there); above, the continuous
#: one.
_DISCRETE_TC_LIMIT = 1e6


def _ar1_shape(m: np.ndarray, a: float) -> np.ndarray:
    """Allan variance of a unit-variance AR(1) sequence with φ = exp(−a) at averaging factor ``m`` (τ/τ0)."""
    m = np.asarray(m, dtype=float)
    d = -math.expm1(-a)  # 1 − φ
    phi = 1.0 - d

    def v(k):
        return k * (2.0 - d) / d + 2.0 * phi * np.expm1(-a * k) / d**2

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return np.maximum((4.0 * v(m) - v(2.0 * m)) / (2.0 * m**2), 0.0)


def ar1_white_level(tau_c: float, tau0: float) -> float:
    """N²/σ² of a sampled AR(1) at long τ: τ0(1+φ)/(1−φ) (2τc for τc ≫ τ0, τ0 for a white sequence)."""
    a = tau0 / tau_c
    d = -math.expm1(-a)
    return tau0 * (2.0 - d) / d


def gm_dshape_dlog_tc(tau: np.ndarray, tau_c: float, tau0: float | None = None) -> np.ndarray:
    """∂ shape/∂ ln τc, by a central difference on the log scale."""
    h = 1e-4
    return (gm_shape(tau, tau_c * math.exp(h), tau0) - gm_shape(tau, tau_c * math.exp(-h), tau0)) / (2 * h)


def line_shape(tau: np.ndarray, freq_hz: float, tau0: float) -> np.ndarray:
    """σ²_A/P of a periodic line of power P (a sinusoid of amplitude √(2P)) at ``freq_hz``, sampled every ``tau0``.

    The mean of m = τ/τ0 samples passes a line at f with gain sin(πfmτ0)/(m sin(πfτ0)), and the difference of two
    adjacent means with 2 sin(πfmτ0); so σ²_A(τ) = 2P sin⁴(πfτ)/(m sin(πfτ0))², IEEE 952's sinusoidal term
    (Std 952-1997, Annex C: Ω0² sin⁴(πf0τ)/(πf0τ)²) in its sampled form, to which it tends for f ≪ 1/τ0.
    """
    tau = np.asarray(tau, dtype=float)
    m = tau / tau0
    return 2.0 * np.sin(np.pi * freq_hz * tau) ** 4 / (m * math.sin(math.pi * freq_hz * tau0)) ** 2
