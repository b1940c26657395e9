"""Noise-free responses of the gyro model for the report: :func:`response_demo`.

Part of the simulator in :mod:`imuchar_helpers.analysis.gyro_model`, which
re-exports every public name here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from imuchar_helpers.analysis.gyro_effects import dynamics_transfer_function
from imuchar_helpers.analysis.gyro_params import GyroParams
from imuchar_helpers.analysis.gyro_simulation import GyroModel
from imuchar_helpers.errors import ImucharError, positive_number

__all__ = ["ResponseDemo", "response_demo"]


# --------------------------------------------------------------------------- responses for the report


@dataclass(frozen=True, eq=False)
class ResponseDemo:
    """Noise-free responses of the x axis that show the dynamics, the LSB and the range.

    All rates in deg/s, times in s. ``*_continuous_*`` are the continuous-time
    responses ``scale_x · H(s)`` on a fine grid; ``sine_gain`` and
    ``sine_phase_deg`` are |H(jω)| and arg H(jω) at ``sine_hz`` (without the
    scale factor). ``scale_x`` is the x-to-x entry of the scale/cross-coupling matrix.
    """

    fs_hz: float
    scale_x: float
    discretization: str
    natural_frequency_hz: float | None
    damping: float
    resolution_deg_s: float
    range_deg_s: float | None
    step_time_s: np.ndarray
    step_input_deg_s: np.ndarray
    step_output_deg_s: np.ndarray
    step_continuous_time_s: np.ndarray
    step_continuous_deg_s: np.ndarray
    ramp_time_s: np.ndarray
    ramp_input_deg_s: np.ndarray
    ramp_output_deg_s: np.ndarray
    sine_hz: float
    sine_time_s: np.ndarray
    sine_input_deg_s: np.ndarray
    sine_output_deg_s: np.ndarray
    sine_continuous_time_s: np.ndarray
    sine_continuous_deg_s: np.ndarray
    sine_gain: float
    sine_phase_deg: float
    clip_hz: float
    clip_time_s: np.ndarray
    clip_input_deg_s: np.ndarray
    clip_output_deg_s: np.ndarray


def response_demo(
    params: GyroParams, fs: float, *, step_deg_s: float = 1.0, sine_hz: float | None = None, discretization: str = "zoh"
) -> ResponseDemo:
    """Compute the step, ramp and sine responses used by :func:`plotting.model.plot_step_and_sine`.

    The noise and bias terms are switched off so only the deterministic chain
    shows: a step of ``step_deg_s`` (dynamics), a slow ramp over eight output
    LSBs (quantization staircase), a sine at ``sine_hz`` of half the range
    (gain and phase of H), and a slow sine of 1.5× the range (saturation). The
    last three inputs are divided by the x scale factor, so they reach the LSB
    and the range whatever the scale factor is.

    Parameters
    ----------
    params : GyroParams
        Sensor parameters (noise terms are ignored).
    fs : float
        Sampling rate, Hz. Pick it well above the natural frequency to see the
        dynamics; at 20 Hz a 30 Hz resonance is not resolved.
    step_deg_s : float
        Step height, deg/s.
    sine_hz : float, optional
        Sine frequency, Hz; default the natural frequency (where |H| = 1/(2ζ)
        and the phase is −90°), or fs/20 without dynamics.
    discretization : str
        Passed to :class:`GyroModel`.
    """
    fs = positive_number(fs, "fs")
    quiet = params.switched_off("white", "flicker", "rrw", "bias")
    model = GyroModel(quiet, discretization=discretization, initial_state="rest")
    fn = quiet.natural_frequency_hz
    lsb = quiet.resolution_deg_s
    scale_x = quiet.scale_cross[0][0]
    # inputs are sized by the output they produce, so a scale factor (0.125, say) still reaches the range
    drive = 1.0 / scale_x if scale_x != 0 else 1.0
    full_range = quiet.range_deg_s if quiet.range_deg_s is not None else 10.0 * abs(step_deg_s)
    sine_hz = positive_number(sine_hz if sine_hz is not None else (fn if fn is not None else fs / 20.0), "sine_hz")
    if sine_hz >= fs / 2:
        raise ImucharError(
            f"sine_hz={sine_hz} is not below Nyquist ({fs / 2} Hz); pick a lower frequency or sample faster"
        )

    def run(x_rate):
        rate = np.zeros((x_rate.size, 3))
        rate[:, 0] = x_rate
        return model.simulate(rate, fs, seed=0, keep_components=False).rate_deg_s[:, 0]

    # step: settle time ~ 8/(ζωn), at least 20 samples before and after
    settle_s = 8.0 / (quiet.damping * 2 * math.pi * fn) if fn is not None else 20.0 / fs
    step_in, step_t, t_fine, cont = _step_inputs(quiet, fs, step_deg_s, settle_s, scale_x)

    # ramp across eight LSBs, slow enough that the dynamics add no visible lag
    ramp_lsb = lsb if lsb > 0 else abs(step_deg_s) / 100.0
    n_ramp = max(200, int(round(20 * settle_s * fs)))
    ramp_in = np.linspace(0.0, 8.0 * ramp_lsb * drive, n_ramp)

    sine_t, sine_in, sine_tc, sine_cont, response = _sine_inputs(quiet, fs, sine_hz, 0.5 * full_range * drive, scale_x)

    clip_hz = sine_hz / 10.0
    n_clip = int(round(2 * fs / clip_hz))
    clip_t = np.arange(n_clip) / fs
    clip_in = 1.5 * full_range * drive * np.sin(2 * math.pi * clip_hz * clip_t)

    return ResponseDemo(
        fs_hz=fs,
        scale_x=scale_x,
        discretization=discretization if fn is not None else "none",
        natural_frequency_hz=fn,
        damping=quiet.damping,
        resolution_deg_s=lsb,
        range_deg_s=quiet.range_deg_s,
        step_time_s=step_t,
        step_input_deg_s=step_in,
        step_output_deg_s=run(step_in),
        step_continuous_time_s=t_fine,
        step_continuous_deg_s=cont,
        ramp_time_s=np.arange(n_ramp) / fs,
        ramp_input_deg_s=ramp_in,
        ramp_output_deg_s=run(ramp_in),
        sine_hz=sine_hz,
        sine_time_s=sine_t,
        sine_input_deg_s=sine_in,
        sine_output_deg_s=run(sine_in),
        sine_continuous_time_s=sine_tc,
        sine_continuous_deg_s=np.asarray(sine_cont, dtype=float),
        sine_gain=float(abs(response)),
        sine_phase_deg=float(np.degrees(np.angle(response))),
        clip_hz=clip_hz,
        clip_time_s=clip_t,
        clip_input_deg_s=clip_in,
        clip_output_deg_s=run(clip_in),
    )


def _step_inputs(quiet: GyroParams, fs: float, step_deg_s: float, settle_s: float, scale_x: float):
    """The held step of ``step_deg_s`` and its continuous response ``scale_x · H(s)`` on a 20× finer grid.

    Returns the input and its times, and the fine times with the continuous response, deg/s and s.
    """
    fn = quiet.natural_frequency_hz
    n_pre = max(5, int(round(0.1 * settle_s * fs)))
    n_step = max(40, int(round(settle_s * fs)))
    step_in = np.r_[np.zeros(n_pre), np.full(n_step, float(step_deg_s))]
    step_t = np.arange(step_in.size) / fs
    t_fine = np.linspace(0.0, step_t[-1], 20 * step_in.size)
    if fn is not None:
        _, y_fine = signal.step(dynamics_transfer_function(fn, quiet.damping), T=t_fine)
    else:
        y_fine = np.ones_like(t_fine)
    t0 = n_pre / fs  # the held step starts at this sample
    cont = np.where(t_fine >= t0, scale_x * step_deg_s * np.interp(t_fine - t0, t_fine, y_fine), 0.0)
    return step_in, step_t, t_fine, cont


def _sine_inputs(quiet: GyroParams, fs: float, sine_hz: float, amplitude: float, scale_x: float):
    """Five periods of a sine at ``sine_hz``, its continuous response and H(jω).

    The continuous reference is lsim of the unheld sine on a 20× finer grid.

    Returns the sample times, the input, the fine times, the continuous response (deg/s, s) and the complex
    response of H at ``sine_hz``.
    """
    fn = quiet.natural_frequency_hz
    n_sine = int(round(5 * fs / sine_hz))
    sine_t = np.arange(n_sine) / fs
    sine_in = amplitude * np.sin(2 * math.pi * sine_hz * sine_t)
    sine_tc = np.linspace(0.0, sine_t[-1], 20 * n_sine)
    if fn is not None:
        tf = dynamics_transfer_function(fn, quiet.damping)
        _, sine_cont, _ = signal.lsim(tf, scale_x * amplitude * np.sin(2 * math.pi * sine_hz * sine_tc), sine_tc)
        response = signal.freqs(tf.num, tf.den, worN=[2 * math.pi * sine_hz])[1][0]
    else:
        sine_cont = scale_x * amplitude * np.sin(2 * math.pi * sine_hz * sine_tc)
        response = 1.0 + 0.0j
    return sine_t, sine_in, sine_tc, sine_cont, response
