"""Tests of imuchar_helpers.analysis.allan and imuchar_helpers.plotting.allan.

Three ways: analytic cases (white noise, random walk, a linear ramp), outside
references (NIST SP 1065 test sets, allantools as an oracle, a real phone
recording) and hypothesis properties (scale/offset invariance, 2-D = per column).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import allantools
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imuchar_helpers.analysis.allan import (
    AllanResult,
    allan_deviation,
    averaging_factors,
    chi2_bounds,
    kernels,
    uniform_rate,
)
from imuchar_helpers.errors import ImucharError, ImucharWarning

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
NBS14 = SHARED / "nbs14_1000pt"
ENGINES = ["numpy"] + (["numba"] if kernels.HAS_NUMBA else [])


def _relative(a, b):
    return np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0))


def _nbs14_frequency() -> np.ndarray:
    """NIST SP 1065's 1000-point frequency set (τ0 = 1 s), made here from its published recipe (pp. 107–108):
    n0 = 1234567890, n(i+1) = 16807·n(i) mod 2147483647, y(i) = n(i)/2147483647, i = 0..999.
    """
    values, n = np.empty(1000), 1234567890
    for i in range(values.size):
        values[i] = n / 2147483647
        n = 16807 * n % 2147483647
    return values


#: NIST SP 1065 p. 108 (also W. Riley's 1000-point test-suite table): deviations at τ = 1, 10, 100 s.
NBS14_PUBLISHED = {
    "adev": [2.922319e-01, 9.965736e-02, 3.897804e-02],
    "oadev": [2.922319e-01, 9.159953e-02, 3.241343e-02],
}
#: The 10-point set's 9 frequency values (τ0 = 1 s) and its published ADEV/OADEV at τ = 1, 2 s.
NBS14_10PT_FREQUENCY = [892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0]
NBS14_10PT_PUBLISHED = {"adev": [91.22945, 115.8082], "oadev": [91.22945, 85.95287]}


def _shared_file(name: str) -> Path:
    path = NBS14 / name
    if not path.exists():
        pytest.skip(f"{path} not available (the cross-check with the shared copy)")
    return path


def _nbs14_reference(statistic: str) -> np.ndarray:
    """A row of the shared reference table (the cross-check of the values typed above)."""
    path = _shared_file("nbs14_1000pt_reference_devs.csv")
    for line in path.read_text().splitlines():
        if line.startswith(statistic + ","):
            return np.array([float(v) for v in line.split(",")[1:4]])
    raise AssertionError(f"{statistic} not in {path}")


def test_nbs14_generated_set_matches_the_shared_copy_and_its_reference_table():
    shared = np.loadtxt(_shared_file("nbs14_1000pt_frequency.txt"), comments="#")
    np.testing.assert_array_equal(_nbs14_frequency(), shared)
    for statistic, values in NBS14_PUBLISHED.items():
        np.testing.assert_array_equal(_nbs14_reference(statistic), values)
    line = next(li for li in _shared_file("nbs14_10pt_reference.csv").read_text().splitlines()
                if li.startswith("# frequency data"))
    assert [float(v) for v in line.split(":", 1)[1].split()] == NBS14_10PT_FREQUENCY


# --------------------------------------------------------------------------- outside references


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.slow
def test_nbs14_1000pt_overlapping_matches_published(engine):
    """NIST SP 1065 p. 108: OADEV 2.922319e-01 / 9.159953e-02 / 3.241343e-02 at τ = 1, 10, 100 s."""
    result = allan_deviation(_nbs14_frequency(), 1.0, taus=[1, 10, 100], engine=engine)
    np.testing.assert_array_equal(result.tau_s, [1.0, 10.0, 100.0])
    assert _relative(result.adev, NBS14_PUBLISHED["oadev"]) < 1e-6


@pytest.mark.parametrize("engine", ENGINES)
def test_nbs14_1000pt_non_overlapping_matches_published(engine):
    """NIST SP 1065 p. 108: ADEV 2.922319e-01 / 9.965736e-02 / 3.897804e-02 at τ = 1, 10, 100 s."""
    result = allan_deviation(_nbs14_frequency(), 1.0, taus=[1, 10, 100], overlapping=False, engine=engine)
    assert _relative(result.adev, NBS14_PUBLISHED["adev"]) < 1e-6
    np.testing.assert_array_equal(result.n_terms, [999, 99, 9])


def test_nbs14_10pt_frequency_set():
    """The 10-point set's 9 frequency values: ADEV 91.22945 / 115.8082, OADEV 91.22945 / 85.95287 at τ = 1, 2 s."""
    frequency = np.array(NBS14_10PT_FREQUENCY)
    overlapping = allan_deviation(frequency, 1.0, taus=[1, 2])
    plain = allan_deviation(frequency, 1.0, taus=[1, 2], overlapping=False)
    assert _relative(overlapping.adev, NBS14_10PT_PUBLISHED["oadev"]) < 1e-6
    assert _relative(plain.adev, NBS14_10PT_PUBLISHED["adev"]) < 1e-6


