"""Periodic lines: found in the spectrum, their Allan variance, and the noise model that carries them.

A real ADIS16405 on its bench sees a line near 0.55 Hz on every accelerometer axis; the model without it bent its
white, flicker and Gauss-Markov terms to follow the line's hump and left the curve by 27–49 %. The real record is
read from ``../shared/data`` (skipped where absent).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.analysis.noise_limits import BAND_TOLERANCE
from imuchar_helpers.analysis.noise_model import fit_selected_model, overbound
from imuchar_helpers.analysis.noise_shapes import line_shape
from imuchar_helpers.analysis.periodic_lines import find_periodic_lines
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.metrics import NoiseModelMetric

from conftest import read_adis16405

FS = 100.0
DEG_H = 1.0 / 3600.0


def _record(hours: float, *, N: float, B: float, amplitude: float = 0.0, freq: float = 0.55, seed: int = 0):
    rng = np.random.default_rng([20261222, seed])
    n = int(hours * 3600 * FS)
    rate = white_noise(n, FS, N, rng=rng) + flicker_noise(n, FS, B, rng=rng)
    if amplitude:
        t = np.arange(n) / FS
        rate += amplitude * np.sin(2 * np.pi * freq * t + rng.uniform(0, 2 * np.pi))
    return rate


def test_line_shape_is_the_overlapping_allan_variance_of_a_sampled_sinusoid():
    """σ²_A of a pure sinusoid, measured by the overlapping estimator, against 2P sin⁴(πfτ)/(m sin(πfτ0))²."""
    freq, amplitude = 0.537, 0.02
    t = np.arange(400_000) / FS
    result = allan_deviation(amplitude * np.sin(2 * np.pi * freq * t + 0.3), FS, taus=[0.05, 0.3, 0.7, 1.2, 2.5])
    expected = 0.5 * amplitude**2 * line_shape(result.tau_s, freq, 1.0 / FS)
    np.testing.assert_allclose(result.avar, expected, rtol=0.02)


def test_line_shape_tends_to_ieee_952s_continuous_form():
    tau, freq = np.array([0.5, 1.0, 3.0]), 0.01  # f ≪ 1/τ0: the sampled form is the continuous one
    continuous = 2.0 * np.sin(np.pi * freq * tau) ** 4 / (np.pi * freq * tau) ** 2
    np.testing.assert_allclose(line_shape(tau, freq, 1e-3), continuous, rtol=1e-4)


def test_a_line_is_found_with_its_frequency_and_amplitude():
    rate = _record(1.0, N=0.004, B=0.002, amplitude=0.008, freq=0.54)
    lines = find_periodic_lines(rate, FS)
    assert len(lines) >= 1
    line = lines[0]
    assert line.freq_hz == pytest.approx(0.54, abs=0.003)
    assert line.amplitude == pytest.approx(0.008, rel=0.1)
    assert line.ratio > 10 and line.p_value < 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_no_line_is_found_in_noise_alone(seed):
    """White and flicker noise, 1 h at 100 Hz: the family-wise false-alarm level is 1e-3, so none in four."""
    assert find_periodic_lines(_record(1.0, N=0.004, B=0.002, seed=seed), FS) == ()


def test_a_short_or_constant_record_has_no_line():
    assert find_periodic_lines(np.random.default_rng(1).standard_normal(1000), FS) == ()
    assert find_periodic_lines(np.zeros(100_000), FS) == ()
    with pytest.raises(ImucharError, match="one channel"):
        find_periodic_lines(np.zeros((10, 2)), FS)


@pytest.mark.slow
def test_the_model_carries_the_line_and_reads_the_noise_without_it():
    """White + flicker + a line (1 h): with the line the model follows the curve and N, B are the truth's; the line's
    amplitude comes back; without it the hump is read as noise terms and the model leaves the band.
    """
    N, B, amplitude = 0.004, 0.002, 0.008
    rate = _record(1.0, N=N, B=B, amplitude=amplitude, freq=0.54, seed=5)
    result = allan_deviation(rate, FS, taus="dense", noise_model="auto")
    lines = find_periodic_lines(rate, FS)
    model = fit_selected_model(result, fs=FS, rate_unit="m/s²", lines=lines)
    assert model.terms["N"].value == pytest.approx(N, rel=0.05)
    assert model.terms["B"].value == pytest.approx(B, rel=0.25)
    assert model.lines and model.lines[0].freq_hz == pytest.approx(0.54, abs=0.003)
    assert model.lines[0].lower <= amplitude * 1.05 and model.lines[0].upper >= amplitude * 0.95
    assert model.lines[0].value == pytest.approx(amplitude, rel=0.1)
    assert model.trust.band_misfit <= BAND_TOLERANCE, model.trust
    plain = fit_selected_model(result, fs=FS, rate_unit="m/s²")
    assert plain.trust.band_misfit > model.trust.band_misfit
    # The drawn model adds the line's own curve; the overbound keeps the line as fitted and bounds the curve.
    assert "SIN1" in model.components(result.tau_s)
    bound = overbound(result, model)
    assert bound.lines == model.lines
    low, high = model.tau_range_s
    inside = (result.tau_s >= low) & (result.tau_s <= high)
    assert np.all(bound.adev(result.tau_s[inside]) >= result.upper[inside] * (1 - 1e-6))
    assert bound.terms["N"].value <= 1.5 * model.terms["N"].value
    # metrics.json carries the lines, and reads them back.
    record = NoiseModelMetric.from_json(model.to_metrics())
    assert record.periodic_lines[0].freq_hz == pytest.approx(model.lines[0].freq_hz)
    assert record.periodic_lines[0].amplitude == pytest.approx(model.lines[0].value)


def test_a_line_outside_the_band_is_refused():
    result = allan_deviation(_record(0.2, N=0.004, B=0.002), FS, taus="dense", noise_model="auto")
    with pytest.raises(ImucharError, match="fs/2"):
        fit_selected_model(result, fs=FS, lines=[60.0])
    with pytest.raises(ImucharError, match="Hz"):
        fit_selected_model(result, fs=FS, lines=["fast"])


@pytest.fixture(scope="module")
def adis_accel():
    return read_adis16405(3, (4,)) * 9.80665  # g to m/s²


@pytest.mark.shared
def test_real_adis16405_accelerometer_line(adis_accel):
    """Unit 3's accelerometer x, its first 1.5 h: the line near 0.54 Hz is found, and the model that carries it
    stays within 25 % of the band (without it, on the whole record, the model left the band by 43 %).
    """
    rate = adis_accel[: int(1.5 * 3600 * FS), 0]
    lines = find_periodic_lines(rate, FS)
    assert lines and lines[0].freq_hz == pytest.approx(0.54, abs=0.01)
    assert 0.003 < lines[0].amplitude < 0.015  # m/s², 0.3–1.5 mg
    result = allan_deviation(rate, FS, taus="dense", noise_model="auto")
    model = fit_selected_model(result, fs=FS, rate_unit="m/s²", lines=lines)
    assert model.trust.band_misfit <= BAND_TOLERANCE, model.trust
    assert model.lines[0].value == pytest.approx(lines[0].amplitude, rel=0.2)
    assert math.isfinite(overbound(result, model).tightness)
