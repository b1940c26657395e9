"""Tests for imuchar_helpers.analysis.gyro_model (and its figures in plotting.model).

Three kinds: analytic cases (step, sine, quantization, saturation, bias),
outside references (scipy.signal's continuous responses, allantools' Allan
deviation with Greenhall EDF χ² bounds), and hypothesis properties.
"""

from __future__ import annotations

import json
from pathlib import Path

import allantools
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from imuchar_helpers.analysis import noise
from imuchar_helpers.analysis.gyro_model import (
    SIMULINK_NATURAL_FREQUENCY_HZ,
    GyroModel,
    GyroParams,
    discretize_dynamics,
    dynamics_transfer_function,
    quantize,
    response_demo,
    saturate,
)
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.datasheets import load_datasheet

DATASHEETS = Path(__file__).resolve().parents[2] / "data" / "datasheets"
FN_HZ = 30.0


def one_axis(x: np.ndarray) -> np.ndarray:
    rate = np.zeros((x.size, 3))
    rate[:, 0] = x
    return rate


def fit_sine(y: np.ndarray, t: np.ndarray, f_hz: float) -> complex:
    """Least-squares complex amplitude of a sine at f_hz: y ≈ Im(A·e^{jωt})."""
    w = 2 * np.pi * f_hz
    design = np.column_stack([np.sin(w * t), np.cos(w * t)])
    (a_sin, a_cos), *_ = np.linalg.lstsq(design, y, rcond=None)
    return complex(a_sin, a_cos)  # amplitude |A|, phase arg A (radians)


# ============================================================== dynamics


@pytest.mark.parametrize("method", ["zoh", "foh", "bilinear"])
@pytest.mark.parametrize("fs", [20.0, 100.0, 1000.0])
def test_discretised_dynamics_have_unit_dc_gain_and_are_stable(method, fs):
    if method == "bilinear" and 2 * np.pi * FN_HZ >= np.pi * fs:
        with pytest.raises(ImucharError, match="below Nyquist"):
            discretize_dynamics(FN_HZ, 0.707, fs, method=method)
        return
    b, a = discretize_dynamics(FN_HZ, 0.707, fs, method=method)
    assert np.sum(b) / np.sum(a) == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.abs(np.roots(a)) < 1.0)


@pytest.mark.parametrize("fs, fn_hz, damping", [(1000.0, FN_HZ, 0.707), (500.0, 12.0, 0.2),
                                                (20.0, SIMULINK_NATURAL_FREQUENCY_HZ, 0.707)])
def test_zoh_step_response_equals_continuous_step_at_the_samples(fs, fn_hz, damping):
    # the last case is the thesis's 20 Hz with the Simulink-default 190 rad/s, above Nyquist
    n_pre, n = 7, 400
    step = np.r_[np.zeros(n_pre), np.full(n, 2.5)]
    params = GyroParams(natural_frequency_hz=fn_hz, damping=damping)
    out = GyroModel(params).simulate(one_axis(step), fs, seed=0).rate_deg_s[:, 0]
    t = np.arange(n) / fs
    _, expected = signal.step(dynamics_transfer_function(fn_hz, damping), T=t)
    np.testing.assert_allclose(out[n_pre:], 2.5 * expected, rtol=0, atol=1e-9)
    assert np.all(out[:n_pre] == 0.0)


def steady_state_response(method: str, fs: float, f_hz: float) -> complex:
    n = int(round(40 * fs / f_hz))  # 40 periods; fit the last 20, long after the transient
    t = np.arange(n) / fs
    x = np.sin(2 * np.pi * f_hz * t)
    params = GyroParams(natural_frequency_hz=FN_HZ, damping=0.707)
    y = GyroModel(params, discretization=method, initial_state="rest").simulate(one_axis(x), fs,
                                                                                seed=0).rate_deg_s[:, 0]
    half = n // 2
    return fit_sine(y[half:], t[half:], f_hz)


