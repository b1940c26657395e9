"""Why the thesis's −0.045 deg/s Simulink mean cannot come from the model it describes: the mechanisms tested.

Each mechanism that could move the mean of a zero-bias record is evaluated at the level the thesis states or
implies (:func:`explain_thesis_mean`); chapter 5 shows the table under ``ctx.plugin_part("thesis", "mean")``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import pandas as pd
from scipy import stats

from imuchar_helpers.analysis.gyro_model import (
    ARW_PER_N,
    BI_PER_B,
    RRW_PER_K,
    SIMULINK_DAMPING,
    SIMULINK_NATURAL_FREQUENCY_HZ,
    GyroModel,
    sample_count,
)
from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.thesis.simulink import (
    EPSON_RANGE_ASSUMED_DEG_S,
    THESIS_ARW_DEG_RT_HR,
    THESIS_SENSITIVITY_GAIN,
    THESIS_SIMULINK_MEAN_DEG_S,
    thesis_simulink_params,
)


@dataclass(frozen=True)
class MeanHypothesis:
    """One mechanism that could move the mean of a zero-bias record away from zero.

    Attributes
    ----------
    name, description : str
        Short id and what the mechanism is.
    in_thesis_model : bool
        Whether the thesis's described model contains this element.
    kind : {"random", "deterministic"}
        Whether the mechanism gives a zero-mean random record mean (with a
        standard error) or a fixed offset.
    assumed_level : float or None
        The level the mechanism is evaluated at, in ``level_unit`` (None if no
        value is published).
    level_unit : str
        Unit of ``assumed_level`` and ``level_for_observed``.
    mean_scale_deg_s : float or None
        Random: standard error of the record mean at the assumed level, deg/s.
        Deterministic: the offset it produces, deg/s (signed).
    z_score : float or None
        |observed| / standard error (random kind only).
    p_value : float or None
        Two-sided normal probability of a mean at least that far from zero (random only).
    level_for_observed : float or None
        The level at which the mechanism gives |observed| (as one standard error
        for the random kind, exactly for the deterministic kind).
    verdict : str
        ``"consistent"`` (random: z ≤ 2; deterministic: same sign, within a
        factor 2), ``"unlikely"`` (2 < z ≤ 4), ``"ruled out"``, or
        ``"no level to test"`` when no level is published.
    basis : str
        ``"analytic"`` (follows from the stated model) or ``"inference"`` (a
        guess at what the unpublished Simulink diagram may have contained).
    """

    name: str
    description: str
    in_thesis_model: bool
    kind: str
    assumed_level: float | None
    level_unit: str
    mean_scale_deg_s: float | None
    z_score: float | None
    p_value: float | None
    level_for_observed: float | None
    verdict: str
    basis: str

    def to_dict(self) -> dict:
        """Plain JSON-able dict."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = float(value) if isinstance(value, (float, np.floating)) else value
        return out


@dataclass(frozen=True)
class ThesisMeanExplanation:
    """Why a zero-bias model can, or cannot, show the thesis's −0.045 deg/s mean.

    Attributes
    ----------
    observed_mean_deg_s : float
        The mean to explain, deg/s.
    duration_s, fs_hz : float
        Record length (s) and sampling rate (Hz) assumed for it.
    n_samples : int
        Samples in such a record.
    hypotheses : tuple of MeanHypothesis
        One row per mechanism.
    simulated_means_deg_s : tuple of float
        Record means of :func:`thesis_simulink_epson` (x axis) for seeds 0…k−1, deg/s.
    simulated_mean_std_deg_s : float
        Their sample standard deviation, deg/s (checks the analytic white-noise
        standard error).
    summary : str
        One paragraph, built from the numbers above.
    """

    observed_mean_deg_s: float
    duration_s: float
    fs_hz: float
    n_samples: int
    hypotheses: tuple
    simulated_means_deg_s: tuple
    simulated_mean_std_deg_s: float
    summary: str

    def table(self) -> pd.DataFrame:
        """The hypotheses as a DataFrame, one row each."""
        return pd.DataFrame([h.to_dict() for h in self.hypotheses])

    def to_dict(self) -> dict:
        """Plain JSON-able dict."""
        return {
            "observed_mean_deg_s": float(self.observed_mean_deg_s),
            "duration_s": float(self.duration_s),
            "fs_hz": float(self.fs_hz),
            "n_samples": int(self.n_samples),
            "hypotheses": [h.to_dict() for h in self.hypotheses],
            "simulated_means_deg_s": [float(m) for m in self.simulated_means_deg_s],
            "simulated_mean_std_deg_s": float(self.simulated_mean_std_deg_s),
            "summary": self.summary,
        }


