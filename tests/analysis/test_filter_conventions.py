"""Every estimator's convention proved by a round trip: fields from known terms, samples as the program reads them,
ADEV back.

For each program, :func:`program_fields` turns a known N and K into the program's
fields, :func:`simulate_fields` draws the samples that program's process model implies
from those numbers (continuous densities discretised at its rate, per-step standard
deviations, per-sample variances, VINS's midpoint step, KF-GINS's Gauss-Markov
recursion), and the Allan deviation of the samples gives N back within 5 % and K within
20 % on a 5.8 h record at 100 Hz (K's spread over seeds is 3 % there). The negative cases write each field with the two
mistakes users make, a missing or extra √f and a variance where a standard deviation
goes (or the reverse), and the same round trip must then miss N by far more than 5 %.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from imuchar_helpers.analysis.filter_conventions import (
    FLOOR_FACTOR,
    GM_PEAK_ADEV,
    GM_PEAK_X,
    PROGRAMS,
    SensorNoise,
    floor_tau,
    gauss_markov_form,
    program_fields,
)
from imuchar_helpers.analysis.filter_simulation import fit_terms, simulate_fields
from imuchar_helpers.analysis.noise_model import gauss_markov_avar
from imuchar_helpers.errors import ImucharError

FS = 100.0
N_SAMPLES = 2**21  # 5.8 h at 100 Hz
TRUTH = {"gyro": SensorNoise("gyro", white=1.0e-3, walk=1.0e-4, horizon_s=3000.0),
         "accel": SensorNoise("accel", white=2.0e-3, walk=2.0e-4, horizon_s=3000.0)}
WITH_WALK = [p for p in PROGRAMS if p not in ("ros", "kfgins")]


def _round_trip(program, fields, sensor, seed=11, n=N_SAMPLES):
    x = simulate_fields(program, fields, sensor, FS, n, np.random.default_rng(seed))
    return fit_terms(x, FS)


@pytest.mark.parametrize("sensor", ["gyro", "accel"])
@pytest.mark.parametrize("program", WITH_WALK + ["ros"])
@pytest.mark.slow
def test_round_trip_recovers_the_measured_model(program, sensor):
    fields = program_fields(program, TRUTH["gyro"], TRUTH["accel"], FS)
    n, k, _ = _round_trip(program, fields, sensor)
    assert n == pytest.approx(TRUTH[sensor].white, rel=0.05), (program, sensor)
    if program == "ros":  # a per-message covariance holds the white part only: there is no bias field to carry K
        assert k < 0.2 * TRUTH[sensor].walk
    else:
        assert k == pytest.approx(TRUTH[sensor].walk, rel=0.20), (program, sensor)


def _mutate(fields, mistake, f):
    """The same fields with a deliberate error on every white-noise field."""
    out = []
    for field in fields:
        if field.role == "white" and field.value is not None:
            variance = "^2" in field.unit
            if mistake == "sqrt_f":  # the density pasted where a discrete value goes, or the reverse
                value = field.value * f if variance else field.value * math.sqrt(f)
            else:  # a standard deviation written as a variance, or a variance as a standard deviation
                value = math.sqrt(field.value) if variance else field.value**2
            field = dataclasses.replace(field, value=value)
        out.append(field)
    return out


@pytest.mark.parametrize("mistake", ["sqrt_f", "square"])
@pytest.mark.parametrize("program", WITH_WALK + ["ros", "kfgins"])
def test_a_wrong_sqrt_f_or_a_square_fails_the_round_trip(program, mistake):
    """A √f too many (or too few) is a factor 10 at 100 Hz; a square of a 1e-3 density is a factor 1000: neither
    passes 5 %.
    """
    fields = _mutate(program_fields(program, TRUTH["gyro"], TRUTH["accel"], FS), mistake, FS)
    n, _, _ = _round_trip(program, fields, "gyro", n=2**18)
    assert abs(n / TRUTH["gyro"].white - 1) > 0.5, (program, mistake, n)


def test_vins_white_fields_are_not_the_density():
    """VINS's midpoint step reads gyr_n as the std of each of two samples: N·√(2f); the density itself is √(2f) too
    small.
    """
    fields = {f.name: f for f in program_fields("vins", TRUTH["gyro"], TRUTH["accel"], 200.0)}
    assert fields["gyr_n"].value == pytest.approx(1e-3 * 20.0)
    assert fields["gyr_w"].value == pytest.approx(1e-4 * math.sqrt(200.0))


def test_gauss_markov_peak_constants():
    x = np.linspace(0.5, 5.0, 20001)
    shape = gauss_markov_avar(x, 1.0, 1.0)
    assert GM_PEAK_X == pytest.approx(x[np.argmax(shape)], rel=1e-3)
    assert GM_PEAK_ADEV == pytest.approx(math.sqrt(shape.max()), rel=1e-6)
    assert 1.88 < GM_PEAK_X < 1.90 and 0.61 < GM_PEAK_ADEV < 0.62


def test_kfgins_gauss_markov_from_the_flicker_floor_round_trip():
    """Rule 2: the Gauss-Markov process KF-GINS is given peaks on the floor 0.6643·B at the floor's centre."""
    white, flicker = 1e-4, 2e-5
    tau_floor = floor_tau(white, flicker, None, (0.01, 3000.0))
    gyro = SensorNoise("gyro", white=white, flicker=flicker, floor_tau_s=tau_floor, horizon_s=3000.0)
    fields = program_fields("kfgins", gyro, None, FS)
    by_name = {f.name: f for f in fields}
    assert "rule 2" in by_name["gbstd"].note and by_name["abstd"].value is None
    tau_c = by_name["corrtime"].value * 3600.0
    assert tau_c == pytest.approx(tau_floor / GM_PEAK_X)
    x = simulate_fields("kfgins", fields, "gyro", FS, 2**21, np.random.default_rng(3))
    n, _, sigma = fit_terms(x, FS, gm_tau_s=tau_c)
    assert n == pytest.approx(white, rel=0.05)
    assert sigma * GM_PEAK_ADEV == pytest.approx(FLOOR_FACTOR * flicker, rel=0.20)


