"""The streaming versions of the long-record steps give the numbers of the whole-array versions."""

from __future__ import annotations

import numpy as np

from imuchar_helpers.analysis import quality
from imuchar_helpers.analysis.allan import allan_deviation, kernels, resample, uniform_rate
from imuchar_helpers.analysis.quality import detect_spikes
from imuchar_helpers.analysis.timing import timing_diagnostics


def _old_resample(times, values, fs_out):
    steps = np.diff(times)
    angle = np.zeros_like(values)
    angle[1:] = np.cumsum(0.5 * (values[1:] + values[:-1]) * steps[:, None], axis=0)
    span = float(times[-1] - times[0])
    n_intervals = int(np.floor(span * fs_out * (1.0 + 1e-12)))
    grid = times[0] + np.arange(n_intervals + 1) / fs_out
    grid[-1] = min(grid[-1], times[-1])
    return np.column_stack([np.diff(np.interp(grid, times, angle[:, c])) * fs_out for c in range(values.shape[1])])


def test_resampling_in_blocks_is_bit_identical(monkeypatch):
    monkeypatch.setattr(resample, "CHECK_BLOCK", 1000)
    rng = np.random.default_rng(8)
    times = 100.0 + np.cumsum(rng.uniform(0.039, 0.063, 12_345))
    values = rng.standard_normal((times.size, 3)) + [0.1, -0.2, 9.8]
    got, fs = uniform_rate(times, values)
    np.testing.assert_array_equal(got, _old_resample(times, values, fs))
    index, _ = uniform_rate(times, values, method="index")
    assert np.shares_memory(index, values)


def test_allan_from_a_memory_mapped_phase_is_identical(monkeypatch):
    rate = np.random.default_rng(9).standard_normal((50_000, 2))
    in_memory = allan_deviation(rate, 100.0, taus="dense")
    monkeypatch.setattr(kernels, "PHASE_IN_MEMORY_BYTES", 1024)
    for engine in ("auto", "numpy"):
        mapped = allan_deviation(rate, 100.0, taus="dense", engine=engine)
        np.testing.assert_allclose(mapped.adev, in_memory.adev, rtol=1e-13, atol=0)


def test_spikes_found_in_blocks_are_the_same(monkeypatch):
    rng = np.random.default_rng(10)
    x = rng.standard_normal(30_011)
    where = rng.choice(np.arange(5, x.size - 5), 40, replace=False)
    x[where] += 50 * rng.choice([-1, 1], where.size)
    whole = detect_spikes(x)
    monkeypatch.setattr(quality, "BLOCK", 997)
    blocked = detect_spikes(x)
    np.testing.assert_array_equal(blocked.indices, whole.indices)
    np.testing.assert_array_equal(blocked.indices, np.sort(where))
    d = np.diff(x)
    assert blocked.scale == 1.4826 * float(np.median(np.abs(d - np.median(d))))


def test_timing_statistics_in_blocks_match_numpy():
    rng = np.random.default_rng(11)
    steps = rng.uniform(0.04, 0.06, 40_000)
    steps[[10, 500, 9000]] = [0.5, 0.0, 1.2]
    t = np.concatenate([[0.0], np.cumsum(steps)])
    d = timing_diagnostics(t)
    s = np.diff(t)
    median = np.median(s)
    gaps = s > 3 * median
    assert d.step_median_s == median and d.step_min_s == s.min() and d.step_max_s == s.max()
    assert abs(d.step_mean_s - s.mean()) < 1e-15 and abs(d.step_std_s / s.std(ddof=1) - 1) < 1e-12
    assert d.n_gaps == gaps.sum() == 2 and d.largest_gap_s == s[gaps].max() and d.n_repeated == 1
    assert abs(d.gap_total_s - (s[gaps] - median).sum()) < 1e-12


def test_lean_simulation_equals_the_one_with_components():
    from imuchar_helpers.analysis.gyro_model import GyroModel, GyroParams

    params = GyroParams(arw_deg_rt_hr=0.2, bias_instability_deg_hr=3.0, rrw_deg_hr_rt_hr=1.0, range_deg_s=150.0,
                        constant_bias_deg_s=(0.01, -0.02, 0.0))
    full = GyroModel(params).simulate_static(600.0, 100.0, seed=3, keep_components=True)
    lean = GyroModel(params).simulate_static(600.0, 100.0, seed=3, keep_components=False)
    np.testing.assert_array_equal(lean.rate_deg_s, full.rate_deg_s)
    assert not lean.components_deg_s and "analog" in full.components_deg_s
