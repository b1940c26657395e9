"""Chapter 5's demonstrations: the Allan curve of each model term alone, and the model's step and sine response.

Computation for the sections "one term at a time" and "rate step and sine" of
``05_gyro_model``, on a device's model from :mod:`imuchar_helpers.chapters.model`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.gyro_model import (
    ARW_PER_N,
    RRW_PER_K,
    SIMULINK_DAMPING,
    SIMULINK_NATURAL_FREQUENCY_HZ,
    GyroModel,
    GyroParams,
)
from imuchar_helpers.analysis.noise_terms import BIAS_INSTABILITY_FACTOR
from imuchar_helpers.chapters.model import (
    CONFIDENCE,
    ChapterSettings,
    DeviceModel,
    adev_of,
    derived_seed,
    quantizer_arw_deg_rt_hr,
)


@dataclass(frozen=True, eq=False)
class TermDemo:
    """Allan deviation of the x axis with one model term on at a time.

    Attributes
    ----------
    device : str
        Whose parameters.
    curves : mapping of str to AllanResult
        Label -> 1-D result (deg/s): each term alone, and the full model.
    theory : mapping of str to numpy.ndarray
        Label -> IEEE 952 σ(τ) of that term on ``tau_s`` (deg/s).
    tau_s : numpy.ndarray
        Fine τ grid for the theory lines, s.
    table : pandas.DataFrame
        Per term: setting, read-off τ, theory and simulated σ, their ratio.
    notes : tuple of str
        Where a value shown is not the device's own (e.g. an RRW at its upper bound).
    """

    device: str
    curves: Mapping
    theory: Mapping
    tau_s: np.ndarray
    table: pd.DataFrame
    notes: tuple = field(default=())


def _read(result: AllanResult, tau: float, which: str = "adev") -> float:
    """σ (or its ``"lower"``/``"upper"`` bound) at ``tau`` by log-log interpolation of a 1-D result."""
    values = getattr(result, which)
    return float(np.exp(np.interp(math.log(tau), np.log(result.tau_s), np.log(values))))


def _term_cases(p: GyroParams) -> dict:
    """The parameter sets :func:`term_by_term` simulates: each term of ``p`` alone, the quantizer, the full model."""
    n_density, lsb = float(p.noise_density_deg_rt_s[0]), p.resolution_deg_s
    pure = p.switched_off("white", "flicker", "rrw", "bias", "dynamics", "quantization", "saturation")
    cases = {}
    if n_density > 0:
        cases["white noise (ARW)"] = replace(pure, arw_deg_rt_hr=p.arw_deg_rt_hr)
    if float(p.bias_instability_deg_s[0]) > 0:
        cases["flicker (bias instability)"] = replace(pure, bias_instability_deg_hr=p.bias_instability_deg_hr)
    if float(p.rrw_deg_s_rt_s[0]) > 0:
        cases["rate random walk"] = replace(pure, rrw_deg_hr_rt_hr=p.rrw_deg_hr_rt_hr)
    if lsb > 0 and n_density > 0:
        cases["white noise + quantizer"] = replace(pure, arw_deg_rt_hr=p.arw_deg_rt_hr, resolution_deg_s=lsb)
    cases["full model"] = p
    return cases


def term_by_term(params: GyroParams, duration_s: float, fs: float, *, seed: int, device: str = "sim",
                 rrw_deg_hr_rt_hr: float | None = None, rrw_note: str = "") -> TermDemo:
    """Simulate each noise term alone, the quantizer's share, and the full model; x axis.

    Parameters
    ----------
    params : GyroParams
        The device model (x-axis values used).
    duration_s, fs : float
        Record length (s) and rate (Hz).
    seed : int
        Seed (the same for every case, so each curve's noise is the same draw).
    device : str
        Label.
    rrw_deg_hr_rt_hr : float, optional
        RRW to show when the model has none, deg/h/√h (e.g. the largest the
        data allow); None to leave it out.
    rrw_note : str
        Why that RRW value was chosen (kept in ``notes``).
    """
    notes = []
    p = params
    if p.rrw_deg_hr_rt_hr[0] == 0 and rrw_deg_hr_rt_hr:
        p = replace(p, rrw_deg_hr_rt_hr=(rrw_deg_hr_rt_hr,) * 3)
        notes.append(f"the RRW drawn, {rrw_deg_hr_rt_hr:.3g} deg/h/√h, is not in this parameter set: it is {rrw_note}")
    n_density = float(p.noise_density_deg_rt_s[0])
    b = float(p.bias_instability_deg_s[0])
    k = float(p.rrw_deg_s_rt_s[0])
    lsb = p.resolution_deg_s
    n_quant = quantizer_arw_deg_rt_hr(lsb, fs) / ARW_PER_N
    curves = {}
    for label, case in _term_cases(p).items():
        # the x axis alone (its own stream: the same samples as x of a three-axis run); a long record is streamed
        sim = GyroModel(case).simulate_static(duration_s, fs, seed=seed, keep_components=False, axes=("x",))
        curves[label] = adev_of(np.asarray(sim.rate_deg_s[:, 0]), fs)
        del sim
    tau_first = 1.0 / fs
    tau_last = float(next(iter(curves.values())).tau_s[-1])
    tau = np.geomspace(tau_first, tau_last, 200)
    white_line = n_density / np.sqrt(tau)
    flicker_line = np.full_like(tau, BIAS_INSTABILITY_FACTOR * b)
    rrw_line = k * np.sqrt(tau / 3.0)
    theory = {}
    rows = []
    mid = math.sqrt(tau_last)  # the geometric middle of 1 s … τ_max: inside the flicker floor of a long record
    if "white noise (ARW)" in curves:
        theory["white noise (ARW)"] = white_line
        rows.append(("white noise (ARW)", f"ARW {60 * n_density:.4g} deg/√h", "N/√τ, slope −½", 1.0, n_density,
                     curves["white noise (ARW)"]))
    if "flicker (bias instability)" in curves:
        theory["flicker (bias instability)"] = flicker_line
        rows.append(("flicker (bias instability)", f"BI {3600 * b:.4g} deg/h", "0.6643·B, flat", mid,
                     BIAS_INSTABILITY_FACTOR * b, curves["flicker (bias instability)"]))
    if "rate random walk" in curves:
        theory["rate random walk"] = rrw_line
        rows.append(("rate random walk", f"RRW {RRW_PER_K * k:.4g} deg/h/√h", "K·√(τ/3), slope +½", 3.0, k,
                     curves["rate random walk"]))
    if "white noise + quantizer" in curves:
        theory["white noise + quantizer"] = np.hypot(n_density, n_quant) / np.sqrt(tau)
        rows.append(("white noise + quantizer", f"LSB {lsb:.4g} deg/s (ARW_q {60 * n_quant:.3g} deg/√h)",
                     "√(N² + q²/(12·fs))/√τ", 1.0, math.hypot(n_density, n_quant), curves["white noise + quantizer"]))
    full_theory = np.sqrt((n_density**2 + n_quant**2) / tau + flicker_line**2 + rrw_line**2)
    theory["full model"] = full_theory
    rows.append(("full model", "all of the above", "√(sum of the squares)", mid,
                 float(np.interp(mid, tau, full_theory)), curves["full model"]))
    records = []
    for label, setting, line, tau_read, sigma, result in rows:
        value, lower, upper = (_read(result, tau_read, which) for which in ("adev", "lower", "upper"))
        records.append({"term": label, "setting": setting, "IEEE 952 line": line, "read at τ (s)": tau_read,
                        "theory σ (deg/s)": sigma, "simulated σ (deg/s)": value, "simulated / theory": value / sigma,
                        f"{100 * CONFIDENCE:.0f} % bounds / theory": f"{lower / sigma:.3f}–{upper / sigma:.3f}",
                        "theory inside the bounds": bool(lower <= sigma <= upper)})
    table = pd.DataFrame(records).set_index("term")
    if np.any(np.asarray(p.constant_bias_deg_s) != 0):
        notes.append("the constant bias is on in the full model; it shifts the mean and leaves σ(τ) unchanged (the "
                     "Allan variance differences it out)")
    return TermDemo(device, curves, theory, tau, table, tuple(notes))


def with_simulink_dynamics(params: GyroParams) -> GyroParams:
    """``params`` with the Simulink block's default dynamics (ωn = 190 rad/s, ζ = 0.707) when it has none."""
    if params.natural_frequency_hz is not None:
        return params
    return replace(params, natural_frequency_hz=SIMULINK_NATURAL_FREQUENCY_HZ, damping=SIMULINK_DAMPING,
                   notes=params.notes + ("dynamics: the Simulink block's default ωn = 190 rad/s, ζ = 0.707 (no "
                                         "datasheet value)",))


def rrw_for_demo(model: DeviceModel) -> tuple[float | None, str]:
    """The RRW to show in the term demo (the model's first axis): the measured value of the device's first gyro axis,
    else the largest the data allow.
    """
    axis = model.axes[0]
    entry = model.measured_terms[axis]["rrw_deg_hr_rt_hr"]
    if entry.get("value") is not None:
        return float(entry["value"]), "the measured value"
    if entry.get("upper") is not None:
        return float(entry["upper"]), (f"the upper bound the measured {axis}-axis curve gives (RRW is not resolved "
                                       "there): the largest RRW the data allow")
    return None, ""


def term_demo(model: DeviceModel, settings: ChapterSettings) -> TermDemo:
    """:func:`term_by_term` for a device: its datasheet set (else the measured one), RRW from :func:`rrw_for_demo`."""
    source = "datasheet" if "datasheet" in model.params else "measured"
    rrw, why = rrw_for_demo(model)
    demo = term_by_term(model.params[source], *settings.for_device(model.device),
                        seed=derived_seed(settings.seed, model.device,
                                          "terms"), device=f"{model.device} ({source} set)",
                        rrw_deg_hr_rt_hr=rrw, rrw_note=why)
    return demo


def dynamics_rates(params: GyroParams, fs: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((rate, sine Hz), ...)`` for the response demo: the run's rate, and 20× the natural frequency.

    The sine is at the natural frequency where the rate resolves it (below a
    quarter of the rate), else at an eighth of the rate (eight samples a period).
    """
    fn = params.natural_frequency_hz if params.natural_frequency_hz is not None else SIMULINK_NATURAL_FREQUENCY_HZ
    rates = (float(fs), float(20.0 * round(fn)))
    return tuple((rate, fn if fn < rate / 4 else rate / 8) for rate in rates)

