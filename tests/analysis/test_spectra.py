"""Tests of imuchar_helpers.analysis.spectra: analytic sines and white noise, scipy as oracle, Parseval."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import signal

from imuchar_helpers.analysis.noise import white_noise
from imuchar_helpers.analysis.spectra import (
    PsdResult,
    default_nperseg,
    grms,
    nyquist_hz,
    peak_frequencies,
    psd_unit,
    welch_psd,
)
from imuchar_helpers.errors import ImucharError

FAST = settings(max_examples=40, deadline=None)
finite_signal = arrays(
    np.float64,
    st.integers(8, 400),
    elements=st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False),
)


def sine(freq_hz, amplitude, fs, n, phase=0.3):
    t = np.arange(n) / fs
    return amplitude * np.sin(2 * np.pi * freq_hz * t + phase)


# ---------------------------------------------------------------- analytic cases


def test_pure_sine_peak_and_grms():
    fs, amplitude, f0 = 200.0, 2.0, 12.5
    psd = welch_psd(sine(f0, amplitude, fs, 20_000), fs, unit="g")
    peaks = peak_frequencies(psd, n=3)
    assert abs(peaks[0].freq_hz - f0) < 0.05 * psd.resolution_hz
    # Hann Welch: Σ PSD·Δf = Σ(x·w)²/Σw² per segment, which is A²/2 up to the
    # oscillating term of a sine over ≥ 30 cycles per segment (< 0.1 %).
    assert grms(psd) == pytest.approx(amplitude / np.sqrt(2), rel=2e-3)
    # the Hann main lobe is ±2 bins wide; side lobes hold < 0.1 % of the power
    band = 3 * psd.resolution_hz
    assert grms(psd, fmin=f0 - band, fmax=f0 + band) == pytest.approx(amplitude / np.sqrt(2), rel=2e-3)
    assert psd.unit == "g²/Hz" and psd.signal_unit == "g"


def test_off_bin_sine_frequency_is_interpolated():
    fs = 100.0
    psd = welch_psd(sine(7.3771, 1.0, fs, 8192), fs, nperseg=1024)
    peak = peak_frequencies(psd, n=1)[0]
    assert abs(peak.bin_freq_hz - 7.3771) > 0.1 * psd.resolution_hz  # the bin alone is off
    assert abs(peak.freq_hz - 7.3771) < 0.05 * psd.resolution_hz


def test_white_noise_density_level():
    fs, density = 20.0, 0.01  # N in unit/√s; std = N·√fs
    x = white_noise(2**16, fs, density, rng=np.random.default_rng(1))
    psd = welch_psd(x, fs, nperseg=256)
    # one-sided PSD of white noise of variance N²·fs is 2·N²; ~500 averages
    # over 128 bins make the band mean good to well under 1 %
    assert np.mean(psd.psd[1:-1]) == pytest.approx(2 * density**2, rel=0.02)


def test_welch_on_white_noise_integrates_to_variance():
    x = np.random.default_rng(2).standard_normal(2**14)
    psd = welch_psd(x, 100.0, nperseg=1024)
    # Welch only matches the variance in expectation: with ~31 overlapping
    # Hann segments the integrated power has a relative std of ~1.5 %, so 8 % is > 5σ.
    assert grms(psd) ** 2 == pytest.approx(np.var(x), rel=0.08)


def test_harmonic_series_is_found():
    fs, n = 1000.0, 20_000
    x = sum(sine(5.0 * k, 1.0 / k**2, fs, n, phase=k) for k in range(1, 5))
    psd = welch_psd(x, fs, nperseg=4096)
    found = sorted(p.freq_hz for p in peak_frequencies(psd, n=4, fmax=100))
    assert np.allclose(found, [5, 10, 15, 20], atol=0.02)
    strongest = peak_frequencies(psd, n=1)[0]
    assert strongest.freq_hz == pytest.approx(5.0, abs=0.02)


# ---------------------------------------------------------------- outside reference: scipy


def test_matches_scipy_welch():
    x = np.random.default_rng(3).standard_normal(5000)
    psd = welch_psd(x, 50.0, nperseg=512, window="hamming", detrend="linear")
    freq, ref = signal.welch(x, fs=50.0, nperseg=512, window="hamming", detrend="linear")
    np.testing.assert_array_equal(psd.freq_hz, freq)
    np.testing.assert_allclose(psd.psd, ref, rtol=1e-12)


def test_dataframe_columns_and_channel_pick():
    rng = np.random.default_rng(4)
    frame = pd.DataFrame({"a": rng.standard_normal(3000), "b": 3 * rng.standard_normal(3000)})
    psd = welch_psd(frame, 20.0, unit="deg/s")
    assert psd.psd.shape == (psd.freq_hz.size, 2)
    assert psd.channels == ("a", "b")
    alone = welch_psd(frame["b"], 20.0, unit="deg/s")
    np.testing.assert_allclose(psd.channel("b").psd, alone.psd, rtol=1e-12)
    np.testing.assert_allclose(grms(psd), [grms(psd.channel(0)), grms(psd.channel(1))])
    assert psd.unit == "(deg/s)²/Hz"
    with pytest.raises(ImucharError, match="no channel 'c'"):
        psd.channel("c")


# ---------------------------------------------------------------- properties


@FAST
@given(finite_signal)
def test_parseval_is_exact_for_the_boxcar_periodogram(x):
    psd = welch_psd(x, 10.0, nperseg=x.size, window="boxcar", detrend="constant")
    assert grms(psd) ** 2 == pytest.approx(np.var(x), rel=1e-9, abs=1e-9 * (1 + np.mean(x**2)))
    raw = welch_psd(x, 10.0, nperseg=x.size, window="boxcar", detrend=False)
    assert grms(raw) ** 2 == pytest.approx(np.mean(x**2), rel=1e-9, abs=1e-12)


@FAST
@given(finite_signal)
def test_single_hann_segment_integrates_to_weighted_variance(x):
    # With one segment the identity Σ PSD·Δf = Σ((x - x̄)·w)²/Σw² holds exactly.
    window = signal.get_window("hann", x.size)
    centred = x - x.mean()
    expected = np.sum((centred * window) ** 2) / np.sum(window**2)
    psd = welch_psd(x, 3.0, nperseg=x.size, window="hann")
    assert grms(psd) ** 2 == pytest.approx(expected, rel=1e-9, abs=1e-9 * (1 + np.mean(x**2)))


@FAST
@given(finite_signal, st.floats(-50, 50).filter(lambda a: abs(a) > 1e-3))
def test_scaling_the_signal_scales_the_psd_by_its_square(x, gain):
    base = welch_psd(x, 5.0)
    scaled = welch_psd(gain * x, 5.0)
    np.testing.assert_allclose(scaled.psd, gain**2 * base.psd, rtol=1e-9, atol=1e-12 * gain**2 * (1 + base.psd.max()))


# ---------------------------------------------------------------- small API points and errors


def test_units_and_nyquist():
    assert psd_unit("g") == "g²/Hz"
    assert psd_unit("deg/s") == "(deg/s)²/Hz"
    assert psd_unit("m/s²") == "(m/s²)²/Hz"
    assert psd_unit("") == "1/Hz"
    given_density = welch_psd(np.arange(100.0), 1.0, unit="(deg/s)²/Hz")
    assert given_density.unit == "(deg/s)²/Hz" and given_density.signal_unit == "deg/s"
    assert nyquist_hz(20.0) == 10.0
    assert welch_psd(np.ones(300), 20.0).nyquist_hz == 10.0
    assert default_nperseg(100) == 100 and default_nperseg(12_375) == 1024 and default_nperseg(2000) == 256


def test_peak_to_dict_is_plain_json():
    psd = welch_psd(sine(3.0, 1.0, 50.0, 5000), 50.0)
    record = peak_frequencies(psd, n=1)[0].to_dict()
    assert json.loads(json.dumps(record)) == record
    assert all(type(v) is float for v in record.values())


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: welch_psd([1.0, np.nan, 2.0], 10.0), "NaN"),
        (lambda: welch_psd([1.0], 10.0), "at least 2"),
        (lambda: welch_psd(np.ones(100), -1.0), "positive"),
        (lambda: welch_psd(np.ones(100), "fast"), "not a number"),
        (lambda: welch_psd(np.ones(100), 10.0, nperseg=500), "nperseg=500"),
        (lambda: welch_psd(np.ones((4, 4, 4)), 10.0), "3 dimensions"),
        (lambda: welch_psd(np.ones(100), 10.0, window="nonsense"), "scipy rejected"),
        (lambda: nyquist_hz(0.0), "positive"),
    ],
)
def test_bad_input_raises_one_line_error(call, message):
    with pytest.raises(ImucharError, match=message) as info:
        call()
    assert "\n" not in str(info.value)


def test_band_errors():
    psd = welch_psd(np.random.default_rng(5).standard_normal(1000), 20.0)
    with pytest.raises(ImucharError, match="not below"):
        grms(psd, fmin=5.0, fmax=2.0)
    with pytest.raises(ImucharError, match="no frequency bin"):
        grms(psd, fmin=50.0, fmax=60.0)
    assert grms(psd, fmin=0.0, fmax=10.0) == pytest.approx(grms(psd))
    assert grms(psd, fmax=5.0) < grms(psd)
    two = welch_psd(np.ones((100, 2)) + np.arange(100)[:, None] % 3, 10.0)
    with pytest.raises(ImucharError, match="several channels"):
        peak_frequencies(two)
    with pytest.raises(ImucharError, match="n=0"):
        peak_frequencies(psd, n=0)
    assert isinstance(two, PsdResult)
