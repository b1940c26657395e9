"""The Allan chapter's names: the rate units, report terms and words each sensor uses, shared by its modules."""

from __future__ import annotations

#: Each sensor's rate unit as the noise-term estimators name it, in words and in figures.
UNITS = {"gyro": "deg/s", "accel": "m/s²"}
RATE_UNIT = {"gyro": "deg/s", "accel": "m/s^2"}
PLOT_UNIT = {"gyro": "deg/s", "accel": "m/s²"}
#: The report terms of each sensor, in table order: (metrics key, IEEE symbol, label).
TERMS = {
    "gyro": (("quantization_deg", "Q", "quantization [deg]"), ("arw_deg_rt_hr", "N", "ARW [deg/√h]"),
             ("bias_instability_deg_hr", "B", "bias instability [deg/h]"), ("rrw_deg_hr_rt_hr", "K", "RRW [deg/h/√h]"),
             ("rate_ramp_deg_hr2", "R", "rate ramp [deg/h²]")),
    "accel": (("quantization_m_s", "Q", "quantization [m/s]"), ("vrw_m_s_rt_hr", "N", "VRW [m/s/√h]"),
              ("bias_instability_m_s2", "B", "bias instability [m/s²]"), ("bias_instability_mg", "B",
                                                                          "bias instability [mg]"),
              ("accel_random_walk_m_s2_rt_hr", "K", "acceleration RW [m/s²/√h]"), ("accel_ramp_m_s3", "R",
                                                                                   "ramp [m/s³]")),
}
#: Sensor words for prose.
SENSOR_WORD = {"gyro": "gyro", "accel": "accelerometer"}
#: Each IEEE 952 symbol's words for prose.
TERM_WORD = {"Q": "quantization Q", "N": "white noise N", "B": "bias instability B", "K": "random walk K",
             "R": "ramp R"}
