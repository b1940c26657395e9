"""The thesis's Simulink gyro run (Young 2015, sec. 4.4), redone, and the test of its reported mean.

Only for runs with ``thesis = true``: chapter 5 shows this section through
:meth:`~imuchar_helpers.chapters.context.ChapterContext.thesis_part`, and on any
other run none of it is computed. The simulator itself is device-neutral and
lives in :mod:`imuchar_helpers.analysis.gyro_model`; this module holds what the
thesis states, what has to be assumed to redo its run, and why its −0.045 deg/s
mean cannot come from the model it describes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
import pandas as pd
from scipy import stats

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.gyro_model import (
    ARW_PER_N,
    BI_PER_B,
    RRW_PER_K,
    SIMULINK_DAMPING,
    SIMULINK_NATURAL_FREQUENCY_HZ,
    GyroModel,
    GyroParams,
    SimulatedGyro,
    sample_count,
)
from imuchar_helpers.analysis.noise_terms import slope_method
from imuchar_helpers.chapters.model import CONFIDENCE, TERMS, DeviceModel, _adev
from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.units import AXES

THESIS_SIMULINK_MEAN_DEG_S = -0.045  # Young 2015, sec. 4.4, mean of the 5 h Simulink run
THESIS_SENSITIVITY_GAIN = 0.125  # Young 2015, sec. 4.4, "gain sensitivity"
THESIS_ARW_DEG_RT_HR = 0.2  # Young 2015, sec. 4.4 (the Epson datasheet value)
EPSON_RANGE_ASSUMED_DEG_S = 150.0  # assumption, see data/datasheets/epson.toml



def thesis_simulink_params(
    *, range_deg_s: float = EPSON_RANGE_ASSUMED_DEG_S, sensitivity_gain: float = THESIS_SENSITIVITY_GAIN
) -> GyroParams:
    """The thesis's simple Simulink gyro (Young 2015, sec. 4.4, eq. 4.2, Fig. 29) as GyroParams.

    What the thesis states: ARW 0.2 deg/√h, a "sensitivity" gain of 0.125, a
    "MEMS Gyro Dynamics" transfer function, a 16-bit saturation, zero bias.
    What it does not state, and is assumed here: the transfer function (the
    Simulink block defaults ωn = 190 rad/s, ζ = 0.707), where the gain sits (on
    the true rate, as a scale factor; with the table still it then has no
    effect), and the range behind "16 bits" (``range_deg_s``, the Epson
    assumption of ``data/datasheets/epson.toml``). No quantizer: the thesis
    names only a saturation.
    """
    gain = float(sensitivity_gain)
    return GyroParams(
        arw_deg_rt_hr=THESIS_ARW_DEG_RT_HR,
        scale_cross=gain,
        natural_frequency_hz=SIMULINK_NATURAL_FREQUENCY_HZ,
        damping=SIMULINK_DAMPING,
        range_deg_s=range_deg_s,
        resolution_deg_s=0.0,
        notes=(
            "Young 2015 sec. 4.4: ARW 0.2 deg/rt-h, gain 0.125, MEMS dynamics, 16-bit saturation, zero bias",
            "assumed: Simulink-default dynamics (190 rad/s, 0.707); gain applied to the true rate; no quantizer",
            f"assumed: range ±{range_deg_s} deg/s (not given in the thesis)",
        ),
    )


def thesis_simulink_epson(duration_s: float = 5 * 3600, fs: float = 20.0, *, seed: int) -> SimulatedGyro:
    """Simulate the thesis's stationary 5 h Simulink run of the Epson gyro.

    Parameters
    ----------
    duration_s : float
        Record length, s (thesis: 5 h).
    fs : float
        Sampling rate, Hz (20 Hz, the rate of the thesis's recordings).
    seed : int
        Seed.

    Returns
    -------
    SimulatedGyro
        Output in deg/s. See :func:`thesis_simulink_params` for what is quoted
        and what is assumed, and :func:`explain_thesis_mean` for why this model
        cannot give the thesis's −0.045 deg/s mean.
    """
    return GyroModel(thesis_simulink_params()).simulate_static(duration_s, fs, seed=seed)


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
    duration = n / fs
    target = abs(observed)
    n_density = arw_deg_rt_hr / ARW_PER_N
    b_deg_s = bias_instability_deg_hr / BI_PER_B
    gain = float(sensitivity_gain)
    walk = math.sqrt(_walk_mean_factor(n))  # σ_mean per unit step std
    wn = 2 * math.pi * SIMULINK_NATURAL_FREQUENCY_HZ
    lsb_16 = 2 * range_deg_s / 2**16

    k = np.arange(1, n)
    h = np.empty(n)
    h[0] = 1.0
    h[1:] = np.cumprod((k - 0.5) / k)  # Kasdin α = 1
    flicker_factor = float(np.sqrt(np.sum(np.cumsum(h) ** 2)) / n)

    rows = []

    def random_row(name, description, in_model, level, unit, sigma, needed, basis):
        z = target / sigma
        p_value = float(2 * stats.norm.sf(z))
        rows.append(MeanHypothesis(
            name, description, in_model, "random", level, unit, sigma, z, p_value, needed, _random_verdict(z), basis
        ))

    def fixed_row(name, description, in_model, level, unit, offset, needed, basis):
        same_sign = offset * observed > 0
        ratio = abs(offset) / target
        verdict = "consistent" if same_sign and 0.5 <= ratio <= 2 else "ruled out"
        rows.append(MeanHypothesis(
            name, description, in_model, "deterministic", level, unit, offset, None, None, needed, verdict, basis
        ))

    sigma_white = n_density / math.sqrt(duration)
    random_row(
        "white_noise",
        "white rate noise at the stated ARW, the only random term the thesis's model names",
        True, arw_deg_rt_hr, "deg/rt-h", sigma_white, ARW_PER_N * target * math.sqrt(duration), "analytic",
    )
    random_row(
        "gain_on_noise",
        "the 0.125 gain applied to the noise instead of the rate (shrinks the noise); level = gain on the noise",
        True, gain, "gain on noise", gain * sigma_white, target / sigma_white, "inference",
    )
    # Simulink Band-Limited White Noise: output variance = noise power / sample time
    power_misuse_std = gain * math.sqrt(arw_deg_rt_hr * fs)
    random_row(
        "noise_power_entered_as_arw",
        "the ARW number (0.2) typed as the Band-Limited White Noise power in (deg/s)^2/Hz, then the gain: "
        f"record std {power_misuse_std:.3g} deg/s; level = noise power",
        True, arw_deg_rt_hr, "(deg/s)^2/Hz", power_misuse_std / math.sqrt(n), (target * math.sqrt(n) / gain) ** 2 / fs, "inference",
    )
    random_row(
        "bias_instability_from_rest",
        "flicker bias instability at the datasheet level, generated causally from t = 0 with no mean removed "
        "(absent from the thesis's model; this project's generator removes the record mean)",
        False, bias_instability_deg_hr, "deg/h", flicker_factor * b_deg_s, BI_PER_B * target / flicker_factor, "analytic",
    )
    rows.append(MeanHypothesis(
        "rate_random_walk",
        "rate random walk starting at zero (absent from the thesis's model; no datasheet value, so only the level needed is given)",
        False, "random", None, "deg/h/rt-h", None, None, None,
        RRW_PER_K * target * math.sqrt(fs) / walk, "no level to test", "analytic",
    ))
    integ_sigma = gain * n_density / math.sqrt(fs) * walk
    random_row(
        "integrating_dynamics",
        "a pole at s = 0 in the 'MEMS Gyro Dynamics' block, so the output is the integrated (angle) random walk "
        "times the gain; level = ARW. Its Allan deviation would rise with slope +1/2 at every tau, which the "
        "thesis's remark that Fig. 31 has the shape of the real data does not support (the figure cannot be checked)",
        True, arw_deg_rt_hr, "deg/rt-h", integ_sigma, ARW_PER_N * target * math.sqrt(fs) / (gain * walk), "inference",
    )
    fixed_row(
        "start_up_transient",
        "the dynamics starting from an initial output y0 (zero slope) instead of rest; level = y0 at the full range "
        f"(needs a transient area of {target * duration:.4g} deg)",
        True, range_deg_s, "deg/s initial output", -range_deg_s * 2 * SIMULINK_DAMPING / (wn * duration),
        target * duration * wn / (2 * SIMULINK_DAMPING), "inference",
    )
    fixed_row(
        "truncating_quantizer",
        "a floor-rounding conversion to 16-bit counts (bias −LSB/2) instead of round-to-nearest; level = LSB "
        f"(needed LSB = 16 bits over ±{2 * target * 2**15:.4g} deg/s)",
        False, lsb_16, "deg/s LSB", -lsb_16 / 2, 2 * target, "inference",
    )

    means = []
    if n_seeds > 0:
        model = GyroModel(thesis_simulink_params(range_deg_s=range_deg_s, sensitivity_gain=gain))
        for seed in range(int(n_seeds)):
            sim = model.simulate_static(duration, fs, seed=seed, keep_components=False)
            means.append(float(np.mean(sim.rate_deg_s[:, 0])))
    mc_std = float(np.std(means, ddof=1)) if len(means) > 1 else float("nan")

    by_name = {r.name: r for r in rows}
    white = by_name["white_noise"]
    possible = [r.name for r in rows if r.verdict == "consistent"]
    summary = (
        f"Under the model as described (white noise at {arw_deg_rt_hr} deg/rt-h, zero bias) the mean of a "
        f"{duration / 3600:.3g} h record at {fs:g} Hz has standard error {white.mean_scale_deg_s:.3g} deg/s "
        f"({len(means)} simulated records: std of their means {mc_std:.3g} deg/s), so {observed:+.3g} deg/s lies "
        f"{white.z_score:.0f} standard errors from zero: the run that produced it cannot have been that model. "
        f"White noise would need ARW {white.level_for_observed:.3g} deg/rt-h; flicker from rest would need "
        f"BI {by_name['bias_instability_from_rest'].level_for_observed:.3g} deg/h; a rate random walk would need "
        f"{by_name['rate_random_walk'].level_for_observed:.3g} deg/h/rt-h. "
        f"Mechanisms able to give the number at the stated levels (inference about the unpublished diagram): "
        f"{', '.join(possible) if possible else 'none'}."
    )
    return ThesisMeanExplanation(
        observed_mean_deg_s=observed,
        duration_s=duration,
        fs_hz=fs,
        n_samples=n,
        hypotheses=tuple(rows),
        simulated_means_deg_s=tuple(means),
        simulated_mean_std_deg_s=mc_std,
        summary=summary,
    )


# --------------------------------------------------------------------------- chapter 5's thesis section


@dataclass(frozen=True, eq=False)
class ThesisReplication:
    """The thesis's 5 h Simulink run of the Epson, redone, and the test of its mean.

    Attributes
    ----------
    sim : SimulatedGyro
        The record (deg/s).
    adev : AllanResult
        Its Allan deviation (3 channels).
    terms : tuple of NoiseTerms
        Slope-method terms of x, y, z.
    explanation : ThesisMeanExplanation
        From :func:`imuchar_helpers.analysis.gyro_model.explain_thesis_mean`.
    """

    sim: SimulatedGyro
    adev: AllanResult
    terms: tuple
    explanation: ThesisMeanExplanation

    def metrics(self) -> dict:
        """The ``thesis_replication`` metrics."""
        ex = self.explanation
        white = next(h for h in ex.hypotheses if h.name == "white_noise")
        return {
            "thesis_mean_deg_s": THESIS_SIMULINK_MEAN_DEG_S,
            "simulated_mean_deg_s": {axis: float(v) for axis, v in zip(AXES, np.mean(self.sim.rate_deg_s, axis=0))},
            "simulated_std_deg_s": {axis: float(v) for axis, v in zip(AXES, np.std(self.sim.rate_deg_s, axis=0, ddof=1))},
            "seed": self.sim.seed,
            "duration_s": self.sim.duration_s,
            "fs_hz": self.sim.fs_hz,
            "arw_recovered_deg_rt_hr": {axis: t.arw_deg_rt_hr.value for axis, t in zip(AXES, self.terms)},
            "standard_error_of_mean_deg_s": white.mean_scale_deg_s,
            "z_score_of_thesis_mean": white.z_score,
            "arw_needed_for_thesis_mean_deg_rt_hr": white.level_for_observed,
            "monte_carlo_std_of_means_deg_s": ex.simulated_mean_std_deg_s,
            "consistent_mechanisms": [h.name for h in ex.hypotheses if h.verdict == "consistent"],
            "explanation": ex.to_dict(),
        }


def thesis_replication(*, seed: int, n_seeds: int = 20) -> ThesisReplication:
    """Redo the thesis's stationary 5 h, 20 Hz Simulink run of the Epson and test its −0.045 deg/s mean.

    Parameters
    ----------
    seed : int
        Seed of the record shown.
    n_seeds : int
        Monte Carlo records behind the check of the mean's standard error.
    """
    sim = thesis_simulink_epson(seed=seed)
    adev = _adev(sim.rate_deg_s, sim.fs_hz)
    terms = tuple(slope_method(adev, channel=i, units="gyro_deg_s") for i in range(3))
    return ThesisReplication(sim, adev, terms, explain_thesis_mean(n_seeds=n_seeds))


def thesis_mean_table(explanation: ThesisMeanExplanation) -> pd.DataFrame:
    """The mechanisms tested for the thesis's mean, without the long descriptions (see :func:`thesis_mean_list`)."""
    table = explanation.table()
    table["level tested"] = [
        "none published" if pd.isna(v) else f"{v:.4g} {u}" for v, u in zip(table["assumed_level"], table["level_unit"])
    ]
    table["level needed"] = [f"{v:.4g} {u}" for v, u in zip(table["level_for_observed"], table["level_unit"])]
    table = table.rename(columns={"name": "mechanism", "in_thesis_model": "in the thesis's model", "basis": "basis",
                                  "mean_scale_deg_s": "std error or offset (deg/s)", "z_score": "|mean| / std error"})
    return table[["mechanism", "in the thesis's model", "kind", "basis", "level tested", "std error or offset (deg/s)",
                  "|mean| / std error", "level needed", "verdict"]].set_index("mechanism")


def thesis_mean_list(explanation: ThesisMeanExplanation) -> str:
    """The mechanisms' descriptions as a Markdown list."""
    return "\n".join(f"- **{h.name}** ({h.basis}): {h.description}." for h in explanation.hypotheses)


def thesis_replication_sentence(rep: ThesisReplication) -> str:
    """What the redone Simulink run shows, from its numbers."""
    mean = np.mean(rep.sim.rate_deg_s, axis=0)
    std = np.std(rep.sim.rate_deg_s, axis=0, ddof=1)
    arw = [t.arw_deg_rt_hr for t in rep.terms]
    arw_text = ", ".join(
        f"{axis} {t.value:.4g} [{t.lower:.4g}, {t.upper:.4g}]" if t.value is not None else f"{axis} not resolved"
        for axis, t in zip(AXES, arw)
    )
    put_in = rep.sim.params.arw_deg_rt_hr[0]
    return (
        f"The redone record ({rep.sim.duration_s / 3600:.3g} h at {rep.sim.fs_hz:g} Hz, seed {rep.sim.seed}) has means "
        f"{', '.join(f'{m:+.2e}' for m in mean)} deg/s and standard deviations {', '.join(f'{s:.4g}' for s in std)} deg/s "
        f"(x, y, z); white noise of ARW {put_in:g} deg/√h at {rep.sim.fs_hz:g} Hz should have a std of "
        f"{put_in / ARW_PER_N * math.sqrt(rep.sim.fs_hz):.4g} deg/s. The slope method reads back ARW {arw_text} deg/√h "
        f"({100 * CONFIDENCE:.0f} % bounds). Its Allan curve is a single −½ line: the model as described holds no term "
        f"that could flatten it or turn it up."
    )


def thesis_comparison_table(models: Sequence[DeviceModel]) -> pd.DataFrame | None:
    """The thesis's Table 2 (published Allan values and datasheet) beside the measured set used here; None if no device is in it."""
    from imuchar_helpers.io.published import published

    table2 = published()["table2"]
    rows = []
    for model in models:
        if model.device not in table2:
            continue
        pub = table2[model.device]
        for key, pub_key, sheet_key in (("arw_deg_rt_hr", "arw_deg_rt_hr", "datasheet_arw_deg_rt_hr"),
                                        ("bias_instability_deg_hr", "bias_instability_deg_hr", "datasheet_bias_instability_deg_hr")):
            for i, axis in enumerate(AXES):
                entry = model.measured_terms[axis][key]
                rows.append({"device": model.device, "term": f"{TERMS[key][1]} ({TERMS[key][2]})", "axis": axis,
                             "thesis Table 2": pub[pub_key][i], "datasheet (thesis)": pub[sheet_key] if i == 0 else np.nan,
                             "this run, in the measured model": entry.get("value")})
    if not rows:
        return None
    return pd.DataFrame(rows).set_index(["device", "term", "axis"])



def thesis_summary_line(rep: ThesisReplication) -> str:
    """The summary's line on the thesis's reported mean, from the explanation's numbers."""
    white = next(h for h in rep.explanation.hypotheses if h.name == "white_noise")
    consistent = [h.name for h in rep.explanation.hypotheses if h.verdict == "consistent"]
    return (
        f"- The thesis's model as described gives a record mean with a standard error of {white.mean_scale_deg_s:.2g} deg/s "
        f"over {rep.sim.duration_s / 3600:.3g} h; its reported {THESIS_SIMULINK_MEAN_DEG_S:+.3g} deg/s is {white.z_score:.0f} "
        "standard errors away, so it did not come from that model. "
        + (f"Of the mechanisms tested, only {', '.join(consistent)} gives that number at the stated levels (an inference about "
           f"a diagram the thesis does not publish)." if consistent else "None of the mechanisms tested gives that number.")
    )