def test_confidence_bounds_match_allantools_greenhall():
    """Bounds = allantools.confidence_interval(dev, edf_greenhall(α=0, d=2, m, N+1, overlapping)) at 1e-12."""
    frequency = _nbs14_frequency()
    result = allan_deviation(frequency, 1.0, taus="octave", confidence=0.9)
    for j, m in enumerate(result.m):
        edf = allantools.edf_greenhall(alpha=0, d=2, m=int(m), N=frequency.size + 1, overlapping=True)
        lo, hi = allantools.confidence_interval(result.adev[j], edf, ci=0.9)
        assert result.edf[j] == pytest.approx(edf, rel=1e-12)
        assert result.lower[j] == pytest.approx(lo, rel=1e-12)
        assert result.upper[j] == pytest.approx(hi, rel=1e-12)


@pytest.mark.parametrize("n", [3, 4, 5, 17, 100, 1001, 4097, 30001])
@pytest.mark.parametrize("grid", ["octave", "decade"])
def test_matches_allantools_grid_and_values(n, grid):
    """Same τ list, same number of terms, and OADEV within 1e-9 of allantools.oadev for several lengths."""
    rate = np.random.default_rng(n).normal(0.3, 0.01, n)
    result = allan_deviation(rate, 20.0, taus=grid)
    tau, adev, _, n_terms = allantools.oadev(rate, rate=20.0, data_type="freq", taus=grid)
    np.testing.assert_array_equal(result.tau_s, tau)
    np.testing.assert_array_equal(result.n_terms, n_terms)
    assert _relative(result.adev, adev) < 1e-9


@pytest.mark.parametrize("engine", ENGINES)
def test_two_dimensional_matches_allantools_per_column(engine):
    rng = np.random.default_rng(7)
    rate = np.column_stack([rng.standard_normal(5000), np.cumsum(rng.standard_normal(5000)),
                            rng.standard_normal(5000) + 9.8])
    result = allan_deviation(rate, 10.0, taus="dense", engine=engine)
    assert result.adev.shape == (result.tau_s.size, 3) == result.edf.shape
    for column in range(3):
        _, adev, _, _ = allantools.oadev(rate[:, column], rate=10.0, data_type="freq", taus=result.tau_s)
        assert _relative(result.adev[:, column], adev) < 1e-9


def test_engines_agree_on_all_kernel_branches():
    """Tiny blocks force the numpy kernel's 'near' and 'far' branches and partial rows; numba must agree."""
    rate = np.random.default_rng(3).standard_normal(2000)
    numpy_result = allan_deviation(rate, 1.0, taus="dense", engine="numpy", block_samples=64)
    default_blocks = allan_deviation(rate, 1.0, taus="dense", engine="numpy")
    assert _relative(numpy_result.adev, default_blocks.adev) < 1e-12
    for engine in ENGINES:
        other = allan_deviation(rate, 1.0, taus="dense", engine=engine)
        assert _relative(other.adev, numpy_result.adev) < 1e-12


