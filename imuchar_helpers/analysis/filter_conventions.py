"""From the published IEEE 952 terms to the noise fields of the estimators people run, each in its own convention.

Pure functions: SI terms of one sensor (:class:`SensorNoise`) and a filter rate in,
the program's fields out (:class:`Field`, each with its unit, its convention, the
formula from the IEEE 952 terms, the rate it assumes and where the convention was
read). The writers are in :mod:`imuchar_helpers.chapters.filter_exports`; the
round trip that proves each convention is in :mod:`imuchar_helpers.analysis.filter_simulation`.

Notation (SI, rate unit U = rad/s for a gyro, m/s² for an accelerometer):

* N, white-noise density (IEEE 952's angle/velocity random walk), U/√Hz = U·√s;
* K, bias random-walk density (rate random walk), U/s/√Hz = U/√s;
* B, bias instability (flicker floor 0.6643·B of the Allan deviation), U;
* a first-order Gauss-Markov bias (σ in U, τc in s): ḃ = −b/τc + w, E[w²] = 2σ²/τc;
* f, the rate at which the program discretises (its IMU rate or its filter rate), Hz.

The conventions, as the programs' own code reads them (citations in :data:`SOURCES`):

====================  ==========================================================  ===================
program               fields                                                      from N, K
====================  ==========================================================  ===================
Kalibr / OpenVINS     ``*_noise_density``, ``*_random_walk``: continuous           N, K
ORB-SLAM3             ``IMU.Noise*``, ``IMU.*Walk``: continuous, code ×√f, ÷√f     N, K
OKVIS                 ``sigma_*_c``, ``sigma_*w_c``: continuous                    N, K
GTSAM                 ``*Covariance``: continuous covariance, code ÷dt, ×dt        N², K²
VINS-Mono/Fusion      ``*_n``: std of each end sample of a midpoint step           N·√(2f), K·√f
PX4 EKF2, ArduPilot   ``*_NOISE``/``*_P_NSE``: per-step std at the filter rate      N·√f, K·√f
sensor_msgs/Imu       ``*_covariance``: per-message variance at the topic rate      N²·f
MATLAB factorIMU,     ``*Noise``: per-sample variance at SampleRate                 N²·f, K²/f
insfilter
KF-GINS               ``arw``/``vrw`` continuous; ``gbstd``/``abstd``/``corrtime``  N; GM (σ, τc)
====================  ==========================================================  ===================

A flicker floor B has no field in any of them but KF-GINS's Gauss-Markov form, which
holds it only approximately (:func:`gauss_markov_form` states the rule). Every field
takes one value per sensor here: the worst (largest) axis, so no axis is trusted more
than it deserves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import scipy.optimize

from imuchar_helpers.analysis.noise_model import gauss_markov_avar
from imuchar_helpers.errors import ImucharError

__all__ = ["SensorNoise", "Field", "GaussMarkovForm", "FLOOR_FACTOR", "GM_PEAK_X", "GM_PEAK_ADEV", "PROGRAMS",
           "SOURCES", "floor_tau", "gauss_markov_form", "program_fields", "px4_rate", "ardupilot_rate"]

#: The Allan floor of bias instability B is FLOOR_FACTOR·B (IEEE 952 Annex C: √(2 ln 2/π)).
FLOOR_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)

RAD_TO_DEG = 180.0 / math.pi
MGAL = 1e-5  # m/s² per mGal (KF-GINS's accelerometer-bias unit)
PX4_PREDICT_S = 0.010  # EKF2_PREDICT_US default 10000 µs
ARDUPILOT_TARGET_DT_S = 0.012  # AP_NavEKF3_core.h EKF_TARGET_DT


def _gm_peak() -> tuple[float, float]:
    """(x, a) of a first-order Gauss-Markov process's Allan peak: τ = x·τc, ADEV = a·σ."""
    res = scipy.optimize.minimize_scalar(lambda lx: -float(gauss_markov_avar(math.exp(lx), 1.0, 1.0)),
                                         bounds=(-2.0, 3.0), method="bounded", options={"xatol": 1e-10})
    return math.exp(res.x), math.sqrt(-res.fun)


GM_PEAK_X, GM_PEAK_ADEV = _gm_peak()  # ≈ 1.89 and ≈ 0.618