@pytest.mark.parametrize("f_hz", [5.0, 30.0, 60.0])
def test_zoh_sine_response_is_the_continuous_one_with_the_hold_delay(f_hz):
    fs = 2000.0
    measured = steady_state_response("zoh", fs, f_hz)
    w = 2 * np.pi * f_hz
    h = signal.freqs(*_num_den(), worN=[w])[1][0]
    b, a = discretize_dynamics(FN_HZ, 0.707, fs)
    h_discrete = signal.freqz(b, a, worN=[w / fs])[1][0]
    # exact: the simulation is the discrete filter
    assert abs(measured - h_discrete) < 1e-6
    # against H(jω): the hold adds T/2 of delay and sinc(f/fs) droop, nothing else
    expected = h * np.sinc(f_hz / fs) * np.exp(-1j * w / (2 * fs))
    assert abs(measured) == pytest.approx(abs(expected), rel=2e-3)
    assert np.degrees(np.angle(measured / expected)) == pytest.approx(0.0, abs=0.1)
    # and the plain continuous H(jω) to 0.2 % in gain and the half-sample delay in phase
    assert abs(measured) == pytest.approx(abs(h), rel=2e-3)
    assert np.degrees(np.angle(measured) - np.angle(h)) == pytest.approx(-np.degrees(w / (2 * fs)), abs=0.1)


@pytest.mark.parametrize("f_hz", [5.0, 30.0, 60.0])
def test_foh_sine_response_matches_continuous_gain_and_phase(f_hz):
    fs = 2000.0
    measured = steady_state_response("foh", fs, f_hz)
    h = signal.freqs(*_num_den(), worN=[2 * np.pi * f_hz])[1][0]
    # the triangle hold has zero phase and a sinc² droop; nothing else is left
    expected = h * np.sinc(f_hz / fs) ** 2
    assert abs(measured) == pytest.approx(abs(expected), rel=1e-5)
    assert np.degrees(np.angle(measured / expected)) == pytest.approx(0.0, abs=1e-3)
    assert abs(measured) == pytest.approx(abs(h), rel=4e-3)  # 0.3 % at f/fs = 0.03


def test_bilinear_is_exact_at_the_prewarp_frequency():
    fs = 200.0
    b, a = discretize_dynamics(FN_HZ, 0.707, fs, method="bilinear")
    w = 2 * np.pi * FN_HZ
    h_discrete = signal.freqz(b, a, worN=[w / fs])[1][0]
    h = signal.freqs(*_num_den(), worN=[w])[1][0]
    assert abs(h_discrete - h) < 1e-9


def _num_den():
    tf = dynamics_transfer_function(FN_HZ, 0.707)
    return tf.num, tf.den


def test_dynamics_are_vectorised_over_axes():
    rng = np.random.default_rng(3)
    rate = rng.normal(size=(500, 3))
    params = GyroParams(natural_frequency_hz=FN_HZ)
    out = GyroModel(params, initial_state="rest").simulate(rate, 400.0, seed=0).rate_deg_s
    b, a = discretize_dynamics(FN_HZ, 0.707, 400.0)
    for axis in range(3):
        np.testing.assert_allclose(out[:, axis], signal.lfilter(b, a, rate[:, axis]), atol=1e-12)


def test_steady_initial_state_has_no_transient_for_a_constant_rate():
    params = GyroParams(natural_frequency_hz=FN_HZ)
    rate = np.tile([10.0, -3.0, 0.5], (300, 1))
    steady = GyroModel(params).simulate(rate, 500.0, seed=0).rate_deg_s
    np.testing.assert_allclose(steady, rate, atol=1e-9)
    rest = GyroModel(params, initial_state="rest").simulate(rate, 500.0, seed=0).rate_deg_s
    assert rest[0, 0] == pytest.approx(0.0, abs=1e-9)  # Simulink-like zero state starts at zero


# ============================================================== quantization and saturation


def noisy_fast_record(seed=5, **overrides):
    base = dict(arw_deg_rt_hr=30.0, bias_instability_deg_hr=200.0, range_deg_s=150.0, natural_frequency_hz=FN_HZ)
    base.update(overrides)
    t = np.arange(20000) / 200.0
    rate = np.column_stack([200 * np.sin(2 * np.pi * 0.3 * t), 0.01 * t, np.full(t.size, -0.3)])
    return GyroModel(GyroParams(**base)).simulate(rate, 200.0, seed=seed)


def test_default_lsb_is_16_bits_over_the_range():
    params = GyroParams(range_deg_s=150.0)
    assert params.resolution_deg_s == 2 * 150.0 / 2**16
    assert 150.0 / params.resolution_deg_s == 2**15
    assert GyroParams().resolution_deg_s == 0.0  # no range, no quantizer
    assert GyroParams(range_deg_s=150.0, resolution_deg_s=0.0).resolution_deg_s == 0.0


