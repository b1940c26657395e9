"""Timing diagnostics and the bias/std table on cases with known answers, plus property tests."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from imuchar_helpers.analysis.statistics import bias_std_metrics, bias_std_table, side_by_side
from imuchar_helpers.analysis.timing import timing_diagnostics
from imuchar_helpers.errors import ImucharError


def test_uniform_timing():
    d = timing_diagnostics(np.arange(0, 100, 0.05) + 7.0)
    assert d.n_samples == 2000
    assert d.duration_s == pytest.approx(99.95)
    assert d.mean_rate_hz == pytest.approx(20.0)
    assert d.step_mean_s == pytest.approx(0.05) and d.step_std_s == pytest.approx(0.0, abs=1e-12)
    assert (d.n_gaps, d.n_repeated, d.n_backwards) == (0, 0, 0)


def test_gaps_repeats_and_backwards_steps_are_counted():
    t = np.arange(0, 10, 0.1)
    t = np.concatenate([t[:20], t[19:20], t[20:50], t[50:] + 2.0])  # one repeat, one 2 s gap
    t = np.concatenate([t, [t[-1] - 0.05]])  # one backwards step
    d = timing_diagnostics(t)
    assert d.n_repeated == 1
    assert d.n_gaps == 1 and d.largest_gap_s == pytest.approx(2.1)
    assert d.gap_total_s == pytest.approx(2.0)
    assert d.n_backwards == 1
    assert d.to_dict()["n_gaps"] == 1


def test_jittered_steps_like_the_testbed():
    rng = np.random.default_rng(3)
    steps = rng.normal(0.051, 0.012, 100_000).clip(0.02)
    d = timing_diagnostics(np.concatenate([[0], np.cumsum(steps)]))
    assert d.step_mean_s == pytest.approx(0.051, rel=2e-3)
    assert d.step_std_s == pytest.approx(0.012, rel=1e-2)
    assert d.jitter_fraction == pytest.approx(0.012 / 0.051, rel=2e-2)


def test_timing_needs_two_samples():
    with pytest.raises(ImucharError, match="at least two samples"):
        timing_diagnostics(np.array([1.0]))


def _channels(values: np.ndarray) -> pd.DataFrame:
    columns = pd.MultiIndex.from_tuples([("d", "gyro", "x"), ("d", "gyro", "y"), ("d", "accel", "z")],
                                        names=["device", "sensor", "axis"])
    return pd.DataFrame(values, columns=columns)


def test_bias_std_known_answer():
    values = np.array([[1.0, 2.0, 9.0], [3.0, 2.0, 10.0], [5.0, 2.0, 11.0]])
    table = bias_std_table(_channels(values))
    assert table.loc[("d", "gyro", "x"), "bias"] == 3.0
    assert table.loc[("d", "gyro", "x"), "std"] == pytest.approx(2.0)  # ddof = 1
    assert table.loc[("d", "gyro", "y"), "std"] == 0.0
    assert table.loc[("d", "accel", "z"), "unit"] == "m/s^2"
    metrics = bias_std_metrics(table)
    assert metrics["d"]["gyro"]["x"] == {"bias_deg_s": 3.0, "std_deg_s": pytest.approx(2.0)}
    assert metrics["d"]["accel"]["z"]["bias_m_s2"] == 10.0
    assert side_by_side(table).loc[("gyro", "x", "deg/s"), "d"] == "3.00000 ± 2.00000"


def test_large_offset_keeps_precision():
    rng = np.random.default_rng(0)
    noise = 1e-4 * rng.standard_normal(100_000)
    table = bias_std_table(_channels(np.column_stack([noise, noise, 9.80665 + noise])))
    assert table.loc[("d", "accel", "z"), "std"] == pytest.approx(noise.std(ddof=1), rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(2, 60), st.just(3)), elements=st.floats(-1e3, 1e3)), st.randoms())
def test_bias_and_std_do_not_change_when_rows_are_permuted(values, random):
    order = list(range(values.shape[0]))
    random.shuffle(order)
    a = bias_std_table(_channels(values))
    b = bias_std_table(_channels(values[order]))
    np.testing.assert_allclose(a["bias"], b["bias"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(a["std"], b["std"], rtol=1e-9, atol=1e-9)
