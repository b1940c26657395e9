"""The thesis's Simulink gyro (Young 2015, sec. 4.4): what the thesis states, what is assumed to redo its run.

The simulator itself is device-neutral and lives in :mod:`imuchar_helpers.analysis.gyro_model`.
"""

from __future__ import annotations

from imuchar_helpers.analysis.gyro_model import (
    SIMULINK_DAMPING,
    SIMULINK_NATURAL_FREQUENCY_HZ,
    GyroModel,
    GyroParams,
    SimulatedGyro,
)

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
        and what is assumed, and :func:`imuchar_helpers.thesis.mean.explain_thesis_mean` for why this model
        cannot give the thesis's −0.045 deg/s mean.
    """
    return GyroModel(thesis_simulink_params()).simulate_static(duration_s, fs, seed=seed)
