r"""Statistics across a lot of units: robust centre and spread, outlier screening, normal tolerance intervals.

A lot is tens of units of one part number, each measured once. For every noise
term (per sensor and axis) the lot is summarised by

* its **median** and **robust spread** σ̂ = 1.4826·MAD (the normal-consistent
  median absolute deviation, Hampel 1974);
* an **outlier screen**, the Hampel identifier calibrated to the lot's size
  (Davies & Gather 1993): unit *i* is an outlier when
  ``|x_i − median| / σ̂ > g(n, α)``, where ``g`` is the 1 − α quantile of
  ``max_i |x_i − median| / σ̂`` over normal samples of size *n*, so that a
  clean normal lot names no unit with probability 1 − α (per term);
* a **two-sided normal tolerance interval** ``x̄ ± k·s`` computed from the units
  the screen kept, which contains at least a fraction P (coverage) of the
  population with confidence γ. ``k`` is exact (Odeh 1978; Krishnamoorthy &
  Mathew 2009, eq. 2.3.3): with ν = n − 1 and ``r(z)`` the solution of
  Φ(z + r) − Φ(z − r) = P,

  .. math::

      \gamma = 2\int_0^\infty P\left(\chi^2_\nu > \frac{\nu\, r(u/\sqrt n)^2}{k^2}\right) \varphi(u)\, du,

  solved for ``k``; Howe's (1969) and Guenther's (1977) closed-form
  approximations are given for comparison (the NIST/SEMATECH e-Handbook,
  section 7.2.6.3, uses Howe's).

Why this screen and not another. The tolerance interval is there to catch the
unit that differs, so the screen must not be moved by that unit: Grubbs' test
and the generalized ESD (Rosner 1983) start from the mean and standard
deviation, which one noisy unit inflates (masking), and the generalized ESD
needs an assumed maximum number of outliers. The median and MAD have a 50 %
breakdown point, so up to half the lot can be wrong without moving them much;
the fixed 3.5 cut of Iglewicz & Hoaglin's modified z-score, however, names a
clean unit far more often than its nominal rate in lots of 10 to 30, which is
why the threshold is calibrated to *n* here, by a seeded simulation
(deterministic: the same lot gives the same answer).

Magnitudes (standard deviations and Allan noise coefficients) are positive and
vary between units by factors, so they are analysed on a log scale
(``scale="log"``: a log-normal lot, whose tolerance interval is the
exponential of the normal one and never goes below zero); biases are analysed
as they are (``scale="linear"``).

Measured behaviour (seeded Monte Carlo, :func:`coverage_monte_carlo`; 20 000 normal lots per size): the exact
interval held at least 95 % of the population in 90.2, 90.2, 89.7 and 90.0 % (± 0.2) of lots of 5, 10, 20
and 50 units. On clean lots of 20 the screen at α = 0.05 named a unit in 4.9 % of them, and the interval from
the kept units then held its coverage in 87.8 % (± 0.3) of lots; at α = 0.05/18 (the fleet chapter's share
per term for a lot judged on 18 terms) it named one in 0.25 % and the interval kept 89.4 % (± 0.3). With one
unit 10σ off and a second 4σ off, the second lay outside the screened interval in 66 % of lots of 20 and never
outside the unscreened one (the first unit's spread hides it); with three units 8σ off, each lay outside the
screened interval in 67 % of lots against 8 % unscreened.

References
----------
.. [1] R. E. Odeh, "Tables of two-sided tolerance factors for a normal
   distribution", Communications in Statistics - Simulation and Computation
   7 (1978) 183-201.
.. [2] K. Krishnamoorthy and T. Mathew, *Statistical Tolerance Regions*,
   Wiley 2009, section 2.3.
.. [3] W. G. Howe, "Two-sided tolerance limits for normal populations, some
   improvements", JASA 64 (1969) 610-620.
.. [4] W. C. Guenther, "Sampling inspection in statistical quality control",
   Griffin 1977 (the correction to Howe's factor).
.. [5] ISO 16269-6:2014, *Statistical interpretation of data, Part 6:
   Determination of statistical tolerance intervals*, Annex F (tables of k).
.. [6] NIST/SEMATECH e-Handbook of Statistical Methods, section 7.2.6.3,
   "Tolerance intervals for a normal distribution".
.. [7] L. Davies and U. Gather, "The identification of multiple outliers",
   JASA 88 (1993) 782-792.
.. [8] B. Iglewicz and D. C. Hoaglin, *How to Detect and Handle Outliers*,
   ASQC 1993.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.special
import scipy.stats

from imuchar_helpers.errors import ImucharError

#: 1 / Φ⁻¹(3/4): makes the MAD a consistent estimator of σ for normal data.
MAD_TO_SIGMA = 1.0 / scipy.stats.norm.ppf(0.75)  # 1.4826...
#: Draws of the seeded simulation that calibrates the outlier threshold.
SCREEN_DRAWS = 20000
SCREEN_SEED = 20261215
#: The fewest units a tolerance interval or a screen is computed from.
MIN_UNITS = 3
SCALES = ("linear", "log")
METHODS = ("exact", "howe", "guenther")

# Gauss-Legendre nodes for the exact factor's integral over u = √n·z in [0, 10] (φ(10) ≈ 8e-23).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(160)
_U = 5.0 * (_NODES + 1.0)
_W = 5.0 * _WEIGHTS * scipy.stats.norm.pdf(_U)


def _check_fraction(value: float, name: str) -> float:
    value = float(value)
    if not 0.0 < value < 1.0:
        raise ImucharError(f"{name} must lie strictly between 0 and 1, got {value!r}")
    return value


def _half_width(z: np.ndarray, coverage: float) -> np.ndarray:
    """R with Φ(z + r) − Φ(z − r) = coverage, for every z (Newton's method from the one-tail guess)."""
    z = np.abs(z)
    r = np.maximum(z + scipy.stats.norm.ppf(coverage), scipy.stats.norm.ppf((1.0 + coverage) / 2.0))
    for _ in range(60):
        f = scipy.special.ndtr(z + r) - scipy.special.ndtr(z - r) - coverage
        df = scipy.stats.norm.pdf(z + r) + scipy.stats.norm.pdf(z - r)
        step = f / df
        r = r - step
        if np.max(np.abs(step)) < 1e-14:
            break
    return r


def _exact_confidence(k: float, r2_nu: np.ndarray, nu: int) -> float:
    return float(2.0 * np.sum(_W * scipy.stats.chi2.sf(r2_nu / (k * k), nu)))


@functools.lru_cache(maxsize=256)
def tolerance_factor(n: int, *, coverage: float = 0.95, confidence: float = 0.90, method: str = "exact") -> float:
    """The two-sided normal tolerance factor k: x̄ ± k·s holds a fraction ``coverage`` with probability ``confidence``.

    Parameters
    ----------
    n : int
        Number of units (n ≥ 2); s has n − 1 degrees of freedom.
    coverage : float
        P, the fraction of the population the interval must contain.
    confidence : float
        γ, the probability that it does.
    method : {"exact", "howe", "guenther"}
        "exact": the integral of the module docstring [1]_ [2]_, solved for k
        (Gauss-Legendre quadrature on 160 nodes, Brent's root), agreeing with
        ISO 16269-6 Annex F to its 4 decimals [5]_; "howe": Howe's
        k = √(ν(1 + 1/n) z²₍₁₊P₎/₂ / χ²₁₋γ,ν) [3]_ [6]_; "guenther": Howe's
        times √(1 + (n − 3 − χ²₁₋γ,ν)/(2(n + 1)²)) [4]_.

    Returns
    -------
    float
        k (dimensionless).

    Examples
    --------
    >>> round(tolerance_factor(20, coverage=0.95, confidence=0.90), 4)
    2.5696
    """
    if int(n) != n or n < 2:
        raise ImucharError(f"a tolerance interval needs at least 2 units, got n = {n!r}")
    n = int(n)
    coverage = _check_fraction(coverage, "coverage")
    confidence = _check_fraction(confidence, "confidence")
    if method not in METHODS:
        raise ImucharError(f"tolerance factor method {method!r} is not known; use one of {', '.join(METHODS)}")
    nu = n - 1
    z_half = scipy.stats.norm.ppf((1.0 + coverage) / 2.0)
    chi2_low = scipy.stats.chi2.ppf(1.0 - confidence, nu)
    howe = math.sqrt(nu * (1.0 + 1.0 / n) * z_half**2 / chi2_low)
    if method == "howe":
        return howe
    if method == "guenther":
        return howe * math.sqrt(1.0 + (n - 3.0 - chi2_low) / (2.0 * (n + 1.0) ** 2))
    r2_nu = nu * _half_width(_U / math.sqrt(n), coverage) ** 2
    low, high = 0.5 * howe, 2.0 * howe
    while _exact_confidence(high, r2_nu, nu) < confidence:
        high *= 2.0
    return float(scipy.optimize.brentq(lambda k: _exact_confidence(k, r2_nu, nu) - confidence, low, high, xtol=1e-12,
                                       rtol=1e-12))


def interval_content(lower, upper, *, mean: float = 0.0, sigma: float = 1.0) -> np.ndarray:
    """The fraction of a normal population N(mean, sigma²) inside [lower, upper] (arrays broadcast)."""
    upper_z, lower_z = (np.asarray(upper) - mean) / sigma, (np.asarray(lower) - mean) / sigma
    return scipy.special.ndtr(upper_z) - scipy.special.ndtr(lower_z)


@dataclass(frozen=True)
class RobustSpread:
    """Median and normal-consistent MAD of a sample, in the sample's unit (or its log on a log scale)."""

    median: float
    sigma: float
    n: int


def robust_spread(values) -> RobustSpread:
    """Median and σ̂ = 1.4826·median(|x − median|) [8]_.

    Where more than half the values are equal the MAD is 0; the mean absolute
    deviation from the median, × √(π/2), is used instead (Iglewicz & Hoaglin's
    fallback), which is 0 only when every value is the same.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ImucharError("robust_spread needs at least one value")
    median = float(np.median(x))
    deviation = np.abs(x - median)
    sigma = MAD_TO_SIGMA * float(np.median(deviation))
    if sigma == 0.0:
        sigma = math.sqrt(math.pi / 2.0) * float(deviation.mean())
    return RobustSpread(median, sigma, int(x.size))


@functools.lru_cache(maxsize=256)
def screen_threshold(n: int, *, alpha: float = 0.05) -> float:
    """g(n, α): the 1 − α quantile of max |x − median|/σ̂ over normal samples of size n [7]_.

    Computed by a seeded simulation of :data:`SCREEN_DRAWS` samples, so the
    same (n, α) always gives the same threshold.
    """
    if int(n) != n or n < MIN_UNITS:
        raise ImucharError(f"the outlier screen needs at least {MIN_UNITS} units, got n = {n!r}")
    alpha = _check_fraction(alpha, "alpha")
    rng = np.random.default_rng([SCREEN_SEED, int(n)])
    x = rng.standard_normal((SCREEN_DRAWS, int(n)))
    median = np.median(x, axis=1, keepdims=True)
    sigma = MAD_TO_SIGMA * np.median(np.abs(x - median), axis=1)
    scores = np.max(np.abs(x - median), axis=1) / sigma
    return float(np.quantile(scores, 1.0 - alpha))


@dataclass(frozen=True)
class OutlierScreen:
    """The Hampel identifier's result: every unit's robust score and which exceed the threshold.

    Attributes
    ----------
    scores : tuple of float
        |x − median| / σ̂ per value (dimensionless; inf where σ̂ is 0 and the value differs).
    threshold : float
        g(n, α).
    outliers : tuple of int
        Indices (into the values) of the outliers, most extreme first.
    alpha : float
        The per-term probability of naming a unit of a clean normal lot.
    """

    scores: tuple[float, ...]
    threshold: float
    outliers: tuple[int, ...]
    alpha: float


def outlier_screen(values, *, alpha: float = 0.05) -> OutlierScreen:
    """Flag the values that lie too far from the median, in units of σ̂, for a lot of this size (see the module
    docstring).

    Parameters
    ----------
    values : array_like
        One term of every unit, on the scale the screen should work on (take logs first for magnitudes).
    alpha : float
        Per-term false-alarm probability for a clean normal lot.
    """
    x = np.asarray(values, dtype=float)
    threshold = screen_threshold(x.size, alpha=alpha)
    spread = robust_spread(x)
    deviation = np.abs(x - spread.median)
    with np.errstate(divide="ignore", invalid="ignore"):
        scores = np.where(deviation == 0, 0.0, deviation / spread.sigma if spread.sigma > 0 else np.inf)
    flagged = [int(i) for i in np.argsort(-scores, kind="stable") if scores[i] > threshold]
    return OutlierScreen(tuple(float(s) for s in scores), threshold, tuple(flagged), float(alpha))


@dataclass(frozen=True)
class ToleranceInterval:
    """A two-sided normal (or log-normal) tolerance interval, in the unit of the values.

    Attributes
    ----------
    lower, upper : float
        The limits.
    mean, sd : float
        x̄ and s of the units it was computed from (of the logs on a log scale).
    k_factor : float
        The tolerance factor used.
    n : int
        Units it was computed from.
    coverage, confidence : float
        P and γ.
    method, scale : str
        How k was computed; "linear" or "log".
    """

    lower: float
    upper: float
    mean: float
    sd: float
    k_factor: float
    n: int
    coverage: float
    confidence: float
    method: str
    scale: str

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies inside the interval (its ends included)."""
        return self.lower <= value <= self.upper


def _to_scale(values: np.ndarray, scale: str) -> np.ndarray:
    if scale not in SCALES:
        raise ImucharError(f"scale {scale!r} is not known; use one of {', '.join(SCALES)}")
    if scale == "log":
        if np.any(values <= 0):
            raise ImucharError("a log-scale term needs positive values; analyse it with scale='linear'")
        return np.log(values)
    return values


def tolerance_interval(values, *, coverage: float = 0.95, confidence: float = 0.90, method: str = "exact",
                       scale: str = "linear") -> ToleranceInterval:
    """x̄ ± k·s of ``values`` (or exp of it over their logs with ``scale="log"``), with k from
    :func:`tolerance_factor`.
    """
    x = _to_scale(np.asarray(values, dtype=float), scale)
    k = tolerance_factor(x.size, coverage=coverage, confidence=confidence, method=method)
    mean, sd = float(x.mean()), float(x.std(ddof=1))
    lower, upper = mean - k * sd, mean + k * sd
    if scale == "log":
        lower, upper = math.exp(lower), math.exp(upper)
    return ToleranceInterval(lower, upper, mean, sd, k, int(x.size), coverage, confidence, method, scale)


@dataclass(frozen=True)
class LotTerm:
    """One term (one sensor axis) across a lot.

    Attributes
    ----------
    units : tuple of str
        Every unit's name, in lot order.
    values : tuple of float or None
        Every unit's value in the term's unit; None where the unit has no value (not resolved, not built).
    median : float or None
        The median of the values there are.
    robust_sd : float or None
        1.4826·MAD of the values there are, in the term's unit.
    robust_sd_log : float or None
        On a log scale, 1.4826·MAD of the logs (≈ the relative spread: 0.05 is 5 %).
    scale : str
        "linear" or "log".
    screen : OutlierScreen or None
        None with fewer than :data:`MIN_UNITS` values.
    outliers : tuple of str
        The units the screen named, most extreme first.
    interval : ToleranceInterval or None
        From the units the screen kept; None with fewer than :data:`MIN_UNITS` of them.
    outside : tuple of str
        Every unit whose value lies outside the interval (the outliers among them, as a rule).
    """

    units: tuple[str, ...]
    values: tuple[float | None, ...]
    median: float | None
    robust_sd: float | None
    robust_sd_log: float | None
    scale: str
    screen: OutlierScreen | None
    outliers: tuple[str, ...]
    interval: ToleranceInterval | None
    outside: tuple[str, ...]

    @property
    def n_values(self) -> int:
        """How many units have a value (None where a unit's term was not resolved)."""
        return sum(v is not None for v in self.values)


def lot_term(values, *, units, scale: str = "linear", coverage: float = 0.95, confidence: float = 0.90,
             alpha: float = 0.05, method: str = "exact", min_values: int = MIN_UNITS) -> LotTerm:
    """Summarise one term over a lot: median, robust spread, outlier screen, tolerance interval, units outside it.

    Parameters
    ----------
    values : sequence of float or None
        One value per unit (None where there is none), in the term's unit.
    units : sequence of str
        The units' names, as long as ``values``.
    scale : {"linear", "log"}
        "log" for positive magnitudes (the screen and the interval work on the logs).
    coverage, confidence, method
        Of the tolerance interval (:func:`tolerance_interval`).
    alpha : float
        Of the outlier screen (:func:`outlier_screen`).
    min_values : int
        The fewest values the screen and the interval are computed from (at least :data:`MIN_UNITS`). A term that
        only some units resolve is a selected subset (the units whose record happens to show it), so a caller
        may ask for, say, half the lot.
    """
    units = tuple(str(u) for u in units)
    if len(units) != len(values):
        raise ImucharError(f"lot_term got {len(values)} values for {len(units)} units; give one value per unit")
    present = [(u, float(v)) for u, v in zip(units, values) if v is not None and math.isfinite(float(v))]
    clean = tuple(None if v is None or not math.isfinite(float(v)) else float(v) for v in values)
    if not present:
        return LotTerm(units, clean, None, None, None, scale, None, (), None, ())
    names = [u for u, _ in present]
    x = np.array([v for _, v in present])
    spread = robust_spread(x)
    on_scale = _to_scale(x, scale)
    log_sd = robust_spread(on_scale).sigma if scale == "log" else None
    screen, outliers, interval, outside = None, (), None, ()
    min_values = max(int(min_values), MIN_UNITS)
    if x.size >= min_values:
        screen = outlier_screen(on_scale, alpha=alpha)
        outliers = tuple(names[i] for i in screen.outliers)
        kept = np.array([v for i, v in enumerate(x) if i not in screen.outliers])
        if kept.size >= MIN_UNITS:
            interval = tolerance_interval(kept, coverage=coverage, confidence=confidence, method=method, scale=scale)
            outside = tuple(u for u, v in present if not interval.contains(v))
    return LotTerm(units, clean, spread.median, spread.sigma, log_sd, scale, screen, outliers, interval, outside)


def coverage_monte_carlo(n: int, *, draws: int = 2000, coverage: float = 0.95, confidence: float = 0.90,
                         screen: bool = False, alpha: float = 0.05, seed: int = 0) -> dict:
    """Measure how often the tolerance interval of a normal sample of n holds at least ``coverage`` of N(0, 1).

    Parameters
    ----------
    n : int
        Units per simulated lot.
    draws : int
        Simulated lots.
    screen : bool
        Apply the outlier screen first and compute the interval from the kept units, as :func:`lot_term` does.

    Returns
    -------
    dict
        ``achieved_confidence`` (the fraction of lots whose interval held at least ``coverage``, to compare with
        ``confidence``), its binomial standard error ``se``, ``mean_content`` and, with ``screen``, the fraction of
        clean lots in which the screen named at least one unit (``screen_false_alarm``).
    """
    rng = np.random.default_rng(seed)
    samples = rng.standard_normal((int(draws), int(n)))
    contents = np.empty(int(draws))
    alarms = 0
    for i, x in enumerate(samples):
        if screen:
            flagged = outlier_screen(x, alpha=alpha).outliers
            alarms += bool(flagged)
            x = np.delete(x, flagged)
        ti = tolerance_interval(x, coverage=coverage, confidence=confidence)
        contents[i] = interval_content(ti.lower, ti.upper)
    achieved = float(np.mean(contents >= coverage))
    out = {"n": int(n), "draws": int(draws), "coverage": coverage, "confidence": confidence,
           "achieved_confidence": achieved, "se": math.sqrt(achieved * (1 - achieved) / draws),
           "mean_content": float(contents.mean())}
    if screen:
        out["screen_false_alarm"] = alarms / draws
    return out