def test_non_overlapping_matches_allantools_adev():
    rate = np.random.default_rng(11).standard_normal(3001)
    result = allan_deviation(rate, 2.0, taus="dense", overlapping=False)
    tau, adev, _, n_terms = allantools.adev(rate, rate=2.0, data_type="freq", taus=result.tau_s)
    np.testing.assert_array_equal(result.tau_s, tau)
    np.testing.assert_array_equal(result.n_terms, n_terms)
    assert _relative(result.adev, adev) < 1e-9
    assert np.all(result.n_terms >= 2)


def test_real_phone_gyro_matches_allantools(samsung_gyro_rad_s):
    """Samsung Galaxy S5 static record (real, 10 Hz, 214,800 samples): agreement with allantools to 1e-9."""
    gyro = samsung_gyro_rad_s
    result = allan_deviation(gyro, 10.0)
    for column in range(3):
        _, adev, _, _ = allantools.oadev(gyro[:, column], rate=10.0, data_type="freq", taus="octave")
        assert _relative(result.adev[:, column], adev) < 1e-9
    # A still phone: σ(τ0) is about the sample std (not exactly: its output is filtered).
    assert 0.2 < result.adev[0, 0] / gyro[:, 0].std() < 2.0


# --------------------------------------------------------------------------- analytic cases


def _loglog_slope(result: AllanResult, low: float, high: float) -> float:
    keep = (result.tau_s >= low) & (result.tau_s <= high)
    return float(np.polyfit(np.log(result.tau_s[keep]), np.log(result.adev[keep]), 1)[0])


def test_white_noise_slope_and_level():
    """White noise of std s at fs: σ(τ) = s/√(fs τ), slope −½; N = s/√fs is read at τ = 1 s."""
    fs, std = 20.0, 0.5
    rate = std * np.random.default_rng(1).standard_normal(400_000)
    result = allan_deviation(rate, fs)
    assert _loglog_slope(result, 0.05, 100.0) == pytest.approx(-0.5, abs=0.02)
    one_second = int(np.flatnonzero(result.tau_s == 0.8)[0])  # octave grid: 0.8 s
    expected = std / math.sqrt(fs * 0.8)
    assert result.lower[one_second] < expected * 1.01 and result.upper[one_second] > expected * 0.99
    assert result.adev[0] == pytest.approx(std, rel=0.01)


def test_random_walk_slope():
    """A random walk of the rate gives σ ∝ τ^+½ (IEEE 952 rate random walk)."""
    rate = np.cumsum(np.random.default_rng(2).standard_normal(200_000)) * 1e-3
    result = allan_deviation(rate, 10.0)
    assert _loglog_slope(result, 1.0, 500.0) == pytest.approx(0.5, abs=0.07)


def test_linear_ramp_is_exact():
    """A rate ramp r = R·t gives σ(τ) = R·τ/√2 exactly (IEEE 952 Table C.1), at every τ."""
    fs, ramp = 5.0, 2.5e-3
    rate = ramp * np.arange(10_000) / fs
    for engine in ENGINES:
        result = allan_deviation(rate, fs, taus="dense", engine=engine)
        assert _relative(result.adev, ramp * result.tau_s / math.sqrt(2.0)) < 1e-9


def test_constant_rate_has_zero_deviation():
    result = allan_deviation(np.full(1000, 3.25), 1.0)
    assert np.all(result.adev == 0.0) and np.all(result.upper == 0.0)