def test_output_is_on_the_lsb_grid_within_half_an_lsb_of_the_analog_value():
    sim = noisy_fast_record()
    lsb = sim.params.resolution_deg_s
    codes = sim.rate_deg_s / lsb
    np.testing.assert_array_equal(codes, np.round(codes))
    analog = sim.components_deg_s["analog"]
    inside = np.abs(analog) < sim.params.range_deg_s
    assert inside.mean() > 0.5  # the record exercises both regimes
    assert np.max(np.abs(sim.rate_deg_s[inside] - analog[inside])) <= lsb / 2 * (1 + 1e-12)


def test_saturation_is_exact():
    sim = noisy_fast_record()
    limit = sim.params.range_deg_s
    out, analog = sim.rate_deg_s, sim.components_deg_s["analog"]
    assert np.max(np.abs(out)) == limit  # reached, never passed
    np.testing.assert_array_equal(out[analog > limit + 1], limit)
    np.testing.assert_array_equal(out[analog < -limit - 1], -limit)


@settings(max_examples=60, deadline=None)
@given(
    values=st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=1, max_size=50),
    lsb=st.floats(1e-4, 10.0),
)
def test_quantize_property(values, lsb):
    x = np.array(values)
    q = quantize(x, lsb)
    codes = q / lsb
    assert np.allclose(codes, np.round(codes), rtol=0, atol=1e-6)
    assert np.all(np.abs(q - x) <= lsb / 2 * (1 + 1e-9) + 1e-12)


@settings(max_examples=60, deadline=None)
@given(
    values=st.lists(st.floats(-1e4, 1e4, allow_nan=False), min_size=1, max_size=50),
    full_range=st.floats(0.1, 2000.0),
    lsb_fraction=st.one_of(st.just(0.0), st.floats(1e-5, 0.3)),
)
def test_saturate_property(values, full_range, lsb_fraction):
    lsb = lsb_fraction * full_range
    x = np.array(values)
    y = saturate(quantize(x, lsb), full_range, resolution_deg_s=lsb)
    assert np.all(np.abs(y) <= full_range)
    if lsb > 0:  # a clipped sample stays a code
        codes = y / lsb
        assert np.allclose(codes, np.round(codes), rtol=0, atol=1e-6)
    inside = np.abs(x) <= full_range - lsb
    np.testing.assert_allclose(y[inside], quantize(x[inside], lsb))


# ============================================================== determinism and independence of terms


FULL = dict(arw_deg_rt_hr=(0.2, 0.3, 0.4), bias_instability_deg_hr=6.0, rrw_deg_hr_rt_hr=2.0,
            constant_bias_deg_s=(0.01, -0.02, 0.03))


def test_same_seed_same_output_different_seed_different_output():
    model = GyroModel(GyroParams(**FULL, range_deg_s=150.0))
    a = model.simulate_static(600, 20.0, seed=11)
    b = model.simulate_static(600, 20.0, seed=11)
    c = model.simulate_static(600, 20.0, seed=12)
    np.testing.assert_array_equal(a.rate_deg_s, b.rate_deg_s)
    assert not np.array_equal(a.rate_deg_s, c.rate_deg_s)
    assert np.corrcoef(a.components_deg_s["white"][:, 0], c.components_deg_s["white"][:, 0])[0, 1] < 0.05


@pytest.mark.parametrize("term", ["white", "flicker", "rrw", "bias"])
def test_switching_a_term_off_leaves_the_others_unchanged(term):
    params = GyroParams(**FULL)  # no quantizer or range, so the output is the exact sum
    full = GyroModel(params).simulate_static(900, 20.0, seed=4)
    reduced = GyroModel(params.switched_off(term)).simulate_static(900, 20.0, seed=4)
    assert term not in reduced.components_deg_s
    for name in ("white", "flicker", "rrw", "bias"):
        if name != term:
            np.testing.assert_array_equal(full.components_deg_s[name], reduced.components_deg_s[name])
    np.testing.assert_allclose(full.rate_deg_s - reduced.rate_deg_s, full.components_deg_s[term], atol=1e-15)


