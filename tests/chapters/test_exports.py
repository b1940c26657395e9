"""Tests of imuchar_helpers.chapters.exports: Kalibr imu.yaml, MATLAB gyroparams, ADEV CSV.

Units are checked numerically (deg/√s → rad/s/√Hz and so on), the YAML is
parsed with PyYAML, and missing terms must be handled as documented: an
upper bound, labelled, in Kalibr; zero plus a comment in MATLAB; an error
when there is nothing honest to write.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise_terms import slope_method
from imuchar_helpers.chapters.exports import (
    allan_csv,
    kalibr_imu_yaml,
    matlab_accelparams,
    matlab_gyroparams,
    matlab_gyroparams_script,
    matlab_params_script,
)
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import Term, TermSet

RAD = math.pi / 180.0


def _terms(units: str, *, N=None, B=None, K=None, K_upper=None, N_upper=None) -> TermSet:
    raw_unit, rate_unit = {"gyro_deg_s": ("deg", "deg/s"), "gyro_rad_s": ("rad", "rad/s"),
                           "accel_m_s2": ("m/s", "m/s²")}[units]

    def term(value, upper=None):
        if value is None:
            return Term(None, None, upper, raw_unit, "test", "not in this record")
        return Term(value, 0.9 * value, 1.1 * value, raw_unit, "test")

    return TermSet({"Q": term(None), "N": term(N, N_upper), "B": term(B), "K": term(K, K_upper), "R": term(None)},
                   "slope", rate_unit)


def _field(text: str, name: str) -> str:
    return next(line for line in text.splitlines() if line.startswith(name + ":"))


def test_kalibr_units():
    """ARW 0.2 deg/√h: N = 0.2/60 deg/√s → 0.2/60·π/180 rad/s/√Hz; K deg/s/√s → rad/s²/√Hz; accel as is."""
    gyro = _terms("gyro_deg_s", N=0.2 / 60, B=6 / 3600, K=1e-5)
    accel = _terms("accel_m_s2", N=1e-3, B=5e-4, K=2e-5)
    text = kalibr_imu_yaml(gyro, accel, 20.0, rostopic="/epson/imu")
    parsed = yaml.safe_load(text)
    assert parsed["gyroscope_noise_density"] == pytest.approx(0.2 / 60 * RAD, rel=1e-6)
    assert parsed["gyroscope_random_walk"] == pytest.approx(1e-5 * RAD, rel=1e-6)
    assert parsed["accelerometer_noise_density"] == pytest.approx(1e-3, rel=1e-6)
    assert parsed["accelerometer_random_walk"] == pytest.approx(2e-5, rel=1e-6)
    assert parsed["update_rate"] == 20.0 and parsed["rostopic"] == "/epson/imu"
    assert set(parsed) == {"gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density",
                           "accelerometer_random_walk", "update_rate", "rostopic"}
    assert "[rad/s/sqrt(Hz)]" in _field(text, "gyroscope_noise_density")
    assert "[rad/s^2/sqrt(Hz)]" in _field(text, "gyroscope_random_walk")
    assert "[m/s^3/sqrt(Hz)]" in _field(text, "accelerometer_random_walk")
    # the bias-instability floor is never written into a random-walk field (imu_utils' mistake)
    assert parsed["gyroscope_random_walk"] != pytest.approx(6 / 3600 * RAD, rel=0.5)
    assert "information only" in text


def test_kalibr_from_rad_s_terms_is_not_converted_twice():
    gyro = _terms("gyro_rad_s", N=1e-4, K=1e-6)
    parsed = yaml.safe_load(kalibr_imu_yaml(gyro, _terms("accel_m_s2", N=1e-3, K=1e-5), 100.0))
    assert parsed["gyroscope_noise_density"] == pytest.approx(1e-4, rel=1e-6)
    assert parsed["gyroscope_random_walk"] == pytest.approx(1e-6, rel=1e-6)


def test_kalibr_takes_the_worst_axis_and_names_it():
    axes = {"x": _terms("gyro_deg_s", N=1e-3, K=1e-6), "y": _terms("gyro_deg_s", N=3e-3, K=1e-6),
            "z": _terms("gyro_deg_s", N=2e-3, K=4e-6)}
    text = kalibr_imu_yaml(axes, [_terms("accel_m_s2", N=1e-3, K=1e-5)] * 3, 20.0)
    parsed = yaml.safe_load(text)
    assert parsed["gyroscope_noise_density"] == pytest.approx(3e-3 * RAD, rel=1e-6)
    assert parsed["gyroscope_random_walk"] == pytest.approx(4e-6 * RAD, rel=1e-6)
    assert "axis y" in _field(text, "gyroscope_noise_density")
    assert "axis z" in _field(text, "gyroscope_random_walk")
    assert "worst (largest) axis" in text


def test_kalibr_unresolved_random_walk_falls_back_to_a_labelled_upper_bound():
    gyro = _terms("gyro_deg_s", N=1e-3, K=None, K_upper=5e-6)
    text = kalibr_imu_yaml(gyro, _terms("accel_m_s2", N=1e-3, K=1e-5), 20.0)
    assert yaml.safe_load(text)["gyroscope_random_walk"] == pytest.approx(5e-6 * RAD, rel=1e-6)
    assert "CONSERVATIVE UPPER BOUND" in _field(text, "gyroscope_random_walk")
    assert "not a measurement" in text
    assert text.isascii()


def test_kalibr_refuses_when_nothing_honest_can_be_written():
    gyro = _terms("gyro_deg_s", N=1e-3, K=None, K_upper=None)
    with pytest.raises(ImucharError, match="K on axis .* no upper bound"):
        kalibr_imu_yaml(gyro, _terms("accel_m_s2", N=1e-3, K=1e-5), 20.0)
    with pytest.raises(ImucharError, match="pass gyro terms here"):
        kalibr_imu_yaml(_terms("accel_m_s2", N=1e-3, K=1e-5), _terms("accel_m_s2", N=1e-3, K=1e-5), 20.0)
    with pytest.raises(ImucharError, match="update_rate_hz"):
        kalibr_imu_yaml(_terms("gyro_deg_s", N=1e-3, K=1e-6), _terms("accel_m_s2", N=1e-3, K=1e-5), 0.0)


def test_kalibr_from_a_real_analysis_parses():
    """End to end: white-noise gyro and accelerometer records through allan_deviation and slope_method."""
    rng = np.random.default_rng(0)
    gyro = allan_deviation(0.01 * rng.standard_normal((20_000, 3)), 20.0, taus="dense")
    accel = allan_deviation(0.002 * rng.standard_normal((20_000, 3)), 20.0, taus="dense")
    gyro_terms = [slope_method(gyro, channel=c, rate_unit="deg/s") for c in range(3)]
    accel_terms = [slope_method(accel, channel=c, rate_unit="m/s²") for c in range(3)]
    text = kalibr_imu_yaml(gyro_terms, accel_terms, 20.0)
    assert text.isascii()  # the terms' reasons carry τ, ½, ≤: comments are transliterated
    parsed = yaml.safe_load(text)
    # white noise of std s at fs has N = s/√fs
    assert parsed["gyroscope_noise_density"] == pytest.approx(0.01 / math.sqrt(20) * RAD, rel=0.05)
    assert parsed["accelerometer_noise_density"] == pytest.approx(0.002 / math.sqrt(20), rel=0.05)
    assert parsed["gyroscope_random_walk"] > 0  # an upper bound: K is not in white noise


def test_matlab_gyroparams_units_and_script():
    axes = [_terms("gyro_deg_s", N=0.2 / 60, B=6 / 3600, K=1e-5), _terms("gyro_deg_s", N=0.3 / 60, B=5 / 3600, K=None),
            _terms("gyro_deg_s", N=0.1 / 60, B=None, K=2e-5)]
    params = matlab_gyroparams(axes, constant_bias_deg_s=[0.0355, 0.0562, 0.0097], resolution_deg_s=0.0125,
                               range_deg_s=300.0)
    np.testing.assert_allclose(params["NoiseDensity"], np.array([0.2, 0.3, 0.1]) / 60 * RAD, rtol=1e-12)
    np.testing.assert_allclose(params["BiasInstability"], [6 / 3600 * RAD, 5 / 3600 * RAD, 0.0], rtol=1e-12)
    np.testing.assert_allclose(params["RandomWalk"], [1e-5 * RAD, 0.0, 2e-5 * RAD], rtol=1e-12)  # y: no bound at all
    np.testing.assert_allclose(params["ConstantBias"], np.array([0.0355, 0.0562, 0.0097]) * RAD, rtol=1e-12)
    assert params["Resolution"] == pytest.approx(0.0125 * RAD)
    assert params["MeasurementRange"] == pytest.approx(300 * RAD)
    assert np.array(params["AxesMisalignment"]).shape == (3, 3)
    assert any("RandomWalk axis y" in c for c in params["_comments"])
    assert any("BiasInstability axis z" in c for c in params["_comments"])
    script = matlab_gyroparams_script(params)
    assert script.count("params = gyroparams(") == 1 and script.rstrip().endswith("% (rad/s)*sqrt(Hz)")
    assert "'NoiseDensity', [" in script and "'AxesMisalignment', [100 0 0; 0 100 0; 0 0 100]" in script
    noise_line = next(line for line in script.splitlines() if "'NoiseDensity'" in line)
    numbers = [float(v) for v in noise_line.split("[")[1].split("]")[0].split()]
    np.testing.assert_allclose(numbers, params["NoiseDensity"], rtol=1e-8)
    assert "% RandomWalk axis y" in script


def test_matlab_defaults_and_errors():
    params = matlab_gyroparams(_terms("gyro_deg_s", N=1e-3, B=1e-3, K=1e-6), constant_bias_deg_s=0.01)
    assert params["MeasurementRange"] == math.inf and params["Resolution"] == 0.0
    assert params["ConstantBias"] == pytest.approx([0.01 * RAD] * 3)
    assert "'MeasurementRange', Inf" in matlab_gyroparams_script(params)
    with pytest.raises(ImucharError, match="white noise N on axis"):
        matlab_gyroparams(_terms("gyro_deg_s", N=None), constant_bias_deg_s=0.0)
    with pytest.raises(ImucharError, match="3×3"):
        matlab_gyroparams(_terms("gyro_deg_s", N=1e-3), constant_bias_deg_s=0.0, axes_misalignment_pct=[1, 2, 3])
    with pytest.raises(ImucharError, match="unknown gyroparams properties"):
        matlab_gyroparams_script({"NoiseDensty": 1.0})


def test_allan_csv_round_trips():
    rng = np.random.default_rng(1)
    results = {"epson": allan_deviation(rng.standard_normal((3000, 3)), 20.0),
               "sbg": allan_deviation(rng.standard_normal((3000, 3)), 20.0)}
    text = allan_csv(results, unit="deg/s")
    frame = pd.read_csv(io.StringIO(text))
    assert list(frame.columns) == ["device", "channel", "tau_s", "adev", "adev_lower", "adev_upper", "n_terms", "edf",
                                   "unit"]
    assert len(frame) == 2 * 3 * results["epson"].tau_s.size
    epson_y = frame[(frame.device == "epson") & (frame.channel == "y")]
    np.testing.assert_allclose(epson_y["adev"], results["epson"].adev[:, 1], rtol=1e-9)
    with pytest.raises(ImucharError, match="not an AllanResult"):
        allan_csv({"epson": np.zeros(3)})


@settings(max_examples=30, deadline=None)
@given(arw=st.floats(min_value=1e-4, max_value=10.0), rrw=st.floats(min_value=1e-3, max_value=1e3))
def test_property_kalibr_gyro_units(arw, rrw):
    """For any ARW [deg/√h] and RRW [deg/h/√h]: Kalibr N = ARW/60·π/180, K = RRW/216000·π/180 (6 significant digits)."""
    gyro = _terms("gyro_deg_s", N=arw / 60, K=rrw / 216000)
    parsed = yaml.safe_load(kalibr_imu_yaml(gyro, _terms("accel_m_s2", N=1e-3, K=1e-5), 200.0))
    assert parsed["gyroscope_noise_density"] == pytest.approx(arw / 60 * RAD, rel=1e-6)
    assert parsed["gyroscope_random_walk"] == pytest.approx(rrw / 216000 * RAD, rel=1e-6)


def test_matlab_random_walk_is_never_zero_when_resolved_or_bounded():
    """A resolved K is written as is, a bounded one as its upper bound, each with a comment saying which."""
    axes = [_terms("gyro_deg_s", N=1e-3, B=1e-3, K=1e-5), _terms("gyro_deg_s", N=1e-3, B=1e-3, K=None, K_upper=4e-5),
            _terms("gyro_deg_s", N=1e-3, B=1e-3, K=2e-5)]
    params = matlab_gyroparams(axes, constant_bias_deg_s=0.0)
    np.testing.assert_allclose(params["RandomWalk"], np.array([1e-5, 4e-5, 2e-5]) * RAD, rtol=1e-12)
    assert any("axis x: K resolved" in c for c in params["_comments"])
    assert any("axis y: K not resolved; its UPPER BOUND" in c for c in params["_comments"])
    script = matlab_gyroparams_script(params, header=["Run: bench-1. Model fits."])
    assert script.startswith("% Run: bench-1. Model fits.\n") and "UPPER BOUND" in script


def test_matlab_accelparams_units():
    terms = _terms("accel_m_s2", N=1e-3, B=5e-4, K=2e-5)
    params = matlab_accelparams(terms, constant_bias_m_s2=[0.01, -0.02, 0.03], resolution_m_s2=3.33e-3 * 9.80665,
                                range_m_s2=18 * 9.80665)
    assert params["NoiseDensity"] == pytest.approx([1e-3] * 3) and params["RandomWalk"] == pytest.approx([2e-5] * 3)
    assert params["Resolution"] == pytest.approx(0.032656, rel=1e-4)
    assert params["MeasurementRange"] == pytest.approx(176.5197)
    script = matlab_params_script(params, kind="accel")
    assert "params = accelparams(" in script and "(m/s^2)/sqrt(Hz)" in script and "rad" not in script


def test_kalibr_header_comes_first_and_stays_yaml():
    gyro, accel = _terms("gyro_deg_s", N=0.2 / 60, B=6 / 3600, K=1e-5), _terms("accel_m_s2", N=1e-3, B=5e-4, K=2e-5)
    text = kalibr_imu_yaml(gyro, accel, 20.0, header=["Run: a: b\nc", "Fit: x does NOT fit (p = 0.001)."])
    assert text.splitlines()[0] == "# Run: a: b c"  # a newline in the run's text cannot break out of the comment
    assert yaml.safe_load(text)["update_rate"] == 20.0


def _record(seed, hours=2.0, fs=20.0):
    """A two-sensor device with white + flicker + random-walk noise on three axes."""
    from imuchar_helpers.analysis.noise import flicker_noise, random_walk_noise, white_noise

    rng = np.random.default_rng(seed)
    n = int(hours * 3600 * fs)
    gyro = np.column_stack([white_noise(n, fs, 0.2 / 60, rng=rng) + flicker_noise(n, fs, 6 / 3600, rng=rng)
                            + random_walk_noise(n, fs, 20 / 216000, rng=rng) for _ in range(3)])
    accel = np.column_stack([white_noise(n, fs, 1e-3, rng=rng) + flicker_noise(n, fs, 2e-4, rng=rng) for _ in range(3)])
    return np.arange(n) / fs, gyro, accel


# A second record (another draw of the same noise) runs with the slow tests; the first keeps the check in test-fast.
@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_overbound_is_at_or_above_the_measured_upper_bound_for_every_device_with_both_sensors(seed):
    from imuchar_helpers.chapters import allan as ar

    t, gyro, accel = _record(seed)
    analyses = {("imu", "gyro"): ar.analyse_sensor(t, gyro, device="imu", sensor="gyro", taus="dense"),
                ("imu", "accel"): ar.analyse_sensor(t, accel, device="imu", sensor="accel", taus="dense")}
    files = ar.device_exports("mc", "imu", analyses, constant_bias={"gyro": gyro.mean(axis=0),
                                                                    "accel": accel.mean(axis=0)})
    assert {"exports/imu_imu.yaml", "exports/imu_imu_overbound.yaml"} <= set(files)
    for analysis in analyses.values():
        for i, (model, bound) in enumerate(zip(analysis.model, analysis.bound)):
            one = analysis.axis(i)
            low, high = model.tau_range_s
            reliable = (one.tau_s >= low) & (one.tau_s <= high)
            assert reliable.sum() > 10
            assert np.all(bound.adev(one.tau_s[reliable]) >= one.upper[reliable] * (1 - 1e-9)), (analysis.sensor, i)
    # the overbound file's white noise is at least the best fit's
    best, over = yaml.safe_load(files["exports/imu_imu.yaml"]), yaml.safe_load(files["exports/imu_imu_overbound.yaml"])
    assert over["gyroscope_noise_density"] >= best["gyroscope_noise_density"]
    assert over["accelerometer_noise_density"] >= best["accelerometer_noise_density"]
    # Kalibr carries the published numbers: the worst axis of metrics.json's ARW, in rad/s/√Hz
    metrics = ar.sensor_metrics(analyses)["devices"]["imu"]
    worst = max(metrics["gyro"][a]["arw_deg_rt_hr"]["value"] for a in "xyz")
    assert best["gyroscope_noise_density"] == pytest.approx(worst / 60 * RAD, rel=1e-5)
    assert "# Fit: gyro: x " in files["exports/imu_imu.yaml"]
