"""One selected noise model per channel: IEEE 952 terms plus Gauss-Markov processes, by GLS on the Allan variance.

The composite model (IEEE Std 952-1997 Annex C, eq. C.2, plus first-order
Gauss-Markov processes, Annex C.1.6) is

.. math::

    \\sigma^2(\\tau) = \\frac{3Q^2}{\\tau^2} + \\frac{N^2}{\\tau} + \\frac{2\\ln 2}{\\pi}B^2
        + \\frac{K^2\\tau}{3} + \\frac{R^2\\tau^2}{2}
        + \\sum_g \\Big(\\frac{s_g\\,T_g}{\\tau}\\Big)^2
          \\Big(\\frac{2\\tau}{T_g} - 3 + 4e^{-\\tau/T_g} - e^{-2\\tau/T_g}\\Big)

where a Gauss-Markov process has stationary standard deviation ``s`` and
correlation time ``T`` (τc). The GM term is the exact Allan variance of an
exponentially correlated process with autocorrelation s²·exp(−|t|/T): IEEE 952
eq. (C.23) written with q_c² = 2s²/T, the same closed form as El-Sheimy, Hou
and Niu (2008) eq. (10) and Vukmirica et al. (2010). It tends to a white-noise
line ``N² = 2 s² T`` for τ ≫ T and to a random-walk line ``K² = 2 s²/T`` for τ ≪ T,
with a maximum σ ≈ 0.62·s at τ ≈ 1.89·T.

Estimator
---------
Generalized least squares on the Allan variance with the full covariance of
the overlapping estimates (a quasi-likelihood; the estimating equations are
unbiased because the covariance is evaluated at the model, not at the
noisy data), iterated:

* **Variances.** A Allan-variance estimate with ν equivalent degrees of
  freedom has variance 2σ⁴/ν (σ̂² ~ σ² χ²_ν/ν). ν comes from Greenhall's
  algorithm (``allantools.edf_greenhall``) for the record length and m, at the
  noise exponent α given by the *model's* local log-log slope (interpolated
  between the pure power laws), so long-τ points keep their true, small EDF
  and are neither cut off nor given the EDF of white noise.
* **Correlations** between τ_i and τ_j come from the model spectrum: for long
  records the covariance of two overlapping Allan-variance estimators tends
  to ``(1/T) ∫ S(f)² G_i(f) G_j(f) df`` with ``G_τ(f) = 4 sin⁴(πfτ)/(πfτ)²``
  the Allan transfer function (two-sided S) and T the span of the sums (the
  long-record covariance of quadratic forms of a Gaussian process,
  Percival 1995 sec. 3, as used for the wavelet variance in Guerrier et al.
  2013). Only the correlation is taken from this integral; the variances
  stay Greenhall's. Against the empirical correlations of 300 simulated
  records per noise type (white, flicker, random walk; 2·10⁴ samples) it
  agrees to ±0.05 on average; the asymptotic theory's extra factor
  √(min(n_i, n_j)/max(n_i, n_j)) for sums of unequal length made the long-τ
  correlations too small (finite-record effects) and is not applied.
  The rate ramp R is treated like the other terms (its share of σ² given
  the EDF of the stochastic type at that slope).
* **Points.** The curve (after a leading filter hump, see
  :func:`~imuchar_helpers.analysis.noise_terms.analysis_range`) thinned to
  ``FIT_POINTS_PER_DECADE`` (5) τ per decade for the fit: neighbouring points
  of a dense grid are correlated above 0.9 and add ill-conditioning, not
  information. Points with fewer than ``MIN_FIT_EDF`` (2) equivalent degrees
  of freedom (the last one or two τ, near half the record) are left out of
  the fit: below two degrees of freedom the χ² density of σ̂² is unbounded at
  zero, and the long lower tail of ln σ̂² is far outside the normal
  approximation the GLS makes (in one of 30 simulated 5 h records such a
  low point whitened to a residual of −13 and dominated χ²). Residuals are given
  on every point, these included.
* **Fit.** Q², N², B², K², R² and the GM variances s² are linear in σ²; with
  the covariance fixed, starting values come from non-negative least squares
  on the whitened linear system, each GM correlation time profiled on a log
  grid; then all parameters (log variances, log τc) are fitted by GLS on
  ln σ̂² − E[ln σ̂²/σ²], ``scipy.optimize.least_squares``, with variance
  ψ'(ν/2) (that of ln χ²_ν/ν). The mean shift E[ln σ̂²/σ²] is the χ²_ν law's
  ψ(ν/2) − ln(ν/2) where ν > 40, and below that the exact value for the
  estimator's own law, a weighted sum of χ²₁ (:mod:`~imuchar_helpers.analysis.avar_law`):
  at ν ≈ 2 for a random walk the χ² value is 0.13 too low, which lifted
  the long end by 13 %. The
  covariance is rebuilt from the fitted model and the fit repeated
  (iteratively reweighted GLS).
* **Selection.** Every candidate (white noise N always, plus any of Q, B, K,
  R and 0 to ``max_gauss_markov`` GM processes) is scored on one common
  covariance (that of the best full power-law fit) by χ² plus a penalty
  per parameter (a generalized information criterion, Nishii 1984) that
  makes the choice a likelihood-ratio test at the 5 % level for each term:
  2.71 per variance (Q², N², B², K², R², a GM's s²), the 5 % critical value
  for a variance tested at zero, on the edge of its parameter space, where
  the null law of the statistic is ½χ²₀ + ½χ²₁ (Self and Liang 1987), and
  3.84 (the 95 % point of χ²₁) per GM correlation time. The rate ramp R is
  held to the 1 % test (5.41): at the long end R and K are nearly collinear,
  and a spurious ramp (about 6 % of the validation records without one) took K
  with it (K at 0–0.4 of the truth), which makes a filter trust the gyro
  too much, while a missed ramp only lifts K. With it, K within 35 % of the
  truth went from 86 to 89 % of 90 Gauss-Markov records; a ramp that dominates
  the long end is still found. The lowest score wins. Two rules keep
  the candidates identifiable: a rate ramp R only together with the rate
  random walk K beneath it (the marginality principle for the polynomial
  σ²(τ) = Σ a_k τᵏ, Nelder 1977), and a candidate whose fitted GM
  correlation time goes to the edge of its range is left out (its τc is not
  resolved: at the long edge the process is a random-walk line, at the short
  edge a white-noise line, which K or N already describe). Long-τ points
  keep their true, small EDF, so a rate random walk of 20–30 deg/h/√h in a
  5 h record is found from them. BIC with an effective number of points
  (k·ln n_eff, n_eff ≈ 10 on a 5 h record) was tried first: its per-term
  penalty of about 2.4 (a 12 % test) let spurious ramps, quantization and
  slow GM terms take the long end from K in 7–37 % of the validation records.
* **Values and intervals.** ln θ̂ is about normal and unbiased, so exp(ln θ̂)
  is the median of the estimate and its mean is θ·exp(s²/2) for a standard
  deviation s of ln θ̂ (Finney 1941): 3–4 % high for a rate random walk known
  to 25 %. The published value is the median times exp(−s²/2) (mean-unbiased;
  s capped at 1), and 68 % (the ADEV result's confidence) intervals come from
  the GLS covariance (J'Σ⁻¹J)⁻¹ of the log parameters, i.e. multiplicative
  intervals median·exp(±z·sd/2) on each coefficient and exp(±z·sd) on τc,
  the covariance scaled by max(1, χ²/dof) (the quasi-likelihood dispersion,
  McCullagh and Nelder 1989 sec. 9.2). Their coverage is measured by
  ``make validate`` (``bench/validate_noise_model.py``), whose table is in
  ``imuchar_helpers/data/noise_model_validation.md`` (:func:`methods_note`).
* **Fit quality.** χ² of the whitened residuals of the selected model with
  n − k degrees of freedom, its p-value, ``adequate = p ≥ 0.01``, and per τ
  the normalised residual Φ⁻¹(F_χ²ν(ν σ̂²/σ²_model)) (exact for the marginal
  χ² law of each point); runs of |residual| > 2 are the misfit τ ranges.

Known limits (measured, see ``make validate``): near ν ≈ 2 the χ² law
overstates the variance of ln σ̂² (2.8 against an exact 1.6 for a random walk
at T/3), so those points are under-weighted. The exact variance (from the
same weights, by the Mellin transform of the Laplace transform) was tried and
made K no better (spread 15.8 → 17.1 % on 40 records, K within 35 % unchanged on 90
weak-K records): ln σ̂² has a long lower tail there that a normal quasi-likelihood
does not see, and the larger χ² variance tempers it. A rate ramp R is given the
scatter of the stochastic type at its slope, though a true ramp has none;
and on a 5 h record the long end cannot always tell a rate random walk from
a slow Gauss-Markov process or from a realization whose walk happens to
stay small, and K's spread is about 20 %, so K of 20–30 deg/h/√h is
resolved and within 35 % in most records, not all (the validation table
gives the share).

Real parts: the output chain
----------------------------
A MEMS part samples internally at a higher rate, low-pass filters (a Bartlett FIR on Analog Devices parts, a
low-order IIR "DLPF" on consumer parts), decimates and quantizes: successive output samples are correlated and
the Allan deviation's first τ lie 10–45 % below the white line N/√τ. Three things make the model read such a curve:

* **The sampled Gauss-Markov process.** Each GM term is the AR(1) sequence x_k = φx_{k−1} + e_k with
  φ = exp(−τ0/τc), whose Allan variance at τ = mτ0 is exact for every τc (:func:`_ar1_shape`, the GMWM's AR(1)
  of Guerrier et al. 2013, times two), below τ0 too. τc ranges from τ0/5 (white to 0.7 %) to a third of the
  record, and a fit at either edge is scored like any other (the penalty of its second parameter then prefers
  N or K, which say the same with one): no GM candidate is dropped at a grid edge, so sums of GM processes
  (two by default, three with ``max_gauss_markov = 3``: the class a multi-signal GMWM study of six ADIS16405
  units selects, Bakalli et al. 2018) are reached. A GM whose τc is at or below the fitted range's first τ is the output
  chain's band-limited white noise: it is reported under ``output_filter`` and its long-τ white level
  s²τ0(1+φ)/(1−φ) joins N², so that **N is the white level where the −½ slope holds** (its interval by the
  delta method on the joint covariance).
* **The lower edge of the fitted range, found from the curve** (:func:`~imuchar_helpers.analysis.noise_terms.analysis_range`):
  where σ at the first τ falls slower than τ^−½ (local slope above −½ + 0.05), the points before the first τ
  from which the slope stays within 0.05 of −½ for a quarter decade are left out: there the part's own filter
  lowers the curve, a feature of the output chain, not a noise term. The note says where and by how much.
* **Model discrepancy.** A real curve has features no candidate makes (the exact FIR shape, a periodic line,
  a temperature drift); with 10⁶ samples the short-τ points are known to 0.1 % and would alone decide the fit.
  Where the fullest model's χ² exceeds twice its degrees of freedom, a variance ε² of ln σ² per fitted point is
  added to the sampling covariance, the value that brings that χ² to its degrees of freedom (a method-of-moments
  random effect, DerSimonian and Laird 1986); selection, fit and intervals then carry it, so intervals include
  model error. On a record the model describes ε = 0 and nothing changes.

Then every published value and interval is clipped to the curve's model-free limits over the fitted range
(:mod:`~imuchar_helpers.analysis.noise_limits`: B ≤ floor/0.6643, N, K, Q, R and each GM σ no higher than
σ(τ) allows at any fitted τ, at the Bonferroni level), and :class:`noise_limits.Trust` says how far the model
follows the curve ("fits", "approximate", "misfit": beyond 25 % outside the 68 % band, where the chapter
publishes the slope method's readings instead).

The estimator is of the same family as the GMWM of Guerrier, Skaloud,
Stebler and Victoria-Feser (2013), whose Haar wavelet variance is half the
Allan variance for these processes: both match model and empirical
variances over scales with an inverse-covariance weight; here the weight is
the model-based covariance of the overlapping Allan estimator and the
EDF is Greenhall's.

References
----------
.. [1] IEEE Std 952-1997, Annex C, eqs. (C.2), (C.23), Table C.1.
.. [2] N. El-Sheimy, H. Hou, X. Niu, "Analysis and modeling of inertial
   sensors using Allan variance", IEEE Trans. Instrum. Meas. 57(1), 2008.
.. [3] V. Vukmirica, I. Trajkovski, N. Asanovic, "Two methods for the
   determination of inertial sensor parameters", Scientific Technical Review
   60(3-4), 2010.
.. [4] S. Guerrier, J. Skaloud, Y. Stebler, M.-P. Victoria-Feser, "Wavelet-
   variance-based estimation for composite stochastic processes", JASA
   108(503), 2013.
.. [5] D. B. Percival, "On estimation of the wavelet variance", Biometrika
   82(3), 1995.
.. [6] C. A. Greenhall, W. J. Riley, "Uncertainty of stability variances
   based on finite differences", Proc. 35th PTTI, 2003.
.. [7] R. Nishii, "Asymptotic properties of criteria for selection of variables in multiple
   regression", Ann. Statist. 12(2), 1984.
.. [8] J. A. Nelder, "A reformulation of linear models", J. R. Statist. Soc. A 140(1), 1977.
.. [9] S. G. Self, K.-Y. Liang, "Asymptotic properties of maximum likelihood estimators and
   likelihood ratio tests under nonstandard conditions", JASA 82(398), 1987.
.. [10] D. J. Finney, "On the distribution of a variate whose logarithm is normally distributed",
   J. R. Statist. Soc. Suppl. 7(2), 1941.
.. [11] R. DerSimonian, N. Laird, "Meta-analysis in clinical trials", Controlled Clinical Trials 7(3), 1986.
.. [12] Y. Stebler, S. Guerrier, J. Skaloud, M.-P. Victoria-Feser, "Generalized method of wavelet moments for
   inertial navigation filter design", IEEE Trans. Aerosp. Electron. Syst. 50(3), 2014.
.. [13] H. Bakalli, S. Guerrier, M.-P. Victoria-Feser et al., "A multi-signal wavelet variance-based framework
   for inertial sensor stochastic error modeling", IEEE/ION PLANS 2018.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import allantools
import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.optimize
import scipy.special
import scipy.stats

from imuchar_helpers.analysis import avar_law, noise_limits
from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.resolution import NOISE_LSB_WARNING, Resolution, detect_resolution  # noqa: F401  (re-exported)
from imuchar_helpers.analysis.noise_shapes import (  # noqa: F401  (re-exported: the closed forms' public home was here)
    _DISCRETE_TC_LIMIT, _ar1_shape, _gm_dshape_dlog_tc, _gm_shape, ar1_white_level, gauss_markov_avar, precision_limit)
from imuchar_helpers.analysis.noise_terms import TERM_NAMES, _SHAPES, _UNIT_SYSTEMS, _one_channel, _subset, analysis_range
from imuchar_helpers.errors import ImucharError, positive_number

#: σ slope of each power-law term's Allan variance (d ln σ²/d ln τ).
_VARIANCE_SLOPES = {"Q": -2.0, "N": -1.0, "B": 0.0, "K": 1.0, "R": 2.0}

#: A fit is called adequate when its χ² p-value is at least this.
ADEQUATE_P_VALUE = 0.01

#: |normalised residual| above this, on consecutive points, marks a misfit τ range.
MISFIT_Z = 2.0

#: Frequency points per octave of the correlation integral.
_FREQ_PER_OCTAVE = 32

#: Above f·τ = this, the Allan transfer function is replaced by its average over an oscillation.
_OSC_LIMIT = 6.0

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

#: IRLS rounds: covariance from the model, refit.
_ROUNDS = 3

#: Greenhall noise exponents α tabulated for the EDF (white PM 2 … random walk −2), interpolated between.
_ALPHAS = (2, 1, 0, -1, -2)


# --------------------------------------------------------------------------- result types


@dataclass(frozen=True)
class ModelTerm:
    """One IEEE 952 coefficient of the selected model with its 68 % interval (``unit``)."""

    value: float
    lower: float
    upper: float
    unit: str

    def to_dict(self) -> dict:
        return {"value": _plain(self.value), "lower": _plain(self.lower), "upper": _plain(self.upper), "unit": self.unit}


@dataclass(frozen=True)
class GaussMarkovTerm:
    """A first-order Gauss-Markov process: stationary σ (``unit``) and correlation time τc (s), with intervals."""

    sigma: float
    sigma_lower: float
    sigma_upper: float
    tau_c_s: float
    tau_c_lower_s: float
    tau_c_upper_s: float
    unit: str
    tau0_s: float | None = None  # the sample interval of the sampled (AR(1)) form; None: continuous time

    def avar(self, tau_s) -> np.ndarray:
        """Its Allan variance at ``tau_s`` (the sampled AR(1) form where ``tau0_s`` is set)."""
        return float(self.sigma) ** 2 * _gm_shape(np.asarray(tau_s, dtype=float), float(self.tau_c_s), self.tau0_s)

    def to_dict(self) -> dict:
        return {
            "sigma": _plain(self.sigma),
            "tau_c_s": _plain(self.tau_c_s),
            "unit": self.unit,
            "lower": {"sigma": _plain(self.sigma_lower), "tau_c_s": _plain(self.tau_c_lower_s)},
            "upper": {"sigma": _plain(self.sigma_upper), "tau_c_s": _plain(self.tau_c_upper_s)},
        }


@dataclass(frozen=True)
class FitQuality:
    """Goodness of fit of the selected model against the measured curve.

    ``normalised_residuals`` has one value per τ of the result (NaN outside
    the fitted range), for a residual panel with a ±1 band.
    """

    chi2: float
    dof: int
    p_value: float
    adequate: bool
    misfit_tau_s: tuple
    normalised_residuals: np.ndarray

    def to_dict(self) -> dict:
        return {
            "chi2": _plain(self.chi2),
            "dof": int(self.dof),
            "p_value": _plain(self.p_value),
            "adequate": bool(self.adequate),
            "misfit_tau_s": [[_plain(a), _plain(b)] for a, b in self.misfit_tau_s],
        }


@dataclass(frozen=True)
class CandidateFit:
    """One model tried: its terms, number of Gauss-Markov processes, parameters, χ² and selection criterion."""

    name: str
    terms: tuple
    n_gauss_markov: int
    n_parameters: int
    chi2: float
    criterion: float
    selected: bool = False

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "terms": list(self.terms),
            "n_gauss_markov": int(self.n_gauss_markov),
            "n_parameters": int(self.n_parameters),
            "chi2": _plain(self.chi2),
            "criterion": _plain(self.criterion),
            "selected": bool(self.selected),
        }


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """The selected noise model of one channel (see the module docstring).

    Attributes
    ----------
    terms : Mapping[str, ModelTerm]
        The selected model's IEEE 952 coefficients, keyed "Q", "N", "B", "K",
        "R" (only those in it), in the ADEV's unit system (Q in U·s, N in U·√s,
        B in U, K in U/√s, R in U/s for a rate unit U).
    gauss_markov : tuple of GaussMarkovTerm
        Its Gauss-Markov processes, by increasing τc.
    fit_quality : FitQuality
    candidates : tuple of CandidateFit
        Every model tried, with its χ² and selection criterion.
    selected_by : str
        Which criterion chose the model and why it won.
    tau_range_s : (float, float)
        τ range fitted, s.
    """

    terms: Mapping[str, ModelTerm]
    gauss_markov: tuple
    fit_quality: FitQuality
    candidates: tuple
    selected_by: str
    tau_range_s: tuple
    rate_unit: str = "deg/s"
    output_filter: tuple = ()
    white_fitted: float | None = None
    trust: object = None  # a noise_limits.Trust once the model-free limits are applied

    def components(self, tau) -> dict[str, np.ndarray]:
        """Each term's own Allan deviation at ``tau`` (s): "Q".."R", "GM1", "GM2", ... and "LP1", ...

        With an output filter (``output_filter``: Gauss-Markov terms whose τc is at or below the fitted range's
        first τ, the sensor's band-limited white noise), "N" is the plain white part (``white_fitted``) and
        "LP1", ... the filtered part, so that the components add up; ``terms["N"]`` is their sum's white level.
        """
        tau = np.asarray(tau, dtype=float)
        out = {name: np.sqrt(term.value**2 * _SHAPES[name](tau)) for name, term in self.terms.items()}
        if getattr(self, "output_filter", ()) and "N" in out:
            out["N"] = np.sqrt((self.white_fitted or 0.0) ** 2 * _SHAPES["N"](tau))
        for k, gm in enumerate(self.gauss_markov, start=1):
            out[f"GM{k}"] = np.sqrt(gm.avar(tau))
        for k, gm in enumerate(getattr(self, "output_filter", ()), start=1):
            out[f"LP{k}"] = np.sqrt(gm.avar(tau))
        return out

    def adev(self, tau) -> np.ndarray:
        """The model's Allan deviation at ``tau`` (s), in the rate unit."""
        tau = np.asarray(tau, dtype=float)
        return np.sqrt(sum((c**2 for c in self.components(tau).values()), np.zeros_like(tau)))

    def to_metrics(self) -> dict:
        """The ``noise_model`` object of metrics.json (plain JSON types)."""
        return {
            "terms": {name: term.to_dict() for name, term in self.terms.items()},
            "gauss_markov": [gm.to_dict() for gm in self.gauss_markov],
            "fit_quality": self.fit_quality.to_dict(),
            "candidates": [c.to_dict() for c in self.candidates],
            "selected_by": self.selected_by,
            "tau_range_s": [_plain(self.tau_range_s[0]), _plain(self.tau_range_s[1])],
            "output_filter": [gm.to_dict() for gm in self.output_filter],
            **({"trust": self.trust.to_dict()} if self.trust is not None else {}),
        }


@dataclass(frozen=True, eq=False)
class Overbound:
    """A conservative model whose ADEV is at or above the measured upper bound at every fitted τ.

    Attributes
    ----------
    terms : Mapping[str, ModelTerm]
        "N" and "K" of the overbound (``value`` = ``lower`` = ``upper``).
    gauss_markov : tuple of GaussMarkovTerm
        The selected GM processes with inflated σ (same τc).
    inflation : Mapping[str, float]
        Overbound / best-fit coefficient per term ("N", "K", "GM1", ...): ≥ 1;
        ``inf`` where the best fit has no such term and the overbound adds one.
    tau_range_s : (float, float)
        τ range over which it bounds the curve, s.
    confidence : float
        Level of the upper bound it lies above (the ADEV result's).
    """

    terms: Mapping[str, ModelTerm]
    gauss_markov: tuple
    inflation: Mapping[str, float]
    tau_range_s: tuple
    confidence: float
    rate_unit: str = "deg/s"
    tightness: float | None = None  # the largest ratio of its ADEV to the measured upper bound over the range

    def components(self, tau) -> dict[str, np.ndarray]:
        """Each overbound term's own Allan deviation at ``tau`` (s)."""
        return NoiseModel.components(self, tau)  # same shapes, same fields

    def adev(self, tau) -> np.ndarray:
        """The overbound's Allan deviation at ``tau`` (s)."""
        return NoiseModel.adev(self, tau)

    def to_metrics(self) -> dict:
        """``{"terms", "gauss_markov", "inflation", "tau_range_s", "confidence"}`` (plain JSON types)."""
        return {
            "terms": {name: term.to_dict() for name, term in self.terms.items()},
            "gauss_markov": [gm.to_dict() for gm in self.gauss_markov],
            "inflation": {name: _plain(v) if math.isfinite(v) else None for name, v in self.inflation.items()},
            "tau_range_s": [_plain(self.tau_range_s[0]), _plain(self.tau_range_s[1])],
            "confidence": float(self.confidence),
            "tightness": _plain(self.tightness),
        }


def _plain(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


# --------------------------------------------------------------------------- units


def _term_units(rate_unit: str) -> dict[str, str]:
    for _, unit, _, raw in _UNIT_SYSTEMS.values():
        if unit == rate_unit or (rate_unit == "m/s^2" and unit == "m/s²"):
            return dict(zip(TERM_NAMES, raw))
    return {"Q": f"{rate_unit}·s", "N": f"{rate_unit}·√s", "B": rate_unit, "K": f"{rate_unit}/√s", "R": f"{rate_unit}/s"}


# --------------------------------------------------------------------------- covariance of the Allan variance


def _record_length(one: AllanResult) -> int:
    """Number of phase points N + 1 behind the result (from the overlapping term counts)."""
    if one.overlapping:
        return int(one.n_terms[0] + 2 * one.m[0])
    return int((one.n_terms[0] + 1) * one.m[0] + 1)


def _edf_table(ms: np.ndarray, n_phase: int, overlapping: bool) -> np.ndarray:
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


def _log_bias_table(ms: np.ndarray, n_phase: int, overlapping: bool, edf_table: np.ndarray) -> np.ndarray:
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


def _model_alpha(parts: dict[str, np.ndarray], tau: np.ndarray) -> np.ndarray:
    """Continuous noise exponent α per τ from the model's local variance slope s = d ln σ²/d ln τ."""
    total = sum(parts.values())
    log_tau = np.log(tau)
    if tau.size > 1:
        s = np.gradient(np.log(total), log_tau)
    else:
        s = np.zeros_like(tau)
    # white rate (s = −1) → α = 0, flicker (0) → −1, random walk (+1) → −2; σ ∝ 1/τ (s = −2) → α = 2 (white PM).
    alpha = np.where(s >= -1.0, -s - 1.0, -2.0 * (s + 1.0))
    return np.clip(alpha, -2.0, 2.0)


def _edf_for_alpha(table: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """ln EDF interpolated linearly between the integer α rows of ``table``."""
    return np.exp(_for_alpha(np.log(table), alpha))


def _for_alpha(table: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``table`` (rows α = 2..−2) interpolated linearly in α at each column's ``alpha``."""
    grid = np.array(_ALPHAS, dtype=float)[::-1]  # increasing: −2..2
    rows = table[::-1]
    out = np.empty(alpha.size)
    for j, a in enumerate(alpha):
        out[j] = np.interp(a, grid, rows[:, j])
    return out


#: Exponent of the sum-length ratio applied to the spectral correlation (0.5 in asymptotic theory).
N_RATIO_POWER = 0.0


class _Spectral:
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


# --------------------------------------------------------------------------- the fit


@dataclass
class _Fit:
    terms: tuple
    coefficients: dict  # variance coefficients (Q², N², ...)
    gms: list  # [(variance s², τc)]
    chi2: float
    at_floor: set = field(default_factory=set)


@dataclass(frozen=True)
class _Covariance:
    chol: np.ndarray  # linear-scale Cholesky factor
    chol_log: np.ndarray  # log-scale Cholesky factor
    bias_log: np.ndarray  # E[ln σ̂² − ln σ²]
    model: np.ndarray
    edf: np.ndarray
    log_cov: np.ndarray | None = None  # the log-scale covariance without the model discrepancy


class _Problem:
    """One channel's fit data: τ, measured AVAR, EDF tables, spectral grid."""

    def __init__(self, one: AllanResult, fs: float, *, spectral: bool = True, edf_table=None):
        self.tau = one.tau_s.astype(float)
        self.avar = one.avar.astype(float)
        self.n_terms = one.n_terms
        self.edf_data = one.edf.astype(float)
        self.n_phase = _record_length(one)
        self.m = one.m
        self.overlapping = one.overlapping
        self.edf_table = _edf_table(one.m, self.n_phase, one.overlapping) if edf_table is None else edf_table
        self.spectral = _Spectral(self.tau, fs, one.n_terms) if spectral else None
        self.columns = {name: _SHAPES[name](self.tau) for name in TERM_NAMES}
        self.tau0 = 1.0 / fs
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
        """E[ln σ̂² − ln σ²] per α row and τ (built on the first covariance: a residuals-only problem never needs it)."""
        return _log_bias_table(self.m, self.n_phase, self.overlapping, self.edf_table)

    def parts(self, fit: _Fit) -> dict[str, np.ndarray]:
        parts = {name: fit.coefficients[name] * self.columns[name] for name in fit.terms}
        for k, (variance, tau_c) in enumerate(fit.gms):
            parts[f"GM{k + 1}"] = variance * _gm_shape(self.tau, tau_c, self.tau0)
        return parts

    def covariance(self, fit: _Fit):
        """Covariances of the Allan variance at ``fit``: (linear Cholesky, log Cholesky, log bias, model, EDF).

        Linear: Σ_ij = ρ_ij·(2/ν_i)^½(2/ν_j)^½·σ²_i σ²_j. Log: ln σ̂²_i − ln σ²_i has mean
        ψ(ν/2) − ln(ν/2) and variance ψ'(ν/2) (ln of χ²_ν/ν), with the same correlations.
        """
        parts = self.parts(fit)
        model = np.maximum(sum(parts.values()), np.finfo(float).tiny)
        alpha = _model_alpha(parts, self.tau)
        edf = _edf_for_alpha(self.edf_table, alpha)
        psd = self.spectral.psd(fit.coefficients, fit.gms)
        rho = self.spectral.correlation(psd)
        sd = model * np.sqrt(2.0 / edf)
        eps2 = self.discrepancy
        chol = _cholesky(rho * np.outer(sd, sd) + np.diag(eps2 * model**2))
        sd_log = np.sqrt(scipy.special.polygamma(1, edf / 2.0))
        log_cov = rho * np.outer(sd_log, sd_log)
        chol_log = _cholesky(log_cov + eps2 * np.eye(log_cov.shape[0]))
        bias_log = _for_alpha(self.bias_table, alpha)
        return _Covariance(chol, chol_log, bias_log, model, edf, log_cov)

    def log_residual(self, fit: _Fit, cov: "_Covariance") -> np.ndarray:
        """ln σ̂² − E[ln σ̂²] under ``fit`` at the fitted points (unwhitened)."""
        model = np.maximum(sum(self.parts(fit).values()), np.finfo(float).tiny)
        return np.log(self.avar) - cov.bias_log - np.log(model)

    def refine(self, start: _Fit, cov: "_Covariance") -> tuple[_Fit, np.ndarray, np.ndarray]:
        """GLS on ln σ² from ``start``: (fit with χ² on the log scale, Jacobian of the whitened residual, θ)."""
        terms, n_t, n_g = start.terms, len(start.terms), len(start.gms)
        ceiling = {t: float(np.min(self.avar / self.columns[t])) for t in terms}
        theta0, lower, upper = [], [], []
        for t in terms:
            c = start.coefficients.get(t, 0.0)
            cap = ceiling[t]
            theta0.append(math.log(max(c, 1e-3 * cap)))
            lower.append(math.log(1e-10 * cap))
            upper.append(math.log(1e3 * cap))
        gm_caps = []
        for variance, tau_c in start.gms:
            cap = float(np.min(self.avar / np.maximum(_gm_shape(self.tau, tau_c, self.tau0), 1e-300)))
            gm_caps.append(cap)
            theta0.append(math.log(max(variance, 1e-3 * cap)))
            lower.append(math.log(1e-10 * cap))
            upper.append(math.log(1e3 * cap))
        lo_tc, hi_tc = math.log(self.tc_bounds[0]), math.log(self.tc_bounds[1])
        for _, tau_c in start.gms:
            theta0.append(min(max(math.log(tau_c), lo_tc), hi_tc))
            lower.append(lo_tc)
            upper.append(hi_tc)
        theta0 = np.clip(theta0, np.array(lower) + 1e-9, np.array(upper) - 1e-9)
        y = np.log(self.avar) - cov.bias_log
        solve = lambda v: cov.chol_log @ v  # noqa: E731

        def pieces(theta):
            c = np.exp(theta[:n_t])
            gv = np.exp(theta[n_t:n_t + n_g])
            gt = np.exp(theta[n_t + n_g:])
            cols = [c[k] * self.columns[t] for k, t in enumerate(terms)]
            gshape = [_gm_shape(self.tau, tc, self.tau0) for tc in gt]
            cols += [gv[g] * gshape[g] for g in range(n_g)]
            model = np.maximum(np.sum(cols, axis=0), np.finfo(float).tiny)
            return cols, gv, gt, model

        def residual(theta):
            return solve(y - np.log(pieces(theta)[3]))

        def jacobian(theta):
            cols, gv, gt, model = pieces(theta)
            d = [col / model for col in cols]
            d += [gv[g] * _gm_dshape_dlog_tc(self.tau, gt[g], self.tau0) / model for g in range(n_g)]
            return -solve(np.column_stack(d))

        result = scipy.optimize.least_squares(residual, theta0, jac=jacobian, bounds=(lower, upper), method="trf",
                                              x_scale=1.0, max_nfev=200)
        theta = result.x
        c = np.exp(theta[:n_t])
        gms = [(float(np.exp(theta[n_t + g])), float(np.exp(theta[n_t + n_g + g]))) for g in range(n_g)]
        chi2 = float(result.fun @ result.fun)
        fit = _Fit(terms, dict(zip(terms, map(float, c))), gms, chi2)
        # Terms at their lower bound are absent (their contribution is negligible everywhere).
        fit.at_floor = {t for k, t in enumerate(terms) if theta[k] <= lower[k] + 1e-6}
        fit.at_floor |= {f"GM{g}" for g in range(n_g) if theta[n_t + g] <= lower[n_t + g] + 1e-6}
        return fit, jacobian(theta), theta

    def fit(self, terms: tuple, n_gm: int, chol) -> _Fit:
        """Best fit of a candidate for a fixed covariance (Cholesky factor ``chol``)."""
        y = chol @ self.avar
        base = [chol @ self.columns[name] for name in terms]
        if n_gm == 0:
            c, chi2 = _nnls(np.column_stack(base), y)
            return _Fit(terms, dict(zip(terms, c)), [], chi2)
        if self.tc_grid.size == 0:
            return _Fit(terms, {name: 0.0 for name in terms}, [], math.inf)
        gm_cols = {tc: chol @ _gm_shape(self.tau, tc, self.tau0) for tc in self.tc_grid}

        def objective(tcs):
            cols = base + [gm_cols[tc] if tc in gm_cols else
                           chol @ _gm_shape(self.tau, tc, self.tau0) for tc in tcs]
            return _nnls(np.column_stack(cols), y)

        best = (math.inf, None)
        grid = self.tc_grid if n_gm == 1 else self.tc_grid[::2] if n_gm == 2 else self.tc_grid[::3]
        for tcs in itertools.combinations(grid, n_gm):
            if n_gm > 1 and any(b / a < _GM_SEPARATION for a, b in zip(tcs, tcs[1:])):
                continue
            _, chi2 = objective(tcs)
            if chi2 < best[0]:
                best = (chi2, tcs)
        if best[1] is None:
            return _Fit(terms, {name: 0.0 for name in terms}, [], math.inf)
        tcs = list(best[1])  # the log-scale GLS (refine) then frees every τc
        c, chi2 = objective(tcs)
        coefficients = dict(zip(terms, c[: len(terms)]))
        gms = [(float(v), float(tc)) for v, tc in zip(c[len(terms):], tcs)]
        return _Fit(terms, coefficients, gms, chi2)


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


def _penalty(terms: tuple, n_gm: int) -> float:
    """The criterion's penalty of a candidate: one per variance (the ramp's stricter), one per correlation time."""
    variances = sum(RAMP_PENALTY if t == "R" else VARIANCE_PENALTY for t in terms) + n_gm * VARIANCE_PENALTY
    return variances + n_gm * TAU_C_PENALTY

#: Points fitted have at least this many equivalent degrees of freedom. Below two, the χ² density of σ̂² is
#: unbounded at zero and ln σ̂² has a long lower tail that the GLS's normal approximation of ln χ²_ν badly
#: understates (a single low last point whitened to |r| > 10); such points keep their residual, outside the fit.
MIN_FIT_EDF = 2.0

#: A Gauss-Markov correlation time fitted within this factor of its range's edge is not resolved by the data.
_TC_EDGE = 1.01

#: The fit uses at most this many τ points per decade (adjacent dense points are nearly redundant).
FIT_POINTS_PER_DECADE = 5


def _thin(tau: np.ndarray) -> np.ndarray:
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


def _cholesky(cov: np.ndarray) -> np.ndarray:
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


def _nnls(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0] = 1.0
    c, residual = scipy.optimize.nnls(a / norms, y, maxiter=50 * a.shape[1])
    return c / norms, float(residual**2)


#: The model discrepancy ε (sd of ln σ² per point) is estimated only where χ²/dof exceeds this.
DISCREPANCY_CHI2_RATIO = 2.0


def _discrepancy(residual: np.ndarray, log_cov: np.ndarray, dof: int) -> float:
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


def _candidate_name(terms: tuple, n_gm: int) -> str:
    return "+".join(list(terms) + [f"GM{k + 1}" for k in range(n_gm)])


def _parse_candidates(candidates, max_gauss_markov: int) -> list[tuple[tuple, int]]:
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
            raise ImucharError(f"candidate {spec!r} has {n_gm} Gauss-Markov terms; max_gauss_markov is {max_gauss_markov}")
        out.append((terms, n_gm))
    if not out:
        raise ImucharError("candidates is empty; pass None for the default set or e.g. ['N+B+K', 'N+K+GM']")
    return out


def _exp(x: float) -> float:
    """exp(x), infinite (an unbounded interval, written as null) where it would overflow a float."""
    return math.exp(x) if x < 700.0 else math.inf


def fit_selected_model(
    result: AllanResult,
    *,
    fs: float,
    candidates=None,
    max_gauss_markov: int = 2,
    rate_unit: str = "deg/s",
    tau_range_s="auto",
) -> NoiseModel:
    """Fit and select the noise model of one channel's Allan curve (see the module docstring).

    Parameters
    ----------
    result : AllanResult
        One channel's Allan deviation (``allan_deviation`` of a 1-D rate, or
        ``result.channel(i)``), overlapping estimator; any τ grid ("dense" is
        what the chapter uses).
    fs : float
        Sampling rate of the rate data, Hz.
    candidates : sequence of str or of term tuples, optional
        Models to try, e.g. ``["N+B+K", "N+K+GM", "N+K+GM+GM"]``. Default:
        N plus every subset of {Q, B, K, R} that has K wherever it has R,
        each with 0..``max_gauss_markov`` Gauss-Markov processes (36 models
        for 2).
    max_gauss_markov : int, default 2
        Most Gauss-Markov processes in a candidate (0 to 3). Three are allowed on request: by default two, since
        a sum of three slow processes can mimic a flicker floor (one 5 h validation record in ten took
        N+K+GM1+GM2+GM3 for N+B+K), and on the real ADIS16405 units no axis selected more than two.
    rate_unit : str, default "deg/s"
        Unit of the rate the ADEV was computed from ("deg/s", "rad/s",
        "m/s²"); only names the term units (Q in U·s, N in U·√s, ...).
    tau_range_s : "auto", None or (low, high)
        τ range fitted (:func:`imuchar_helpers.analysis.noise_terms.analysis_range`;
        "auto" leaves out a leading filter hump, which no term models).

    Returns
    -------
    NoiseModel

    Raises
    ------
    ImucharError
        Not an AllanResult, several channels, fewer than 3 τ points, a bad
        candidate or ``max_gauss_markov`` outside 0..3.
    """
    fs = positive_number(fs, "fit_selected_model: fs [Hz]")
    if isinstance(result, AllanResult) and result.adev.ndim != 1:
        raise ImucharError(
            f"fit_selected_model: the Allan result has {result.n_channels} channels; pass result.channel(i)"
        )
    if not (isinstance(max_gauss_markov, (int, np.integer)) and 0 <= int(max_gauss_markov) <= 3):
        raise ImucharError(f"fit_selected_model: max_gauss_markov must be 0, 1, 2 or 3, got {max_gauss_markov!r}")
    full, _ = _one_channel(result, None)
    one, range_note = analysis_range(full, tau_range_s=tau_range_s)
    specs = _parse_candidates(candidates, int(max_gauss_markov))
    thin = _thin(one.tau_s)
    table = _edf_table(one.m[thin], _record_length(one), one.overlapping)
    # Fitted: the thinned τ whose EDF is at least MIN_FIT_EDF (at least three points); all τ get residuals.
    fitted = (one.edf[thin] >= MIN_FIT_EDF) | (np.arange(thin.size) < 3)
    problem = _Problem(_subset(one, thin[fitted]), fs, edf_table=table[:, fitted])
    # Every τ of the range, for the residuals: Greenhall EDF interpolated (in log τ) from the thinned points.
    log_tau = np.log(one.tau_s)
    every_table = np.exp(np.array([np.interp(log_tau, log_tau[thin], np.log(row)) for row in table]))
    every = _Problem(one, fs, spectral=False, edf_table=every_table)
    units = _term_units(rate_unit)

    # Pilot: the fullest power-law model, diagonal start, then covariance rounds on the log scale.
    pilot_terms = tuple(t for t in TERM_NAMES if t != "R")
    weights = problem.avar * np.sqrt(2.0 / problem.edf_data)
    c, _ = _nnls(np.column_stack([problem.columns[t] / weights for t in pilot_terms]), problem.avar / weights)
    pilot = _Fit(pilot_terms, dict(zip(pilot_terms, c)), [], math.inf)
    pilot_gm = min(int(max_gauss_markov), 2) if problem.tc_grid.size else 0
    for _ in range(2):
        cov = problem.covariance(_nonzero(pilot))
        pilot, _, _ = problem.refine(problem.fit(pilot_terms, pilot_gm, cov.chol), cov)
    # Model discrepancy (the output chain's shape, a periodic line, a drift: what no candidate is): where the fullest
    # model's χ² exceeds its degrees of freedom, a variance ε² per point that brings χ²/dof to 1 is added (a
    # method-of-moments random effect, DerSimonian and Laird 1986), so that no τ range's sampling precision alone
    # decides the fit; on a record the model describes, ε² = 0 and nothing changes.
    for _ in range(2):
        cov = problem.covariance(_nonzero(pilot))
        eps2 = _discrepancy(problem.log_residual(pilot, cov), cov.log_cov,
                            problem.tau.size - len(pilot_terms) - 2 * pilot_gm)
        if eps2 <= problem.discrepancy * 1.05:
            break
        problem.discrepancy = eps2
        cov = problem.covariance(_nonzero(pilot))
        pilot, _, _ = problem.refine(problem.fit(pilot_terms, pilot_gm, cov.chol), cov)
    common = problem.covariance(_nonzero(pilot))

    n = problem.tau.size
    scored = []
    for terms, n_gm in specs:
        k = len(terms) + 2 * n_gm
        if k >= n:  # no degree of freedom left for the test of fit
            continue
        fit, _, _ = problem.refine(problem.fit(terms, n_gm, common.chol), common)
        # A τc at its range's edge is kept (τ0/5: white; a third of the record: a random walk over it); the penalty
        # of its two parameters then prefers N or K, which say the same with one.
        scored.append((fit.chi2 + _penalty(terms, n_gm), fit, terms, n_gm, k))
    if not scored:
        raise ImucharError(
            f"fit_selected_model: every candidate has as many parameters as the {n} τ points fitted; "
            f"use a longer record or fewer terms"
        )
    best_index = int(np.argmin([s[0] for s in scored]))
    _, fit, terms, n_gm, k = scored[best_index]

    # Final rounds with the selected model's own covariance.
    for _ in range(_ROUNDS):
        cov = problem.covariance(_nonzero(fit))
        fit, jac, theta = problem.refine(fit, cov)
    chi2 = fit.chi2
    model = cov.model
    n_par = len(terms) + 2 * n_gm
    dof = max(n - n_par, 1)
    # Parameter covariance on θ = (ln Q², ln N², ..., ln s², ln τc): (J'J)⁻¹ of the whitened log residual.
    # Quasi-likelihood scale (McCullagh & Nelder 1989 sec. 9.2): a χ² above its dof widens the intervals.
    param_cov = np.linalg.pinv(jac.T @ jac) * max(1.0, chi2 / dof)
    sd = np.sqrt(np.maximum(np.diag(param_cov), 0.0))
    z = float(scipy.stats.norm.ppf(0.5 + one.confidence / 2.0))
    if problem.discrepancy > 0:
        # The test of fit is against the sampling error alone: the discrepancy widened the intervals, it does not
        # make a model that misses the curve pass.
        whitened = _cholesky(cov.log_cov) @ problem.log_residual(fit, cov)
        chi2 = float(whitened @ whitened)

    model_terms = {}
    for j, name in enumerate(terms):
        if name in fit.at_floor:
            continue
        median = math.sqrt(fit.coefficients[name])
        half = 0.5 * z * sd[j]
        model_terms[name] = ModelTerm(median * _mean_factor(0.5 * sd[j]), median * _exp(-half), median * _exp(half),
                                      units[name])
    gm_terms, filter_terms, short = [], [], []
    n_t = len(terms)
    tau0 = 1.0 / fs
    for g, (variance, tau_c) in enumerate(fit.gms):
        if f"GM{g}" in fit.at_floor:
            continue
        sigma = math.sqrt(variance)
        half, spread = 0.5 * z * sd[n_t + g], z * sd[n_t + n_gm + g]
        # A correlation time at or below the fitted range's first τ: white noise band-limited by the output chain.
        is_filter = tau_c <= float(one.tau_s[0]) * (1 + 1e-9)
        factor_s, factor_t = (1.0, 1.0) if is_filter else (_mean_factor(0.5 * sd[n_t + g]), _mean_factor(sd[n_t + n_gm + g]))
        term = GaussMarkovTerm(sigma * factor_s, sigma * _exp(-half), sigma * _exp(half),
                               tau_c * factor_t, tau_c * _exp(-spread), tau_c * _exp(spread), units["B"], tau0)
        (filter_terms if is_filter else gm_terms).append(term)
        if is_filter:
            short.append(g)
    white_fitted = None
    if short:
        # N is the white level where the −½ slope holds: the plain white N² plus each band-limited white's
        # s²·τ0(1+φ)/(1−φ); its interval by the delta method on the joint covariance of the log parameters.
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
        model_terms["N"] = ModelTerm(median * _mean_factor(0.5 * sd_level), median * _exp(-half), median * _exp(half),
                                     units["N"])

    # Normalised residuals on every τ of the range (the fit used a thinned grid).
    parts_all = every.parts(fit)
    model_all = np.maximum(sum(parts_all.values()), np.finfo(float).tiny)
    edf_all = _edf_for_alpha(every.edf_table, _model_alpha(parts_all, every.tau))
    quality = _fit_quality(full, one, model_all, edf_all, chi2, dof)
    candidate_fits = tuple(
        CandidateFit(_candidate_name(t, g), t, g, kk, float(f.chi2), float(crit), i == best_index)
        for i, (crit, f, t, g, kk) in enumerate(scored)
    )
    ranked = sorted(scored, key=lambda s: s[0])
    runner = ranked[1] if len(ranked) > 1 else None
    name = _candidate_name(terms, n_gm)
    dropped = len(model_terms) < len(terms) or len(gm_terms) + len(filter_terms) < n_gm
    selected_by = (
        f"χ² + {VARIANCE_PENALTY:.2f} per variance ({RAMP_PENALTY:.2f} for the ramp R) and {TAU_C_PENALTY:.2f} per "
        f"correlation time of a GLS fit to ln AVAR on {n} τ points (each added term must pass a likelihood-ratio test "
        f"at the 5 % level, the ramp at 1 %); all {len(scored)} "
        f"candidates scored on one covariance (that of the fullest model): {name} has the lowest criterion "
        f"({ranked[0][0]:.1f}"
        + (f"; next {_candidate_name(runner[2], runner[3])} at {runner[0]:.1f}" if runner else "")
        + ")"
        + ("; terms fitted to a negligible size dropped" if dropped else "")
        + (f"; {range_note}" if range_note else "")
    )
    # The fitted range: from the lower edge to the last point with at least MIN_FIT_EDF degrees of freedom.
    in_fit = one.edf >= MIN_FIT_EDF
    in_fit[:3] = True
    fitted_one = _subset(one, np.flatnonzero(in_fit))
    white_shape = None
    if filter_terms and model_terms.get("N") is not None and model_terms["N"].value > 0:
        level = math.sqrt(sum(
            [(white_fitted or 0.0) ** 2] + [gm.sigma**2 * ar1_white_level(gm.tau_c_s, tau0) for gm in filter_terms]))
        white_shape = ((white_fitted or 0.0) ** 2 / fitted_one.tau_s
                       + sum(gm.avar(fitted_one.tau_s) for gm in filter_terms)) / level**2
    model_terms, gm_terms, clipped = _clip_to_curve(fitted_one, model_terms, gm_terms, white_shape)
    draft = NoiseModel(
        terms=model_terms,
        gauss_markov=tuple(sorted(gm_terms, key=lambda g: g.tau_c_s)),
        output_filter=tuple(sorted(filter_terms, key=lambda g: g.tau_c_s)),
        white_fitted=white_fitted,
        fit_quality=quality,
        candidates=candidate_fits,
        selected_by=selected_by,
        tau_range_s=(float(fitted_one.tau_s[0]), float(fitted_one.tau_s[-1])),
        rate_unit=rate_unit,
    )
    judged = _subset(fitted_one, np.flatnonzero((fitted_one.edf >= noise_limits.BAND_MIN_EDF) | (np.arange(fitted_one.tau_s.size) < 3)))
    misfit, misfit_tau = noise_limits.band_misfit(judged, draft.adev(judged.tau_s))
    trust = noise_limits.Trust(noise_limits.trust_level(quality.p_value, misfit, ADEQUATE_P_VALUE), misfit, misfit_tau,
                               math.sqrt(problem.discrepancy),
                               noise_limits.curve_limits(fitted_one, white_shape=white_shape), tuple(clipped))
    return dataclasses.replace(draft, trust=trust)


def _clip_to_curve(fitted: AllanResult, model_terms: dict, gm_terms: list, white_shape=None) -> tuple[dict, list, list]:
    """Every term and interval clipped to the curve's model-free limits over the fitted range (:mod:`noise_limits`)."""
    limits = noise_limits.curve_limits(fitted, white_shape=white_shape)
    clipped, out = [], {}
    for name, term in model_terms.items():
        value, lower, upper, hit = noise_limits.clip_term(term.value, term.lower, term.upper, limits[name])
        out[name] = ModelTerm(value, lower, upper, term.unit)
        if hit:
            clipped.append(name)
    gms = []
    for k, gm in enumerate(gm_terms, start=1):
        limit = noise_limits.gm_sigma_limit(fitted, _gm_shape(fitted.tau_s, gm.tau_c_s, gm.tau0_s))
        value, lower, upper, hit = noise_limits.clip_term(gm.sigma, gm.sigma_lower, gm.sigma_upper, limit)
        gms.append(dataclasses.replace(gm, sigma=value, sigma_lower=lower, sigma_upper=upper))
        if hit:
            clipped.append(f"GM{k}")
    return out, gms, clipped


def residuals_on(model: NoiseModel, result: AllanResult) -> NoiseModel:
    """``model`` with its normalised residuals evaluated on another grid's curve (``result``, one channel).

    The model is fitted on the dense grid; a report that shows an octave or a user's grid gets the residuals of
    the same model at its own τ (each point's χ² law from its own EDF), so that its panel matches its curve.
    """
    full, _ = _one_channel(result, None)
    low, high = model.tau_range_s
    inside = (full.tau_s >= low * (1 - 1e-9)) & (full.tau_s <= high * (1 + 1e-9))
    residuals = np.full(full.tau_s.size, np.nan)
    if inside.any():
        avar_model = np.maximum(model.adev(full.tau_s[inside]) ** 2, np.finfo(float).tiny)
        edf = full.edf[inside]
        residuals[inside] = scipy.stats.norm.ppf(np.clip(scipy.stats.chi2.cdf(edf * full.avar[inside] / avar_model, edf),
                                                         1e-12, 1 - 1e-12))
    residuals.setflags(write=False)
    return dataclasses.replace(model, fit_quality=dataclasses.replace(model.fit_quality, normalised_residuals=residuals))


#: The log-normal mean correction is applied up to this standard deviation of ln(value) (a factor e).
MEAN_CORRECTION_MAX_SD = 1.0


def _mean_factor(sd_log: float) -> float:
    """exp(−s²/2): turns the median exp(ln θ̂) of a log-normal estimate into one whose mean is unbiased.

    The GLS on ln σ² gives ln θ̂ about normal and unbiased, so θ̂ = exp(ln θ̂) is median-unbiased and its mean
    is θ·exp(s²/2) (Finney 1941): +3.7 % for a rate random walk known to 27 %. The published value divides it
    out; beyond ``MEAN_CORRECTION_MAX_SD`` the normal law of ln θ̂ is not to be trusted and the factor stops there.
    The interval (median·exp(∓z s)) is left as it is.
    """
    s = min(float(sd_log), MEAN_CORRECTION_MAX_SD) if math.isfinite(sd_log) else MEAN_CORRECTION_MAX_SD
    return math.exp(-0.5 * s * s)


def _nonzero(fit: _Fit) -> _Fit:
    """The fit without terms at zero or at their floor (for the covariance); N kept at least tiny."""
    terms = tuple(t for t in fit.terms if fit.coefficients.get(t, 0.0) > 0 and t not in fit.at_floor)
    coefficients = {t: fit.coefficients[t] for t in terms}
    gms = [(v, tc) for g, (v, tc) in enumerate(fit.gms) if v > 0 and f"GM{g}" not in fit.at_floor]
    if not terms and not gms:
        terms, coefficients = ("N",), {"N": 1e-300}
    return _Fit(terms, coefficients, gms, fit.chi2)


def _fit_quality(full: AllanResult, one: AllanResult, model: np.ndarray, edf: np.ndarray, chi2: float, dof: int) -> FitQuality:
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


# --------------------------------------------------------------------------- overbound


def overbound(result: AllanResult, model: NoiseModel) -> Overbound:
    """The smallest inflation of N, K and the model's Gauss-Markov σ that bounds the measured curve.

    Over the model's fitted τ range, the overbound's Allan variance must be at
    or above the measured upper confidence bound (``result.upper``, at the
    result's confidence) at every τ. Its coefficients are the variances
    v = (N², K², s²_GM...) with v ≥ the best fit's (inflation ≥ 1); among
    those satisfying every bound, the one with the least total overbound
    variance relative to the bound, Σ_τ σ²_ob(τ)/σ²_upper(τ), is taken (a
    linear program, ``scipy.optimize.linprog``). Bias instability, quantization
    and ramp are not kept as terms (a filter takes white noise, random walk
    and Gauss-Markov states): their share is covered by the inflation.

    Parameters
    ----------
    result : AllanResult
        The one-channel Allan result the model was fitted to.
    model : NoiseModel
        From :func:`fit_selected_model`.

    Returns
    -------
    Overbound
    """
    full, _ = _one_channel(result, None)
    lo, hi = model.tau_range_s
    keep = (full.tau_s >= lo * (1 - 1e-9)) & (full.tau_s <= hi * (1 + 1e-9))
    tau, target = full.tau_s[keep], full.upper[keep] ** 2
    names = ["N", "K"] + [f"GM{k + 1}" for k in range(len(model.gauss_markov))]
    base = [model.terms["N"].value ** 2 if "N" in model.terms else 0.0,
            model.terms["K"].value ** 2 if "K" in model.terms else 0.0]
    shapes = [_SHAPES["N"](tau), _SHAPES["K"](tau)]
    for gm in model.gauss_markov:
        base.append(gm.sigma**2)
        shapes.append(_gm_shape(tau, gm.tau_c_s))
    a = np.column_stack(shapes) / target[:, None]  # relative to the bound: a @ v ≥ 1
    # Each column rescaled by its own size (the variance at which it alone reaches the bound somewhere), so that
    # every variable is of order one whatever the best fit's values: scaling by the best fit made a K² of 1e-17
    # a variable of 1e17 and the solver's tolerance then inflated N by hundreds.
    scale = 1.0 / np.max(a, axis=0)
    a_scaled = a * scale
    bounds = [(b / s, None) for b, s in zip(base, scale)]
    res = scipy.optimize.linprog(a_scaled.sum(axis=0), A_ub=-a_scaled, b_ub=-np.ones(tau.size) * (1 + 1e-9),
                                 bounds=bounds, method="highs")
    if not res.success:
        raise ImucharError(f"overbound: the linear program failed ({res.message}); check the Allan result")
    v = np.maximum(res.x * scale, np.array(base))
    # Guard against solver tolerance: scale everything up to meet every bound exactly.
    worst = float(np.max(1.0 / (a @ v)))
    if worst > 1.0:
        v = v * worst * (1 + 1e-12)
    units = _term_units(model.rate_unit)
    terms = {}
    inflation = {}
    for name, value, b in zip(names[:2], v[:2], base[:2]):
        if value <= 0:
            continue
        terms[name] = ModelTerm(math.sqrt(value), math.sqrt(value), math.sqrt(value), units[name])
        inflation[name] = math.sqrt(value / b) if b > 0 else math.inf
    gms = []
    for k, gm in enumerate(model.gauss_markov):
        value = v[2 + k]
        sigma = math.sqrt(value)
        gms.append(GaussMarkovTerm(sigma, sigma, sigma, gm.tau_c_s, gm.tau_c_s, gm.tau_c_s, gm.unit))
        inflation[f"GM{k + 1}"] = sigma / gm.sigma
    ob_adev = np.sqrt(np.maximum(a @ v, 0.0) * target)
    tightness = float(np.max(ob_adev / np.sqrt(target)))
    return Overbound(terms, tuple(gms), inflation, (float(tau[0]), float(tau[-1])), full.confidence, model.rate_unit,
                     tightness)


# --------------------------------------------------------------------------- methods note

#: The Monte Carlo table written by ``make validate`` (bench/validate_noise_model.py).
VALIDATION_PATH = Path(__file__).resolve().parents[1] / "data" / "noise_model_validation.md"
#: The real-parts table written by ``bench/validate_real_parts.py`` (three ADIS16405 units and the phone).
REAL_PARTS_PATH = Path(__file__).resolve().parents[1] / "data" / "real_parts_validation.md"


def methods_note() -> str:
    """Markdown for a report's methods note: the estimator in a paragraph and the measured bias/coverage table.

    The table is the one ``make validate`` last wrote to ``VALIDATION_PATH``
    (``imuchar_helpers/data/noise_model_validation.md``); without it the note
    says that the validation has not been run.
    """
    text = (
        "**Noise model.** The IEEE Std 952 terms (Q, N, B, K, R) and up to two first-order Gauss-Markov processes "
        "are fitted to the whole reliable Allan curve by generalized least squares on ln AVAR: each point's variance "
        "from Greenhall's equivalent degrees of freedom at the model's own noise type, the correlation between "
        "overlapping estimates at different τ from the model's spectrum. Every combination of terms is tried and "
        "a term is kept only where a likelihood-ratio test at the 5 % level supports it (a variance tested at zero, "
        "on the edge of its range); the model so chosen is published, its χ² against the measured curve says "
        "whether it fits, and τ ranges where the data leave the model's band are named. The overbound "
        "inflates white noise, random walk and the Gauss-Markov terms just enough to lie above the measured upper "
        "confidence bound at every τ (a linear programme with each column scaled by its own size; its tightness, "
        "the largest ratio of its ADEV to that bound, is published).\n\n"
        "**Real parts: the output chain.** A MEMS part filters and decimates before its output register, so the "
        "first τ of its curve lie below the white line. The Gauss-Markov terms are the sampled AR(1) process "
        "(exact for correlation times below one sample, as in the GMWM of Guerrier et al. 2013 and Stebler et al. "
        "2014), with τc from a fifth of a sample to a third of the record and up to two of them (three on request); one whose τc is "
        "below the fitted range is the sensor's band-limited white noise, counted in N, which is therefore the "
        "white level where the −½ slope holds. The fitted range starts where the curve, after falling slower than "
        "τ^−½, first follows −½ for a quarter decade (the chapter says where). Where no candidate reaches χ²/dof, "
        "a model-discrepancy variance per point (DerSimonian and Laird 1986) keeps the most precise τ from deciding "
        "the fit alone and widens the intervals. No published value or interval exceeds the curve's model-free "
        "limits (B ≤ floor/0.6643; N, K, R no higher than σ(τ) allows); where the model leaves the measured band "
        "by more than 25 %, the slope method's readings are published, labelled so, with no verdict from the model "
        "(`noise_model.trust` and `noise_model.published` in metrics.json).\n\n"
    )
    real = ""
    if REAL_PARTS_PATH.exists():
        body = REAL_PARTS_PATH.read_text(encoding="utf-8")
        real = "\n" + (body.split("\n", 1)[1].lstrip() if body.startswith("# ") else body)
    if VALIDATION_PATH.exists():
        body = VALIDATION_PATH.read_text(encoding="utf-8")
        return (text + body.split("\n", 1)[1].lstrip() if body.startswith("# ") else text + body) + real
    return text + "(The Monte Carlo validation has not been run here: `make validate` writes its table.)\n"