def test_switching_one_axis_off_leaves_the_other_axes_unchanged():
    full = GyroModel(GyroParams(**FULL)).simulate_static(300, 20.0, seed=9)
    no_y = GyroModel(GyroParams(**{**FULL, "arw_deg_rt_hr": (0.2, 0.0, 0.4)})).simulate_static(300, 20.0, seed=9)
    white_full, white_no_y = full.components_deg_s["white"], no_y.components_deg_s["white"]
    np.testing.assert_array_equal(white_full[:, [0, 2]], white_no_y[:, [0, 2]])
    assert np.all(white_no_y[:, 1] == 0)


def test_axes_draw_independent_streams():
    sim = GyroModel(GyroParams(arw_deg_rt_hr=0.2)).simulate_static(3600, 20.0, seed=1)
    white = sim.components_deg_s["white"]
    corr = np.corrcoef(white.T)
    # 72000 samples: |r| of independent series has sd 1/sqrt(n) = 0.0037
    assert np.max(np.abs(corr[np.triu_indices(3, 1)])) < 0.02


def test_streams_are_the_spawned_seed_sequence_children():
    params = GyroParams(arw_deg_rt_hr=0.2)
    sim = GyroModel(params).simulate_static(100, 20.0, seed=42)
    white_child = np.random.SeedSequence(42).spawn(1)[0].spawn(3)[2]  # term 0 (white), axis z
    expected = noise.white_noise(2000, 20.0, 0.2 / 60, rng=np.random.default_rng(white_child))
    np.testing.assert_array_equal(sim.components_deg_s["white"][:, 2], expected)


def test_the_callers_array_is_not_touched():
    rate = np.ones((50, 3))
    sim = GyroModel(GyroParams()).simulate(rate, 10.0, seed=0)
    assert rate.flags.writeable
    assert not sim.rate_deg_s.flags.writeable  # results are read-only
    rate[0, 0] = 5.0
    assert sim.components_deg_s["rate_path"][0, 0] == 1.0


# ============================================================== deterministic errors


def test_bias_terms_add_exactly():
    g = np.array([[0.001, 0, 0], [0, 0.002, 0], [0.0005, 0, 0.003]])
    params = GyroParams(constant_bias_deg_s=(0.1, -0.2, 0.3), g_sensitivity_deg_s_per_m_s2=g,
                        temp_bias_deg_s_per_c=(0.01, 0.0, -0.02))
    gravity = np.array([0.0, 0.0, 9.80665])
    temperature = np.linspace(20.0, 30.0, 100)
    sim = GyroModel(params).simulate_static(10, 10.0, seed=0, accel=gravity, temperature_c=temperature)
    expected = np.array([0.1, -0.2, 0.3]) + g @ gravity + np.outer(temperature - 25.0, [0.01, 0.0, -0.02])
    np.testing.assert_allclose(sim.rate_deg_s, expected, atol=1e-15)


def test_scale_and_cross_coupling_matrix():
    m = np.array([[1.01, 0.002, 0.0], [-0.001, 0.99, 0.003], [0.0, 0.0, 1.0]])
    rate = np.tile([10.0, 20.0, -5.0], (20, 1))
    out = GyroModel(GyroParams(scale_cross=m)).simulate(rate, 10.0, seed=0).rate_deg_s
    np.testing.assert_allclose(out, rate @ m.T, atol=1e-12)


# ============================================================== noise round trip (allantools oracle)


def _ci(adev: float, tau_s: float, fs: float, n: int, alpha: int, ci: float = 0.99):
    edf = allantools.edf_greenhall(alpha=alpha, d=2, m=int(round(tau_s * fs)), N=n, overlapping=True)
    return allantools.confidence_interval(adev, edf, ci=ci)