def _walk_mean_factor(n: int) -> float:
    """Var(mean)/Var(step) of a walk x_0 = 0, x_j = Σ_{i≤j} s_i over n samples: Σ_{k<n} k² / n²."""
    return (n - 1) * n * (2 * n - 1) / 6.0 / n**2


def _random_verdict(z: float) -> str:
    return "consistent" if z <= 2 else ("unlikely" if z <= 4 else "ruled out")


def _flicker_mean_factor(n: int) -> float:
    """σ_mean / B of flicker started from rest over ``n`` samples (Kasdin's causal filter, α = 1): √(Σ H_m²)/n."""
    k = np.arange(1, n)
    h = np.empty(n)
    h[0] = 1.0
    h[1:] = np.cumprod((k - 0.5) / k)  # Kasdin α = 1
    return float(np.sqrt(np.sum(np.cumsum(h) ** 2)) / n)


@dataclass(frozen=True)
class _Setting:
    """The record and the levels every mechanism is evaluated at (see :func:`explain_thesis_mean`)."""

    observed: float
    n: int
    duration: float
    fs: float
    arw_deg_rt_hr: float
    bias_instability_deg_hr: float
    gain: float
    range_deg_s: float

    @property
    def target(self) -> float:
        return abs(self.observed)

    @property
    def n_density(self) -> float:
        return self.arw_deg_rt_hr / ARW_PER_N

    @property
    def walk(self) -> float:
        return math.sqrt(_walk_mean_factor(self.n))  # σ_mean per unit step std

    @property
    def sigma_white(self) -> float:
        return self.n_density / math.sqrt(self.duration)


def _random_row(setting: _Setting, name, description, in_model, level, unit, sigma, needed, basis) -> MeanHypothesis:
    z = setting.target / sigma
    p_value = float(2 * stats.norm.sf(z))
    return MeanHypothesis(name, description, in_model, "random", level, unit, sigma, z, p_value, needed,
                          _random_verdict(z), basis)


def _fixed_row(setting: _Setting, name, description, in_model, level, unit, offset, needed, basis) -> MeanHypothesis:
    same_sign = offset * setting.observed > 0
    ratio = abs(offset) / setting.target
    verdict = "consistent" if same_sign and 0.5 <= ratio <= 2 else "ruled out"
    return MeanHypothesis(name, description, in_model, "deterministic", level, unit, offset, None, None, needed,
                          verdict, basis)


def _noise_hypotheses(s: _Setting) -> list[MeanHypothesis]:
    """The white noise the thesis's model names, and two ways its level could have been misapplied."""
    arw, gain, target = s.arw_deg_rt_hr, s.gain, s.target
    # Simulink Band-Limited White Noise: output variance = noise power / sample time
    power_misuse_std = gain * math.sqrt(arw * s.fs)
    return [
        _random_row(s, "white_noise",
                    "white rate noise at the stated ARW, the only random term the thesis's model names",
                    True, arw, "deg/rt-h", s.sigma_white, ARW_PER_N * target * math.sqrt(s.duration), "analytic"),
        _random_row(s, "gain_on_noise",
                    "the 0.125 gain applied to the noise instead of the rate (shrinks the noise); level = gain on the "
                    "noise",
                    True, gain, "gain on noise", gain * s.sigma_white, target / s.sigma_white, "inference"),
        _random_row(s, "noise_power_entered_as_arw",
                    "the ARW number (0.2) typed as the Band-Limited White Noise power in (deg/s)^2/Hz, then the gain: "
                    f"record std {power_misuse_std:.3g} deg/s; level = noise power",
                    True, arw, "(deg/s)^2/Hz", power_misuse_std / math.sqrt(s.n),
                    (target * math.sqrt(s.n) / gain) ** 2 / s.fs, "inference"),
    ]


