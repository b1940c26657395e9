"""Chapter 5's simulation of long records: streamed above the threshold, recovered like any other record."""

from __future__ import annotations

import numpy as np

from imuchar_helpers.analysis import gyro_model, windowed
from imuchar_helpers.analysis.gyro_model import GyroParams
from imuchar_helpers.analysis.windowed import block_mean_std
from imuchar_helpers.chapters import model
from imuchar_helpers.chapters.model import measured, simulation

PARAMS = GyroParams(arw_deg_rt_hr=0.1, bias_instability_deg_hr=1.0, range_deg_s=150.0)


def test_the_chapter_streams_a_long_record_and_recovers_its_terms(monkeypatch):
    streamed = []
    original = gyro_model.GyroModel._simulate_static_streamed

    def spy(self, n, *args, **kwargs):
        streamed.append(n)
        return original(self, n, *args, **kwargs)

    monkeypatch.setattr(gyro_model.GyroModel, "_simulate_static_streamed", spy)
    short = model.simulate_and_recover(PARAMS, 3 * 3600.0, 20.0, seed=4, axes=("x", "z"))
    assert streamed == []
    long = model.simulate_and_recover(PARAMS, 3 * 3600.0, 20.0, seed=4, axes=("x", "z"), stream_above=10_000)
    assert streamed == [216_000]
    assert long.adev.adev.shape[1] == 2 and long.axes == ("x", "z")
    # the white noise and the quantizer are the same draws: the short-τ curve is the same to rounding of the flicker
    np.testing.assert_allclose(long.adev.adev[:3], short.adev.adev[:3], rtol=0.02)
    table = simulation.round_trip_table([long], estimator="fit")
    assert table["pass"].all(), table[["axis", "term", "expected", "lower", "upper", "verdict"]]


def test_step_statistics_in_blocks_are_those_of_the_whole_difference(monkeypatch):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.04, 0.06, 50_001))
    monkeypatch.setattr(measured, "BLOCK", 1000)
    monkeypatch.setattr(windowed, "BLOCK", 1000)  # block_starts and block_mean_std read it when called
    assert measured._step_mean_std(t) == block_mean_std(np.diff(t), ddof=0)
