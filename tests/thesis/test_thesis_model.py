"""The thesis's Simulink run redone and the test of its reported mean (imuchar_helpers.thesis.model, .mean,
.simulink).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from imuchar_helpers.analysis import noise
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.thesis.mean import explain_thesis_mean
from imuchar_helpers.thesis.simulink import thesis_simulink_epson, thesis_simulink_params


def test_thesis_replication_model():
    sim = thesis_simulink_epson(seed=0)
    assert sim.rate_deg_s.shape == (5 * 3600 * 20, 3)
    n_density = 0.2 / 60
    # the model as described: std N·√fs, mean within a few standard errors N/√T of zero
    np.testing.assert_allclose(sim.rate_deg_s.std(axis=0), n_density * np.sqrt(20.0), rtol=0.01)
    assert np.all(np.abs(sim.rate_deg_s.mean(axis=0)) < 5 * n_density / np.sqrt(5 * 3600))
    params = thesis_simulink_params()
    assert params.scale_cross[0][0] == 0.125 and params.constant_bias_deg_s == (0.0, 0.0, 0.0)


def test_explain_thesis_mean_numbers():
    explanation = explain_thesis_mean(n_seeds=0)
    rows = {h.name: h for h in explanation.hypotheses}
    duration = 5 * 3600
    white = rows["white_noise"]
    assert white.mean_scale_deg_s == pytest.approx(0.2 / 60 / np.sqrt(duration), rel=1e-12)
    assert white.z_score == pytest.approx(0.045 / white.mean_scale_deg_s)
    assert white.z_score > 1000 and white.verdict == "ruled out"
    assert white.level_for_observed == pytest.approx(60 * 0.045 * np.sqrt(duration))
    # flicker from rest: √(2/π)·B
    assert rows["bias_instability_from_rest"].mean_scale_deg_s == pytest.approx(np.sqrt(2 / np.pi) * 6 / 3600, rel=1e-4)
    # walk of the integrated white noise: gain·N·√(T/3)
    assert rows["integrating_dynamics"].mean_scale_deg_s == pytest.approx(0.125 * 0.2 / 60 * np.sqrt(duration / 3),
                                                                          rel=1e-4)
    assert rows["truncating_quantizer"].level_for_observed == pytest.approx(0.09)
    assert "1811 standard errors" in explanation.summary
    assert len(explanation.table()) == len(explanation.hypotheses)
    assert explanation.simulated_means_deg_s == ()


def test_explain_thesis_mean_monte_carlo_agrees_with_the_standard_error():
    # 30 min records keep it fast; the std of 20 record means must lie in the 99 % χ² interval
    explanation = explain_thesis_mean(duration_s=1800, n_seeds=20)
    white = {h.name: h for h in explanation.hypotheses}["white_noise"]
    ratio = explanation.simulated_mean_std_deg_s / white.mean_scale_deg_s
    lo, hi = np.sqrt(stats.chi2.ppf([0.005, 0.995], 19) / 19)
    assert lo < ratio < hi
    data = json.loads(json.dumps(explanation.to_dict()))
    assert len(data["hypotheses"]) == len(explanation.hypotheses)
    assert len(data["simulated_means_deg_s"]) == 20


def test_causal_flicker_and_walk_mean_formulas_against_simulation():
    """The two non-trivial standard errors, checked on 400 simulated records each (99 % χ² bounds)."""
    rng = np.random.default_rng(0)
    n, draws = 2000, 400
    flicker_means = np.array([noise.kasdin_power_law(n, 1.0, rng=rng).mean() for _ in range(draws)])
    walk_means = np.array([noise.random_walk_noise(n, 1.0, 1.0, rng=rng).mean() for _ in range(draws)])
    lo, hi = np.sqrt(stats.chi2.ppf([0.005, 0.995], draws) / draws)
    k = np.arange(1, n)
    h = np.r_[1.0, np.cumprod((k - 0.5) / k)]
    assert lo < np.sqrt(np.mean(flicker_means**2)) / (np.sqrt(np.sum(np.cumsum(h) ** 2)) / n) < hi
    assert lo < np.sqrt(np.mean(walk_means**2)) / np.sqrt((n - 1) * (2 * n - 1) / (6 * n)) < hi


def test_explain_rejects_a_zero_mean():
    with pytest.raises(ImucharError, match="non-zero"):
        explain_thesis_mean(0.0, n_seeds=0)




def test_thesis_replication_metrics():
    import math

    from imuchar_helpers.thesis.model import thesis_replication, thesis_summary_line

    replication = thesis_replication(seed=2015, n_seeds=0)
    thesis = replication.metrics()
    assert thesis["thesis_mean_deg_s"] == -0.045
    assert thesis["duration_s"] == 18000.0 and thesis["fs_hz"] == 20.0
    se = thesis["standard_error_of_mean_deg_s"]
    assert se == pytest.approx(0.2 / 60 / math.sqrt(18000.0), rel=1e-3)
    assert all(abs(m) < 5 * se for m in thesis["simulated_mean_deg_s"].values())
    assert thesis["z_score_of_thesis_mean"] > 1000
    for axis in "xyz":
        assert thesis["arw_recovered_deg_rt_hr"][axis] == pytest.approx(0.2, rel=0.01)
    assert "over 5 h" in thesis_summary_line(replication) and "-0.045" in thesis_summary_line(replication)
