"""The robust option's outlier rule: every isolated sample beyond 10 robust σ of the running median, and only those."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from imuchar_helpers.analysis import quality
from imuchar_helpers.analysis.quality import OUTLIER_THRESHOLD, detect_outliers, detect_spikes, replace_outliers
from imuchar_helpers.errors import ImucharError


def _injected(seed=1, n=200_000):
    """Gaussian noise on a drift of 60 σ, with spikes of known positions and an excursion and a step that are not
    spikes.
    """
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n) + 60.0 * np.sin(np.linspace(0.0, 3.0, n))  # drift far beyond 10 σ of the noise
    starts = np.sort(rng.choice(np.arange(2_000, n - 2_000, 40), 150, replace=False))
    lengths = rng.choice([1, 1, 1, 2, 3], starts.size)
    spikes = np.concatenate([s + np.arange(k) for s, k in zip(starts, lengths)])
    x[spikes] += rng.choice([-1.0, 1.0], spikes.size) * rng.uniform(12.0, 80.0, spikes.size)
    x[:3] += [40.0, -35.0, 30.0]  # a run of three at the very start: isolated, bridged from the right
    x[-1] -= 50.0  # and one at the very end
    spikes = np.concatenate([[0, 1, 2], spikes, [n - 1]])
    excursion = np.arange(1_001, 1_021)  # 20 samples at 30 σ: a bump, not a spike
    x[excursion] += 30.0
    return x, spikes, excursion


def test_every_injected_spike_is_found_and_nothing_else():
    x, spikes, excursion = _injected()
    report = detect_outliers(x, channel="g x")
    np.testing.assert_array_equal(report.indices, spikes)
    assert report.count == spikes.size
    assert report.left_in == excursion.size and report.excursions == 1
    assert report.beyond == spikes.size + excursion.size
    assert report.scale == pytest.approx(1.0, rel=0.02)  # the robust σ is the noise's, not the drift's nor the spikes'
    cleaned = replace_outliers(x, report.indices)
    clean_reference, _, _ = _injected()
    rest = np.setdiff1d(np.arange(x.size), spikes)
    np.testing.assert_array_equal(cleaned[rest], x[rest])  # nothing else is touched
    assert np.all(np.abs(cleaned[spikes[3:-1]] - 60.0 * np.sin(np.linspace(0.0, 3.0, x.size))[spikes[3:-1]]) < 6.0)
    assert detect_outliers(cleaned).count == 0


def test_a_step_of_level_and_a_drift_are_not_outliers():
    rng = np.random.default_rng(2)
    x = rng.standard_normal(100_000) + np.linspace(0.0, 500.0, 100_000)  # 500 σ of drift
    assert detect_outliers(x).beyond == 0
    x[50_000:] += 40.0  # a real step: its neighbourhood leaves the running median for hundreds of samples
    report = detect_outliers(x)
    assert report.count == 0 and report.excursions >= 1


def test_gaussian_noise_has_none_and_a_heavy_tail_has_its_expected_count():
    rng = np.random.default_rng(3)
    assert detect_outliers(rng.standard_normal(1_000_000)).beyond == 0
    # Student's t with 3 dof: robust σ = 1.4826 × its MAD, so P(beyond 10 robust σ) is known in closed form
    n = 1_000_000
    x = 0.02 * stats.t.rvs(3, size=n, random_state=rng)
    report = detect_outliers(x)
    sigma = 1.4826 * stats.t.ppf(0.75, 3)
    expected = n * 2.0 * stats.t.sf(OUTLIER_THRESHOLD * sigma, 3)
    assert abs(report.beyond - expected) < 5.0 * np.sqrt(expected), (report.beyond, expected)
    assert report.count >= 0.95 * report.beyond  # heavy-tailed samples are isolated: nearly all of them are replaced
    # the neighbour-jump test of chapter 1 sees only a fraction of them (the 106 of about 1,940)
    assert detect_spikes(x).count < 0.5 * report.beyond


def test_blocks_do_not_change_the_answer(monkeypatch):
    x, spikes, _ = _injected(seed=4, n=50_011)
    whole = detect_outliers(x)
    monkeypatch.setattr(quality, "BLOCK", 997)
    np.testing.assert_array_equal(detect_outliers(x).indices, whole.indices)


def test_a_coarsely_quantized_channel_falls_back_to_the_standard_deviation():
    rng = np.random.default_rng(5)
    x = np.round(0.2 * rng.standard_normal(100_000))  # mostly one level: the median absolute residual is 0
    x[[100, 60_000]] += [20.0, -20.0]
    report = detect_outliers(x)
    assert report.scale_method.startswith("standard deviation")
    assert report.indices.tolist() == [100, 60_000]


def test_bad_settings_are_one_clear_line():
    with pytest.raises(ImucharError, match="threshold must be > 0"):
        detect_outliers(np.zeros(10), threshold=0.0)
