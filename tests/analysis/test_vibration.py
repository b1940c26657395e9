"""Tests of imuchar_helpers.analysis.vibration and the vibration figures."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import integrate

from imuchar_helpers.analysis.segmentation import Segment
from imuchar_helpers.analysis.spectra import welch_psd
from imuchar_helpers.analysis.vibration import (
    STAT_COLUMNS,
    cumulative_angle,
    cumulative_angle_constant_dt,
    effective_sample_size,
    running_std,
    segment_statistics,
    vibration_sensitivity,
)
from imuchar_helpers.errors import ImucharError

FAST = settings(max_examples=40, deadline=None)
values_strategy = arrays(np.float64, st.integers(60, 300), elements=st.floats(-100, 100, allow_nan=False))


def jittered_time(n, rng, mean_s=0.051, std_s=0.012):
    """Polled-IMU timestamps like the thesis's: 51 ± 12 ms steps."""
    return np.concatenate([[0.0], np.cumsum(np.clip(rng.normal(mean_s, std_s, n - 1), 0.005, None))])


def ar1(n, phi, sigma, rng):
    """AR(1) noise with innovation std sigma."""
    from scipy.signal import lfilter

    return lfilter([1.0], [1.0, -phi], sigma * rng.standard_normal(n))


def plain(value):
    """True when value is built only of JSON's own Python types."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and plain(v) for k, v in value.items())
    if isinstance(value, list):
        return all(plain(v) for v in value)
    return value is None or type(value) in (float, int, str, bool)


# ---------------------------------------------------------------- running std


def test_running_std_windows_and_values():
    x = np.arange(1050.0)
    result = running_std(x)
    # every full window: starts 0, 20, ..., 1000 (the thesis loop stopped one short, at 980)
    assert result.std.shape == (51,)
    # the std (ddof 1) of 50 consecutive integers is √(50·51/12)
    np.testing.assert_allclose(result.std, np.sqrt(50 * 51 / 12))
    assert result.window == 50 and result.step == 20 and result.time_s is None


def test_running_std_matches_a_plain_loop_and_reports_centres():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(777)
    t = jittered_time(777, rng)
    result = running_std(x, window=30, step=7, time_s=t)
    starts = range(0, 777 - 30 + 1, 7)
    np.testing.assert_allclose(result.std, [np.std(x[s : s + 30], ddof=1) for s in starts], rtol=1e-12)
    np.testing.assert_allclose(result.time_s, [(t[s] + t[s + 29]) / 2 for s in starts])


def test_running_std_columns():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((500, 3)) * [1.0, 2.0, 3.0]
    result = running_std(x)
    np.testing.assert_allclose(result.std[:, 2], running_std(x[:, 2]).std)
    assert result.std.shape == (23, 3)


@FAST
@given(values_strategy, st.floats(-1e3, 1e3), st.floats(0.01, 100))
def test_running_std_is_shift_invariant_and_scales(x, offset, gain):
    base = running_std(x, window=20, step=5).std
    np.testing.assert_allclose(running_std(gain * x + offset, window=20, step=5).std, gain * base,
                               rtol=1e-6, atol=1e-6 * (1 + abs(offset)))


@pytest.mark.parametrize(
    "kwargs, message",
    [({"window": 1}, "at least 2"), ({"step": 0}, "at least 1"), ({"window": 5000}, "fewer than one window")],
)
def test_running_std_errors(kwargs, message):
    with pytest.raises(ImucharError, match=message):
        running_std(np.ones(100), **kwargs)


# ---------------------------------------------------------------- cumulative angle


def test_trapezoid_is_exact_for_a_linear_rate_on_jittered_steps():
    rng = np.random.default_rng(2)
    t = jittered_time(2000, rng)
    rate = 0.5 * t
    angle = cumulative_angle(rate, t, bias_deg_s=0.0)
    np.testing.assert_allclose(angle, 0.25 * t**2, rtol=1e-12, atol=1e-12)


def test_sine_rate_integrates_to_its_antiderivative():
    rng = np.random.default_rng(3)
    t = jittered_time(20_000, rng)
    omega = 2 * np.pi * 0.05
    angle = cumulative_angle(np.cos(omega * t), t, bias_deg_s=0.0)
    # trapezoid error ≤ T·ω²·max(dt)²/12 ≈ 1e-4 deg here
    np.testing.assert_allclose(angle, np.sin(omega * t) / omega, atol=2e-4)


def test_matches_scipy_cumulative_trapezoid():
    rng = np.random.default_rng(4)
    t = jittered_time(3000, rng)
    rate = 0.03 + 0.012 * rng.standard_normal(3000)
    expected = integrate.cumulative_trapezoid(rate - rate.mean(), t, initial=0.0)
    np.testing.assert_allclose(cumulative_angle(rate, t), expected, rtol=1e-9, atol=1e-12)
    two = cumulative_angle(np.column_stack([rate, 2 * rate]), t)
    np.testing.assert_allclose(two[:, 1], 2 * expected, rtol=1e-9, atol=1e-12)


def test_constant_dt_hides_what_real_steps_show():
    # A rate that is higher when the poll is late: the real-step integral keeps
    # the mismatch between the time-weighted and the sample mean; the thesis's
    # constant-dt sum ends at zero whatever the data.
    rng = np.random.default_rng(5)
    t = jittered_time(6000, rng)
    steps = np.diff(t, append=t[-1] + 0.051)
    rate = 0.04 + 0.3 * (steps - 0.051) + 0.01 * rng.standard_normal(t.size)
    real = cumulative_angle(rate, t)
    thesis = cumulative_angle_constant_dt(rate, 0.05)
    assert abs(thesis[-1]) < 1e-10
    assert abs(real[-1]) > 1e-3
    assert real[-1] == pytest.approx(np.trapezoid(rate, t) - rate.mean() * (t[-1] - t[0]), rel=1e-9)


@FAST
@given(values_strategy)
def test_final_angle_is_the_trapezoid_of_the_centred_rate(rate):
    t = np.cumsum(np.linspace(0.03, 0.07, rate.size))
    final = cumulative_angle(rate, t)[-1]
    assert final == pytest.approx(np.trapezoid(rate - rate.mean(), t), rel=1e-9, abs=1e-9)
    assert cumulative_angle(rate, t)[0] == 0.0


def test_cumulative_angle_errors():
    with pytest.raises(ImucharError, match="backwards"):
        cumulative_angle([1.0, 2.0, 3.0], [0.0, 2.0, 1.0])
    with pytest.raises(ImucharError, match="3 samples but the data has 2"):
        cumulative_angle([1.0, 2.0], [0.0, 1.0, 2.0])
    with pytest.raises(ImucharError, match="NaN"):
        cumulative_angle([1.0, np.nan], [0.0, 1.0])
    with pytest.raises(ImucharError, match="positive"):
        cumulative_angle_constant_dt([1.0, 2.0], 0.0)


# ---------------------------------------------------------------- effective sample size


def test_effective_sample_size_of_white_and_ar1_noise():
    rng = np.random.default_rng(6)
    n = 20_000
    white = rng.standard_normal(n)
    assert effective_sample_size(white, method="ar1") == pytest.approx(n, rel=0.05)
    assert effective_sample_size(white) == pytest.approx(n, rel=0.5)
    correlated = ar1(n, 0.8, 1.0, rng)
    expected = n * 0.2 / 1.8
    assert effective_sample_size(correlated, method="ar1") == pytest.approx(expected, rel=0.15)
    assert effective_sample_size(correlated, method="batch") == pytest.approx(expected, rel=0.5)
    assert effective_sample_size(np.ones(50)) == 50.0
    assert effective_sample_size([1.0, 2.0]) == 2.0


def test_standard_error_from_n_eff_is_calibrated():
    # z = mean/sem over many AR(1) records should have unit spread; std/√n would give ~3.
    rng = np.random.default_rng(7)
    z = []
    for _ in range(300):
        x = ar1(2000, 0.8, 1.0, rng)
        z.append(x.mean() / (np.std(x, ddof=1) / np.sqrt(effective_sample_size(x))))
    assert 0.75 < np.std(z) < 1.15


@FAST
@given(arrays(np.float64, st.integers(3, 400), elements=st.floats(-10, 10, allow_nan=False)))
def test_effective_sample_size_is_bounded(x):
    for method in ("min", "ar1", "batch"):
        assert 1.0 <= effective_sample_size(x, method=method) <= x.size


def test_effective_sample_size_rejects_unknown_method():
    with pytest.raises(ImucharError, match="method='bogus'"):
        effective_sample_size(np.ones(10), method="bogus")


# ---------------------------------------------------------------- per-segment statistics


def test_segment_statistics_table():
    rng = np.random.default_rng(8)
    t = jittered_time(4000, rng)
    frame = pd.DataFrame(
        {"gyro_x": 0.03 + 0.01 * rng.standard_normal(4000), "accel_x": 9.8 + rng.standard_normal(4000)}
    )
    segments = [Segment(10.0, 60.0, "run 1", "excitation"), Segment(100.0, 150.0, "quiescent 1", "quiescent")]
    table = segment_statistics(frame, t, segments)
    assert list(table.columns) == list(STAT_COLUMNS)
    assert len(table) == 4
    row = table[(table.segment == "run 1") & (table.channel == "gyro_x")].iloc[0]
    inside = (t >= 10.0) & (t <= 60.0)
    x = frame.gyro_x.to_numpy()[inside]
    assert row.n == inside.sum()
    assert row["mean"] == pytest.approx(x.mean()) and row["std"] == pytest.approx(np.std(x, ddof=1))
    assert row.rms == pytest.approx(np.sqrt(np.mean(x**2)))
    assert row["sem"] == pytest.approx(row["std"] / np.sqrt(row.n_eff))
    assert row.final_angle_deg == pytest.approx(cumulative_angle(x, t[inside])[-1])
    assert row.duration_s == 50.0 and row.kind == "excitation"
    assert table[table.channel == "accel_x"].final_angle_deg.isna().all()


def test_segment_statistics_errors():
    frame = pd.DataFrame({"gyro_x": np.zeros(10)})
    t = np.arange(10.0)
    with pytest.raises(ImucharError, match="holds 1 sample"):
        segment_statistics(frame, t, [Segment(3.0, 3.5, "tiny", "excitation")])
    with pytest.raises(ImucharError, match="DataFrame"):
        segment_statistics(np.zeros(10), t, [])
    with pytest.raises(ImucharError, match="angle_columns"):
        segment_statistics(frame, t, [], angle_columns=["gyro_y"])
    with pytest.raises(ImucharError, match="non-numeric"):
        segment_statistics(pd.DataFrame({"gyro_x": ["a"] * 10}), t, [])


# ---------------------------------------------------------------- sensitivity


def _run_statistics(levels, sensitivity, rng, n=6000, bias=0.035, noise=0.012, phi=0.6):
    means, stds, neffs = [], [], []
    for level in levels:
        x = bias + sensitivity * level + ar1(n, phi, noise, rng)
        means.append(x.mean())
        stds.append(np.std(x, ddof=1))
        neffs.append(effective_sample_size(x))
    return np.array(means), np.array(stds), np.array(neffs)


def test_known_sensitivity_is_recovered_within_its_interval():
    rng = np.random.default_rng(9)
    levels = [0.125, 0.25, 0.5]
    means, stds, neffs = _run_statistics([0.0] + levels, 0.02, rng)
    result = vibration_sensitivity(levels, means[1:], stds[1:], neffs[1:],
                                   baseline={"mean": means[0], "std": stds[0], "n_eff": neffs[0]})
    low, high = result.bias.slope_ci95
    assert low < 0.02 < high
    assert result.verdict == "distinguishable from zero"
    assert result.slope_deg_s_per_grms == pytest.approx(0.02, abs=3 * result.slope_se_deg_s_per_grms)
    assert result.levels_grms == (0.0, 0.125, 0.25, 0.5)
    assert result.bias_change_deg_s[2] == pytest.approx(means[3] - means[0])
    assert result.noise.verdict == "not distinguishable from zero"


def test_zero_sensitivity_is_not_distinguishable():
    # (one seed; the false-alarm rate itself is checked below)
    rng = np.random.default_rng(20)
    levels = [0.67, 0.48, 0.21]
    means, stds, neffs = _run_statistics(levels, 0.0, rng)
    result = vibration_sensitivity(levels, means, stds, neffs)
    assert result.verdict == "not distinguishable from zero"
    assert result.bias.slope_ci95[0] < 0.0 < result.bias.slope_ci95[1]
    assert result.bias_change_deg_s is None


def test_interval_coverage_and_false_alarm_rate():
    # Draw per-run means straight from their stated errors: the 95 % interval
    # must cover the true slope about 95 % of the time, and a zero slope must
    # rarely be called distinguishable (|slope| > 2 se has a ~5 % rate).
    rng = np.random.default_rng(11)
    levels = np.array([0.0, 0.125, 0.25, 0.5])
    sem = np.array([2e-4, 3e-4, 3e-4, 4e-4])
    stds, neffs = sem * 50.0, np.full(4, 2500.0)
    covered = alarms = 0
    trials = 400
    for _ in range(trials):
        means = 0.03 + 0.01 * levels + sem * rng.standard_normal(4)
        fit = vibration_sensitivity(levels, means, stds, neffs).bias
        covered += fit.slope_ci95[0] <= 0.01 <= fit.slope_ci95[1]
        null = vibration_sensitivity(levels, 0.03 + sem * rng.standard_normal(4), stds, neffs).bias
        alarms += null.verdict == "distinguishable from zero"
    assert 0.92 <= covered / trials <= 1.0
    assert alarms / trials <= 0.08


def test_noise_growing_with_level_is_detected():
    levels = np.array([0.125, 0.25, 0.5])
    stds = 0.012 + 0.01 * levels
    result = vibration_sensitivity(levels, np.full(3, 0.03), stds, np.full(3, 3000.0),
                                   baseline=(0.03, 0.012, 3000.0))
    assert result.noise.verdict == "distinguishable from zero"
    assert result.noise.slope == pytest.approx(0.01, rel=1e-6)
    assert result.verdict == "not distinguishable from zero"


def test_sensitivity_to_dict_is_plain_json():
    result = vibration_sensitivity([0.1, 0.2, 0.4], [0.03, 0.031, 0.0305], [0.01] * 3, [1000] * 3,
                                   baseline=(0.03, 0.01, 1000))
    record = result.to_dict()
    assert plain(record)
    assert json.loads(json.dumps(record)) == record


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        (([0.1, 0.2], [1.0], [1.0], [10.0]), {}, "2, 1, 1 and 1 values"),
        (([0.1], [1.0], [1.0], [10.0]), {}, "two distinct levels"),
        (([0.1, 0.2], [1.0, 1.0], [0.0, 1.0], [10.0, 10.0]), {}, "zero uncertainty"),
        (([0.1, 0.2], [1.0, 1.0], [1.0, 1.0], [0.0, 10.0]), {}, "n_eff >= 1"),
        (([0.1, 0.2], [1.0, 1.0], [1.0, 1.0], [5.0, 10.0]), {"baseline": {"mean": 1.0}}, "lacks key"),
        (([0.1, 0.2], [1.0, 1.0], [1.0, 1.0], [5.0, 10.0]), {"baseline": (1.0, 2.0)}, "has 2 values"),
    ],
)
def test_sensitivity_errors(args, kwargs, message):
    with pytest.raises(ImucharError, match=message):
        vibration_sensitivity(*args, **kwargs)


# ---------------------------------------------------------------- figures


@pytest.fixture(scope="module")
def plotting():
    from imuchar_helpers.plotting import vibration as plots

    return plots


def test_psd_figure_draws_nyquist_and_warns_about_the_band(tmp_path):
    from imuchar_helpers.plotting import vibration_spectra as spectra

    rng = np.random.default_rng(12)
    psd = welch_psd(0.012 * rng.standard_normal(6000), 19.6, unit="deg/s")
    fig = spectra.plot_psd_by_test({"epson": {"1/8 g_rms": psd}}, nyquist_hz=9.8, excitation_band_hz=(2, 2000))
    ax = fig.axes[0]
    texts = " ".join(t.get_text() for t in ax.texts)
    assert "Nyquist 9.8 Hz" in texts and "No IMU data above 9.8 Hz" in texts
    assert ax.get_ylabel() == "PSD ((deg/s)²/Hz)" and ax.get_xscale() == "log"
    assert any(np.allclose(line.get_xdata(), 9.8) for line in ax.lines)
    fig.savefig(tmp_path / "psd.png")
    inside = spectra.plot_psd_by_test({"a": {"b": psd}}, nyquist_hz=9.8, excitation_band_hz=(0.5, 5))
    assert "No IMU data" not in " ".join(t.get_text() for t in inside.axes[0].texts)
    matplotlib.pyplot.close("all")


@pytest.mark.slow
def test_time_series_figures_render(plotting, tmp_path):
    rng = np.random.default_rng(13)
    t = jittered_time(3000, rng)
    frame = pd.DataFrame({axis: 0.01 * rng.standard_normal(3000) for axis in "xyz"})
    runs = {"1/8 g_rms": {"epson": (t, frame), "sbg": (t, 4 * frame)}}
    raw = plotting.plot_raw_by_test(runs, unit="deg/s", quiescent={"epson": (t, frame)})
    assert len(raw.axes) == 6 and raw.axes[0].get_ylabel() == "x (deg/s)"
    angles = {"1/8 g_rms": {"epson x": (t, cumulative_angle(frame.x, t)),
                            "epson x thesis": (t, cumulative_angle_constant_dt(frame.x))}}
    ca = plotting.plot_cumulative_angle(angles, dashed=["epson x thesis"])
    assert ca.axes[0].get_ylabel() == "angle (deg)" and ca.axes[0].lines[1].get_linestyle() == "--"
    for name, fig in {"raw": raw, "ca": ca}.items():
        fig.savefig(tmp_path / f"{name}.png")
    with pytest.raises(ImucharError, match="no device has a column 'x'"):
        plotting.plot_raw_by_test({"r": {"epson": (t, frame.rename(columns={"x": "gx"}))}}, unit="deg/s",
                                  axes=["x", "y"])
    # a device with fewer axes is left out of the rows it lacks; the rows are every axis any device has
    mixed = plotting.plot_raw_by_test({"r": {"a": (t, frame[["x"]]), "b": (t, frame[["x", "z"]])}}, unit="deg/s")
    assert [ax.get_ylabel() for ax in mixed.axes] == ["x (deg/s)", "z (deg/s)"]
    assert (len(mixed.axes[0].collections + mixed.axes[0].lines) == 2
            and len(mixed.axes[1].collections + mixed.axes[1].lines) == 1)
    matplotlib.pyplot.close("all")


def test_segments_figure_render(plotting, tmp_path):
    from imuchar_helpers.analysis.segmentation import find_segments

    rng = np.random.default_rng(14)
    t = jittered_time(12_000, rng)
    accel = 0.01 * rng.standard_normal(t.size)
    accel[(t > 200) & (t < 400)] *= 6
    result = find_segments(accel, t, levels=["1/2 g_rms"])
    fig = plotting.plot_segments(t, accel, result, unit="m/s²")
    top, bottom = fig.axes
    assert "1/2 g_rms" in " ".join(x.get_text() for x in top.texts)
    assert top.get_ylabel() == "acceleration (m/s²)" and bottom.get_yscale() == "log"
    assert any(np.allclose(line.get_ydata(), result.threshold) for line in bottom.lines)
    fig.savefig(tmp_path / "segments.png")
    matplotlib.pyplot.close("all")