def test_round_trip_arw_and_bias_instability_epson_like():
    """ARW within 5 % at τ = 0.1 s; B from the flat region within the 99 % χ² interval at τ = 300 s.

    6 h at 20 Hz of the Epson datasheet noise (0.2 deg/√h, 6 deg/h) with the
    16-bit quantizer and the dynamics on. At τ = 0.1 s, white noise dominates
    (flicker adds 1 % of the variance, the LSB 0.8 %), so N = σ(τ)·√τ is
    expected ~1 % high; 5 % is the brief's bound, the 99 % χ² interval of the
    full IEEE 952 model value is also checked (EDF ≈ 2.3e5, ±0.4 %). At
    τ = 300 s flicker dominates (white adds 3 %); Greenhall's EDF for flicker
    FM there is ≈ 83, so the 99 % interval of σ is about −17 %/+25 % — the
    honest tolerance for one 6 h record; B is recovered within the
    corresponding bound after removing the white part.
    """
    fs, duration = 20.0, 6 * 3600
    params = GyroParams(arw_deg_rt_hr=0.2, bias_instability_deg_hr=6.0, range_deg_s=150.0, natural_frequency_hz=FN_HZ)
    sim = GyroModel(params).simulate_static(duration, fs, seed=2024, keep_components=False)
    n_density, b = 0.2 / 60, 6.0 / 3600
    lsb = params.resolution_deg_s
    for axis in range(3):
        x = sim.rate_deg_s[:, axis]
        taus, adev, _, _ = allantools.oadev(x, rate=fs, data_type="freq", taus=np.array([0.1, 300.0]))
        arw = 60 * adev[0] * np.sqrt(taus[0])
        assert arw == pytest.approx(0.2, rel=0.05)
        model_var = n_density**2 / taus + (2 * np.log(2) / np.pi) * b**2 + lsb**2 / 12 / fs / taus
        lo, hi = _ci(adev[0], taus[0], fs, x.size, alpha=0)
        assert lo <= np.sqrt(model_var[0]) <= hi
        lo, hi = _ci(adev[1], taus[1], fs, x.size, alpha=-1)
        assert lo <= np.sqrt(model_var[1]) <= hi
        flat = np.sqrt(adev[1] ** 2 - (arw / 60) ** 2 / taus[1]) / np.sqrt(2 * np.log(2) / np.pi)
        assert 3600 * flat == pytest.approx(6.0, rel=0.25)


def test_round_trip_rate_random_walk():
    """K at τ = 300 s within the 99 % χ² interval (Greenhall EDF ≈ 65 for random-walk FM: −19 %/+28 %).

    White noise at 0.2 deg/√h with RRW 20 deg/h/√h for 6 h at 20 Hz; at 300 s
    the walk carries 96 % of the Allan variance. K = √(3(σ² − N²/τ)/τ).
    """
    fs, duration = 20.0, 6 * 3600
    params = GyroParams(arw_deg_rt_hr=0.2, rrw_deg_hr_rt_hr=20.0)
    sim = GyroModel(params).simulate_static(duration, fs, seed=77, keep_components=False)
    n_density, k = 0.2 / 60, 20.0 / 216000
    for axis in range(3):
        x = sim.rate_deg_s[:, axis]
        taus, adev, _, _ = allantools.oadev(x, rate=fs, data_type="freq", taus=np.array([300.0]))
        model = np.sqrt(n_density**2 / taus[0] + k**2 * taus[0] / 3)
        lo, hi = _ci(adev[0], taus[0], fs, x.size, alpha=-2)
        assert lo <= model <= hi
        k_est = np.sqrt(3 * (adev[0] ** 2 - n_density**2 / taus[0]) / taus[0])
        assert 216000 * k_est == pytest.approx(20.0, rel=0.3)


def test_white_noise_std_is_density_times_root_fs():
    sim = GyroModel(GyroParams(arw_deg_rt_hr=0.2)).simulate_static(3600, 20.0, seed=8)
    std = sim.rate_deg_s.std(axis=0, ddof=1)
    expected = 0.2 / 60 * np.sqrt(20.0)
    # 72000 samples: relative sd of a std estimate is 1/sqrt(2n) = 0.26 %
    np.testing.assert_allclose(std, expected, rtol=0.01)


# ============================================================== parameters


def test_from_datasheet():
    params = GyroParams.from_datasheet(load_datasheet(DATASHEETS / "epson.toml"))
    assert params.arw_deg_rt_hr == (0.2, 0.2, 0.2)
    assert params.bias_instability_deg_hr == (6.0, 6.0, 6.0)
    assert params.rrw_deg_hr_rt_hr == (0.0, 0.0, 0.0)
    assert params.range_deg_s == 150.0
    assert params.resolution_deg_s == 300.0 / 2**16
    assert params.natural_frequency_hz is None
    assert any("rrw off" in n for n in params.notes)
    assert any("assumption gyro.range_deg_s" in n for n in params.notes)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(arw_deg_rt_hr=-0.1), "zero or positive"),
        (dict(arw_deg_rt_hr=(0.1, 0.2)), "scalar or 3 values"),
        (dict(scale_cross=np.eye(2)), "3x3"),
        (dict(range_deg_s=0.0), "positive"),
        (dict(natural_frequency_hz=float("nan")), "positive finite"),
        (dict(resolution_deg_s=-1.0), "zero or positive"),
    ],
)
def test_bad_params_raise_one_line_errors(kwargs, pattern):
    with pytest.raises(ImucharError, match=pattern) as info:
        GyroParams(**kwargs)
    assert "\n" not in str(info.value)