#: Where each program's convention was read (its own documentation and source).
SOURCES = {
    "kalibr": "Kalibr wiki 'IMU Noise Model' (ethz-asl/kalibr): continuous-time densities; discrete sigma_gd = "
              "sigma_g/sqrt(dt), sigma_bgd = sigma_bg*sqrt(dt)",
    "openvins": "OpenVINS (rpng/open_vins) reads kalibr_imu_chain.yaml; ov_msckf Propagator: Qc = sigma_w^2/dt "
                "(white), sigma_wb^2*dt (bias walk): continuous densities",
    "vins": "VINS-Mono/VINS-Fusion config/*.yaml: 'measurement noise standard deviation', 'bias random work noise "
            "standard deviation'; vins_estimator/src/factor/integration_base.h: noise = GYR_N^2 per end sample, V = "
            "0.5*dt on each of the two samples of a midpoint step, V = dt on the bias noise",
    "orbslam3": "ORB-SLAM3 (UZ-SLAMLab) src/Tracking.cc: sf = sqrt(IMU.Frequency); IMU::Calib(Tbc, Ng*sf, Na*sf, "
                "Ngw/sf, Naw/sf); Examples/*.yaml give Kalibr's densities",
    "okvis": "OKVIS (ethz-asl/okvis) config yaml: sigma_g_c 'gyro noise density [rad/s/sqrt(Hz)]', sigma_gw_c 'gyro "
             "drift noise density', a_max/g_max saturation; okvis_ceres ImuError.cpp: sigma2_dalpha = dt*sigma_g_c^2",
    "gtsam": "GTSAM (borglab/gtsam) PreintegrationParams.h: continuous-time 'Covariance' of the measurements; "
             "PreintegrationCombinedParams.h: continuous-time bias random-walk covariances; preintegration uses "
             "gyroscopeCovariance/dt, CombinedImuFactor.cpp dt*biasOmegaCovariance",
    "px4": "PX4 EKF2 parameter reference: EKF2_GYR_NOISE [rad/s], EKF2_ACC_NOISE [m/s^2], EKF2_GYR_B_NOISE [rad/s^2], "
           "EKF2_ACC_B_NOISE [m/s^3]; src/modules/ekf2/EKF/covariance.cpp: angle variance gyro_var*dt^2 per step, "
           "gyro_bias_sig = dt*gyro_bias_p_noise; steps of EKF2_PREDICT_US (default 10 ms)",
    "ardupilot": "ArduPilot AP_NavEKF3 parameters: EK3_GYRO_P_NSE [rad/s], EK3_ACC_P_NSE [m/s^2], EK3_GBIAS_P_NSE "
                 "[rad/s/s], EK3_ABIAS_P_NSE [m/s^3]; AP_NavEKF3_core.cpp CovariancePrediction: daxVar = "
                 "sq(dt*_gyrNoise), dAngBiasSigma = sq(dt)*_gyroBiasProcessNoise on the delta-angle bias; "
                 "EKF_TARGET_DT 12 ms",
    "ros": "sensor_msgs/Imu.msg: angular_velocity_covariance, linear_acceleration_covariance row-major about x, y, z, "
           "the variance of each measurement; robot_localization fuses each message with its covariance and has no IMU "
           "bias state",
    "matlab_factor": "MathWorks factorIMUParameters (Navigation Toolbox, R2023a): GyroscopeNoise 'measurement noise "
                     "covariance (rad/s)^2', GyroscopeBiasNoise 'bias process noise covariance (rad/s)^2', SampleRate "
                     ">= 100 Hz",
    "matlab_ins": "MathWorks insfilterErrorState / insfilterMARG: GyroscopeNoise, GyroscopeBiasNoise, "
                  "AccelerometerNoise, AccelerometerBiasNoise 'process noise variance' in (rad/s)^2 and (m/s^2)^2 with "
                  "IMUSampleRate",
    "kfgins": "KF-GINS (i2Nav-WHU) config/kf-gins.yaml imunoise: arw [deg/sqrt(hr)], vrw [m/s/sqrt(hr)], gbstd "
              "[deg/hr], abstd [mGal], corrtime [hr]; src/kf-gins/gi_engine.cpp: Qc = arw^2 and 2/corrtime*gbstd^2, F "
              "= -1/corrtime, Qd = G*Qc*G'*dt",
}