def _drift_hypotheses(s: _Setting) -> list[MeanHypothesis]:
    """Slow random terms the thesis's model leaves out (flicker, rate random walk) or could hide (an integrator)."""
    target, walk = s.target, s.walk
    b_deg_s = s.bias_instability_deg_hr / BI_PER_B
    flicker_factor = _flicker_mean_factor(s.n)
    integ_sigma = s.gain * s.n_density / math.sqrt(s.fs) * walk
    return [
        _random_row(s, "bias_instability_from_rest",
                    "flicker bias instability at the datasheet level, generated causally from t = 0 with no mean "
                    "removed (absent from the thesis's model; this project's generator removes the record mean)",
                    False, s.bias_instability_deg_hr, "deg/h", flicker_factor * b_deg_s,
                    BI_PER_B * target / flicker_factor, "analytic"),
        MeanHypothesis(
            "rate_random_walk",
            "rate random walk starting at zero (absent from the thesis's model; no datasheet value, so only the level "
            "needed is given)",
            False, "random", None, "deg/h/rt-h", None, None, None,
            RRW_PER_K * target * math.sqrt(s.fs) / walk, "no level to test", "analytic",
        ),
        _random_row(s, "integrating_dynamics",
                    "a pole at s = 0 in the 'MEMS Gyro Dynamics' block, so the output is the integrated (angle) random "
                    "walk times the gain; level = ARW. Its Allan deviation would rise with slope +1/2 at every tau, "
                    "which the thesis's remark that Fig. 31 has the shape of the real data does not support (the "
                    "figure cannot be checked)",
                    True, s.arw_deg_rt_hr, "deg/rt-h", integ_sigma,
                    ARW_PER_N * target * math.sqrt(s.fs) / (s.gain * walk), "inference"),
    ]


def _offset_hypotheses(s: _Setting) -> list[MeanHypothesis]:
    """Deterministic offsets: a start-up transient of the dynamics, a truncating quantizer."""
    target, duration, range_deg_s = s.target, s.duration, s.range_deg_s
    wn = 2 * math.pi * SIMULINK_NATURAL_FREQUENCY_HZ
    lsb_16 = 2 * range_deg_s / 2**16
    return [
        _fixed_row(s, "start_up_transient",
                   "the dynamics starting from an initial output y0 (zero slope) instead of rest; level = y0 at the "
                   f"full range (needs a transient area of {target * duration:.4g} deg)",
                   True, range_deg_s, "deg/s initial output", -range_deg_s * 2 * SIMULINK_DAMPING / (wn * duration),
                   target * duration * wn / (2 * SIMULINK_DAMPING), "inference"),
        _fixed_row(s, "truncating_quantizer",
                   "a floor-rounding conversion to 16-bit counts (bias −LSB/2) instead of round-to-nearest; level = "
                   f"LSB (needed LSB = 16 bits over ±{2 * target * 2**15:.4g} deg/s)",
                   False, lsb_16, "deg/s LSB", -lsb_16 / 2, 2 * target, "inference"),
    ]


def _simulated_means(s: _Setting, n_seeds: int) -> list[float]:
    """The x-axis record means of ``n_seeds`` runs of the thesis's model (seeds 0…k−1), deg/s."""
    means = []
    if n_seeds > 0:
        model = GyroModel(thesis_simulink_params(range_deg_s=s.range_deg_s, sensitivity_gain=s.gain))
        for seed in range(int(n_seeds)):
            sim = model.simulate_static(s.duration, s.fs, seed=seed, keep_components=False)
            means.append(float(np.mean(sim.rate_deg_s[:, 0])))
    return means


def _summary(s: _Setting, rows: list[MeanHypothesis], n_means: int, mc_std: float) -> str:
    """One paragraph from the numbers: the white-noise test, the levels needed, the mechanisms able to give the mean."""
    by_name = {r.name: r for r in rows}
    white = by_name["white_noise"]
    possible = [r.name for r in rows if r.verdict == "consistent"]
    return (
        f"Under the model as described (white noise at {s.arw_deg_rt_hr} deg/rt-h, zero bias) the mean of a "
        f"{s.duration / 3600:.3g} h record at {s.fs:g} Hz has standard error {white.mean_scale_deg_s:.3g} deg/s "
        f"({n_means} simulated records: std of their means {mc_std:.3g} deg/s), so {s.observed:+.3g} deg/s lies "
        f"{white.z_score:.0f} standard errors from zero: the run that produced it cannot have been that model. "
        f"White noise would need ARW {white.level_for_observed:.3g} deg/rt-h; flicker from rest would need "
        f"BI {by_name['bias_instability_from_rest'].level_for_observed:.3g} deg/h; a rate random walk would need "
        f"{by_name['rate_random_walk'].level_for_observed:.3g} deg/h/rt-h. "
        f"Mechanisms able to give the number at the stated levels (inference about the unpublished diagram): "
        f"{', '.join(possible) if possible else 'none'}."
    )