def test_bad_simulate_inputs():
    model = GyroModel(GyroParams(arw_deg_rt_hr=0.2))
    with pytest.raises(ImucharError, match="n×3"):
        model.simulate(np.zeros(10), 20.0, seed=0)
    with pytest.raises(ImucharError, match="row 3 is not finite"):
        model.simulate(np.r_[np.zeros((3, 3)), [[np.nan, 0, 0]]], 20.0, seed=0)
    with pytest.raises(ImucharError, match="seed"):
        model.simulate(np.zeros((10, 3)), 20.0, seed=-1)
    with pytest.raises(ImucharError, match="fs"):
        model.simulate(np.zeros((10, 3)), 0.0, seed=0)
    with pytest.raises(ImucharError, match="rows but true_rate has"):
        GyroModel(GyroParams(g_sensitivity_deg_s_per_m_s2=0.01)).simulate(np.zeros((10, 3)), 20.0, seed=0,
                                                                          accel=np.zeros((9, 3)))
    with pytest.raises(ImucharError, match="unknown discretization"):
        GyroModel(GyroParams(), discretization="tustin")
    with pytest.raises(ImucharError, match="unknown term"):
        GyroParams().switched_off("flicker_noise")


def test_results_serialise():
    params = GyroParams(**FULL, range_deg_s=150.0)
    assert json.loads(json.dumps(params.to_dict()))["arw_deg_rt_hr"] == [0.2, 0.3, 0.4]
    sim = GyroModel(params).simulate_static(10, 20.0, seed=0)
    frame = sim.to_frame()
    assert list(frame.columns) == ["time_s", "gyro_x_deg_s", "gyro_y_deg_s", "gyro_z_deg_s"]
    assert len(frame) == 200 and frame["time_s"].iloc[1] == pytest.approx(0.05)
    np.testing.assert_array_equal(frame["gyro_y_deg_s"].to_numpy(), sim.rate_deg_s[:, 1])


# ============================================================== response demo and figures


def test_response_demo_shows_gain_phase_lsb_and_range():
    params = GyroParams(range_deg_s=150.0, natural_frequency_hz=FN_HZ, arw_deg_rt_hr=5.0)
    demo = response_demo(params, 1000.0)
    assert demo.sine_hz == FN_HZ
    assert demo.sine_gain == pytest.approx(1 / (2 * 0.707), rel=1e-9)  # |H(jωn)| = 1/(2ζ)
    assert demo.sine_phase_deg == pytest.approx(-90.0, abs=1e-9)
    assert np.max(np.abs(demo.clip_output_deg_s)) == 150.0
    ramp_codes = demo.ramp_output_deg_s / demo.resolution_deg_s
    np.testing.assert_array_equal(ramp_codes, np.round(ramp_codes))  # noise is off: only the quantizer acts
    assert set(np.unique(ramp_codes)) == set(range(9))
    assert demo.step_output_deg_s[-1] == pytest.approx(1.0, abs=demo.resolution_deg_s)


@pytest.mark.slow
def test_figures_render(tmp_path):
    import matplotlib

    from imuchar_helpers.plotting.model import plot_simulated_series, plot_step_and_sine

    sim = GyroModel(GyroParams(arw_deg_rt_hr=0.2, range_deg_s=150.0)).simulate_static(1800, 20.0, seed=0)
    fig = plot_simulated_series(sim, reference_deg_s=-0.045, reference_label="thesis Simulink mean")
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) == 3
    assert fig.axes[0].get_ylabel() == "gyro x (deg/s)"
    fig.savefig(tmp_path / "series.png")
    fig2 = plot_step_and_sine(response_demo(GyroParams(arw_deg_rt_hr=0.2, range_deg_s=150.0,
                                                       natural_frequency_hz=SIMULINK_NATURAL_FREQUENCY_HZ),
                                            20.0, sine_hz=2.0))
    assert len(fig2.axes) == 4 and all(ax.get_xlabel() for ax in fig2.axes)
    fig2.savefig(tmp_path / "demo.png")
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    matplotlib.pyplot.close("all")