def test_tau_grids():
    n = 100_000
    assert averaging_factors(n, 1.0, "octave").tolist() == [2**k for k in range(16)]
    assert averaging_factors(n, 1.0, "decade").tolist()[:7] == [1, 2, 4, 10, 20, 40, 100]
    dense = averaging_factors(n, 1.0, "dense")
    assert dense[0] == 1 and dense[-1] == (n - 1) // 2 and np.all(np.diff(dense) > 0)
    per_decade = averaging_factors(n, 1.0, 5)
    assert per_decade.size < dense.size
    # explicit τ in seconds: rounded to m, duplicates removed, out-of-range dropped with a warning
    with pytest.warns(ImucharWarning, match="dropped 2"):
        m = averaging_factors(n, 10.0, [0.01, 0.1, 0.12, 1.0, 1e9])
    assert m.tolist() == [1, 10]


def test_largest_tau_keeps_two_terms():
    """m_max satisfies N − 2m ≥ 1 (two second differences), as allantools keeps."""
    for n in (3, 4, 10, 11):
        result = allan_deviation(np.random.default_rng(n).standard_normal(n), 1.0, taus="dense")
        assert result.m[-1] == (n - 1) // 2
        assert result.n_terms[-1] >= 2 and n - 2 * result.m[-1] >= 1


def test_result_helpers_and_immutability():
    rate = np.random.default_rng(5).standard_normal((3000, 2))
    result = allan_deviation(rate, 4.0, confidence=0.95)
    np.testing.assert_allclose(result.avar, result.adev**2)
    assert result.n_channels == 2
    single = result.channel(1)
    assert single.adev.shape == result.tau_s.shape
    np.testing.assert_array_equal(single.adev, result.adev[:, 1])
    frame = result.to_frame(["x", "y"])
    assert list(frame.columns) == ["channel", "tau_s", "adev", "adev_lower", "adev_upper", "n_terms", "edf"]
    assert len(frame) == 2 * result.tau_s.size and set(frame["channel"]) == {"x", "y"}
    with pytest.raises(ValueError):
        result.adev[0, 0] = 1.0
    with pytest.raises(ImucharError, match="channel names"):
        result.to_frame(["x"])
    with pytest.raises(ImucharError, match="2 channels"):
        result.channel(5)


def test_auto_noise_model_gives_wider_bounds_in_random_walk_region():
    """White-noise EDF overstates the confidence where random walk dominates; 'auto' identifies it."""
    rate = np.cumsum(np.random.default_rng(9).standard_normal(100_000))
    white = allan_deviation(rate, 1.0, noise_model="white")
    auto = allan_deviation(rate, 1.0, noise_model="auto")
    middle = (white.tau_s > 10) & (white.tau_s < 5000)
    assert np.all(auto.edf[middle] < white.edf[middle])
    np.testing.assert_array_equal(auto.adev, white.adev)


# --------------------------------------------------------------------------- uniform_rate


def test_uniform_rate_on_a_uniform_grid_is_the_trapezoid_average():
    t = np.arange(101) * 0.05
    rate = np.random.default_rng(0).standard_normal(101)
    resampled, fs = uniform_rate(t, rate)
    assert fs == pytest.approx(20.0)
    np.testing.assert_allclose(resampled, 0.5 * (rate[1:] + rate[:-1]), rtol=1e-9, atol=1e-12)
    index, fs_index = uniform_rate(t, rate, method="index")
    np.testing.assert_array_equal(index, rate)
    assert fs_index == pytest.approx(20.0)


def test_uniform_rate_conserves_the_integrated_angle():
    rng = np.random.default_rng(4)
    t = np.concatenate([[0.0], np.cumsum(np.clip(rng.normal(0.051, 0.012, 5000), 0.01, None))])
    rate = np.column_stack([np.sin(t), 1.0 + 0.0 * t])
    resampled, fs = uniform_rate(t, rate)
    np.testing.assert_allclose(resampled.sum(axis=0) / fs, np.trapezoid(rate, t, axis=0), rtol=1e-9)
    np.testing.assert_allclose(resampled[:, 1], 1.0, rtol=1e-9)