#: Program key -> display name.
PROGRAMS = {
    "kalibr": "Kalibr / OpenVINS", "vins": "VINS-Mono / VINS-Fusion", "orbslam3": "ORB-SLAM3", "okvis": "OKVIS",
    "gtsam": "GTSAM", "px4": "PX4 EKF2", "ardupilot": "ArduPilot EKF3", "ros": "sensor_msgs/Imu (robot_localization)",
    "matlab_factor": "MATLAB factorIMUParameters", "matlab_ins": "MATLAB insfilterErrorState / insfilterMARG",
    "kfgins": "KF-GINS (Gauss-Markov bias)",
}


@dataclass(frozen=True)
class SensorNoise:
    """One sensor's published terms in SI (one value per sensor: its worst axis).

    Attributes
    ----------
    sensor : {"gyro", "accel"}
    white : float
        N, U/√Hz (U = rad/s or m/s²).
    walk : float or None
        K, U/s/√Hz; None where neither a value nor a bound exists.
    walk_is_bound : bool
        True where ``walk`` is the model-free upper bound, not a measurement.
    flicker : float or None
        B, U (the Allan floor is ``FLOOR_FACTOR·B``); None where not resolved.
    gauss_markov : tuple of (σ [U], τc [s])
        The model's Gauss-Markov processes.
    floor_tau_s : float or None
        τ at the centre of the flat floor (:func:`floor_tau`), s.
    horizon_s : float or None
        The longest τ the model was fitted to, s.
    axis : str
        The axis each value came from.
    """

    sensor: str
    white: float
    walk: float | None = None
    walk_is_bound: bool = False
    flicker: float | None = None
    gauss_markov: tuple = ()
    floor_tau_s: float | None = None
    horizon_s: float | None = None
    axis: str = ""

    def __post_init__(self):
        if self.sensor not in ("gyro", "accel"):
            raise ImucharError(f"SensorNoise.sensor = {self.sensor!r}; use 'gyro' or 'accel'")
        if not (isinstance(self.white, (int, float)) and math.isfinite(self.white) and self.white > 0):
            raise ImucharError(f"SensorNoise.white (N) must be a positive density, got {self.white!r}")
        for name in ("walk", "flicker"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ImucharError(f"SensorNoise.{name} must be None or a number >= 0, got {value!r}")

    @property
    def unit(self) -> str:
        """The unit of the rates: rad/s for a gyro, m/s^2 for an accelerometer."""
        return "rad/s" if self.sensor == "gyro" else "m/s^2"


@dataclass(frozen=True)
class Field:
    """One field of a program's configuration.

    ``value`` is None where the model has nothing for it (then ``note`` says why).
    ``role`` says what the round-trip simulation reads it as: "white", "walk",
    "gm_sigma", "gm_tau", or "" (not noise: a rate, a limit).
    """

    program: str
    name: str
    sensor: str
    value: float | None
    unit: str
    convention: str
    formula: str
    rate_hz: float | None
    role: str = ""
    note: str = ""


@dataclass(frozen=True)
class GaussMarkovForm:
    """A first-order Gauss-Markov bias (σ, τc) for one sensor and the rule that made it."""

    sigma: float
    tau_c_s: float
    rule: str
    from_term: str  # "GM1", "B", "K"


def floor_tau(white: float, flicker: float, walk: float | None, tau_range_s) -> float:
    """τ at the centre of the flicker floor, s: the geometric mean of where the white and the walk lines cross it.

    The white line N/√τ meets the floor 0.6643·B at τ₁ = (N/(0.6643·B))², the walk
    line K·√(τ/3) at τ₂ = 3·(0.6643·B/K)² (the end of the fitted range without K);
    the result is √(τ₁·τ₂), kept inside the fitted range.
    """
    level = FLOOR_FACTOR * flicker
    low, high = float(tau_range_s[0]), float(tau_range_s[1])
    t1 = (white / level) ** 2
    t2 = min(3.0 * (level / walk) ** 2, high) if walk else high
    return min(max(math.sqrt(t1 * t2), low), high)


def gauss_markov_form(noise: SensorNoise, *, tau_c_s: float | None = None) -> GaussMarkovForm | None:
    """The model's bias as one first-order Gauss-Markov process, by the first rule that applies.

    Each rule names a τ and the Allan variance the process must have there:

    1. The model has Gauss-Markov terms: the one with the highest Allan peak, at its
       peak (τ = 1.89·τc): as fitted.
    2. Else a flicker floor B: the process whose Allan peak is the floor 0.6643·B at the
       floor's centre τ_floor (:func:`floor_tau`): τc = τ_floor/1.89, σ = 0.6643·B/0.618
       (a Gauss-Markov Allan deviation peaks at 0.618·σ at τ = 1.89·τc). Below the peak it
       rises like a random walk of K² = 2σ²/τc, above it falls like white noise: the floor
       is held at one τ only.
    3. Else a random walk K (or its bound): τc = 10× the longest fitted τ, σ such that the
       process's Allan variance equals K²τ/3 at that τ (below it, at or above the walk).

    Parameters
    ----------
    noise : SensorNoise
    tau_c_s : float, optional
        Impose the correlation time (a program with one τc for all its sensors); σ is
        then chosen so that the rule's Allan variance is met at the rule's τ.

    Returns
    -------
    GaussMarkovForm or None
        None where the model has none of the three.
    """
    if noise.gauss_markov:
        k, (sigma_m, tau_m) = max(enumerate(noise.gauss_markov, start=1), key=lambda item: item[1][0])
        tau_ref, target, natural = GM_PEAK_X * tau_m, (sigma_m * GM_PEAK_ADEV) ** 2, tau_m
        rule, term = f"rule 1: the model's Gauss-Markov term GM{k} (sigma and tau_c as fitted)", f"GM{k}"
    elif noise.flicker and noise.floor_tau_s:
        tau_ref, target, natural = noise.floor_tau_s, (FLOOR_FACTOR * noise.flicker) ** 2, noise.floor_tau_s / GM_PEAK_X
        rule, term = (f"rule 2: Allan peak on the flicker floor 0.6643*B at tau = {noise.floor_tau_s:.3g} s "
                      f"(tau_c = tau/{GM_PEAK_X:.3f}, sigma = 0.6643*B/{GM_PEAK_ADEV:.3f})"), "B"
    elif noise.walk and noise.horizon_s:
        tau_ref, target, natural = noise.horizon_s, noise.walk**2 * noise.horizon_s / 3.0, 10.0 * noise.horizon_s
        rule, term = (f"rule 3: random walk K as a Gauss-Markov process with tau_c = 10x the longest fitted tau "
                      f"({noise.horizon_s:.3g} s), equal to K^2*tau/3 there"), "K"
    else:
        return None
    tau_c = natural if tau_c_s is None else float(tau_c_s)
    if tau_c_s is not None and abs(tau_c / natural - 1) > 1e-9:
        rule += (f"; tau_c imposed ({tau_c:.4g} s instead of {natural:.4g} s): sigma matches the rule at "
                 f"tau = {tau_ref:.3g} s only")
    sigma = math.sqrt(target / float(gauss_markov_avar(tau_ref, 1.0, tau_c)))
    return GaussMarkovForm(sigma, tau_c, rule, term)


def px4_rate(sensor_rate_hz: float) -> float:
    """PX4 EKF2's prediction rate: its EKF2_PREDICT_US default (100 Hz), or the sensor's rate if slower."""
    return min(float(sensor_rate_hz), 1.0 / PX4_PREDICT_S)


def ardupilot_rate(sensor_rate_hz: float) -> float:
    """ArduPilot EKF3's prediction rate: EKF_TARGET_DT (12 ms, 83.3 Hz), or the sensor's rate if slower."""
    return min(float(sensor_rate_hz), 1.0 / ARDUPILOT_TARGET_DT_S)


# --------------------------------------------------------------------------- the programs

_WORD = {"gyro": ("gyroscope", "Gyroscope", "gyr", "GYR", "g"), "accel": ("accelerometer", "Accelerometer", "acc",
                                                                          "ACC", "a")}
_CONT = "continuous-time density (the program discretises it at its rate)"


def _walk_note(noise: SensorNoise) -> str:
    parts = []
    if noise.walk is None:
        parts.append("no random walk K: neither resolved nor bounded")
    elif noise.walk_is_bound:
        parts.append("K is not resolved: its conservative UPPER BOUND is used")
    if noise.flicker:
        parts.append(f"the flicker floor B = {noise.flicker:.3e} {noise.unit} is not a random walk and is not in this "
                     f"field (no random walk makes a flat floor; the overbound variant covers it by inflation)")
    return "; ".join(parts)


def _pair(program, name, noise, value_fn, unit, convention, formula, rate, role):
    if noise is None:
        sensor = "gyro" if ("rad" in unit or "deg" in unit) else "accel"
        return Field(program, name, sensor, None, unit, convention, formula, rate, role, f"missing: no {sensor} terms "
                                                                                         "for this device")
    value = value_fn(noise)
    note = _walk_note(noise) if role == "walk" else ""
    if role == "walk" and value is None:
        note = note or "no random walk K"
    return Field(program, name, noise.sensor, value, unit, convention, formula, rate, role, note)


def _k(fn):
    return lambda n: None if n.walk is None else fn(n)


def _kalibr(gyro, accel, f):
    return [
        _pair("kalibr", "accelerometer_noise_density", accel, lambda n: n.white, "m/s^2/sqrt(Hz)", _CONT, "N", None,
              "white"),
        _pair("kalibr", "accelerometer_random_walk", accel, _k(lambda n: n.walk), "m/s^3/sqrt(Hz)", _CONT, "K", None,
              "walk"),
        _pair("kalibr", "gyroscope_noise_density", gyro, lambda n: n.white, "rad/s/sqrt(Hz)", _CONT, "N", None,
              "white"),
        _pair("kalibr", "gyroscope_random_walk", gyro, _k(lambda n: n.walk), "rad/s^2/sqrt(Hz)", _CONT, "K", None,
              "walk"),
        Field("kalibr", "update_rate", "", f, "Hz", "the IMU rate the densities are discretised at", "f", f),
    ]


def _vins(gyro, accel, f):
    white = f"standard deviation of each of the two samples of a midpoint step at {f:.6g} Hz"
    walk = f"standard deviation of the bias rate per step at {f:.6g} Hz (the bias moves dt*value per step)"
    return [
        _pair("vins", "acc_n", accel, lambda n: n.white * math.sqrt(2 * f), "m/s^2", white, "N*sqrt(2 f)", f, "white"),
        _pair("vins", "gyr_n", gyro, lambda n: n.white * math.sqrt(2 * f), "rad/s", white, "N*sqrt(2 f)", f, "white"),
        _pair("vins", "acc_w", accel, _k(lambda n: n.walk * math.sqrt(f)), "m/s^3", walk, "K*sqrt(f)", f, "walk"),
        _pair("vins", "gyr_w", gyro, _k(lambda n: n.walk * math.sqrt(f)), "rad/s^2", walk, "K*sqrt(f)", f, "walk"),
    ]


def _orbslam3(gyro, accel, f):
    return [
        _pair("orbslam3", "IMU.NoiseGyro", gyro, lambda n: n.white, "rad/s/sqrt(Hz)", _CONT + ": Ng*sqrt(f)", "N", None,
              "white"),
        _pair("orbslam3", "IMU.NoiseAcc", accel, lambda n: n.white, "m/s^2/sqrt(Hz)", _CONT + ": Na*sqrt(f)", "N", None,
              "white"),
        _pair("orbslam3", "IMU.GyroWalk", gyro, _k(lambda n: n.walk), "rad/s^2/sqrt(Hz)", _CONT + ": Ngw/sqrt(f)", "K",
              None, "walk"),
        _pair("orbslam3", "IMU.AccWalk", accel, _k(lambda n: n.walk), "m/s^3/sqrt(Hz)", _CONT + ": Naw/sqrt(f)", "K",
              None, "walk"),
        Field("orbslam3", "IMU.Frequency", "", f, "Hz", "the IMU rate f ORB-SLAM3 discretises with", "f", f),
    ]


def _okvis(gyro, accel, f, g_max=None, a_max=None):
    out = [
        _pair("okvis", "sigma_g_c", gyro, lambda n: n.white, "rad/s/sqrt(Hz)", _CONT, "N", None, "white"),
        _pair("okvis", "sigma_a_c", accel, lambda n: n.white, "m/s^2/sqrt(Hz)", _CONT, "N", None, "white"),
        _pair("okvis", "sigma_gw_c", gyro, _k(lambda n: n.walk), "rad/s^2/sqrt(Hz)", _CONT, "K", None, "walk"),
        _pair("okvis", "sigma_aw_c", accel, _k(lambda n: n.walk), "m/s^3/sqrt(Hz)", _CONT, "K", None, "walk"),
        Field("okvis", "imu_rate", "", f, "Hz", "the IMU rate", "f", f),
    ]
    for name, sensor, value, unit in (("g_max", "gyro", g_max, "rad/s"), ("a_max", "accel", a_max, "m/s^2")):
        out.append(Field("okvis", name, sensor, value, unit, "saturation limit (datasheet range)", "datasheet", None,
                         "", "" if value is not None else "not given: no datasheet range for this device"))
    return out


def _gtsam(gyro, accel, f):
    conv = ("continuous-time covariance (diagonal, per axis); GTSAM divides by dt for the measurement, multiplies by "
            "dt for the bias")
    return [
        _pair("gtsam", "gyroscopeCovariance", gyro, lambda n: n.white**2, "(rad/s)^2/Hz", conv, "N^2", None, "white"),
        _pair("gtsam", "accelerometerCovariance", accel, lambda n: n.white**2, "(m/s^2)^2/Hz", conv, "N^2", None,
              "white"),
        _pair("gtsam", "biasOmegaCovariance", gyro, _k(lambda n: n.walk**2), "(rad/s^2)^2/Hz", conv, "K^2", None,
              "walk"),
        _pair("gtsam", "biasAccCovariance", accel, _k(lambda n: n.walk**2), "(m/s^3)^2/Hz", conv, "K^2", None, "walk"),
    ]


def _autopilot(program, names, gyro, accel, f):
    white = (f"standard deviation of the rate over one filter step at {f:.6g} Hz (variance (dt*value)^2 on the "
             "angle/velocity)")
    walk = (f"bias-rate standard deviation per filter step at {f:.6g} Hz (the bias variance grows by (dt*value)^2 "
            "per step)")
    g_n, a_n, g_b, a_b = names
    return [
        _pair(program, g_n, gyro, lambda n: n.white * math.sqrt(f), "rad/s", white, "N*sqrt(f)", f, "white"),
        _pair(program, a_n, accel, lambda n: n.white * math.sqrt(f), "m/s^2", white, "N*sqrt(f)", f, "white"),
        _pair(program, g_b, gyro, _k(lambda n: n.walk * math.sqrt(f)), "rad/s^2", walk, "K*sqrt(f)", f, "walk"),
        _pair(program, a_b, accel, _k(lambda n: n.walk * math.sqrt(f)), "m/s^3", walk, "K*sqrt(f)", f, "walk"),
    ]


def _ros(gyro, accel, f):
    conv = f"per-message variance at the topic rate {f:.6g} Hz (white part only; robot_localization has no bias state)"
    return [
        _pair("ros", "angular_velocity_covariance", gyro, lambda n: n.white**2 * f, "(rad/s)^2", conv, "N^2*f", f,
              "white"),
        _pair("ros", "linear_acceleration_covariance", accel, lambda n: n.white**2 * f, "(m/s^2)^2", conv, "N^2*f", f,
              "white"),
    ]


def _matlab(program, gyro, accel, f):
    white = f"per-sample variance at the sample rate {f:.6g} Hz"
    walk = f"variance of the bias step per sample at {f:.6g} Hz"
    return [
        _pair(program, "GyroscopeNoise", gyro, lambda n: n.white**2 * f, "(rad/s)^2", white, "N^2*f", f, "white"),
        _pair(program, "AccelerometerNoise", accel, lambda n: n.white**2 * f, "(m/s^2)^2", white, "N^2*f", f, "white"),
        _pair(program, "GyroscopeBiasNoise", gyro, _k(lambda n: n.walk**2 / f), "(rad/s)^2", walk, "K^2/f", f, "walk"),
        _pair(program, "AccelerometerBiasNoise", accel, _k(lambda n: n.walk**2 / f), "(m/s^2)^2", walk, "K^2/f", f,
              "walk"),
    ]


def _kfgins(gyro, accel, f):
    gm_g = gauss_markov_form(gyro) if gyro is not None else None
    gm_a = gauss_markov_form(accel) if accel is not None else None
    own_a = gm_a
    # KF-GINS has one corrtime: the gyro's, the accelerometer's sigma refitted to it
    if gm_g is not None and gm_a is not None:
        gm_a = gauss_markov_form(accel, tau_c_s=gm_g.tau_c_s)
    conv_w = "continuous-time density (angle/velocity random walk), KF-GINS squares it into Qc"
    conv_b = "stationary standard deviation of the first-order Gauss-Markov bias (Qc = 2*std^2/corrtime)"

    def gm_field(name, noise, gm, scale, unit):
        if noise is None:
            sensor = "gyro" if "deg" in unit else "accel"
            return Field("kfgins", name, sensor, None, unit, conv_b, "sigma_GM", None, "gm_sigma", "missing: no "
                                                                                                   f"{sensor} terms "
                                                                                                   "for this device")
        if gm is None:
            return Field("kfgins", name, noise.sensor, None, unit, conv_b, "sigma_GM", None, "gm_sigma",
                         "the model has no bias term to map (no Gauss-Markov, B or K)")
        return Field("kfgins", name, noise.sensor, gm.sigma * scale, unit, conv_b, "sigma_GM", None, "gm_sigma",
                     gm.rule)

    shared = gm_g or gm_a
    note = ""
    if gm_g and own_a and abs(own_a.tau_c_s / gm_g.tau_c_s - 1) > 1e-9:
        note = (f"KF-GINS shares one corrtime: the gyro's is written; the accelerometer's own would be "
                f"{own_a.tau_c_s / 3600:.4g} hr, and its abstd is refitted to the gyro's")
    return [
        _pair("kfgins", "arw", gyro, lambda n: n.white * RAD_TO_DEG * 60.0, "deg/sqrt(hr)", conv_w, "60*N (deg)", None,
              "white"),
        _pair("kfgins", "vrw", accel, lambda n: n.white * 60.0, "m/s/sqrt(hr)", conv_w, "60*N", None, "white"),
        gm_field("gbstd", gyro, gm_g, RAD_TO_DEG * 3600.0, "deg/hr"),
        gm_field("abstd", accel, gm_a, 1.0 / MGAL, "mGal"),
        Field("kfgins", "corrtime", "gyro" if gm_g else "accel", None if shared is None else shared.tau_c_s / 3600.0,
              "hr", "correlation time of the Gauss-Markov biases (one for all)", "tau_c", None, "gm_tau", note),
    ]


def program_fields(program: str, gyro: SensorNoise | None, accel: SensorNoise | None, rate_hz: float, *,
                   g_max: float | None = None, a_max: float | None = None) -> list[Field]:
    """Every noise field of ``program`` from one device's terms, at the rate ``rate_hz`` it discretises at.

    Parameters
    ----------
    program : str
        A key of :data:`PROGRAMS`.
    gyro, accel : SensorNoise or None
        The sensors' SI terms (None: the run has no such sensor; its fields say so).
    rate_hz : float
        The rate the program runs its process model at (its IMU rate, or for PX4 and
        ArduPilot their filter rate: :func:`px4_rate`, :func:`ardupilot_rate`).
    g_max, a_max : float, optional
        Saturation limits, rad/s and m/s² (OKVIS only; from a datasheet).
    """
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ImucharError(f"program_fields({program!r}): the rate must be a positive number of Hz, got {rate_hz!r}")
    if gyro is not None and gyro.sensor != "gyro" or accel is not None and accel.sensor != "accel":
        raise ImucharError(f"program_fields({program!r}): pass the gyro's terms as gyro and the accelerometer's as "
                           "accel")
    f = float(rate_hz)
    if program == "kalibr":
        return _kalibr(gyro, accel, f)
    if program == "vins":
        return _vins(gyro, accel, f)
    if program == "orbslam3":
        return _orbslam3(gyro, accel, f)
    if program == "okvis":
        return _okvis(gyro, accel, f, g_max, a_max)
    if program == "gtsam":
        return _gtsam(gyro, accel, f)
    if program == "px4":
        return _autopilot("px4", ("EKF2_GYR_NOISE", "EKF2_ACC_NOISE", "EKF2_GYR_B_NOISE", "EKF2_ACC_B_NOISE"), gyro,
                          accel, f)
    if program == "ardupilot":
        return _autopilot("ardupilot", ("EK3_GYRO_P_NSE", "EK3_ACC_P_NSE", "EK3_GBIAS_P_NSE", "EK3_ABIAS_P_NSE"), gyro,
                          accel, f)
    if program == "ros":
        return _ros(gyro, accel, f)
    if program in ("matlab_factor", "matlab_ins"):
        return _matlab(program, gyro, accel, f)
    if program == "kfgins":
        return _kfgins(gyro, accel, f)
    raise ImucharError(f"program_fields: unknown program {program!r}; use one of {', '.join(PROGRAMS)}")