def explain_thesis_mean(
    observed_mean_deg_s: float = THESIS_SIMULINK_MEAN_DEG_S,
    duration_s: float = 5 * 3600,
    fs: float = 20.0,
    *,
    arw_deg_rt_hr: float = THESIS_ARW_DEG_RT_HR,
    bias_instability_deg_hr: float = 6.0,
    sensitivity_gain: float = THESIS_SENSITIVITY_GAIN,
    range_deg_s: float = EPSON_RANGE_ASSUMED_DEG_S,
    n_seeds: int = 20,
) -> ThesisMeanExplanation:
    """Test mechanisms that could give a zero-bias 5 h simulation a mean of −0.045 deg/s.

    For each mechanism the standard error of the record mean (random terms) or
    the offset (deterministic ones) is computed at a stated level, together
    with the level that would be needed. Formulas, for T = n/fs:

    * white rate noise, density N: σ_mean = N/√T (n samples of std N·√fs);
    * flicker started from rest (Kasdin's causal filter, no mean removed):
      σ_mean = √(Σ H_m²)/n · B → √(2/π)·B, H_m the running sum of the filter;
    * a walk with step std s (rate random walk, s = K/√fs; or white noise
      integrated by a pole at s = 0, s = N/√fs): σ_mean² = s²·Σ_{k<n} k²/n² ≈ s²·fs·T/3;
    * a start-up transient of H(s) from an initial output y0 at rest slope:
      offset = y0·2ζ/(ωn·T) (the transient's area over the record);
    * a truncating (floor) quantizer of LSB q: offset = −q/2.

    Which of these the unpublished Simulink diagram contained is inference;
    the verdicts only say which are arithmetically able to produce the number.
    ``n_seeds`` runs of :func:`thesis_simulink_epson` check the first formula
    on data.

    Parameters
    ----------
    observed_mean_deg_s : float
        Mean to explain, deg/s (thesis: −0.045).
    duration_s, fs : float
        Record length, s, and sampling rate, Hz.
    arw_deg_rt_hr, bias_instability_deg_hr : float
        Levels evaluated (Epson datasheet: 0.2 deg/√h, 6 deg/h).
    sensitivity_gain : float
        The thesis's gain (0.125).
    range_deg_s : float
        Range assumed for the 16-bit saturation and LSB, deg/s.
    n_seeds : int
        Monte Carlo runs (0 to skip).
    """
    observed = float(observed_mean_deg_s)
    if not math.isfinite(observed) or observed == 0:
        raise ImucharError(f"observed_mean_deg_s must be a finite non-zero mean, got {observed_mean_deg_s!r}")
    fs = positive_number(fs, "fs")
    n = sample_count(duration_s, fs)
    setting = _Setting(observed=observed, n=n, duration=n / fs, fs=fs, arw_deg_rt_hr=arw_deg_rt_hr,
                       bias_instability_deg_hr=bias_instability_deg_hr, gain=float(sensitivity_gain),
                       range_deg_s=range_deg_s)
    rows = _noise_hypotheses(setting) + _drift_hypotheses(setting) + _offset_hypotheses(setting)
    means = _simulated_means(setting, n_seeds)
    mc_std = float(np.std(means, ddof=1)) if len(means) > 1 else float("nan")
    return ThesisMeanExplanation(
        observed_mean_deg_s=observed,
        duration_s=setting.duration,
        fs_hz=fs,
        n_samples=n,
        hypotheses=tuple(rows),
        simulated_means_deg_s=tuple(means),
        simulated_mean_std_deg_s=mc_std,
        summary=_summary(setting, rows, len(means), mc_std),
    )