def test_uniform_rate_white_noise_level_at_one_second():
    """Jittered 51 ± 12 ms white noise: resampled σ(1 s) within 3 % of the truth (the low-pass is below 1 s)."""
    rng = np.random.default_rng(8)
    steps = np.clip(rng.normal(0.051, 0.012, 100_000), 0.01, None)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    density = 0.2 / 60
    rate = density / np.sqrt(np.r_[0.051, steps]) * rng.standard_normal(t.size)
    resampled, fs = uniform_rate(t, rate)
    result = allan_deviation(resampled, fs, taus=[1.0])
    assert result.adev[0] * math.sqrt(result.tau_s[0]) == pytest.approx(density, rel=0.03)


def test_uniform_rate_errors():
    t = np.array([0.0, 0.1, 0.1, 0.3])
    with pytest.raises(ImucharError, match="not strictly increasing at sample 2"):
        uniform_rate(t, np.zeros(4))
    with pytest.raises(ImucharError, match="matching"):
        uniform_rate(np.arange(5.0), np.zeros(4))
    with pytest.raises(ImucharError, match="method"):
        uniform_rate(np.arange(5.0), np.zeros(5), method="spline")
    with pytest.raises(ImucharError, match="NaN"):
        uniform_rate(np.array([0.0, np.nan, 2.0, 3.0]), np.zeros(4))


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("rate", "fs", "kwargs", "message"),
    [
        (np.zeros(2), 1.0, {}, "record too short for Allan deviation: 2 samples"),
        (np.r_[np.zeros(10), np.nan, np.zeros(10)], 1.0, {}, "channel 0 has 1 NaN/inf values \\(first at sample 10\\)"),
        (np.r_[np.zeros(10), np.inf], 1.0, {}, "NaN/inf"),
        (np.zeros(100), 0.0, {}, "must be a positive finite number"),
        (np.zeros(100), float("nan"), {}, "must be a positive finite number"),
        (np.zeros((3, 100)), 1.0, {}, "pass rate.T"),
        (np.zeros((10, 2, 2)), 1.0, {}, "3 dimensions"),
        (np.zeros(100), 1.0, {"taus": "weekly"}, "not a known grid"),
        (np.zeros(100), 1.0, {"taus": [1e6]}, "no τ in"),
        (np.zeros(100), 1.0, {"confidence": 1.5}, "confidence"),
        (np.zeros(100), 1.0, {"engine": "cuda"}, "engine"),
        (np.zeros(100), 1.0, {"noise_model": "pink"}, "noise_model"),
        (["a", "b", "c"], 1.0, {}, "not numeric"),
    ],
)
def test_bad_input_raises_one_line(rate, fs, kwargs, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImucharWarning)
        with pytest.raises(ImucharError, match=message) as info:
            allan_deviation(rate, fs, **kwargs)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------------- properties


_settings = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_settings
@given(
    n=st.integers(min_value=3, max_value=3000),
    seed=st.integers(min_value=0, max_value=2**31),
    fs=st.floats(min_value=0.1, max_value=1000.0),
    grid=st.sampled_from(["octave", "decade", "dense", 7]),
)
def test_property_agrees_with_allantools(n, seed, fs, grid):
    rate = np.random.default_rng(seed).normal(0.0, 1.0, n)
    result = allan_deviation(rate, fs, taus=grid)
    tau, adev, _, n_terms = allantools.oadev(rate, rate=fs, data_type="freq", taus=result.tau_s)
    np.testing.assert_allclose(tau, result.tau_s, rtol=1e-12)
    np.testing.assert_array_equal(n_terms, result.n_terms)
    assert _relative(result.adev, adev) < 1e-9


