"""The O(N) windowed statistics give the numbers of the direct O(N·W) methods they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.analysis import windowed
from imuchar_helpers.analysis.segmentation import find_segments
from imuchar_helpers.analysis.segmentation.detection import _quiet_level
from imuchar_helpers.analysis.vibration import running_std
from imuchar_helpers.analysis.windowed import block_mean_std, group_medians, minmax_envelope, window_means
from imuchar_helpers.plotting.common import envelope
from imuchar_helpers.plotting.static import plot_raw_and_debiased


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks far smaller than the test records, so every block boundary is exercised."""
    monkeypatch.setattr(windowed, "BLOCK", 1000)


def test_window_means_match_direct_sums_on_an_offset_channel(small_blocks):
    rng = np.random.default_rng(1)
    x = 9.80665 + 1e-3 * rng.standard_normal(50_000) + 1e-4 * np.sin(np.arange(50_000) / 3000)
    starts = np.sort(rng.choice(50_000 - 3001, 400, replace=False))
    mean = float(x.mean())
    direct = np.array([(x[s:s + 3001] - mean).mean() for s in starts])
    fast = window_means(x, starts, 3001, offset=mean)
    assert np.max(np.abs(fast - direct)) < 1e-12 * x.std()


def test_running_mean_of_the_static_figure_equals_the_convolution():
    rng = np.random.default_rng(2)
    fs, n = 20.0, 30_000
    t = 1000.0 + np.arange(n) / fs
    values = np.column_stack([0.01 * rng.standard_normal(n) + c for c in (0.1, -0.2, 9.8)])
    values[:, 0] += 0.002 * np.sin(t / 200)
    fig = plot_raw_and_debiased(t, values, device="d", sensor="gyro", unit="deg/s", smooth_s=60.0, max_points=2000)
    window = int(round(60.0 * (n - 1) / (t[-1] - t[0])))
    for row in range(3):
        data = values[:, row] - values[:, row].mean()
        expected = np.convolve(data, np.ones(window) / window, mode="valid")
        step = max(1, expected.size // 2000)
        line = [ln for ln in fig.axes[2 * row + 1].lines if "running mean" in ln.get_label()][0]
        drawn_t, drawn = line.get_data()
        np.testing.assert_allclose(drawn, expected[::step], rtol=0, atol=1e-12 * data.std())
        elapsed = (t - t[0]) / 60.0
        np.testing.assert_array_equal(drawn_t, elapsed[window // 2: window // 2 + expected.size][::step])


def test_envelope_is_the_reduceat_envelope(small_blocks):
    rng = np.random.default_rng(3)
    x = rng.standard_normal(123_457)
    t = np.arange(x.size) * 0.001
    tc, lo, hi = envelope(t, x, max_points=4000)
    edges = np.linspace(0, x.size, 2001).astype(int)
    np.testing.assert_array_equal(lo, np.minimum.reduceat(x, edges[:-1]))
    np.testing.assert_array_equal(hi, np.maximum.reduceat(x, edges[:-1]))
    np.testing.assert_array_equal(tc, t[(edges[:-1] + edges[1:]) // 2])
    # few large bins (each larger than a block) and many tiny ones
    for edges in (np.array([0, 60_000, 123_457]), np.arange(0, 123_458, 7).tolist() + [123_457]):
        edges = np.unique(edges)
        got = minmax_envelope(x, edges)
        np.testing.assert_array_equal(got[0], np.minimum.reduceat(x, edges[:-1]))


def test_block_mean_std_equals_the_two_pass_formula(small_blocks):
    x = 9.8 + 1e-4 * np.random.default_rng(4).standard_normal(54_321)
    mean, std = block_mean_std(x)
    assert abs(mean - x.mean()) < 1e-14 * 9.8
    assert abs(std / x.std(ddof=1) - 1) < 1e-10


def test_quiet_level_matches_the_mask_per_block_version():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.04, 0.06, 20_000))
    rms = np.abs(rng.standard_normal(t.size))
    block = np.floor((t - t[0]) / 30.0).astype(int)
    old = np.array([np.median(rms[block == b]) if np.any(block == b) else np.inf for b in range(block[-1] + 1)])
    np.testing.assert_array_equal(group_medians(rms, block, block[-1] + 1), old)
    level, spread = _quiet_level(rms, t, 30.0)
    quietest = np.argsort(old, kind="stable")[:max(1, int(np.ceil(0.2 * np.isfinite(old).sum())))]
    reference = rms[np.isin(block, quietest)]
    assert level == float(np.median(reference))
    assert spread == float(1.4826 * np.median(np.abs(reference - level)))


def test_segmentation_still_finds_the_runs():
    rng = np.random.default_rng(6)
    fs = 100.0
    t = np.arange(int(600 * fs)) / fs
    x = 0.01 * rng.standard_normal(t.size)
    run = (t > 200) & (t < 350)
    x[run] += 0.2 * rng.standard_normal(run.sum())
    result = find_segments(x, t, min_duration_s=30.0)
    assert len(result.excitation) == 1
    assert abs(result.excitation[0].start_s - 200) < 1.0 and abs(result.excitation[0].end_s - 350) < 1.0


def test_running_std_in_chunks_is_bit_identical(monkeypatch):
    from imuchar_helpers.analysis.vibration import series

    monkeypatch.setattr(series, "BLOCK", 500)
    x = np.random.default_rng(7).standard_normal((10_007, 3))
    got = running_std(x, window=50, step=20).std
    starts = np.arange(0, x.shape[0] - 50 + 1, 20)
    expected = np.lib.stride_tricks.sliding_window_view(x, 50, axis=0)[starts].std(axis=-1, ddof=1)
    np.testing.assert_array_equal(got, expected)