def test_kfgins_random_walk_as_gauss_markov_round_trip():
    """Rule 3: well below its τc, the Gauss-Markov process is the random walk K."""
    accel = TRUTH["accel"]
    fields = program_fields("kfgins", None, accel, FS)
    by_name = {f.name: f for f in fields}
    assert "rule 3" in by_name["abstd"].note and by_name["vrw"].value == pytest.approx(60 * accel.white)
    assert by_name["corrtime"].value * 3600.0 == pytest.approx(10 * accel.horizon_s)
    x = simulate_fields("kfgins", fields, "accel", FS, N_SAMPLES, np.random.default_rng(5))
    n, k, _ = fit_terms(x, FS)
    assert n == pytest.approx(accel.white, rel=0.05)
    assert k == pytest.approx(accel.walk, rel=0.20)


def test_gauss_markov_rules_and_an_imposed_correlation_time():
    fitted = SensorNoise("gyro", white=1e-4, flicker=1e-5, floor_tau_s=100.0, gauss_markov=((2e-5, 50.0),
                                                                                            (4e-5, 400.0)))
    gm = gauss_markov_form(fitted)
    assert (gm.sigma, gm.tau_c_s, gm.from_term) == (pytest.approx(4e-5), pytest.approx(400.0), "GM2")
    walk = SensorNoise("accel", white=1e-3, walk=1e-5, horizon_s=1000.0)
    gm = gauss_markov_form(walk, tau_c_s=2000.0)
    assert "imposed" in gm.rule and gm.tau_c_s == 2000.0
    assert gm.sigma**2 * gauss_markov_avar(1000.0, 1.0, 2000.0) == pytest.approx(1e-10 * 1000.0 / 3.0)
    assert gauss_markov_form(SensorNoise("gyro", white=1e-3)) is None


def test_autopilots_and_continuous_programs_differ_by_sqrt_f():
    f = 250.0
    px4 = {x.name: x.value for x in program_fields("px4", TRUTH["gyro"], TRUTH["accel"], f)}
    kalibr = {x.name: x.value for x in program_fields("kalibr", TRUTH["gyro"], TRUTH["accel"], f)}
    gtsam = {x.name: x.value for x in program_fields("gtsam", TRUTH["gyro"], TRUTH["accel"], f)}
    assert px4["EKF2_GYR_NOISE"] == pytest.approx(kalibr["gyroscope_noise_density"] * math.sqrt(f))
    assert px4["EKF2_ACC_B_NOISE"] == pytest.approx(kalibr["accelerometer_random_walk"] * math.sqrt(f))
    assert gtsam["biasOmegaCovariance"] == pytest.approx(kalibr["gyroscope_random_walk"] ** 2)


def test_missing_sensor_and_bad_input_are_said():
    fields = program_fields("orbslam3", TRUTH["gyro"], None, FS)
    acc = next(f for f in fields if f.name == "IMU.NoiseAcc")
    assert acc.value is None and acc.sensor == "accel" and acc.note.startswith("missing")
    with pytest.raises(ImucharError, match="unknown program"):
        program_fields("rovio", TRUTH["gyro"], None, FS)
    with pytest.raises(ImucharError, match="positive number of Hz"):
        program_fields("vins", TRUTH["gyro"], None, 0.0)
    with pytest.raises(ImucharError, match="pass the gyro"):
        program_fields("vins", TRUTH["accel"], None, FS)
    with pytest.raises(ImucharError, match="positive density"):
        SensorNoise("gyro", white=0.0)


def test_floor_tau_is_the_geometric_centre_of_the_floor():
    white, flicker, walk = 1e-4, 2e-5, 1e-6
    level = FLOOR_FACTOR * flicker
    t1, t2 = (white / level) ** 2, 3 * (level / walk) ** 2
    assert floor_tau(white, flicker, walk, (0.01, 1e6)) == pytest.approx(math.sqrt(t1 * t2))
    assert floor_tau(white, flicker, None, (0.01, 1000.0)) == pytest.approx(math.sqrt(t1 * 1000.0))
    # a floor the white noise hides: the end of the range
    assert floor_tau(1.0, flicker, None, (0.01, 1000.0)) == 1000.0