@_settings
@given(
    seed=st.integers(min_value=0, max_value=2**31),
    scale=st.floats(min_value=1e-6, max_value=1e6),
    offset=st.floats(min_value=-100.0, max_value=100.0),
)
def test_property_scale_and_offset(seed, scale, offset):
    """σ(c·r + b) = |c|·σ(r): Allan deviation ignores a constant bias and scales with the unit."""
    rate = np.random.default_rng(seed).standard_normal(500)
    base = allan_deviation(rate, 1.0)
    moved = allan_deviation(scale * (rate + offset), 1.0)
    np.testing.assert_allclose(moved.adev, scale * base.adev, rtol=1e-9)
    np.testing.assert_allclose(moved.upper, scale * base.upper, rtol=1e-9)


@_settings
@given(seed=st.integers(min_value=0, max_value=2**31), fs=st.floats(min_value=0.5, max_value=200.0))
def test_property_bounds_and_rate_scaling(seed, fs):
    rate = np.random.default_rng(seed).standard_normal(800)
    narrow = allan_deviation(rate, fs, confidence=0.5)
    wide = allan_deviation(rate, fs, confidence=0.95)
    assert np.all(wide.lower <= narrow.lower) and np.all(narrow.lower <= narrow.adev)
    assert np.all(narrow.adev <= narrow.upper) and np.all(narrow.upper <= wide.upper)
    at_one_hz = allan_deviation(rate, 1.0)
    np.testing.assert_allclose(narrow.tau_s * fs, at_one_hz.tau_s, rtol=1e-12)
    np.testing.assert_allclose(narrow.adev, at_one_hz.adev, rtol=1e-12)


def test_chi2_bounds_bracket_and_shrink_with_edf():
    lower_few, upper_few = chi2_bounds(1.0, 3.0, 0.683)
    lower_many, upper_many = chi2_bounds(1.0, 3000.0, 0.683)
    assert lower_few < lower_many < 1.0 < upper_many < upper_few
    assert upper_many - lower_many == pytest.approx(2 / math.sqrt(2 * 3000), rel=0.02)  # ±1σ of σ: 1/√(2ν)


# --------------------------------------------------------------------------- plotting


@pytest.mark.slow
def test_plot_allan_and_contributions(tmp_path):
    from matplotlib.figure import Figure

    from imuchar_helpers.analysis.noise_terms import fit_noise_model, slope_method
    from imuchar_helpers.plotting.allan import plot_allan, plot_term_contributions

    rng = np.random.default_rng(12)
    rate = 0.01 * rng.standard_normal((40_000, 3))
    first = allan_deviation(rate, 20.0, taus="dense")
    second = allan_deviation(2 * rate, 20.0, taus="dense")
    terms = [slope_method(first, channel=c, rate_unit="deg/s") for c in range(3)]
    figure = plot_allan({"epson": first, "sbg": second}, terms_by_device={"epson": terms}, unit="deg/s", title="t")
    assert isinstance(figure, Figure) and len(figure.axes) == 3
    assert figure.axes[0].get_ylabel() == "σ(τ) [deg/s]" and figure.axes[0].get_xlabel() == "τ [s]"
    assert figure.axes[0].get_xscale() == "log" and figure.axes[0].get_yscale() == "log"
    # two device curves, plus a dashed −½ line and its read-off marker for the resolved N
    dashed = [line for line in figure.axes[0].lines if line.get_linestyle() == "--"]
    assert len(dashed) >= 1
    figure.savefig(tmp_path / "allan.png")
    fit = fit_noise_model(first, channel=0, rate_unit="deg/s")
    contributions = plot_term_contributions(first, fit, channel=0)
    labels = [text.get_text() for text in contributions.axes[0].get_legend().get_texts()]
    assert any("ARW" in label for label in labels) and any("model" in label for label in labels)
    contributions.savefig(tmp_path / "contributions.png")
    assert (tmp_path / "allan.png").stat().st_size > 10_000
    with pytest.raises(ImucharError, match="AllanResult"):
        plot_allan({"epson": rate})
